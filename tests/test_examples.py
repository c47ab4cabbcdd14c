"""The scripts in examples/ run headless and say what the docs say they say."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.py"))


def _load(path: Path):  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("MPLBACKEND", "Agg")
    _load(path).main()
    assert capsys.readouterr().out.strip()


def test_design_and_certify_reports_the_papers_ordering() -> None:
    out = _load(Path(__file__).parent.parent / "examples" / "design_and_certify.py").main()
    assert out["MIMO"]["verdict"] == "certified"
    assert out["SISO"]["verdict"] != "certified"
    assert out["SISO"]["pole_error"] > 5 * out["MIMO"]["pole_error"]
