"""The design benchmark stays runnable: its main function with few repetitions, headless."""

from __future__ import annotations

from types import ModuleType

import numpy as np

from scripts import load_script


def load_bench() -> ModuleType:
    return load_script("bench/bench_design.py")


def test_bench_design_runs_and_reports(capsys) -> None:
    bench = load_bench()
    figures = bench.main(repetitions=3, place_repetitions=1)
    out = capsys.readouterr().out
    for key in (
        "design_mimo[testbed-45]",
        "design_siso[testbed-45]",
        "design_mimo[arm-7]",
        "design_siso[arm-7]",
        "control.place[pair]",
    ):
        assert figures[key] > 0.0
    assert "target: design_mimo of the 7-joint robot under 2 ms" in out
    assert "control.place (one pair)" in out


def test_the_bench_robot_is_the_7_joint_layout() -> None:
    from flexjoint import closed_loop_eigenvalues, design_mimo

    arm = load_bench().seven_joint_robot()
    assert arm.n == 7
    assert [g.size for g in arm.groups] == [1, 2, 2, 2]
    assert [g.coupling_kind for g in arm.groups] == ["identity", "differential", "differential", "differential"]
    assert arm.is_coupled()
    for g in arm.groups[1:]:
        assert abs(g.stiffness[0, 1]) > 0.1 * np.sqrt(g.stiffness[0, 0] * g.stiffness[1, 1])
    assert np.all(closed_loop_eigenvalues(arm, design_mimo(arm), gravity=False).real < 0)
