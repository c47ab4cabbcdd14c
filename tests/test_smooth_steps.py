"""Smooth periods in fewer Runge-Kutta steps (``smooth_substeps``): the friction switches keep their resolution.

A control period in which no motor's friction switches is integrated in ``smooth_substeps`` RK4 steps (default
1), raised to what the plant's fastest mode needs (:func:`~flexjoint.simulation.loop.smooth_steps`); a period
in which a motor sticks, reverses or breaks away takes ``substeps``. Stated here:

* the fastest mode of the held plant is the eigenvalue of eq. 4-6 however it is written (motor coordinates
  with ``T``, as the kernel integrates, against link coordinates);
* the number of smooth steps follows its rule, on every built-in rate;
* without friction every period is smooth: the run equals fixed steps of ``smooth_substeps`` bit for bit;
* with friction the run is as close to a finely stepped run as fixed ``substeps`` are (the resolution of
  stiction is kept), on the test-bed and the 7-DOF arm;
* the setting is checked, and the metadata says what ran.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.errors import ValidationError
from flexjoint.model.robot import FlexibleJointRobot
from flexjoint.simulation import SimulationSettings, point_to_point
from flexjoint.simulation.loop import SMOOTH_STEP, fastest_mode, smooth_steps


def _motor_coordinates_mode(robot: FlexibleJointRobot, q: np.ndarray) -> float:
    """``max |lambda|`` of the plant as the kernel integrates it: ``x = [theta_m, dtheta_m, q, dq]``,
    ``J_m thdd_m = -T^T (K Delta + D dDelta)``, ``M qdd = K Delta + D dDelta``, ``Delta = T theta_m - q``."""
    n = robot.n
    T, K, D = robot.T, robot.K, robot.D
    Jm_inv = np.diag(1.0 / robot.motors.inertia)
    M_inv = np.linalg.inv(robot.mass_matrix(q))
    A = np.zeros((4 * n, 4 * n))
    A[:n, n : 2 * n] = A[2 * n : 3 * n, 3 * n :] = np.eye(n)
    A[n : 2 * n] = -Jm_inv @ T.T @ np.hstack([K @ T, D @ T, -K, -D])
    A[3 * n :] = M_inv @ np.hstack([K @ T, D @ T, -K, -D])
    return float(np.max(np.abs(np.linalg.eigvals(A))))


@pytest.mark.parametrize("name", ["testbed-45", "medical-7dof"])
def test_the_fastest_mode_is_the_plants_in_either_coordinates(name: str) -> None:
    robot = fj.load_model(name)
    rng = np.random.default_rng(3)
    lo, hi = robot.rigid_body.joint_ranges()
    for q in (np.zeros(robot.n), rng.uniform(np.maximum(lo, -2.0), np.minimum(hi, 2.0))):
        assert fastest_mode(robot, q) == pytest.approx(_motor_coordinates_mode(robot, q), rel=1e-9)


@pytest.mark.parametrize("name", ["testbed-45", "medical-7dof"])
@pytest.mark.parametrize("rate_hz", [500.0, 1000.0, 3000.0, 8000.0])
@pytest.mark.parametrize(("substeps", "smooth"), [(2, 1), (4, 1), (4, 2), (2, 2), (3, None)])
def test_the_smooth_steps_follow_their_rule(name: str, rate_hz: float, substeps: int, smooth: int | None) -> None:
    robot = fj.load_model(name)
    q = np.zeros(robot.n)
    dt = 1.0 / rate_hz
    got = smooth_steps(robot, q, dt, substeps, smooth)
    if smooth is None:
        assert got == substeps
    else:
        need = int(np.ceil(fastest_mode(robot, q) * dt / SMOOTH_STEP))
        assert got == min(substeps, max(smooth, need))
        assert got == substeps or fastest_mode(robot, q) * dt / got <= SMOOTH_STEP  # the fastest mode resolved


def test_medical_7dof_at_3_khz_takes_one_step_and_at_1_khz_two() -> None:
    """The arm's fastest mode is about 0.61 / dt at 3 kHz: one step; at 1 kHz it needs more than one."""
    robot = fj.load_model("medical-7dof")
    sc = point_to_point(robot, duration=0.05)
    gains = fj.design(robot).gains
    assert fj.simulate(robot, gains, sc).metadata["smooth_substeps"] == 1
    assert fj.simulate(robot, gains, sc, rate_hz=1000.0).metadata["smooth_substeps"] == 2
    assert fj.simulate(robot, gains, sc, smooth_substeps=None).metadata["smooth_substeps"] == 2


def test_without_friction_every_period_is_smooth(testbed: FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    sc = fj.step(testbed, duration=0.3)
    kw = {"friction": False}
    smooth = fj.simulate(testbed, testbed_mimo, sc, substeps=4, smooth_substeps=1, **kw)
    fixed = fj.simulate(testbed, testbed_mimo, sc, substeps=1, smooth_substeps=None, **kw)
    np.testing.assert_array_equal(smooth.q, fixed.q)
    np.testing.assert_array_equal(smooth.u_m, fixed.u_m)


@pytest.mark.parametrize("name", ["testbed-45", "medical-7dof"])
def test_with_friction_the_stiction_keeps_the_resolution_of_the_substeps(name: str) -> None:
    """``point_to_point`` for 2 s with friction, the observer and noisy sensors: against 32 fixed steps per period,
    the default (2 substeps, smooth periods in 1) is as close as 2 fixed steps (measured 5.0e-6 against 6.3e-6 rad
    on the test-bed, 1.3e-5 against 1.6e-5 on the arm), while one step everywhere is 2 to 4 times further off."""
    robot = fj.load_model(name)
    gains = fj.design(robot).gains
    sc = point_to_point(robot, duration=2.0)
    fine = fj.simulate(robot, gains, sc, substeps=32, smooth_substeps=None)
    off = {label: float(np.max(np.abs(fj.simulate(robot, gains, sc, **kw).q - fine.q)))
           for label, kw in (("default", {}), ("fixed 2", {"smooth_substeps": None}),
                             ("fixed 1", {"substeps": 1}))}  # fmt: skip
    assert np.any(fine.signals["stuck"] > 0)  # the motors do stick
    assert off["default"] <= 1.5 * off["fixed 2"], off
    assert off["fixed 1"] > off["default"], off


def test_the_setting_is_checked() -> None:
    for bad in (0, -1, 1.5, True, "1", 10**6):
        with pytest.raises(ValidationError, match=r"^smooth_substeps: expected None or an integer from 1 to 1000, got"):
            SimulationSettings(smooth_substeps=bad)  # type: ignore[arg-type]
    assert SimulationSettings().smooth_substeps == 1
    assert SimulationSettings(smooth_substeps=None).smooth_substeps is None
    assert SimulationSettings(smooth_substeps=np.int64(3)).smooth_substeps == 3


def test_the_fastest_mode_kept_is_each_robots_and_poses_own_and_keeps_no_robot_alive() -> None:
    import gc
    import weakref

    from flexjoint.model.uncertainty import draw, perturbed_robot
    from flexjoint.simulation.loop import _fastest_mode_kept

    robot = fj.load_model("medical-7dof")
    stiffer = fj.Uncertainty.from_dict({"stiffness": {"distribution": "uniform", "low": 2.0, "high": 3.0}})
    other = perturbed_robot(robot, draw(stiffer, robot, 0, 0))
    q0, q1 = np.zeros(robot.n), np.full(robot.n, 0.3)
    for which, q in [(robot, q0), (other, q0), (robot, q1), (other, q1), (robot, q0), (other, q0)]:
        assert _fastest_mode_kept(which, q) == fastest_mode(which, q)
    del which
    assert _fastest_mode_kept(other, q0) > _fastest_mode_kept(robot, q0)  # stiffer joints, a faster mode
    assert _fastest_mode_kept(robot, q1) != _fastest_mode_kept(robot, q0)  # M(q) moves it
    gone = weakref.ref(other)
    del other
    gc.collect()
    assert gone() is None
