"""The robot's sensors: the model file's optional ``sensors:`` section, its checks, and the simulator using it."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

import flexjoint as fj
from flexjoint.model import FlexibleJointRobot, Sensors
from flexjoint.model.library import __file__ as library_init

TESTBED = Path(library_init).parent / "testbed-45.yaml"


def with_sensors(tmp_path: Path, sensors: object) -> Path:
    data = yaml.safe_load(TESTBED.read_text())
    data["sensors"] = sensors
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_defaults_are_todays_values(testbed: FlexibleJointRobot) -> None:
    assert testbed.sensors == Sensors() == Sensors(2 * np.pi / 2**21, 0.02, "filtered", 1000.0)
    assert "sensors" not in fj.model.model_to_dict(testbed)  # a file without the section round-trips unchanged


def test_a_sensors_section_is_read_checked_and_written(tmp_path: Path) -> None:
    path = with_sensors(tmp_path, {"torque_noise": 0.05, "derivative_cutoff_hz": 500})
    robot = fj.load_model(path)
    assert robot.sensors == Sensors(2 * np.pi / 2**21, 0.05, "filtered", 500)
    again = fj.load_model(fj.save_model(robot, tmp_path / "again.yaml"))
    assert again == robot and again.sensors == robot.sensors
    assert fj.model.model_to_dict(robot)["sensors"]["torque_noise"] == 0.05


@pytest.mark.parametrize(
    ("sensors", "key", "message"),
    [
        ({"torque_noise": -0.1}, "sensors.torque_noise", "expected a non-negative value, got -0.1"),
        ({"encoder_resolution": "fine"}, "sensors.encoder_resolution", "expected a non-negative value, got 'fine'"),
        ({"torque_noise": True}, "sensors.torque_noise", "expected a non-negative value, got True"),
        ({"derivative": "spline"}, "sensors.derivative", "expected 'filtered' or 'ideal', got 'spline'"),
        ({"derivative_cutoff_hz": 0}, "sensors.derivative_cutoff_hz", "expected a positive frequency [Hz], got 0"),
        ({"noise": 0.1}, "sensors.noise", "unknown key"),
    ],
)
def test_bad_sensors_are_refused_by_key(tmp_path: Path, sensors: object, key: str, message: str) -> None:
    path = with_sensors(tmp_path, sensors)
    with pytest.raises(fj.ModelFileError, match="^" + re.escape(f"{path}: {key}: {message}") + "$"):
        fj.load_model(path)


def test_the_simulator_measures_with_the_robots_sensors(testbed: FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    """The torque-sensor noise of a run at rest is the robot's own, unless the call overrides it."""
    noisy = dataclasses.replace(testbed, sensors=Sensors(torque_noise=0.1))
    gains = testbed_mimo
    sc = fj.step(testbed, amplitude=0.0, duration=0.5)
    measured = {}
    for label, robot, override in (("default", testbed, None), ("noisy", noisy, None), ("call", noisy, Sensors())):
        res = fj.simulate(robot, gains, sc, friction=False, sensors=override)
        measured[label] = float(np.std(res.tau_measured - res.tau))
        assert res.metadata["sensors"]["torque_noise"] == (override or robot.sensors).torque_noise
    assert measured["default"] == pytest.approx(0.02, rel=0.05)
    assert measured["noisy"] == pytest.approx(0.1, rel=0.05)
    assert measured["call"] == pytest.approx(0.02, rel=0.05)
