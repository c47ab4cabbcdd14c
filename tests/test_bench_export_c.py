"""bench/bench_export_c.py stays runnable (tiny size; it prints figures and asserts nothing about time)."""

from __future__ import annotations

import numpy as np
import pytest

from flexjoint.export.compiled import compiler
from scripts import load_script


@pytest.mark.skipif(compiler() is None, reason="no C compiler: 'cc' (or $CC) is not on the path")
def test_bench_export_c_runs() -> None:
    out = load_script("bench/bench_export_c.py").main(calls=2000, python_calls=200, repeats=1, quiet=True)
    for name in ("testbed-45", "medical-7dof"):
        for key in ("motor_command", "set_reference"):
            c, py = out[f"{name}_c_{key}_us"], out[f"{name}_python_{key}_us"]
            assert np.isfinite(c) and np.isfinite(py) and c > 0 and py > 0
            assert out[f"{name}_{key}_ratio"] == pytest.approx(py / c)
