"""bench/bench_identify.py stays runnable (a short record, one case; it asserts nothing about time)."""

from __future__ import annotations

import numpy as np

from scripts import load_script


def test_bench_identify_runs() -> None:
    out = load_script("bench/bench_identify.py").main(duration=6.0, repeats=1, quiet=True, cases=["offset"])
    row = out["offset"]
    assert row["offset_error_Nm"] < 0.05 and row["K_error"] < 0.02
    assert row["trustworthy"] == 1.0
    assert np.isfinite(row["time_s"]) and row["ratio"] == row["time_s"] / row["time_plain_s"]
