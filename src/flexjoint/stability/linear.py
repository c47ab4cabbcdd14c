"""The closed loop linearised at the desired rest position (link coordinates).

State ``x = [theta, dtheta, q, dq]``, shape ``(4n,)``, as deviations from the
equilibrium. The plant is eq. 17 and 31-32 with ``M = M(q_d)``, the Coriolis terms
vanishing at rest and gravity linearised, ``g(q) ~ g(q_d) + G (q - q_d)`` with
``G = dg/dq(q_d)``. The controller is the full law as it runs: torque feedback (eq. 22)
and eq. 33, both with the gains' own controller model ``(K_c, D_c, J_c)``, so that
the SISO baseline is analysed with the diagonal model it really uses.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._blocks import block_pattern, joint_components, states_of
from .._checks import FloatArray, as_vector
from ..design.gains import Gains
from ..errors import ValidationError
from ..model.robot import FlexibleJointRobot

__all__ = [
    "DAMPING_WARNING",
    "MODE_SHARE",
    "WORST_CASE_OF",
    "LeastDamped",
    "closed_loop_eigenvalues",
    "closed_loop_matrix",
    "joints_of_mode",
    "least_damped",
    "mode_joints",
]

#: Damping ratio below which a mode of the linearised loop is reported as poorly damped.
DAMPING_WARNING = 0.3
#: The share of a mode's position amplitude (:func:`joints_of_mode`) that the joints named for it hold together.
MODE_SHARE = 0.8
#: How :func:`least_damped` names a group's worst case (``LeastDamped.where``), before the group's joints.
WORST_CASE_OF = "the worst case of group "


def closed_loop_matrix(
    robot: FlexibleJointRobot, gains: Gains, q_d: object | None = None, *, gravity: bool = True
) -> FloatArray:
    """System matrix ``A_cl`` of the linearised closed loop, shape ``(4n, 4n)``.

    Parameters
    ----------
    robot, gains
        Plant and controller.
    q_d
        Desired link position [rad], shape ``(n,)``; default the robot's operating point (``home``, else
        zeros).
    gravity
        Include the gravity stiffness ``G = dg/dq(q_d)``; ``False`` gives the design model.
    """
    n = robot.n
    qd = robot.operating_point if q_d is None else as_vector(q_d, "q_d", n)
    K, D, J = robot.K, robot.D, robot.J
    M = robot.mass_matrix(qd)
    G = robot.rigid_body.gravity_jacobian(qd) if gravity else np.zeros((n, n))
    K_c, D_c, J_c = gains.controller_model(K, D, J)
    Kc_inv = np.linalg.inv(K_c)
    A = J_c @ np.linalg.inv(gains.lambda_J * K_c)
    eye = np.eye(n)
    # an overflow leaves infinities in A_cl, which closed_loop_eigenvalues names: no numpy warning on the way
    with np.errstate(over="ignore", invalid="ignore"):
        # u = U_th theta + U_dth dtheta + U_De Delta + U_dDe dDelta (eq. 22, 33)
        U_th = -A @ gains.K_P
        U_dth = -A @ gains.K_D
        U_De = -(A @ gains.K_T @ Kc_inv @ K) + (eye - A) @ K
        U_dDe = -(A @ gains.K_S @ Kc_inv @ K) + (eye - A) @ D_c @ Kc_inv @ K
        Ji, Mi = np.linalg.inv(J), np.linalg.inv(M)
        # J thdd = u - K Delta - D dDelta;  M qdd = K Delta + D dDelta - G q
        P_De = U_De - K  # on Delta
        P_dDe = U_dDe - D
        Acl = np.zeros((4 * n, 4 * n))
        th, dth, q, dq = (slice(i * n, (i + 1) * n) for i in range(4))
        Acl[th, dth] = eye
        Acl[q, dq] = eye
        Acl[dth, th] = Ji @ (U_th + P_De)
        Acl[dth, dth] = Ji @ (U_dth + P_dDe)
        Acl[dth, q] = -Ji @ P_De
        Acl[dth, dq] = -Ji @ P_dDe
        Acl[dq, th] = Mi @ K
        Acl[dq, dth] = Mi @ D
        Acl[dq, q] = -Mi @ (K + G)
        Acl[dq, dq] = -Mi @ D
    return Acl


def closed_loop_eigenvalues(
    robot: FlexibleJointRobot, gains: Gains, q_d: object | None = None, *, gravity: bool = True
) -> NDArray[np.complex128]:
    """Eigenvalues [rad/s] of :func:`closed_loop_matrix`, sorted, shape ``(4n,)``.

    Parameters
    ----------
    robot, gains
        Plant and controller.
    q_d
        Desired link position [rad] of the linearisation, shape ``(n,)``; default the robot's operating
        point (``home``, else zeros).
    gravity
        Include the gravity stiffness ``G = dg/dq(q_d)``; ``False`` gives the design model.

    Raises
    ------
    ValidationError
        When the closed-loop matrix has a non-finite entry (gains or a ``lambda_J`` that overflow it).

    Examples
    --------
    >>> import numpy as np
    >>> import flexjoint as fj
    >>> robot = fj.load_model("testbed-45")
    >>> ev = fj.closed_loop_eigenvalues(robot, fj.design_mimo(robot))
    >>> ev.shape, bool(np.all(ev.real < 0))
    ((8,), True)
    >>> sorted({round(float(abs(e)) / (2 * np.pi), 1) for e in ev})  # natural frequencies [Hz]
    [8.1, 12.5, 109.2, 116.2]
    """
    A = closed_loop_matrix(robot, gains, q_d, gravity=gravity)
    return np.sort_complex(_eigenvalues(A, robot.n))


def _check_finite(A_cl: FloatArray) -> None:
    """A closed loop with a non-finite entry is refused, naming the gains (eig would stop on it)."""
    if not np.all(np.isfinite(A_cl)):
        raise ValidationError(
            "gains", "gains whose linearised closed loop has finite entries",
            "entries beyond the float range (the gains, lambda_J or the model's numbers overflow it)",
        )  # fmt: skip


def _state_blocks(A_cl: FloatArray, n: int) -> list[NDArray[np.intp]]:
    """The state indices of each block of joints the loop couples (:mod:`flexjoint._blocks`): a robot of many
    uncoupled joints is solved as many small problems instead of one large one."""
    _check_finite(A_cl)
    return [states_of(joints, n, 4) for joints in joint_components(block_pattern(A_cl, n))]


def _solve(what: str, solver: Any, A: FloatArray) -> Any:
    """``solver(A)`` (``np.linalg.eigvals`` or ``eig``), its failure named with the gains."""
    try:
        return solver(A)
    except np.linalg.LinAlgError:
        raise ValidationError("gains", f"gains whose linearised closed loop has {what}",
                              "a matrix on which the eigenvalue solver does not converge") from None  # fmt: skip


def _eigenvalues(A_cl: FloatArray, n: int) -> NDArray[np.complex128]:
    """``eig(A_cl)``, block by block, unsorted."""
    blocks = _state_blocks(A_cl, n)
    if len(blocks) == 1:
        return np.asarray(_solve("eigenvalues", np.linalg.eigvals, A_cl), dtype=complex)
    return np.concatenate([np.asarray(_solve("eigenvalues", np.linalg.eigvals, A_cl[np.ix_(st, st)]), dtype=complex)
                           for st in blocks])  # fmt: skip


def _modes(robot: FlexibleJointRobot, A_cl: FloatArray) -> tuple[NDArray[np.complex128], list[tuple[str, ...]]]:
    """The eigenvalues of ``A_cl``, sorted as :func:`closed_loop_eigenvalues` sorts them, and the joints each
    mode mostly moves (:func:`joints_of_mode` of its eigenvector)."""
    n = robot.n
    values, names = [], []
    for st in _state_blocks(A_cl, n):
        w, V = _solve("eigenvectors", np.linalg.eig, A_cl[np.ix_(st, st)])
        for k in range(w.shape[0]):
            v = np.zeros(4 * n, dtype=complex)
            v[st] = V[:, k]
            names.append(joints_of_mode(robot, v))
        values.append(w)
    ev = np.concatenate(values)
    order = np.lexsort((ev.imag, ev.real))  # np.sort_complex's order: real part, then imaginary part
    return ev[order], [names[i] for i in order]


def joints_of_mode(robot: FlexibleJointRobot, v: NDArray[np.complex128], share: float = MODE_SHARE) -> tuple[str, ...]:
    """The joints a mode of the closed loop mostly moves, from its eigenvector ``v``, shape ``(4n,)``.

    The state is ``[theta, dtheta, q, dq]``; joint ``j`` takes the share
    ``(|v_theta,j|^2 + |v_q,j|^2) / sum_k (|v_theta,k|^2 + |v_q,k|^2)`` of the mode's position amplitude (motor
    and link positions, both in link coordinates [rad]). The joints named are the fewest whose shares add up to
    ``share``, largest first, in link order.

    Examples
    --------
    >>> import numpy as np
    >>> import flexjoint as fj
    >>> robot = fj.load_model("testbed-45")
    >>> joints_of_mode(robot, np.array([0, 0, 0, 0, 0.1, 1.0, 0, 0], dtype=complex))  # q_j5 alone, q_j4 a little
    ('j5',)
    """
    n = robot.n
    a = np.asarray(v, dtype=complex).reshape(4, n)
    weight = np.abs(a[0]) ** 2 + np.abs(a[2]) ** 2
    total = float(np.sum(weight))
    if not np.isfinite(total) or total <= 0.0:  # a mode of velocities only: no position to name
        return ()
    order = np.argsort(-weight, kind="stable")
    taken = int(np.searchsorted(np.cumsum(weight[order]) / total, share - 1e-12)) + 1
    return tuple(robot.joints[i] for i in sorted(order[:taken].tolist()))


def mode_joints(
    robot: FlexibleJointRobot, gains: Gains, q_d: object | None = None, *, gravity: bool = True
) -> list[tuple[str, ...]]:
    """The joints each mode of the linearised closed loop mostly moves (:func:`joints_of_mode`), one entry per
    eigenvalue of :func:`closed_loop_eigenvalues` ``(robot, gains, q_d, gravity=gravity)``, in its order.

    Parameters
    ----------
    robot, gains
        Plant and controller.
    q_d
        Desired link position [rad] of the linearisation, shape ``(n,)``; default the robot's operating
        point (``home``, else zeros).
    gravity
        Include the gravity stiffness ``G = dg/dq(q_d)``.

    Examples
    --------
    >>> import flexjoint as fj
    >>> robot = fj.load_model("testbed-45")
    >>> mode_joints(robot, fj.design_mimo(robot))[::2]  # one of each pair: the fast modes move light link 5
    [('j5',), ('j5',), ('j4',), ('j4',)]
    """
    A_cl = closed_loop_matrix(robot, gains, q_d, gravity=gravity)
    ev = np.sort_complex(_eigenvalues(A_cl, robot.n))
    w, names = _modes(robot, A_cl)
    free = list(range(w.shape[0]))
    out = []
    for e in ev:  # each eigenvalue's own mode (eig and eigvals may differ in the last bits, and order ties apart)
        k = min(free, key=lambda i: abs(w[i] - e))
        free.remove(k)
        out.append(names[k])
    return out


@dataclass(frozen=True)
class LeastDamped:
    """The least-damped mode of the loop linearised at one configuration.

    Attributes
    ----------
    q : numpy.ndarray, shape (n,)
        The configuration [rad].
    where : str
        What the configuration is (``"q_d"``, ``"worst case of group [j4, j5]"``, ...).
    eigenvalue : complex
        [rad/s].
    frequency_hz : float
        ``|eig| / 2 pi`` [Hz].
    damping_ratio : float
        ``-Re(eig) / |eig|`` [-].
    joints : tuple of str
        The joints the mode mostly moves (:func:`joints_of_mode`), in link order.
    """

    q: FloatArray
    where: str
    eigenvalue: complex
    frequency_hz: float
    damping_ratio: float
    joints: tuple[str, ...] = ()

    @property
    def poorly_damped(self) -> bool:
        """Below :data:`DAMPING_WARNING`."""
        return self.damping_ratio < DAMPING_WARNING

    def to_dict(self) -> dict[str, object]:
        """JSON content."""
        return {
            "where": self.where,
            "q": [float(v) for v in self.q],
            "eigenvalue": [float(self.eigenvalue.real), float(self.eigenvalue.imag)],
            "frequency_hz": self.frequency_hz,
            "damping_ratio": self.damping_ratio,
            "poorly_damped": self.poorly_damped,
            "joints": list(self.joints),
        }

    def sentence(self) -> str:
        """One line: the mode, its damping, where, and the joints it mostly moves."""
        flag = f" (below {DAMPING_WARNING:g})" if self.poorly_damped else ""
        moves = f", mostly moves [{', '.join(self.joints)}]" if self.joints else ""
        return (
            f"least-damped mode at {self.where}: {self.frequency_hz:.4g} Hz, damping ratio "
            f"{self.damping_ratio:.3f}{flag}{moves}"
        )


def least_damped(robot: FlexibleJointRobot, gains: Gains, q_d: object | None = None) -> list[LeastDamped]:
    """The least-damped mode of the loop linearised (gravity included) where the design and certificate look.

    At ``q_d`` (default the operating point: where the certificate linearises) and, for a configuration-dependent
    ``M(q)``, at each group's worst case (where the design takes its inertia). The per-group design
    sees one group's block of ``M``; the inertial coupling between groups it ignores shows up here.
    Each names the joints its mode mostly moves (:func:`joints_of_mode`).

    Parameters
    ----------
    robot, gains
        Plant and controller.
    q_d
        Desired link position [rad], shape ``(n,)``; default the robot's operating point (``home``, else
        zeros).
    """
    n = robot.n
    qd = robot.operating_point if q_d is None else as_vector(q_d, "q_d", n)
    places: list[tuple[str, FloatArray]] = [("q_d", qd)]
    if not robot.rigid_body.constant_inertia:
        for wc in robot.worst_case:
            places.append((f"{WORST_CASE_OF}[{', '.join(robot.groups[wc.group].joints)}]", wc.q))
    out = []
    for where, q in places:
        A_cl = closed_loop_matrix(robot, gains, q, gravity=True)
        ev = np.sort_complex(_eigenvalues(A_cl, n))
        mag = np.maximum(np.abs(ev), np.finfo(float).tiny)
        zeta = -ev.real / mag
        i = int(np.argmin(zeta))
        hz = float(mag[i] / (2 * np.pi))
        w, names = _modes(robot, A_cl)
        joints = names[int(np.argmin(np.abs(w - ev[i])))]
        out.append(LeastDamped(np.asarray(q, dtype=float), where, complex(ev[i]), hz, float(zeta[i]), joints))
    return out
