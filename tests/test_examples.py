"""The scripts in examples/ run headless and say what the docs say they say."""

from __future__ import annotations

from pathlib import Path

import pytest

from scripts import ROOT, load_script

EXAMPLES = sorted((ROOT / "examples").glob("*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("MPLBACKEND", "Agg")
    main = load_script(f"examples/{path.name}").main
    import inspect

    # a study with a small configuration runs that one (its full grid is the docs' figure; its claims are tested below)
    main(quick=True) if "quick" in inspect.signature(main).parameters else main()
    assert capsys.readouterr().out.strip()


def test_design_and_certify_reports_the_papers_ordering() -> None:
    out = load_script("examples/design_and_certify.py").main()
    assert out["MIMO"]["verdict"] == "certified"
    assert out["SISO"]["verdict"] != "certified"
    assert out["SISO"]["pole_error"] > 5 * out["MIMO"]["pole_error"]


def test_coupling_study_scales_the_coupling_and_reads_the_claims() -> None:
    """examples/coupling_study.py: c = 1 is the test-bed, c = 0 decouples K and M; without coupling the two
    controllers nearly coincide, with it MIMO's joint-4 error is lower (docs/simulation.md)."""
    mod = load_script("examples/coupling_study.py")
    import numpy as np

    import flexjoint as fj

    base = fj.load_model("testbed-45")
    np.testing.assert_array_equal(mod.scaled(base, 1.0).K, base.K)
    zero = mod.scaled(base, 0.0)
    assert zero.K[0, 1] == 0.0 and zero.mass_matrix(np.zeros(2))[0, 1] == 0.0
    assert np.allclose(np.diag(zero.K), np.diag(base.K))
    out = mod.main(quick=True)
    rel = out["relative"]
    response = rel["the torque of joint 4 responds faster"]
    error = rel["the position error of joint 4 is considerably lower"]
    assert np.all(np.abs(response[0]) < 0.05) and np.all(np.abs(error[0]) < 0.01)  # c = 0
    assert error[1, 1] > 0.0  # c = 1, factor 1.5: the default comparison's claim (3)
    # under the command budget: at factor 1 neither design changes, at 1.5 MIMO's fast mode does
    assert out["changed"][1, 0] == "" and out["changed"][1, 1] == "M"
