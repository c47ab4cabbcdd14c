"""The certify benchmark runs (tiny repetitions) and prints its figures."""

from __future__ import annotations

from types import ModuleType

import numpy as np
import pytest

from scripts import load_script


def load_bench() -> ModuleType:
    return load_script("bench/bench_certify.py")


def test_bench_main_prints_figures(capsys: pytest.CaptureFixture[str]) -> None:
    bench = load_bench()
    figures = bench.main(repetitions=2, design_repetitions=1, samples=50, whole_arm=False)
    out = capsys.readouterr().out
    assert set(figures) == {
        "certify_testbed_ms",
        "certify_7_joints_ms",
        "alpha_search_7_joints_ms",
        "certified_design_testbed_ms",
    }
    assert all(np.isfinite(v) and v > 0 for v in figures.values())
    for text in ("certify, test-bed", "certify, 7 joints", "target < 5 ms", "alpha search", "certified design"):
        assert text in out


def test_bench_models_are_well_posed() -> None:
    bench = load_bench()
    robot = bench.seven_joint_robot()
    assert robot.n == 7 and [g.size for g in robot.groups] == [1, 2, 2, 2]
    assert all(g.coupling_kind == "differential" for g in robot.groups[1:])
    chain = bench.SerialChainGravity([0.0, 25.0, 3.0, 12.0, 0.5, 1.5, 0.2], np.eye(7))
    q = np.random.default_rng(3).uniform(-3, 3, 7)
    h = 1e-6
    E = np.eye(7)
    jac = np.array([(chain.gravity(q + h * e) - chain.gravity(q - h * e)) / (2 * h) for e in E]).T
    np.testing.assert_allclose(chain.gravity_jacobian(q), jac, atol=1e-6)
    grad = np.array([(chain.potential_energy(q + h * e) - chain.potential_energy(q - h * e)) / (2 * h) for e in E])
    np.testing.assert_allclose(chain.gravity(q), grad, atol=1e-6)
