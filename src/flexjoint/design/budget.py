"""Fitting a design to a command budget: lower the damping, then the speed, of the modes that drive
the noisiest motor until the sensors' noise in every motor command stays within a share of its
torque limit.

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

So the fitter (:func:`fit_to_budget`) starts from per-mode speed factors (poles at factor
times each mode's locked natural frequency) and damping ratios and, while the worst motor's
predicted noise exceeds the budget, tries a step on each mode of that motor's group: its
damping ratio times :data:`SOFTEN` (not below :data:`DAMPING_FLOOR`), which keeps the
specified bandwidth, and, when no such step lowers the noise, its speed times
:data:`SLOWDOWN` (not below ``floor``). It takes the step that lowers the largest share of
any motor most. Then a grid search (:data:`EXPLORE_SPEEDS` x :data:`EXPLORE_DAMPINGS`) on each mode of that
group looks for the mode's fastest setting that keeps the group's motors within the budget
(fastest: the largest real part of the slowest pole), or else the one that lowers their noise
most: a very light mode (a small last link) is quietest where its placed poles come near the
open-loop ones, slower and more damped (measured on a third-party 7-joint arm's last joint,
360 Hz natural: 7.8 % of a 12 N m limit at 0.72 x and damping 1, 1.1 % at 0.3 x and
damping 2). When nothing lowers it, the budget is not met by this rule, and the result says
so. A loop that is unstable as sampled slows the fastest
mode of all.

:func:`budget_design` is the default design rule of the command line: the paper's
bandwidth rule (:mod:`.state_feedback`) fitted to the robot's sensors, torque limits and
controller rate, saying which modes it changed and why.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from .._checks import FloatArray
from ..errors import DesignError, FlexJointError
from ..model.robot import FlexibleJointRobot
from .command_noise import CommandNoise, command_noise
from .gains import Gains
from .state_feedback import DEFAULT_DAMPING, design_configuration, design_mimo, design_siso

__all__ = [
    "DAMPING_FLOOR",
    "DEFAULT_COMMAND_BUDGET",
    "EXPLORE_DAMPINGS",
    "EXPLORE_SPEEDS",
    "SLOWDOWN",
    "SOFTEN",
    "BudgetFit",
    "budget_design",
    "fit_to_budget",
]

#: Default largest predicted command noise per motor, as a share of its torque limit.
DEFAULT_COMMAND_BUDGET = 0.05
#: Factor on a mode's speed per step of the fitter.
SLOWDOWN = 0.85
#: Factor on a mode's damping ratio per step of the fitter.
SOFTEN = 0.85
#: Smallest damping ratio the fitter gives a mode's placed poles (the loop's least-damped
#: mode is reported separately, :func:`flexjoint.stability.linear.least_damped`).
DAMPING_FLOOR = 0.5

#: Speed factors (on a mode's current speed) and damping ratios of the fitter's grid search.
EXPLORE_SPEEDS = (1.0, 0.85, 0.72, 0.6, 0.5, 0.4, 0.3, 0.2)
EXPLORE_DAMPINGS = (0.5, 0.7, 1.0, 1.4, 2.0)

#: The design for per-mode speed factors and damping ratios.
DesignAt = Callable[[Sequence[float], Sequence[float]], Gains]


@dataclass(frozen=True, eq=False)
class BudgetFit:
    """The outcome of :func:`fit_to_budget`.

    Attributes
    ----------
    gains : Gains or None
        The last design (``None`` when no design could be made).
    speeds, dampings : tuple of float
        Per-mode speed factors and damping ratios of that design (design order).
    slowed, softened : tuple of int
        Modes (1-based, design order) whose speed, respectively damping, the fitter lowered.
    noise : CommandNoise or None
        The design's predicted command noise.
    met : bool
        The budget holds (and the sampled loop is stable).
    start_noise : CommandNoise or None
        The predicted command noise of the starting design, before any step.
    base_hz : tuple of float
        The frequencies the speed factors multiply [Hz] (``locked_hz`` of :func:`fit_to_budget`).
    rate_limited : tuple of int
        Modes (1-based) slowed because the loop sampled at the controller rate was unstable
        (not for the budget).
    rate_hz : float
        The controller rate [Hz].
    start_dampings : tuple of float
        The damping ratios the fitter started from.
    """

    gains: Gains | None
    speeds: tuple[float, ...]
    dampings: tuple[float, ...]
    slowed: tuple[int, ...]
    softened: tuple[int, ...]
    noise: CommandNoise | None
    met: bool
    start_noise: CommandNoise | None = None
    base_hz: tuple[float, ...] = ()
    rate_limited: tuple[int, ...] = ()
    rate_hz: float = 3000.0
    start_dampings: tuple[float, ...] = ()

    def worst_motor(self) -> tuple[int, float] | None:
        """``(motor index, share of its limit)`` of the noisiest motor, or ``None``."""
        return _worst(self.noise)

    def changes(self, robot: FlexibleJointRobot) -> list[str]:
        """One sentence per mode the fitter changed: what it is now, and why (the starting design's noise)."""
        if self.gains is None:
            return []
        out = []
        start = None if self.start_noise is None else self.start_noise.fraction_of_limit()
        for i in sorted(set(self.slowed) | set(self.softened)):
            m = self.gains.modes[i - 1]
            what = []
            if i in self.softened:
                z_start = self.start_dampings[i - 1] if self.start_dampings else DEFAULT_DAMPING
                verb = "raised" if self.dampings[i - 1] > z_start else "lowered"
                what.append(f"damping ratio {verb} to {self.dampings[i - 1]:.2f}")
            if i in self.slowed:
                base = self.base_hz[i - 1] if self.base_hz else m.locked_hz
                what.append(f"bandwidth lowered to {self.speeds[i - 1] * base:.4g} Hz ({self.speeds[i - 1]:.2f} x)")
            why, who = "", "the command budget"
            if i in self.rate_limited and i not in self.softened:
                who = "the controller rate"
                why = f" (the loop sampled at {self.rate_hz:.0f} Hz would be unstable)"
            elif start is not None:
                k = max((robot.joints.index(j) for j in m.joints), key=lambda j: start[j])
                why = f" (motor m{k + 1} would command {100 * start[k]:.1f} % of its torque limit in sensor noise)"
            elif self.start_noise is not None and not self.start_noise.stable:
                why = f" (as specified, the loop sampled at {self.rate_hz:.0f} Hz was unstable)"
            out.append(f"{who} changed mode {i} [{', '.join(m.joints)}]: {'; '.join(what)}{why}")
        return out


def _set(values: list[float], i: int, v: float) -> list[float]:
    out = list(values)
    out[i] = v
    return out


def _worst(noise: CommandNoise | None) -> tuple[int, float] | None:
    frac = None if noise is None else noise.fraction_of_limit()
    if frac is None:
        return None
    k = int(np.argmax(frac))
    return k, float(frac[k])


def fit_to_budget(
    robot: FlexibleJointRobot,
    design_at: DesignAt,
    locked_hz: Sequence[float],
    mode_groups: Sequence[int],
    speeds: Sequence[float],
    dampings: Sequence[float],
    budget: float | None,
    *,
    rate_hz: float = 3000.0,
    q_d: FloatArray | None = None,
    motor_groups: Sequence[int] | None = None,
    floor: float = 0.2,
    damping_floor: float = DAMPING_FLOOR,
    sources: bool = False,
    slow_unstable: bool = True,
    explore: bool = True,
) -> BudgetFit:
    """Lower modes' damping, then speed, until the predicted command noise is within ``budget`` (module doc).

    Parameters
    ----------
    robot
        The plant (its sensors and torque limits).
    design_at
        The design for per-mode speed factors (bandwidths ``speed * locked_hz``) and damping ratios.
    locked_hz
        Each mode's locked natural frequency [Hz], design order.
    mode_groups
        The joint group of each mode.
    motor_groups
        The group of each motor, in the same numbering (default the robot's groups).
    speeds, dampings
        Starting speed factors and damping ratios, one per mode.
    budget
        Share of each torque limit, or ``None``: then only the sampled loop's stability is required.
    rate_hz, q_d
        Controller rate [Hz] and rest configuration [rad] of the prediction.
    floor, damping_floor
        Smallest speed factor and damping ratio the fitter may give a mode (a mode that starts
        below them is not lowered further).
    sources
        Split the final noise into its sources.
    slow_unstable
        Slow the fastest mode when the sampled loop is unstable; with ``False`` such a
        design is returned as not meeting the budget.
    explore
        When no single step helps, search the grid :data:`EXPLORE_SPEEDS` x :data:`EXPLORE_DAMPINGS`
        for each mode of the worst motor's group (module doc).
    """
    s = [float(v) for v in speeds]
    z = [float(v) for v in dampings]
    s0, z0 = tuple(s), tuple(z)
    motor_group = [robot.group_of(k) for k in range(robot.n)] if motor_groups is None else list(motor_groups)
    limited = robot.motors.torque_limit is not None and budget is not None

    def evaluate(sv: list[float], zv: list[float]) -> tuple[Gains, CommandNoise] | None:
        try:
            g = design_at(sv, zv)
        except FlexJointError:
            return None
        return g, command_noise(robot, g, rate_hz=rate_hz, q_d=q_d, sources=False)

    def share(noise: CommandNoise) -> float:
        w = _worst(noise)
        return 0.0 if w is None or not limited else w[1]

    unstable_slowed: set[int] = set()

    def group_share(noise: CommandNoise, group: int) -> float:
        frac = noise.fraction_of_limit()
        assert frac is not None
        return float(max(frac[k] for k in range(robot.n) if motor_group[k] == group))

    def _explore(
        sv: list[float], zv: list[float], modes: list[int], group: int
    ) -> tuple[float, list[float], list[float], tuple[Gains, CommandNoise]] | None:
        """The grid point of one mode of ``group`` that keeps its motors within the budget with the
        fastest slowest pole, else the one that lowers their noise most; ``None`` if none lowers it."""
        cur_r = evaluate(sv, zv)
        assert cur_r is not None
        now = group_share(cur_r[1], group)
        within: tuple[float, list[float], list[float], tuple[Gains, CommandNoise]] | None = None
        lowest: tuple[float, list[float], list[float], tuple[Gains, CommandNoise]] | None = None
        for i in modes:
            for fs in EXPLORE_SPEEDS:
                for zeta in EXPLORE_DAMPINGS:
                    s2, z2 = list(sv), list(zv)
                    s2[i], z2[i] = sv[i] * fs, zeta
                    if s2[i] < floor or (fs == 1.0 and zeta == zv[i]):
                        continue
                    r = evaluate(s2, z2)
                    if r is None or not r[1].stable:
                        continue
                    v = group_share(r[1], group)
                    pole = s2[i] * locked_hz[i] * (zeta if zeta < 1.0 else zeta - np.sqrt(zeta**2 - 1.0))
                    if v <= float(budget) and (within is None or pole > within[0]):  # type: ignore[arg-type]
                        within = (pole, s2, z2, r)
                    if v < now * (1 - 1e-9) and (lowest is None or v < lowest[0]):
                        lowest = (v, s2, z2, r)
        return within if within is not None else lowest

    def done(r: tuple[Gains, CommandNoise] | None, met: bool, first: CommandNoise | None) -> BudgetFit:
        rated = tuple(sorted(unstable_slowed))
        slowed = tuple(i + 1 for i, (a, b) in enumerate(zip(s0, s, strict=True)) if b < a * (1 - 1e-12))
        softened = tuple(i + 1 for i, (a, b) in enumerate(zip(z0, z, strict=True)) if abs(b - a) > 1e-12 * a)
        base = tuple(float(f) for f in locked_hz)
        if r is None:
            return BudgetFit(None, tuple(s), tuple(z), slowed, softened, None, False, first, base, rated, rate_hz, z0)
        g, noise = r
        if sources and noise.stable:
            noise = command_noise(robot, g, rate_hz=rate_hz, q_d=q_d)
        return BudgetFit(g, tuple(s), tuple(z), slowed, softened, noise, met, first, base, rated, rate_hz, z0)

    cur = evaluate(s, z)
    first = None if cur is None else cur[1]
    while True:
        if cur is None:
            return done(None, False, first)
        _, noise = cur
        if noise.stable and share(noise) <= (float(budget) if limited else np.inf):  # type: ignore[arg-type]
            return done(cur, True, first)
        if not noise.stable:
            if not slow_unstable:
                return done(cur, False, first)
            j = max(range(len(s)), key=lambda i: s[i] * locked_hz[i])
            if s[j] * SLOWDOWN < floor:
                return done(cur, False, first)
            s[j] *= SLOWDOWN
            unstable_slowed.add(j + 1)
            cur = evaluate(s, z)
            continue
        worst = _worst(noise)
        assert worst is not None  # limited and over budget
        group = motor_group[worst[0]]
        best: tuple[float, list[float], list[float], tuple[Gains, CommandNoise]] | None = None
        modes = [i for i in range(len(s)) if mode_groups[i] == group]
        # the damping first (it keeps the specified bandwidth), then the speed
        softer = [
            (list(s), _set(z, i, max(damping_floor, z[i] * SOFTEN))) for i in modes if z[i] > damping_floor * (1 + 1e-9)
        ]
        slower = [(_set(s, i, s[i] * SLOWDOWN), list(z)) for i in modes if s[i] * SLOWDOWN >= floor]
        for steps in (softer, slower):
            for s2, z2 in steps:
                r = evaluate(s2, z2)
                if r is None or not r[1].stable:
                    continue
                v = share(r[1])
                if v < worst[1] * (1 - 1e-9) and (best is None or v < best[0]):
                    best = (v, s2, z2, r)
            if best is not None:
                break
        if best is None and explore:
            best = _explore(s, z, [i for i in range(len(s)) if mode_groups[i] == group], group)
        if best is None:
            return done(cur, False, first)
        _, s, z, cur = best


def budget_design(
    robot: FlexibleJointRobot,
    *,
    method: str = "mimo",
    command_budget: float | None = DEFAULT_COMMAND_BUDGET,
    q: object | None = None,
    rate_hz: float = 3000.0,
    coupled: bool = False,
) -> BudgetFit:
    """The default design rule fitted to the robot: the bandwidth rule within a command budget (module doc).

    Starts from the paper's rule (every mode's four poles at its locked natural frequency,
    damping ratio :data:`~flexjoint.design.state_feedback.DEFAULT_DAMPING`) and lowers, where the
    predicted command noise at rest exceeds ``command_budget`` times a motor's torque limit, the
    damping and then the speed of the modes of that motor's group (:func:`fit_to_budget`).

    Parameters
    ----------
    robot
        The plant (its sensors and torque limits).
    method
        ``"mimo"`` or ``"siso"``.
    command_budget
        Share of each torque limit in ``(0, 1)``; ``None`` (or a model without torque limits)
        gives the paper's rule unchanged, provided its loop is stable as sampled.
    q
        Design configuration [rad] (see :func:`~flexjoint.design.state_feedback.design_configuration`);
        the noise is predicted at rest there (at zeros when each group is designed at its worst case).
    rate_hz
        Controller rate [Hz].
    coupled
        The MIMO design of all joints together at ``q`` (default zeros), see
        :func:`~flexjoint.design.state_feedback.design_mimo`.

    Returns
    -------
    BudgetFit
        Its ``gains.design`` records the per-mode bandwidths and damping ratios, the budget and
        whether it was met; :meth:`BudgetFit.changes` says what was changed and why.

    Raises
    ------
    DesignError
        For an unknown method or a budget outside ``(0, 1)``.
    """
    if method not in ("mimo", "siso"):
        raise DesignError("method", "'mimo' or 'siso'", repr(method))
    if command_budget is not None and not (np.isfinite(command_budget) and 0.0 < command_budget < 1.0):
        raise DesignError("command_budget", "a share of the torque limit in (0, 1)", repr(command_budget))
    if coupled and method != "mimo":
        raise DesignError("coupled", "the MIMO design", f"method {method!r}")
    if coupled:
        qv: FloatArray | None = design_configuration(robot, robot.operating_point if q is None else q)
    else:
        qv = None if q is None and not robot.rigid_body.constant_inertia else design_configuration(robot, q)
    q_d = robot.operating_point if qv is None else qv

    def make(**kwargs: object) -> Gains:
        if coupled:
            return design_mimo(robot, q=qv, coupled=True, **kwargs)  # type: ignore[arg-type]
        return (design_mimo if method == "mimo" else design_siso)(robot, q=qv, **kwargs)  # type: ignore[arg-type]

    modes = make().modes
    f0 = [m.locked_hz for m in modes]
    mode_group = [0 if coupled else robot.group_of(m.joints[0]) for m in modes]
    motor_groups = [0] * robot.n if coupled else None

    def design_at(speeds: Sequence[float], dampings: Sequence[float]) -> Gains:
        bw = [v * f for v, f in zip(speeds, f0, strict=True)]
        return make(bandwidth_hz=bw, damping=list(dampings))

    budget = command_budget if robot.motors.torque_limit is not None else None
    fit = fit_to_budget(
        robot, design_at, f0, mode_group, [1.0] * len(f0), [DEFAULT_DAMPING] * len(f0), budget,
        rate_hz=rate_hz, q_d=q_d, motor_groups=motor_groups, sources=True,
    )  # fmt: skip
    if fit.gains is None:
        raise DesignError("design", "a design of the bandwidth rule", "none could be made")
    design = dict(fit.gains.design)
    design.update(
        {
            "bandwidth_hz": [v * f for v, f in zip(fit.speeds, f0, strict=True)],
            "damping": list(fit.dampings),
            "command_budget": budget,
            "command_budget_met": fit.met,
            "fitted_modes": sorted(set(fit.slowed) | set(fit.softened)),
        }
    )
    return replace(fit, gains=replace(fit.gains, design=design))
