"""Benchmarks of the whole 7-DOF arm (medical-7dof, URDF through Pinocchio). Prints figures, asserts nothing.

Targets (issue "The 7-DOF medical robot"): controller step for 7 joints including
gravity compensation under 10 us from Python; real-time factor of the whole-robot
closed loop at 3 kHz with friction at least 20; alpha search over 100000
configurations under 2 s.

Run: python bench/bench_7dof.py
"""

from __future__ import annotations

import time

import numpy as np

import flexjoint as fj
from flexjoint.simulation import trajectory
from flexjoint.stability.lipschitz import gravity_lipschitz


def main(steps: int = 20000, duration: float = 2.0, samples: int = 100_000, quiet: bool = False) -> dict[str, float]:
    """Measure and print; return the figures."""
    say = (lambda *a: None) if quiet else print
    robot = fj.load_model("medical-7dof")
    gains = fj.design_mimo(robot)
    ctrl = fj.StateFeedbackController(robot, gains)
    z = np.zeros(7)
    q_d = np.full(7, 0.3)
    ctrl.set_reference(q_d)
    ctrl.motor_command(z, z, z, z)
    t0 = time.perf_counter()
    for k in range(steps):
        q_d[0] = 0.3 + 1e-6 * k  # a moving reference: gravity compensation every step
        ctrl.set_reference(q_d)
        ctrl.motor_command(z, z, z, z)
    step_us = (time.perf_counter() - t0) / steps * 1e6
    say("flexjoint 7-DOF benchmark (medical-7dof, Pinocchio)")
    say(f"  controller step, 7 joints, with gravity compensation: {step_us:6.2f} us   target < 10 us")

    sc = trajectory(robot, amplitude=0.3, duration=duration, q_start=[0.0, 0.5, 0.0, 0.8, 0.0, 0.4, 0.0])
    fj.simulate(robot, gains, trajectory(robot, duration=0.01))  # compile / load the kernel
    best = np.inf
    for _ in range(2):
        t0 = time.perf_counter()
        fj.simulate(robot, gains, sc, compensation="observer")
        best = min(best, time.perf_counter() - t0)
    rtf = duration / best
    say(f"  closed loop, 3 kHz, friction + observer, noise on:    RTF {rtf:6.1f}    target >= 20")

    t0 = time.perf_counter()
    lip = gravity_lipschitz(robot.rigid_body, samples=samples)
    alpha_s = time.perf_counter() - t0
    say(
        f"  alpha search, {samples} configurations + refinement:  {alpha_s:6.2f} s    target < 2 s "
        f"(alpha = {lip.alpha:.4g})"
    )
    return {"controller_step_us": step_us, "rtf": rtf, "alpha_search_s": alpha_s, "alpha": lip.alpha}


if __name__ == "__main__":
    main()
