"""The exported controller and feed-forward against MuJoCo's plant in one C program (``export-c --mujoco``): no
Python in the loop, and the same trajectory as ``flexjoint simulate --integration exact`` (frictionless plant, ideal
sensors: the measurements the program reads from MuJoCo's state)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.cli import main
from flexjoint.export import export_c
from flexjoint.export.compiled import compiler
from flexjoint.export.mujoco_loop import MujocoLoopRun, build_mujoco_loop, run_mujoco_loop, write_mujoco_loop
from flexjoint.model.sensors import Sensors

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler: 'cc' (or $CC) is not on the path")
RATE_HZ = 3000.0
#: the plant has no friction: no observer, no friction feed-forward (as simulate(friction=False) runs)
FRICTIONLESS = {"observer": False, "friction_feedforward": False}


@pytest.fixture(scope="module")
def loop(tmp_path_factory: pytest.TempPathFactory) -> tuple[fj.FlexibleJointRobot, fj.Gains, Path, Path]:
    """medical-7dof's default design exported with the feed-forward, the program and a frictionless MJCF, built."""
    robot = fj.load_model("medical-7dof")
    gains = fj.design(robot).gains
    d = tmp_path_factory.mktemp("mujoco-loop")
    export_c(robot, gains, d, rate_hz=RATE_HZ, feedforward=True)
    _, model = write_mujoco_loop(robot, d, RATE_HZ, friction=False)
    return robot, gains, build_mujoco_loop(d), model


def _against_flexjoint(robot: fj.FlexibleJointRobot, gains: fj.Gains, run: MujocoLoopRun, scenario: fj.Scenario,
                       feedforward: bool) -> float:  # fmt: skip
    exact = fj.simulate(robot, gains, scenario, friction=False, sensors=Sensors.ideal(), integration="exact",
                        feedforward=feedforward)  # fmt: skip
    assert run.q.shape == exact.q.shape and np.abs(exact.q - exact.q[0]).max() > 0.1  # the same periods; it moved
    np.testing.assert_allclose(run.t, exact.t, rtol=0, atol=1e-12)
    return float(np.abs(run.q - exact.q).max())


def test_the_regulator_in_c_on_mujoco_follows_flexjoints_exact_integration(loop) -> None:
    """``point_to_point`` for 2 s: ``fj_set_reference`` every period, ``fj_motor_command``, ``mj_step`` (RK4 at the
    period): within 1e-6 rad of ``simulate --integration exact`` (measured 5e-11 rad)."""
    robot, gains, exe, model = loop
    scenario = fj.make_scenario("point_to_point", robot, duration=2.0)
    t = np.arange(round(2.0 * RATE_HZ) + 1) / RATE_HZ
    run = run_mujoco_loop(exe, robot, scenario.q_d(t), model=model, **FRICTIONLESS)
    assert _against_flexjoint(robot, gains, run, scenario, False) <= 1e-6
    assert run.controller_us > 0.0 and run.mujoco_us > 0.0 and run.mujoco_version


def test_the_feedforward_in_c_on_mujoco_follows_flexjoints_exact_integration(loop) -> None:
    """The smooth ``point_to_point``: ``fj_feedforward_step`` from the reference's derivatives every period."""
    robot, gains, exe, model = loop
    scenario = fj.make_scenario("point_to_point", robot, duration=2.0, smooth=True)
    t = np.arange(round(2.0 * RATE_HZ) + 1) / RATE_HZ
    D = scenario.reference.derivatives(t)
    run = run_mujoco_loop(exe, robot, np.hstack([D[k] for k in range(4)]), model=model, **FRICTIONLESS)
    assert _against_flexjoint(robot, gains, run, scenario, True) <= 1e-6
    regulated = run_mujoco_loop(exe, robot, D[0], model=model, **FRICTIONLESS)  # the same move, no feed-forward
    assert np.abs(run.q - D[0]).max() < 0.05 * np.abs(regulated.q - D[0]).max()


def test_bad_references_are_refused(loop) -> None:
    robot, _, exe, model = loop
    with pytest.raises(fj.ValidationError, match=r"^reference: expected finite rows of q_d \(7 columns\) or q_d and "
                                                 r"three derivatives \(28\), got shape \(10, 5\)$"):  # fmt: skip
        run_mujoco_loop(exe, robot, np.zeros((10, 5)), model=model, **FRICTIONLESS)


def test_export_c_mujoco_writes_the_program_and_the_plant(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    gains = tmp_path / "g.json"
    assert main(["design", "medical-7dof", "-o", str(gains)]) == 0
    capsys.readouterr()
    assert main(["export-c", "medical-7dof", "--gains", str(gains), "-o", str(tmp_path / "rt"), "--mujoco",
                 "--samples", "0", "--json"]) == 0  # fmt: skip
    files = json.loads(capsys.readouterr().out)["files"]
    assert [Path(f).name for f in files[-2:]] == ["fj_mujoco_loop.c", "fj_mujoco.xml"]
    assert build_mujoco_loop(tmp_path / "rt").is_file()  # the regulator's export (no feed-forward) builds too
    assert main(["design", "testbed-45", "-o", str(gains)]) == 0
    assert main(["export-c", "testbed-45", "--gains", str(gains), "-o", str(tmp_path / "tb"), "--mujoco"]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        "flexjoint: error: --mujoco: expected a URDF robot for MuJoCo's plant (MJCF needs the kinematic tree), got a "
        "ConstantInertia"
    )
    assert not (tmp_path / "tb").exists()
