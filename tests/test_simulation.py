"""The closed-loop simulator (``flexjoint.simulation.simulate``) against independent references.

* Accuracy: the same sampled loop (runtime controller, zero-order hold, torque limits)
  written here and integrated period by period with ``scipy.integrate.solve_ivp``
  (DOP853, rtol 1e-12, atol 1e-13); the compiled RK4 must agree to 1e-6 rad.
* Physics of the plant (eq. 4-6): energy conservation without control and damping,
  work of an external torque, and the rigid limit of very stiff joints.
* Divergence is reported as :class:`SimulationError` with the time and the state.
* The Lyapunov function of eq. 41 decreases along a certified friction-free run.
* Scenarios: shapes, values, custom references and rejected inputs.

All runs are short (0.3-0.5 s simulated): the compiled kernel is cached after the
first call of the session.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexjoint.design.gains import Gains
from flexjoint.design.state_feedback import design_mimo
from flexjoint.errors import SimulationError, ValidationError
from flexjoint.model import ConstantInertia, FlexibleJointRobot, JointGroup, Motors
from flexjoint.model.coupling import DIFFERENTIAL_GEAR
from flexjoint.runtime.controller import StateFeedbackController
from flexjoint.simulation import (
    Scenario,
    Sensors,
    SimulationResult,
    SimulationSettings,
    disturbance,
    make_scenario,
    simulate,
    step,
    trajectory,
)
from flexjoint.simulation.result import ALWAYS
from flexjoint.stability import LyapunovFunction, certify

RATE = 3000.0


def state(res: SimulationResult) -> np.ndarray:
    """The recorded plant state ``[theta_m, dtheta_m, q, dq]`` (motor side in motor coordinates)."""
    return np.hstack([res.theta_m, res.dtheta_m, res.q, res.dq])


# ---------------------------------------------------------------- reference loop
def reference_run(
    robot: FlexibleJointRobot, gains: Gains, scenario: Scenario, rate_hz: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sampled closed loop without friction, ideal sensors, integrated by solve_ivp per period.

    Per period ``k``: ``u_m = clip(G [theta_m, dtheta_m, tau, dtau] + u0(q_d[k]), +-limit)``
    from the true state, held while eq. 4-6 are integrated over the period::

        J_m thdd_m = u_m - T^T (K Delta + D dDelta),  M qdd = K Delta + D dDelta - g(q) + tau_ext,
        Delta = T theta_m - q.

    Returns ``t``, the state at the start of each period and the command.
    """
    n = robot.n
    dt = 1.0 / rate_hz
    N = int(np.floor(scenario.duration / dt + 1e-9)) + 1
    t = np.arange(N) * dt
    ctrl = StateFeedbackController(robot, gains)
    q_d, ext = scenario.q_d(t), scenario.tau_ext(t)
    u0, _ = ctrl.offsets(q_d)
    T, K, D = robot.T, robot.K, robot.D
    J_m, M, a = robot.motors.inertia, robot.rigid_body.M, robot.rigid_body.a
    lim = robot.motors.torque_limit
    q0 = q_d[0]
    theta0 = q0 + np.linalg.solve(K, a * np.sin(q0))  # at rest in equilibrium for q_d(0)
    x = np.concatenate([np.linalg.solve(T, theta0), np.zeros(n), q0, np.zeros(n)])
    X, U = np.empty((N, 4 * n)), np.empty((N, n))
    for k in range(N):
        X[k] = x
        th_m, dth_m, q, dq = np.split(x, 4)
        y = np.concatenate([th_m, dth_m, K @ (T @ th_m - q), K @ (T @ dth_m - dq)])
        u = np.clip(ctrl.G @ y + u0[k], -lim, lim)
        U[k] = u

        def f(_t: float, x: np.ndarray, u: np.ndarray = u, e: np.ndarray = ext[k]) -> np.ndarray:
            th_m, dth_m, q, dq = np.split(x, 4)
            tau_j = K @ (T @ th_m - q) + D @ (T @ dth_m - dq)
            return np.concatenate([dth_m, (u - T.T @ tau_j) / J_m, dq, np.linalg.solve(M, tau_j - a * np.sin(q) + e)])

        x = solve_ivp(f, (0.0, dt), x, method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
    return t, X, U


def split_errors(res: SimulationResult, X: np.ndarray) -> tuple[float, float]:
    """Largest position error (theta_m, q) [rad] and velocity error [rad/s] against a reference."""
    n = res.n
    err = np.abs(state(res) - X)
    pos = np.r_[0:n, 2 * n : 3 * n]
    vel = np.r_[n : 2 * n, 3 * n : 4 * n]
    return float(err[:, pos].max()), float(err[:, vel].max())


@pytest.mark.parametrize("kind", ["step", "trajectory"])
def test_agrees_with_solve_ivp_reference(testbed: FlexibleJointRobot, testbed_mimo: Gains, kind: str) -> None:
    sc = step(testbed, duration=0.3) if kind == "step" else trajectory(testbed, duration=0.3, move_time=0.2)
    t, X, U = reference_run(testbed, testbed_mimo, sc, RATE)
    res = simulate(testbed, testbed_mimo, sc, rate_hz=RATE, friction=False, sensors=Sensors.ideal())
    np.testing.assert_array_equal(res.t, t)
    pos, vel = split_errors(res, X)
    print(f"\n{kind}: position error {pos:.3g} rad, velocity error {vel:.3g} rad/s (one step per smooth period)")
    assert pos < 1e-6, f"{kind}: position error {pos:.3g} rad, velocity error {vel:.3g} rad/s"
    assert vel < 1e-4, f"{kind}: velocity error {vel:.3g} rad/s"
    # the command follows the state: same law, same saturation (the step saturates at 40 N m)
    assert np.max(np.abs(res.u_m - U)) < 1e-2
    if kind == "step":
        assert np.max(np.abs(res.u_m)) == pytest.approx(40.0)
        # fourth-order Runge-Kutta: halving the step divides the error by about 16 (fixed steps: without friction
        # every period is smooth, and the default takes it in one step)
        fixed = {"rate_hz": RATE, "friction": False, "sensors": Sensors.ideal(), "smooth_substeps": None}
        pos, _ = split_errors(simulate(testbed, testbed_mimo, sc, substeps=2, **fixed), X)
        res4 = simulate(testbed, testbed_mimo, sc, substeps=4, **fixed)
        pos4, vel4 = split_errors(res4, X)
        print(f"{kind}: position error {pos4:.3g} rad, velocity error {vel4:.3g} rad/s (substeps 4)")
        assert pos / pos4 > 8.0, f"error ratio substeps 2 -> 4: {pos / pos4:.3g} (RK4 expects ~16)"


# ------------------------------------------------------- uncontrolled plants
LAMBDA_J = 2e-4  # [s^2]


def free_robot(
    stiffness_scale: float = 1.0, damping: float = 0.0, name: str = "free"
) -> tuple[FlexibleJointRobot, float]:
    """A differential pair (j1, j2, unequal motors) and a single joint j3, with ``J = lambda_J K`` exactly.

    ``K = J / lambda_J`` with ``J = T^-T J_m T^-1`` (coupled, since the motors differ), so that
    the torque feedback of eq. 22 is the identity (``A = J (lambda_J K)^-1 = I``). With all gains
    zero and no gravity compensation the motor command is then ``u_m = 0``: the plant runs free.
    ``D = damping sqrt(scale) lambda_J K`` (zero by default: ``make_group`` refuses D = 0, so
    the groups are built directly). The link inertia is fully coupled and gravity acts on every joint.
    Returns the robot and its ``lambda_J``.
    """
    J_m = np.array([0.02, 0.035, 0.05])
    T = np.zeros((3, 3))
    T[:2, :2] = DIFFERENTIAL_GEAR
    T[2, 2] = 1.0
    T_inv = np.linalg.inv(T)
    J = T_inv.T @ np.diag(J_m) @ T_inv
    lam = LAMBDA_J / stiffness_scale
    K = 0.5 * (J + J.T) / lam
    D = damping * np.sqrt(stiffness_scale) * LAMBDA_J * K
    groups = (
        JointGroup(("j1", "j2"), (0, 1), DIFFERENTIAL_GEAR.copy(), K[:2, :2].copy(), D[:2, :2].copy(), "differential"),
        JointGroup(("j3",), (2,), np.eye(1), K[2:, 2:].copy(), D[2:, 2:].copy(), "identity"),
    )
    M = np.array([[0.4, 0.05, 0.02], [0.05, 0.1, 0.01], [0.02, 0.01, 0.08]])
    robot = FlexibleJointRobot(
        name, ("j1", "j2", "j3"), groups, Motors.create(J_m), ConstantInertia(M, [6.0, 2.0, 1.5])
    )
    return robot, lam


def zero_gains(robot: FlexibleJointRobot, lam: float) -> Gains:
    Z = np.zeros((robot.n, robot.n))
    return Gains(robot.joints, Z, Z, Z, Z, lam)


def energy(robot: FlexibleJointRobot, res: SimulationResult) -> np.ndarray:
    """``1/2 dth_m^T J_m dth_m + 1/2 dq^T M dq + 1/2 Delta^T K Delta + U_g(q)`` per sample [J]."""
    rb = robot.rigid_body
    De = res.theta - res.q
    kinetic = 0.5 * np.sum(robot.motors.inertia * res.dtheta_m**2, axis=1)
    kinetic += 0.5 * np.einsum("ki,ij,kj->k", res.dq, rb.M, res.dq)
    elastic = 0.5 * np.einsum("ki,ij,kj->k", De, robot.K, De)
    return kinetic + elastic + np.sum(rb.a * (1.0 - np.cos(res.q)), axis=1)


def test_free_robot_is_built_as_intended() -> None:
    robot, lam = free_robot()
    np.testing.assert_allclose(robot.J, lam * robot.K, rtol=1e-12)
    assert robot.K[0, 1] != 0.0 and np.all(robot.D == 0.0)
    ctrl = StateFeedbackController(robot, zero_gains(robot, lam), gravity_compensation=False)
    assert np.max(np.abs(ctrl.G)) < 1e-12
    assert np.all(ctrl.offsets(np.full((3, 3), 0.4))[0] == 0.0)


def test_energy_is_conserved_without_control_and_damping() -> None:
    # The simulator starts at rest where the joint springs hold gravity for q_d(0), with the
    # motors where a controller would hold them. Here nothing holds them (u_m = 0): the spring
    # preload K Delta = g(q_start) accelerates the motors, and the whole robot swings freely.
    # That is the cleanest non-equilibrium start: no external torque, so E must stay constant.
    robot, lam = free_robot()
    sc = step(robot, amplitude=0.0, duration=0.5, q_start=[0.4, -0.3, 0.6])
    res = simulate(
        robot, zero_gains(robot, lam), sc, sensors=Sensors.ideal(), gravity_compensation=False, compensation="none"
    )
    assert np.max(np.abs(res.u_m)) < 1e-12
    assert np.all(np.ptp(res.q, axis=0) > 0.3), "the robot must actually move"
    E = energy(robot, res)
    drift = np.max(np.abs(E - E[0])) / E[0]
    assert drift < 1e-6, f"relative energy drift {drift:.3g} over 0.5 s (E0 = {E[0]:.4g} J)"


def test_energy_changes_by_the_work_of_the_external_torque() -> None:
    # dE/dt = tau_ext . dq. The torque is held over each control period (zero-order hold),
    # so the work of period k is exactly tau_ext[k] . (q[k+1] - q[k]); after t_off, E is constant.
    robot, lam = free_robot()
    sc = disturbance(robot, torque=[1.0, -0.5, 0.7], t_start=0.05, t_off=0.25, duration=0.5, q_start=[0.4, -0.3, 0.6])
    res = simulate(
        robot, zero_gains(robot, lam), sc, sensors=Sensors.ideal(), gravity_compensation=False, compensation="none"
    )
    E = energy(robot, res)
    work = np.concatenate([[0.0], np.cumsum(np.sum(res.tau_ext[:-1] * np.diff(res.q, axis=0), axis=1))])
    assert abs(work[-1]) > 0.1 * E[0], "the torque must do noticeable work"
    balance = np.max(np.abs(E - E[0] - work)) / E[0]
    assert balance < 1e-6, f"energy balance error {balance:.3g} (relative to E0 = {E[0]:.4g} J)"
    off = res.t >= 0.25 + 1e-9
    assert np.ptp(E[off]) / E[0] < 1e-6


def rigid_reference(robot: FlexibleJointRobot, tau_ext: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``(J + M) qdd + g(q) = tau_ext``: the motors locked to the links (theta = q), from rest at 0."""
    Mr = robot.J + robot.rigid_body.M
    a = robot.rigid_body.a
    n = robot.n

    def f(_t: float, x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[n:], np.linalg.solve(Mr, tau_ext - a * np.sin(x[:n]))])

    sol = solve_ivp(f, (0.0, t[-1]), np.zeros(2 * n), t_eval=t, method="DOP853", rtol=1e-12, atol=1e-13)
    return sol.y[:n].T


def test_stiff_joints_approach_the_rigid_robot() -> None:
    tq = np.array([1.0, -0.5, 0.7])
    errors = []
    for scale in (1.0, 10.0, 100.0):
        # K x scale with J = lambda_J K kept (lambda_J / scale), D ~ sqrt(scale) K (same damping
        # ratio), RK4 substeps ~ sqrt(scale) for the faster joint modes
        robot, lam = free_robot(scale, damping=1.0)
        sc = disturbance(robot, torque=tq, t_start=0.0, t_off=1.0, duration=0.3)
        res = simulate(
            robot, zero_gains(robot, lam), sc, sensors=Sensors.ideal(), gravity_compensation=False, compensation="none",
            substeps=int(2 * np.sqrt(scale)),
        )  # fmt: skip
        q_rigid = rigid_reference(robot, tq, res.t)
        errors.append(float(np.max(np.abs(res.q - q_rigid)) / np.max(np.abs(q_rigid))))
    print("\nrigid limit, relative error for K x 1, 10, 100:", ", ".join(f"{e:.3g}" for e in errors))
    assert errors[0] > errors[1] > errors[2], errors
    assert errors[0] / errors[1] > 5.0 and errors[1] / errors[2] > 5.0, f"error ~ 1/K expected: {errors}"
    assert errors[2] < 1e-4, errors


# ------------------------------------------------------------------ divergence
STATE_NAME = r"(theta_m|dtheta_m)\[motor [12]\]|(q|dq)\[j[45]\]"


@pytest.mark.parametrize("case", ["unstable gains", "low rate"])
def test_divergence_raises_with_time_and_state(testbed: FlexibleJointRobot, testbed_mimo: Gains, case: str) -> None:
    if case == "unstable gains":  # negative position gain on both modes, no saturation to hold it
        gains = design_mimo(testbed, modal_gains=[[-5.0, 0.1, 0.0, 0.0], [-5.0, 0.1, 0.0, 0.0]])
        kwargs: dict[str, object] = {"torque_limits": False}
    else:  # the default design sampled at 100 Hz
        gains, kwargs = testbed_mimo, {"rate_hz": 100.0}
    with pytest.raises(SimulationError, match=rf"diverged at t = [0-9.e-]+ s: ({STATE_NAME}) left") as info:
        simulate(testbed, gains, step(testbed, duration=0.5), **kwargs)  # type: ignore[arg-type]
    exc = info.value
    assert exc.time is not None and 0.0 < exc.time < 0.5
    assert exc.state is not None and re.fullmatch(STATE_NAME, exc.state)
    assert f"t = {exc.time:.4g} s: {exc.state}" in str(exc)


def test_saturated_unstable_loop_returns_finite_signals(testbed: FlexibleJointRobot) -> None:
    # the same unstable gains with the motor torque limits: bounded input, so no divergence, and
    # the result is finite everywhere (never NaN), even though the links run far from the target
    gains = design_mimo(testbed, modal_gains=[[-5.0, 0.1, 0.0, 0.0], [-5.0, 0.1, 0.0, 0.0]])
    res = simulate(testbed, gains, step(testbed, duration=0.3))
    assert all(np.all(np.isfinite(v)) for v in res.signals.values())
    assert np.max(np.abs(res.u_m)) == pytest.approx(40.0)
    assert np.max(np.abs(res.q_d - res.q)) > 0.5


# -------------------------------------------------------------- Lyapunov function
def test_lyapunov_function_decreases_along_a_certified_run(testbed: FlexibleJointRobot, testbed_mimo: Gains) -> None:
    assert certify(testbed, testbed_mimo).certified
    t_step = 0.01
    sc = step(testbed, amplitude=0.02, t_start=t_step, duration=0.5)
    # unsaturated (the certificate is for the linear law), friction-free, ideal sensors, 20 kHz
    res = simulate(
        testbed, testbed_mimo, sc, rate_hz=20000.0, friction=False, sensors=Sensors.ideal(), torque_limits=False
    )
    V = LyapunovFunction(testbed, testbed_mimo, res.q_d[-1])
    x = np.hstack([res.theta, res.dtheta, res.q, res.dq])
    k0 = int(np.argmax(res.t >= t_step))
    assert np.all(res.q_d[k0:] == res.q_d[-1])
    v = np.array([V.value(xk) for xk in x[k0:]])
    rise = float(np.max(np.diff(v))) / v[0]
    print(f"\nV(step) = {v[0]:.4g} J, largest rise per sample {rise:.3g} V(step), V(end) = {v[-1] / v[0]:.3g} V(step)")
    # the sampled controller is not the continuous one: allow 1e-6 V(step) per sample
    assert rise < 1e-6, f"V increases by {rise:.3g} V(step) in one sample"
    assert v[-1] < 0.01 * v[0]


# -------------------------------------------------------------------- scenarios
def test_step_scenario(testbed: FlexibleJointRobot) -> None:
    sc = step(testbed, amplitude=[0.03, -0.01], t_start=0.1, duration=0.4, q_start=[0.2, 0.1])
    assert sc.name == "step" and sc.duration == 0.4
    t = np.array([0.0, 0.0999, 0.1, 0.3])
    np.testing.assert_allclose(sc.q_d(t), [[0.2, 0.1], [0.2, 0.1], [0.23, 0.09], [0.23, 0.09]], rtol=1e-15)
    np.testing.assert_array_equal(sc.tau_ext(t), np.zeros((4, 2)))
    np.testing.assert_array_equal(sc.q_start, [0.2, 0.1])
    assert sc.events["t_start"] == 0.1
    np.testing.assert_array_equal(sc.events["amplitude"], [0.03, -0.01])


def test_trajectory_scenario_is_a_rest_to_rest_quintic(testbed: FlexibleJointRobot) -> None:
    amp, t0, T = np.array([0.1, -0.05]), 0.05, 0.4
    sc = trajectory(testbed, amplitude=amp, t_start=t0, move_time=T, duration=0.6)
    q = sc.q_d
    np.testing.assert_array_equal(q(np.array([0.0, t0])), np.zeros((2, 2)))
    np.testing.assert_allclose(q(np.array([t0 + T, 0.6])), [amp, amp], rtol=1e-14)
    np.testing.assert_allclose(q(np.array([t0 + T / 2]))[0], amp / 2, rtol=1e-12)
    h = 1e-6
    for te in (t0, t0 + T):  # zero velocity and acceleration at both ends (one-sided differences)
        for side in (-1.0, 1.0):
            v = (q(np.array([te + side * h])) - q(np.array([te])))[0] / (side * h)
            assert np.all(np.abs(v) < 1e-9), v
    v_mid = (q(np.array([t0 + T / 2 + h])) - q(np.array([t0 + T / 2 - h])))[0] / (2 * h)
    np.testing.assert_allclose(v_mid, 15.0 / 8.0 * amp / T, rtol=1e-6)  # peak velocity of the quintic
    s = np.linspace(0.0, 0.6, 601)
    assert np.all(np.diff(q(s)[:, 0]) >= 0) and np.all(np.diff(q(s)[:, 1]) <= 0)  # monotone
    assert sc.events == {"t_start": t0, "amplitude": sc.events["amplitude"], "move_time": T}


def test_disturbance_scenario(testbed: FlexibleJointRobot) -> None:
    sc = disturbance(testbed, torque=[2.0, -1.0], t_start=0.1, t_off=0.2, duration=0.3, q_start=[0.1, 0.0])
    t = np.array([0.0, 0.0999, 0.1, 0.1999, 0.2, 0.3])
    on = np.array([0, 0, 1, 1, 0, 0], dtype=float)[:, None]
    np.testing.assert_array_equal(sc.tau_ext(t), on * [2.0, -1.0])
    np.testing.assert_array_equal(sc.q_d(t), np.tile([0.1, 0.0], (6, 1)))
    assert (sc.events["t_start"], sc.events["t_off"]) == (0.1, 0.2)


def test_every_scenario_starts_at_t_start_and_the_former_names_still_work(testbed: FlexibleJointRobot) -> None:
    t = np.linspace(0.0, 0.5, 501)
    with pytest.warns(DeprecationWarning, match=r"^step\(t_step=\.\.\.\) is now t_start=$"):
        old = step(testbed, t_step=0.2)
    new = step(testbed, t_start=0.2)
    assert old.events["t_start"] == new.events["t_start"] == 0.2
    np.testing.assert_array_equal(old.q_d(t), new.q_d(t))
    with pytest.warns(DeprecationWarning, match=r"^disturbance\(t_on=\.\.\.\) is now t_start=$"):
        old = disturbance(testbed, t_on=0.1, t_off=0.3)
    new = make_scenario("disturbance", testbed, t_start=0.1, t_off=0.3)
    assert old.events["t_start"] == new.events["t_start"] == 0.1
    np.testing.assert_array_equal(old.tau_ext(t), new.tau_ext(t))
    assert {make_scenario(name, testbed).events["t_start"] for name in ("trajectory", "point_to_point")} == {0.05, 0.5}


def test_make_scenario_by_name(testbed: FlexibleJointRobot) -> None:
    for name in ("step", "trajectory", "disturbance"):
        sc = make_scenario(name, testbed, duration=0.2)
        assert sc.name == name and sc.duration == 0.2


def test_custom_scenario_is_simulated_as_given(testbed: FlexibleJointRobot, testbed_mimo: Gains) -> None:
    def q_d(t: np.ndarray) -> np.ndarray:
        return np.stack([0.05 * np.sin(2 * np.pi * 2 * t), 0.02 * t], axis=1)

    def tau_ext(t: np.ndarray) -> np.ndarray:
        return np.stack([np.zeros_like(t), 0.3 * (t > 0.1)], axis=1)

    sc = Scenario.custom(testbed, q_d, 0.2, tau_ext=tau_ext, name="wave")
    assert sc.name == "wave" and sc.events == {}
    np.testing.assert_array_equal(sc.q_start, [0.0, 0.0])
    res = simulate(testbed, testbed_mimo, sc, seed=3)
    np.testing.assert_array_equal(res.q_d, q_d(res.t))
    np.testing.assert_array_equal(res.tau_ext, tau_ext(res.t))
    assert res.metadata["scenario"] == {"name": "wave", "duration": 0.2}
    assert np.ptp(res.q[:, 0]) > 0.6 * np.ptp(res.q_d[:, 0])  # the link follows (with lag: 10 Hz loop, friction)
    default = Scenario.custom(testbed, q_d, 0.2)
    assert default.name == "custom"
    np.testing.assert_array_equal(default.tau_ext(np.zeros(3)), np.zeros((3, 2)))


def test_every_signal_is_finite_with_the_documented_shape(testbed: FlexibleJointRobot, testbed_mimo: Gains) -> None:
    res = simulate(testbed, testbed_mimo, trajectory(testbed, duration=0.2), compensation="observer")
    N = round(0.2 * RATE) + 1
    assert res.t.shape == (N,)
    assert set(res.signals) == set(ALWAYS)
    for name, v in res.signals.items():
        assert v.shape == (N, 2), name
        assert np.all(np.isfinite(v)), name


# ---------------------------------------------------------------- bad inputs
@pytest.mark.parametrize("duration", [-0.1, 0.0, float("nan"), float("inf")])
def test_bad_duration_is_rejected(testbed: FlexibleJointRobot, duration: float) -> None:
    for fn in (step, trajectory, disturbance):
        with pytest.raises(ValidationError, match=r"duration: expected a positive duration \[s\], got"):
            fn(testbed, duration=duration)
    with pytest.raises(ValidationError, match=r"duration: expected a positive duration"):
        Scenario.custom(testbed, lambda t: np.zeros((t.size, 2)), duration)


def test_bad_scenario_inputs_are_rejected(testbed: FlexibleJointRobot, testbed_mimo: Gains) -> None:
    with pytest.raises(
        ValidationError, match=r"q_d: expected a function of t \(N,\) returning shape \(N, 2\), got shape \(1,\)"
    ):
        Scenario.custom(testbed, lambda t: np.zeros(t.size), 0.2)
    with pytest.raises(ValidationError, match=r"q_d: .*got shape \(1, 3\)"):
        Scenario.custom(testbed, lambda t: np.zeros((t.size, 3)), 0.2)
    with pytest.raises(
        ValidationError,
        match=r"scenario: expected one of \['disturbance', 'hold', 'point_to_point', 'step', 'trajectory'\], "
        r"got 'ramp'",
    ):
        make_scenario("ramp", testbed)
    with pytest.raises(ValidationError, match=r"move_time: expected a positive time \[s\], got -0.1"):
        trajectory(testbed, move_time=-0.1)
    with pytest.raises(ValidationError, match=r"q_start"):
        step(testbed, q_start=[0.0, 0.0, 0.0])
    with pytest.raises(ValidationError, match=r"amplitude"):
        step(testbed, amplitude=[0.1, 0.2, 0.3])
    bad_torque = Scenario.custom(testbed, lambda t: np.zeros((t.size, 2)), 0.1, tau_ext=lambda t: np.zeros(t.size))
    with pytest.raises(
        ValidationError, match=r"scenario.tau_ext: expected finite values of shape \(301, 2\), got shape \(301,\)"
    ):
        simulate(testbed, testbed_mimo, bad_torque)
    nan_ref = Scenario.custom(testbed, lambda t: np.where(t[:, None] > 0.05, np.nan, 0.0) * np.ones(2), 0.1)
    with pytest.raises(ValidationError, match=r"scenario.q_d: expected finite values"):
        simulate(testbed, testbed_mimo, nan_ref)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"compensation": "magic"}, r"compensation: expected one of \['none', 'exact', 'observer'\], got 'magic'"),
        ({"rate_hz": -3000.0}, r"rate_hz: expected a positive controller rate \[Hz\], got -3000.0"),
        ({"rate_hz": 0.0}, r"rate_hz: expected a positive controller rate"),
        ({"substeps": 0}, r"substeps: expected at least 1, got 0"),
        ({"observer_bandwidth_hz": -1.0}, r"observer_bandwidth_hz: expected a positive bandwidth"),
        ({"sensors": Sensors(derivative="exact")}, r"sensors.derivative: expected 'filtered' or 'ideal', got 'exact'"),
        ({"sensors": Sensors(torque_noise=-0.1)}, r"sensors.torque_noise: expected a non-negative value"),
        (
            {"sensors": Sensors(derivative_cutoff_hz=0.0)},
            r"sensors.derivative_cutoff_hz: expected a positive frequency",
        ),
    ],
)
def test_bad_simulation_options_are_rejected(
    testbed: FlexibleJointRobot, testbed_mimo: Gains, kwargs: dict[str, object], message: str
) -> None:
    with pytest.raises(ValidationError, match=message):
        simulate(testbed, testbed_mimo, step(testbed, duration=0.1), **kwargs)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match=message):
        SimulationSettings(**kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"substeps": 2.5}, r"^substeps: expected at least 1, got 2.5$"),
        ({"substeps": 1001}, r"^substeps: expected at most 1000, got 1001$"),
        ({"rate_hz": 2e6}, r"^rate_hz: expected a controller rate up to 1e\+06 Hz, got 2000000.0$"),
        ({"seed": -1}, r"^seed: expected a non-negative integer, got -1$"),
        ({"integration": "rk45"}, r"^integration: expected one of \['fast', 'exact', 'per-period'\], got 'rk45'$"),
        ({"max_run_bytes": 0.0}, r"^max_run_bytes: expected a positive number of bytes, got 0.0$"),
    ],
)
def test_the_settings_check_themselves_when_made(kwargs: dict[str, object], message: str) -> None:
    """Every field is checked on construction, and again by ``dataclasses.replace``, with one message."""
    with pytest.raises(ValidationError, match=message):
        SimulationSettings(**kwargs)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match=message):
        dataclasses.replace(SimulationSettings(), **kwargs)


def test_the_settings_are_the_keywords(testbed: FlexibleJointRobot, testbed_mimo: Gains) -> None:
    """A run with settings equals the run with the same keywords bit for bit; keywords override settings."""
    sc = step(testbed, duration=0.2)
    kw = {"rate_hz": 2000.0, "substeps": 3, "compensation": "exact", "seed": 5, "sensors": Sensors.ideal()}
    settings = SimulationSettings(**kw)  # type: ignore[arg-type]
    assert settings.compensation == "exact" and settings.compensation is type(settings.compensation).EXACT
    by_keywords, by_settings = simulate(testbed, testbed_mimo, sc, **kw), simulate(testbed, testbed_mimo, sc, settings)
    assert by_keywords.equals(by_settings) and by_keywords.metadata == by_settings.metadata
    assert by_keywords.metadata["compensation"] == "exact" and type(by_keywords.metadata["compensation"]) is str
    seed_6 = simulate(testbed, testbed_mimo, sc, settings, seed=6)
    assert seed_6.equals(simulate(testbed, testbed_mimo, sc, dataclasses.replace(settings, seed=6)))
    assert seed_6.metadata["seed"] == 6 and settings.seed == 5  # the settings are frozen: a new record
    with pytest.raises(dataclasses.FrozenInstanceError):
        settings.seed = 7  # type: ignore[misc]
    with pytest.raises(TypeError, match=r"^simulate\(\) got an unexpected keyword argument 'rate'$"):
        simulate(testbed, testbed_mimo, sc, rate=2000.0)
    with pytest.raises(ValidationError, match=r"^settings: expected a SimulationSettings, got dict$"):
        simulate(testbed, testbed_mimo, sc, {"seed": 1}, seed=2)  # type: ignore[arg-type]
    assert settings.to_dict()["compensation"] == "exact" and settings.to_dict()["sensors"]["derivative"] == "ideal"


def test_the_run_size_bound_is_a_setting(testbed: FlexibleJointRobot, testbed_mimo: Gains) -> None:
    small = SimulationSettings(max_run_bytes=2**20)  # 1 MiB: 1365 periods of 2 joints at 384 bytes each
    message = (
        r"^duration: expected a run of at most 1.37e\+03 samples at 3000 Hz \(0.000976562 GiB of arrays, about "
        r"0.455 s\), got 1 s \(3e\+03 samples\)$"
    )
    with pytest.raises(ValidationError, match=message):
        simulate(testbed, testbed_mimo, step(testbed, duration=1.0), small)
    assert simulate(testbed, testbed_mimo, step(testbed, duration=0.1), small).t.shape == (301,)


def test_gains_for_another_robot_are_rejected(testbed: FlexibleJointRobot) -> None:
    robot, lam = free_robot()
    with pytest.raises(ValidationError, match=r"gains: expected gains for 2 joints, got gains for 3 joints"):
        simulate(testbed, zero_gains(robot, lam), step(testbed, duration=0.1))
