"""A design certified by construction: the fastest bandwidth-rule design whose certificate holds.

Objective: maximise the decay rate [1/s] of the closed loop linearised at the design
configuration (gravity included) as it runs: the smaller of the continuous loop's
``min(-Re(eig))`` and the sampled loop's ``-ln(spectral radius) * rate_hz``, subject to
``certify(...).certified`` with every condition's margin at least ``margin``.

Search space: the bandwidth rule of :mod:`flexjoint.design.state_feedback` in two structures (each
joint group decoupled on its own, and, for a MIMO design of several groups whose inertia couples
them, all joints decoupled together with the full ``M`` at the operating point), starting from the
default rule's fit to the command budget in each. A candidate has a speed factor ``s``: every mode
whose slowest placed pole is slower than ``s`` times the fit's slowest is sped up to it, the others
keep the fit's setting; and ``lambda_J`` as a fraction of ``min eig(K^-1 J)``. Along each line of
``lambda_J`` a geometric grid of ``s`` finds the fastest feasible value, then bisection refines the
boundary. The result records what limited it: what fails or gets worse 5 % beyond the optimum (or
the search bound).

Every candidate stays inside the certifiable set: ``k_P > 0`` and ``1 + k_T >= 0.01`` per mode
(:func:`~flexjoint.design.budget_fitter.structural`) and the certificate's gravity-free conditions
with the margin (:func:`~flexjoint.stability.certificate.gravity_free_margin`), or it is no candidate.

The search is :class:`CertifiedSearch`, one method per stage; its candidates are
:class:`Candidate` records; :meth:`CertifiedSearch.default` is the default rule.

Damping: every candidate's least-damped mode of the loop linearised at ``q_d`` must be damped at
least ``min_damping`` (default 0.3); at each group's worst case that floor comes first in the
objective (a candidate damped that much everywhere beats a faster one that is not), and where none
is, the result says where and by how much: a certificate proves convergence, and a faster design
that leaves a mode barely damped is not a better one.

Every candidate's loop as it runs, sampled at ``rate_hz`` with the robot's derivative
filters (:func:`~flexjoint.design.command_noise.sampled_loop`), must be stable: the
certificate is proved for the continuous loop, and a fast design can lose stability to
the sampling and the filters (measured: the fastest continuous-certified design of
medical-7dof is unstable at 3 kHz and chatters at its torque limits).

The command budget (default 5 %): the predicted command noise at rest
(:mod:`flexjoint.design.command_noise`, the robot's sensors, the controller rate) may take at most
that share of each motor's torque limit. The default rule's fit meets it (the fitter lowers the
damping, then the speed, of the modes that drive the worst motor,
:class:`~flexjoint.design.budget_fitter.BudgetFitter`); a faster candidate that breaks it is
infeasible. The noise does not depend on ``lambda_J`` (four placed poles fix the law in physical
units; ``lambda_J`` only changes how the proof parameterises it), so it is predicted once per
per-mode setting.
"""

from __future__ import annotations

from ..design.budget import DEFAULT_COMMAND_BUDGET
from ..model.robot import FlexibleJointRobot
from .certified_search import Accept, Candidate, CertifiedDesign, CertifiedSearch
from .linear import DAMPING_WARNING

__all__ = ["Candidate", "CertifiedDesign", "CertifiedSearch", "certified_design"]


def certified_design(
    robot: FlexibleJointRobot,
    *,
    method: str = "mimo",
    margin: float = 0.05,
    alpha: float | None = None,
    q: object | None = None,
    command_budget: float | None = DEFAULT_COMMAND_BUDGET,
    rate_hz: float = 3000.0,
    min_damping: float | None = DAMPING_WARNING,
    accept: Accept | None = None,
    coupled: bool | None = None,
) -> CertifiedDesign:
    """Search the fastest certified design (see module doc and :class:`CertifiedSearch`).

    Parameters
    ----------
    robot
        The plant.
    method
        ``"mimo"`` or ``"siso"`` (a SISO design can only be certified where its
        controller model equals the plant, i.e. on uncoupled robots).
    margin
        Smallest accepted margin of every condition (their meanings are in
        :mod:`flexjoint.stability.conditions`).
    alpha
        Lipschitz constant of gravity [N m/rad]; default computed once.
    q
        Design configuration [rad].
    command_budget
        Largest predicted command noise per motor as a share of its torque limit (module
        doc); ``None`` for no budget (also when the model has no torque limits).
    rate_hz
        Controller rate [Hz] of the predicted command noise.
    min_damping
        The damping floor [-]: each candidate's least-damped mode at ``q_d``
        (:func:`~flexjoint.stability.linear.least_damped`) must be damped at least this much, and at
        each group's worst case the candidates that are come first (module doc); ``None`` for no
        damping constraint.
    coupled
        ``None``: compare the per-group design with the coupled one (all joints decoupled together with the
        full ``M`` at the operating point; MIMO designs of several groups); ``True``: only the coupled one;
        ``False``: only the per-group one.
    accept
        A last test of a candidate (``None``: accepted, else why not), tried on the best
        candidates in order of the objective: :func:`flexjoint.reports.actuators.saturation_check`
        rejects a design that clips a motor on its reference scenario (module doc).

    Raises
    ------
    DesignError
        If no design in the search space is certified with that margin.
    """
    search = CertifiedSearch(
        robot, method=method, margin=margin, alpha=alpha, q=q, command_budget=command_budget, rate_hz=rate_hz,
        min_damping=min_damping, coupled=coupled,
    )  # fmt: skip
    return search.run(accept)
