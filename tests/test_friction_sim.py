"""Motor friction (eq. 14) in the closed-loop simulation: stiction, compensation, observer.

The friction law itself (continuity, branches) is tested in ``test_friction.py``; here
its use in the simulated loop:

* without compensation a step leaves a steady-state position error (the motors stick
  short of the target); the momentum observer removes most of it; ``"exact"``
  compensation is the friction-free run;
* stiction: a motor at rest sticks, holds while its drive torque stays below the
  breakaway level ``f_c + mu |tau_m|`` and breaks away when it exceeds it; while stuck
  its velocity is exactly zero and the friction balances the drive; the stick/slip
  switch does not chatter;
* the load-dependent term of eq. 14 (``mu |tau_m|``, ``tau_m = T^T K Delta``): an open-loop
  run of the coupled test-bed with ``mu > 0``, both motors slipping throughout, against
  ``scipy.integrate.solve_ivp``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexjoint.design.gains import Gains
from flexjoint.model import ConstantInertia, FlexibleJointRobot, Friction, JointGroup, Motors
from flexjoint.simulation import Scenario, Sensors, SimulationResult, simulate, step
from flexjoint.simulation.simulate import simulate_open_loop

DURATION = 0.5


@pytest.fixture(scope="module")
def runs(testbed: FlexibleJointRobot, testbed_mimo: Gains) -> dict[str, SimulationResult]:
    """The same step (0.02 rad at 0.05 s), default sensors (noise on), seed 0."""
    sc = step(testbed, duration=DURATION)
    out = {c: simulate(testbed, testbed_mimo, sc, compensation=c, seed=0) for c in ("none", "observer", "exact")}
    out["off"] = simulate(testbed, testbed_mimo, sc, friction=False, seed=0)
    return out


@pytest.fixture(scope="module")
def ideal_run(testbed: FlexibleJointRobot, testbed_mimo: Gains) -> SimulationResult:
    """The step without compensation, ideal sensors: the stick/slip pattern of the plant alone."""
    return simulate(
        testbed, testbed_mimo, step(testbed, duration=DURATION), sensors=Sensors.ideal(), compensation="none"
    )


def final_error(res: SimulationResult) -> np.ndarray:
    return np.abs(res.q_d[-1] - res.q[-1])


def drive_torque(robot: FlexibleJointRobot, res: SimulationResult) -> np.ndarray:
    """Net torque on each rotor apart from friction, ``u_m - T^T (K Delta + D dDelta)`` [N m], per sample."""
    tau_j = res.tau + (res.dtheta - res.dq) @ robot.D.T
    return res.u_m - tau_j @ robot.T


def transitions(res: SimulationResult) -> np.ndarray:
    return np.sum(np.abs(np.diff(res.stuck, axis=0)), axis=0)


# ------------------------------------------------------------- compensation
def test_friction_leaves_a_steady_state_error_that_the_observer_removes(runs: dict[str, SimulationResult]) -> None:
    e_none, e_obs, e_off = final_error(runs["none"]), final_error(runs["observer"]), final_error(runs["off"])
    msg = f"final |q_d - q| [rad]: none {e_none}, observer {e_obs}, friction off {e_off}"
    assert e_none[0] > 5e-4, msg  # j4 stops 2.5 % of the step short, or more
    assert np.all(e_none > 10 * e_off), msg
    assert e_none[0] > 3.0 * e_obs[0], msg  # joint 4: a clear factor
    assert np.all(e_obs < e_none), msg


def test_observer_estimate_follows_the_friction(runs: dict[str, SimulationResult]) -> None:
    # dr/dt = L (-tau_fric - r) and the estimate is -r: a first-order low-pass of the true friction
    res = runs["observer"]
    L = 2 * np.pi * res.metadata["observer_bandwidth_hz"]
    dt = float(res.t[1] - res.t[0])
    lp = np.zeros_like(res.tau_fric_m)
    for k in range(1, len(res.t)):
        lp[k] = lp[k - 1] + L * dt * (res.tau_fric_m[k - 1] - lp[k - 1])
    rms_diff = np.sqrt(np.mean((res.friction_estimate_m - lp) ** 2, axis=0))
    rms_fric = np.sqrt(np.mean(res.tau_fric_m**2, axis=0))
    assert np.all(rms_fric > 1.0)
    assert np.all(rms_diff < 0.2 * rms_fric), f"estimate vs low-passed friction: rms {rms_diff} of {rms_fric} N m"
    assert np.all(runs["none"].friction_estimate_m == 0.0)


def test_exact_compensation_is_the_friction_free_run(runs: dict[str, SimulationResult]) -> None:
    exact, off = runs["exact"], runs["off"]
    assert exact.equals(off)
    assert np.all(exact.tau_fric_m == 0.0) and np.all(exact.stuck == 0.0)
    assert exact.metadata["compensation"] == "exact" and exact.metadata["friction"] is True
    assert np.all(final_error(exact) < 1e-4)


# ------------------------------------------------------------------- stiction
def test_motor_sticks_at_rest_and_breaks_away_at_the_step(ideal_run: SimulationResult) -> None:
    res = ideal_run
    before = (res.t > 0.001) & (res.t < 0.05)
    assert np.all(res.stuck[before] == 1.0), "at rest in equilibrium the motors stick"
    after = (res.t > 0.052) & (res.t < 0.1)
    assert np.all(res.stuck[after] == 0.0), "the step breaks them away"
    assert np.all(np.abs(res.dtheta_m[after]).max(axis=0) > 0.1)
    late = res.t > 0.25
    # near the target the drive hovers at the breakaway level: the motors creep and stick again
    assert np.all(res.stuck[late].any(axis=0)), "the motors stick again near the target"


@pytest.mark.parametrize("which", ["ideal", "noisy", "observer"])
def test_stuck_motor_is_held_exactly(
    testbed: FlexibleJointRobot,
    ideal_run: SimulationResult,
    runs: dict[str, SimulationResult],
    which: str,
) -> None:
    res = {"ideal": ideal_run, "noisy": runs["none"], "observer": runs["observer"]}[which]
    stuck = res.stuck == 1.0
    assert stuck.any(axis=0).all()
    assert np.all(res.dtheta_m[stuck] == 0.0), "a stuck motor has exactly zero velocity"
    drive = drive_torque(testbed, res)
    c = testbed.friction.breakaway(np.zeros(2))  # mu = 0 on the test-bed
    # stuck at the start and at the end of a period: the drive stayed below the breakaway level,
    # and the friction balanced it exactly
    held = stuck[:-1] & stuck[1:]
    assert np.all(np.abs(drive[:-1][held]) <= np.broadcast_to(c, held.shape)[held] + 1e-9)
    np.testing.assert_allclose(res.tau_fric_m[:-1][held], drive[:-1][held], atol=1e-9)
    # slipping: kinetic friction c sign(v) + f_v v
    slip = ~stuck & (res.dtheta_m != 0.0)
    v = res.dtheta_m
    kinetic = c * np.sign(v) + testbed.friction.viscous * v
    np.testing.assert_allclose(res.tau_fric_m[slip], kinetic[slip], atol=1e-12)


def test_no_chattering(testbed: FlexibleJointRobot, testbed_mimo: Gains, ideal_run: SimulationResult) -> None:
    # The drive of a motor near the target hovers at the breakaway level (equal static and kinetic
    # friction, a command that changes every sample), so it sticks and slips a few dozen times.
    # A chattering switch would toggle at the integration-step resolution: its count would grow
    # with the number of RK4 substeps. With the default sensors the command noise (about 2 N m
    # rms, from the differentiated torque-sensor noise) exceeds f_c = 1.95 N m and dithers the
    # motors every few samples: that is the controller's noise, not the friction model, so it is
    # not counted here.
    n2 = transitions(ideal_run)
    fine = simulate(
        testbed,
        testbed_mimo,
        step(testbed, duration=DURATION),
        sensors=Sensors.ideal(),
        substeps=8,
        compensation="none",
    )
    n8 = transitions(fine)
    samples = len(ideal_run.t)
    msg = f"stick/slip transitions per motor in {DURATION} s ({samples} samples): {n2} (2 substeps), {n8} (8 substeps)"
    print("\n" + msg)
    assert np.all(n2 < 100) and np.all(n8 < 100), msg
    assert np.all(n8 <= 1.5 * n2 + 4), msg
    assert np.all(n2 >= 2), msg  # it does stick and break away


def one_joint_robot() -> tuple[FlexibleJointRobot, Gains]:
    """One joint, ``J_m = lambda_J K`` and zero gains: the motor gets no command (``u_m = 0``)."""
    Jm, k, d, m = 0.01, 100.0, 0.05, 0.05
    group = JointGroup(("j1",), (0,), np.eye(1), np.array([[k]]), np.array([[d]]), "identity")
    friction = Friction.create(1.0, 0.1, 0.0, 1e-3)
    robot = FlexibleJointRobot("one", ("j1",), (group,), Motors.create([Jm], friction=friction), ConstantInertia([[m]]))
    Z = np.zeros((1, 1))
    return robot, Gains(robot.joints, Z, Z, Z, Z, Jm / k)


def test_breakaway_when_the_spring_torque_exceeds_coulomb_friction() -> None:
    # A link torque ramp 5 t [N m] winds the joint spring against the motor, which is held by
    # static friction f_c = 1 N m until the spring's torque on it exceeds f_c: then it slips on.
    robot, gains = one_joint_robot()
    sc = Scenario.custom(robot, lambda t: np.zeros((t.size, 1)), 0.4, tau_ext=lambda t: 5.0 * t[:, None])
    res = simulate(robot, gains, sc, sensors=Sensors.ideal(), gravity_compensation=False, compensation="none")
    stuck = res.stuck[:, 0]
    assert np.all(res.u_m == 0.0)
    assert transitions(res)[0] == 2, "stick at rest, break away once, then slip with the ramp"
    k = int(np.flatnonzero(stuck)[-1])  # last sample stuck: it breaks away within this period
    drive = drive_torque(robot, res)[:, 0]
    assert np.all(np.abs(drive[1:k]) <= 1.0)
    assert abs(drive[k]) > 1.0 or abs(drive[k + 1]) > 1.0
    assert 0.2 < res.t[k] < 0.21  # 5 t = f_c at 0.2 s, the link lags a little
    assert np.all(res.dtheta_m[1 : k + 1] == 0.0)
    assert np.all(res.dtheta_m[k + 1 :, 0] > 0.0)


# ------------------------------------------------------- load-dependent friction
LOAD_RATE = 1000.0  # [Hz]: the open-loop command is held over each 1 ms period
LOAD_SUBSTEPS = 16  # RK4 step 62.5 us
#: Friction with a large load term: on average mu |tau_m| is 1.4-2.6 times f_c in the runs below.
LOAD_FRICTION = {"coulomb": [0.5, 0.4], "viscous": [0.3, 0.4], "load": [0.2, 0.15]}


def load_friction_reference(
    robot: FlexibleJointRobot, u_m: np.ndarray, rate_hz: float, direction: np.ndarray, load: np.ndarray
) -> np.ndarray:
    """The plant (eq. 4-6) with slipping friction (eq. 14), integrated by solve_ivp per period.

    From rest at ``q = 0`` (the start of ``simulate_open_loop``), ``u_m[k]`` held over period ``k``;
    every motor slips in its ``direction`` (+-1) throughout, so the friction is smooth::

        J_m thdd_m = u_m - T^T (K Delta + D dDelta) - tau_fric_m,  M qdd = K Delta + D dDelta - a sin(q),
        tau_fric_m = (f_c + load |tau_m|) direction + f_v dtheta_m,  tau_m = T^T K Delta.

    At rest the direction is that of the drive (kinetic friction against it, as the
    kernel breaks a motor away). ``load`` replaces ``mu`` of the robot's friction. Returns
    the state ``[theta_m, dtheta_m, q, dq]`` at the start of each period, shape ``(N, 4n)``.
    """
    n = robot.n
    T, K, D = robot.T, robot.K, robot.D
    J_m, M, a = robot.motors.inertia, robot.rigid_body.M, robot.rigid_body.a
    f_c, f_v = robot.friction.coulomb, robot.friction.viscous

    def f(_t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        th_m, dth_m, q, dq = np.split(x, 4)
        delta = T @ th_m - q
        tau_j = K @ delta + D @ (T @ dth_m - dq)
        fric = (f_c + load * np.abs(T.T @ K @ delta)) * direction + f_v * dth_m
        return np.concatenate([dth_m, (u - T.T @ tau_j - fric) / J_m, dq, np.linalg.solve(M, tau_j - a * np.sin(q))])

    x = np.zeros(4 * n)  # at rest, q = 0: no gravity torque, no deflection
    X = np.empty((u_m.shape[0], 4 * n))
    for k in range(u_m.shape[0]):
        X[k] = x
        x = solve_ivp(f, (0.0, 1.0 / rate_hz), x, method="DOP853", rtol=1e-10, atol=1e-12, args=(u_m[k],)).y[:, -1]
    return X


def load_test_torques(case: str, t: np.ndarray) -> np.ndarray:
    """Ramped motor torques [N m], shape ``(N, 2)``, that keep both motors slipping (see the test)."""
    forward = np.column_stack(
        [3.0 + 60.0 * t + np.sin(2 * np.pi * 8 * t), 2.5 + 50.0 * t + 0.8 * np.cos(2 * np.pi * 5 * t)]
    )
    if case == "forward":
        return forward
    if case == "backward":
        return -forward
    # motor 2 backwards, weakly at first: the tau_m of motor 2 is positive from the start
    return np.column_stack(
        [8.0 + 40.0 * t + np.sin(2 * np.pi * 8 * t), -0.7 - 15.0 * t + 0.1 * np.sin(2 * np.pi * 5 * t)]
    )


@pytest.mark.parametrize(("case", "tau_m_sign"), [("forward", 1.0), ("backward", -1.0), ("opposite", 1.0)])
def test_load_dependent_friction_agrees_with_solve_ivp(
    testbed: FlexibleJointRobot, case: str, tau_m_sign: float
) -> None:
    """The load term ``mu |tau_m|`` of eq. 14 in the plant, against an independent integration.

    The test-bed with ``mu`` = 0.2, 0.15 (the load term is 60-70 % of the Coulomb level) under
    ramped open-loop motor torques for 0.3 s. ``"forward"``: both motors forward, joint 4 lifted
    against gravity (``v > 0``, ``tau_m > 0``); ``"backward"``: its mirror image (``v < 0``,
    ``tau_m < 0``: tells ``|tau_m|`` from ``tau_m``); ``"opposite"``: motor 2 turns backwards
    against a positive ``tau_m`` (tells ``mu |tau_m| sign(v)`` from ``mu |tau_m|`` or ``mu tau_m``).
    Both motors slip from the first step on (the drive exceeds breakaway at rest), never
    reach the stick band, and ``tau_m`` keeps its sign: the friction is smooth, and the
    reference needs no stiction logic.
    Checked: states and recorded friction agree with ``solve_ivp`` (DOP853, rtol 1e-10) to
    1e-10 rad, 2e-8 rad/s, 1e-8 N m (RK4, 16 substeps, measured at most 6e-12 rad, 4.3e-9 rad/s,
    2.3e-9 N m); the same reference with ``mu = 0`` misses by more than 1e6 times that.
    """
    robot = dataclasses.replace(
        testbed,
        motors=dataclasses.replace(
            testbed.motors, friction=Friction.create(**LOAD_FRICTION, stick_velocity=testbed.friction.stick_velocity)
        ),
    )
    fr = robot.friction
    t = np.arange(int(0.3 * LOAD_RATE) + 1) / LOAD_RATE
    u_m = load_test_torques(case, t)
    direction = np.sign(u_m[0])
    res = simulate_open_loop(
        robot, u_m, rate_hz=LOAD_RATE, sensors=Sensors.ideal(), substeps=LOAD_SUBSTEPS, friction=True,
        torque_limits=False, seed=0,
    )  # fmt: skip
    X = load_friction_reference(robot, u_m, LOAD_RATE, direction, fr.load)
    X0 = load_friction_reference(robot, u_m, LOAD_RATE, direction, np.zeros(2))

    # the premise: slipping in one direction all along (smooth friction), tau_m of one sign
    v = res.signals["dtheta_m"]
    assert np.all(v[0] == 0.0)
    assert np.all(direction * v[1:] > fr.stick_velocity), f"min |v| {np.abs(v[1:]).min(axis=0)} rad/s"
    assert np.all(res.signals["stuck"] == 0.0)
    tau_m = (res.signals["theta_m"] @ robot.T.T - res.signals["q"]) @ robot.K @ robot.T  # T^T K Delta per sample
    assert np.all(tau_m_sign * tau_m[1:] > 0.0), f"tau_m from {tau_m.min(axis=0)} to {tau_m.max(axis=0)} N m"
    load_part = fr.load * np.abs(tau_m).mean(axis=0)
    assert np.all(load_part > fr.coulomb), f"mean load term {load_part} N m, coulomb {fr.coulomb} N m"

    S = np.hstack([res.signals[k] for k in ("theta_m", "dtheta_m", "q", "dq")])
    n = robot.n
    pos, vel = np.r_[0:n, 2 * n : 3 * n], np.r_[n : 2 * n, 3 * n : 4 * n]

    def errors(R: np.ndarray, load: np.ndarray) -> tuple[float, float, float]:
        th_m, dth_m, q, _ = np.split(R, 4, axis=1)
        tau_m_ref = (th_m @ robot.T.T - q) @ robot.K @ robot.T
        fric = (fr.coulomb + load * np.abs(tau_m_ref)) * direction + fr.viscous * dth_m
        e = np.abs(S - R)
        # from sample 1: at rest (sample 0) the record has no sign for the friction and says 0,
        # while the dynamics apply kinetic friction against the drive
        e_fric = np.abs(res.signals["tau_fric_m"][1:] - fric[1:])
        return float(e[:, pos].max()), float(e[:, vel].max()), float(e_fric.max())

    tol = (1e-10, 2e-8, 1e-8)  # [rad], [rad/s], [N m]
    err, err0 = errors(X, fr.load), errors(X0, np.zeros(2))
    msg = (
        f"{case}: max error position, velocity, friction {err[0]:.3g} rad, {err[1]:.3g} rad/s, {err[2]:.3g} N m; "
        f"reference without the load term {err0[0]:.3g} rad, {err0[1]:.3g} rad/s, {err0[2]:.3g} N m; "
        f"mean load term {np.round(load_part, 2)} N m"
    )
    print("\n" + msg)
    assert all(e < t_ for e, t_ in zip(err, tol, strict=True)), msg
    assert all(e > 1e6 * t_ for e, t_ in zip(err0, tol, strict=True)), msg
