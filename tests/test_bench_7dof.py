"""bench/bench_7dof.py stays runnable (tiny sizes; it prints figures and asserts nothing about time)."""

from __future__ import annotations

import importlib.util
from pathlib import Path


def test_bench_7dof_runs() -> None:
    path = Path(__file__).parent.parent / "bench" / "bench_7dof.py"
    spec = importlib.util.spec_from_file_location("bench_7dof", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.main(steps=200, duration=0.05, samples=200, quiet=True)
    assert set(out) == {"controller_step_us", "rtf", "alpha_search_s", "alpha"}
    assert out["alpha"] > 0 and out["rtf"] > 0
