"""bench/bench_mujoco.py stays runnable (tiny size; it prints figures and asserts nothing about time)."""

from __future__ import annotations

import numpy as np
import pytest

from scripts import load_script

pytest.importorskip("mujoco")


def test_bench_mujoco_runs() -> None:
    mod = load_script("bench/bench_mujoco.py")
    out = mod.main(duration=0.1, quiet=True)
    assert {"mujoco_rtf", "flexjoint_rtf", "ratio", "max_q_difference_rad"} <= set(out)
    assert all(np.isfinite(v) for v in out.values())
    assert out["mujoco_rtf"] > 0 and out["flexjoint_rtf"] > 0
    assert out["ratio"] == pytest.approx(out["flexjoint_rtf"] / out["mujoco_rtf"])
    # the same arm under the same controller: 0.05 s at rest, then 0.05 s of the move (measured: 2e-6 rad)
    assert out["max_q_difference_rad"] < 1e-4
