"""Identification of a whole arm (the UR5 of tests/data): a closed-loop experiment around home, the URDF kept,
and the instrumental-variable motor side that the controller's feedback does not bias."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.errors import DataError, ValidationError
from flexjoint.identification import identify, load_measurements, multisine
from flexjoint.identification.excitation import peak_currents
from flexjoint.identification.experiment import closed_loop_peaks, run_experiment
from flexjoint.model.friction import Friction
from flexjoint.model.robot import FlexibleJointRobot, JointGroup, Motors

DATA = Path(__file__).parent / "data" / "ur5"


def _with_motors(robot: FlexibleJointRobot) -> FlexibleJointRobot:
    """The UR5 of tests/data with torque constants and friction (its file has neither)."""
    fr = Friction.create([4.0, 4, 3, 0.8, 0.8, 0.8], [3.0, 3, 2, 0.5, 0.5, 0.5], np.zeros(6),
                         robot.friction.stick_velocity, n=6)  # fmt: skip
    motors = Motors.create(robot.motors.inertia, [10.0, 10, 10, 2.5, 2.5, 2.5], robot.motors.torque_limit, fr)
    return dataclasses.replace(robot, motors=motors)


def _truth(robot: FlexibleJointRobot, seed: int = 1, share: float = 0.3) -> FlexibleJointRobot:
    """Joint and motor parameters differing from ``robot``'s by up to ``share`` (seeded)."""
    rng = np.random.default_rng(seed)

    def f(size: int | None = None) -> np.ndarray:
        return 1.0 + rng.uniform(-share, share, size)

    groups = tuple(JointGroup(g.joints, g.indices, g.coupling, g.stiffness * f(), g.damping * f(), g.coupling_kind)
                   for g in robot.groups)  # fmt: skip
    m = robot.motors
    assert m.friction is not None
    fr = Friction.create(m.friction.coulomb * f(6), m.friction.viscous * f(6), m.friction.load,
                         m.friction.stick_velocity, n=6)  # fmt: skip
    assert m.torque_constant is not None
    motors = Motors.create(m.inertia * f(6), m.torque_constant * f(6), m.torque_limit, fr)
    return dataclasses.replace(robot, groups=groups, motors=motors, name=f"{robot.name}-truth")


@pytest.fixture(scope="module")
def arm() -> tuple[FlexibleJointRobot, FlexibleJointRobot, fj.Gains, np.ndarray, np.ndarray]:
    """Nominal model, hidden truth, a 10 Hz holding controller and an 8 s excitation scaled to the loop."""
    nominal = _with_motors(fj.load_model(DATA / "ur5.yaml"))
    gains = fj.design(nominal, bandwidth_hz=10.0).gains
    t, shape = multisine(nominal, duration=8.0, rate_hz=2000.0, seed=1)
    peaks = closed_loop_peaks(nominal, gains, t, shape, rounds=2)
    return nominal, _truth(nominal), gains, t, shape / np.max(np.abs(shape), axis=0) * peaks


def test_the_loop_holds_the_arm_at_home_and_the_log_splits_the_current(arm: tuple[Any, ...]) -> None:
    _, truth, gains, t, current = arm
    run = run_experiment(truth, t, current, gains=gains, seed=3)
    m = run.measurements
    assert m.closed_loop and m.controller_current is not None
    np.testing.assert_allclose(m.excitation, current, rtol=0, atol=1e-12)  # current = controller + excitation
    assert np.max(np.abs(m.q - truth.operating_point)) < 0.1  # held around home [rad]
    # the controller cancels the excitation within its bandwidth: its share is of the excitation's size
    assert np.all(np.max(np.abs(m.controller_current), axis=0) > 0.3 * np.max(np.abs(current), axis=0))


def test_closed_loop_peaks_put_each_whole_command_at_half_its_limit(arm: tuple[Any, ...]) -> None:
    nominal, _, gains, t, current = arm
    m = run_experiment(nominal, t, current, gains=gains).measurements
    assert nominal.motors.torque_constant is not None and nominal.motors.torque_limit is not None
    share = np.max(np.abs(m.current), axis=0) * nominal.motors.torque_constant / nominal.motors.torque_limit
    excitation = np.max(np.abs(current), axis=0) * nominal.motors.torque_constant / nominal.motors.torque_limit
    assert np.all(excitation <= 1.0 + 1e-12)  # each within its motor's limit
    # the whole command at half the limit; where another motor's motion alone drives it there (the wrist's
    # controller reacts to the arm), the excitation is as small as the share allows
    assert np.all((np.abs(share - 0.5) < 0.1) | (excitation < 0.05)), share


@pytest.mark.slow
def test_a_closed_loop_record_identifies_the_arm_with_its_urdf_kept(arm: tuple[Any, ...], tmp_path: Path) -> None:
    nominal, truth, gains, t, current = arm
    path = run_experiment(truth, t, current, gains=gains, seed=3).measurements.save_csv(tmp_path / "m.csv")
    data = load_measurements(path, nominal)
    assert data.closed_loop
    idn = identify(data, nominal)
    r = idn.robot
    assert r.rigid_body.constant_dynamics() is None and r.home is not None  # the URDF and home kept
    np.testing.assert_array_equal(r.home, nominal.home)
    K = [g.stiffness[0, 0] for g in r.groups]
    np.testing.assert_allclose(K, [g.stiffness[0, 0] for g in truth.groups], rtol=0.002)
    assert r.motors.torque_constant is not None and truth.motors.torque_constant is not None
    kt = r.motors.torque_constant / truth.motors.torque_constant - 1
    Jm = r.motors.inertia / truth.motors.inertia - 1
    se = {p.name: p for p in idn.parameters}
    for k in range(6):  # every motor within 3 standard errors: the feedback biases none (least squares: -45 % on 6)
        for name, err, truth_v in (("torque_constant", kt, truth.motors.torque_constant),
                                   ("J_m", Jm, truth.motors.inertia)):  # fmt: skip
            p = se[f"{name}[{k + 1}]"]
            assert abs(err[k]) * truth_v[k] <= 3 * p.std_error + 0.02 * truth_v[k], (name, k, err[k], p)
            tol = 0.02 if name == "torque_constant" else 0.05
            if p.std_error < tol / 3 * truth_v[k]:  # a motor the record determines well: within the tolerance
                assert abs(err[k]) < tol, (name, k, err[k])
    assert all(abs(d) < 5e-5 for d in idn.delays_s.values()), idn.delays_s  # no spurious delay [s]
    saved = fj.load_model(fj.save_model(r, tmp_path / "identified.yaml"))
    assert saved.rigid_body.constant_dynamics() is None and saved.home is not None


def test_a_partial_set_of_controller_columns_is_refused(arm: tuple[Any, ...], tmp_path: Path) -> None:
    nominal, truth, gains, t, current = arm
    m = run_experiment(truth, t[:4000], current[:4000], gains=gains).measurements
    path = m.save_csv(tmp_path / "m.csv")
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    drop = header.index("controller_current_6")
    text = "\n".join(",".join(v for i, v in enumerate(line.split(",")) if i != drop) for line in lines)
    path.write_text(text + "\n")
    with pytest.raises(DataError, match=r"expected all of the columns controller_current_1, .*controller_current_6 "
                       r"\(a closed-loop record\) or none, got missing controller_current_6$"):  # fmt: skip
        load_measurements(path, nominal)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"peak_current": [1.0, 2.0]}, r"^peak_current: expected one value or 6, one per motor \[A\], got 2 values$"),
        ({"peak_current": [1.0] * 5 + [20.0]},
         r"^peak_current\[6\]: expected a peak motor 6 can take: at most 11\.2 A \(its torque limit 28 N m through "
         r"its torque constant\), got 20 A$"),
        ({"peak_torque": 200.0}, r"^peak_torque: expected a peak motor 1 can take: at most 150 N m \(its torque "
         r"limit 150 N m\), got 200 N m$"),
        ({"peak_torque": [1.0] * 5 + [-1.0]},
         r"^peak_torque\[6\]: expected a positive motor torque \[N m\], got -1\.0$"),
        ({"peak_current": 1.0, "peak_torque": 1.0}, r"^peak_torque: expected either peak_current or peak_torque, "
         r"got both$"),
    ],
)
def test_per_motor_peaks_are_checked_against_each_motor(
    arm: tuple[Any, ...], kwargs: dict[str, Any], message: str
) -> None:
    with pytest.raises(ValidationError, match=message):
        peak_currents(arm[0], **kwargs)


def test_per_motor_peaks_scale_each_motor(arm: tuple[Any, ...]) -> None:
    nominal = arm[0]
    np.testing.assert_allclose(peak_currents(nominal, peak_torque=[15.0, 15, 15, 2.5, 2.5, 2.5]), [1.5] * 3 + [1] * 3)
    _, cur = multisine(nominal, duration=2.0, rate_hz=1000.0, peak_current=[1.0, 2, 3, 1, 2, 3])
    np.testing.assert_allclose(np.max(np.abs(cur), axis=0), [1.0, 2, 3, 1, 2, 3], rtol=1e-12)



def test_a_late_torque_sensor_in_a_closed_loop_record_is_found(arm: tuple[Any, ...]) -> None:
    from flexjoint.model import MeasurementChain

    nominal, truth, gains, t, current = arm
    chain = MeasurementChain.create(6, {"tau_2": 0.4}, {"tau_2": 0.001})  # 0.4 N m, 1 ms late
    data = run_experiment(truth, t, current, gains=gains, seed=3, measurement=chain).measurements
    idn = identify(data, nominal)
    assert idn.delays_s["tau_2"] == pytest.approx(0.001, abs=5e-5)
    assert idn.offsets["tau_2"] == pytest.approx(0.4, abs=0.01)
    assert all(abs(d) < 5e-5 for col, d in idn.delays_s.items() if col != "tau_2"), idn.delays_s
