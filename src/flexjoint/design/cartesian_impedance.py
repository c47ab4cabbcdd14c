"""Cartesian impedance at a frame of the arm, on the torque-feedback structure (docs/impedance.md).

The same structure as the joint impedance (:mod:`.impedance`: the torque feedback of eq. 22, gravity of the
static link position ``q_bar(theta)``, a potential taken through ``q_bar``), with the potential of a spring
between the frame and its set pose, and one in the null space of a redundant arm::

    e = [p(q_bar) - p_d;  log(R(q_bar) R_d^T)]              position [m] and rotation [rad] errors, base axes
    V = 1/2 e^T K_x' e + 1/2 k_n (q_bar - q_d)^T N_d (q_bar - q_d)
    w = -P^T (J^T B^T K_x' e + k_n N_d (q_bar - q_d)) - D(q_bar) dtheta + g(q_bar)

``J = J(q_bar)`` the frame's Jacobian (base axes, ``[v; omega] = J dq``), ``B = diag(I, Jlog(R R_d^T)^T)`` the
derivative of the rotation error along ``omega``, ``N_d = I - J_d^+ J_d`` the null-space projector at the set
point (constant: the null-space spring is a potential, so the law stays passive), ``P = (K + G)^-1 K``.

**Static stiffness.** The controller's joint-space stiffness at the set point is ``H = J_d^T K_x' J_d + k_n N_d``
and the arm's compliance ``H^-1 + (K + G)^-1``; at the frame (a wrench ``F`` is the link torque ``J^T F``) it is
``K_x'^-1 + J_d (K + G_d)^-1 J_d^T`` (``J H^-1 J^T = K_x'^-1`` with the orthogonal projector). The commanded
stiffness ``K_x`` is reached with the joint elasticity compensated::

    K_x' = (K_x^-1 - J_d (K + G(q_d))^-1 J_d^T)^-1

which needs the commanded compliance above the joints' own at the frame.

**Damping**, per period: ``D(q_bar) = J^T D_x J + D_n``, ``D_x`` by double diagonalisation of the commanded
``K_x`` against the Cartesian inertia of the slow modes ``Lambda = (J (M(q_bar) + J_theta)^-1 J^T)^-1``
(``Lambda = Q Q^T``, ``K_x = Q diag(k) Q^T``, ``D_x = Q diag(2 zeta sqrt(k)) Q^T``), and ``D_n = N_d D_j N_d`` the
null space's (``D_j`` the joint-space double diagonalisation of ``k_n I`` at ``q_d``). Damping on the motor
velocity is dissipative whatever its configuration dependence.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import scipy.linalg

from .._checks import FloatArray, as_array, as_matrix, as_vector, check_positive_definite
from ..errors import DesignError, ModelFileError, ValidationError
from ..model.robot import FlexibleJointRobot
from .impedance import DEFAULT_IMPEDANCE_DAMPING_RATIO, double_diagonal_damping
from .torque_shaping import check_lambda_J, default_lambda_J, group_blocks

__all__ = ["CARTESIAN_KIND", "DEFAULT_NULLSPACE_STIFFNESS", "CartesianImpedanceGains", "cartesian_compliance",
           "design_cartesian_impedance", "frame_damping"]  # fmt: skip

#: ``kind`` of a Cartesian impedance file
CARTESIAN_KIND = "cartesian_impedance"
#: The null-space stiffness of a redundant arm when none is asked for [N m/rad]
DEFAULT_NULLSPACE_STIFFNESS = 20.0
_MATRICES = ("stiffness", "K_x", "N_d", "D_n")


@dataclass(frozen=True, eq=False)
class CartesianImpedanceGains:
    """A Cartesian impedance controller at ``frame`` (module doc); every matrix in the base frame's axes,
    translation first ([N/m], [N/rad] and [N m/m], [N m/rad] blocks).

    Attributes
    ----------
    joints : tuple of str
        The joints, in the model's order.
    frame : str
        The frame of the URDF the spring holds.
    stiffness : numpy.ndarray, shape (6, 6)
        ``K_x``: the commanded static stiffness at the frame.
    K_x : numpy.ndarray, shape (6, 6)
        ``K_x'``: the controller's stiffness, compensated for the joint elasticity.
    nullspace_stiffness : float
        ``k_n`` [N m/rad] (0 for an arm of six joints or fewer).
    N_d : numpy.ndarray, shape (n, n)
        The null-space projector at the set point.
    D_n : numpy.ndarray, shape (n, n)
        The null-space damping [N m s/rad].
    damping_ratio : float
        ``zeta`` [-].
    q_d : numpy.ndarray, shape (n,)
        The set point [rad]; ``p_d``, ``R_d`` the frame's pose there.
    p_d : numpy.ndarray, shape (3,)
        [m].
    R_d : numpy.ndarray, shape (3, 3)
        Rotation matrix.
    lambda_J : float
        [s^2]: the shaped motor inertia ``lambda_J K`` (eq. 22).
    model : dict or None
        ``{"name": ..., "fingerprint": ...}`` of the model it was designed for.
    design : dict
        How it was designed (the rule in words and what the design found).
    """

    joints: tuple[str, ...]
    frame: str
    stiffness: FloatArray
    K_x: FloatArray
    nullspace_stiffness: float
    N_d: FloatArray
    D_n: FloatArray
    damping_ratio: float
    q_d: FloatArray
    p_d: FloatArray
    R_d: FloatArray
    lambda_J: float
    model: dict[str, str] | None = None
    design: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)

    @property
    def method(self) -> str:
        """``"cartesian_impedance"``."""
        return CARTESIAN_KIND

    def to_dict(self) -> dict[str, Any]:
        """JSON content (``kind: cartesian_impedance``)."""
        return {
            "kind": CARTESIAN_KIND, "joints": list(self.joints), "frame": self.frame,
            **{name: getattr(self, name).tolist() for name in _MATRICES},
            "nullspace_stiffness": float(self.nullspace_stiffness), "damping_ratio": float(self.damping_ratio),
            "q_d": self.q_d.tolist(), "p_d": self.p_d.tolist(), "R_d": self.R_d.tolist(),
            "lambda_J": float(self.lambda_J),
            "units": {"stiffness": "N/m, N/rad; N m/m, N m/rad (translation first, base axes)", "K_x": "as stiffness",
                      "nullspace_stiffness": "N m/rad", "D_n": "N m s/rad", "q_d": "rad", "p_d": "m",
                      "lambda_J": "s^2"},
            "model": None if self.model is None else dict(self.model), "design": dict(self.design),
        }  # fmt: skip

    def save(self, path: str | Path) -> Path:
        """Write the controller as JSON, atomically.

        Parameters
        ----------
        path
            The JSON file to write (the content of :meth:`to_dict`).
        """
        from .._output import check_output, json_text, write_text

        return write_text(check_output(path, "path"), json_text(self.to_dict(), "impedance"))

    @classmethod
    def from_dict(cls, data: Any, source: str = "<dict>", n: int | None = None) -> CartesianImpedanceGains:
        """Read a controller from its JSON content (:meth:`to_dict`).

        Parameters
        ----------
        data
            The JSON content.
        source
            What it came from, for the messages.
        n
            The model's number of joints, to check the sizes.
        """
        if not isinstance(data, dict) or data.get("kind") != CARTESIAN_KIND:
            raise ModelFileError(source, "kind", f"expected {CARTESIAN_KIND!r}")
        joints, frame = data.get("joints"), data.get("frame")
        if not isinstance(joints, list) or not joints or not all(isinstance(j, str) for j in joints):
            raise ModelFileError(source, "joints", "expected a list of joint names")
        if not isinstance(frame, str) or not frame:
            raise ModelFileError(source, "frame", "expected the name of a frame")
        size = len(joints) if n is None else n
        if len(joints) != size:
            raise ModelFileError(source, "joints", f"expected {size} joints, got {len(joints)}")
        v: dict[str, Any] = {}
        shapes = {"stiffness": 6, "K_x": 6, "N_d": size, "D_n": size}
        for key in (*_MATRICES, "q_d", "p_d", "R_d", "nullspace_stiffness", "damping_ratio", "lambda_J"):
            if key not in data:
                raise ModelFileError(source, key, "missing")
            try:
                if key in shapes:
                    v[key] = as_matrix(data[key], key, shapes[key])
                    if key in ("stiffness", "K_x"):
                        v[key] = check_positive_definite(v[key], key)
                elif key in ("q_d", "p_d"):
                    v[key] = as_vector(data[key], key, size if key == "q_d" else 3)
                elif key == "R_d":
                    v[key] = as_array(data[key], key, (3, 3))
                else:
                    v[key] = float(as_array(data[key], key, ()))
            except ValidationError as exc:
                raise ModelFileError(source, key, f"expected {exc.expected}, got {exc.got}") from None
        try:
            lambda_J = check_lambda_J(v["lambda_J"])
        except ValidationError as exc:
            raise ModelFileError(source, "lambda_J", f"expected {exc.expected}, got {exc.got}") from None
        model, design = data.get("model"), data.get("design") or {}
        return cls(tuple(joints), frame, v["stiffness"], v["K_x"], v["nullspace_stiffness"], v["N_d"], v["D_n"],
                   v["damping_ratio"], v["q_d"], v["p_d"], v["R_d"], lambda_J,
                   model if isinstance(model, dict) else None, design if isinstance(design, dict) else {})  # fmt: skip


def frame_damping(imp: CartesianImpedanceGains, M_slow: FloatArray, J: FloatArray) -> FloatArray:
    """``D_x`` [N s/m, N m s/rad], shape ``(6, 6)``: the commanded stiffness double-diagonalised against the
    Cartesian inertia of the slow modes ``Lambda = (J M_slow^-1 J^T)^-1`` (module doc), at the law's rest
    configuration or, per period, at the static link position.

    Parameters
    ----------
    imp
        The controller (its commanded stiffness and damping ratio).
    M_slow
        ``M(q) + J_theta`` [kg m^2], shape ``(n, n)``.
    J
        The frame's Jacobian at ``q``, shape ``(6, n)``.
    """
    Lam = np.asarray(np.linalg.inv(J @ np.linalg.solve(M_slow, J.T)), dtype=np.float64)
    return double_diagonal_damping(Lam, imp.stiffness, imp.damping_ratio)


def cartesian_compliance(robot: FlexibleJointRobot, imp: CartesianImpedanceGains) -> FloatArray:
    """The arm's static compliance at the frame at the set point, shape ``(6, 6)``: ``J H^-1 J^T + J (K + G)^-1
    J^T`` with the controller's joint-space stiffness ``H = J^T K_x' J + k_n N_d`` (module doc).

    Parameters
    ----------
    robot
        The plant.
    imp
        The controller.
    """
    rb = robot.rigid_body
    J = rb.frame_jacobian(imp.q_d, imp.frame)
    G = rb.gravity_jacobian(imp.q_d)
    H = J.T @ imp.K_x @ J + imp.nullspace_stiffness * imp.N_d
    return np.asarray(J @ (np.linalg.inv(H) + np.linalg.inv(robot.K + 0.5 * (G + G.T))) @ J.T)


def _stiffness6(stiffness: object, R_d: FloatArray, axes: str) -> FloatArray:
    """``K_x`` in base axes from six values or a 6 x 6 matrix, in ``axes`` (``world`` or ``frame``)."""
    a = as_array(stiffness, "stiffness")
    if a.shape == (6,):
        a = np.diag(a)
    if a.shape != (6, 6):
        raise DesignError("stiffness", "six values kx, ky, kz [N/m], krx, kry, krz [N m/rad] or a 6 x 6 matrix",
                          f"shape {a.shape}")  # fmt: skip
    try:
        a = check_positive_definite(a, "stiffness")
    except ValidationError as exc:
        raise DesignError("stiffness", "a symmetric positive definite Cartesian stiffness", exc.got) from None
    if axes == "world":
        return a
    if axes != "frame":
        raise DesignError("axes", "'world' or 'frame'", repr(axes))
    B = scipy.linalg.block_diag(R_d, R_d)
    return np.asarray(B @ a @ B.T)


def design_cartesian_impedance(
    robot: FlexibleJointRobot,
    frame: str,
    stiffness: object,
    damping_ratio: float = DEFAULT_IMPEDANCE_DAMPING_RATIO,
    *,
    axes: Literal["world", "frame"] = "world",
    nullspace_stiffness: float | None = None,
    q_d: object | None = None,
    lambda_J: float | None = None,
) -> CartesianImpedanceGains:
    """A Cartesian impedance controller whose static stiffness at ``frame`` is ``stiffness`` (module doc).

    Parameters
    ----------
    robot
        The plant: a rigid body with kinematics (a URDF model).
    frame
        The frame of the URDF the spring holds (a link: the last one for the tool).
    stiffness
        ``K_x``: six values ``kx, ky, kz`` [N/m], ``krx, kry, krz`` [N m/rad], or a symmetric positive definite
        6 x 6 matrix (translation first), in ``axes``.
    damping_ratio
        ``zeta`` [-] of the slow modes, in ``(0, 10]``.
    axes
        ``"world"``: the base frame's axes; ``"frame"``: the frame's own axes at the set point.
    nullspace_stiffness
        ``k_n`` [N m/rad] on the null space of a redundant arm; default :data:`DEFAULT_NULLSPACE_STIFFNESS` (0
        and ignored for six joints or fewer).
    q_d
        The set point [rad] (the frame's set pose is its pose there); default the operating point.
    lambda_J
        [s^2]: the shaped motor inertia ``lambda_J K``; default that of the state-feedback design.

    Raises
    ------
    DesignError
        Naming ``stiffness`` (not positive definite, or stiffer than the joints allow at the frame),
        ``damping_ratio``, ``nullspace_stiffness``, ``axes`` or ``lambda_J``.
    ValidationError
        Naming ``frame`` for a frame the model does not have, or a model without kinematics.
    """
    rb = robot.rigid_body
    n = robot.n
    q = robot.operating_point if q_d is None else as_vector(q_d, "q_d", n)
    robot.check_within_limits(q, "q_d")
    p_d, R_d = rb.frame_pose(q, frame)
    J = rb.frame_jacobian(q, frame)
    if np.linalg.matrix_rank(J, tol=1e-9 * max(1.0, float(np.max(np.abs(J))))) < 6:
        raise DesignError("q_d", "a set point where the frame can move and turn in all six directions",
                          f"a singular Jacobian of {frame!r} (rank {np.linalg.matrix_rank(J)})")  # fmt: skip
    K_cmd = _stiffness6(stiffness, R_d, axes)
    zeta = float(damping_ratio)
    if not (np.isfinite(zeta) and 0.0 < zeta <= 10.0):
        raise DesignError("damping_ratio", "a damping ratio in (0, 10]", repr(damping_ratio))
    redundant = n > 6
    k_n = (DEFAULT_NULLSPACE_STIFFNESS if nullspace_stiffness is None else float(nullspace_stiffness)) if redundant \
        else 0.0  # fmt: skip
    if redundant and not (np.isfinite(k_n) and k_n > 0.0):
        raise DesignError("nullspace_stiffness", "a positive stiffness [N m/rad] for the null space of a redundant "
                          "arm", repr(nullspace_stiffness))  # fmt: skip
    blocks = group_blocks(robot)
    lj = default_lambda_J(blocks) if lambda_J is None else check_lambda_J(lambda_J, blocks)
    G = rb.gravity_jacobian(q)
    joints = robot.K + 0.5 * (G + G.T)
    own = J @ np.linalg.inv(joints) @ J.T
    margin = np.linalg.inv(K_cmd) - own
    margin = 0.5 * (margin + margin.T)
    if not float(np.min(np.linalg.eigvalsh(margin))) > 0.0:
        raise DesignError(
            "stiffness", f"a compliance at {frame} above the joints' own there (the stiffest the joints allow on each "
            f"axis alone: {', '.join(f'{k:.4g}' for k in 1.0 / np.diag(own))} N/m and N m/rad)",
            f"{', '.join(f'{k:.4g}' for k in np.diag(K_cmd))}",
        )  # fmt: skip
    K_x = np.linalg.inv(margin)
    K_x = 0.5 * (K_x + K_x.T)
    N_d = np.eye(n) - np.linalg.pinv(J) @ J if redundant else np.zeros((n, n))
    N_d = 0.5 * (N_d + N_d.T)
    M_slow = rb.mass_matrix(q) + lj * robot.K
    D_n = N_d @ double_diagonal_damping(M_slow, k_n * np.eye(n), zeta) @ N_d if redundant else np.zeros((n, n))
    return CartesianImpedanceGains(
        joints=robot.joints, frame=frame, stiffness=K_cmd, K_x=K_x, nullspace_stiffness=k_n, N_d=N_d,
        D_n=0.5 * (D_n + D_n.T), damping_ratio=zeta, q_d=np.asarray(q, dtype=float).copy(), p_d=p_d, R_d=R_d,
        lambda_J=lj, model={"name": robot.name, "fingerprint": robot.fingerprint},
        design={"rule": "Cartesian impedance, the joint elasticity compensated at q_d", "axes": axes},
    )  # fmt: skip
