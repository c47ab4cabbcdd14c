"""One entry point for a design: the rule a user gets, chosen in one place (:func:`design`).

Three rules, in the order :func:`design` tries them:

* **certified** (``certified=True``): the fastest bandwidth-rule design whose Lyapunov
  certificate holds with ``margin`` (:func:`~flexjoint.stability.certified.certified_design`),
  within the command budget, and, unless ``scenario="none"``, free of saturation on the
  scenario (:func:`~flexjoint.reports.actuators.saturation_check`: a candidate that clips a
  motor at its torque limit is refused);
* **explicit** (any per-mode option: ``poles``, ``bandwidth_hz``, ``damping_ratio``, ``lqr``,
  ``lambda_J``, ``coupled``): :func:`~flexjoint.design.state_feedback.design_mimo` or
  :func:`~flexjoint.design.state_feedback.design_siso` with those options as given;
* **budget** (the default): the paper's bandwidth rule (every mode's four poles at its locked
  natural frequency, damping ratio 1, Sec. III of [LeTien2007]) fitted to the command budget
  (:func:`~flexjoint.design.budget.budget_design`): where a motor would command more sensor
  noise than ``command_budget`` times its torque limit, the damping ratio, then the speed, of
  the modes driving it are lowered, and :attr:`DesignResult.notes` says which.

``flexjoint design`` calls this function with its options: the gains it writes are the
gains :func:`design` returns.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Literal

import numpy as np

from .._modes import Method
from ..design.budget import DAMPING_RATIO_FLOOR, DEFAULT_COMMAND_BUDGET, BudgetFit, budget_design
from ..design.gains import Gains
from ..design.state_feedback import design_mimo, design_siso
from ..errors import DesignError
from ..model.robot import FlexibleJointRobot
from ..reports.actuators import saturation_check
from ..simulation.scenario import SCENARIOS, Scenario
from ..stability.certificate import Certificate, certify
from ..stability.certified import CertifiedDesign, certified_design

__all__ = ["DesignResult", "Rule", "design"]

#: The rule that made a design (module doc).
Rule = Literal["budget", "certified", "explicit"]


@dataclass(frozen=True, eq=False)
class DesignResult:
    """A design, the rule that made it and what the rule says about it.

    Attributes
    ----------
    robot : FlexibleJointRobot
        The plant it was designed for.
    gains : Gains
        The controller: ``K_P`` [N m/rad], ``K_D`` [N m s/rad], ``K_T`` [N m/rad], ``K_S`` [N m s/rad]
        and the design data (``gains.design`` records the rule's settings).
    rule : {"budget", "certified", "explicit"}
        Which rule made it (module doc).
    notes : tuple of str
        Sentences about the design: for the budget rule, each mode the fitter changed and why
        (:meth:`~flexjoint.design.budget.BudgetFit.changes`), and a warning when the budget
        could not be met; empty for the other rules.
    command_budget : float or None
        The command budget the rule fitted to, as a share of each motor's torque limit
        (``None``: none; the explicit rule fits to none, but the value asked for is kept so that
        a report can compare the design's predicted noise with it).
    fit : BudgetFit or None
        The budget fitter's outcome (rule ``"budget"``).
    search : CertifiedDesign or None
        The certified search's outcome, with what limited it (rule ``"certified"``).
    """

    robot: FlexibleJointRobot = field(repr=False)
    gains: Gains
    rule: Rule
    notes: tuple[str, ...] = ()
    command_budget: float | None = None
    fit: BudgetFit | None = None
    search: CertifiedDesign | None = None

    @cached_property
    def certificate(self) -> Certificate:
        """The Lyapunov certificate of the design (:func:`~flexjoint.stability.certificate.certify`).

        The certified search's own certificate for rule ``"certified"``; for the other rules
        ``certify(robot, gains)``, computed on first access (the Lipschitz constant of gravity,
        at the robot's operating point).
        """
        if self.search is not None:
            return self.search.certificate
        return certify(self.robot, self.gains)


def design(
    robot: FlexibleJointRobot,
    *,
    method: Method | str = Method.MIMO,
    certified: bool = False,
    command_budget: float | None = DEFAULT_COMMAND_BUDGET,
    margin: float = 0.05,
    scenario: str | Scenario | None = None,
    poles: Sequence[Sequence[complex]] | None = None,
    bandwidth_hz: float | Sequence[float] | None = None,
    damping_ratio: float | Sequence[float] | None = None,
    lqr: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None = None,
    lambda_J: float | None = None,
    coupled: bool = False,
) -> DesignResult:
    """Design a controller for ``robot``: the default rule, the certified search or the options as given.

    Parameters
    ----------
    robot
        The plant.
    method
        :class:`~flexjoint._modes.Method` or its name: ``"mimo"`` (modal decoupling of each joint
        group, [LeTien2007]) or ``"siso"`` (each joint alone, the baseline).
    certified
        Search the fastest design whose certificate holds (module doc); no per-mode options then.
    command_budget
        Largest predicted command noise at rest per motor, as a share of its torque limit, in
        ``(0, 1)`` [-], for the budget rule and the certified search; ``None`` for none (the
        paper's rule as it is, provided its loop is stable as sampled).
    margin
        Smallest margin [-] of every certificate condition, for ``certified=True``, in ``[0, 1)``.
    scenario
        The certified search's saturation test runs on this scenario (a name of
        :data:`~flexjoint.simulation.scenario.SCENARIOS`, or a
        :class:`~flexjoint.simulation.scenario.Scenario` as it is: a planner's reference,
        ``point_to_point(robot, amplitude=..., move_time=...)``; default the robot's reference scenario:
        the trajectory for one joint group, point-to-point otherwise); ``"none"`` for no
        saturation test. The other rules do not simulate.
    poles
        Four closed-loop poles [rad/s] per mode, in mode order.
    bandwidth_hz
        The bandwidth rule [Hz]: one value, or one per mode.
    damping_ratio
        The bandwidth rule's damping ratio zeta [-]: one value, or one per mode (default 1).
    lqr
        LQR weights, ``{"Q": ..., "R": ...}`` for every mode or a list of them, one per mode.
    lambda_J
        Shaped inertia factor lambda_J [s^2] (eq. 22); default half the smallest eigenvalue of
        ``K^-1 J``.
    coupled
        Decouple all joints together with the full ``M(q)`` at the operating point (MIMO only,
        not with ``certified``), see :func:`~flexjoint.design.state_feedback.design_mimo`.

    Returns
    -------
    DesignResult
        The gains, the rule that made them, its notes, the fitter's or the search's outcome and,
        on access, the certificate.

    Raises
    ------
    DesignError
        For an unknown method, a budget outside ``(0, 1)``, an unknown scenario, per-mode options
        with ``certified``, ``coupled`` with SISO or ``certified``, and every error of the rule
        (no certified design in the search space, poles that cannot be placed, ...).
    """
    m = Method.parse(method, "method", DesignError).value
    if command_budget is not None and not (np.isfinite(command_budget) and 0.0 < command_budget < 1.0):
        raise DesignError("command_budget", "a share of the torque limit in (0, 1)", repr(command_budget))
    if isinstance(scenario, str) and scenario != "none" and scenario not in SCENARIOS:
        raise DesignError("scenario", f"one of {sorted(SCENARIOS)} or 'none'", repr(scenario))
    if scenario is not None and not isinstance(scenario, (str, Scenario)):
        raise DesignError("scenario", f"one of {sorted(SCENARIOS)}, 'none' or a Scenario", type(scenario).__name__)
    per_mode = {
        k: v
        for k, v in (("poles", poles), ("bandwidth_hz", bandwidth_hz), ("damping_ratio", damping_ratio), ("lqr", lqr))
        if v is not None
    }
    if coupled and (m != Method.MIMO or certified):
        raise DesignError("coupled", "the MIMO design without certified=True", f"method {m!r}, certified={certified}")
    if certified:
        if per_mode or lambda_J is not None:
            given = sorted([*per_mode, *(["lambda_J"] if lambda_J is not None else [])])
            raise DesignError("certified", "no per-mode options (the search chooses them)", ", ".join(given))
        check = None if scenario == "none" else saturation_check(robot, scenario)
        best = certified_design(robot, method=m, margin=margin, command_budget=command_budget, accept=check)
        return DesignResult(robot, best.gains, "certified", command_budget=command_budget, search=best)
    if not per_mode and not coupled and lambda_J is None:
        fit = budget_design(robot, method=m, command_budget=command_budget)
        assert fit.gains is not None  # budget_design raises otherwise
        notes = _budget_notes(robot, fit, command_budget)
        return DesignResult(robot, fit.gains, "budget", tuple(notes), command_budget, fit=fit)
    return DesignResult(robot, _explicit(robot, m, per_mode, lambda_J, coupled), "explicit",
                        command_budget=command_budget)  # fmt: skip


def _explicit(
    robot: FlexibleJointRobot, method: str, per_mode: dict[str, Any], lambda_J: float | None, coupled: bool
) -> Gains:
    """design_mimo or design_siso with the options given (and only those)."""
    kwargs: dict[str, Any] = {"lambda_J": lambda_J, **per_mode}
    if coupled:
        kwargs["coupled"] = True
    return (design_mimo if method == Method.MIMO else design_siso)(robot, **kwargs)


def _budget_notes(robot: FlexibleJointRobot, fit: BudgetFit, budget: float | None) -> list[str]:
    """What the budget fitter changed, and a warning when the budget is not met."""
    notes = fit.changes(robot)
    if not fit.met and fit.noise is not None and budget is not None:
        worst = fit.worst_motor()
        where = "" if worst is None else f" (motor m{worst[0] + 1}: {100 * worst[1]:.1f} %)"
        notes.append(
            f"warning: the bandwidth rule cannot keep the predicted command noise within {100 * budget:.0f} % of "
            f"the torque limits{where}: lowering the damping to {DAMPING_RATIO_FLOOR:g} and the speed no longer "
            "lowers it"
        )
    return notes
