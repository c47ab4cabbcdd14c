"""The benchmark reference: the 7-DOF arm in MuJoCo, stepped with the same controller from a Python loop.

Issue "The 7-DOF medical robot": the real-time factor (RTF) of flexjoint's
whole-robot closed loop at 3 kHz with friction must be at least 20, twice that of a
MuJoCo model of the same arm stepped with the same controller from a Python loop.

The MuJoCo plant is :func:`flexjoint.model.to_mjcf` of medical-7dof (friction on:
viscous ``damping`` and Coulomb ``frictionloss`` on the motors; the load term
``mu |tau_m|`` of eq. 14 is added through ``qfrc_applied`` when the model has one,
medical-7dof has ``mu = 0``). Per control period the loop reads ``qpos`` and
``qvel``, forms the ideal joint torque ``tau = K (T theta_m - q)`` and its rate,
sets the reference, computes the motor command of
:class:`~flexjoint.runtime.StateFeedbackController` (MIMO gains), subtracts the
momentum observer's friction estimate (as flexjoint's ``compensation="observer"``,
20 Hz), clips at the torque limits, writes the torques to ``qfrc_applied`` at the
motor dofs (no actuators) and calls ``mj_step`` once (time step = control period).
Timed: the loop from the initial state to the end (the model compiled before).
Both MuJoCo integrators worth having are measured: RK4 (the reference, fourth
order as flexjoint's simulator, converged at 1/3000 s) and implicitfast (first
order, faster).

flexjoint's figure is bench_7dof's: ``fj.simulate(robot, gains, sc,
compensation="observer")`` with its default sensors (noise, quantisation, filtered
derivatives). The trajectory difference is taken against flexjoint with ideal
sensors, the measurements the MuJoCo loop has.

Run: python bench/bench_mujoco.py
"""

from __future__ import annotations

import time
from typing import Any

import mujoco
import numpy as np

import flexjoint as fj
from flexjoint.design.gains import Gains
from flexjoint.model import FlexibleJointRobot, to_mjcf
from flexjoint.simulation import Scenario, trajectory

Q_START = [0.0, 0.5, 0.0, 0.8, 0.0, 0.4, 0.0]
RATE_HZ = 3000.0
OBSERVER_HZ = 20.0  # flexjoint's default observer bandwidth


def _index(addresses: np.ndarray) -> slice | np.ndarray:
    """A slice when the addresses are consecutive (a view, cheaper than fancy indexing), else the array."""
    a = np.asarray(addresses)
    if a.size and np.array_equal(a, np.arange(a[0], a[0] + a.size)):
        return slice(int(a[0]), int(a[0]) + a.size)
    return a


def mujoco_closed_loop(
    robot: FlexibleJointRobot,
    gains: Gains,
    scenario: Scenario,
    model: Any,
    *,
    observer: bool = True,
) -> tuple[np.ndarray, float]:
    """Run the controller on the compiled MuJoCo ``model`` (time step = control period).

    Returns
    -------
    q : numpy.ndarray, shape (N, n)
        Link positions [rad] at the start of each control period, robot order.
    seconds : float
        Wall time of the loop [s].
    """
    n = robot.n
    dt = float(model.opt.timestep)
    N = int(np.floor(scenario.duration / dt + 1e-9)) + 1
    links = [model.joint(j).id for j in robot.joints]
    motors = [model.joint(f"motor_{j}").id for j in robot.joints]
    lq, mq = _index(model.jnt_qposadr[links]), _index(model.jnt_qposadr[motors])
    lv, mv = _index(model.jnt_dofadr[links]), _index(model.jnt_dofadr[motors])
    K, T, D = robot.K, robot.T, robot.D
    # tau = K (T theta_m - q) as one row block on qpos, dtau likewise on qvel
    C_pos = np.zeros((n, model.nq))
    C_pos[:, lq], C_pos[:, mq] = -K, K @ T
    C_vel = np.zeros((n, model.nv))
    C_vel[:, lv], C_vel[:, mv] = -K, K @ T
    # observer: the joint torque in motor coordinates, tau_jm = T^T (tau + D K^-1 dtau), on qpos and qvel
    O_pos, O_vel = T.T @ C_pos, T.T @ D @ np.linalg.inv(K) @ C_vel
    limit = robot.motors.torque_limit if robot.motors.torque_limit is not None else np.full(n, np.inf)
    mu = robot.friction.load
    load_friction = bool(np.any(mu))
    J_m = robot.motors.inertia
    L = 2.0 * np.pi * OBSERVER_HZ

    t0 = time.perf_counter()
    q_d = scenario.q_d(np.arange(N) * dt)
    ctrl = fj.StateFeedbackController(robot, gains)
    data = mujoco.MjData(model)
    q0 = np.asarray(scenario.q_start, dtype=float)
    theta0 = q0 + np.linalg.solve(K, robot.rigid_body.gravity(q0))  # at rest in the gravity equilibrium
    data.qpos[lq], data.qpos[mq] = q0, robot.transmission.T_inv @ theta0
    mujoco.mj_forward(model, data)
    qpos, qvel, qfrc = data.qpos, data.qvel, data.qfrc_applied
    out = np.zeros((N, n))
    tau, dtau, r, tau_jm = np.empty(n), np.empty(n), np.zeros(n), np.empty(n)
    integral = np.zeros(n)
    p0 = J_m * qvel[mv]
    for k in range(N):
        out[k] = qpos[lq]
        theta_m, dtheta_m = qpos[mq], qvel[mv]
        np.dot(C_pos, qpos, out=tau)
        np.dot(C_vel, qvel, out=dtau)
        ctrl.set_reference(q_d[k])
        u = ctrl.motor_command(theta_m, dtheta_m, tau, dtau)
        if observer:  # r = L (J_m dtheta_m - p0 - int (u_m - tau_jm + r) dt) -> -tau_fric
            np.multiply(J_m, dtheta_m, out=r)
            r -= p0
            r -= integral
            r *= L
            u -= r
        np.clip(u, -limit, limit, out=u)
        if observer:
            np.dot(O_pos, qpos, out=tau_jm)
            tau_jm += O_vel @ qvel
            integral += (u - tau_jm + r) * dt
        if load_friction:  # the plant's load-dependent friction, not in MJCF: -mu |T^T tau| sign(dtheta_m)
            u = u - mu * np.abs(T.T @ tau) * np.sign(dtheta_m)
        qfrc[mv] = u
        mujoco.mj_step(model, data)
    return out, time.perf_counter() - t0


def main(duration: float = 2.0, quiet: bool = False) -> dict[str, float]:
    """Measure and print; return the figures (RTF: simulated time / wall time, best of 2 runs)."""
    say = (lambda *a: None) if quiet else print
    robot = fj.load_model("medical-7dof")
    gains = fj.design_mimo(robot)
    sc = trajectory(robot, amplitude=0.3, duration=duration, q_start=Q_START)

    figures: dict[str, float] = {}
    q_mj: dict[str, np.ndarray] = {}
    for integrator in ("RK4", "implicitfast"):
        model = mujoco.MjModel.from_xml_string(to_mjcf(robot, timestep=1.0 / RATE_HZ, integrator=integrator))
        best = np.inf
        for _ in range(2):
            q_mj[integrator], seconds = mujoco_closed_loop(robot, gains, sc, model)
            best = min(best, seconds)
        figures[integrator] = duration / best

    fj.simulate(robot, gains, trajectory(robot, duration=0.01))  # compile / load the kernel
    best = np.inf
    for _ in range(2):
        t0 = time.perf_counter()
        timed = fj.simulate(robot, gains, sc, compensation="observer")
        best = min(best, time.perf_counter() - t0)
    fj_rtf = duration / best
    ideal = fj.simulate(robot, gains, sc, compensation="observer", sensors=fj.Sensors.ideal())
    q_fj = ideal.signals["q"]
    e = q_mj["RK4"] - q_fj
    e_fast = q_mj["implicitfast"] - q_fj
    noise = timed.signals["q"] - q_fj

    out = {
        "mujoco_rtf": figures["RK4"],
        "mujoco_implicitfast_rtf": figures["implicitfast"],
        "flexjoint_rtf": fj_rtf,
        "ratio": fj_rtf / figures["RK4"],
        "ratio_implicitfast": fj_rtf / figures["implicitfast"],
        "max_q_difference_rad": float(np.max(np.abs(e))),
        "rms_q_difference_rad": float(np.sqrt(np.mean(e**2))),
        "max_q_difference_implicitfast_rad": float(np.max(np.abs(e_fast))),
        "max_q_difference_sensor_noise_rad": float(np.max(np.abs(noise))),
    }
    say(f"MuJoCo reference (MuJoCo {mujoco.__version__}, medical-7dof, {duration:g} s move, 3 kHz, friction on)")
    say(f"  MuJoCo RK4 + controller + observer, Python loop:          RTF {out['mujoco_rtf']:6.1f}")
    say(f"  MuJoCo implicitfast + controller + observer, Python loop: RTF {out['mujoco_implicitfast_rtf']:6.1f}")
    say(f"  flexjoint fj.simulate, observer, sensors with noise:      RTF {fj_rtf:6.1f}")
    say(
        f"  ratio flexjoint / MuJoCo:  {out['ratio']:5.2f} (RK4)   {out['ratio_implicitfast']:5.2f} (implicitfast)"
        "   target >= 2"
    )
    say(
        f"  link trajectories, MuJoCo RK4 vs flexjoint (ideal sensors): max {out['max_q_difference_rad']:.2e} rad, "
        f"RMS {out['rms_q_difference_rad']:.2e} rad"
    )
    say(
        f"  (implicitfast vs flexjoint: max {out['max_q_difference_implicitfast_rad']:.2e} rad; flexjoint's own "
        f"sensor noise moves q by up to {out['max_q_difference_sensor_noise_rad']:.2e} rad)"
    )
    return out


if __name__ == "__main__":
    main()
