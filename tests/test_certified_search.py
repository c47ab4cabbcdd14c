"""The certified search stage by stage (:class:`flexjoint.stability.certified_search.CertifiedSearch`).

One search of the test-bed per module (:meth:`CertifiedSearch.run`, which also fills the
cache of per-mode fits the stage tests then reuse); each stage against its own promise:
a candidate's recorded decay rate is the smaller of the continuous and the sampled one, a
fit keeps within the budget, a line of the grid stops at its first infeasible speed after a
feasible one, bisection stays between a feasible and an infeasible speed, the climb only
improves, ``accept`` is applied in order of the objective, and ``limited_by`` names what
fails 5 % faster.
"""

from __future__ import annotations

import copy
import dataclasses
import re

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.model import FlexibleJointRobot
from flexjoint.stability import Candidate, CertifiedDesign, CertifiedSearch, certify, least_damped


@pytest.fixture(scope="module")
def search(testbed: FlexibleJointRobot) -> CertifiedSearch:
    return CertifiedSearch(testbed)


@pytest.fixture(scope="module")
def result(search: CertifiedSearch) -> CertifiedDesign:
    return search.run()


@pytest.fixture(scope="module")
def best(search: CertifiedSearch, result: CertifiedDesign) -> Candidate:
    """The chosen candidate, evaluated again."""
    c = search.evaluate(result.speed_factor, result.damping_ratio, result.lambda_J, search.budget)
    assert c is not None
    return c


def test_the_search_is_the_public_function(search: CertifiedSearch, result: CertifiedDesign) -> None:
    """What :func:`certified_design` returns (test_certificate checks it on the test-bed): the chosen
    candidate's gains and certificate, named with the project's words."""
    assert result.certificate.certified and result.evaluated == 306  # measured; the grid, bisections, climb, beyond
    d = result.gains.design
    assert d["speed_factors"] == list(result.speed_factors) and d["damping_ratios"] == list(result.damping_ratios)
    assert not {"mode_speed_factors", "mode_damping_ratios", "damping"} & set(d)
    assert d["speed_factor"] == result.speed_factor and d["limited_by"] == result.limited_by
    assert d["fitted_modes"] == sorted(set(result.slowed_modes) | set(result.softened_modes)) == [1, 2]
    for old, new in (("speed", "speed_factor"), ("damping", "damping_ratio"), ("speeds", "speed_factors"),
                     ("dampings", "damping_ratios")):  # fmt: skip
        with pytest.warns(DeprecationWarning, match=rf"^CertifiedDesign\.{old} is deprecated, use "
                          rf"CertifiedDesign\.{new}$"):  # fmt: skip
            assert getattr(result, old) == getattr(result, new)


def test_a_candidate_records_its_objective(search: CertifiedSearch, testbed: FlexibleJointRobot) -> None:
    for s, zeta, frac in ((search.SPEED_FACTORS[5], 1.0, 0.5), (1.0, 1.25, 1.0), (0.5, 0.8, 0.25)):
        before = search.evaluated
        c = search.evaluate(s, zeta, frac * search.lambda_J_max, search.budget)
        assert search.evaluated == before + 1
        assert c is not None
        assert c.decay_rate == min(c.sampled_decay_rate, c.certificate.decay_rate)
        # the sampled decay rate is the sampled loop's: the noise does not depend on lambda_J (module doc)
        rho = fj.command_noise(testbed, c.gains, rate_hz=search.rate_hz, q_d=search.q_d).spectral_radius
        assert c.sampled_decay_rate == pytest.approx(-np.log(rho) * search.rate_hz, rel=1e-6)
        assert c.smallest_margin == min(x.margin for x in c.certificate.conditions)
        assert c.meets_margin == (c.certificate.certified and c.smallest_margin >= search.margin)
        assert c.certificate.to_dict() == certify(testbed, c.gains, alpha=search.alpha, q_d=search.q_d).to_dict()
        assert c.objective == (c.decay_rate, c.smallest_margin) and c.lambda_J == c.gains.lambda_J
        assert (c.speed_factor, c.damping_ratio) == (s, zeta)
        bw = [v * f for v, f in zip(c.speed_factors, search.locked_hz, strict=True)]
        assert c.gains.design["bandwidth_hz"] == bw and c.gains.design["damping_ratio"] == list(c.damping_ratios)
        if c.meets_margin:  # the damping floor, checked where the margin holds
            assert search.floors is not None
            low = [d for d, f in zip(least_damped(testbed, c.gains, search.q_d), search.floors, strict=True)
                   if d.damping_ratio < f]  # fmt: skip
            assert (c.below_floor is None) == (not low) and c.feasible == (not low)
        else:
            assert not c.feasible


def test_a_fit_keeps_within_the_budget_and_is_kept(search: CertifiedSearch) -> None:
    fit = search.fit(1.0, 1.0, search.budget)
    assert fit is not None and fit.met and fit.noise is not None
    frac = fit.noise.fraction_of_limit()
    assert frac is not None and float(np.max(frac)) <= search.budget  # type: ignore[operator]
    assert search.fit(1.0, 1.0, search.budget) is fit  # once per (s, zeta, budget)
    for i, (s, z) in enumerate(zip(fit.speed_factors, fit.damping_ratios, strict=True)):
        assert s <= search.base_speed_factors[i] * (1 + 1e-12)  # from the default rule's fit, only lowered
        assert z <= max(search.base_damping_ratios[i], 0.5) * (1 + 1e-12)
    # where no lowering keeps the budget: none
    assert search.fit(1.0, 1.0, 1e-4) is None
    assert search.evaluate(1.0, 1.0, search.lambda_J_default, 1e-4) is None


@pytest.fixture(scope="module")
def line(search: CertifiedSearch) -> tuple[float, float, list[Candidate], float | None, float | None]:
    lam, zeta = 0.5 * search.lambda_J_max, 1.0
    return (lam, zeta, *search.scan(lam, zeta, search.budget))


def test_a_line_of_the_grid_stops_after_its_first_infeasible_speed(search: CertifiedSearch, line) -> None:  # type: ignore[no-untyped-def]
    lam, zeta, found, last_ok, first_bad = line
    assert found and all(c.feasible for c in found)
    speeds = [c.speed_factor for c in found]
    assert speeds == sorted(speeds) and set(speeds) <= set(search.SPEED_FACTORS) and last_ok == speeds[-1]
    assert first_bad is not None  # the test-bed's lines end inside the grid
    assert search.SPEED_FACTORS.index(first_bad) == search.SPEED_FACTORS.index(last_ok) + 1
    beyond = search.evaluate(first_bad, zeta, lam, search.budget)
    assert beyond is None or not beyond.feasible


def test_bisection_stays_between_a_feasible_and_an_infeasible_speed(search: CertifiedSearch, line) -> None:  # type: ignore[no-untyped-def]
    lam, zeta, _, last_ok, first_bad = line
    out = search.bisect(last_ok, first_bad, zeta, lam, search.budget)
    assert len(out) <= search.BISECTIONS and all(c.feasible for c in out)
    speeds = [c.speed_factor for c in out]
    assert all(last_ok < s < first_bad for s in speeds) and speeds == sorted(speeds)
    # replay: every step halves the (geometric) interval, keeping a feasible lower and an infeasible upper end
    lo, hi = last_ok, first_bad
    for _ in range(search.BISECTIONS):
        mid = float(np.sqrt(lo * hi))
        if mid in speeds:
            lo = mid
        else:
            c = search.evaluate(mid, zeta, lam, search.budget)
            assert c is None or not c.feasible
            hi = mid
    assert lo == (speeds[-1] if speeds else last_ok) and hi / lo == pytest.approx((first_bad / last_ok) ** (1 / 64))


def test_the_climb_only_improves(search: CertifiedSearch, line) -> None:  # type: ignore[no-untyped-def]
    found = line[2]
    start = found[0]
    pool: list[Candidate] = []
    top = search.climb(start, pool, search.budget)
    assert top.objective >= start.objective and all(c.feasible for c in pool)
    k = round(np.log(top.speed_factor / start.speed_factor) / np.log(search.STEP))
    assert top.speed_factor == pytest.approx(start.speed_factor * search.STEP**k, rel=1e-12)
    assert len(pool) in (k, k + 1)  # each better step, and at most one more (feasible, not better)
    assert all(b.objective > a.objective for a, b in zip([start, *pool], pool[:k], strict=False))


def test_accept_is_tried_in_order_of_the_objective(search: CertifiedSearch, line) -> None:  # type: ignore[no-untyped-def]
    _, _, found, *_ = line
    c0 = found[0]
    pool = [dataclasses.replace(c0, decay_rate=r, gains=dataclasses.replace(c0.gains)) for r in (30, 50, 46, 44, 40)]
    rate = {id(c.gains): c.decay_rate for c in pool}
    assert search.choose(pool, lambda g: None) == (pool[1], None)  # the best
    tried: list[float] = []

    def faster_than(limit: float):  # type: ignore[no-untyped-def]
        def accept(g: fj.Gains) -> str | None:
            tried.append(rate[id(g)])
            return f"clips at {rate[id(g)]:g}" if rate[id(g)] > limit else None

        return accept

    # after a rejection the next tried is at least 10 % slower: 50, then not 46 (> 45) but 44
    assert search.choose(pool, faster_than(44.5)) == (pool[3], "clips at 50") and tried == [50, 44]
    tried.clear()
    assert search.choose(pool, faster_than(0.0)) == (None, "clips at 50") and tried == [50, 44, 30]


def test_limited_by_names_what_fails_5_percent_faster(search: CertifiedSearch, best: Candidate) -> None:
    """The test-bed's optimum: the proof's damping condition (eq. 60-64) fails 5 % faster."""
    text = search.limited_by(best, search.budget)
    beyond = search.evaluate(best.speed_factor * 1.05, best.damping_ratio, best.lambda_J, search.budget)
    assert beyond is not None and not beyond.meets_margin
    worst = min(beyond.certificate.conditions, key=lambda c: c.margin)
    assert text == f"eq. {worst.equation}: {worst.name} [j4, j5] (margin {worst.margin:.3g} at 5 % faster)"
    assert worst.equation == "60-64"
    # at the top of the grid: the search bound
    top = dataclasses.replace(best, speed_factor=search.SPEED_FACTORS[-1])
    assert search.limited_by(top, search.budget) == "the search bound (speed factor 5)"
    # where 5 % faster no fit keeps the budget: the budget
    assert search.limited_by(best, 1e-4).startswith("the command budget (0 % of the torque limit): 5 % faster, no ")


def test_limited_by_names_the_damping_or_the_sampled_loop(search: CertifiedSearch, line) -> None:  # type: ignore[no-untyped-def]
    lam, zeta, found, *_ = line
    slow = found[0]  # the slowest feasible speed of the line: 5 % faster is feasible too, and decays ...
    beyond = search.evaluate(slow.speed_factor * 1.05, zeta, lam, search.budget)
    assert beyond is not None and beyond.feasible
    assert search.limited_by(slow, search.budget) == (
        f"the loop as it runs (sampled at 3000 Hz with the derivative filters): 5 % faster it decays at "
        f"{beyond.decay_rate:.3g} 1/s instead of {slow.decay_rate:.3g}"
    )
    strict = copy.copy(search)
    strict.floors = [0.99]  # ... but not with a mode damped 0.99 or better
    text = strict.limited_by(slow, search.budget)
    assert re.fullmatch(r"the damping: 5 % faster, the least-damped mode at q_d is damped 0\.\d\d \(.* Hz\)", text)


def test_explain_adds_what_the_budget_and_accept_did(search: CertifiedSearch, best: Candidate) -> None:
    noise = fj.command_noise(search.robot, best.gains, rate_hz=search.rate_hz, q_d=search.q_d)
    core = search.limited_by(best, search.budget)
    notes = "; the command budget changed the damping of mode(s) 1, 2; the command budget slowed mode(s) 1"
    assert search.softened(best) == (1, 2) and search.slowed(best) == (1,)
    assert search.explain(best, search.budget, None, True, True, noise) == core + notes
    assert search.explain(best, search.budget, "clips m2", True, True, noise) == (
        "the torque limit: a faster certified design clips m2" + notes
    )
    assert search.explain(best, search.budget, "clips m2", False, True, noise) == (
        f"NOT free of saturation: every certified design tried clips m2; fastest certified: {core}{notes}"
    )
    # no certified design met the budget (then the search ran without it): said first, the motor named
    unmet = search.explain(best, None, None, True, False, noise)
    assert unmet == (
        "NOT within the command budget: no certified design of the search space keeps the predicted command noise "
        "within 5 % of the torque limits (motor m2: 4.7 % here, from its torque sensors and encoders); fastest "
        f"certified: {search.limited_by(best, None)}{notes}"
    )
