"""bench/bench_integration.py stays runnable (tiny size; it prints figures and asserts nothing about time)."""

from __future__ import annotations

import numpy as np
import pytest

from scripts import load_script

pytest.importorskip("mujoco")


def test_bench_integration_runs() -> None:
    out = load_script("bench/bench_integration.py").main(duration=0.2, repeats=1, quiet=True)
    for mode in ("per-period", "fast", "exact", "mujoco"):
        assert np.isfinite(out[f"{mode}_rtf"]) and out[f"{mode}_rtf"] > 0
    assert out["fast_over_per_period"] == pytest.approx(out["fast_rtf"] / out["per-period_rtf"])
    # the exact mode is the converged one; fast and per-period freeze the rigid body alike
    assert out["exact_error_rad"] < 1e-9
    assert out["fast_error_rad"] == pytest.approx(out["per-period_error_rad"], rel=1e-6)
