"""bench/bench_peer.py stays runnable (tiny size; it prints figures and asserts nothing about time)."""

from __future__ import annotations

import numpy as np
import pytest

from flexjoint.export.compiled import compiler
from scripts import load_script

pytest.importorskip("mujoco")


@pytest.mark.skipif(compiler() is None, reason="no C compiler: 'cc' (or $CC) is not on the path")
def test_bench_peer_runs() -> None:
    out = load_script("bench/bench_peer.py").main(duration=0.05, repeats=1, quiet=True, arms=("ur5",))
    assert all(np.isfinite(v) and v > 0 for v in out.values())
    assert out["ur5_fast_over_implicitfast"] == pytest.approx(out["ur5_fast_us"] / out["ur5_implicitfast_us"])
    assert out["ur5_exact_over_rk4"] == pytest.approx(out["ur5_exact_us"] / out["ur5_RK4_us"])
    assert out["ur5_RK4_us"] > out["ur5_implicitfast_us"]  # four evaluations against one
