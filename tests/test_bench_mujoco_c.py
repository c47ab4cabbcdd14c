"""bench/bench_mujoco_c.py stays runnable (tiny size; it prints figures and asserts nothing about time)."""

from __future__ import annotations

import numpy as np
import pytest

from flexjoint.export.compiled import compiler
from scripts import load_script

pytest.importorskip("mujoco")


@pytest.mark.skipif(compiler() is None, reason="no C compiler: 'cc' (or $CC) is not on the path")
def test_bench_mujoco_c_runs() -> None:
    out = load_script("bench/bench_mujoco_c.py").main(duration=0.2, quiet=True)
    assert all(np.isfinite(v) and v >= 0 for v in out.values())
    assert out["c_regulator_controller_us"] > 0 and out["c_tracking_mujoco_us"] > 0
    period = out["c_regulator_controller_us"] + out["c_regulator_mujoco_us"]
    assert out["python_loop_over_c"] == pytest.approx(out["python_loop_period_us"] / period)
    assert out["c_regulator_max_q_difference_rad"] < 1e-6 and out["c_tracking_max_q_difference_rad"] < 1e-6
