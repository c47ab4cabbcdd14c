"""bench/bench_robustness.py stays runnable (tiny size; it prints figures and asserts nothing about time)."""

from __future__ import annotations

import numpy as np
import pytest

from scripts import load_script


@pytest.mark.slow
def test_bench_robustness_runs() -> None:
    out = load_script("bench/bench_robustness.py").main(scale=0.005, quiet=True)
    for name in ("testbed-45", "medical-7dof"):
        s, d = out[f"{name}_serial_samples_per_s"], out[f"{name}_dask_samples_per_s"]
        assert np.isfinite(s) and np.isfinite(d) and s > 0 and d > 0
        assert out[f"{name}_speedup"] == pytest.approx(d / s)
        assert 0.0 < out[f"{name}_workers_share"] <= 1.0


def test_bench_robustness_command_runs() -> None:
    out = load_script("bench/bench_robustness.py").command(samples=40, turns=1, quiet=True)
    assert out["serial_s"] > 0 and out["workers_s"] > 0 and out["same_summary"] == 1.0 and out["ceiling"] > 0
    assert out["speedup"] == pytest.approx(out["serial_s"] / out["workers_s"])
