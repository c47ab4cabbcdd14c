"""The feed-forward of the elastic joints (issue 14): the states and motor torque that follow a reference."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.model import FlexibleJointRobot, Sensors
from flexjoint.model import rigid as rigid_module
from flexjoint.model.rigid import RigidBody
from flexjoint.runtime.feedforward import reference_states
from flexjoint.simulation.reference import through_waypoints
from flexjoint.simulation.simulate import simulate_open_loop


def frictionless(robot: FlexibleJointRobot) -> FlexibleJointRobot:
    return dataclasses.replace(robot, motors=dataclasses.replace(robot.motors, friction=None))


def test_a_constant_reference_is_the_regulator(testbed: FlexibleJointRobot) -> None:
    """At rest at q0: tau_d = g(q0), theta_d = q0 + K^-1 g(q0) (eq. 39), u_d = g(q0), no velocities."""
    q0 = np.array([0.3, -0.2])
    t = np.arange(0.0, 0.1, 1 / 3000)
    D = np.zeros((5, t.size, 2))
    D[0] = q0
    S = reference_states(testbed, t, D)
    g = testbed.rigid_body.gravity(q0)
    np.testing.assert_allclose(S.tau_d, np.repeat(g[None], t.size, axis=0), atol=1e-12)
    np.testing.assert_allclose(S.theta_d[-1], q0 + np.linalg.solve(testbed.K, g), atol=1e-12)
    np.testing.assert_allclose(S.u_d, np.repeat(g[None], t.size, axis=0), atol=1e-12)
    assert np.all(S.dtheta_d == 0.0) and np.all(np.abs(S.dtau_d) < 1e-12)


@pytest.mark.parametrize("name", ["testbed-45", "medical-7dof"])
def test_the_plant_follows_the_feedforward_alone(name: str) -> None:
    """Open loop, ideal sensors, no friction: driven by u_m,d the plant follows q_d, and the error converges
    with the controller rate (the zero-order hold of u_d: first order)."""
    robot = frictionless(fj.load_model(name))
    target = 0.2 * np.where(np.arange(robot.n) % 2 == 0, 1.0, -1.0)
    ref = through_waypoints(robot, [np.zeros(robot.n), target], move_time=0.4, dwell=0.05)
    errors = []
    for rate in (3000.0, 12000.0):
        t = np.arange(0.0, ref.t_end, 1.0 / rate)
        S = reference_states(robot, t, ref.derivatives(t))
        res = simulate_open_loop(robot, S.u_m_d, rate_hz=rate, sensors=Sensors.ideal(), substeps=4)
        errors.append(float(np.max(np.abs(res.q - S.q_d))))
    assert errors[0] < 2e-3 * 0.2, errors  # within 0.2 % of the move at 3 kHz
    assert errors[1] < errors[0] / 3.0, errors  # and about 4 times smaller at 4 times the rate


def test_the_joint_torque_satisfies_the_damped_spring_equation(testbed: FlexibleJointRobot) -> None:
    """tau + D K^-1 dtau = F, and dtau_d is the time derivative of tau_d (central differences, O(h^2))."""
    ref = through_waypoints(testbed, [[0.0, 0.0], [0.15, -0.1]], move_time=0.3, dwell=0.05)
    t = np.arange(0.0, ref.t_end, 1.0 / 20000)
    S = reference_states(testbed, t, ref.derivatives(t))
    L = testbed.D @ np.linalg.inv(testbed.K)
    np.testing.assert_allclose(S.tau_d + S.dtau_d @ L.T, S.F, atol=1e-9)
    h = t[1] - t[0]
    fd = (S.tau_d[2:] - S.tau_d[:-2]) / (2 * h)
    assert float(np.max(np.abs(fd - S.dtau_d[1:-1]))) < 1e-3 * float(np.max(np.abs(S.dtau_d)))
    # and the damping is not dropped: tau_d differs from F by about D K^-1 dF
    assert float(np.max(np.abs(S.tau_d - S.F))) > 1e-3 * float(np.max(np.abs(S.F - S.F[0])))


def test_the_inverse_dynamics_rate(
    testbed: FlexibleJointRobot, monkeypatch: pytest.MonkeyPatch, arm: FlexibleJointRobot
) -> None:
    """Closed form (test-bed) and Pinocchio's analytic derivatives (arm) equal the default central difference,
    whose error falls as h^2."""
    rng = np.random.default_rng(4)
    for robot in (testbed, arm):
        rb = robot.rigid_body
        x = [rng.normal(size=robot.n) for _ in range(4)]
        exact = rb.inverse_dynamics_rate(*x)
        errs = []
        for h in (1e-2, 1e-3):
            monkeypatch.setattr(rigid_module, "INVERSE_DYNAMICS_STEP", h)
            errs.append(float(np.max(np.abs(RigidBody.inverse_dynamics_rate(rb, *x) - exact))))
        scale = float(np.max(np.abs(exact)))
        assert errs[1] < 1e-4 * scale and errs[1] < errs[0] / 50.0, (robot.name, errs)
        np.testing.assert_allclose(
            rb.inverse_dynamics(x[0], x[1], x[2]),
            rb.mass_matrix(x[0]) @ x[2] + rb.nonlinear_effects(x[0], x[1]) + rb.gravity(x[0]), atol=1e-10,
        )  # fmt: skip


def test_bad_inputs(testbed: FlexibleJointRobot) -> None:
    t = np.arange(0.0, 0.01, 1 / 3000)
    with pytest.raises(fj.ValidationError, match=r"derivatives: expected q_d and its first three derivatives"):
        reference_states(testbed, t, np.zeros((2, t.size, 2)))
    uneven = t.copy()
    uneven[5] += 1e-5
    with pytest.raises(fj.ValidationError, match=r"t: expected evenly spaced increasing times"):
        reference_states(testbed, uneven, np.zeros((4, t.size, 2)))
