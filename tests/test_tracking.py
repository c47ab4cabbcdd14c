"""Tracking with the feed-forward (issue 14): the law on the errors to the reference state plus u_d."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.design.budget import budget_design
from flexjoint.model import FlexibleJointRobot, Sensors
from flexjoint.reports.metrics import motor_metrics
from flexjoint.runtime.controller import StateFeedbackController
from flexjoint.runtime.feedforward import reference_states
from flexjoint.simulation.reference import through_waypoints


def constant(robot: FlexibleJointRobot, q0: np.ndarray, duration: float = 0.3) -> fj.Scenario:
    ref = through_waypoints(robot, [q0, q0], move_time=duration, dwell=0.0)
    return fj.Scenario.from_reference(robot, ref)


@pytest.mark.parametrize("method", ["mimo", "siso"])
def test_a_constant_reference_gives_the_regulator(testbed: FlexibleJointRobot, method: str) -> None:
    gains = (fj.design_mimo if method == "mimo" else fj.design_siso)(testbed)
    ctrl = StateFeedbackController(testbed, gains)
    q0 = np.array([0.2, -0.1])
    t = np.arange(0.0, 0.05, 1 / 3000)
    D = np.zeros((5, t.size, 2))
    D[0] = q0
    S = reference_states(testbed, t, D, model=gains.controller_model(testbed.K, testbed.D, testbed.J))
    u_track, th_track = ctrl.tracking_offsets(S)
    u_reg, th_reg = ctrl.offsets(S.q_d)
    np.testing.assert_allclose(u_track, u_reg, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(th_track, th_reg, rtol=1e-12, atol=1e-14)
    # and the whole run is the regulator's, sample for sample
    sc = constant(testbed, q0)
    a = fj.simulate(testbed, gains, sc, seed=3)
    b = fj.simulate(testbed, gains, sc, seed=3, feedforward=True)
    np.testing.assert_allclose(b.u_m, a.u_m, rtol=1e-9, atol=1e-9)
    assert b.metadata["feedforward"] is True and a.metadata["feedforward"] is False


def largest_rms(res: fj.SimulationResult) -> float:
    return float(np.max(np.sqrt(np.mean((res.q_d - res.q) ** 2, axis=0))))


@pytest.mark.parametrize("name", ["testbed-45", "medical-7dof"])
def test_feedforward_lowers_the_tracking_error_twenty_times(name: str) -> None:
    """Same gains, same noise seed, friction with the observer: the largest per-joint RMS error falls by at
    least 20 (measured: 138 on the test-bed, 77 on the arm) and no motor is clipped."""
    robot = fj.load_model(name)
    gains = budget_design(robot).gains
    assert gains is not None
    amp = 0.1 * np.where(np.arange(robot.n) % 2 == 0, 1.0, -1.0)
    q0 = robot.operating_point
    ref = through_waypoints(robot, [q0, q0 + amp, q0 - amp, q0], move_time=1.0, dwell=0.3)
    sc = fj.Scenario.from_reference(robot, ref)
    regulator = fj.simulate(robot, gains, sc, seed=0)
    tracking = fj.simulate(robot, gains, sc, seed=0, feedforward=True)
    ratio = largest_rms(regulator) / largest_rms(tracking)
    assert ratio >= 20.0, ratio
    assert all(m["saturation_pct"] == 0.0 for m in motor_metrics(tracking))


def test_on_an_ideal_plant_the_error_is_the_integration_error(testbed: FlexibleJointRobot) -> None:
    """Ideal sensors, no friction, the exact model: the tracking error falls with the controller rate."""
    robot = dataclasses.replace(testbed, motors=dataclasses.replace(testbed.motors, friction=None))
    gains = fj.design_mimo(robot)
    ref = through_waypoints(robot, [[0.0, 0.0], [0.2, -0.15], [0.0, 0.0]], move_time=0.5, dwell=0.1)
    sc = fj.Scenario.from_reference(robot, ref)
    errors = [
        float(np.max(np.abs(fj.simulate(robot, gains, sc, rate_hz=rate, sensors=Sensors.ideal(), friction=False,
                                        feedforward=True).q - ref(np.arange(0, sc.duration + 1e-12, 1 / rate)))))
        for rate in (1500.0, 6000.0)
    ]  # fmt: skip
    assert errors[0] < 1e-4 and errors[1] < errors[0] / 3.0, errors


def test_what_tracking_refuses(testbed: FlexibleJointRobot) -> None:
    gains = fj.design_mimo(testbed)
    with pytest.raises(fj.ValidationError, match=r"feedforward: expected a scenario with a smooth reference"):
        fj.simulate(testbed, gains, fj.step(testbed), feedforward=True)
    ref = through_waypoints(testbed, [[0.1, 0.0], [0.2, 0.0]])
    with pytest.raises(fj.ValidationError, match=r"q_start: expected the reference's first sample \[0.1, 0.0\] rad"):
        fj.Scenario.from_reference(testbed, ref, q_start=[0.0, 0.0])
    assert fj.Scenario.from_reference(testbed, ref, q_start=[0.1, 0.0]).q_start.tolist() == [0.1, 0.0]
