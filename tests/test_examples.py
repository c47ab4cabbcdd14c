"""The scripts in examples/ run headless and say what the docs say they say."""

from __future__ import annotations

from pathlib import Path

import pytest

from scripts import ROOT, load_script

EXAMPLES = sorted((ROOT / "examples").glob("*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("MPLBACKEND", "Agg")
    load_script(f"examples/{path.name}").main()
    assert capsys.readouterr().out.strip()


def test_design_and_certify_reports_the_papers_ordering() -> None:
    out = load_script("examples/design_and_certify.py").main()
    assert out["MIMO"]["verdict"] == "certified"
    assert out["SISO"]["verdict"] != "certified"
    assert out["SISO"]["pole_error"] > 5 * out["MIMO"]["pole_error"]
