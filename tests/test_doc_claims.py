"""What the docs claim, checked: the certified design is the fastest allowed one, and the
example prints the figures that ``docs/model.md`` quotes, computed, not just some text."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.design import command_noise, default_lambda_J
from flexjoint.model import FlexibleJointRobot
from scripts import load_script


@pytest.fixture(scope="module")
def best(testbed: FlexibleJointRobot) -> fj.CertifiedDesign:
    return fj.certified_design(testbed, command_budget=None)


def margin_ok(cert: fj.Certificate, margin: float) -> bool:
    return cert.certified and min(c.margin for c in cert.conditions) >= margin


def running_decay(robot: FlexibleJointRobot, gains: fj.Gains) -> float | None:
    """The search's objective: the decay rate [1/s] of the loop as it runs (sampled at 3 kHz), None if unstable."""
    cn = command_noise(robot, gains)
    if not cn.stable:
        return None
    return min(-np.log(cn.spectral_radius) * cn.rate_hz, fj.certify(robot, gains).decay_rate)


def test_a_design_5_percent_faster_is_not_allowed(testbed: FlexibleJointRobot, best, testbed_mimo: fj.Gains) -> None:  # type: ignore[no-untyped-def]
    """docs/stability.md: the search maximises the decay rate of the loop as it runs, subject to the certificate
    with margin 0.05, and names what stops it just beyond the optimum: here the proof's damping condition (and
    the loop as sampled, which 5 % faster is unstable too)."""
    assert margin_ok(best.certificate, 0.05)
    assert best.limited_by.startswith("eq. 60-64: -dV/dt positive definite (enough damping) [j4, j5]")
    f0 = [m.locked_hz for m in testbed_mimo.modes]

    def at(factor: float) -> fj.Gains:
        bw = [factor * v * f for v, f in zip(best.speed_factors, f0, strict=True)]
        return fj.design_mimo(testbed, bandwidth_hz=bw, damping_ratio=list(best.damping_ratios), lambda_J=best.lambda_J)

    for factor in (1.05, 1.1, 1.25):
        assert not margin_ok(fj.certify(testbed, at(factor)), 0.05), factor
        assert not command_noise(testbed, at(factor)).stable, factor
    # and the speeds it reports are the ones its gains were designed with
    np.testing.assert_allclose(at(1.0).K_P, best.gains.K_P, rtol=1e-12)


def test_no_other_point_of_the_search_grid_is_faster(testbed: FlexibleJointRobot, best, testbed_mimo: fj.Gains) -> None:  # type: ignore[no-untyped-def]
    """Every (damping, lambda_J, speed) of the search grid that is certified with the margin and stable as
    sampled decays no faster than the optimum."""
    from flexjoint.stability.certified_search import CertifiedSearch

    f0 = [m.locked_hz for m in testbed_mimo.modes]
    J_K = [(testbed.block(testbed.J, gi), g.stiffness) for gi, g in enumerate(testbed.groups)]
    lam_max = default_lambda_J(J_K, fraction=1.0)
    goal = running_decay(testbed, best.gains)
    assert goal is not None
    for frac in CertifiedSearch.LAMBDA_FRACTIONS:
        for zeta in CertifiedSearch.DAMPING_RATIOS:
            for s in CertifiedSearch.SPEED_FACTORS:
                try:
                    bw = [s * f for f in f0]
                    g = fj.design_mimo(testbed, bandwidth_hz=bw, damping_ratio=zeta, lambda_J=frac * lam_max)
                except fj.FlexJointError:
                    continue
                if margin_ok(fj.certify(testbed, g), 0.05) and (rate := running_decay(testbed, g)) is not None:
                    assert rate <= goal * (1 + 1e-9), (frac, zeta, s)


def test_the_budgeted_design_keeps_its_budget(
    testbed: FlexibleJointRobot, testbed_mimo: fj.Gains, certified_testbed: fj.CertifiedDesign
) -> None:
    """The default search keeps the predicted command noise within 5 % of each torque limit and says which
    modes it changed; the design 5 % faster (its mode speeds) breaks the budget, the certificate or the
    sampled loop's stability."""
    b = certified_testbed
    assert b.budget_met and b.command_noise is not None
    frac = b.command_noise.fraction_of_limit()
    assert frac is not None and float(np.max(frac)) <= 0.05
    assert b.softened_modes and "the command budget changed the damping of mode(s) 1" in b.limited_by
    f0 = [m.locked_hz for m in testbed_mimo.modes]
    bw = [1.05 * v * f for v, f in zip(b.speed_factors, f0, strict=True)]
    faster = fj.design_mimo(testbed, bandwidth_hz=bw, damping_ratio=list(b.damping_ratios), lambda_J=b.lambda_J)
    noise = command_noise(testbed, faster).fraction_of_limit()
    assert not margin_ok(fj.certify(testbed, faster), 0.05) or noise is None or float(np.max(noise)) > 0.05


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
