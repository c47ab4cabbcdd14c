"""What the docs claim, checked: the certified design is the fastest allowed one, and the
example prints the figures that ``docs/model.md`` quotes, computed, not just some text."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.design import command_noise
from flexjoint.model import FlexibleJointRobot
from flexjoint.stability.certified_search import CertifiedSearch
from scripts import load_script


@pytest.fixture(scope="module")
def search(testbed: FlexibleJointRobot) -> CertifiedSearch:
    return CertifiedSearch(testbed, command_budget=None)


@pytest.fixture(scope="module")
def best(search: CertifiedSearch) -> fj.CertifiedDesign:
    return search.run()


def margin_ok(cert: fj.Certificate, margin: float) -> bool:
    return cert.certified and min(c.margin for c in cert.conditions) >= margin


def running_decay(robot: FlexibleJointRobot, gains: fj.Gains) -> float | None:
    """The search's objective: the decay rate [1/s] of the loop as it runs (sampled at 3 kHz), None if unstable."""
    cn = command_noise(robot, gains)
    if not cn.stable:
        return None
    return min(-np.log(cn.spectral_radius) * cn.rate_hz, fj.certify(robot, gains).decay_rate)


def test_a_design_5_percent_faster_is_not_allowed(testbed: FlexibleJointRobot, search: CertifiedSearch, best) -> None:  # type: ignore[no-untyped-def]
    """docs/stability.md: the search maximises the decay rate of the loop as it runs, subject to the certificate
    with margin 0.05, and names what stops it just beyond the optimum: here the proof's damping condition."""
    assert margin_ok(best.certificate, 0.05)
    assert best.limited_by.startswith("eq. 60-64: -dV/dt positive definite (enough damping) [j4, j5]")
    structure = search.structures[0]
    for factor in (1.05, 1.1, 1.25):
        c = search.evaluate(structure, best.speed_factor * factor, best.damping_ratio, best.lambda_J)
        assert c is None or not c.feasible, factor
    # the speeds it reports are the ones its gains were designed with, and its gains are the paper's law
    f0 = structure.locked_hz
    bw = [v * f for v, f in zip(best.speed_factors, f0, strict=True)]
    again = fj.design_mimo(testbed, bandwidth_hz=bw, damping_ratio=list(best.damping_ratios), lambda_J=best.lambda_J)
    np.testing.assert_allclose(again.K_P, best.gains.K_P, rtol=1e-12)
    assert running_decay(testbed, best.gains) == pytest.approx(
        min(best.certificate.decay_rate, -np.log(command_noise(testbed, best.gains).spectral_radius) * 3000.0)
    )


def test_no_other_point_of_the_search_is_faster(search: CertifiedSearch, best) -> None:  # type: ignore[no-untyped-def]
    """Every candidate of every line (each structure, each lambda_J, each speed factor of the grid) that is
    feasible decays no faster than the optimum, counting the damping at the worst cases first."""
    goal = (best.damping_floor_met, min(best.certificate.decay_rate, running_decay(search.robot, best.gains) or 0.0))
    for structure in search.structures:
        for lam in search.lambda_Js():
            for s in search.SPEED_FACTORS:
                c = search.evaluate(structure, s, 1.0, lam)
                if c is not None and c.feasible:
                    assert (c.floor_met, c.decay_rate) <= (goal[0], goal[1] * (1 + 1e-9)), (lam, s)


def test_the_budgeted_design_keeps_its_budget(
    testbed: FlexibleJointRobot, certified_testbed: fj.CertifiedDesign
) -> None:
    """The default search keeps the predicted command noise within 5 % of each torque limit and records which
    modes the budget changed; the design 5 % faster breaks the budget, the certificate, the certifiable set or
    the sampled loop's stability."""
    b = certified_testbed
    assert b.budget_met and b.command_noise is not None
    frac = b.command_noise.fraction_of_limit()
    assert frac is not None and float(np.max(frac)) <= 0.05
    assert b.softened_modes == (1,) and b.gains.design["fitted_modes"] == [1]
    search = CertifiedSearch(testbed)
    c = search.evaluate(search.structures[0], b.speed_factor * 1.05, b.damping_ratio, b.lambda_J)
    assert c is None or not c.feasible


def test_the_example_prints_the_figures_the_docs_quote(
    capsys: pytest.CaptureFixture[str], testbed: FlexibleJointRobot, certified_testbed: fj.CertifiedDesign
) -> None:
    """docs/model.md: SISO misses its poles by 42 % on the coupled test-bed, MIMO is within 4 %."""
    out = load_script("examples/design_and_certify.py").main()
    text = capsys.readouterr().out
    printed = {
        name: float(m.group(1))
        for name in ("MIMO", "SISO")
        if (m := re.search(rf"^{name}: .*pole error on the coupled plant ([\d.]+) %$", text, re.M))
    }
    assert set(printed) == {"MIMO", "SISO"}, text
    for name in ("MIMO", "SISO"):
        assert printed[name] == pytest.approx(100 * out[name]["pole_error"], abs=0.05)  # type: ignore[index]
    assert printed["MIMO"] < 4.05 and printed["SISO"] == pytest.approx(42.0, abs=1.0)
    # the certified design's decay rate as printed is certify's on the printed design
    rate = float(re.search(r"certified design: decay rate ([\d.]+) 1/s", text).group(1))  # type: ignore[union-attr]
    assert rate == pytest.approx(fj.certify(testbed, certified_testbed.gains).decay_rate, abs=0.05)


def test_the_cli_budget_option(capsys: pytest.CaptureFixture[str]) -> None:
    from flexjoint.cli import main

    assert main(["design", "testbed-45", "--certified", "--command-budget", "0", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["design"]["command_budget"] is None and data["design"]["command_budget_met"] is True
    assert main(["design", "testbed-45", "--certified", "--command-budget", "1.5"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == (
        "flexjoint: error: --command-budget: expected a share of the torque limit in [0, 1) (0 for none), got 1.5"
    )
