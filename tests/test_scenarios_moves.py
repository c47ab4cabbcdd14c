"""The built-in scenarios' default moves respect the robot's velocity limits; given moves are taken as given.

The peak speed is measured on the scenario's own ``q_d`` by finite differences, not computed from the
formula the scenarios use; the robot with joints of +-2 pi (``tests/data/wide_arm``) is where the bound
bites hardest (0.3 of its half range in 1 s would be 7 rad/s, twice its limit).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

import flexjoint as fj
from flexjoint.errors import ValidationError
from flexjoint.simulation.moves import QUINTIC_PEAK, SMOOTH_PEAK, VELOCITY_SHARE
from flexjoint.simulation.reference import smooth_step

DATA = Path(__file__).resolve().parent / "data"
MODELS = {
    "wide-arm": DATA / "wide_arm" / "arm.yaml",
    "gripper-arm": DATA / "gripper_arm" / "arm.yaml",
    "iiwa": DATA / "iiwa" / "iiwa.yaml",
    "medical-7dof": "medical-7dof",
}


@pytest.fixture(scope="module")
def robots() -> dict[str, fj.FlexibleJointRobot]:
    return {name: fj.load_model(path) for name, path in MODELS.items()}


def peak_speed(sc: fj.Scenario, step: float) -> np.ndarray:
    """``max |dq_d/dt|`` per joint [rad/s] of the scenario's ``q_d``, by forward differences ``step`` [s] apart."""
    t = np.arange(0.0, sc.duration + step, step)
    return np.max(np.abs(np.diff(sc.q_d(t), axis=0)), axis=0) / step


def test_the_peak_factors_are_the_moves() -> None:
    """15/8 and 315/128: the largest slopes of the quintic and of the degree-9 move, by differences."""
    x = np.linspace(0.0, 1.0, 200_001)
    quintic = x**3 * (10.0 - 15.0 * x + 6.0 * x**2)
    assert np.max(np.diff(quintic)) / (x[1] - x[0]) == pytest.approx(QUINTIC_PEAK, rel=1e-8)
    assert np.max(np.diff(smooth_step(x))) / (x[1] - x[0]) == pytest.approx(SMOOTH_PEAK, rel=1e-8)


@pytest.mark.parametrize("name", list(MODELS))
@pytest.mark.parametrize("smooth", [False, True], ids=["quintic", "smooth"])
def test_the_default_point_to_point_keeps_within_the_share(
    robots: dict[str, fj.FlexibleJointRobot], name: str, smooth: bool
) -> None:
    robot = robots[name]
    limit = robot.rigid_body.velocity_limits()
    sc = fj.point_to_point(robot, smooth=smooth)
    peak = peak_speed(sc, 1e-4)
    assert np.all(peak <= VELOCITY_SHARE * limit * (1.0 + 1e-6)), (peak / limit).round(4).tolist()
    if name in ("wide-arm", "medical-7dof"):  # the bound is what set the amplitude: the share is reached
        assert np.max(peak / limit) == pytest.approx(VELOCITY_SHARE, rel=0.04 if not smooth else 1e-5)


@given(move_time=st.floats(0.2, 3.0), dwell=st.floats(0.0, 1.0), smooth=st.booleans())
@example(move_time=2.0, dwell=0.38247912112455074, smooth=True)  # the smooth move takes the whole rest
def test_any_move_time_keeps_the_default_within_the_share(move_time: float, dwell: float, smooth: bool) -> None:
    robot = fj.load_model(MODELS["wide-arm"])
    sc = fj.point_to_point(robot, move_time=move_time, dwell=dwell, smooth=smooth)
    limit = robot.rigid_body.velocity_limits()
    assert np.all(peak_speed(sc, move_time / 4000.0) <= VELOCITY_SHARE * limit * (1.0 + 1e-6))
    # slower moves may go further, never beyond 0.3 of the half range (2 pi here)
    amplitude = np.abs(sc.events["waypoints"][1] - sc.events["waypoints"][0])
    assert np.all(amplitude <= 0.3 * 2.0 * np.pi + 1e-12)


@pytest.mark.parametrize("smooth", [False, True], ids=["quintic", "smooth"])
def test_the_default_trajectory_keeps_within_the_share(smooth: bool, tmp_path: Path) -> None:
    """0.1 rad in 0.4 s peaks at 0.47 (quintic) or 0.62 rad/s (smooth): a joint of 1 rad/s gets less."""
    text = (DATA / "wide_arm" / "arm.urdf").read_text(encoding="utf-8").replace('velocity="3.2"', 'velocity="1.0"')
    (tmp_path / "arm.urdf").write_text(text, encoding="utf-8")
    (tmp_path / "arm.yaml").write_text(MODELS["wide-arm"].read_text(encoding="utf-8"), encoding="utf-8")  # type: ignore[union-attr]
    robot = fj.load_model(tmp_path / "arm.yaml")
    sc = fj.trajectory(robot, smooth=smooth)
    peak = peak_speed(sc, 1e-5)
    assert np.all(peak <= VELOCITY_SHARE * robot.rigid_body.velocity_limits() * (1.0 + 1e-6))
    np.testing.assert_allclose(sc.events["amplitude"][:2], 0.1)  # the joints of 3.15 rad/s: the default as it was
    assert sc.events["amplitude"][2] == pytest.approx(VELOCITY_SHARE * 1.0 * 0.4 / SMOOTH_PEAK)


def test_given_moves_are_taken_as_given(robots: dict[str, fj.FlexibleJointRobot]) -> None:
    """An amplitude or waypoints given explicitly: the caller's experiment, however fast."""
    robot = robots["wide-arm"]
    sc = fj.point_to_point(robot, amplitude=1.0)
    np.testing.assert_allclose(sc.events["waypoints"][1], [1.0, -1.0, 1.0])
    assert np.all(peak_speed(sc, 1e-4) > robot.rigid_body.velocity_limits())  # 3.75 rad/s: beyond the limits
    W = [[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]]
    np.testing.assert_array_equal(fj.point_to_point(robot, waypoints=W).events["waypoints"], W)
    np.testing.assert_allclose(fj.trajectory(robot, amplitude=2.0).events["amplitude"], 2.0)
    np.testing.assert_allclose(fj.step(robot, amplitude=1.0).events["amplitude"], 1.0)


def test_a_joint_without_a_velocity_limit_keeps_the_range_rule(tmp_path: Path, testbed: fj.FlexibleJointRobot) -> None:
    text = (DATA / "wide_arm" / "arm.urdf").read_text(encoding="utf-8").replace('velocity="3.2"', 'velocity="0"')
    (tmp_path / "arm.urdf").write_text(text, encoding="utf-8")
    (tmp_path / "arm.yaml").write_text(MODELS["wide-arm"].read_text(encoding="utf-8"), encoding="utf-8")  # type: ignore[union-attr]
    robot = fj.load_model(tmp_path / "arm.yaml")
    assert robot.rigid_body.velocity_limits()[2] == np.inf
    a = fj.point_to_point(robot).events["waypoints"][1]
    assert a[2] == pytest.approx(0.3 * 2.0 * np.pi)  # 0.3 of the half range, as before
    assert abs(a[0]) < 0.5  # the limited joints are bounded
    # no rigid-body limits at all (the test-bed): the defaults as they were
    np.testing.assert_allclose(fj.trajectory(testbed).events["amplitude"], 0.1)
    np.testing.assert_allclose(fj.point_to_point(testbed).events["waypoints"][1], [0.1, -0.1])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"amplitude": "0.1"}, r"^amplitude: expected an array of real numbers, got str"),
        ({"amplitude": float("nan")}, r"^amplitude: expected finite values, got nan at index \(\)$"),
        ({"amplitude": [0.1, 0.2]}, r"^amplitude: expected shape \(3,\), got shape \(2,\)$"),
        ({"move_time": 0.0}, r"^move_time: expected a positive time \[s\], got 0.0$"),
    ],
)
def test_bad_moves_are_refused_by_name(
    robots: dict[str, fj.FlexibleJointRobot], kwargs: dict[str, object], message: str
) -> None:
    for fn in (fj.point_to_point, fj.trajectory):
        with pytest.raises(ValidationError, match=message):
            fn(robots["wide-arm"], **kwargs)  # type: ignore[operator]
