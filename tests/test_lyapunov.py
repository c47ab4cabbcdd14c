"""The Lyapunov function of eq. 41 and its rate, eq. 58, along the simulated nonlinear closed loop.

The plant is simulated here in link coordinates, independently of the package's
analysis code, with ``scipy.integrate.solve_ivp`` (no friction)::

    J thdd = u - K Delta - D dDelta,   M(q) qdd + C(q, dq) dq + g(q) = K Delta + D dDelta,   Delta = theta - q,

with ``u = T^-T u_m`` and ``u_m`` the motor command of the runtime controller
(:class:`~flexjoint.runtime.controller.StateFeedbackController`) from the motor
positions ``T^-1 theta``, velocities ``T^-1 dtheta`` and the torque measurements
``K Delta``, ``K dDelta``. The time derivative of ``V`` along the trajectory is
computed by the chain rule, ``grad V . f`` with a central-difference gradient of
``LyapunovFunction.value`` and the ODE right-hand side ``f``, and compared with
``LyapunovFunction.rate``; the integral of ``rate`` is carried as an extra ODE state.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from flexjoint.design.gains import Gains
from flexjoint.design.state_feedback import design_mimo
from flexjoint.model import FlexibleJointRobot, load_model, make_group
from flexjoint.runtime.controller import StateFeedbackController
from flexjoint.stability import LyapunovFunction, certify
from strategies import random_robot
from two_link_arm import TwoLinkArmWithJacobian

SETTINGS = settings(max_examples=20, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
seeds = st.integers(0, 2**32 - 1)
RTOL, ATOL = 1e-10, 1e-12

Rhs = Callable[[float, np.ndarray], np.ndarray]


# ------------------------------------------------------------ the plant
def closed_loop(robot: FlexibleJointRobot, gains: object, q_d: np.ndarray) -> Rhs:
    """``f(t, x)``, ``x = [theta, dtheta, q, dq]`` (link coordinates), under the runtime controller."""
    ctrl = StateFeedbackController(robot, gains, q_d)  # type: ignore[arg-type]
    n = robot.n
    K, D = robot.K, robot.D
    J_inv = np.linalg.inv(robot.J)
    T_inv = np.linalg.inv(robot.T)
    rb = robot.rigid_body

    def f(t: float, x: np.ndarray) -> np.ndarray:
        th, dth, q, dq = x[:n], x[n : 2 * n], x[2 * n : 3 * n], x[3 * n : 4 * n]
        De, dDe = th - q, dth - dq
        u_m = ctrl.motor_command(T_inv @ th, T_inv @ dth, K @ De, K @ dDe)
        u = T_inv.T @ u_m  # eq. 19 without friction
        thdd = J_inv @ (u - K @ De - D @ dDe)
        qdd = np.linalg.solve(rb.mass_matrix(q), K @ De + D @ dDe - rb.nonlinear_effects(q, dq) - rb.gravity(q))
        return np.concatenate([dth, thdd, dq, qdd])

    return f


def grad(V: Callable[[np.ndarray], float], x: np.ndarray) -> np.ndarray:
    """Central-difference gradient."""
    out = np.empty_like(x)
    for i in range(x.size):
        h = 1e-6 * max(1.0, abs(x[i]))
        e = np.zeros_like(x)
        e[i] = h
        out[i] = (V(x + e) - V(x - e)) / (2 * h)
    return out


def check_trajectory(
    robot: FlexibleJointRobot,
    gains: object,
    q_d: np.ndarray,
    x0: np.ndarray,
    t_end: float,
    *,
    certified: bool,
    samples: int = 200,
) -> dict[str, float]:
    """Simulate; check ``rate`` against the numerical derivative of ``V``; for certified gains ``rate <= 0``."""
    L = LyapunovFunction(robot, gains, q_d)  # type: ignore[arg-type]
    f = closed_loop(robot, gains, q_d)
    m = x0.size

    def augmented(t: float, z: np.ndarray) -> np.ndarray:
        return np.concatenate([f(t, z[:m]), [L.rate(z[:m])]])

    sol = solve_ivp(
        augmented, (0.0, t_end), np.concatenate([x0, [0.0]]), method="DOP853", rtol=RTOL, atol=ATOL, dense_output=True
    )
    assert sol.success, sol.message
    ts = np.linspace(0.0, t_end, samples)
    Z = sol.sol(ts)
    X = Z[:m]
    V = np.array([L.value(x) for x in X.T])
    rate = np.array([L.rate(x) for x in X.T])
    chain = np.array([grad(L.value, x) @ f(0.0, x) for x in X.T])
    scale = float(np.max(np.abs(rate)))
    assert scale > 0.0
    rel = float(np.max(np.abs(chain - rate))) / scale
    assert rel < 1e-5, f"dV/dt by the chain rule differs from rate by {rel:.2e} of max |rate|"
    # V(t) - V(0) is the integral of rate
    drift = float(np.max(np.abs(V - V[0] - Z[m]))) / V[0]
    assert drift < 1e-6, drift
    if certified:
        assert np.all(rate <= 1e-12 * scale), float(rate.max())
        assert np.all(np.diff(V) <= 1e-9 * V[0]), float(np.diff(V).max())
        assert np.all(V >= -1e-9 * V[0])
    return {"rel": rel, "V0": float(V[0]), "V_end": float(V[-1]), "max_rate": float(rate.max())}


# ------------------------------------------------------------- robots


def perturbed(rng: np.random.Generator, x_eq: np.ndarray, pos: float = 0.2, vel: float = 2.0) -> np.ndarray:
    n = x_eq.size // 4
    d = np.concatenate(
        [rng.uniform(-pos, pos, n), rng.uniform(-vel, vel, n), rng.uniform(-pos, pos, n), rng.uniform(-vel, vel, n)]
    )
    return x_eq + d


def pendulum_robot() -> FlexibleJointRobot:
    tb = load_model("testbed-45")
    g = tb.groups[0]
    group = make_group(list(g.joints), tb.joints, g.stiffness, g.damping, "differential")
    return FlexibleJointRobot("pendulum", tb.joints, (group,), tb.motors, TwoLinkArmWithJacobian())


# ---------------------------------------------------------------- V > 0
def lower_bound(L: LyapunovFunction, x: np.ndarray, alpha: float) -> float:
    """eq. 49: ``V`` with the gravity terms replaced by ``-alpha/2 |q~|^2``, written here from eq. 41."""
    e = L.loop
    n = L.n
    th, dth, q, dq = x[:n], x[n : 2 * n], x[2 * n : 3 * n], x[3 * n :]
    th_t, q_t = L.theta_d - th, L.q_d - q
    W = e.K @ np.linalg.inv(e.K + e.K_T)
    s = th_t - q_t
    M = L.robot.mass_matrix(q)
    return float(
        0.5 * dth @ W @ e.B @ dth
        + 0.5 * dq @ M @ dq
        + 0.5 * s @ e.K @ s
        + 0.5 * th_t @ W @ e.K_P @ th_t
        - 0.5 * alpha * q_t @ q_t
    )


def check_positive_definite(
    robot: FlexibleJointRobot, gains: object, q_d: np.ndarray, rng: np.random.Generator
) -> None:
    cert = certify(robot, gains, q_d=q_d)  # type: ignore[arg-type]
    assert cert.certified
    L = LyapunovFunction(robot, gains, q_d)  # type: ignore[arg-type]
    x_eq = L.equilibrium()
    n = robot.n
    np.testing.assert_allclose(x_eq[n : 2 * n], 0.0)
    np.testing.assert_allclose(x_eq[3 * n :], 0.0)
    np.testing.assert_allclose(x_eq[2 * n : 3 * n], q_d)
    assert L.value(x_eq) == pytest.approx(0.0, abs=1e-12)
    assert L.rate(x_eq) == pytest.approx(0.0, abs=1e-12)
    for scale in (1e-4, 1e-2, 1.0, 10.0):  # nearby and far: the proof is global
        for _ in range(10):
            x = perturbed(rng, x_eq, scale, 10 * scale)
            lb = lower_bound(L, x, cert.alpha.alpha)
            V = L.value(x)
            assert lb > 0.0
            assert V >= lb - 1e-12 * abs(lb)
            assert V > 0.0


def test_V_is_positive_definite_for_the_default_testbed_design(
    testbed: FlexibleJointRobot, testbed_mimo: Gains
) -> None:
    rng = np.random.default_rng(41)
    gains = testbed_mimo
    for q_d in (np.zeros(2), np.array([0.4, -0.3]), np.array([2.5, 1.0])):
        check_positive_definite(testbed, gains, q_d, rng)


@SETTINGS
@given(seed=seeds)
def test_V_is_positive_definite_on_random_certified_robots(seed: int) -> None:
    rng = np.random.default_rng(seed)
    robot = random_robot(rng)
    gains = design_mimo(robot)
    q_d = rng.uniform(-1.0, 1.0, robot.n)
    assume(certify(robot, gains, q_d=q_d).certified)
    check_positive_definite(robot, gains, q_d, rng)


# ------------------------------------------------------------- eq. 58
def test_equilibrium_is_the_rest_point_of_the_closed_loop(testbed: FlexibleJointRobot, testbed_mimo: Gains) -> None:
    for q_d in (np.zeros(2), np.array([0.4, -0.3])):
        L = LyapunovFunction(testbed, testbed_mimo, q_d)
        dx = closed_loop(testbed, testbed_mimo, q_d)(0.0, L.equilibrium())
        assert np.max(np.abs(dx)) < 1e-9


@SETTINGS
@given(seed=seeds)
def test_rate_is_the_quadratic_form_of_eq58(seed: int) -> None:
    """``rate`` depends on the velocities only, as eq. 58 written here from the paper's matrices."""
    rng = np.random.default_rng(seed)
    robot = random_robot(rng)
    gains = design_mimo(robot)
    L = LyapunovFunction(robot, gains, rng.uniform(-1, 1, robot.n))
    K, D = robot.K, robot.D
    W = K @ np.linalg.inv(K + gains.K_T)
    n = robot.n
    for _ in range(10):
        x = perturbed(rng, L.equilibrium(), 1.0, 5.0)
        dth, dq = x[n : 2 * n], x[3 * n :]
        eq58 = -dth @ W @ (gains.K_D + gains.K_S + D) @ dth + dth @ (W @ (gains.K_S + D) + D) @ dq - dq @ D @ dq
        assert L.rate(x) == pytest.approx(eq58, rel=1e-9, abs=1e-9 * np.abs(eq58))


def test_rate_along_testbed_trajectories(testbed: FlexibleJointRobot, testbed_mimo: Gains) -> None:
    rng = np.random.default_rng(58)
    gains = testbed_mimo
    for q_d in (np.zeros(2), np.array([0.8, -0.5])):
        x0 = perturbed(rng, LyapunovFunction(testbed, gains, q_d).equilibrium())
        out = check_trajectory(testbed, gains, q_d, x0, 0.3, certified=True)
        assert out["V_end"] < 1e-3 * out["V0"]  # and it converges


@SETTINGS
@given(seed=seeds)
def test_rate_along_random_certified_robot_trajectories(seed: int) -> None:
    rng = np.random.default_rng(seed)
    robot = random_robot(rng)
    gains = design_mimo(robot)
    q_d = rng.uniform(-1.0, 1.0, robot.n)
    assume(certify(robot, gains, q_d=q_d).certified)
    x0 = perturbed(rng, LyapunovFunction(robot, gains, q_d).equilibrium())
    check_trajectory(robot, gains, q_d, x0, 0.05, certified=True, samples=100)


def test_rate_with_configuration_dependent_inertia() -> None:
    """Two-link pendulum: ``M(q)``, Coriolis terms; eq. 55 needs ``1/2 dq^T dM/dt dq`` (E.2)."""
    robot = pendulum_robot()
    q_d = np.array([0.6, -0.4])
    gains = design_mimo(robot, q=q_d)
    cert = certify(robot, gains, q_d=q_d)
    assert cert.certified, [c.name for c in cert.failed()]
    assert cert.alpha.method == "sampled+refined"
    rng = np.random.default_rng(55)
    x0 = perturbed(rng, LyapunovFunction(robot, gains, q_d).equilibrium(), 0.5, 3.0)
    check_trajectory(robot, gains, q_d, x0, 0.3, certified=True)


def test_rate_is_exact_beyond_the_certificate(testbed: FlexibleJointRobot, testbed_siso: Gains) -> None:
    """The rate formula needs only the symmetry of eq. 48, not the other conditions.

    A fast MIMO design fails the damping condition (60-64): the rate still matches the
    simulated derivative, and is positive along the direction where the condition fails.
    The SISO design is evaluated on its effective loop with its own theta_d (offset term).
    """
    rng = np.random.default_rng(60)
    fast = design_mimo(testbed, bandwidth_hz=40.0)
    cert = certify(testbed, fast)
    assert not cert.certified and cert.paper_proof_applies
    assert [c.equation for c in cert.failed()] and "60-64" in [c.equation for c in cert.failed()]
    q_d = np.array([0.3, -0.2])
    L = LyapunovFunction(testbed, fast, q_d)
    x0 = perturbed(rng, L.equilibrium())
    check_trajectory(testbed, fast, q_d, x0, 0.2, certified=False)
    # the failing damping condition: a velocity direction with dV/dt > 0
    X = L.loop.W @ (L.loop.K_D + L.loop.K_S + L.loop.D)
    Y = L.loop.W @ (L.loop.K_S + L.loop.D) + L.loop.D
    H = np.block([[0.5 * (X + X.T), -0.5 * Y], [-0.5 * Y.T, L.loop.D]])
    ev, vec = np.linalg.eigh(H)
    assert ev[0] < 0
    x = L.equilibrium()
    x[2:4], x[6:8] = vec[:2, 0], vec[2:, 0]
    assert L.rate(x) > 0

    siso = testbed_siso
    for q_d in (np.zeros(2), np.array([0.5, 0.2])):
        x0 = perturbed(rng, LyapunovFunction(testbed, siso, q_d).equilibrium())
        check_trajectory(testbed, siso, q_d, x0, 0.2, certified=False)
