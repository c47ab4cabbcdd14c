"""A design certified by construction: the fastest bandwidth-rule design whose certificate holds.

Objective: maximise the decay rate [1/s] of the closed loop linearised at the design
configuration (gravity included) as it runs: the smaller of the continuous loop's
``min(-Re(eig))`` and the sampled loop's ``-ln(spectral radius) * rate_hz``, subject to
``certify(...).certified`` with every condition's margin at least ``margin``.

Search space: the bandwidth rule of :mod:`flexjoint.design.state_feedback` with a
common speed factor ``s`` (each mode's poles at ``s`` times its locked natural
frequency), a common damping ratio ``zeta`` and the torque-shaping factor
``lambda_J`` as a fraction of ``min eig(K^-1 J)``. For each ``(lambda_J, zeta)`` a
geometric grid of ``s`` finds the fastest certified value, then bisection refines the
boundary, and the best is climbed in 5 % steps while that is better (feasibility is
not monotone in ``s``). The result records what limited it: what fails or gets
worse 5 % beyond the optimum (or the search bound).

Damping: every candidate's least-damped mode of the loop linearised at ``q_d`` and at each
group's worst case must be damped at least ``min_damping`` (default 0.3), or as much as the
default rule's design is there, whichever is less: a certificate proves convergence, and a
faster design that leaves a mode barely damped is not a better one (measured: without it the
arm's certified design has a 23 Hz mode damped 0.10 at the wrist's worst case).

Every candidate's loop as it runs, sampled at ``rate_hz`` with the robot's derivative
filters (:func:`~flexjoint.design.command_noise.sampled_loop`), must be stable: the
certificate is proved for the continuous loop, and a fast design can lose stability to
the sampling and the filters (measured: the fastest continuous-certified design of
medical-7dof is unstable at 3 kHz and chatters at its torque limits).

The command budget (default 5 %): the predicted command noise at rest
(:mod:`flexjoint.design.command_noise`, the robot's sensors, the controller rate) may take at most
that share of each motor's torque limit. Where a candidate breaks it, the search lowers the
damping ratio, then the speed, of the modes that drive the worst motor
(:func:`~flexjoint.design.budget.fit_to_budget`) until the budget holds; the result lists the
modes it changed. The noise does not depend on ``lambda_J`` (four placed poles fix the law in
physical units; ``lambda_J`` only changes how the proof parameterises it), so this
fitting is done once per ``(s, zeta)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..design.budget import DAMPING_FLOOR, DEFAULT_COMMAND_BUDGET, EXPLORE_DAMPINGS, budget_design, fit_to_budget
from ..design.command_noise import CommandNoise, command_noise
from ..design.gains import Gains
from ..design.state_feedback import DEFAULT_DAMPING, design_configuration, design_mimo, design_siso
from ..design.torque_shaping import default_lambda_J
from ..errors import DesignError, FlexJointError
from ..model.robot import FlexibleJointRobot
from .certificate import Certificate, certify
from .linear import DAMPING_WARNING, LeastDamped, least_damped
from .lipschitz import LipschitzResult, gravity_lipschitz

__all__ = ["CertifiedDesign", "certified_design"]

_LAMBDA_FRACTIONS = (0.25, 0.5, 0.75, 1.0)
_DAMPINGS = (0.8, 1.0, 1.25, 1.6, 2.0)
_SPEEDS = tuple(np.geomspace(0.2, 5.0, 15))


@dataclass(frozen=True, eq=False)
class CertifiedDesign:
    """The chosen design, its certificate and what limited it.

    ``speeds`` and ``dampings`` are the per-mode speed factors and damping ratios (``speed`` and
    ``damping`` unless the command budget lowered them); ``slowed_modes`` and ``softened_modes``
    the modes (1-based, design order) whose speed, respectively damping, the budget lowered;
    ``command_noise`` the design's predicted command noise; ``budget_met`` is false when no
    certified design of the search space keeps within the command budget (the fastest certified
    one is returned then, and ``limited_by`` says so and names the motor); ``saturation_free`` is
    the verdict of ``accept`` (``None`` without it).
    """

    gains: Gains
    certificate: Certificate
    speed: float
    damping: float
    lambda_J: float
    limited_by: str
    evaluated: int
    speeds: tuple[float, ...] = ()
    slowed_modes: tuple[int, ...] = ()
    command_noise: CommandNoise | None = None
    budget_met: bool = True
    dampings: tuple[float, ...] = ()
    softened_modes: tuple[int, ...] = ()
    saturation_free: bool | None = None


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
    accept: Callable[[Gains], str | None] | None = None,
) -> CertifiedDesign:
    """Search the fastest certified design (see module doc).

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
        Each candidate's least-damped mode (:func:`~flexjoint.stability.linear.least_damped`, at
        ``q_d`` and each group's worst case) must be damped at least this much, or as much as the
        default rule's design (:func:`~flexjoint.design.budget.budget_design`) is there, whichever
        is less; ``None`` for no damping constraint.
    accept
        A last test of a candidate (``None``: accepted, else why not), tried on the best
        candidates in order of the objective: :func:`flexjoint.reports.actuators.saturation_check`
        rejects a design that clips a motor on its reference scenario (module doc).

    Raises
    ------
    DesignError
        If no design in the search space is certified with that margin.
    """
    if method not in ("mimo", "siso"):
        raise DesignError("method", "'mimo' or 'siso'", repr(method))
    if not (np.isfinite(margin) and 0.0 <= margin < 1.0):
        raise DesignError("margin", "a margin in [0, 1)", repr(margin))
    if command_budget is not None and not (np.isfinite(command_budget) and 0.0 < command_budget < 1.0):
        raise DesignError("command_budget", "a share of the torque limit in (0, 1)", repr(command_budget))
    budget = command_budget if robot.motors.torque_limit is not None else None
    # the design configuration: q, or each group's worst case (then the analysis is at rest at q = 0)
    qv = None if q is None and not robot.rigid_body.constant_inertia else design_configuration(robot, q)
    q_d = robot.operating_point if qv is None else qv
    lip = gravity_lipschitz(robot.rigid_body) if alpha is None else LipschitzResult(float(alpha), None, "user")
    fn = design_mimo if method == "mimo" else design_siso
    if method == "mimo":
        blocks = [(robot.block(robot.J, gi), g.stiffness) for gi, g in enumerate(robot.groups)]
    else:
        blocks = [(robot.J[i : i + 1, i : i + 1], robot.K[i : i + 1, i : i + 1]) for i in range(robot.n)]
    lam_max = default_lambda_J(blocks, fraction=1.0)
    modes = fn(robot, q=qv).modes
    f0 = [m.locked_hz for m in modes]  # each mode's locked frequency, as designed
    # the motors of each mode: those of its group (SISO: its joint's group)
    mode_group = [robot.group_of(m.joints[0]) for m in modes]
    lam_default = default_lambda_J(blocks)
    if min_damping is not None and not (np.isfinite(min_damping) and 0.0 <= min_damping < 1.0):
        raise DesignError("min_damping", "a damping ratio in [0, 1)", repr(min_damping))
    # the default rule fitted to the robot: its per-mode speeds and dampings are where every candidate starts
    try:
        ref = budget_design(robot, method=method, command_budget=budget, q=q, rate_hz=rate_hz)
    except FlexJointError:
        ref = None
    base_s = [1.0] * len(f0) if ref is None else list(ref.speeds)
    base_z = [1.0] * len(f0) if ref is None else [z / DEFAULT_DAMPING for z in ref.dampings]
    floors: list[float] | None = None
    if min_damping is not None and ref is not None and ref.gains is not None:
        floors = [min(float(min_damping), d.damping_ratio) for d in least_damped(robot, ref.gains, q_d)]
    evaluated = 0
    Fit = tuple[tuple[float, ...], tuple[float, ...]]
    fitted: dict[tuple[float, float, float | None], Fit | None] = {}
    sampled_decay: dict[tuple[float, float, float | None], float] = {}  # [1/s] of the loop as it runs

    def fit(s: float, zeta: float) -> Fit | None:
        """Per-mode speeds and dampings within the command budget, from ``(s, zeta)`` for every mode
        (module doc); ``None``: none."""
        key = (s, zeta, budget)
        if key not in fitted:

            def design_at(speeds: Sequence[float], dampings: Sequence[float]) -> Gains:
                bw = [v * f for v, f in zip(speeds, f0, strict=True)]
                return fn(robot, bandwidth_hz=bw, damping=list(dampings), lambda_J=lam_default, q=qv)

            start_z = [float(np.clip(zeta * b, DAMPING_FLOOR, EXPLORE_DAMPINGS[-1])) for b in base_z]
            r = fit_to_budget(
                robot, design_at, f0, mode_group, [s * b for b in base_s], start_z, budget, rate_hz=rate_hz,
                q_d=q_d, floor=_SPEEDS[0] * min(base_s), explore=False,
            )  # fmt: skip
            fitted[key] = (r.speeds, r.dampings) if r.met else None
            if r.met and r.noise is not None:
                sampled_decay[key] = -np.log(r.noise.spectral_radius) * rate_hz
        return fitted[key]

    def evaluate(s: float, zeta: float, lam: float) -> tuple[Gains, Certificate, float] | None:
        """The design at speed ``s``, its certificate and its sampled decay rate [1/s]; ``None``: infeasible."""
        nonlocal evaluated
        evaluated += 1
        fitted_sz = fit(s, zeta)
        if fitted_sz is None:
            return None
        speeds, dampings = fitted_sz
        try:
            g = fn(robot, bandwidth_hz=[v * f for v, f in zip(speeds, f0, strict=True)], damping=list(dampings),
                   lambda_J=lam, q=qv)  # fmt: skip
        except FlexJointError:
            return None
        return g, certify(robot, g, alpha=lip, q_d=q_d), sampled_decay[(s, zeta, budget)]

    def ok(c: Certificate) -> bool:
        return c.certified and min(x.margin for x in c.conditions) >= margin

    def underdamped(g: Gains) -> LeastDamped | None:
        """The first place where ``g``'s least-damped mode is below its floor (module doc), else ``None``."""
        if floors is None:
            return None
        for d, floor in zip(least_damped(robot, g, q_d), floors, strict=True):
            if d.damping_ratio < floor:
                return d
        return None

    def feasible(r: tuple[Gains, Certificate, float] | None) -> bool:
        return r is not None and ok(r[1]) and underdamped(r[0]) is None

    Best = tuple[float, float, float, float, Gains, Certificate]

    pool: list[Best] = []  # every accepted candidate of the last search

    def better(best: Best | None, s: float, zeta: float, r: tuple[Gains, Certificate, float]) -> Best:
        # the objective: the decay rate of the loop as it runs (sampled), then the smallest margin
        key = (min(r[2], r[1].decay_rate), min(x.margin for x in r[1].conditions))
        pool.append((key[0], key[1], s, zeta, r[0], r[1]))
        return (key[0], key[1], s, zeta, r[0], r[1]) if best is None or key > (best[0], best[1]) else best

    def search() -> Best | None:
        pool.clear()
        best: Best | None = None
        for frac in _LAMBDA_FRACTIONS:
            lam = frac * lam_max
            for zeta in _DAMPINGS:
                last_ok: float | None = None
                first_bad: float | None = None
                for s in _SPEEDS:
                    r = evaluate(float(s), zeta, lam)
                    if feasible(r):
                        assert r is not None
                        last_ok = float(s)
                        best = better(best, float(s), zeta, r)
                    elif last_ok is not None:
                        first_bad = float(s)
                        break
                if last_ok is None or first_bad is None:
                    continue
                lo, hi = last_ok, first_bad
                for _ in range(6):
                    mid = float(np.sqrt(lo * hi))
                    r = evaluate(mid, zeta, lam)
                    if feasible(r):
                        assert r is not None
                        lo = mid
                        best = better(best, mid, zeta, r)
                    else:
                        hi = mid
        return best

    best = search()
    budget_met = True
    if best is None and budget is not None:
        budget_met, budget = False, None  # no certified design meets the budget: the fastest certified one, said so
        best = search()
    if best is None:
        raise DesignError(
            "certified design",
            f"a {method.upper()} design certified with margin >= {margin:g} in the search space",
            "none (try a smaller margin, or check the model: for SISO the proof needs an uncoupled robot)",
        )
    # feasibility is not monotone in the speed: climb from the best in 5 % steps while that is better
    for _ in range(20):
        r = evaluate(best[2] * 1.05, best[3], best[4].lambda_J)
        if r is None or not feasible(r):
            break
        climbed = better(best, best[2] * 1.05, best[3], r)
        if climbed is best:
            break
        best = climbed
    rejected: str | None = None
    saturation_free = True
    if accept is not None:
        # the best candidates in order; after a rejection the next tried is at least 10 % slower
        chosen: Best | None = None
        ceiling = np.inf
        for cand in sorted(pool, key=lambda b: (b[0], b[1]), reverse=True):
            if cand[0] > ceiling:
                continue
            why = accept(cand[4])
            if why is None:
                chosen = cand
                break
            rejected = rejected or why
            ceiling = 0.9 * cand[0]
        saturation_free = chosen is not None
        best = chosen if chosen is not None else best
    decay_best, _, s_best, zeta_best, g_best, c_best = best
    fit_best = fit(s_best, zeta_best)
    assert fit_best is not None  # the best was evaluated with them
    speeds_best, dampings_best = fit_best
    slowed = tuple(i + 1 for i, v in enumerate(speeds_best) if v < s_best * (1 - 1e-12))
    softened = tuple(i + 1 for i, v in enumerate(dampings_best) if abs(v - zeta_best) > 1e-12 * zeta_best)
    beyond = evaluate(s_best * 1.05, zeta_best, g_best.lambda_J)
    if rejected is not None and saturation_free:
        limited = f"the torque limit: a faster certified design {rejected}"
    elif s_best >= _SPEEDS[-1] * 0.999:
        limited = f"the search bound (speed factor {s_best:.3g})"
    elif beyond is None and fit(s_best * 1.05, zeta_best) is None:
        limited = (
            f"the command budget ({100 * budget:.0f} % of the torque limit): 5 % faster, no lowering of the "
            "modes' damping or speed keeps the predicted command noise within it"
            if budget is not None
            else f"the controller rate: 5 % faster, the loop sampled at {rate_hz:.0f} Hz is unstable"
        )
    elif beyond is None:
        limited = "the design of the next faster candidate failed"
    elif ok(beyond[1]) and (poor := underdamped(beyond[0])) is not None:
        limited = (
            f"the damping: 5 % faster, the least-damped mode at {poor.where} is damped {poor.damping_ratio:.2f} "
            f"({poor.frequency_hz:.3g} Hz)"
        )
    elif ok(beyond[1]):
        limited = (
            f"the loop as it runs (sampled at {rate_hz:.0f} Hz with the derivative filters): 5 % faster it decays "
            f"at {min(beyond[2], beyond[1].decay_rate):.3g} 1/s instead of {decay_best:.3g}"
        )
    else:
        worst = min(beyond[1].conditions, key=lambda c: c.margin)
        where = ", ".join(worst.group)
        limited = f"eq. {worst.equation}: {worst.name} [{where}] (margin {worst.margin:.3g} at 5 % faster)"
    if not saturation_free:
        limited = f"NOT free of saturation: every certified design tried {rejected}; fastest certified: {limited}"
    if softened:
        limited += f"; the command budget changed the damping of mode(s) {', '.join(map(str, softened))}"
    if slowed:
        limited += f"; the command budget slowed mode(s) {', '.join(map(str, slowed))}"
    noise = command_noise(robot, g_best, rate_hz=rate_hz, q_d=q_d)
    frac = noise.fraction_of_limit()
    if not budget_met and frac is not None and command_budget is not None:
        k = int(np.argmax(frac))
        limited = (
            f"NOT within the command budget: no certified design of the search space keeps the predicted command "
            f"noise within {100 * command_budget:.0f} % of the torque limits (motor m{k + 1}: {100 * frac[k]:.1f} % "
            f"here, from its torque sensors and encoders); fastest certified: {limited}"
        )
    design = dict(g_best.design)
    design.update(
        {
            "certified": True,
            "speed_factor": s_best,
            "margin": margin,
            "limited_by": limited,
            "command_budget": command_budget if robot.motors.torque_limit is not None else None,
            "command_budget_met": budget_met,
            "mode_speed_factors": list(speeds_best),
            "mode_damping_ratios": list(dampings_best),
            "fitted_modes": sorted(set(slowed) | set(softened)),
            "saturation_free": saturation_free if accept is not None else None,
        }
    )
    g_best = replace(g_best, design=design)
    return CertifiedDesign(
        g_best, c_best, s_best, zeta_best, g_best.lambda_J, limited, evaluated, speeds_best, slowed, noise, budget_met,
        dampings_best, softened, saturation_free if accept is not None else None,
    )  # fmt: skip
