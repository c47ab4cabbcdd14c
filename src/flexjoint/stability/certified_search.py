"""The certified search, stage by stage: :class:`CertifiedSearch` and its candidates (:class:`Candidate`).

The problem (objective, search space, constraints) is stated in :mod:`flexjoint.stability.certified`;
:func:`~flexjoint.stability.certified.certified_design` runs this search. Its stages, each a method:

1. :meth:`CertifiedSearch.fit`: a common speed factor ``s`` and damping ratio ``zeta`` become
   per-mode ones, the default rule's fit times ``s`` and ``zeta``, fitted to the command budget
   (:class:`~flexjoint.design.budget_fitter.BudgetFitter`, without its grid exploration);
2. :meth:`CertifiedSearch.evaluate`: the design at ``lambda_J``, its certificate, the sampled
   loop's decay rate and the damping floor, as a :class:`Candidate`;
3. :meth:`CertifiedSearch.scan` and :meth:`CertifiedSearch.bisect`: one ``(lambda_J, zeta)``
   line of the grid of speed factors, then the bisection of its feasibility boundary;
   :meth:`CertifiedSearch.search` does every line;
4. :meth:`CertifiedSearch.climb`: 5 % steps up from the best while that is better;
5. :meth:`CertifiedSearch.choose`: the best candidate ``accept`` accepts;
6. :meth:`CertifiedSearch.limited_by` and :meth:`CertifiedSearch.explain`: what limited it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from .._modes import Method
from ..design.budget import DEFAULT_COMMAND_BUDGET, budget_design
from ..design.budget_fitter import (
    DAMPING_RATIO_FLOOR,
    EXPLORE_DAMPING_RATIOS,
    BudgetFit,
    BudgetFitter,
    FitConfig,
    Move,
)
from ..design.command_noise import CommandNoise, command_noise
from ..design.gains import Gains
from ..design.state_feedback import DEFAULT_DAMPING_RATIO, design_configuration, design_mimo, design_siso
from ..design.torque_shaping import default_lambda_J
from ..errors import DesignError, FlexJointError
from ..model.robot import FlexibleJointRobot
from .certificate import certify
from .certified_result import Accept, Candidate, CertifiedDesign, best_candidate
from .linear import DAMPING_WARNING, LeastDamped, least_damped
from .lipschitz import LipschitzResult, gravity_lipschitz

__all__ = ["Accept", "Candidate", "CertifiedDesign", "CertifiedSearch"]

class CertifiedSearch:
    """The search for the fastest certified design, stage by stage (module doc); :meth:`run` does it all.

    The parameters are those of :func:`~flexjoint.stability.certified.certified_design` (without
    ``accept``, which :meth:`run` takes). Construction checks them and prepares what every
    candidate shares: the design configuration, ``alpha``, the range of ``lambda_J``, the default
    rule's fit (where every candidate starts) and the damping floors.

    Examples
    --------
    >>> import flexjoint as fj
    >>> search = CertifiedSearch(fj.load_model("testbed-45"))
    >>> c = search.evaluate(1.0, 1.0, search.lambda_J_default, search.budget)
    >>> c.feasible, round(c.sampled_decay_rate, 1), round(c.certificate.decay_rate, 1), round(c.decay_rate, 1)
    (True, 39.4, 48.3, 39.4)
    """

    #: The grid: ``lambda_J`` as fractions of ``min eig(K^-1 J)``, damping ratios, speed factors.
    LAMBDA_FRACTIONS = (0.25, 0.5, 0.75, 1.0)
    DAMPING_RATIOS = (0.8, 1.0, 1.25, 1.6, 2.0)
    SPEED_FACTORS = tuple(float(v) for v in np.geomspace(0.2, 5.0, 15))
    #: Bisection steps on a line's boundary, and the factor of a climbing step (and of "5 % faster").
    BISECTIONS = 6
    STEP = 1.05
    #: The moves of the per-candidate budget fit (no grid exploration: the search is the grid).
    MOVES = (Move.SOFTEN, Move.SLOW, Move.SLOW_UNSTABLE)

    def __init__(
        self,
        robot: FlexibleJointRobot,
        *,
        method: str = "mimo",
        margin: float = 0.05,
        alpha: float | None = None,
        q: object | None = None,
        command_budget: float | None = DEFAULT_COMMAND_BUDGET,
        rate_hz: float = 3000.0,
        min_damping: float | None = DAMPING_WARNING,
    ) -> None:
        self.method = Method.parse(method, "method", DesignError)
        if not (np.isfinite(margin) and 0.0 <= margin < 1.0):
            raise DesignError("margin", "a margin in [0, 1)", repr(margin))
        if command_budget is not None and not (np.isfinite(command_budget) and 0.0 < command_budget < 1.0):
            raise DesignError("command_budget", "a share of the torque limit in (0, 1)", repr(command_budget))
        self.robot, self.margin, self.rate_hz, self.command_budget = robot, margin, rate_hz, command_budget
        #: The budget that applies (``None`` without torque limits).
        self.budget = command_budget if robot.motors.torque_limit is not None else None
        # the design configuration: q, or each group's worst case (then the analysis is at rest at q = 0)
        self.qv = None if q is None and not robot.rigid_body.constant_inertia else design_configuration(robot, q)
        self.q_d = robot.operating_point if self.qv is None else self.qv
        self.alpha = (
            gravity_lipschitz(robot.rigid_body) if alpha is None else LipschitzResult(float(alpha), None, "user")
        )
        self._design = design_mimo if self.method is Method.MIMO else design_siso
        if self.method is Method.MIMO:
            blocks = [(robot.block(robot.J, gi), g.stiffness) for gi, g in enumerate(robot.groups)]
        else:
            blocks = [(robot.J[i : i + 1, i : i + 1], robot.K[i : i + 1, i : i + 1]) for i in range(robot.n)]
        self.lambda_J_max = default_lambda_J(blocks, fraction=1.0)
        self.lambda_J_default = default_lambda_J(blocks)
        modes = self._design(robot, q=self.qv).modes
        #: Each mode's locked frequency [Hz], as designed, and its joint group (SISO: its joint's).
        self.locked_hz = [m.locked_hz for m in modes]
        self.mode_groups = [robot.group_of(m.joints[0]) for m in modes]
        if min_damping is not None and not (np.isfinite(min_damping) and 0.0 <= min_damping < 1.0):
            raise DesignError("min_damping", "a damping ratio in [0, 1)", repr(min_damping))
        # the default rule fitted to the robot: its per-mode speeds and dampings are where every candidate starts
        try:
            ref: BudgetFit | None = budget_design(robot, method=self.method, command_budget=self.budget, q=q,
                                                  rate_hz=rate_hz)  # fmt: skip
        except FlexJointError:
            ref = None
        n_modes = len(self.locked_hz)
        self.base_speed_factors = [1.0] * n_modes if ref is None else list(ref.speed_factors)
        self.base_damping_ratios = (
            [1.0] * n_modes if ref is None else [z / DEFAULT_DAMPING_RATIO for z in ref.damping_ratios]
        )
        #: The least damping ratio a candidate's least-damped mode may have at each place (module doc).
        self.floors: list[float] | None = None
        if min_damping is not None and ref is not None and ref.gains is not None:
            self.floors = [min(float(min_damping), d.damping_ratio) for d in least_damped(robot, ref.gains, self.q_d)]
        #: How many candidates were evaluated (:meth:`evaluate` calls).
        self.evaluated = 0
        self._fitted: dict[tuple[float, float, float | None], BudgetFit | None] = {}

    # ------------------------------------------------------------ fit a candidate to the command budget
    def design(self, speed_factors: Sequence[float], damping_ratios: Sequence[float], lambda_J: float) -> Gains:
        """The bandwidth rule's design with these per-mode speed factors and damping ratios.

        Parameters
        ----------
        speed_factors, damping_ratios
            Per-mode speed factors and damping ratios [-], shape ``(n_modes,)``, design order.
        lambda_J
            The shaped inertia [s^2].
        """
        bw = [v * f for v, f in zip(speed_factors, self.locked_hz, strict=True)]
        return self._design(self.robot, bandwidth_hz=bw, damping_ratio=list(damping_ratios), lambda_J=lambda_J,
                            q=self.qv)  # fmt: skip

    def fitter(self, budget: float | None) -> BudgetFitter:
        """The budget fitter of the candidates' per-mode settings (designed at the default ``lambda_J``).

        Parameters
        ----------
        budget
            Each motor's largest command noise as a share of its torque limit [-]; ``None``: stability only.
        """
        config = FitConfig(budget, rate_hz=self.rate_hz, q_d=self.q_d,
                           speed_factor_floor=self.SPEED_FACTORS[0] * min(self.base_speed_factors),
                           moves=self.MOVES)  # fmt: skip

        def design_at(speed_factors: Sequence[float], damping_ratios: Sequence[float]) -> Gains:
            return self.design(speed_factors, damping_ratios, self.lambda_J_default)

        return BudgetFitter(self.robot, design_at, self.locked_hz, self.mode_groups, config)

    def fit(self, speed_factor: float, damping_ratio: float, budget: float | None) -> BudgetFit | None:
        """The per-mode speed factors and damping ratios within ``budget``, starting from the default rule's
        fit times ``speed_factor`` and ``damping_ratio`` (module doc); ``None``: none (cached).

        Parameters
        ----------
        speed_factor, damping_ratio
            The common speed factor ``s`` and damping ratio ``zeta`` [-].
        budget
            As in :meth:`fitter` (with them, the cache's key).
        """
        key = (speed_factor, damping_ratio, budget)
        if key not in self._fitted:
            start_z = [
                float(np.clip(damping_ratio * b, DAMPING_RATIO_FLOOR, EXPLORE_DAMPING_RATIOS[-1]))
                for b in self.base_damping_ratios
            ]
            start_s = [speed_factor * b for b in self.base_speed_factors]
            r = self.fitter(budget).fit(start_s, start_z)
            self._fitted[key] = r if r.met else None
        return self._fitted[key]

    # ------------------------------------------------------------ evaluate a candidate
    def below_floor(self, gains: Gains) -> LeastDamped | None:
        """The first place where the least-damped mode of ``gains`` is below its floor (module doc), else ``None``.

        Parameters
        ----------
        gains
            A candidate's design.
        """
        if self.floors is None:
            return None
        for d, floor in zip(least_damped(self.robot, gains, self.q_d), self.floors, strict=True):
            if d.damping_ratio < floor:
                return d
        return None

    def evaluate(
        self, speed_factor: float, damping_ratio: float, lambda_J: float, budget: float | None
    ) -> Candidate | None:
        """The candidate at ``(speed_factor, damping_ratio, lambda_J)``: fitted to ``budget``, designed, certified,
        its sampled decay rate and (when it meets the margin) its damping; ``None``: no fit or no design.

        Parameters
        ----------
        speed_factor, damping_ratio
            The common speed factor ``s`` and damping ratio ``zeta`` [-] (:meth:`fit`).
        lambda_J
            The shaped inertia [s^2] of the design.
        budget
            As in :meth:`fitter`.
        """
        self.evaluated += 1
        fitted = self.fit(speed_factor, damping_ratio, budget)
        if fitted is None:
            return None
        assert fitted.noise is not None  # a fit that meets the budget has a stable design
        try:
            g = self.design(fitted.speed_factors, fitted.damping_ratios, lambda_J)
        except FlexJointError:
            return None
        cert = certify(self.robot, g, alpha=self.alpha, q_d=self.q_d)
        sampled = float(-np.log(fitted.noise.spectral_radius) * self.rate_hz)
        smallest = float(min(x.margin for x in cert.conditions))
        meets = cert.certified and smallest >= self.margin
        return Candidate(
            speed_factor=speed_factor,
            damping_ratio=damping_ratio,
            lambda_J=g.lambda_J,
            gains=g,
            certificate=cert,
            sampled_decay_rate=sampled,
            decay_rate=float(min(sampled, cert.decay_rate)),
            smallest_margin=smallest,
            speed_factors=fitted.speed_factors,
            damping_ratios=fitted.damping_ratios,
            meets_margin=meets,
            below_floor=self.below_floor(g) if meets else None,
        )

    # ------------------------------------------------------------ search the grid and bisect
    def scan(
        self, lambda_J: float, damping_ratio: float, budget: float | None
    ) -> tuple[list[Candidate], float | None, float | None]:
        """The feasible candidates of one line of the grid, up the speed factors until the first infeasible one
        after a feasible one; and the last feasible and first infeasible speed factors (``None``: none).

        Parameters
        ----------
        lambda_J, damping_ratio
            The line: its shaped inertia [s^2] and common damping ratio ``zeta`` [-].
        budget
            As in :meth:`fitter`.
        """
        feasible: list[Candidate] = []
        last_ok: float | None = None
        for s in self.SPEED_FACTORS:
            c = self.evaluate(s, damping_ratio, lambda_J, budget)
            if c is not None and c.feasible:
                last_ok = s
                feasible.append(c)
            elif last_ok is not None:
                return feasible, last_ok, s
        return feasible, last_ok, None

    def bisect(
        self, feasible_s: float, infeasible_s: float, damping_ratio: float, lambda_J: float, budget: float | None
    ) -> list[Candidate]:
        """The feasible candidates of a geometric bisection between a feasible and an infeasible speed factor.

        Parameters
        ----------
        feasible_s, infeasible_s
            The last feasible and the first infeasible speed factor [-] of the line (:meth:`scan`).
        damping_ratio, lambda_J, budget
            The line's, as in :meth:`scan`.
        """
        lo, hi = feasible_s, infeasible_s
        out: list[Candidate] = []
        for _ in range(self.BISECTIONS):
            mid = float(np.sqrt(lo * hi))
            c = self.evaluate(mid, damping_ratio, lambda_J, budget)
            if c is not None and c.feasible:
                lo = mid
                out.append(c)
            else:
                hi = mid
        return out

    def search(self, budget: float | None) -> list[Candidate]:
        """Every feasible candidate of the grid and its bisections, in the order found.

        Parameters
        ----------
        budget
            As in :meth:`fitter`.
        """
        pool: list[Candidate] = []
        for frac in self.LAMBDA_FRACTIONS:
            lam = frac * self.lambda_J_max
            for zeta in self.DAMPING_RATIOS:
                found, last_ok, first_bad = self.scan(lam, zeta, budget)
                pool += found
                if last_ok is not None and first_bad is not None:
                    pool += self.bisect(last_ok, first_bad, zeta, lam, budget)
        return pool

    # ------------------------------------------------------------ climb
    def climb(self, best: Candidate, pool: list[Candidate], budget: float | None) -> Candidate:
        """From ``best`` in 5 % steps of the speed factor while that is feasible and better (feasibility is not
        monotone in the speed); the feasible steps are added to ``pool``.

        Parameters
        ----------
        best, pool
            The best feasible candidate so far, and every feasible one found (appended to).
        budget
            As in :meth:`fitter`.
        """
        for _ in range(20):
            c = self.evaluate(best.speed_factor * self.STEP, best.damping_ratio, best.lambda_J, budget)
            if c is None or not c.feasible:
                break
            pool.append(c)
            if not c.objective > best.objective:
                break
            best = c
        return best

    # ------------------------------------------------------------ accept
    @staticmethod
    def choose(pool: Sequence[Candidate], accept: Accept) -> tuple[Candidate | None, str | None]:
        """The first candidate, in order of the objective, that ``accept`` accepts (after a rejection the next
        tried is at least 10 % slower), or ``None``; and the first reason of a rejection (``None``: none).

        Parameters
        ----------
        pool
            The feasible candidates.
        accept
            The test of a candidate's gains (:data:`Accept`): ``None`` accepts it, else the reason it rejects it.
        """
        rejected: str | None = None
        ceiling = np.inf
        for cand in sorted(pool, key=lambda c: c.objective, reverse=True):
            if cand.decay_rate > ceiling:
                continue
            why = accept(cand.gains)
            if why is None:
                return cand, rejected
            rejected = rejected or why
            ceiling = 0.9 * cand.decay_rate
        return None, rejected

    # ------------------------------------------------------------ explain what limited it
    def limited_by(self, best: Candidate, budget: float | None) -> str:
        """What fails or gets worse 5 % beyond ``best`` (or the search bound).

        Parameters
        ----------
        best, budget
            The chosen candidate and the budget of its fit (:meth:`fitter`; ``None`` when none met it).
        """
        s, zeta = best.speed_factor, best.damping_ratio
        beyond = self.evaluate(s * self.STEP, zeta, best.lambda_J, budget)
        if s >= self.SPEED_FACTORS[-1] * 0.999:
            return f"the search bound (speed factor {s:.3g})"
        if beyond is None and self.fit(s * self.STEP, zeta, budget) is None:
            if budget is not None:
                return (
                    f"the command budget ({100 * budget:.0f} % of the torque limit): 5 % faster, no lowering of the "
                    "modes' damping or speed keeps the predicted command noise within it"
                )
            return f"the controller rate: 5 % faster, the loop sampled at {self.rate_hz:.0f} Hz is unstable"
        if beyond is None:
            return "the design of the next faster candidate failed"
        if beyond.meets_margin and (poor := beyond.below_floor) is not None:
            return (
                f"the damping: 5 % faster, the least-damped mode at {poor.where} is damped {poor.damping_ratio:.2f} "
                f"({poor.frequency_hz:.3g} Hz)"
            )
        if beyond.meets_margin:
            return (
                f"the loop as it runs (sampled at {self.rate_hz:.0f} Hz with the derivative filters): 5 % faster it "
                f"decays at {beyond.decay_rate:.3g} 1/s instead of {best.decay_rate:.3g}"
            )
        worst = min(beyond.certificate.conditions, key=lambda c: c.margin)
        where = ", ".join(worst.group)
        return f"eq. {worst.equation}: {worst.name} [{where}] (margin {worst.margin:.3g} at 5 % faster)"

    def explain(
        self, best: Candidate, budget: float | None, rejected: str | None, saturation_free: bool, budget_met: bool,
        noise: CommandNoise,
    ) -> str:  # fmt: skip
        """The result's ``limited_by``: :meth:`limited_by` (or the torque limit), and what the budget and
        ``accept`` changed or could not meet.

        Parameters
        ----------
        best, budget
            As in :meth:`limited_by`.
        rejected, saturation_free
            From :meth:`choose`: the first rejection's reason (``None``: none), and whether ``accept`` accepted one.
        budget_met, noise
            Whether a candidate met the command budget, and the predicted command noise of ``best``.
        """
        limited = self.limited_by(best, budget)
        if rejected is not None and saturation_free:
            limited = f"the torque limit: a faster certified design {rejected}"
        if not saturation_free:
            limited = f"NOT free of saturation: every certified design tried {rejected}; fastest certified: {limited}"
        softened, slowed = self.softened(best), self.slowed(best)
        if softened:
            limited += f"; the command budget changed the damping of mode(s) {', '.join(map(str, softened))}"
        if slowed:
            limited += f"; the command budget slowed mode(s) {', '.join(map(str, slowed))}"
        frac = noise.fraction_of_limit()
        if not budget_met and frac is not None and self.command_budget is not None:
            k = int(np.argmax(frac))
            limited = (
                f"NOT within the command budget: no certified design of the search space keeps the predicted command "
                f"noise within {100 * self.command_budget:.0f} % of the torque limits (motor m{k + 1}: "
                f"{100 * frac[k]:.1f} % here, from its torque sensors and encoders); fastest certified: {limited}"
            )
        return limited

    @staticmethod
    def slowed(c: Candidate) -> tuple[int, ...]:
        """The modes (1-based) the budget slowed below the common speed factor.

        Parameters
        ----------
        c
            A candidate.
        """
        return tuple(i + 1 for i, v in enumerate(c.speed_factors) if v < c.speed_factor * (1 - 1e-12))

    @staticmethod
    def softened(c: Candidate) -> tuple[int, ...]:
        """The modes (1-based) whose damping ratio differs from the common one.

        Parameters
        ----------
        c
            A candidate.
        """
        z = c.damping_ratio
        return tuple(i + 1 for i, v in enumerate(c.damping_ratios) if abs(v - z) > 1e-12 * z)

    # ------------------------------------------------------------ all of it
    def run(self, accept: Accept | None = None) -> CertifiedDesign:
        """The whole search (module doc); ``accept`` as in :func:`~flexjoint.stability.certified.certified_design`.

        Parameters
        ----------
        accept
            A test of a candidate's gains (:data:`Accept`), or ``None``: the fastest accepted one is chosen.
        """
        before = self.evaluated
        budget, budget_met = self.budget, True
        pool = self.search(budget)
        if not pool and budget is not None:
            budget_met, budget = False, None  # no certified design meets the budget: the fastest certified one, said so
            pool = self.search(budget)
        best = best_candidate(pool)
        if best is None:
            raise DesignError(
                "certified design",
                f"a {self.method.upper()} design certified with margin >= {self.margin:g} in the search space",
                "none (try a smaller margin, or check the model: for SISO the proof needs an uncoupled robot)",
            )
        best = self.climb(best, pool, budget)
        rejected: str | None = None
        saturation_free = True
        if accept is not None:
            chosen, rejected = self.choose(pool, accept)
            saturation_free = chosen is not None
            best = chosen if chosen is not None else best
        noise = command_noise(self.robot, best.gains, rate_hz=self.rate_hz, q_d=self.q_d)
        limited = self.explain(best, budget, rejected, saturation_free, budget_met, noise)
        slowed, softened = self.slowed(best), self.softened(best)
        free = saturation_free if accept is not None else None
        design = dict(best.gains.design)
        design.update(
            {
                "certified": True,
                "speed_factor": best.speed_factor,
                "margin": self.margin,
                "limited_by": limited,
                "command_budget": self.budget,
                "command_budget_met": budget_met,
                "speed_factors": list(best.speed_factors),
                "damping_ratios": list(best.damping_ratios),
                "fitted_modes": sorted(set(slowed) | set(softened)),
                "saturation_free": free,
            }
        )
        gains = replace(best.gains, design=design)
        return CertifiedDesign(
            gains=gains,
            certificate=best.certificate,
            speed_factor=best.speed_factor,
            damping_ratio=best.damping_ratio,
            lambda_J=gains.lambda_J,
            limited_by=limited,
            evaluated=self.evaluated - before,
            speed_factors=best.speed_factors,
            slowed_modes=slowed,
            command_noise=noise,
            budget_met=budget_met,
            damping_ratios=best.damping_ratios,
            softened_modes=softened,
            saturation_free=free,
        )
