"""MIMO design by modal decoupling, and the SISO baseline (Sec. III, eq. 22-29 in [LeTien2007]).

MIMO, per joint group ``i`` (a single joint is a group of one):

1. torque feedback shapes the motor inertia to ``lambda_J K_i`` (eq. 22,
   :mod:`~flexjoint.design.torque_shaping`);
2. ``M_i`` is taken at the design configuration (for a constant-inertia model, ``M``
   itself; see :func:`design_configuration`);
3. double diagonalisation ``K_i = Q_i Q_i^T``, ``M_i = Q_i M_Q,i Q_i^T`` (eq. 24);
4. each mode gets ``k_P, k_D, k_T, k_S`` (eq. 27) for the normalised two-mass system
   (eq. 25), with its modal damping ``lambda_D,j = (Q_i^-1 D_i Q_i^-T)_jj``: exactly the
   paper's ``lambda_D`` when ``D_i = lambda_D K_i``, the classical modal-damping
   approximation otherwise (the design reports the neglected part);
5. back to link coordinates, ``K_X,i = Q_i diag(k_X) Q_i^T`` (eq. 29).

Modes are numbered by group, then by ascending ``M_Q`` (stiffest, fastest mode first).

SISO (the paper's experiment): every joint is designed alone from the diagonal
entries ``K_jj, D_jj, J_jj, M_jj`` with the same per-mode methods, giving diagonal
gains; its control law also uses only those diagonals.

Per-mode methods, exactly one of:

* ``poles``: one list of four poles [rad/s] per mode, placed in closed form;
* ``bandwidth_hz`` and ``damping_ratio``: a double pole pair at ``2 pi f`` with damping
  ratio ``zeta`` per mode (scalars apply to every mode; ``damping`` is the deprecated
  name of ``damping_ratio``). Defaults, and the default
  design: ``zeta = 1`` and ``f`` the mode's own natural frequency with the motor held,
  ``1 / (2 pi sqrt(M_Q))``, i.e. a fourfold real pole at ``-1/sqrt(M_Q)``. The closed
  loop is then as fast as the joint's own elasticity allows without positive joint
  stiffness being fed back away: much faster poles of a soft mode need
  ``1 + k_T < 0`` (the shaped joint stiffness ``K + K_T`` loses positive definiteness,
  which the Lyapunov proof of Sec. IV needs), and critically damped poles keep the
  torque-derivative gain ``k_S`` near ``-lambda_D (2 + k_T)``, where the proof's
  damping condition wants it (see :mod:`flexjoint.stability`);
* ``lqr``: ``{"Q": 4 weights or 4x4, "R": r}`` for every mode, or a list of those;
* ``modal_gains``: explicit ``[k_P, k_D, k_T, k_S]`` per mode.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .._checks import FloatArray, as_vector
from ..errors import ControllabilityError, DesignError
from ..model.modal import double_diagonalize, locked_hz
from ..model.robot import FlexibleJointRobot
from .gains import Gains, GroupDesign, ModeDesign
from .mode_gains import (
    ComplexArray,
    ModeGains,
    bandwidth_poles,
    check_poles,
    deprecated_damping,
    lqr_mode,
    mode_poles,
    place_mode,
)
from .torque_shaping import check_lambda_J, default_lambda_J

__all__ = ["DEFAULT_DAMPING", "DEFAULT_DAMPING_RATIO", "design_configuration", "design_mimo", "design_siso"]

#: Default damping ratio of the bandwidth rule.
DEFAULT_DAMPING_RATIO = 1.0
#: Earlier name of :data:`DEFAULT_DAMPING_RATIO`.
DEFAULT_DAMPING = DEFAULT_DAMPING_RATIO


@dataclass(frozen=True)
class _Problem:
    """The linear design data of one group (eq. 21)."""

    joints: tuple[str, ...]
    indices: tuple[int, ...]
    K: FloatArray
    D: FloatArray
    J: FloatArray
    M: FloatArray


def _design_inertia(robot: FlexibleJointRobot, q: object | None) -> tuple[FloatArray | None, list[FloatArray]]:
    """Each group's inertia block for the design, and the one configuration if there is one.

    With ``q`` given, or a constant ``M``: every block at that configuration. Otherwise
    each group's block at its own worst case (:attr:`FlexibleJointRobot.worst_case`,
    searched once per robot).
    """
    if q is not None or robot.rigid_body.constant_inertia:
        qv = design_configuration(robot, q)
        M = robot.mass_matrix(qv)
        return qv, [robot.block(M, gi) for gi in range(len(robot.groups))]
    return None, [robot.block(robot.mass_matrix(wc.q), wc.group) for wc in robot.worst_case]


def design_configuration(robot: FlexibleJointRobot, q: object | None = None) -> FloatArray:
    """The configuration [rad], shape ``(n,)``, at which ``M`` is taken for the design.

    A given ``q`` is used as it is. Otherwise, for a constant ``M`` (the rigid body's
    ``constant_inertia``) the robot's operating point (``home``, else zeros) is returned; a configuration-dependent
    model has no single design configuration (each group is designed at its own worst
    case, see :mod:`~flexjoint.design.worst_case`) and this raises.
    """
    if q is not None:
        return as_vector(q, "q", robot.n)
    if robot.rigid_body.constant_inertia:
        return robot.operating_point
    raise DesignError("q", "a design configuration for a configuration-dependent mass matrix", "none given")


def _per_mode(value: Any, n_modes: int, name: str) -> list[Any]:
    """Broadcast a scalar (or a mapping) to every mode, or check a per-mode list."""
    if value is None or isinstance(value, (numbers.Real, Mapping)):  # numbers.Real: numpy scalars too
        return [value] * n_modes
    seq = list(value)
    if len(seq) != n_modes:
        raise DesignError(name, f"one value per mode ({n_modes} modes)", f"{len(seq)} values")
    return seq


_ModeDesigner = Callable[[int, float, float, float], tuple[ModeGains, "ComplexArray | None"]]


def _mode_rule(
    n_modes: int,
    poles: Sequence[Sequence[complex]] | None,
    bandwidth_hz: float | Sequence[float] | None,
    damping_ratio: float | Sequence[float] | None,
    lqr: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None,
    modal_gains: Sequence[Sequence[float]] | None,
) -> tuple[dict[str, Any], _ModeDesigner]:
    """Validate the per-mode method; return its record (``Gains.design``) and ``f(mode, M_Q, lambda_J, lambda_D)``."""
    chosen = [k for k, v in (("poles", poles), ("lqr", lqr), ("modal_gains", modal_gains)) if v is not None]
    if bandwidth_hz is not None or damping_ratio is not None:
        chosen.append("bandwidth_hz/damping_ratio")
    if len(chosen) > 1:
        raise DesignError("design options", "one per-mode method", f"{' and '.join(chosen)} together")

    if poles is not None:
        pole_list = list(poles)
        if len(pole_list) != n_modes:
            raise DesignError(
                "poles", f"one list of four poles per mode ({n_modes} modes)", f"{len(pole_list)} list(s)"
            )
        checked = [check_poles(pm, where=f"poles[{i}]") for i, pm in enumerate(pole_list)]
        record: dict[str, Any] = {"rule": "poles", "poles": [[[z.real, z.imag] for z in pm] for pm in checked]}
        return record, lambda i, m, lj, d: (place_mode(m, lj, d, checked[i]), checked[i])

    if lqr is not None:
        weights = _per_mode(lqr, n_modes, "lqr")
        try:
            parsed = [(np.asarray(w["Q"], dtype=float), float(w["R"])) for w in weights]
        except (KeyError, TypeError, ValueError) as exc:
            raise DesignError("lqr", "a mapping {'Q': 4 weights or 4x4, 'R': number} per mode", repr(exc)) from None
        record = {"rule": "lqr", "lqr": [{"Q": Qw.tolist(), "R": R} for Qw, R in parsed]}
        return record, lambda i, m, lj, d: (lqr_mode(m, lj, d, *parsed[i]), None)

    if modal_gains is not None:
        mg = list(modal_gains)
        if len(mg) != n_modes:
            raise DesignError("modal_gains", f"[k_P, k_D, k_T, k_S] per mode ({n_modes} modes)", f"{len(mg)} entries")
        rows = [as_vector(g, f"modal_gains[{i}]", 4) for i, g in enumerate(mg)]
        record = {"rule": "modal_gains", "modal_gains": [r.tolist() for r in rows]}
        return record, lambda i, m, lj, d: (ModeGains(*(float(v) for v in rows[i])), None)

    zeta = DEFAULT_DAMPING_RATIO if damping_ratio is None else damping_ratio
    bws = _per_mode(bandwidth_hz, n_modes, "bandwidth_hz")
    zetas = _per_mode(zeta, n_modes, "damping_ratio")
    record = {"rule": "bandwidth", "bandwidth_hz": bandwidth_hz, "damping_ratio": zeta}

    def by_bandwidth(i: int, m: float, lj: float, d: float) -> tuple[ModeGains, ComplexArray]:
        f = locked_hz(m) if bws[i] is None else float(bws[i])
        p = bandwidth_poles(f, float(zetas[i]))
        return place_mode(m, lj, d, p), p

    return record, by_bandwidth


def _design(
    robot: FlexibleJointRobot,
    problems: list[_Problem],
    method: str,
    q: FloatArray | None,
    poles: Sequence[Sequence[complex]] | None,
    bandwidth_hz: float | Sequence[float] | None,
    damping_ratio: float | Sequence[float] | None,
    lqr: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None,
    modal_gains: Sequence[Sequence[float]] | None,
    lambda_J: float | None,
) -> Gains:
    blocks = [(p.J, p.K) for p in problems]
    lj = default_lambda_J(blocks) if lambda_J is None else check_lambda_J(lambda_J, blocks)

    # eq. 24 per group, and the modal damping
    modal: list[tuple[FloatArray, FloatArray, FloatArray]] = []
    groups: list[GroupDesign] = []
    for p in problems:
        Q, M_Q = double_diagonalize(p.K, p.M)
        if np.any(M_Q <= 1e-12 * np.max(M_Q)):
            j = int(np.argmin(M_Q))
            raise ControllabilityError(
                f"group {list(p.joints)} mode {j + 1}",
                "a controllable mode (modal inertia M_Q > 0 relative to the group's largest)",
                f"M_Q = {M_Q[j]:.3g} s^2",
            )
        Qi = np.linalg.inv(Q)
        D_Q = Qi @ p.D @ Qi.T
        lam_fit = float(np.trace(D_Q)) / len(M_Q)
        # relative deviations, taken on D_Q scaled to its largest entry: a tiny D underflows the norm's squares
        scale = float(np.max(np.abs(D_Q)))
        D_s = D_Q / scale if scale > 0.0 else D_Q
        nrm = max(float(np.linalg.norm(D_s)), np.finfo(float).tiny)
        dev = float(np.linalg.norm(D_s - (lam_fit / scale if scale > 0.0 else 0.0) * np.eye(len(M_Q)))) / nrm
        off = float(np.linalg.norm(D_s - np.diag(np.diag(D_s)))) / nrm
        modal.append((Q, M_Q, np.diag(D_Q).copy()))
        groups.append(
            GroupDesign(
                joints=p.joints,
                indices=p.indices,
                Q=Q,
                M_Q=M_Q,
                lambda_D=lam_fit,
                damping_deviation=dev,
                modal_damping_coupling=off,
            )
        )

    n_modes = sum(len(m[1]) for m in modal)
    design, mode_design = _mode_rule(n_modes, poles, bandwidth_hz, damping_ratio, lqr, modal_gains)

    n = robot.n
    K_X = {name: np.zeros((n, n)) for name in ("K_P", "K_D", "K_T", "K_S")}
    modes: list[ModeDesign] = []
    for gi, (p, (Q, M_Q, lam_modes)) in enumerate(zip(problems, modal, strict=True)):
        k = np.zeros((4, len(M_Q)))
        for j in range(len(M_Q)):
            m, d = float(M_Q[j]), float(lam_modes[j])
            g, requested = mode_design(len(modes), m, lj, d)
            k[:, j] = g.as_array()
            modes.append(
                ModeDesign(
                    group=gi,
                    index=j,
                    joints=p.joints,
                    M_Q=m,
                    lambda_D=d,
                    k_P=g.k_P,
                    k_D=g.k_D,
                    k_T=g.k_T,
                    k_S=g.k_S,
                    poles=mode_poles(m, lj, d, g),
                    requested=None if requested is None else np.sort_complex(requested),
                    locked_hz=locked_hz(m),
                )
            )
        sel = np.ix_(p.indices, p.indices)
        for row, name in enumerate(("K_P", "K_D", "K_T", "K_S")):
            G = Q @ np.diag(k[row]) @ Q.T  # eq. 29
            K_X[name][sel] = 0.5 * (G + G.T)

    if method == "siso":
        K_c, D_c, J_c = (np.diag(np.diag(A)) for A in (robot.K, robot.D, robot.J))
    else:
        K_c, D_c, J_c = robot.K.copy(), robot.D.copy(), robot.J.copy()
    return Gains(
        joints=robot.joints,
        K_P=K_X["K_P"],
        K_D=K_X["K_D"],
        K_T=K_X["K_T"],
        K_S=K_X["K_S"],
        lambda_J=lj,
        method=method,
        design=design,
        K_c=K_c,
        D_c=D_c,
        J_c=J_c,
        groups=groups,
        modes=modes,
        configuration=None if q is None else q.copy(),
        model={"name": robot.name, "fingerprint": robot.fingerprint},
    )


def design_mimo(
    robot: FlexibleJointRobot,
    *,
    poles: Sequence[Sequence[complex]] | None = None,
    bandwidth_hz: float | Sequence[float] | None = None,
    damping_ratio: float | Sequence[float] | None = None,
    lqr: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None = None,
    modal_gains: Sequence[Sequence[float]] | None = None,
    lambda_J: float | None = None,
    q: object | None = None,
    coupled: bool = False,
    damping: float | Sequence[float] | None = None,
) -> Gains:
    """Design the MIMO controller of [LeTien2007] by modal decoupling (see module doc).

    Parameters
    ----------
    robot
        The plant.
    poles
        One list of four closed-loop poles [rad/s] per mode, in mode order.
    bandwidth_hz, damping_ratio
        The bandwidth rule: bandwidth [Hz] and damping ratio ``zeta`` [-], scalars or one value per
        mode (default each mode's locked natural frequency and :data:`DEFAULT_DAMPING_RATIO`).
    lqr
        LQR weights, ``{"Q": ..., "R": ...}`` for all modes or a list per mode.
    modal_gains
        Explicit ``[k_P, k_D, k_T, k_S]`` per mode.
    lambda_J
        Shaped inertia factor [s^2]; default half the smallest eigenvalue of ``K^-1 J``.
    q
        Configuration [rad] where ``M`` is taken (see :func:`design_configuration`).
    coupled
        Decouple all joints together (one problem of size ``n``) with the full ``M(q)`` at
        ``q`` (default the robot's operating point: ``home``, else zeros): the modes then take the
        inertial coupling between groups into account at that configuration, which the per-group
        design (each group's block of ``M``) ignores. The gains are full ``(n, n)`` matrices.
    damping
        Deprecated name of ``damping_ratio`` (a :class:`DeprecationWarning`).

    Returns
    -------
    Gains
        Symmetric ``K_P, K_D, K_T, K_S``, block-diagonal by group (full with ``coupled``), with all design data.

    Raises
    ------
    DesignError
        For poles that are not four per mode, not stable or not conjugate-closed, a
        ``lambda_J`` that makes the shaped inertia not positive definite, or
        conflicting options.
    ControllabilityError
        For a mode with vanishing modal inertia.

    Examples
    --------
    >>> import numpy as np
    >>> import flexjoint as fj
    >>> robot = fj.load_model("testbed-45")
    >>> gains = fj.design_mimo(robot)
    >>> gains.method, gains.joints, f"{gains.lambda_J:.3g}"  # lambda_J [s^2]
    ('mimo', ('j4', 'j5'), '3.94e-05')
    >>> for mode in gains.modes:  # four poles per mode, at its locked-motor natural frequency by default
    ...     print(f"locked {mode.locked_hz:.1f} Hz, poles at {np.abs(mode.poles).mean() / (2 * np.pi):.1f} Hz")
    locked 112.7 Hz, poles at 112.7 Hz
    locked 10.0 Hz, poles at 10.0 Hz
    >>> gains.K_P.shape  # full matrices in link coordinates: the coupling is fed back
    (2, 2)
    """
    damping_ratio = deprecated_damping(damping_ratio, damping, "design_mimo")
    if coupled:
        q0 = robot.operating_point if q is None else as_vector(q, "q", robot.n)
        whole = _Problem(robot.joints, tuple(range(robot.n)), robot.K, robot.D, robot.J, robot.mass_matrix(q0))
        g = _design(robot, [whole], "mimo", q0, poles, bandwidth_hz, damping_ratio, lqr, modal_gains, lambda_J)
        return replace(g, design={**g.design, "coupled": True})
    qv, blocks = _design_inertia(robot, q)
    problems = [
        _Problem(g.joints, g.indices, g.stiffness, g.damping, robot.block(robot.J, gi), blocks[gi])
        for gi, g in enumerate(robot.groups)
    ]
    return _design(robot, problems, "mimo", qv, poles, bandwidth_hz, damping_ratio, lqr, modal_gains, lambda_J)


def design_siso(
    robot: FlexibleJointRobot,
    *,
    poles: Sequence[Sequence[complex]] | None = None,
    bandwidth_hz: float | Sequence[float] | None = None,
    damping_ratio: float | Sequence[float] | None = None,
    lqr: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None = None,
    modal_gains: Sequence[Sequence[float]] | None = None,
    lambda_J: float | None = None,
    q: object | None = None,
    damping: float | Sequence[float] | None = None,
) -> Gains:
    """Design the SISO baseline: each joint alone from the diagonals of ``K, D, J, M``.

    Same options as :func:`design_mimo`; here every joint is one mode, in link order.
    The gains are diagonal, and the control law uses the diagonal model as well.

    Parameters
    ----------
    robot
        The plant.
    poles
        One list of four closed-loop poles [rad/s] per joint, in link order.
    bandwidth_hz, damping_ratio
        The bandwidth rule: bandwidth [Hz] and damping ratio ``zeta`` [-], scalars or one value per
        joint (default each joint's locked natural frequency on its diagonal model and
        :data:`DEFAULT_DAMPING_RATIO`).
    lqr
        LQR weights, ``{"Q": ..., "R": ...}`` for all joints or a list per joint.
    modal_gains
        Explicit ``[k_P, k_D, k_T, k_S]`` per joint.
    lambda_J
        Shaped inertia factor [s^2]; default half the smallest eigenvalue of ``K^-1 J`` of the
        diagonal model.
    q
        Configuration [rad] where the diagonal of ``M`` is taken (see :func:`design_configuration`).
    damping
        Deprecated name of ``damping_ratio`` (a :class:`DeprecationWarning`).

    Returns
    -------
    Gains
        Diagonal ``K_P, K_D, K_T, K_S`` and the diagonal controller model.

    Raises
    ------
    DesignError, ControllabilityError
        As :func:`design_mimo`.

    Examples
    --------
    >>> import flexjoint as fj
    >>> robot = fj.load_model("testbed-45")
    >>> gains = fj.design_siso(robot)
    >>> gains.method, gains.K_c.tolist()  # the controller's model of K [N m/rad]: diagonal, blind to the coupling
    ('siso', [[2976.0, 0.0], [0.0, 2815.0]])
    >>> cert = fj.certify(robot, gains)  # so the paper's proof does not apply on the coupled test-bed
    >>> cert.certified, cert.paper_proof_applies
    (False, False)
    """
    damping_ratio = deprecated_damping(damping_ratio, damping, "design_siso")
    qv, blocks = _design_inertia(robot, q)
    M_diag = np.zeros(robot.n)
    for gi, g in enumerate(robot.groups):
        M_diag[list(g.indices)] = np.diag(blocks[gi])
    problems = [
        _Problem(
            (name,),
            (i,),
            robot.K[i : i + 1, i : i + 1].copy(),
            robot.D[i : i + 1, i : i + 1].copy(),
            robot.J[i : i + 1, i : i + 1].copy(),
            M_diag[i : i + 1].reshape(1, 1),
        )
        for i, name in enumerate(robot.joints)
    ]
    return _design(robot, problems, "siso", qv, poles, bandwidth_hz, damping_ratio, lqr, modal_gains, lambda_J)
