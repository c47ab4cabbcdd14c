"""The outcome of a budget fit (:class:`BudgetFit`, :meth:`~flexjoint.design.budget_fitter.BudgetFitter.fit`):
the design, its per-mode settings, what the fitter changed and why."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._alias import DeprecatedAlias
from ..model.robot import FlexibleJointRobot
from .command_noise import CommandNoise
from .gains import Gains
from .state_feedback import DEFAULT_DAMPING_RATIO

__all__ = ["BudgetFit", "worst_motor"]


def worst_motor(noise: CommandNoise | None) -> tuple[int, float] | None:
    """``(motor index, share of its limit)`` of the noisiest motor of ``noise``, or ``None``."""
    frac = None if noise is None else noise.fraction_of_limit()
    if frac is None:
        return None
    k = int(np.argmax(frac))
    return k, float(frac[k])



@dataclass(frozen=True, eq=False)
class BudgetFit:
    """The outcome of a fit (:meth:`BudgetFitter.fit`).

    Attributes
    ----------
    gains : Gains or None
        The last design (``None`` when no design could be made).
    speed_factors, damping_ratios : tuple of float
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
        The frequencies the speed factors multiply [Hz] (each mode's locked natural frequency).
    rate_limited : tuple of int
        Modes (1-based) slowed because the loop sampled at the controller rate was unstable
        (not for the budget).
    rate_hz : float
        The controller rate [Hz].
    start_damping_ratios : tuple of float
        The damping ratios the fitter started from.
    """

    gains: Gains | None
    speed_factors: tuple[float, ...]
    damping_ratios: tuple[float, ...]
    slowed: tuple[int, ...]
    softened: tuple[int, ...]
    noise: CommandNoise | None
    met: bool
    start_noise: CommandNoise | None = None
    base_hz: tuple[float, ...] = ()
    rate_limited: tuple[int, ...] = ()
    rate_hz: float = 3000.0
    start_damping_ratios: tuple[float, ...] = ()

    speeds = DeprecatedAlias("speed_factors")

    dampings = DeprecatedAlias("damping_ratios")

    start_dampings = DeprecatedAlias("start_damping_ratios")

    def worst_motor(self) -> tuple[int, float] | None:
        """``(motor index, share of its limit)`` of the noisiest motor, or ``None``."""
        return worst_motor(self.noise)

    def changes(self, robot: FlexibleJointRobot) -> list[str]:
        """One sentence per mode the fitter changed: what it is now, and why (the starting design's noise).

        Parameters
        ----------
        robot
            The plant the fit was made for (its joints name the modes' motors).
        """
        if self.gains is None:
            return []
        out = []
        start = None if self.start_noise is None else self.start_noise.fraction_of_limit()
        for i in sorted(set(self.slowed) | set(self.softened)):
            m = self.gains.modes[i - 1]
            what = []
            if i in self.softened:
                z_start = self.start_damping_ratios[i - 1] if self.start_damping_ratios else DEFAULT_DAMPING_RATIO
                verb = "raised" if self.damping_ratios[i - 1] > z_start else "lowered"
                what.append(f"damping ratio {verb} to {self.damping_ratios[i - 1]:.2f}")
            if i in self.slowed:
                base = self.base_hz[i - 1] if self.base_hz else m.locked_hz
                s = self.speed_factors[i - 1]
                what.append(f"bandwidth lowered to {s * base:.4g} Hz ({s:.2f} x)")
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


