"""bench/bench_measurements.py stays runnable (a short record, one turn, this tree against itself)."""

from __future__ import annotations

from pathlib import Path

import pytest

from scripts import ROOT, load_script


@pytest.mark.slow
def test_bench_measurements_runs(capsys: pytest.CaptureFixture[str]) -> None:
    runs = load_script("bench/bench_measurements.py").main(["--old", str(ROOT), "--duration", "4", "--rate-hz",
                                                            "2000", "--turns", "1"])  # fmt: skip
    assert [r["code"] for r in runs["old"] + runs["new"]] == [0, 0]
    out = capsys.readouterr().out
    assert "largest stiffness difference between the two: 0 N m/rad" in out
    assert Path(ROOT / "bench" / "bench_measurements.py").is_file()
