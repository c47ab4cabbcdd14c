"""The certified search, stage by stage: :class:`CertifiedSearch` and its candidates (:class:`Candidate`).

The problem (objective, search space, constraints) is stated in :mod:`flexjoint.stability.certified`;
:func:`~flexjoint.stability.certified.certified_design` runs this search. Its stages, each a method:

1. construction: the structures to compare (:class:`Structure`: each joint group decoupled on its own, and,
   for a MIMO design of several groups, all joints decoupled together with the full ``M`` at the operating
   point), and for each the default rule fitted to the command budget inside the certifiable set
   (:func:`~flexjoint.design.budget.budget_design` with the certificate's gravity-free conditions as a
   constraint of the fit): where every candidate starts;
2. :meth:`CertifiedSearch.evaluate`: a candidate at ``(structure, speed factor, damping factor, lambda_J)``:
   the modes slower than the speed factor times the fit's slowest pole are sped up to it, the others keep
   the fit's setting; designed, certified, damped, its noise and sampled decay rate, as a :class:`Candidate`;
3. :meth:`CertifiedSearch.scan` and :meth:`CertifiedSearch.bisect`: one line of speed factors, then the
   bisection of its feasibility boundary; :meth:`CertifiedSearch.search` does every line;
4. :meth:`CertifiedSearch.choose`: the best candidate ``accept`` accepts;
5. :meth:`CertifiedSearch.limited_by` and :meth:`CertifiedSearch.explain`: what limited it.
:meth:`CertifiedSearch.default` is the default rule: the best feasible, accepted fit of stage 1 as it is.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from .._checks import FloatArray
from .._modes import Method
from ..design.budget import DEFAULT_COMMAND_BUDGET, budget_design
from ..design.budget_fitter import structural
from ..design.command_noise import CommandNoise, command_noise
from ..design.gains import Gains
from ..design.state_feedback import design_configuration, design_mimo, design_siso
from ..design.torque_shaping import default_lambda_J
from ..errors import DesignError, FlexJointError
from ..model.robot import FlexibleJointRobot
from .certificate import certify, gravity_free_margin
from .certified_result import Accept, Candidate, CertifiedDesign, best_candidate
from .certified_structure import (
    Structure,
    coupled_start,
    inertia_couples,
    slowed_modes,
    softened_modes,
    structure_limit,
)
from .linear import DAMPING_WARNING, least_damped
from .lipschitz import LipschitzResult, gravity_lipschitz

__all__ = ["Accept", "Candidate", "CertifiedDesign", "CertifiedSearch", "Structure"]


class CertifiedSearch:
    """The search for the fastest certified, well damped design within the budget (module doc); ``run``
    does it all, ``default`` is the default rule. Construction checks the parameters and prepares what
    every candidate shares: ``alpha``, the range of ``lambda_J``, and the structures with their fits.

    Parameters
    ----------
    robot, method, margin, alpha, q, command_budget, rate_hz, min_damping, coupled
        As for :func:`~flexjoint.stability.certified.certified_design` (its ``accept`` is :meth:`run`'s).

    Examples
    --------
    >>> import flexjoint as fj
    >>> search = CertifiedSearch(fj.load_model("testbed-45"))
    >>> [s.name for s in search.structures]
    ['groups']
    >>> c = search.evaluate(search.structures[0], 1.0, 1.0, search.lambda_J_default)
    >>> c.feasible, round(c.decay_rate, 1)
    (True, 39.4)
    """

    #: ``lambda_J`` as fractions of ``min eig(K^-1 J)``, the damping factors, the speed factors of a line.
    LAMBDA_FRACTIONS = (0.5, 1.0, 0.25)
    DAMPING_FACTORS = (1.0,)
    SPEED_FACTORS = tuple(float(v) for v in np.geomspace(1.0, 8.0, 10))
    #: Bisection steps on a line's boundary, and the factor of "5 % faster".
    BISECTIONS = 4
    STEP = 1.05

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
        coupled: bool | None = None,
    ) -> None:
        self.method = Method.parse(method, "method", DesignError)
        if not (np.isfinite(margin) and 0.0 <= margin < 1.0):
            raise DesignError("margin", "a margin in [0, 1)", repr(margin))
        if command_budget is not None and not (np.isfinite(command_budget) and 0.0 < command_budget < 1.0):
            raise DesignError("command_budget", "a share of the torque limit in (0, 1)", repr(command_budget))
        if min_damping is not None and not (np.isfinite(min_damping) and 0.0 <= min_damping < 1.0):
            raise DesignError("min_damping", "a damping ratio in [0, 1)", repr(min_damping))
        if coupled and self.method is not Method.MIMO:
            raise DesignError("coupled", "the MIMO design", f"method {self.method.value!r}")
        self.robot, self.margin, self.rate_hz, self.command_budget = robot, margin, rate_hz, command_budget
        #: The damping floor [-] of the least-damped mode (a constraint at q_d, at the worst cases the objective's).
        self.floor = min_damping
        #: The budget that applies (``None`` without torque limits).
        self.budget = command_budget if robot.motors.torque_limit is not None else None
        self.q = q
        self.q_d = robot.operating_point if q is None else design_configuration(robot, q)  # where it linearises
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
        #: How many candidates were evaluated (:meth:`evaluate` calls).
        self.evaluated = 0
        self._noise: dict[tuple[str, tuple[float, ...], tuple[float, ...]], CommandNoise] = {}
        names = ["groups"]
        if self.method is Method.MIMO and len(robot.groups) > 1 and coupled is not False:
            # without inertia coupling the groups at q_d the coupled design is the per-group one at q_d
            both = ["groups", "coupled"] if inertia_couples(robot, self.q_d) else ["groups"]
            names = ["coupled"] if coupled else both
        # the structures are fitted when first needed (the default rule stops at the first that holds)
        self._made: list[Structure] = []
        self._pending = list(names)
        if self._next_structure() is None:
            raise DesignError("design", "a design of the bandwidth rule", "none could be made")

    def _next_structure(self) -> Structure | None:
        """Fit the next pending structure that can be made; ``None`` when none is left."""
        while self._pending:
            if (made := self._structure(self._pending.pop(0))) is not None:
                self._made.append(made)
                return made
        return None

    @property
    def fitted(self) -> list[Structure]:
        """The structures fitted so far (:meth:`default` stops at the first that holds)."""
        return list(self._made)

    @property
    def structures(self) -> list[Structure]:
        """The structures compared (stage 1), each with the default rule's fit (all of them fitted on access)."""
        while self._next_structure() is not None:
            pass
        return list(self._made)

    # ------------------------------------------------------------ stage 1: the structures and their fits
    def admit(self, gains: Gains) -> bool:
        """The design keeps the certificate's structural and gravity-free conditions with the search's margin.

        Parameters
        ----------
        gains
            A design.
        """
        return structural(gains) and gravity_free_margin(self.robot, gains) >= self.margin

    def _structure(self, name: str) -> Structure | None:
        robot, coupled = self.robot, name == "coupled"
        if coupled:
            qv: FloatArray | None = self.q_d
        else:
            qv = None if self.q is None and not robot.rigid_body.constant_inertia else self.q_d
        fits = []
        # the coupled fit starts where the per-group fit ended, then from the paper's rule
        for start in [coupled_start(robot, self._made, qv), None] if coupled else [None]:
            try:
                fit = budget_design(robot, method=self.method, command_budget=self.budget, q=qv, rate_hz=self.rate_hz,
                                    coupled=coupled, admit=self.admit, start=start)  # fmt: skip
            except FlexJointError:
                continue
            if fit.gains is not None:
                fits.append(fit)
                if fit.met:
                    break
        if not fits:
            return None
        fit = next((f for f in fits if f.met), fits[0])
        locked = tuple(float(f) for f in fit.base_hz)
        return Structure(name, qv, locked, tuple(fit.speed_factors), tuple(fit.damping_ratios), fit)

    # ------------------------------------------------------------ stage 2: evaluate a candidate
    def design(self, structure: Structure, speed_factors: Sequence[float], damping_ratios: Sequence[float],
               lambda_J: float) -> Gains:  # fmt: skip
        """The bandwidth rule's design in ``structure`` with these per-mode speed factors and damping ratios.

        Parameters
        ----------
        structure
            How the joints are decoupled.
        speed_factors, damping_ratios
            Per-mode speed factors (on each mode's locked frequency) and damping ratios [-], design order.
        lambda_J
            The shaped inertia [s^2].
        """
        bw = [v * f for v, f in zip(speed_factors, structure.locked_hz, strict=True)]
        extra: dict[str, Any] = {"coupled": True} if structure.coupled else {}
        return self._design(self.robot, bandwidth_hz=bw, damping_ratio=list(damping_ratios), lambda_J=lambda_J,
                            q=structure.q, **extra)  # fmt: skip

    def settings(self, structure: Structure, speed_factor: float, damping_factor: float
                 ) -> tuple[tuple[float, ...], tuple[float, ...]]:  # fmt: skip
        """Per-mode speed factors and damping ratios of a candidate (module doc, stage 2).

        Every mode whose slowest placed pole is below ``speed_factor`` times the structure's slowest is sped
        up to it; the others keep the fit's speed.

        Parameters
        ----------
        structure
            How the joints are decoupled, with its fit.
        speed_factor, damping_factor
            The candidate's speed factor (1: the fit as it is) and damping factor [-].
        """
        z = structure.dampings(damping_factor)
        unit = structure.slowest_poles(damping_factor)
        base = np.array(structure.speed_factors)
        target = speed_factor * float(np.min(base * unit))
        s = np.maximum(base, target / unit)
        return tuple(float(v) for v in s), z

    def noise(self, structure: Structure, gains: Gains, s: tuple[float, ...], z: tuple[float, ...]) -> CommandNoise:
        """The predicted command noise of a candidate's design (``None``: no torque limits and no rate check).

        The noise does not depend on ``lambda_J`` (four placed poles fix the law in physical units), so it
        is predicted once per structure and per-mode setting.

        Parameters
        ----------
        structure, gains
            The candidate's structure and design.
        s, z
            Its per-mode speed factors and damping ratios [-] (with ``structure``, the cache's key).
        """
        key = (structure.name, s, z)
        if key not in self._noise:
            self._noise[key] = command_noise(self.robot, gains, rate_hz=self.rate_hz, q_d=self.q_d, sources=False)
        return self._noise[key]

    def evaluate(self, structure: Structure, speed_factor: float, damping_factor: float, lambda_J: float
                 ) -> Candidate | None:  # fmt: skip
        """The candidate at ``(structure, speed_factor, damping_factor, lambda_J)`` (module doc, stage 2);
        ``None``: no design, or one outside the structural conditions.

        The checks run cheapest first; a candidate that fails one is returned without the later ones
        (``least_damped`` empty, ``noise`` ``None``).

        Parameters
        ----------
        structure
            How the joints are decoupled, with its fit.
        speed_factor, damping_factor
            The candidate's speed factor (1: the fit) and damping factor (1: the fit's) [-].
        lambda_J
            The shaped inertia [s^2] of the design.
        """
        self.evaluated += 1
        s, z = self.settings(structure, speed_factor, damping_factor)
        try:
            g = self.design(structure, s, z, lambda_J)
        except FlexJointError:
            return None
        if not self.admit(g):
            return None
        cert = certify(self.robot, g, alpha=self.alpha, q_d=self.q_d)
        smallest = float(min(x.margin for x in cert.conditions))
        meets = cert.certified and smallest >= self.margin
        base = Candidate(
            speed_factor=speed_factor, damping_ratio=damping_factor, lambda_J=g.lambda_J, gains=g, certificate=cert,
            sampled_decay_rate=0.0, decay_rate=cert.decay_rate, smallest_margin=smallest, speed_factors=s,
            damping_ratios=z, meets_margin=meets, below_floor=None, within_budget=False, structure=structure.name,
            floor=self.floor,
        )  # fmt: skip
        if not meets:
            return base
        damped = tuple(least_damped(self.robot, g, self.q_d))
        if self.floor is not None and damped[0].damping_ratio < self.floor:
            return replace(base, below_floor=damped[0], least_damped=damped)
        noise = self.noise(structure, g, s, z)
        if not noise.stable:
            return replace(base, least_damped=damped, noise=noise)
        sampled = float(-np.log(noise.spectral_radius) * self.rate_hz)
        frac = noise.fraction_of_limit()
        within = self.budget is None or frac is None or float(np.max(frac)) <= self.budget
        return replace(base, sampled_decay_rate=sampled, decay_rate=float(min(sampled, cert.decay_rate)),
                       least_damped=damped, within_budget=within, noise=noise)  # fmt: skip

    # ------------------------------------------------------------ stage 3: the lines and their boundaries
    def scan(self, structure: Structure, lambda_J: float, damping_factor: float
             ) -> tuple[list[Candidate], float | None, float | None]:  # fmt: skip
        """The feasible candidates of one line, up the speed factors until the first infeasible one after a
        feasible one; and the last feasible and first infeasible speed factors (``None``: none).

        Parameters
        ----------
        structure, lambda_J, damping_factor
            The line: its structure, shaped inertia [s^2] and damping factor [-].
        """
        feasible: list[Candidate] = []
        last_ok: float | None = None
        for s in self.SPEED_FACTORS:
            c = self.evaluate(structure, s, damping_factor, lambda_J)
            if c is not None and c.feasible:
                last_ok = s
                feasible.append(c)
            elif last_ok is not None:
                return feasible, last_ok, s
        return feasible, last_ok, None

    def bisect(self, structure: Structure, feasible_s: float, infeasible_s: float, damping_factor: float,
               lambda_J: float) -> list[Candidate]:  # fmt: skip
        """The feasible candidates of a geometric bisection between a feasible and an infeasible speed factor.

        Parameters
        ----------
        structure, damping_factor, lambda_J
            The line's, as in :meth:`scan`.
        feasible_s, infeasible_s
            The last feasible and the first infeasible speed factor [-] of the line (:meth:`scan`).
        """
        lo, hi = feasible_s, infeasible_s
        out: list[Candidate] = []
        for _ in range(self.BISECTIONS):
            mid = float(np.sqrt(lo * hi))
            c = self.evaluate(structure, mid, damping_factor, lambda_J)
            if c is not None and c.feasible:
                lo = mid
                out.append(c)
            else:
                hi = mid
        return out

    def lambda_Js(self) -> list[float]:
        """The shaped inertias [s^2] of the lines: the default first, then :data:`LAMBDA_FRACTIONS`."""
        lams = [f * self.lambda_J_max for f in self.LAMBDA_FRACTIONS]
        return [self.lambda_J_default, *(v for v in lams if abs(v - self.lambda_J_default) > 1e-9 * v)]

    def search(self) -> list[Candidate]:
        """Every feasible candidate of every line and its bisection, in the order found."""
        pool: list[Candidate] = []
        for structure in self.structures:
            for lam in self.lambda_Js():
                for zeta in self.DAMPING_FACTORS:
                    found, last_ok, first_bad = self.scan(structure, lam, zeta)
                    pool += found
                    if last_ok is not None and first_bad is not None:
                        pool += self.bisect(structure, last_ok, first_bad, zeta, lam)
        return pool

    # ------------------------------------------------------------ stage 4: accept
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

    # ------------------------------------------------------------ stage 5: explain what limited it
    def limited_by(self, best: Candidate) -> str:
        """What fails or gets worse 5 % beyond ``best`` (or the search bound).

        Parameters
        ----------
        best
            The chosen candidate.
        """
        structure = next(s for s in self.structures if s.name == best.structure)
        if best.speed_factor >= self.SPEED_FACTORS[-1] * 0.999:
            return f"the search bound (speed factor {best.speed_factor:.3g})"
        beyond = self.evaluate(structure, best.speed_factor * self.STEP, best.damping_ratio, best.lambda_J)
        if beyond is None:
            return self._structure_limit(structure, best)
        if not beyond.meets_margin:
            worst = min(beyond.certificate.conditions, key=lambda c: c.margin)
            where = ", ".join(worst.group)
            return f"eq. {worst.equation}: {worst.name} [{where}] (margin {worst.margin:.3g} at 5 % faster)"
        if (poor := beyond.below_floor) is not None:
            return (
                f"the damping: 5 % faster, the least-damped mode at {poor.where} is damped {poor.damping_ratio:.2f} "
                f"({poor.frequency_hz:.3g} Hz)"
            )
        if beyond.noise is not None and not beyond.noise.stable:
            return f"the controller rate: 5 % faster, the loop sampled at {self.rate_hz:.0f} Hz is unstable"
        if not beyond.within_budget and self.budget is not None:
            return (
                f"the command budget ({100 * self.budget:.0f} % of the torque limit): 5 % faster, the predicted "
                "command noise exceeds it"
            )
        if best.floor_met and not beyond.floor_met:
            poor = min(beyond.least_damped, key=lambda d: d.damping_ratio)
            return (
                f"the damping: 5 % faster, the least-damped mode at {poor.where} is damped {poor.damping_ratio:.2f} "
                f"({poor.frequency_hz:.3g} Hz)"
            )
        return (
            f"the loop as it runs (sampled at {self.rate_hz:.0f} Hz with the derivative filters): 5 % faster it "
            f"decays at {beyond.decay_rate:.3g} 1/s instead of {best.decay_rate:.3g}"
        )

    def _structure_limit(self, structure: Structure, best: Candidate) -> str:
        """What leaves the certifiable set 5 % faster than ``best``: the mode or the gravity-free condition."""
        sv, z = self.settings(structure, best.speed_factor * self.STEP, best.damping_ratio)
        try:
            g = self.design(structure, sv, z, best.lambda_J)
        except FlexJointError as exc:
            return f"the design: 5 % faster it fails ({exc})"
        return structure_limit(self.robot, g, " at 5 % faster")

    def explain(self, best: Candidate, rejected: str | None, saturation_free: bool, budget_met: bool) -> str:
        """The result's ``limited_by``: :meth:`limited_by` (or the torque limit), what ``accept`` and the budget
        could not meet, and where the damping floor is not met.

        Parameters
        ----------
        best
            The chosen candidate.
        rejected, saturation_free
            From :meth:`choose`: the first rejection's reason (``None``: none), and whether ``accept`` accepted one.
        budget_met
            Whether a candidate met the command budget.
        """
        limited = self.limited_by(best)
        if rejected is not None and saturation_free:
            limited = f"the torque limit: a faster certified design {rejected}"
        if not saturation_free:
            limited = f"NOT free of saturation: every certified design tried {rejected}; fastest certified: {limited}"
        frac = None if best.noise is None else best.noise.fraction_of_limit()
        if not budget_met and frac is not None and self.command_budget is not None:
            k = int(np.argmax(frac))
            limited = (
                f"NOT within the command budget: no certified design of the search space keeps the predicted command "
                f"noise within {100 * self.command_budget:.0f} % of the torque limits (motor m{k + 1}: "
                f"{100 * frac[k]:.1f} % here, from its torque sensors and encoders); fastest certified: {limited}"
            )
        if not best.floor_met and self.floor is not None:
            poor = [d for d in best.least_damped if d.damping_ratio < self.floor]
            places = "; ".join(f"{d.where}: {d.damping_ratio:.2f} at {d.frequency_hz:.3g} Hz" for d in poor)
            limited += (
                f"; NOT damped {self.floor:g} everywhere: no set of constant gains of the search space damps the "
                f"least-damped mode that much at every worst case ({places})"
            )
        return limited

    # ------------------------------------------------------------ all of it
    def result(self, best: Candidate, limited: str, budget_met: bool, saturation_free: bool | None,
               evaluated: int, chosen_by: str = "search") -> CertifiedDesign:  # fmt: skip
        """The :class:`CertifiedDesign` of ``best``, its record in ``gains.design``.

        Parameters
        ----------
        best
            The chosen candidate.
        limited
            What limited it (:meth:`explain`).
        budget_met, saturation_free, evaluated
            Whether it meets the command budget, ``accept``'s verdict (``None``: no ``accept``), and how many
            candidates were evaluated for it.
        chosen_by
            ``"search"`` (:meth:`run`) or ``"default"`` (:meth:`default`, a fit as it is), recorded as
            ``design["chosen_by"]``.
        """
        noise = command_noise(self.robot, best.gains, rate_hz=self.rate_hz, q_d=self.q_d)
        slowed, softened = slowed_modes(best), softened_modes(best)
        design = dict(best.gains.design)
        design.update(
            {
                "certified": True,
                "chosen_by": chosen_by,
                "structure": best.structure,
                "speed_factor": best.speed_factor,
                "margin": self.margin,
                "limited_by": limited,
                "command_budget": self.budget,
                "command_budget_met": budget_met,
                "speed_factors": list(best.speed_factors),
                "damping_ratios": list(best.damping_ratios),
                "fitted_modes": sorted(set(slowed) | set(softened)),
                "saturation_free": saturation_free,
                "damping_floor": self.floor,
                "damping_floor_met": best.floor_met,
            }
        )
        gains = replace(best.gains, design=design)
        return CertifiedDesign(
            gains=gains, certificate=best.certificate, speed_factor=best.speed_factor,
            damping_ratio=best.damping_ratio, lambda_J=gains.lambda_J, limited_by=limited, evaluated=evaluated,
            speed_factors=best.speed_factors, slowed_modes=slowed, command_noise=noise, budget_met=budget_met,
            damping_ratios=best.damping_ratios, softened_modes=softened, saturation_free=saturation_free,
            structure=best.structure, least_damped=best.least_damped, damping_floor_met=best.floor_met,
        )  # fmt: skip

    def _finish(self, pool: list[Candidate], accept: Accept | None, budget_met: bool, before: int
                ) -> CertifiedDesign:  # fmt: skip
        best = best_candidate(pool)
        assert best is not None
        rejected: str | None = None
        saturation_free = True
        if accept is not None:
            chosen, rejected = self.choose(pool, accept)
            saturation_free = chosen is not None
            best = chosen if chosen is not None else best
        limited = self.explain(best, rejected, saturation_free, budget_met)
        free = saturation_free if accept is not None else None
        return self.result(best, limited, budget_met, free, self.evaluated - before)

    def default(self, accept: Accept | None = None) -> tuple[CertifiedDesign, bool]:
        """The default rule (module doc): the fit of the first structure (per group, then coupled) that is
        feasible and accepted, as it is; else :meth:`run`. A structure is fitted only when the ones before it
        do not hold.

        Returns the design and whether it is a fit as it is (``False``: the whole search was needed).

        Parameters
        ----------
        accept
            As in :meth:`run`.
        """
        before, i = self.evaluated, 0
        while i < len(self._made) or self._next_structure() is not None:
            c = self.evaluate(self._made[i], 1.0, 1.0, self.lambda_J_default)
            i += 1
            if c is not None and c.feasible and (accept is None or accept(c.gains) is None):
                limited = "the default rule: the paper's rule fitted to the command budget, not sped up"
                free = None if accept is None else True
                return self.result(c, limited, True, free, self.evaluated - before, "default"), True
        return self.run(accept), False

    def run(self, accept: Accept | None = None) -> CertifiedDesign:
        """The whole search (module doc); ``accept`` as in :func:`~flexjoint.stability.certified.certified_design`.

        Parameters
        ----------
        accept
            A test of a candidate's gains (:data:`Accept`), or ``None``: the fastest accepted one is chosen.
        """
        before = self.evaluated
        pool = self.search()
        budget_met = True
        if not pool and self.budget is not None:
            # no certified design meets the budget: the fastest certified one, said so
            budget_met, keep = False, self.budget
            self.budget = None
            try:
                pool = self.search()
            finally:
                self.budget = keep
        if not pool:
            raise DesignError(
                "certified design",
                f"a {self.method.upper()} design certified with margin >= {self.margin:g} and its least-damped mode "
                f"at the operating point damped >= {self.floor if self.floor is not None else 0:g} in the search space",
                self.infeasible(),
            )
        return self._finish(pool, accept, budget_met, before)

    def infeasible(self) -> str:
        """Why no candidate is feasible: the condition, the joints and the motor of the structures' fits."""
        reasons = []
        for structure in self.structures:
            c = self.evaluate(structure, 1.0, 1.0, self.lambda_J_default)
            if c is None:
                reasons.append(f"{structure.name}: the default rule's fit leaves the certificate's structure")
            elif not c.meets_margin:
                worst = min(c.certificate.conditions, key=lambda x: x.margin)
                reasons.append(f"{structure.name}: eq. {worst.equation}, {worst.name} [{', '.join(worst.group)}] "
                               f"(margin {worst.margin:.3g})")  # fmt: skip
            elif c.below_floor is not None:
                d = c.below_floor
                reasons.append(f"{structure.name}: a {d.frequency_hz:.3g} Hz mode damped {d.damping_ratio:.2f} at "
                               f"{d.where}")  # fmt: skip
            else:
                reasons.append(f"{structure.name}: the loop as sampled at {self.rate_hz:.0f} Hz")
        return "none (" + "; ".join(reasons) + ")"
