"""The default design rule: the paper's bandwidth rule fitted to a command budget.

:func:`budget_design` is the default design rule of the command line: the paper's
bandwidth rule (:mod:`.state_feedback`, every mode's four poles at its locked natural
frequency, damping ratio 1) fitted to the robot's sensors, torque limits and controller
rate by :class:`~flexjoint.design.budget_fitter.BudgetFitter` (the damping, then the speed,
of the modes that drive a motor whose predicted command noise at rest exceeds the budget
are lowered), saying which modes it changed and why.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from .._checks import FloatArray
from .._modes import Method
from ..errors import DesignError
from ..model.robot import FlexibleJointRobot
from .budget_fitter import (
    DAMPING_RATIO_FLOOR,
    EXPLORE_DAMPING_RATIOS,
    EXPLORE_SPEED_FACTORS,
    SLOWDOWN,
    SOFTEN,
    BudgetFit,
    BudgetFitter,
    FitConfig,
    Move,
)
from .gains import Gains
from .state_feedback import DEFAULT_DAMPING_RATIO, design_configuration, design_mimo, design_siso

__all__ = [
    "DAMPING_FLOOR",
    "DAMPING_RATIO_FLOOR",
    "DEFAULT_COMMAND_BUDGET",
    "EXPLORE_DAMPINGS",
    "EXPLORE_DAMPING_RATIOS",
    "EXPLORE_SPEEDS",
    "EXPLORE_SPEED_FACTORS",
    "SLOWDOWN",
    "SOFTEN",
    "BudgetFit",
    "BudgetFitter",
    "FitConfig",
    "Move",
    "budget_design",
]

#: The speed factors of the coupled fit's grid search (on a mode's current one).
COUPLED_EXPLORE_SPEED_FACTORS = (1.0, 0.85, 0.72)

#: Default largest predicted command noise per motor, as a share of its torque limit.
DEFAULT_COMMAND_BUDGET = 0.05

#: Earlier names of :data:`DAMPING_RATIO_FLOOR`, :data:`EXPLORE_SPEED_FACTORS`, :data:`EXPLORE_DAMPING_RATIOS`.
DAMPING_FLOOR = DAMPING_RATIO_FLOOR
EXPLORE_SPEEDS = EXPLORE_SPEED_FACTORS
EXPLORE_DAMPINGS = EXPLORE_DAMPING_RATIOS


def budget_design(
    robot: FlexibleJointRobot,
    *,
    method: str = "mimo",
    command_budget: float | None = DEFAULT_COMMAND_BUDGET,
    q: object | None = None,
    rate_hz: float = 3000.0,
    coupled: bool = False,
    admit: Callable[[Gains], bool] | None = None,
    start: tuple[Sequence[float], Sequence[float]] | None = None,
) -> BudgetFit:
    """The default design rule fitted to the robot: the bandwidth rule within a command budget (module doc).

    Starts from the paper's rule (every mode's four poles at its locked natural frequency,
    damping ratio :data:`~flexjoint.design.state_feedback.DEFAULT_DAMPING_RATIO`) and lowers, where the
    predicted command noise at rest exceeds ``command_budget`` times a motor's torque limit, the
    damping and then the speed of the modes of that motor's group (:class:`BudgetFitter`).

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
        the noise is predicted at rest there (at the robot's operating point, ``home`` else zeros, when each
        group is designed at its worst case).
    rate_hz
        Controller rate [Hz].
    coupled
        The MIMO design of all joints together at ``q`` (default the robot's operating point: ``home``,
        else zeros), see :func:`~flexjoint.design.state_feedback.design_mimo`.
    admit
        A further test every point of the fit must pass (:attr:`FitConfig.admit`), beside the
        certificate's structural conditions (:func:`~flexjoint.design.budget_fitter.structural`).
    start
        Per-mode speed factors and damping ratios [-] (design order) to start from instead of the
        paper's rule (speed factor 1, damping ratio 1).

    Returns
    -------
    BudgetFit
        Its ``gains.design`` records the per-mode bandwidths (``"bandwidth_hz"``) and damping ratios
        (``"damping_ratio"``), the budget and whether it was met; :meth:`BudgetFit.changes` says what
        was changed and why.

    Raises
    ------
    DesignError
        For an unknown method or a budget outside ``(0, 1)``.
    """
    mode = Method.parse(method, "method", DesignError)
    if command_budget is not None and not (np.isfinite(command_budget) and 0.0 < command_budget < 1.0):
        raise DesignError("command_budget", "a share of the torque limit in (0, 1)", repr(command_budget))
    if coupled and mode is not Method.MIMO:
        raise DesignError("coupled", "the MIMO design", f"method {method!r}")
    if coupled:
        qv: FloatArray | None = design_configuration(robot, robot.operating_point if q is None else q)
    else:
        qv = None if q is None and not robot.rigid_body.constant_inertia else design_configuration(robot, q)
    q_d = robot.operating_point if qv is None else qv

    def make(**kwargs: object) -> Gains:
        if coupled:
            return design_mimo(robot, q=qv, coupled=True, **kwargs)  # type: ignore[arg-type]
        return (design_mimo if mode is Method.MIMO else design_siso)(robot, q=qv, **kwargs)  # type: ignore[arg-type]

    base = make()
    modes = base.modes
    f0 = [m.locked_hz for m in modes]
    mode_group = [0 if coupled else robot.group_of(m.joints[0]) for m in modes]

    def design_at(speed_factors: Sequence[float], damping_ratios: Sequence[float]) -> Gains:
        bw = [v * f for v, f in zip(speed_factors, f0, strict=True)]
        return make(bandwidth_hz=bw, damping_ratio=list(damping_ratios))

    budget = command_budget if robot.motors.torque_limit is not None else None
    # every mode of the coupled fit is in its one group: its grid search keeps to the speeds near each mode's
    # (measured on medical-7dof: the whole grid costs 14 s, this one 2.5 s)
    grid = COUPLED_EXPLORE_SPEED_FACTORS if coupled else EXPLORE_SPEED_FACTORS
    config = FitConfig(budget, rate_hz=rate_hz, q_d=q_d, admit=admit, explore_speed_factors=grid)
    fitter = BudgetFitter(robot, design_at, f0, mode_group, config, [0] * robot.n if coupled else None,
                          _motor_modes(base) if coupled else None)  # fmt: skip
    s0, z0 = ([1.0] * len(f0), [DEFAULT_DAMPING_RATIO] * len(f0)) if start is None else start
    if len(s0) != len(f0) or len(z0) != len(f0):
        raise DesignError("start", f"one speed factor and one damping ratio per mode ({len(f0)} modes)",
                          f"{len(s0)} and {len(z0)}")  # fmt: skip
    # what changed is said against the paper's rule, also from another start
    paper = ([1.0] * len(f0), [DEFAULT_DAMPING_RATIO] * len(f0))
    fit = fitter.with_sources(fitter.fit(list(s0), list(z0), against=None if start is None else paper))
    if fit.gains is None:
        raise DesignError("design", "a design of the bandwidth rule", "none could be made")
    design = dict(fit.gains.design)
    design.update(
        {
            "bandwidth_hz": [v * f for v, f in zip(fit.speed_factors, f0, strict=True)],
            "damping_ratio": list(fit.damping_ratios),
            "command_budget": budget,
            "command_budget_met": fit.met,
            "fitted_modes": sorted(set(fit.slowed) | set(fit.softened)),
        }
    )
    return replace(fit, gains=replace(fit.gains, design=design))


#: A coupled design's step on a motor's noise changes the modes that move it at least this share of the
#: mode that moves it most (``|Q|`` of eq. 24, row by row). Measured: at 0.5 the iiwa's motor 5 stays at 7.6 %
#: of its limit, at 0.4 the fit meets 5 %; medical-7dof's coupled fits (which do not meet it) take 1.4 s at
#: 0.4, 2.9 s at 0.2.
MODE_SHARE = 0.4


def _motor_modes(gains: Gains) -> list[list[int]]:
    """For a coupled design (one group of every joint): the modes (0-based) that move each motor most, read from
    the row of its joint in ``Q`` (exact for single-joint groups; in a differential pair a motor drives both
    joints, and its joint's row stands in for it)."""
    Q = np.abs(gains.groups[0].Q)
    return [[int(j) for j in np.flatnonzero(row >= MODE_SHARE * row.max())] for row in Q]


def dominant_joints(gains: Gains) -> list[int]:
    """The joint (0-based) each mode of ``gains`` moves most (``|Q|`` of eq. 24, column by column), design order."""
    out = []
    for g in gains.groups:
        Q = np.abs(g.Q)
        out += [int(g.indices[int(np.argmax(Q[:, j]))]) for j in range(Q.shape[1])]
    return out
