"""The control law as it runs (runtime/controller.py): eq. 33 + eq. 22 + eq. 19 and eq. 39 of [LeTien2007].

The precomputed ``u_m = G y + u_0`` is checked against a term-by-term evaluation of
the paper's equations written here independently, and the equilibrium of eq. 39
against the motor-side equation ``J thdd = u - tau - D K^-1 dtau``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import flexjoint
from design_helpers import proportional
from flexjoint import StateFeedbackController, ValidationError, design_mimo, design_siso, load_gains
from strategies import GroupSpec, build_robot, robot_specs

SETTINGS = settings(max_examples=25, deadline=None)


def paper_command(robot, gains, q_d, theta_m, dtheta_m, tau, dtau, gravity_compensation=True):
    """``u_m`` from eq. 18, 39, 33, 22 and 19, one term at a time (no friction compensation)."""
    T = robot.T
    K = robot.K if gains.K_c is None else gains.K_c
    D = robot.D if gains.D_c is None else gains.D_c
    J = robot.J if gains.J_c is None else gains.J_c
    K_inv = np.linalg.inv(K)
    theta = T @ theta_m  # eq. 18
    dtheta = T @ dtheta_m
    g_d = robot.rigid_body.gravity(q_d) if gravity_compensation else np.zeros(robot.n)
    theta_d = q_d + K_inv @ g_d  # eq. 39
    w = (  # eq. 33
        gains.K_P @ (theta_d - theta)
        - gains.K_D @ dtheta
        - gains.K_T @ K_inv @ tau
        - gains.K_S @ K_inv @ dtau
        + (K + gains.K_T) @ K_inv @ g_d
    )
    A = J @ np.linalg.inv(gains.lambda_J * K)  # eq. 22
    u = A @ w + (np.eye(robot.n) - A) @ (tau + D @ K_inv @ dtau)
    terms = [gains.K_P @ theta_d, gains.K_P @ theta, gains.K_D @ dtheta, gains.K_T @ K_inv @ tau, tau, D @ K_inv @ dtau]
    scale = max(float(np.max(np.abs(A))), 1.0) * max(float(np.max(np.abs(t))) for t in terms)
    return T.T @ u, w, scale  # eq. 19: u = T^-T u_m


@st.composite
def scenarios(draw: st.DrawFn):
    """A random robot (D = lambda_D K), a design, a reference and a measurement."""
    specs, order, lambda_D = draw(robot_specs())
    robot = build_robot(specs, lambda_D, order)
    method = draw(st.sampled_from(["mimo", "siso"]))
    gains = (design_mimo if method == "mimo" else design_siso)(robot)
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = robot.n
    q_d = rng.uniform(-np.pi, np.pi, n)
    meas = (rng.normal(size=n), rng.normal(size=n) * 3, rng.normal(size=n) * 20, rng.normal(size=n) * 200)
    return robot, gains, q_d, meas


@SETTINGS
@given(scenarios(), st.booleans())
def test_motor_command_is_eq_33_22_19(scenario, gravity_compensation) -> None:
    robot, gains, q_d, (theta_m, dtheta_m, tau, dtau) = scenario
    ctrl = StateFeedbackController(robot, gains, q_d, gravity_compensation=gravity_compensation)
    want, w, scale = paper_command(robot, gains, q_d, theta_m, dtheta_m, tau, dtau, gravity_compensation)
    got = ctrl.motor_command(theta_m, dtheta_m, tau, dtau)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * scale * np.abs(robot.T).max())
    np.testing.assert_allclose(
        ctrl.modal_command(robot.T @ theta_m, robot.T @ dtheta_m, tau, dtau), w, rtol=0, atol=1e-10 * scale
    )


def test_motor_command_is_eq_33_22_19_on_the_testbed() -> None:
    robot = flexjoint.load_model("testbed-45")
    rng = np.random.default_rng(3)
    for gains in (design_mimo(robot), design_siso(robot), design_mimo(robot, lqr={"Q": [1, 0, 1, 0], "R": 1e-2})):
        q_d = rng.uniform(-1, 1, 2)
        ctrl = StateFeedbackController(robot, gains, q_d)
        for _ in range(5):
            meas = rng.normal(size=(4, 2)) * [[0.1], [1.0], [10.0], [100.0]]
            want, _, scale = paper_command(robot, gains, q_d, *meas)
            np.testing.assert_allclose(ctrl.motor_command(*meas), want, rtol=0, atol=1e-11 * scale)


def test_set_reference_moves_theta_d_and_the_offset() -> None:
    robot = flexjoint.load_model("testbed-45")
    gains = design_mimo(robot)
    ctrl = StateFeedbackController(robot, gains)
    np.testing.assert_array_equal(ctrl.theta_d, 0.0)
    q_d = np.array([0.7, -0.2])
    ctrl.set_reference(q_d)
    np.testing.assert_allclose(ctrl.theta_d, q_d + np.linalg.solve(robot.K, robot.rigid_body.gravity(q_d)), rtol=1e-14)
    meas = (np.array([0.1, 0.2]), np.array([0.0, 1.0]), np.array([3.0, -1.0]), np.array([10.0, 5.0]))
    want, _, scale = paper_command(robot, gains, q_d, *meas)
    np.testing.assert_allclose(ctrl.motor_command(*meas), want, rtol=0, atol=1e-11 * scale)


@SETTINGS
@given(robot_specs(), st.integers(0, 2**32 - 1))
def test_the_equilibrium_of_eq_39_holds_the_robot(spec, seed) -> None:
    """At ``theta = theta_d``, ``q = q_d``, ``tau = K (theta_d - q_d) = g(q_d)``, at rest: ``u = g(q_d)``."""
    specs, order, lambda_D = spec
    robot = build_robot(specs, lambda_D, order)
    gains = design_mimo(robot)
    rng = np.random.default_rng(seed)
    q_d = rng.uniform(-np.pi, np.pi, robot.n)
    ctrl = StateFeedbackController(robot, gains, q_d)
    g_d = robot.rigid_body.gravity(q_d)
    theta_d = q_d + np.linalg.solve(robot.K, g_d)  # eq. 39
    np.testing.assert_allclose(ctrl.theta_d, theta_d, rtol=1e-12, atol=1e-15)
    tau = robot.K @ (theta_d - q_d)
    np.testing.assert_allclose(tau, g_d, rtol=0, atol=1e-10 * max(1.0, np.abs(g_d).max()))
    zero = np.zeros(robot.n)
    u_m = ctrl.motor_command(robot.transmission.to_motor(theta_d), zero, tau, zero)
    u = robot.motor_command_to_link(u_m)  # eq. 19
    G = np.abs(ctrl.G).max() * np.abs(theta_d).max() + np.abs(ctrl.u0).max()  # size of what cancels
    np.testing.assert_allclose(u, g_d, rtol=0, atol=1e-10 * G)
    # motor side: J thdd = u - tau - D K^-1 dtau = 0; link side: M qdd = tau - g(q_d) = 0
    thdd = np.linalg.solve(robot.J, u - tau)
    assert np.abs(thdd).max() <= 1e-10 * G / np.linalg.eigvalsh(robot.J)[0]


def test_siso_has_no_exact_equilibrium_at_theta_d_on_the_coupled_testbed() -> None:
    """SISO uses diag(K) for eq. 39, so ``K (theta_d - q_d)`` is not ``g(q_d)``: a static error remains."""
    robot = flexjoint.load_model("testbed-45")
    ctrl = StateFeedbackController(robot, design_siso(robot), [0.8, 0.3])
    g_d = robot.rigid_body.gravity(ctrl.q_d)
    tau = robot.K @ (ctrl.theta_d - ctrl.q_d)
    assert np.abs(tau - g_d).max() > 1e-3 * np.abs(g_d).max()


def test_motor_command_writes_into_one_buffer() -> None:
    robot = proportional(flexjoint.load_model("testbed-45"))
    ctrl = StateFeedbackController(robot, design_mimo(robot), [0.3, 0.1])
    rng = np.random.default_rng(1)
    a_in, b_in = rng.normal(size=(4, 2)), rng.normal(size=(4, 2))
    a = ctrl.motor_command(*a_in)
    a_values = a.copy()
    b = ctrl.motor_command(*b_in)
    assert b is a  # the same buffer, overwritten: no new array per call
    assert not np.array_equal(b, a_values)
    np.testing.assert_array_equal(ctrl.motor_command(*a_in), a_values)
    assert ctrl.motor_command(*b_in) is a


def test_gains_from_a_file_use_the_robot_model(tmp_path) -> None:
    robot = flexjoint.load_model("testbed-45")
    gains = design_mimo(robot)
    data = {k: getattr(gains, k).tolist() for k in ("K_P", "K_D", "K_T", "K_S")} | {"lambda_J": gains.lambda_J}
    path = tmp_path / "g.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    loaded = load_gains(path, n=2)
    a = StateFeedbackController(robot, gains, [0.2, 0.4])
    b = StateFeedbackController(robot, loaded, [0.2, 0.4])
    np.testing.assert_allclose(b.G, a.G, rtol=1e-12)
    np.testing.assert_allclose(b.u0, a.u0, rtol=1e-12)


def test_gains_for_another_robot_are_rejected() -> None:
    robot = flexjoint.load_model("testbed-45")
    one = GroupSpec(K=np.array([[1e3]]), M=np.array([[0.1]]), T=np.eye(1), J_m=np.array([0.2]), gravity=np.ones(1))
    single = build_robot([one], 1e-3)
    with pytest.raises(ValidationError, match=r"gains: expected gains for 1 joints, got gains for 2 joints"):
        StateFeedbackController(single, design_mimo(robot))


def test_a_bad_reference_is_rejected() -> None:
    robot = flexjoint.load_model("testbed-45")
    ctrl = StateFeedbackController(robot, design_mimo(robot))
    with pytest.raises(ValidationError, match=r"q_d: expected shape \(2,\), got shape \(3,\)"):
        ctrl.set_reference([0.0, 0.0, 0.0])
    with pytest.raises(ValidationError, match=r"q_d: expected finite values, got nan at index \(1,\)"):
        ctrl.set_reference([0.0, np.nan])


def test_offsets_of_a_whole_reference_equal_set_reference_per_row(
    arm: flexjoint.FlexibleJointRobot, arm_mimo: flexjoint.Gains
) -> None:
    """The per-trajectory precomputation on a URDF arm (gravity once per run of equal rows)."""
    robot = arm
    ctrl = StateFeedbackController(robot, arm_mimo)
    rng = np.random.default_rng(11)
    a, b = rng.uniform(-0.5, 0.5, (2, 7))
    moving = a + np.linspace(0.0, 1.0, 5)[:, None] * (b - a)
    # rest, move, rest, a jump back to the first rest position, and a single sample
    q_d = np.vstack([np.repeat(a[None], 4, 0), moving, np.repeat(b[None], 3, 0), np.repeat(a[None], 2, 0), [b]])
    u0, theta_d = ctrl.offsets(q_d)
    assert u0.shape == theta_d.shape == q_d.shape
    for k, row in enumerate(q_d):
        ctrl.set_reference(row)
        np.testing.assert_allclose(u0[k], ctrl.u0, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(theta_d[k], ctrl.theta_d, rtol=1e-12, atol=1e-12)
