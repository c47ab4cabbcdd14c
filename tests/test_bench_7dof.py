"""bench/bench_7dof.py stays runnable (tiny sizes; it prints figures and asserts nothing about time)."""

from __future__ import annotations

from scripts import load_script


def test_bench_7dof_runs() -> None:
    mod = load_script("bench/bench_7dof.py")
    out = mod.main(steps=200, duration=0.05, samples=200, quiet=True)
    assert set(out) == {"controller_step_us", "rtf", "alpha_search_s", "alpha"}
    assert out["alpha"] > 0 and out["rtf"] > 0
