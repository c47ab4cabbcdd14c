"""Per-joint sensors: one encoder resolution per motor, one torque noise and link encoder per joint.

A model file's ``sensors:`` section takes a list where it took a value; the simulator quantises each
motor with its own quantum and draws each torque sensor's noise with its own deviation, and the noise
prediction (:mod:`flexjoint.design.command_noise`) adds up each joint's share.
"""

from __future__ import annotations

import dataclasses
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

import flexjoint as fj
from flexjoint.design import command_noise
from flexjoint.identification.excitation import LINK_ENCODER_RESOLUTION
from flexjoint.model import FlexibleJointRobot, Sensors
from flexjoint.model.library import __file__ as library_init

TESTBED = Path(library_init).parent / "testbed-45.yaml"
UR5 = Path(__file__).parent / "data" / "ur5"
UR5_JOINTS = "shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint"


def model_testbed(tmp_path: Path, sensors: object) -> Path:
    data = yaml.safe_load(TESTBED.read_text())
    data["sensors"] = sensors
    path = tmp_path / "testbed.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def model_ur5(tmp_path: Path, sensors: object) -> Path:
    shutil.copy(UR5 / "ur5_robot.urdf", tmp_path / "ur5_robot.urdf")
    data = yaml.safe_load((UR5 / "ur5.yaml").read_text())
    data["sensors"] = sensors
    path = tmp_path / "ur5.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


# ------------------------------------------------------------------ the settings
def test_a_list_is_a_tuple_of_floats_and_a_value_is_every_joints() -> None:
    s = Sensors(encoder_resolution=[1e-3, 0], torque_noise=np.array([0.0, 0.05]), link_encoder_resolution=(1, 2e-4))
    assert s.encoder_resolution == (1e-3, 0.0) and s.torque_noise == (0.0, 0.05)
    assert s.link_encoder_resolution == (1.0, 2e-4)
    assert all(type(v) is float for v in (*s.encoder_resolution, *s.torque_noise, *s.link_encoder_resolution))  # type: ignore[misc]
    assert s == Sensors(encoder_resolution=(1e-3, 0.0), torque_noise=(0.0, 0.05), link_encoder_resolution=(1.0, 2e-4))
    assert hash(s) == hash(dataclasses.replace(s))
    np.testing.assert_array_equal(s.encoder_resolutions(2), [1e-3, 0.0])
    np.testing.assert_array_equal(s.torque_noises(2), [0.0, 0.05])
    np.testing.assert_array_equal(s.link_encoder_resolutions(2), [1.0, 2e-4])
    d = Sensors()
    np.testing.assert_array_equal(d.encoder_resolutions(3), np.full(3, 2 * np.pi / 2**21))
    np.testing.assert_array_equal(d.torque_noises(3), np.full(3, 0.02))
    # the link encoder's default is identification's synthetic recording's
    assert d.link_encoder_resolution == LINK_ENCODER_RESOLUTION == 2 * np.pi / 2**20
    assert Sensors.ideal().link_encoder_resolution == 0.0
    assert s.to_dict()["torque_noise"] == [0.0, 0.05] and d.to_dict()["torque_noise"] == 0.02
    three = r"^sensors\.torque_noise: expected 3 values, one per joint, got 2 values$"
    with pytest.raises(fj.ValidationError, match=three):
        Sensors(torque_noise=[0.1, 0.2]).torque_noises(3)


def test_the_noise_of_every_joint_is_todays_draw_and_each_column_has_its_own() -> None:
    N, n, seed = 400, 3, 5
    today = np.random.default_rng(seed).normal(0.0, 0.02, (N, n))
    np.testing.assert_array_equal(Sensors().torque_noise_samples(N, n, seed), today)  # bit-identical
    np.testing.assert_array_equal(Sensors(torque_noise=[0.02] * n).torque_noise_samples(N, n, seed), today)
    w = Sensors(torque_noise=[0.0, 0.01, 0.1]).torque_noise_samples(N, n, seed)
    assert w.shape == (N, n) and not np.any(w[:, 0])
    np.testing.assert_allclose(np.std(w[:, 1:], axis=0), [0.01, 0.1], rtol=0.1)
    assert not np.any(Sensors(torque_noise=[0.0] * n).torque_noise_samples(N, n, seed))


def test_each_motor_is_quantised_with_its_own_quantum() -> None:
    theta = np.array([[0.00149, 0.00149, 0.00149], [-0.0251, -0.0251, -0.0251]])
    got = Sensors(encoder_resolution=[1e-3, 0.0, 1e-2]).quantise(theta)
    np.testing.assert_array_equal(got, [[0.001, 0.00149, 0.0], [-0.025, -0.0251, -0.03]])
    np.testing.assert_array_equal(Sensors(encoder_resolution=[0.0] * 3).quantise(theta), theta)
    np.testing.assert_array_equal(Sensors(encoder_resolution=[1e-3] * 3).quantise(theta),
                                  Sensors(encoder_resolution=1e-3).quantise(theta))  # fmt: skip


# ------------------------------------------------------------------ the model file
def test_lists_in_a_model_file_are_read_checked_and_written_back(tmp_path: Path) -> None:
    given = {"encoder_resolution": [1e-4, 0.0], "torque_noise": [0.0, 0.05], "link_encoder_resolution": [1e-5, 0]}
    robot = fj.load_model(model_testbed(tmp_path, given))
    assert robot.sensors == Sensors(encoder_resolution=(1e-4, 0.0), torque_noise=(0.0, 0.05),
                                    link_encoder_resolution=(1e-5, 0.0))  # fmt: skip
    entry = fj.model.model_to_dict(robot)["sensors"]
    assert entry["encoder_resolution"] == [1e-4, 0.0] and entry["torque_noise"] == [0.0, 0.05]
    assert entry["link_encoder_resolution"] == [1e-5, 0.0]
    again = fj.load_model(fj.save_model(robot, tmp_path / "again.yaml"))
    assert again == robot and again.sensors == robot.sensors
    assert again.fingerprint == robot.fingerprint != fj.load_model("testbed-45").fingerprint
    # a list of equal values stays a list (the simulation is the same as with the value: below)
    assert fj.load_model(model_testbed(tmp_path, {"torque_noise": [0.02, 0.02]})).sensors.torque_noise == (0.02, 0.02)


def test_a_list_of_the_wrong_length_names_the_key_and_the_joints(tmp_path: Path) -> None:
    path = model_ur5(tmp_path, {"torque_noise": [0.02, 0.02, 0.02]})
    want = f"{path}: sensors.torque_noise: expected 6 values, one per joint ({UR5_JOINTS}), got 3 values"
    with pytest.raises(fj.ModelFileError, match="^" + re.escape(want) + "$"):
        fj.load_model(path)
    robot = fj.load_model(model_ur5(tmp_path, {"torque_noise": [0.01, 0.02, 0.03, 0.04, 0.05, 0.0]}))
    assert robot.sensors.torque_noise == (0.01, 0.02, 0.03, 0.04, 0.05, 0.0)


@pytest.mark.parametrize(
    ("sensors", "key", "message"),
    [
        ({"encoder_resolution": [1e-4]}, "sensors.encoder_resolution",
         "expected 2 values, one per motor, in the order of the joints (j4, j5), got 1 value"),
        ({"link_encoder_resolution": [1e-5, 1e-5, 1e-5]}, "sensors.link_encoder_resolution",
         "expected 2 values, one per joint (j4, j5), got 3 values"),
        ({"torque_noise": []}, "sensors.torque_noise", "expected 2 values, one per joint (j4, j5), got 0 values"),
        ({"torque_noise": [0.1, -0.1]}, "sensors.torque_noise[1]", "expected a non-negative value, got -0.1"),
        ({"torque_noise": [0.1, "loud"]}, "sensors.torque_noise[1]", "expected a non-negative value, got 'loud'"),
        ({"torque_noise": [0.1, True]}, "sensors.torque_noise[1]", "expected a non-negative value, got True"),
        ({"encoder_resolution": [0.0, [1e-3]]}, "sensors.encoder_resolution[1]",
         "expected a non-negative value, got [0.001]"),
        ({"torque_noise": [0.1, 1e300]}, "sensors.torque_noise[1]", "expected a value up to 1e+07 N m, got 1e+300"),
        ({"link_encoder_resolution": 2.0}, "sensors.link_encoder_resolution", "expected a value up to 1 rad, got 2.0"),
        ({"link_encoder_resolution": -1.0}, "sensors.link_encoder_resolution",
         "expected a non-negative value, got -1.0"),
    ],
)  # fmt: skip
def test_bad_per_joint_sensors_are_refused_by_key(tmp_path: Path, sensors: object, key: str, message: str) -> None:
    path = model_testbed(tmp_path, sensors)
    with pytest.raises(fj.ModelFileError, match="^" + re.escape(f"{path}: {key}: {message}") + "$"):
        fj.load_model(path)


def test_a_robot_and_a_simulation_refuse_sensors_for_another_number_of_joints(
    testbed: FlexibleJointRobot, testbed_mimo: fj.Gains
) -> None:
    three = Sensors(torque_noise=[0.01, 0.02, 0.03])
    want = r"^sensors\.torque_noise: expected 2 values, one per joint \(j4, j5\), got 3 values$"
    with pytest.raises(fj.ValidationError, match=want):
        dataclasses.replace(testbed, sensors=three)
    with pytest.raises(fj.ValidationError, match=want):
        fj.simulate(testbed, testbed_mimo, fj.step(testbed, duration=0.01), sensors=three)
    with pytest.raises(fj.ValidationError, match=want):
        command_noise(testbed, testbed_mimo, sensors=three)
    assert three.check(n=3) is three and three.check() is three  # no number of joints: any length


# ------------------------------------------------------------------ the simulator
def test_the_simulator_quantises_and_adds_noise_per_joint(testbed: FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    """Motor 1 has a coarse encoder and joint 1 an exact torque sensor; motor and joint 2 the other way round."""
    q = 2e-4
    sensors = Sensors(encoder_resolution=[q, 0.0], torque_noise=[0.0, 0.05])
    res = fj.simulate(testbed, testbed_mimo, fj.step(testbed, amplitude=0.02, duration=0.3), friction=False,
                      sensors=sensors)  # fmt: skip
    read, true = res.theta_m_measured, res.theta_m
    np.testing.assert_allclose(read[:, 0] / q, np.round(read[:, 0] / q), rtol=0, atol=1e-6)  # on the grid
    assert np.max(np.abs(read[:, 0] - true[:, 0])) <= 0.5 * q * (1 + 1e-9)
    assert np.max(np.abs(read[:, 0] - true[:, 0])) > 0.4 * q and len(np.unique(read[:, 0])) > 10
    np.testing.assert_array_equal(read[:, 1], true[:, 1])  # no quantisation on motor 2
    # no noise on joint 1 (the recorded tau is computed apart from the kernel's, to the last bit)
    np.testing.assert_allclose(res.tau_measured[:, 0], res.tau[:, 0], rtol=0, atol=1e-14)
    assert np.std(res.tau_measured[:, 1] - res.tau[:, 1]) == pytest.approx(0.05, rel=0.1)
    assert res.metadata["sensors"]["torque_noise"] == [0.0, 0.05]
    # the same values for every joint as a list: the same run as one value
    same = Sensors(encoder_resolution=[1e-4, 1e-4], torque_noise=[0.03, 0.03])
    one = Sensors(encoder_resolution=1e-4, torque_noise=0.03)
    sc = fj.step(testbed, duration=0.1)
    a, b = (fj.simulate(testbed, testbed_mimo, sc, sensors=s, seed=4) for s in (same, one))
    for name in ("theta_m_measured", "tau_measured", "u_m", "q"):
        np.testing.assert_array_equal(a.signals[name], b.signals[name], err_msg=name)


# ------------------------------------------------------------------ the noise prediction
def test_the_prediction_with_per_joint_noise_is_the_simulated_noise(
    testbed: FlexibleJointRobot, testbed_mimo: fj.Gains
) -> None:
    # joint 2's torque sensor reaches the commands some 80 times more than joint 1's: both shares alike here
    sensors = Sensors(encoder_resolution=0.0, torque_noise=[0.4, 0.005])
    cn = command_noise(testbed, testbed_mimo, sensors=sensors)
    sc = fj.step(testbed, amplitude=0.0, duration=2.0)
    res = fj.simulate(testbed, testbed_mimo, sc, friction=False, sensors=sensors, torque_limits=False)
    np.testing.assert_allclose(cn.rms_Nm, np.std(res.u_m[1500:], axis=0), rtol=0.08)  # type: ignore[arg-type]
    # not the prediction of either value for both joints
    for sigma in (0.4, 0.005):
        other = command_noise(testbed, testbed_mimo, sensors=Sensors(encoder_resolution=0.0, torque_noise=sigma))
        assert not np.allclose(other.rms_Nm, cn.rms_Nm, rtol=0.1)  # type: ignore[arg-type]


@pytest.mark.parametrize("seed", [0, 1])
def test_each_sensors_share_of_the_command_variance_adds_up(
    arm: FlexibleJointRobot, arm_mimo: fj.Gains, seed: int
) -> None:
    """The loop is linear in the noise: the command variance with every joint's noise is the sum of the
    variances with one joint's noise at a time (torque sensors, then encoders), each linear in its variance."""
    n = arm.n
    rng = np.random.default_rng(seed)
    sigma, res = rng.uniform(0.005, 0.05, n), rng.uniform(1e-6, 1e-5, n)

    def var(enc: np.ndarray, tor: np.ndarray) -> np.ndarray:
        cn = command_noise(arm, arm_mimo, sensors=Sensors(encoder_resolution=enc, torque_noise=tor), sources=False)
        assert cn.rms_Nm is not None
        return cn.rms_Nm**2

    zero = np.zeros(n)
    torque, encoders = var(zero, sigma), var(res, zero)
    one_at_a_time = [var(zero, np.where(np.arange(n) == j, sigma, 0.0)) for j in range(n)]
    np.testing.assert_allclose(sum(one_at_a_time), torque, rtol=1e-6)
    np.testing.assert_allclose(sum(var(np.where(np.arange(n) == k, res, 0.0), zero) for k in range(n)), encoders,
                               rtol=1e-6)  # fmt: skip
    np.testing.assert_allclose(var(res, sigma), torque + encoders, rtol=1e-6)
    # doubling one joint's deviation quadruples its share alone
    doubled = sigma.copy()
    doubled[2] *= 2.0
    np.testing.assert_allclose(var(zero, doubled), torque + 3.0 * one_at_a_time[2], rtol=1e-6)
    # the split of the robot's own prediction agrees
    cn = command_noise(arm, arm_mimo, sensors=Sensors(encoder_resolution=res, torque_noise=sigma))
    np.testing.assert_allclose(cn.from_torque_sensors_Nm**2, torque, rtol=1e-9)  # type: ignore[operator]
    np.testing.assert_allclose(cn.from_encoders_Nm**2, encoders, rtol=1e-9)  # type: ignore[operator]
