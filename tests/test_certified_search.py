"""The certified search stage by stage (:class:`flexjoint.stability.certified_search.CertifiedSearch`).

One search of the test-bed and one of a 6-joint arm per module; each stage against its own promise:
every candidate stays inside the certifiable set (the structural and gravity-free conditions), a
candidate's recorded decay rate is the smaller of the continuous and the sampled one, a candidate speeds
up only the modes slower than its target, a line stops at its first infeasible speed after a feasible one,
bisection stays between a feasible and an infeasible speed, ``accept`` is applied in order of the
objective, the whole search is at least as fast as the default rule, and ``limited_by`` names what fails
5 % faster.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.design.budget_fitter import structural
from flexjoint.model import FlexibleJointRobot
from flexjoint.stability import Candidate, CertifiedDesign, CertifiedSearch, certify, least_damped
from flexjoint.stability.certificate import gravity_free_margin

UR5 = Path(__file__).parent / "data" / "ur5" / "ur5.yaml"


@pytest.fixture(scope="module")
def search(testbed: FlexibleJointRobot) -> CertifiedSearch:
    return CertifiedSearch(testbed)


@pytest.fixture(scope="module")
def result(search: CertifiedSearch) -> CertifiedDesign:
    return search.run()


@pytest.fixture(scope="module")
def arm() -> FlexibleJointRobot:
    return fj.load_model(UR5)


@pytest.fixture(scope="module")
def arm_search(arm: FlexibleJointRobot) -> CertifiedSearch:
    return CertifiedSearch(arm)


def test_the_search_records_its_choice(search: CertifiedSearch, result: CertifiedDesign) -> None:
    """The chosen candidate's gains and certificate, its record named with the project's words."""
    assert result.certificate.certified and result.evaluated > 0 and result.structure == "groups"
    d = result.gains.design
    assert d["speed_factors"] == list(result.speed_factors) and d["damping_ratios"] == list(result.damping_ratios)
    assert d["speed_factor"] == result.speed_factor and d["limited_by"] == result.limited_by
    assert d["structure"] == "groups" and d["damping_floor"] == 0.3 and d["damping_floor_met"] is True
    assert d["fitted_modes"] == sorted(set(result.slowed_modes) | set(result.softened_modes))
    assert [x.where for x in result.least_damped] == [x.where for x in least_damped(search.robot, result.gains)]
    for old, new in (("speed", "speed_factor"), ("damping", "damping_ratio"), ("speeds", "speed_factors"),
                     ("dampings", "damping_ratios")):  # fmt: skip
        with pytest.warns(DeprecationWarning, match=rf"^CertifiedDesign\.{old} is deprecated, use "
                          rf"CertifiedDesign\.{new}$"):  # fmt: skip
            assert getattr(result, old) == getattr(result, new)


def test_every_fit_and_candidate_stays_inside_the_certifiable_set(
    search: CertifiedSearch, arm_search: CertifiedSearch
) -> None:
    """Issue 27: the budget fit and every candidate keep ``k_P > 0``, ``1 + k_T > 0`` and the gravity-free
    conditions with the margin (by construction, not by luck)."""
    for s in (search, arm_search):
        for st in s.structures:
            assert st.fit is not None and st.fit.gains is not None and structural(st.fit.gains)
            assert gravity_free_margin(s.robot, st.fit.gains) >= s.margin
            for speed in (1.0, 1.6, 3.0, 6.0):
                c = s.evaluate(st, speed, 1.0, s.lambda_J_default)
                if c is not None:
                    assert all(m.k_P > 0 and 1 + m.k_T > 0 for m in c.gains.modes)
                    assert gravity_free_margin(s.robot, c.gains) >= s.margin


def test_a_candidate_records_its_objective(search: CertifiedSearch, testbed: FlexibleJointRobot) -> None:
    st = search.structures[0]
    for speed, frac in ((1.0, 0.5), (1.3, 1.0), (1.1, 0.25)):
        before = search.evaluated
        c = search.evaluate(st, speed, 1.0, frac * search.lambda_J_max)
        assert search.evaluated == before + 1
        assert c is not None and c.meets_margin
        assert c.decay_rate == min(c.sampled_decay_rate, c.certificate.decay_rate)
        rho = fj.command_noise(testbed, c.gains, rate_hz=search.rate_hz, q_d=search.q_d).spectral_radius
        assert c.sampled_decay_rate == pytest.approx(-np.log(rho) * search.rate_hz, rel=1e-6)
        assert c.smallest_margin == min(x.margin for x in c.certificate.conditions)
        assert c.certificate.to_dict() == certify(testbed, c.gains, alpha=search.alpha, q_d=search.q_d).to_dict()
        assert c.objective == (c.floor_met, c.decay_rate, c.smallest_margin) and c.lambda_J == c.gains.lambda_J
        low = [d for d in least_damped(testbed, c.gains, search.q_d) if d.damping_ratio < 0.3]
        assert c.floor_met == (not low)
        frac_noise = c.noise.fraction_of_limit() if c.noise is not None else None
        assert frac_noise is not None and c.within_budget == (float(np.max(frac_noise)) <= 0.05)


def test_a_candidate_speeds_up_only_its_slow_modes(arm_search: CertifiedSearch) -> None:
    """Every mode slower than the target (the speed factor times the fit's slowest pole) is raised to it;
    the others keep the fit's setting; speed factor 1 is the fit."""
    for st in arm_search.structures:
        assert arm_search.settings(st, 1.0, 1.0) == (pytest.approx(st.speed_factors), st.damping_ratios)
        s, z = arm_search.settings(st, 2.0, 1.0)
        unit = st.slowest_poles(1.0)
        target = 2.0 * float(np.min(np.array(st.speed_factors) * unit))
        placed = np.array(s) * unit
        assert np.all(placed >= target * (1 - 1e-12)) and z == st.damping_ratios
        for i, base in enumerate(st.speed_factors):
            assert s[i] == base or placed[i] == pytest.approx(target)


@pytest.fixture(scope="module")
def line(search: CertifiedSearch) -> tuple[float, list[Candidate], float | None, float | None]:
    lam = search.lambda_J_default
    return (lam, *search.scan(search.structures[0], lam, 1.0))


def test_a_line_stops_after_its_first_infeasible_speed(search: CertifiedSearch, line) -> None:  # type: ignore[no-untyped-def]
    lam, found, last_ok, first_bad = line
    assert found and all(c.feasible for c in found)
    speeds = [c.speed_factor for c in found]
    assert speeds == sorted(speeds) and set(speeds) <= set(search.SPEED_FACTORS) and last_ok == speeds[-1]
    assert first_bad is not None  # the test-bed's lines end inside the grid
    assert search.SPEED_FACTORS.index(first_bad) == search.SPEED_FACTORS.index(last_ok) + 1
    beyond = search.evaluate(search.structures[0], first_bad, 1.0, lam)
    assert beyond is None or not beyond.feasible


def test_bisection_stays_between_a_feasible_and_an_infeasible_speed(search: CertifiedSearch, line) -> None:  # type: ignore[no-untyped-def]
    lam, _, last_ok, first_bad = line
    out = search.bisect(search.structures[0], last_ok, first_bad, 1.0, lam)
    assert len(out) <= search.BISECTIONS and all(c.feasible for c in out)
    assert all(last_ok < c.speed_factor < first_bad for c in out)


def test_accept_is_tried_in_order_of_the_objective(line) -> None:  # type: ignore[no-untyped-def]
    _, found, _, _ = line
    tried: list[float] = []

    def refuse_fast(g: fj.Gains) -> str | None:
        tried.append(float(g.K_P[0, 0]))
        return "it is too fast" if len(tried) < 2 else None

    chosen, why = CertifiedSearch.choose(found, refuse_fast)
    ordered = sorted(found, key=lambda c: c.objective, reverse=True)
    assert chosen is not None and why == "it is too fast" and tried[0] == float(ordered[0].gains.K_P[0, 0])
    assert chosen.decay_rate <= 0.9 * ordered[0].decay_rate * (1 + 1e-12)
    assert CertifiedSearch.choose(found, lambda g: "never") == (None, "never")


def test_the_search_is_at_least_as_fast_as_the_default(arm_search: CertifiedSearch) -> None:
    """Issue 27: the default rule's fits are the search's first candidates; on the 6-joint arm the coupled
    structure is chosen and at least twice as fast as the per-group paper rule."""
    assert [s.name for s in arm_search.structures] == ["groups", "coupled"]
    default, as_fitted = arm_search.default()
    full = arm_search.run()
    assert as_fitted and full.certificate.decay_rate >= default.certificate.decay_rate
    assert full.structure == default.structure == "coupled"
    paper = certify(arm_search.robot, fj.design_mimo(arm_search.robot)).decay_rate
    assert full.certificate.decay_rate >= 2.0 * paper
    assert full.least_damped[0].damping_ratio >= 0.3 and full.certificate.certified


def test_limited_by_names_what_fails_5_percent_faster(search: CertifiedSearch, result: CertifiedDesign) -> None:
    patterns = (
        r"^eq\. [0-9, -]+: .+ \[j4, j5\] \(margin -?[0-9.e-]+ at 5 % faster\)$",
        r"^eq\. 43: K \+ K_T positive definite \[j4, j5\] \(mode \d: 1 \+ k_T = -?[0-9.e-]+ at 5 % faster\)$",
        r"^the damping: 5 % faster, the least-damped mode at .+ is damped 0\.\d\d \([0-9.]+ Hz\)$",
        r"^the loop as it runs \(sampled at 3000 Hz with the derivative filters\): 5 % faster it decays at ",
        r"^the command budget \(5 % of the torque limit\): 5 % faster",
        r"^the controller rate: 5 % faster",
    )
    assert any(re.match(p, result.limited_by) for p in patterns), result.limited_by


def test_no_feasible_design_names_the_condition(testbed: FlexibleJointRobot) -> None:
    """Nothing certified (a SISO design of the test-bed's coupled joints): the error names the condition."""
    with pytest.raises(fj.DesignError, match=r"^certified design: expected a SISO design certified with margin "
                       r">= 0\.05 .+, got none \(groups: eq\. 22, 36, the controller uses the plant's K"):  # fmt: skip
        CertifiedSearch(testbed, method="siso").run()
