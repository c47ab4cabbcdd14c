"""The whole 7-DOF arm in the closed loop: convergence to q_d, and V decreasing without friction."""

from __future__ import annotations

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.simulation import Sensors, step

CONFIGURATIONS = [
    np.zeros(7),
    np.array([0.5, 0.8, -0.4, 1.0, 0.3, -0.6, 0.2]),
    np.array([-1.0, -0.6, 1.2, -0.9, -1.0, 0.8, -1.5]),
]


@pytest.mark.parametrize("q0", CONFIGURATIONS, ids=["upright", "bent", "other side"])
def test_converges_to_the_desired_position(arm: fj.FlexibleJointRobot, arm_mimo: fj.Gains, q0: np.ndarray) -> None:
    sc = step(arm, amplitude=0.05, t_start=0.02, duration=1.0, q_start=q0)
    res = fj.simulate(arm, arm_mimo, sc, compensation="observer")
    err = np.abs(res.q_d[-1] - res.q[-1])
    assert np.all(err < 2e-3), err  # gravity, friction and the observer on
    assert np.all(np.abs(res.dq[-1]) < 0.05)


def test_lyapunov_function_decreases_without_friction(arm: fj.FlexibleJointRobot, arm_mimo: fj.Gains) -> None:
    """V falls to zero; its small rises per sample are the discretisation's and vanish linearly with dt.

    The continuous closed loop has dV/dt <= 0 (the design is certified); the simulator holds the
    controller's command and the rigid body's M^-1, C dq + g over each period, which is
    first order in the period.
    """
    q_d = CONFIGURATIONS[1]
    sc = fj.Scenario.custom(
        arm, lambda t: np.repeat(q_d[None, :], t.size, axis=0), 0.3, name="regulate", q_start=q_d + 0.05
    )  # start at rest 0.05 rad away from q_d on every joint
    V = fj.LyapunovFunction(arm, arm_mimo, q_d)
    worst = {}
    for rate in (10_000.0, 20_000.0):
        res = fj.simulate(arm, arm_mimo, sc, friction=False, sensors=Sensors.ideal(), rate_hz=rate)
        values = np.array([V.value(np.concatenate(z)) for z in zip(res.theta, res.dtheta, res.q, res.dq, strict=True)])
        assert values[0] > 0
        assert values[-1] < 0.01 * values[0]
        worst[rate] = float(np.max(np.diff(values))) / values[0]
    assert worst[20_000.0] < 1e-3, worst
    assert 1.6 < worst[10_000.0] / worst[20_000.0] < 2.4, worst  # first order in dt: a discretisation effect


def test_divergence_of_the_arm_raises_with_time_and_state(arm: fj.FlexibleJointRobot) -> None:
    """The per-period loop (Pinocchio rigid body) stops at the period that diverged, as the constant one does."""
    unstable = fj.design_mimo(arm, modal_gains=[[-5.0, 0.1, 0.0, 0.0]] * 7)  # negative position gain on every mode
    sc = step(arm, amplitude=0.05, t_start=0.02, duration=1.0)
    with pytest.raises(fj.SimulationError, match=r"diverged at t = [0-9.e-]+ s: \w+\[(motor \d|j\d)\] left") as info:
        fj.simulate(arm, unstable, sc, torque_limits=False, friction=False)
    exc = info.value
    assert exc.time is not None and 0.0 < exc.time < 1.0
    assert f"t = {exc.time:.4g} s: {exc.state}" in str(exc)
