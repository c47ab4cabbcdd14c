"""Joint impedance on the torque-feedback structure, the joint elasticity compensated (docs/impedance.md).

The arm should behave like a spring of stiffness ``K_d`` [N m/rad] about a set point ``q_d`` at its links,
with damping ratio ``zeta``, while the law reads only the motors and the torque sensors (the passivity-based
framework of [AlbuSchaeffer2007]_ and [Ott2008]_). In link coordinates (``theta = T theta_m``, ``J`` the motor
inertia reflected through the transmission ``T``, ``G = dg/dq``)::

    q_bar(theta):   K (theta - q_bar) = g(q_bar)            the static link position of a motor position
    w = -P^T K_q (q_bar - q_d) - D_theta dtheta + g(q_bar),  P = d q_bar / d theta = (K + G(q_bar))^-1 K
    u = A w + (I - A)(tau + D K^-1 dtau),  A = J (lambda_J K)^-1                  (torque feedback, eq. 22)
    u_m = T^T u                                                                     (eq. 19)

The torque feedback shapes the motor inertia to ``J_theta = lambda_J K``; the outer law is the gradient of
the controller potential ``V(q_bar) = 1/2 (q_bar - q_d)^T K_q (q_bar - q_d)`` taken through ``q_bar(theta)``,
plus the gravity of the static link position and a damping on the motor velocity.

**Static stiffness.** At rest under an external link torque ``tau_ext``, linearised about ``q_d``: ``tau_ext =
K_q dq_bar`` and ``dq = dq_bar + (K + G)^-1 K_q dq_bar``: the arm's compliance is the controller's in series
with the joints' own, ``K_q^-1 + (K + G)^-1``. The commanded stiffness is reached with the joint elasticity
(and the gravity gradient at ``q_d``) compensated::

    K_q = (K_d^-1 - (K + G(q_d))^-1)^-1

which needs ``K_d < K + G(q_d)`` (no controller makes the arm stiffer than its joints).

**Damping.** ``D_theta`` by double diagonalisation of the slow modes at ``q_d``, where link and motor move
together against ``K_d``: ``M(q_d) + J_theta = Q Q^T``, ``K_d = Q diag(k_i) Q^T``, ``D_theta = Q diag(2 zeta
sqrt(k_i)) Q^T``. It is constant (configuration independent), so the law stays passive for any pose.

.. [AlbuSchaeffer2007] A. Albu-Schaeffer, C. Ott, G. Hirzinger, "A unified passivity-based control framework
   for position, torque and impedance control of flexible joint robots", IJRR 26(1), 2007.
.. [Ott2008] C. Ott, A. Albu-Schaeffer, A. Kugi, G. Hirzinger, "On the passivity-based impedance control of
   flexible joint robots", IEEE T-RO 24(2), 2008.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg

from .._checks import FloatArray, as_array, as_matrix, as_vector, check_positive_definite
from ..errors import DesignError, ModelFileError, ValidationError
from ..model.robot import FlexibleJointRobot
from .torque_shaping import check_lambda_J, default_lambda_J, group_blocks

__all__ = ["DEFAULT_IMPEDANCE_DAMPING_RATIO", "IMPEDANCE_KIND", "ImpedanceGains", "design_joint_impedance",
           "double_diagonal_damping", "static_compliance"]  # fmt: skip

#: The damping ratio of the slow modes when none is asked for [-]
DEFAULT_IMPEDANCE_DAMPING_RATIO = 0.7
#: ``kind`` of a joint impedance file (the state-feedback gains files have none)
IMPEDANCE_KIND = "joint_impedance"
_UNITS = {"stiffness": "N m/rad", "K_q": "N m/rad", "D_theta": "N m s/rad", "q_d": "rad", "lambda_J": "s^2"}


@dataclass(frozen=True, eq=False)
class ImpedanceGains:
    """A joint impedance controller (module doc), in link coordinates.

    Attributes
    ----------
    joints : tuple of str
        The joints, in the model's order.
    stiffness : numpy.ndarray, shape (n, n)
        ``K_d`` [N m/rad]: the commanded static stiffness at the links.
    K_q : numpy.ndarray, shape (n, n)
        [N m/rad]: the controller's stiffness on ``q_bar``, compensated for the joint elasticity.
    D_theta : numpy.ndarray, shape (n, n)
        [N m s/rad]: the damping on the motor velocity ``dtheta``.
    damping_ratio : float
        ``zeta`` [-] of the slow modes at ``q_d``.
    q_d : numpy.ndarray, shape (n,)
        The set point [rad].
    lambda_J : float
        [s^2]: the shaped motor inertia ``J_theta = lambda_J K`` of the torque feedback (eq. 22).
    model : dict or None
        ``{"name": ..., "fingerprint": ...}`` of the model it was designed for.
    design : dict
        How it was designed: the rule in words and the slow modes' frequencies [Hz] at ``q_d``.
    """

    joints: tuple[str, ...]
    stiffness: FloatArray
    K_q: FloatArray
    D_theta: FloatArray
    damping_ratio: float
    q_d: FloatArray
    lambda_J: float
    model: dict[str, str] | None = None
    design: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)

    @property
    def method(self) -> str:
        """``"joint_impedance"`` (what a simulation's metadata records as its controller)."""
        return IMPEDANCE_KIND

    def to_dict(self) -> dict[str, Any]:
        """JSON content (``kind: joint_impedance``), matrices as lists, with their units."""
        return {
            "kind": IMPEDANCE_KIND,
            "joints": list(self.joints),
            "stiffness": self.stiffness.tolist(),
            "K_q": self.K_q.tolist(),
            "D_theta": self.D_theta.tolist(),
            "damping_ratio": float(self.damping_ratio),
            "q_d": self.q_d.tolist(),
            "lambda_J": float(self.lambda_J),
            "units": _UNITS,
            "model": None if self.model is None else dict(self.model),
            "design": dict(self.design),
        }

    def save(self, path: str | Path) -> Path:
        """Write the controller as JSON, atomically (:mod:`flexjoint._output`).

        Parameters
        ----------
        path
            The JSON file to write (the content of :meth:`to_dict`), its parent folders made as needed.

        Returns
        -------
        pathlib.Path
            The file written.
        """
        from .._output import check_output, json_text, write_text

        return write_text(check_output(path, "path"), json_text(self.to_dict(), "impedance"))

    @classmethod
    def from_dict(cls, data: Any, source: str = "<dict>", n: int | None = None) -> ImpedanceGains:
        """Read a controller from its JSON content.

        Parameters
        ----------
        data
            The JSON content (:meth:`to_dict`).
        source
            What ``data`` came from (a file name), for the messages.
        n
            The model's number of joints, to check the sizes; default the file's own.

        Raises
        ------
        ModelFileError
            Naming ``source`` and the key: another kind of file, a missing key, a matrix that is not
            symmetric positive definite, a bad ``lambda_J`` or damping ratio.
        """
        if not isinstance(data, dict) or data.get("kind") != IMPEDANCE_KIND:
            raise ModelFileError(source, "kind", f"expected {IMPEDANCE_KIND!r}")
        joints = data.get("joints")
        if not isinstance(joints, list) or not joints or not all(isinstance(j, str) for j in joints):
            raise ModelFileError(source, "joints", "expected a list of joint names")
        size = len(joints) if n is None else n
        if len(joints) != size:
            raise ModelFileError(source, "joints", f"expected {size} joints, got {len(joints)}")
        values: dict[str, Any] = {}
        for key in ("stiffness", "K_q", "D_theta", "q_d", "damping_ratio", "lambda_J"):
            if key not in data:
                raise ModelFileError(source, key, "missing")
            try:
                if key == "q_d":
                    values[key] = as_vector(data[key], key, size)
                elif key in ("damping_ratio", "lambda_J"):
                    value = float(as_array(data[key], key, ()))
                    values[key] = check_lambda_J(value) if key == "lambda_J" else value
                else:
                    values[key] = check_positive_definite(as_matrix(data[key], key, size), key)
            except ValidationError as exc:
                raise ModelFileError(source, key, f"expected {exc.expected}, got {exc.got}") from None
        zeta, lambda_J = values["damping_ratio"], values["lambda_J"]
        if not (np.isfinite(zeta) and 0.0 < zeta <= 10.0):
            raise ModelFileError(source, "damping_ratio", f"expected a damping ratio in (0, 10], got {zeta!r}")
        model = data.get("model")
        design = data.get("design") or {}
        return cls(tuple(joints), values["stiffness"], values["K_q"], values["D_theta"], zeta, values["q_d"],
                   lambda_J, model if isinstance(model, dict) else None,
                   design if isinstance(design, dict) else {})  # fmt: skip


def static_compliance(robot: FlexibleJointRobot, K_q: FloatArray, q: FloatArray) -> FloatArray:
    """The arm's static compliance at ``q`` [rad/(N m)], shape ``(n, n)``: ``K_q^-1 + (K + G(q))^-1``, the
    controller's in series with the joints' own (module doc).

    Parameters
    ----------
    robot
        The plant (``K``, the gravity gradient ``G = dg/dq``).
    K_q
        The controller's stiffness on ``q_bar`` [N m/rad], shape ``(n, n)``.
    q
        The configuration [rad], shape ``(n,)``.
    """
    G = robot.rigid_body.gravity_jacobian(q)
    return np.asarray(np.linalg.inv(K_q) + np.linalg.inv(robot.K + 0.5 * (G + G.T)))


def double_diagonal_damping(M: FloatArray, K: FloatArray, zeta: float) -> FloatArray:
    """``D = Q diag(2 zeta sqrt(k_i)) Q^T`` with ``M = Q Q^T`` and ``K = Q diag(k_i) Q^T`` (double diagonalisation):
    every mode of ``(M, D, K)`` damped ``zeta``. ``M`` positive definite, ``K`` positive semi-definite, both
    symmetric, shape ``(m, m)``; the result is symmetric.

    Parameters
    ----------
    M
        The inertia [kg m^2, or kg].
    K
        The stiffness [N m/rad, or N/m].
    zeta
        The damping ratio [-].
    """
    L = np.linalg.cholesky(0.5 * (M + M.T))  # M = L L^T
    L_inv = np.linalg.inv(L)
    k, U = np.linalg.eigh(L_inv @ (0.5 * (K + K.T)) @ L_inv.T)  # L^-1 K L^-T = U diag(k) U^T
    Q = L @ U  # M = Q Q^T, K = Q diag(k) Q^T
    D = (Q * (2.0 * zeta * np.sqrt(np.clip(k, 0.0, None)))) @ Q.T
    return np.asarray(0.5 * (D + D.T))


def _stiffness(robot: FlexibleJointRobot, stiffness: object) -> FloatArray:
    """``K_d`` from one value, one per joint or a matrix, checked symmetric positive definite."""
    n = robot.n
    a = as_array(stiffness, "stiffness")
    if a.ndim == 0 or a.shape == (1,):
        a = np.full(n, float(a.reshape(-1)[0]))
    if a.ndim == 1:
        if a.shape != (n,):
            raise DesignError("stiffness", f"one value, {n} values (one per joint) or a {n} x {n} matrix [N m/rad]",
                              f"{a.shape[0]} values")  # fmt: skip
        a = np.diag(a)
    if a.shape != (n, n):
        raise DesignError("stiffness", f"a {n} x {n} matrix [N m/rad]", f"shape {a.shape}")
    try:
        return check_positive_definite(a, "stiffness")
    except ValidationError as exc:
        raise DesignError("stiffness", "a symmetric positive definite stiffness [N m/rad]", exc.got) from None


def design_joint_impedance(
    robot: FlexibleJointRobot,
    stiffness: object,
    damping_ratio: float = DEFAULT_IMPEDANCE_DAMPING_RATIO,
    *,
    q_d: object | None = None,
    lambda_J: float | None = None,
) -> ImpedanceGains:
    """A joint impedance controller whose static stiffness at the links is ``stiffness`` (module doc).

    Parameters
    ----------
    robot
        The plant.
    stiffness
        ``K_d`` [N m/rad]: one value for every joint, one per joint, or a symmetric positive definite
        ``(n, n)`` matrix; below the joints' own stiffness with the gravity gradient at ``q_d``.
    damping_ratio
        ``zeta`` [-] of the slow modes at ``q_d``, in ``(0, 10]``.
    q_d
        The set point [rad], shape ``(n,)``; default the robot's operating point (``home``, else zeros).
    lambda_J
        [s^2]: the shaped motor inertia ``lambda_J K`` (eq. 22); default that of the state-feedback design.

    Raises
    ------
    DesignError
        Naming ``stiffness`` (not positive definite, or not below ``K + G(q_d)``), ``damping_ratio`` or
        ``lambda_J``.

    Examples
    --------
    >>> import numpy as np
    >>> import flexjoint as fj
    >>> from flexjoint.design.impedance import static_compliance
    >>> robot = fj.load_model("medical-7dof")
    >>> imp = fj.design_joint_impedance(robot, 500.0)  # [N m/rad] on every joint, damping ratio 0.7
    >>> C = static_compliance(robot, imp.K_q, imp.q_d)  # the series of controller and joints [rad/(N m)]
    >>> bool(np.allclose(np.linalg.inv(C), imp.stiffness))
    True
    """
    K_d = _stiffness(robot, stiffness)
    zeta = float(damping_ratio)
    if not (np.isfinite(zeta) and 0.0 < zeta <= 10.0):
        raise DesignError("damping_ratio", "a damping ratio in (0, 10]", repr(damping_ratio))
    q = robot.operating_point if q_d is None else as_vector(q_d, "q_d", robot.n)
    robot.check_within_limits(q, "q_d")
    blocks = group_blocks(robot)
    lj = default_lambda_J(blocks) if lambda_J is None else check_lambda_J(lambda_J, blocks)
    rb = robot.rigid_body
    G = rb.gravity_jacobian(q)
    joints_stiffness = robot.K + 0.5 * (G + G.T)
    margin = np.linalg.inv(K_d) - np.linalg.inv(joints_stiffness)
    low = float(np.min(np.linalg.eigvalsh(0.5 * (margin + margin.T))))
    if not low > 0.0:
        k_joints = float(np.min(np.linalg.eigvalsh(joints_stiffness)))
        raise DesignError(
            "stiffness", f"a stiffness below the joints' own with the gravity gradient at q_d, K + dg/dq (smallest "
            f"eigenvalue {k_joints:.4g} N m/rad): no controller makes the arm stiffer than its joints",
            f"{float(np.max(np.linalg.eigvalsh(K_d))):.4g} N m/rad",
        )  # fmt: skip
    K_q = np.linalg.inv(0.5 * (margin + margin.T))
    K_q = 0.5 * (K_q + K_q.T)
    # damping: double diagonalisation of the slow modes (link and motor together) against K_d
    M_slow = rb.mass_matrix(q) + lj * robot.K
    D_theta = double_diagonal_damping(M_slow, K_d, zeta)
    k = scipy.linalg.eigh(K_d, 0.5 * (M_slow + M_slow.T), eigvals_only=True)
    return ImpedanceGains(
        joints=robot.joints, stiffness=K_d, K_q=K_q, D_theta=D_theta, damping_ratio=zeta,
        q_d=np.asarray(q, dtype=float).copy(), lambda_J=lj,
        model={"name": robot.name, "fingerprint": robot.fingerprint},
        design={"rule": "joint impedance, the joint elasticity compensated at q_d",
                "slow_mode_hz": (np.sqrt(k) / (2.0 * np.pi)).tolist()},
    )  # fmt: skip
