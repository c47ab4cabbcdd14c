"""bench/bench_batch.py stays runnable (tiny size; it prints figures and asserts nothing about time)."""

from __future__ import annotations

import numpy as np
import pytest

from scripts import load_script


def test_bench_batch_runs() -> None:
    out = load_script("bench/bench_batch.py").main(runs=2, duration=0.1, repeats=1, quiet=True)
    for name in ("one_at_a_time", "batch_1_thread", "batch_all_cores", "perturbed_plants", "processes_all_cores"):
        assert np.isfinite(out[f"{name}_sims_per_s"]) and out[f"{name}_sims_per_s"] > 0
    assert out["speedup"] == pytest.approx(out["batch_all_cores_sims_per_s"] / out["one_at_a_time_sims_per_s"])
    assert out["runs"] == 2
    assert out["speedup_per_turn"] > 0 and out["processes_per_turn"] > 0
