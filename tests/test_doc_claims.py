"""What the docs claim, checked: the certified design is the fastest certified one, and the
example prints the figures that ``docs/model.md`` quotes, computed, not just some text."""

from __future__ import annotations

import re

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.model import FlexibleJointRobot
from scripts import load_script


@pytest.fixture(scope="module")
def best(testbed: FlexibleJointRobot) -> fj.CertifiedDesign:
    return fj.certified_design(testbed)


def margin_ok(cert: fj.Certificate, margin: float) -> bool:
    return cert.certified and min(c.margin for c in cert.conditions) >= margin


def test_a_design_5_percent_faster_fails_its_certificate(testbed: FlexibleJointRobot, best) -> None:  # type: ignore[no-untyped-def]
    """docs/stability.md: the search maximises the decay rate subject to the certificate with margin 0.05,
    and names the condition that fails first just beyond the optimum."""
    assert margin_ok(best.certificate, 0.05)
    f0 = [m.locked_hz for m in fj.design_mimo(testbed).modes]
    for factor in (1.05, 1.1, 1.25):
        faster = fj.design_mimo(
            testbed, bandwidth_hz=[factor * best.speed * f for f in f0], damping=best.damping, lambda_J=best.lambda_J
        )
        cert = fj.certify(testbed, faster)
        assert cert.decay_rate > best.certificate.decay_rate  # faster indeed
        assert not margin_ok(cert, 0.05), factor
        if factor == 1.05:
            worst = cert.limiting()
            assert best.limited_by.startswith(f"eq. {worst.equation}: {worst.name}")
            assert f"margin {worst.margin:.3g} at 5 % faster" in best.limited_by
    # and the speed it reports is the one its gains were designed with
    again = fj.design_mimo(
        testbed, bandwidth_hz=[best.speed * f for f in f0], damping=best.damping, lambda_J=best.lambda_J
    )
    np.testing.assert_allclose(again.K_P, best.gains.K_P, rtol=1e-12)


def test_no_other_damping_or_lambda_J_of_the_search_space_is_faster(testbed: FlexibleJointRobot, best) -> None:  # type: ignore[no-untyped-def]
    """Every other (damping, lambda_J) of the search space, at the speed it would need to beat the
    optimum's decay rate, is not certified with the margin (sampled on the search's own grid)."""
    from flexjoint.stability import certified as search

    f0 = [m.locked_hz for m in fj.design_mimo(testbed).modes]
    J_K = [(testbed.block(testbed.J, gi), g.stiffness) for gi, g in enumerate(testbed.groups)]
    lam_max = fj.design.default_lambda_J(J_K, fraction=1.0)
    for frac in search._LAMBDA_FRACTIONS:
        for zeta in search._DAMPINGS:
            for s in search._SPEEDS:
                try:
                    g = fj.design_mimo(testbed, bandwidth_hz=[s * f for f in f0], damping=zeta, lambda_J=frac * lam_max)
                except fj.FlexJointError:
                    continue
                cert = fj.certify(testbed, g)
                if margin_ok(cert, 0.05):
                    assert cert.decay_rate <= best.certificate.decay_rate * (1 + 1e-9), (frac, zeta, s)


def test_the_example_prints_the_figures_the_docs_quote(capsys: pytest.CaptureFixture[str]) -> None:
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
    robot = fj.load_model("testbed-45")
    assert rate == pytest.approx(fj.certify(robot, fj.certified_design(robot).gains).decay_rate, abs=0.05)
