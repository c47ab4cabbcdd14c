"""The stability certificate: does the Lyapunov proof of [LeTien2007] apply, by how much, and if not, why.

:func:`certify` evaluates every condition of :mod:`.conditions` per joint group, the
Lipschitz constant ``alpha`` of gravity (:mod:`.lipschitz`), and the linearised
closed loop where the plant comes to rest (:mod:`.linear`; ``q_d`` when the controller runs with the plant's
model, else its own equilibrium, :mod:`.equilibrium`). The verdict:

* ``certified``: the paper's proof applies and every condition holds, so
  ``[theta_d, 0, q_d, 0]`` is globally asymptotically stable for the nonlinear robot
  (with exact friction compensation, as the paper assumes). The proof applies when the
  controller runs with the plant's own model, so that torque feedback shapes the motor
  inertia to exactly ``lambda_J K`` (eq. 22, 36), and ``W B``, ``W K_P`` are symmetric (eq. 48);
* ``locally stable only``: some condition fails, but the linearisation at the rest position is
  stable (the conditions are sufficient, not necessary);
* ``unstable``: the linearisation has an eigenvalue with non-negative real part.

Beyond the paper, the same Lyapunov function is evaluated on the *effective* loop of
a controller with another model (:mod:`.effective`): when every other condition holds
there, ``extended_certified`` is true. A SISO controller that uses its joints' own
diagonal stiffness can be covered that way although the paper's proof, written for
diagonal plants, does not apply to it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._checks import FloatArray, as_vector
from .._json import jsonable
from ..design.gains import Gains
from ..errors import ValidationError
from ..model.robot import FlexibleJointRobot
from .conditions import Condition, ConditionKind, exactness_margin, iter_conditions, matrix_conditions
from .effective import EffectiveLoop, effective_loop
from .equilibrium import Equilibrium, plant_equilibrium
from .linear import closed_loop_eigenvalues, mode_joints
from .lipschitz import LipschitzResult, gravity_lipschitz

__all__ = ["DEFAULT_OFFSET_TOLERANCE", "GRAVITY_FREE", "Certificate", "certify", "check_offset_tolerance",
           "conditions_hold", "coupled_blocks", "effective_conditions",
           "gravity_free_conditions", "gravity_free_margin"]

_MODEL_EQ = "22, 36"
_MODEL_TOL = 1e-9
#: The default largest distance of the plant's rest position from ``q_d`` [rad] for ``extended_certified``
DEFAULT_OFFSET_TOLERANCE = 1e-3


@dataclass(frozen=True, eq=False)
class Certificate:
    """The result of :func:`certify`.

    Attributes
    ----------
    conditions : list of Condition
        One row per condition and group.
    alpha : LipschitzResult
        ``alpha`` [N m/rad] and how it was found.
    eigenvalues : numpy.ndarray of complex, shape (4n,)
        Of the closed loop with gravity [rad/s], linearised where the plant comes to rest (:attr:`equilibrium`:
        ``q_d`` when the controller's model is the plant's, else near it).
    q_d : numpy.ndarray, shape (n,)
        The desired position analysed [rad].
    paper_proof_applies : bool
        The controller uses the plant's model (eq. 22, 36) and the symmetry conditions
        (eq. 48) hold in every group.
    notes : list of str
        Sentences about what the certificate assumes or why the proof does not apply.
    mode_joints : list of tuple of str
        Per eigenvalue, in their order, the joints its mode mostly moves
        (:func:`~flexjoint.stability.linear.mode_joints`); empty for a certificate built without them.
    equilibrium : Equilibrium or None
        Where the plant comes to rest under the controller (:func:`~.equilibrium.plant_equilibrium`); ``None``
        for a certificate built without it.
    offset_tolerance : float
        The largest ``|q - q_d|`` at rest [rad] that :attr:`extended_certified` accepts.
    """

    conditions: list[Condition]
    alpha: LipschitzResult
    eigenvalues: NDArray[np.complex128]
    q_d: FloatArray
    paper_proof_applies: bool
    notes: list[str] = field(default_factory=list)
    mode_joints: list[tuple[str, ...]] = field(default_factory=list)
    equilibrium: Equilibrium | None = None
    offset_tolerance: float = DEFAULT_OFFSET_TOLERANCE

    @property
    def certified(self) -> bool:
        """All conditions hold: the paper's proof applies and gives global asymptotic stability."""
        return self.paper_proof_applies and all(c.holds for c in self.conditions)

    @property
    def lyapunov_conditions(self) -> list[Condition]:
        """The conditions of the Lyapunov function on the effective loop (all but the model match, eq. 22, 36, and
        the rest position, eq. 39): those any controller model must meet."""
        skip = (ConditionKind.MODEL_MATCH, ConditionKind.REST_POSITION)
        return [c for c in self.conditions if c.kind not in skip]

    @property
    def converges(self) -> bool:
        """The Lyapunov conditions hold on the effective loop (:attr:`lyapunov_conditions`), whatever the
        controller's model: the plant converges globally to its own equilibrium (:attr:`equilibrium`), wherever the
        controller's model puts it."""
        found = self.equilibrium is None or self.equilibrium.found
        return found and all(c.holds for c in self.lyapunov_conditions)

    @property
    def offset(self) -> FloatArray:
        """``q - q_d`` at the plant's equilibrium [rad], shape ``(n,)``; zeros without one."""
        return np.zeros(self.q_d.shape) if self.equilibrium is None else self.equilibrium.offset

    @property
    def extended_certified(self) -> bool:
        """The plant converges to its equilibrium (:attr:`converges`) and that lies within
        :attr:`offset_tolerance` of ``q_d`` on every joint."""
        return self.converges and float(np.max(np.abs(self.offset), initial=0.0)) <= self.offset_tolerance

    @property
    def extended_failure(self) -> str | None:
        """Why :attr:`extended_certified` is false (``None`` when it holds): the conditions, or the offset."""
        if not self.converges:
            if self.equilibrium is not None and not self.equilibrium.found:
                return "no equilibrium found: the static equations have no solution near q_d"
            return "a Lyapunov condition of the effective loop fails"
        worst = float(np.max(np.abs(self.offset), initial=0.0))
        if worst > self.offset_tolerance:
            return f"the rest position is {1e3 * worst:.3g} mrad from q_d, above {1e3 * self.offset_tolerance:g} mrad"
        return None

    @property
    def locally_stable(self) -> bool:
        """Every eigenvalue of the linearisation at the rest position has a negative real part."""
        return bool(np.all(self.eigenvalues.real < 0.0))

    @property
    def verdict(self) -> str:
        """``"certified"``, ``"locally stable only"`` or ``"unstable"``."""
        if self.certified:
            return "certified"
        return "locally stable only" if self.locally_stable else "unstable"

    @property
    def decay_rate(self) -> float:
        """``min(-Re(eig))`` [1/s]: the slowest exponential rate of the linearisation."""
        return float(np.min(-self.eigenvalues.real))

    def limiting(self) -> Condition:
        """The condition with the smallest margin."""
        return min(self.conditions, key=lambda c: c.margin)

    def failed(self) -> list[Condition]:
        """The conditions that do not hold."""
        return [c for c in self.conditions if not c.holds]

    def natural_frequencies_hz(self) -> FloatArray:
        """``|eig| / 2 pi`` [Hz], shape ``(4n,)``."""
        return np.abs(self.eigenvalues) / (2.0 * np.pi)

    def damping_ratios(self) -> FloatArray:
        """``-Re(eig) / |eig|``, shape ``(4n,)``."""
        return -self.eigenvalues.real / np.maximum(np.abs(self.eigenvalues), np.finfo(float).tiny)

    def to_dict(self) -> dict[str, Any]:
        """JSON content: ``certified``, ``locally_stable``, ``alpha``, ``conditions`` and more."""
        return jsonable(
            {
                "certified": self.certified,
                "locally_stable": self.locally_stable,
                "verdict": self.verdict,
                "paper_proof_applies": self.paper_proof_applies,
                "extended_certified": self.extended_certified,
                "converges": self.converges,
                "extended_failure": self.extended_failure,
                "equilibrium_q": None if self.equilibrium is None else self.equilibrium.q,
                "offset_rad": self.offset,
                "offset_tolerance_rad": self.offset_tolerance,
                "alpha": self.alpha.alpha,
                "alpha_method": self.alpha.method,
                "alpha_configuration": self.alpha.q,
                "alpha_samples": self.alpha.samples,
                "q_d": self.q_d,
                "conditions": [
                    {
                        "name": c.name,
                        "kind": c.kind.value,
                        "equation": c.equation,
                        "group": list(c.group),
                        "margin": c.margin,
                        "holds": c.holds,
                        "meaning": c.meaning,
                    }
                    for c in self.conditions
                ],
                "eigenvalues": [[float(z.real), float(z.imag)] for z in self.eigenvalues],
                "natural_frequencies_hz": self.natural_frequencies_hz(),
                "damping_ratios": self.damping_ratios(),
                "mode_joints": [list(j) for j in self.mode_joints],
                "decay_rate_per_s": self.decay_rate,
                "notes": self.notes,
            }
        )


def check_offset_tolerance(value: float, name: str = "offset_tolerance") -> None:
    """A finite non-negative rest-position tolerance [rad], or an error naming ``name`` (an argument, or the
    command line's option)."""
    if not (np.isfinite(value) and value >= 0.0):
        raise ValidationError(name, "a non-negative distance [rad]", repr(value))


def _relative_difference(C: FloatArray, P: FloatArray) -> float:
    """``||C - P||_F / ||P||_F``, taken on both scaled to their largest entry (the squares of a damping of 1e-300
    underflow the norm to 0); ``inf`` when ``P`` is zero and ``C`` is not."""
    scale = max(float(np.max(np.abs(C))), float(np.max(np.abs(P))))
    if scale == 0.0:
        return 0.0
    diff, ref = float(np.linalg.norm((C - P) / scale)), float(np.linalg.norm(P / scale))
    return diff / ref if ref > 0.0 else (0.0 if diff == 0.0 else float("inf"))


def coupled_blocks(robot: FlexibleJointRobot, loop: EffectiveLoop) -> list[tuple[int, ...]]:
    """The joint blocks on which the conditions are evaluated: the robot's groups, merged where the
    loop couples them (gains that are not block-diagonal by group, e.g. ``design_mimo(coupled=True)``).

    Each condition is a matrix inequality; on a block-diagonal loop it splits into one per
    group, and where gains couple two groups only their union's matrix decides.
    """
    parent = list(range(len(robot.groups)))

    def find(a: int) -> int:
        while parent[a] != a:
            a = parent[a]
        return a

    # one pattern: each matrix's entries relative to its largest, the largest over the matrices
    pattern = np.max(
        [
            np.abs(X) / max(float(np.max(np.abs(X))), 1e-300)
            for X in (loop.K_P, loop.K_D, loop.K_T, loop.K_S, loop.B, loop.W)
            if np.all(np.isfinite(X))  # W is NaN when K + K_T is singular: the other matrices decide
        ],
        axis=0,
    )
    group = np.empty(robot.n, dtype=int)
    for gi, g in enumerate(robot.groups):
        group[list(g.indices)] = gi
    for i, j in zip(*np.nonzero(pattern > 1e-12), strict=True):
        if group[i] != group[j]:
            parent[find(int(group[j]))] = find(int(group[i]))
    blocks: dict[int, list[int]] = {}
    for gi, g in enumerate(robot.groups):
        blocks.setdefault(find(gi), []).extend(g.indices)
    return [tuple(sorted(v)) for v in blocks.values()]


#: The conditions that neither gravity nor the operating point enters: the shaped motor inertia and the
#: controller potential positive definite (eq. 42, 43, 48) and the damping of ``-dV/dt`` (eq. 46, 60-64).
GRAVITY_FREE = (ConditionKind.KINETIC_POSITIVE, ConditionKind.POTENTIAL_POSITIVE, ConditionKind.DAMPING)


def gravity_free_margin(robot: FlexibleJointRobot, gains: Gains) -> float:
    """The smallest margin of the :data:`GRAVITY_FREE` conditions of ``gains`` on ``robot`` [-].

    What a design search can keep by construction, before the Lipschitz constant of gravity and the
    linearisation are looked at (:func:`certify` evaluates them all): a negative value means no
    certificate can hold, whatever the gravity. ``-inf`` where the loop's matrices are not finite.

    Parameters
    ----------
    robot, gains
        Plant and controller.
    """
    return float(min((c.margin if np.isfinite(c.margin) else -np.inf for c in gravity_free_conditions(robot, gains)),
                     default=np.inf))  # fmt: skip


def gravity_free_conditions(robot: FlexibleJointRobot, gains: Gains) -> list[Condition]:
    """The :data:`GRAVITY_FREE` conditions of ``gains`` on ``robot``, per coupled block (:func:`coupled_blocks`).

    Parameters
    ----------
    robot, gains
        Plant and controller.
    """
    return [c for c in effective_conditions(robot, gains, 0.0) if c.kind in GRAVITY_FREE]


def conditions_hold(robot: FlexibleJointRobot, alpha: float, loop: EffectiveLoop) -> bool:
    """Every condition of :func:`effective_conditions` holds: evaluated in their order, stopping at the first
    that fails (a robustness study asks this of several variants of each failed sample).

    Parameters
    ----------
    robot
        The plant (its joint groups and names).
    alpha
        Lipschitz constant of gravity [N m/rad].
    loop
        The effective loop to check.
    """
    return all(c.holds for ix in coupled_blocks(robot, loop)
               for c in iter_conditions(loop, alpha, ix, tuple(robot.joints[i] for i in ix)))  # fmt: skip


def effective_conditions(robot: FlexibleJointRobot, gains: Gains, alpha: float,
                         loop: EffectiveLoop | None = None) -> list[Condition]:  # fmt: skip
    """The Lyapunov conditions of eq. 42-48 and 52-64 on the effective loop, per coupled block
    (:func:`coupled_blocks`): those :attr:`Certificate.converges` asks of any controller model.

    Parameters
    ----------
    robot, gains
        Plant and controller.
    alpha
        Lipschitz constant of gravity [N m/rad].
    loop
        The effective loop, where it is at hand (default: :func:`~.effective.effective_loop` of both).
    """
    loop = effective_loop(robot, gains) if loop is None else loop
    return [c for ix in coupled_blocks(robot, loop)
            for c in matrix_conditions(loop, alpha, ix, tuple(robot.joints[i] for i in ix))]  # fmt: skip


def certify(
    robot: FlexibleJointRobot,
    gains: Gains,
    *,
    alpha: float | LipschitzResult | None = None,
    q_d: object | None = None,
    offset_tolerance: float = DEFAULT_OFFSET_TOLERANCE,
    controller: FlexibleJointRobot | None = None,
    modes: bool = True,
) -> Certificate:
    """Check the Lyapunov conditions of [LeTien2007] for a robot under given gains.

    Parameters
    ----------
    robot, gains
        Plant and controller (the gains' own controller model is taken into account).
    alpha
        Lipschitz constant of gravity [N m/rad]; default: computed (exact for constant
        inertia, sampled and refined otherwise).
    q_d
        Desired link position [rad] for ``theta_d`` (eq. 39) and the linearisation, shape ``(n,)``;
        default the robot's operating point (``home``, else zeros).
    offset_tolerance
        The largest distance of the plant's rest position from ``q_d`` [rad], per joint, that
        ``extended_certified`` accepts (default 1 mrad).
    controller
        The model the controller was made for, where it differs from ``robot`` (the plant): its gravity in the
        controller's set point (:func:`~.equilibrium.plant_equilibrium`); default the plant's.
    modes
        Name the joints each mode moves (:attr:`Certificate.mode_joints`); ``False`` leaves them out (a study of
        many plants that needs only the verdicts).

    Returns
    -------
    Certificate

    Examples
    --------
    >>> import flexjoint as fj
    >>> robot = fj.load_model("testbed-45")
    >>> cert = fj.certify(robot, fj.design_mimo(robot))
    >>> cert.certified, cert.verdict
    (True, 'certified')
    >>> worst = cert.limiting()  # the condition with the smallest margin
    >>> worst.name, worst.equation, round(worst.margin, 3)
    ('V positive definite (Hessian of V_1)', '52', 0.079)
    >>> round(cert.alpha.alpha, 3)  # Lipschitz constant of gravity [N m/rad]
    18.076
    """
    n = robot.n
    if gains.n != n:
        raise ValidationError("gains", f"gains for {n} joints", f"gains for {gains.n} joints")
    qd = robot.operating_point if q_d is None else as_vector(q_d, "q_d", n)
    if alpha is None:
        lip = gravity_lipschitz(robot.rigid_body)
    elif isinstance(alpha, LipschitzResult):
        lip = alpha
    else:
        lip = LipschitzResult(float(alpha), None, "user", 0)
    # checked on both paths: certified_design passes a LipschitzResult built from the user's number
    if not np.isfinite(lip.alpha) or lip.alpha < 0.0:
        got = repr(lip.alpha) if isinstance(alpha, LipschitzResult) else repr(alpha)
        raise ValidationError("alpha", "a non-negative Lipschitz constant [N m/rad]", got)
    loop = effective_loop(robot, gains)
    K_c, D_c, J_c = gains.controller_model(robot.K, robot.D, robot.J)
    mismatch = max(_relative_difference(C, P) for C, P in ((K_c, robot.K), (D_c, robot.D), (J_c, robot.J)))
    conditions: list[Condition] = [
        Condition(
            "the controller uses the plant's K, D, J: torque feedback shapes the motor inertia to lambda_J K",
            _MODEL_EQ,
            mismatch <= _MODEL_TOL,
            exactness_margin(mismatch, _MODEL_TOL),
            "1 when the models match (relative 1e-9), else minus the relative mismatch",
            robot.joints,
            ConditionKind.MODEL_MATCH,
        )
    ]
    conditions.extend(effective_conditions(robot, gains, lip.alpha, loop))
    symmetric = all(c.holds for c in conditions if c.kind.is_symmetry)
    notes: list[str] = []
    if not conditions[0].holds:
        notes.append(
            "the controller's model of K, D, J differs from the plant's (as a SISO controller's diagonal "
            "model does): the paper's proof does not apply; 'extended_certified' evaluates the same "
            "Lyapunov function on the effective closed loop"
        )
    if not np.all(np.isfinite(loop.W)):
        notes.append(
            "K + K_T is singular: W = K (K + K_T)^-1 does not exist, and every condition that needs it fails "
            "(margin -1)"
        )
    if not symmetric:
        notes.append(
            "W B or W K_P is not symmetric: V of eq. 41 is no energy function and the paper's proof does not apply"
        )
    g_d = robot.rigid_body.gravity(qd)
    off = np.linalg.solve(loop.K_c, g_d) - np.linalg.solve(loop.K, g_d)
    scale = 1.0 + float(np.linalg.norm(np.linalg.solve(loop.K, g_d)))
    rel = float(np.linalg.norm(off)) / scale
    conditions.append(
        Condition(
            "controller's theta_d = q_d + K^-1 g(q_d) with the plant's K",
            "39",
            rel <= _MODEL_TOL,
            exactness_margin(rel, _MODEL_TOL),
            "1 when theta_d matches (relative 1e-9), else minus the relative offset (the rest position moves)",
            robot.joints,
            ConditionKind.REST_POSITION,
        )
    )
    if not conditions[-1].holds:
        notes.append("the controller's model of K misplaces theta_d under gravity: the robot rests away from q_d")
    notes.append("the proof assumes exact friction compensation (Sec. II E.4)")
    check_offset_tolerance(offset_tolerance)
    rest = plant_equilibrium(robot, gains, qd, controller)
    q_rest = rest.q if rest.found else qd  # linearised where the plant comes to rest (q_d with its own model)
    eig = closed_loop_eigenvalues(robot, gains, q_rest, gravity=True)
    moves = mode_joints(robot, gains, q_rest, gravity=True) if modes else []
    return Certificate(conditions, lip, eig, qd, symmetric and conditions[0].holds, notes, moves, rest,
                       float(offset_tolerance))  # fmt: skip
