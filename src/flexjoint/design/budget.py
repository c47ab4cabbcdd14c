"""Fitting a design to a command budget: slow the modes that drive the noisiest motor until the sensors'
noise in every motor command stays within a share of its torque limit.

The predicted noise (:mod:`.command_noise`) comes from the torque sensors and the
encoders through the law; a mode whose poles sit high asks for large gains on them.
The fitter starts from per-mode speed factors (poles at factor times each mode's
locked natural frequency) and, while the worst motor's predicted noise exceeds the
budget, multiplies the factor of the fastest mode of that motor's group by
:data:`SLOWDOWN`. A loop that is unstable as sampled slows the fastest mode of all.
It stops at ``floor``: then the budget is not met, and the result says so.

The noise is not monotone in a mode's speed: away from the mode's natural frequency
(in either direction) the torque feedback grows (measured on the test-bed: its fast
mode slowed to 0.52 of its frequency raises motor 1's predicted noise from 7.9 % to
10 % of the limit). The fitter is therefore used inside the certified search, which
explores speeds and damping ratios and keeps only candidates that meet the budget,
not as a rule of its own.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .._checks import FloatArray
from ..errors import FlexJointError
from ..model.robot import FlexibleJointRobot
from .command_noise import CommandNoise, command_noise
from .gains import Gains

__all__ = ["DEFAULT_COMMAND_BUDGET", "SLOWDOWN", "BudgetFit", "fit_to_budget"]

#: Default largest predicted command noise per motor, as a share of its torque limit.
DEFAULT_COMMAND_BUDGET = 0.05
#: Factor on a mode's speed per step of the fitter.
SLOWDOWN = 0.85


@dataclass(frozen=True, eq=False)
class BudgetFit:
    """The outcome of :func:`fit_to_budget`.

    Attributes
    ----------
    gains : Gains or None
        The last design (``None`` when no design could be made).
    speeds : tuple of float
        Per-mode speed factors of that design.
    slowed : tuple of int
        Modes (1-based, design order) the fitter slowed.
    noise : CommandNoise or None
        Its predicted command noise.
    met : bool
        The budget holds (and the sampled loop is stable).
    """

    gains: Gains | None
    speeds: tuple[float, ...]
    slowed: tuple[int, ...]
    noise: CommandNoise | None
    met: bool

    def worst_motor(self) -> tuple[int, float] | None:
        """``(motor index, share of its limit)`` of the noisiest motor, or ``None``."""
        frac = None if self.noise is None else self.noise.fraction_of_limit()
        if frac is None:
            return None
        k = int(np.argmax(frac))
        return k, float(frac[k])


def fit_to_budget(
    robot: FlexibleJointRobot,
    design_at: Callable[[Sequence[float]], Gains],
    locked_hz: Sequence[float],
    mode_groups: Sequence[int],
    speeds: Sequence[float],
    budget: float | None,
    *,
    rate_hz: float = 3000.0,
    q_d: FloatArray | None = None,
    floor: float = 0.2,
    sources: bool = False,
    slow_unstable: bool = True,
) -> BudgetFit:
    """Slow modes until the predicted command noise is within ``budget`` (module doc).

    Parameters
    ----------
    robot
        The plant (its sensors and torque limits).
    design_at
        The design for per-mode speed factors (bandwidths ``speed * locked_hz``).
    locked_hz
        Each mode's locked natural frequency [Hz], design order.
    mode_groups
        The joint group of each mode.
    speeds
        Starting speed factors.
    budget
        Share of each torque limit, or ``None``: then only the sampled loop's stability is required.
    rate_hz, q_d
        Controller rate [Hz] and rest configuration [rad] of the prediction.
    floor
        Smallest speed factor the fitter may give a mode.
    sources
        Split the final noise into its sources.
    slow_unstable
        Slow the fastest mode when the sampled loop is unstable; with ``False`` such a
        design is returned as not meeting the budget.
    """
    current = [float(v) for v in speeds]
    start = tuple(current)
    motor_group = [robot.group_of(k) for k in range(robot.n)]
    limited = robot.motors.torque_limit is not None and budget is not None
    while True:
        try:
            gains = design_at(current)
        except FlexJointError:
            return BudgetFit(None, tuple(current), _slowed(start, current), None, False)
        noise = command_noise(robot, gains, rate_hz=rate_hz, q_d=q_d, sources=False)
        frac = noise.fraction_of_limit()
        if noise.stable and (not limited or frac is None or float(np.max(frac)) <= float(budget)):  # type: ignore[arg-type]
            if sources:
                noise = command_noise(robot, gains, rate_hz=rate_hz, q_d=q_d)
            return BudgetFit(gains, tuple(current), _slowed(start, current), noise, True)
        if not noise.stable and not slow_unstable:
            return BudgetFit(gains, tuple(current), _slowed(start, current), noise, False)
        if not noise.stable or frac is None:
            candidates = list(range(len(current)))
        else:
            worst = motor_group[int(np.argmax(frac))]
            candidates = [i for i in range(len(current)) if mode_groups[i] == worst]
        j = max(candidates, key=lambda i: current[i] * locked_hz[i])
        if current[j] * SLOWDOWN < floor:
            if sources and noise.stable:
                noise = command_noise(robot, gains, rate_hz=rate_hz, q_d=q_d)
            return BudgetFit(gains, tuple(current), _slowed(start, current), noise, False)
        current[j] *= SLOWDOWN


def _slowed(start: Sequence[float], now: Sequence[float]) -> tuple[int, ...]:
    return tuple(i + 1 for i, (a, b) in enumerate(zip(start, now, strict=True)) if b < a * (1 - 1e-12))
