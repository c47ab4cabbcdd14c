"""The budget fitter: lower the damping, then the speed, of the modes that drive the noisiest motor
until the sensors' noise in every motor command stays within a share of its torque limit.

The predicted noise (:mod:`.command_noise`) comes from the torque sensors and the encoders
through the law. A mode's four poles at its locked natural frequency with damping ``zeta``
ask for torque-rate feedback (``k_S``) that grows with ``zeta``: the light mode of a
differential pair (the small link inertia against two motors) is damped almost only by it,
and its filtered torque derivative carries the torque sensors' noise, amplified by the
controller rate, into the command. Measured on the built-in robots (poles at each mode's
locked frequency, sampled at 3 kHz, the models' sensors): the test-bed's fast mode at
``zeta = 1`` gives motor 1 7.9 % of its limit in noise, at 0.7 3.2 %, at 0.5 1.6 %; the
arm's wrist mode at 1 gives 57 %, at 0.7 10 %, at 0.5 3.6 %. The noise falls monotonically
with the damping ratio; it is *not* monotone in a mode's speed (away from the locked
frequency, in either direction, the torque feedback grows: the test-bed's fast mode at 0.52
of its frequency raises motor 1's noise from 7.9 % to 10 %).

So the fitter (:class:`BudgetFitter`) starts from per-mode speed factors (poles at factor
times each mode's locked natural frequency) and damping ratios and, while the worst motor's
predicted noise exceeds the budget, tries a step on each mode of that motor's group: its
damping ratio times :data:`SOFTEN` (not below :data:`DAMPING_RATIO_FLOOR`), which keeps the
specified bandwidth (:meth:`BudgetFitter.soften_steps`), and, when no such step lowers the
noise, its speed factor times :data:`SLOWDOWN` (not below :attr:`FitConfig.speed_factor_floor`,
:meth:`BudgetFitter.slow_steps`). It takes the step that lowers the largest share of any
motor most (:meth:`BudgetFitter.best_step`). Then a grid search
(:data:`EXPLORE_SPEED_FACTORS` x :data:`EXPLORE_DAMPING_RATIOS`, :meth:`BudgetFitter.explore`)
on each mode of that group looks for the mode's fastest setting that keeps the group's motors within the budget
(fastest: the largest real part of the slowest pole), or else the one that lowers their noise
most: a very light mode (a small last link) is quietest where its placed poles come near the
open-loop ones, slower and more damped (measured on a third-party 7-joint arm's last joint,
360 Hz natural: 7.8 % of a 12 N m limit at 0.72 x and damping 1, 1.1 % at 0.3 x and
damping 2). When nothing lowers it, the budget is not met by this rule, and the result says
so. A loop that is unstable as sampled slows the fastest
mode of all (:meth:`BudgetFitter.slow_unstable`). Which of these moves the fitter may make
is a tuple of :class:`Move` (:attr:`FitConfig.moves`).

The default design rule fitted this way is :func:`flexjoint.design.budget.budget_design`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from .._checks import FloatArray
from ..errors import FlexJointError
from ..model.robot import FlexibleJointRobot
from .budget_fit import BudgetFit, worst_motor
from .command_noise import CommandNoise, command_noise
from .gains import Gains

__all__ = [
    "ALL_MOVES",
    "DAMPING_RATIO_FLOOR",
    "EXPLORE_DAMPING_RATIOS",
    "EXPLORE_SPEED_FACTORS",
    "SLOWDOWN",
    "SOFTEN",
    "STRUCTURAL_FLOOR",
    "BudgetFit",
    "BudgetFitter",
    "DesignAt",
    "FitConfig",
    "Move",
    "Setting",
    "structural",
    "structural_violation",
]

#: Factor on a mode's speed factor per step of the fitter.
SLOWDOWN = 0.85
#: Factor on a mode's damping ratio per step of the fitter.
SOFTEN = 0.85
#: Smallest damping ratio the fitter gives a mode's placed poles: the loop's damping floor 0.3
#: (:data:`flexjoint.stability.linear.DAMPING_WARNING`) with a little to spare for gravity and the coupling
#: (the Panda's light last joint needs 0.31 to keep its motor within 5 %; its least-damped mode at home is 0.31).
DAMPING_RATIO_FLOOR = 0.31

#: Smallest ``1 + k_T`` of a mode the fitter accepts [-]: in modal coordinates ``K + K_T`` over ``K``, so the
#: shaped motor inertia ``W B = lambda_J K (K + K_T)^-1 K`` and the controller potential ``W K_P`` stay positive
#: definite (eq. 42, 43, 48), with 1 % to spare (the paper's rule gives the iiwa's base joints 0.03). A mode
#: slowed below its locked frequency at a low damping ratio asks for torque feedback ``k_T < -1`` (measured:
#: the Panda's last joint at 0.72 x and damping 0.5 had ``K_T = -2.7 K``), a loop that may be stable but that
#: no certificate covers.
STRUCTURAL_FLOOR = 0.01

#: Speed factors (on a mode's current speed factor) and damping ratios of the fitter's grid search.
EXPLORE_SPEED_FACTORS = (1.0, 0.85, 0.72, 0.6, 0.5, 0.4, 0.3, 0.2)
EXPLORE_DAMPING_RATIOS = (0.31, 0.5, 0.7, 1.0, 1.4, 2.0)

#: The design for per-mode speed factors and damping ratios.
DesignAt = Callable[[Sequence[float], Sequence[float]], Gains]


class Move(str, Enum):
    """A move the fitter may make (module doc)."""

    #: Lower one mode's damping ratio by :data:`SOFTEN` (:meth:`BudgetFitter.soften_steps`).
    SOFTEN = "soften"
    #: Lower one mode's speed factor by :data:`SLOWDOWN` (:meth:`BudgetFitter.slow_steps`).
    SLOW = "slow"
    #: When no single step helps, the grid search of one mode (:meth:`BudgetFitter.explore`).
    EXPLORE = "explore"
    #: Slow the fastest mode while the loop as sampled is unstable (:meth:`BudgetFitter.slow_unstable`);
    #: without it such a design ends the fit as not meeting the budget.
    SLOW_UNSTABLE = "slow-unstable"


#: Every move: the default rule's fit (:func:`~flexjoint.design.budget.budget_design`).
ALL_MOVES = tuple(Move)


@dataclass(frozen=True, eq=False)
class FitConfig:
    """What the fitter aims at and what it may do.

    Attributes
    ----------
    budget : float or None
        Largest predicted command noise of each motor as a share of its torque limit, or
        ``None``: then only the sampled loop's stability is required (also when the model has
        no torque limits).
    rate_hz : float
        Controller rate [Hz] of the prediction.
    q_d : numpy.ndarray or None, shape (n,)
        Rest configuration [rad] of the prediction (``None``: the robot's operating point).
    speed_factor_floor : float
        Smallest speed factor the fitter may give a mode [-].
    damping_ratio_floor : float
        Smallest damping ratio the fitter may give a mode [-] (a mode that starts below either
        floor is not lowered further).
    moves : tuple of Move
        The moves it may make (module doc).
    admit : callable or None
        A further test of a design, ``admit(gains) -> bool``, that a point of the fit must pass beside
        :func:`structural` (the certified search passes the certificate's gravity-free conditions with its
        margin, :func:`~flexjoint.stability.certificate.gravity_free_margin`); ``None``: none.
    structural : bool
        Every point of the fit must keep :func:`structural` (the default rule and the search); ``False`` fits
        a specification as it is asked (a comparison's given bandwidths, which may lie outside).
    explore_speed_factors : tuple of float
        The speed factors of the grid search (:meth:`BudgetFitter.explore`), on a mode's current one.
    """

    budget: float | None
    rate_hz: float = 3000.0
    q_d: FloatArray | None = None
    speed_factor_floor: float = 0.2
    damping_ratio_floor: float = DAMPING_RATIO_FLOOR
    moves: tuple[Move, ...] = ALL_MOVES
    admit: Callable[[Gains], bool] | None = None
    structural: bool = True
    explore_speed_factors: tuple[float, ...] = EXPLORE_SPEED_FACTORS


@dataclass(frozen=True, eq=False)
class Setting:
    """One point of the fit: per-mode speed factors and damping ratios, their design and its noise.

    ``gains`` and ``noise`` are ``None`` when no design could be made there; ``structural`` is false when
    the design leaves the certificate's structural conditions (:func:`structural`).
    """

    speed_factors: tuple[float, ...]
    damping_ratios: tuple[float, ...]
    gains: Gains | None
    noise: CommandNoise | None
    structural: bool = True

    @property
    def stable(self) -> bool:
        """A design was made and its loop as sampled is stable."""
        return self.noise is not None and self.noise.stable

    @property
    def admissible(self) -> bool:
        """Stable as sampled and within the certificate's structural conditions: a point the fit may take."""
        return self.stable and self.structural


def structural(gains: Gains, floor: float = STRUCTURAL_FLOOR) -> bool:
    """Every mode of ``gains`` has ``k_P > 0`` and ``1 + k_T >= floor`` (:data:`STRUCTURAL_FLOOR`).

    With modal gains (eq. 29), ``K + K_T = Q (I + k_T) Q^T``, ``W B = lambda_J Q (I + k_T)^-1 Q^T`` and
    ``W K_P = Q (I + k_T)^-1 k_P Q^T``: these are the certificate's conditions eq. 42, 43 and 48 that no
    gravity, damping or margin enters, mode by mode. Gains without modes (a gains file) pass.

    Parameters
    ----------
    gains
        A design of :mod:`.state_feedback`.
    floor
        The smallest ``1 + k_T`` accepted [-].
    """
    return structural_violation(gains, floor) is None


def structural_violation(gains: Gains, floor: float = STRUCTURAL_FLOOR) -> int | None:
    """The first mode (0-based, design order) of ``gains`` that breaks :func:`structural`, or ``None``.

    Parameters
    ----------
    gains
        A design of :mod:`.state_feedback`.
    floor
        The smallest ``1 + k_T`` accepted [-].
    """
    return next((i for i, m in enumerate(gains.modes or ()) if not (m.k_P > 0.0 and 1.0 + m.k_T >= floor)), None)


def _set(values: tuple[float, ...], i: int, v: float) -> tuple[float, ...]:
    out = list(values)
    out[i] = v
    return tuple(out)


#: A setting to try: per-mode speed factors and damping ratios.
Step = tuple[tuple[float, ...], tuple[float, ...]]


@dataclass(eq=False)
class BudgetFitter:
    """Fits per-mode speed factors and damping ratios of a design to a command budget (module doc).

    Parameters
    ----------
    robot
        The plant (its sensors and torque limits).
    design_at
        The design for per-mode speed factors (bandwidths ``speed factor * locked_hz``) and
        damping ratios.
    locked_hz
        Each mode's locked natural frequency [Hz], design order.
    mode_groups
        The joint group of each mode.
    config
        The budget, the prediction's rate and configuration, the floors and the moves.
    motor_groups
        The group of each motor, in the numbering of ``mode_groups`` (default the robot's groups).
    motor_modes
        The modes (0-based) a step on each motor's noise may change (default every mode of its group); a
        coupled design, whose one group holds every mode, passes the modes that move each motor most.

    Examples
    --------
    >>> import flexjoint as fj
    >>> robot = fj.load_model("testbed-45")
    >>> f0 = [m.locked_hz for m in fj.design_mimo(robot).modes]
    >>> def design_at(s, z):
    ...     return fj.design_mimo(robot, bandwidth_hz=[v * f for v, f in zip(s, f0)], damping_ratio=list(z))
    >>> fit = BudgetFitter(robot, design_at, f0, [0, 0], FitConfig(0.05)).fit([1.0, 1.0], [1.0, 1.0])
    >>> fit.met, fit.softened, round(fit.damping_ratios[0], 2)
    (True, (1,), 0.72)
    """

    robot: FlexibleJointRobot
    design_at: DesignAt
    locked_hz: Sequence[float]
    mode_groups: Sequence[int]
    config: FitConfig
    motor_groups: Sequence[int] | None = None
    motor_modes: Sequence[Sequence[int]] | None = None
    _motor_group: list[int] = field(init=False, repr=False)
    _seen: dict[tuple[tuple[float, ...], tuple[float, ...]], Setting] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = self.robot.n
        self._motor_group = (
            [self.robot.group_of(k) for k in range(n)] if self.motor_groups is None else list(self.motor_groups)
        )
        self._seen = {}

    @property
    def limited(self) -> bool:
        """The budget applies: the model has torque limits and a budget is set."""
        return self.robot.motors.torque_limit is not None and self.config.budget is not None

    # ------------------------------------------------------------ evaluate
    def evaluate(self, speed_factors: Sequence[float], damping_ratios: Sequence[float]) -> Setting:
        """The design at these per-mode settings and its predicted command noise (without its sources).

        Parameters
        ----------
        speed_factors, damping_ratios
            Per-mode speed factors and damping ratios [-], shape ``(n_modes,)``, design order.
        """
        s, z = tuple(float(v) for v in speed_factors), tuple(float(v) for v in damping_ratios)
        if (seen := self._seen.get((s, z))) is not None:  # the steps and the grid revisit points
            return seen
        try:
            g = self.design_at(s, z)
        except FlexJointError:
            out = Setting(s, z, None, None)
        else:
            admit, inside = self.config.admit, not self.config.structural or structural(g)
            noise = command_noise(self.robot, g, rate_hz=self.config.rate_hz, q_d=self.config.q_d, sources=False)
            out = Setting(s, z, g, noise, inside and (admit is None or admit(g)))
        self._seen[(s, z)] = out
        return out

    def share(self, noise: CommandNoise) -> float:
        """The largest share of its torque limit any motor commands in noise (0 where the budget does not apply).

        Parameters
        ----------
        noise
            A design's predicted command noise.
        """
        w = worst_motor(noise)
        return 0.0 if w is None or not self.limited else w[1]

    def group_share(self, noise: CommandNoise, group: int) -> float:
        """The largest share of its torque limit a motor of ``group`` commands in noise.

        Parameters
        ----------
        noise
            A design's predicted command noise (of a model with torque limits).
        group
            The joint group (0-based, the numbering of ``mode_groups``) whose motors count.
        """
        frac = noise.fraction_of_limit()
        assert frac is not None
        return float(max(frac[k] for k in range(self.robot.n) if self._motor_group[k] == group))

    def within(self, setting: Setting) -> bool:
        """The setting's loop is stable as sampled and every motor within the budget.

        Parameters
        ----------
        setting
            The point of the fit to check.
        """
        if setting.noise is None or not setting.admissible:
            return False
        return self.share(setting.noise) <= (float(self.config.budget) if self.limited else np.inf)  # type: ignore[arg-type]

    def modes_of(self, group: int) -> list[int]:
        """The modes (0-based, design order) of joint group ``group``.

        Parameters
        ----------
        group
            The joint group (0-based, the numbering of ``mode_groups``).
        """
        return [i for i in range(len(self.mode_groups)) if self.mode_groups[i] == group]

    # ------------------------------------------------------------ single steps
    def soften_steps(self, setting: Setting, modes: Sequence[int]) -> list[Step]:
        """Each mode's damping ratio times :data:`SOFTEN` (not below the floor; a mode at it is left).

        Parameters
        ----------
        setting
            The current point of the fit.
        modes
            The modes (0-based, design order) to step, one step each.
        """
        s, z, floor = setting.speed_factors, setting.damping_ratios, self.config.damping_ratio_floor
        return [(s, _set(z, i, max(floor, z[i] * SOFTEN))) for i in modes if z[i] > floor * (1 + 1e-9)]

    def slow_steps(self, setting: Setting, modes: Sequence[int]) -> list[Step]:
        """Each mode's speed factor times :data:`SLOWDOWN` (not below the floor).

        Parameters
        ----------
        setting
            The current point of the fit.
        modes
            The modes (0-based, design order) to step, one step each.
        """
        s, z = setting.speed_factors, setting.damping_ratios
        return [(_set(s, i, s[i] * SLOWDOWN), z) for i in modes if s[i] * SLOWDOWN >= self.config.speed_factor_floor]

    def best_step(self, steps: Sequence[Step], share: float) -> Setting | None:
        """The step whose stable design lowers the largest share of any motor most, below ``share``; else ``None``.

        Parameters
        ----------
        steps
            The settings to try, each ``(speed_factors, damping_ratios)`` (:meth:`soften_steps`, :meth:`slow_steps`).
        share
            The largest share of its torque limit any motor commands in noise now [-]; a step must lower it.
        """
        best: tuple[float, Setting] | None = None
        for s2, z2 in steps:
            r = self.evaluate(s2, z2)
            if r.noise is None or not r.admissible:
                continue
            v = self.share(r.noise)
            if v < share * (1 - 1e-9) and (best is None or v < best[0]):
                best = (v, r)
        return None if best is None else best[1]

    def step(self, setting: Setting) -> Setting | None:
        """The next setting of an over-budget, stable one: a single step (the damping first, as it keeps the
        specified bandwidth, then the speed), else the grid search; ``None`` when none lowers the noise.

        Parameters
        ----------
        setting
            The current point of the fit: a stable design whose noisiest motor exceeds the budget.
        """
        worst = worst_motor(setting.noise)
        assert worst is not None  # limited and over budget
        group = self._motor_group[worst[0]]
        modes = self.modes_of(group) if self.motor_modes is None else list(self.motor_modes[worst[0]])
        moves = self.config.moves
        for move, steps in ((Move.SOFTEN, self.soften_steps), (Move.SLOW, self.slow_steps)):
            if move in moves and (best := self.best_step(steps(setting, modes), worst[1])) is not None:
                return best
        return self.explore(setting, group, modes) if Move.EXPLORE in moves else None

    # ------------------------------------------------------------ the grid
    def explore(self, setting: Setting, group: int, modes: Sequence[int] | None = None) -> Setting | None:
        """The grid point of one mode of ``group`` that keeps its motors within the budget with the fastest
        slowest pole, else the one that lowers their noise most; ``None`` if none lowers it.

        Parameters
        ----------
        setting
            The current point of the fit (a stable design, its noise predicted).
        group
            The joint group of the noisiest motor: its modes are searched, its motors' noise compared.
        modes
            The modes (0-based) to search (default every mode of ``group``).
        """
        assert setting.noise is not None
        now = self.group_share(setting.noise, group)
        budget = float(self.config.budget)  # type: ignore[arg-type]
        sv, zv = setting.speed_factors, setting.damping_ratios
        within: tuple[float, Setting] | None = None
        lowest: tuple[float, Setting] | None = None
        for i in self.modes_of(group) if modes is None else modes:
            for fs in self.config.explore_speed_factors:
                for zeta in EXPLORE_DAMPING_RATIOS:
                    s2, z2 = _set(sv, i, sv[i] * fs), _set(zv, i, zeta)
                    if s2[i] < self.config.speed_factor_floor or (fs == 1.0 and zeta == zv[i]):
                        continue
                    r = self.evaluate(s2, z2)
                    if r.noise is None or not r.admissible:
                        continue
                    v = self.group_share(r.noise, group)
                    pole = s2[i] * self.locked_hz[i] * (zeta if zeta < 1.0 else zeta - np.sqrt(zeta**2 - 1.0))
                    if v <= budget and (within is None or pole > within[0]):
                        within = (pole, r)
                    if v < now * (1 - 1e-9) and (lowest is None or v < lowest[0]):
                        lowest = (v, r)
        best = within if within is not None else lowest
        return None if best is None else best[1]

    # ------------------------------------------------------------ an unstable loop
    def slow_unstable(self, setting: Setting) -> tuple[Setting, int] | None:
        """The fastest mode (by bandwidth; for a stable loop outside the structural conditions, by speed
        factor) slowed by :data:`SLOWDOWN`, and its index (0-based); ``None`` at the floor.

        Where the slower mode at its damping ratio leaves the structural conditions (a light mode slowed at
        a low damping asks for ``k_T < -1``), the nearest damping ratio of :data:`EXPLORE_DAMPING_RATIOS`
        that keeps them is taken.

        Parameters
        ----------
        setting
            The current point of the fit, whose loop as sampled is unstable.
        """
        s, z = setting.speed_factors, setting.damping_ratios
        if setting.stable:  # outside the structural conditions: the mode furthest above its locked frequency
            j = max(range(len(s)), key=lambda i: (s[i], s[i] * self.locked_hz[i]))
        else:
            j = max(range(len(s)), key=lambda i: s[i] * self.locked_hz[i])
        if s[j] * SLOWDOWN < self.config.speed_factor_floor:
            return None
        s2 = _set(s, j, s[j] * SLOWDOWN)
        first = self.evaluate(s2, z)
        if first.structural:
            return first, j
        for zeta in sorted(EXPLORE_DAMPING_RATIOS, key=lambda v: abs(v - z[j])):
            r = self.evaluate(s2, _set(z, j, zeta))
            if r.structural and r.gains is not None:
                return r, j
        return first, j

    # ------------------------------------------------------------ the fit
    def finish(self, start: Setting, end: Setting, met: bool, rate_limited: set[int]) -> BudgetFit:
        """The outcome: what changed from ``start`` to ``end``.

        Parameters
        ----------
        start, end
            The first and the last point of the fit.
        met
            The budget holds at ``end`` (and its loop as sampled is stable).
        rate_limited
            Modes (1-based) slowed because the loop as sampled was unstable (:meth:`slow_unstable`).
        """
        s0, z0, s, z = start.speed_factors, start.damping_ratios, end.speed_factors, end.damping_ratios
        slowed = tuple(i + 1 for i, (a, b) in enumerate(zip(s0, s, strict=True)) if b < a * (1 - 1e-12))
        softened = tuple(i + 1 for i, (a, b) in enumerate(zip(z0, z, strict=True)) if abs(b - a) > 1e-12 * a)
        return BudgetFit(
            gains=end.gains,
            speed_factors=s,
            damping_ratios=z,
            slowed=slowed,
            softened=softened,
            noise=end.noise,
            met=met,
            start_noise=start.noise,
            base_hz=tuple(float(f) for f in self.locked_hz),
            rate_limited=tuple(sorted(rate_limited)),
            rate_hz=self.config.rate_hz,
            start_damping_ratios=z0,
        )

    def fit(
        self,
        speed_factors: Sequence[float],
        damping_ratios: Sequence[float],
        against: tuple[Sequence[float], Sequence[float]] | None = None,
    ) -> BudgetFit:
        """Lower modes' damping, then speed, from these per-mode settings until the budget holds (module doc).

        Parameters
        ----------
        speed_factors, damping_ratios
            The starting per-mode speed factors and damping ratios [-], shape ``(n_modes,)``, design order.
        against
            The per-mode settings the outcome's changes are said against (:meth:`finish`); default the start.
        """
        start = self.evaluate([float(v) for v in speed_factors], [float(v) for v in damping_ratios])
        ref = start if against is None else self.evaluate(*against)
        cur = start
        rate_limited: set[int] = set()
        while True:
            if cur.noise is None:
                return self.finish(ref, cur, False, rate_limited)
            if self.within(cur):
                return self.finish(ref, cur, True, rate_limited)
            if not cur.admissible:  # unstable as sampled, or (too fast a mode) outside the structural conditions
                slowed = self.slow_unstable(cur) if Move.SLOW_UNSTABLE in self.config.moves else None
                if slowed is None:
                    return self.finish(ref, cur, False, rate_limited)
                if not cur.stable:
                    rate_limited.add(slowed[1] + 1)
                cur = slowed[0]
                continue
            nxt = self.step(cur)
            if nxt is None:
                return self.finish(ref, cur, False, rate_limited)
            cur = nxt

    def with_sources(self, fit: BudgetFit) -> BudgetFit:
        """``fit`` with its (stable) design's noise split into its sources (torque sensors, encoders).

        Parameters
        ----------
        fit
            An outcome of :meth:`fit` (returned unchanged without a stable design).
        """
        if fit.gains is None or fit.noise is None or not fit.noise.stable:
            return fit
        noise = command_noise(self.robot, fit.gains, rate_hz=self.config.rate_hz, q_d=self.config.q_d)
        return replace(fit, noise=noise)
