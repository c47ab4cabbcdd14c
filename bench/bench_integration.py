"""The arm's rigid body in the compiled loop: speed and accuracy of the integration modes, in one run.

Issue "The whole arm in the compiled loop": on ``medical-7dof``, the ``fast`` mode's real-time
factor with friction, observer and noise at least 3 times ``per-period``'s, its error no larger;
the ``exact`` mode within 1e-6 rad of a converged reference; and the ratio to MuJoCo stepped
from a Python loop with the same controller, all measured in the same run.

* Speed: ``fj.simulate(robot, gains, point_to_point(robot, amplitude, duration), integration=mode)`` (moves
  of 0.3 of each joint's half range, beyond the default's velocity bound, to make the integration work) with
  the default sensors (noise, quantisation, filtered derivatives), friction and the observer,
  best of 5 runs after a warm-up (the modes and MuJoCo interleaved), for ``per-period``
  (Pinocchio from Python each period), ``fast`` and ``exact``; MuJoCo:
  ``bench_mujoco.mujoco_closed_loop`` (RK4 at the control period, the same controller and
  observer, from a Python loop).
* Accuracy: without friction and with ideal sensors, each mode's largest link-position
  difference [rad] from MuJoCo's RK4 at half the control period (converged: a quarter period
  changes it by 5e-12 rad), the controller held over each period.

Run: python bench/bench_integration.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import mujoco
import numpy as np

import flexjoint as fj
from flexjoint.model import to_mjcf
from flexjoint.simulation import point_to_point

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_mujoco import RATE_HZ, mujoco_closed_loop

MODES = ("per-period", "fast", "exact")
#: How far the moves go, per joint, as a share of the joint's upper limit (its half range: the limits are symmetric)
AMPLITUDE = 0.3


def _reference(robot: fj.FlexibleJointRobot, gains: fj.Gains, sc: fj.Scenario, steps: int) -> np.ndarray:
    """MuJoCo RK4 at ``1 / (steps * rate)``, frictionless, ideal measurements, the controller held per period."""
    dt = 1.0 / RATE_HZ
    m = mujoco.MjModel.from_xml_string(to_mjcf(robot, timestep=dt / steps, integrator="RK4", friction=False))
    d = mujoco.MjData(m)
    links = [m.joint(j).id for j in robot.joints]
    motors = [m.joint(f"motor_{j}").id for j in robot.joints]
    lq, mq = m.jnt_qposadr[links], m.jnt_qposadr[motors]
    lv, mv = m.jnt_dofadr[links], m.jnt_dofadr[motors]
    N = int(np.floor(sc.duration / dt + 1e-9)) + 1
    q_d = sc.q_d(np.arange(N) * dt)
    ctrl = fj.StateFeedbackController(robot, gains)
    q0 = np.asarray(sc.q_start)
    d.qpos[lq] = q0
    d.qpos[mq] = robot.transmission.T_inv @ (q0 + np.linalg.solve(robot.K, robot.rigid_body.gravity(q0)))
    mujoco.mj_forward(m, d)
    K, T = robot.K, robot.T
    out = np.zeros((N, robot.n))
    for k in range(N):
        q, dq, th, dth = d.qpos[lq], d.qvel[lv], d.qpos[mq], d.qvel[mv]
        out[k] = q
        ctrl.set_reference(q_d[k])
        d.qfrc_applied[mv] = ctrl.motor_command(th, dth, K @ (T @ th - q), K @ (T @ dth - dq))
        for _ in range(steps):
            mujoco.mj_step(m, d)
    return out


def main(duration: float = 2.0, repeats: int = 5, quiet: bool = False) -> dict[str, float]:
    """Measure and print; return the figures (best of ``repeats``, the modes and MuJoCo interleaved so that
    a slow spell of the machine hits all of them)."""
    say = (lambda *a: None) if quiet else print
    robot = fj.load_model("medical-7dof")
    gains = fj.design_mimo(robot)
    # 0.3 of each joint's half range, faster than the default move (which keeps within half the URDF's velocity
    # limit): a demanding motion, where the frozen rigid body's error shows
    sc = point_to_point(robot, amplitude=AMPLITUDE * robot.rigid_body.joint_limits()[1], duration=duration)
    model = mujoco.MjModel.from_xml_string(to_mjcf(robot, timestep=1.0 / RATE_HZ, integrator="RK4"))
    for mode in MODES:
        fj.simulate(robot, gains, point_to_point(robot, duration=0.01), integration=mode)  # compile / load
    best = dict.fromkeys((*MODES, "mujoco"), np.inf)
    for _ in range(repeats):
        for mode in MODES:
            t0 = time.perf_counter()
            fj.simulate(robot, gains, sc, integration=mode)
            best[mode] = min(best[mode], time.perf_counter() - t0)
        best["mujoco"] = min(best["mujoco"], mujoco_closed_loop(robot, gains, sc, model)[1])
    out: dict[str, float] = {f"{k}_rtf": duration / v for k, v in best.items()}
    ref = _reference(robot, gains, sc, steps=2)
    kw = {"friction": False, "sensors": fj.Sensors.ideal(), "torque_limits": False}
    for mode in MODES:
        q = fj.simulate(robot, gains, sc, integration=mode, **kw).q
        out[f"{mode}_error_rad"] = float(np.max(np.abs(q - ref)))
    out["fast_over_per_period"] = out["fast_rtf"] / out["per-period_rtf"]
    out["exact_over_per_period"] = out["exact_rtf"] / out["per-period_rtf"]
    out["fast_over_mujoco"] = out["fast_rtf"] / out["mujoco_rtf"]
    out["exact_over_mujoco"] = out["exact_rtf"] / out["mujoco_rtf"]
    say(f"medical-7dof, point_to_point (0.3 x half range) {duration:g} s at 3 kHz; RTF with friction, observer, "
        f"noise (best of {repeats})")
    say(f"{'mode':<12} {'RTF':>8} {'x per-period':>13} {'x MuJoCo':>9} {'error [rad]':>12}")
    for mode in MODES:
        say(f"{mode:<12} {out[f'{mode}_rtf']:>8.1f} {out[f'{mode}_rtf'] / out['per-period_rtf']:>13.2f} "
            f"{out[f'{mode}_rtf'] / out['mujoco_rtf']:>9.2f} {out[f'{mode}_error_rad']:>12.2e}")  # fmt: skip
    say(f"{'MuJoCo RK4':<12} {out['mujoco_rtf']:>8.1f}   (Python loop, same controller and observer)")
    say("error: largest |q - q_ref| without friction, ideal sensors; q_ref: MuJoCo RK4 at half the period")
    return out


if __name__ == "__main__":
    main()
