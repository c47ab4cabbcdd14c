"""One entry point for a design: the rule a user gets, chosen in one place (:func:`design`).

Three rules:

* **budget** (the default): the paper's bandwidth rule (every mode's four poles at its locked
  natural frequency, damping ratio 1, Sec. III of [LeTien2007]) fitted to the command budget
  (:func:`~flexjoint.design.budget.budget_design`: where a motor would command more sensor noise
  than ``command_budget`` times its torque limit, the damping ratio, then the speed, of the modes
  driving it are lowered) *inside the certifiable set*: no point of the fit leaves the
  certificate's gravity-free conditions (a positive definite shaped motor inertia and controller
  potential, the damping of ``-dV/dt``, with ``margin``). The fit is made in each structure, each
  joint group decoupled on its own and, for a MIMO design of several groups, all joints decoupled
  together with the full ``M`` at the operating point (which sees the inertial coupling between
  groups), and the design is the fastest fit that is certified with ``margin``, whose
  least-damped mode at the operating point is damped at least 0.3, within the budget and, unless
  ``scenario="none"``, free of saturation on the scenario
  (:func:`~flexjoint.reports.actuators.saturation_check`). Where no fit is, the certified search
  below chooses (rule ``"certified"``, and :attr:`DesignResult.notes` says so);
* **certified** (``certified=True``): the whole search
  (:class:`~flexjoint.stability.certified_search.CertifiedSearch`): the fits sped up, line by line
  of ``lambda_J``, to the fastest candidate meeting the same constraints; its decay rate is at
  least the default's, whose fits are its first candidates;
* **explicit** (any per-mode option: ``poles``, ``bandwidth_hz``, ``damping_ratio``, ``lqr``,
  ``lambda_J``; or ``coupled`` without ``certified``): :func:`~flexjoint.design.state_feedback.design_mimo`
  or :func:`~flexjoint.design.state_feedback.design_siso` with those options as given.

Both searching rules state the least-damped mode at the operating point and at each group's worst
case (:attr:`~flexjoint.stability.certified_result.CertifiedDesign.least_damped`); where constant
gains cannot damp it 0.3 at every worst case, a note says where and by how much.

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
from ..design.budget import DAMPING_RATIO_FLOOR, DEFAULT_COMMAND_BUDGET, BudgetFit
from ..design.gains import Gains
from ..design.state_feedback import design_mimo, design_siso
from ..errors import DesignError
from ..model.robot import FlexibleJointRobot
from ..reports.actuators import CommandPeaks, saturation_check
from ..simulation.scenario import SCENARIOS, Scenario
from ..stability.certificate import Certificate, certify
from ..stability.certified import CertifiedDesign
from ..stability.certified_search import CertifiedSearch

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
        could not be met; for both searching rules the structure and a warning where the
        least-damped mode is below 0.3 at a worst case; empty for the explicit rule.
    command_budget : float or None
        The command budget the rule fitted to, as a share of each motor's torque limit
        (``None``: none; the explicit rule fits to none, but the value asked for is kept so that
        a report can compare the design's predicted noise with it).
    fit : BudgetFit or None
        The budget fitter's outcome of the chosen structure (rule ``"budget"``).
    search : CertifiedDesign or None
        The search's outcome: the structure, the least-damped modes, what limited it (rules
        ``"budget"`` and ``"certified"``).
    peaks : CommandPeaks or None
        The simulated peak command of ``gains`` on the scenario of the saturation test, which accepted them
        (``None``: not simulated, or by the explicit rule).
    """

    robot: FlexibleJointRobot = field(repr=False)
    gains: Gains
    rule: Rule
    notes: tuple[str, ...] = ()
    command_budget: float | None = None
    fit: BudgetFit | None = field(default=None, repr=False)
    search: CertifiedDesign | None = field(default=None, repr=False)
    peaks: CommandPeaks | None = field(default=None, repr=False)

    @cached_property
    def certificate(self) -> Certificate:
        """The Lyapunov certificate of the design (:func:`~flexjoint.stability.certificate.certify`).

        The search's own certificate for rules ``"budget"`` and ``"certified"``; for the explicit rule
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
    q: object | None = None,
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
        Search the fastest design whose certificate holds (module doc); no per-mode options then
        (``coupled`` restricts the search to the coupled structure).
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
        saturation test of the default and the certified rules. The explicit rule does not simulate.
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
        Decouple all joints together with the full ``M(q)`` at the operating point (``home``, else
        zeros; MIMO only), see :func:`~flexjoint.design.state_feedback.design_mimo`: the paper's rule
        as it is, or with ``certified`` the search in that structure only.
    q
        Pose [rad], shape ``(n,)``, whose ``M`` a MIMO design with per-mode options decouples (default each
        group's worst case; with ``coupled``, the operating point): a controller that holds the robot there
        (``experiment.hold_settings``).

    Returns
    -------
    DesignResult
        The gains, the rule that made them, its notes, the fitter's or the search's outcome and,
        on access, the certificate.

    Raises
    ------
    DesignError
        For an unknown method, a budget outside ``(0, 1)``, an unknown scenario, per-mode options
        with ``certified``, ``coupled`` with SISO, a ``q`` without per-mode options, and every error of the rule
        (no certified design in the search space, poles that cannot be placed, ...).
    """
    m = Method.parse(method, "method", DesignError).value
    if command_budget is not None and not (np.isfinite(command_budget) and 0.0 < command_budget < 1.0):
        raise DesignError("command_budget", "a share of the torque limit in (0, 1)", repr(command_budget))
    if isinstance(scenario, str) and scenario != "none" and scenario not in SCENARIOS:
        raise DesignError("scenario", f"one of {sorted(SCENARIOS)} or 'none'", repr(scenario))
    if scenario is not None and not isinstance(scenario, (str, Scenario)):
        raise DesignError("scenario", f"one of {sorted(SCENARIOS)}, 'none' or a Scenario", type(scenario).__name__)
    options = (("poles", poles), ("bandwidth_hz", bandwidth_hz), ("damping_ratio", damping_ratio), ("lqr", lqr))
    per_mode = {k: v for k, v in options if v is not None}
    if coupled and m != Method.MIMO:
        raise DesignError("coupled", "the MIMO design", f"method {m!r}")
    if certified and (per_mode or lambda_J is not None):
        given = sorted([*per_mode, *(["lambda_J"] if lambda_J is not None else [])])
        raise DesignError("certified", "no per-mode options (the search chooses them)", ", ".join(given))
    if per_mode or lambda_J is not None or (coupled and not certified) or q is not None:
        return DesignResult(robot, _explicit(robot, m, per_mode, lambda_J, coupled, q), "explicit",
                            command_budget=command_budget)  # fmt: skip
    check = None if scenario == "none" else saturation_check(robot, scenario)
    search = CertifiedSearch(robot, method=m, margin=margin, command_budget=command_budget,
                             coupled=True if coupled else None)  # fmt: skip
    if certified:
        best = search.run(check)
        return DesignResult(robot, best.gains, "certified", tuple(_search_notes(best)), command_budget, search=best,
                            peaks=None if check is None else check.peaks_of(best.gains))  # fmt: skip
    try:
        best, as_fitted = search.default(check)
    except DesignError:  # nothing is certified (a SISO design of coupled joints): the fit, and why not
        fit = search.fitted[0].fit
        assert fit is not None and fit.gains is not None
        notes = _budget_notes(robot, fit, command_budget)
        notes.append(f"warning: no design of the search is certified with margin {margin:g}: {search.infeasible()}")
        return DesignResult(robot, fit.gains, "budget", tuple(notes), command_budget, fit=fit)
    structure = next(st for st in search.fitted if st.name == best.structure)
    fit = structure.fit
    notes = [] if fit is None or not as_fitted else _budget_notes(robot, fit, command_budget)
    if not as_fitted:
        tried = " and ".join(st.name for st in search.fitted)
        notes.append(
            f"the default rule's fits ({tried}) are not certified with the margin, damped at the operating point, "
            "within the budget or free of saturation: the certified search chose this design"
        )
    notes += _search_notes(best)
    return DesignResult(robot, best.gains, "budget" if as_fitted else "certified", tuple(notes), command_budget,
                        fit=fit if as_fitted else None, search=best,
                        peaks=None if check is None else check.peaks_of(best.gains))  # fmt: skip


def hold_design(
    robot: FlexibleJointRobot,
    *,
    q_start: object | None = None,
    method: Method | str = Method.MIMO,
    command_budget: float | None = DEFAULT_COMMAND_BUDGET,
    scenario: str | Scenario | None = None,
    rate_hz: float = 3000.0,
) -> DesignResult:
    """The controller that holds an arm in a closed-loop identification experiment (what
    ``flexjoint design --bandwidth-hz hold`` writes): the default rule's design without a saturation test, its
    bandwidths moved by :func:`~flexjoint.identification.experiment.hold_settings` for the pose it holds; the
    default rule's design itself where no step of that rule passes.

    Parameters
    ----------
    robot
        The nominal model.
    q_start
        Where the experiment holds the robot [rad], shape ``(n,)``; default its operating point.
    method, command_budget, scenario
        As for :func:`design` (``scenario``: where the result's peak command is simulated).
    rate_hz
        The controller's rate [Hz].

    Raises
    ------
    DesignError, ValidationError
        As :func:`design` and :func:`~flexjoint.identification.experiment.hold_settings` do.
    """
    from ..identification.experiment import hold_settings

    default = design(robot, method=method, command_budget=command_budget, scenario="none").gains
    hold = hold_settings(robot, default, rate_hz=rate_hz, q_start=q_start)
    if "q" not in hold:  # no step passed (or not a bandwidth design): the default rule's own design, as it was
        # made (a coupled or searched design is not remade by its bandwidths: on the Panda that loop was unstable)
        return design(robot, method=method, command_budget=command_budget, scenario=scenario)
    return design(robot, method=method, command_budget=command_budget, scenario=scenario, **hold)


def _explicit(
    robot: FlexibleJointRobot, method: str, per_mode: dict[str, Any], lambda_J: float | None, coupled: bool,
    q: object | None = None,
) -> Gains:
    """design_mimo or design_siso with the options given (and only those)."""
    if q is not None and not (per_mode and method == Method.MIMO):
        raise DesignError("q", "a MIMO design with per-mode options (the pose its modes are taken at)",
                          "certified, SISO or no per-mode option")  # fmt: skip
    kwargs: dict[str, Any] = {"lambda_J": lambda_J, **per_mode, **({} if q is None else {"q": q})}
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


def _search_notes(best: CertifiedDesign) -> list[str]:
    """Which structure the design is, and where its least-damped mode is below the floor."""
    what = {"groups": "each joint group decoupled on its own", "coupled": "all joints decoupled together with the "
            "full M at the operating point"}[best.structure]  # fmt: skip
    notes = [f"structure: {best.structure} ({what})"]
    if not best.damping_floor_met:
        floor = best.gains.design.get("damping_floor")
        poor = [d for d in best.least_damped if floor is not None and d.damping_ratio < floor]
        joined = "; ".join(f"{d.where} {d.damping_ratio:.2f} ({d.frequency_hz:.3g} Hz)" for d in poor)
        notes.append(
            f"warning: no constant gains of the search damp the least-damped mode {floor:g} at every worst case: "
            f"{joined}"
        )
    return notes
