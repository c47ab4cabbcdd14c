"""
Impedance: a push, a wall and a collision
=========================================

Cartesian impedance on ``medical-7dof``: designed, certified, pushed, pressed into a wall, and a collision
detected. The arm holds its tool frame at a bent pose with 2000 N/m and 100 N m/rad (damping ratio 0.7), the joints'
elasticity compensated, under gravity with friction, the friction observer and noisy sensors:

1. the certificate and the stiffness it can certify at 3 kHz;
2. a 10 N push along x for 0.7 s, then released: the tool yields ``F / k`` = 5 mm and comes back; the storage
   function's terms against time;
3. the set point moved 1 cm into a 1e5 N/m wall at 0.1 m/s: the contact force settles to ``k`` times that;
4. the joint-impedance arm pushed at every joint: the collision observer's estimate and its detection.

Prints the numbers; with a path, draws the four panels (docs/figures/impedance.png).

Run: ``python examples/impedance.py [output.png]``
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

import flexjoint as fj
from flexjoint.runtime.collision import CollisionDetection
from flexjoint.simulation.environment import Wall, constant_wrench
from flexjoint.simulation.interaction import hold_scenario

POSE = [0.3, 0.6, -0.2, -1.2, 0.4, 0.8, 0.1]  # a bent pose of medical-7dof [rad]
STIFFNESS = [2000.0, 2000.0, 2000.0, 100.0, 100.0, 100.0]  # N/m, N m/rad


def run() -> dict[str, Any]:
    robot = fj.load_model("medical-7dof")
    frame = robot.rigid_body.frames()[-1]
    imp = fj.design_cartesian_impedance(robot, frame, STIFFNESS, 0.7, q_d=POSE)
    cert = fj.certify_impedance(robot, imp)
    span = fj.certifiable_range(robot, imp, alpha=cert.alpha)
    push = hold_scenario(robot, imp, t_start=0.3, duration=1.6)
    push = dataclasses.replace(push, environment=(constant_wrench(frame, [10.0, 0, 0, 0, 0, 0], 0.3, 1.0),))
    pushed = fj.simulate(robot, imp, push)
    wall = Wall(frame, imp.p_d - [0.0, 0.0, 0.02], [0.0, 0.0, 1.0], stiffness=1e5)

    def motion(t: np.ndarray) -> np.ndarray:
        return np.outer(np.clip(t - 0.2, 0.0, 0.3) * 0.1, [0.0, 0.0, -1.0])

    contact = dataclasses.replace(hold_scenario(robot, imp, duration=1.3), environment=(wall,),
                                  set_point_motion=motion)  # fmt: skip
    pressed = fj.simulate(robot, imp, contact)
    joint = fj.design_joint_impedance(robot, 500.0, q_d=POSE)
    hit = hold_scenario(robot, joint, joint_torque=4.0, t_start=0.3, duration=0.5)
    detected = fj.simulate(robot, joint, hit, collision=CollisionDetection(threshold=2.0, reaction="compliant"))
    return {"robot": robot, "imp": imp, "cert": cert, "span": span, "pushed": pushed, "pressed": pressed,
            "wall": wall, "detected": detected}  # fmt: skip


def plot(r: dict[str, Any], path: str | Path) -> Path:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(11.0, 7.0))
    p, imp = r["pushed"], r["imp"]
    a = ax[0, 0]
    a.plot(p.t, p.interaction_wrench[:, 0], color="C0", label="push f_x [N]")
    a.set_xlabel("t [s]")
    a.set_ylabel("force [N]", color="C0")
    b = a.twinx()
    b.plot(p.t, 1e3 * (p.frame_position[:, 0] - imp.p_d[0]), color="C1", label="tool x - x_d [mm]")
    b.axhline(1e3 * 10.0 / STIFFNESS[0], color="C1", ls=":", lw=1.0, label="F / k = 5 mm")
    b.set_ylabel("displacement [mm]", color="C1")
    b.legend(loc="center right", fontsize=8)
    a.set_title("10 N push at the tool, 2000 N/m: force and displacement")
    a.grid(True, alpha=0.3)
    a = ax[0, 1]
    names = ("link kinetic", "motor kinetic", "joint elastic", "gravity", "controller")
    for k, name in enumerate(names):
        a.plot(p.t, 1e3 * p.energy[:, k], lw=1.0, label=name)
    a.plot(p.t, 1e3 * p.energy[:, 5], "k", lw=1.5, label="storage S")
    a.set_xlabel("t [s]")
    a.set_ylabel("energy [mJ]")
    a.set_title("the storage function's terms")
    a.legend(fontsize=8)
    a.grid(True, alpha=0.3)
    c, wall = r["pressed"], r["wall"]
    a = ax[1, 0]
    a.plot(c.t, c.interaction_wrench[:, 2], label="wall force f_z [N]")
    a.axhline(STIFFNESS[2] * 0.01, color="k", ls=":", lw=1.0, label="k x 1 cm = 20 N")
    b = a.twinx()
    b.plot(c.t, 1e3 * (c.frame_position[:, 2] - wall.point[2]), color="C1", label="tool z above the wall [mm]")
    b.set_ylabel("tool z - wall [mm]", color="C1")
    a.set_xlabel("t [s]")
    a.set_ylabel("force [N]")
    a.set_title("set point moved 1 cm into a 1e5 N/m wall at 0.1 m/s")
    a.legend(loc="center right", fontsize=8)
    a.grid(True, alpha=0.3)
    d = r["detected"]
    a = ax[1, 1]
    for j in range(d.n):
        a.plot(d.t, d.tau_ext_estimate[:, j], lw=1.0, label=d.joints[j])
    a.axvline(d.metadata["collision"]["t"], color="k", ls=":", lw=1.0, label="detected")
    a.set_xlabel("t [s]")
    a.set_ylabel("estimate [N m]")
    a.set_title("4 N m at each joint from 0.3 s: the observer's estimate")
    a.legend(fontsize=7, ncol=2)
    a.grid(True, alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def main(path: str | Path | None = None) -> dict[str, Any]:
    r = run()
    cert, span, p, c, d = r["cert"], r["span"], r["pushed"], r["pressed"], r["detected"]
    f, zeta = cert.least_damped()
    print(f"certificate: {cert.verdict} ({cert.region}); least-damped mode {f:.3g} Hz, damping ratio {zeta:.2f}")
    print(f"certifiable at 3 kHz: {span.stiffness_scale[1]:.3g} times the stiffness, damping ratio "
          f"{span.damping_ratio[0]:.2g} to {span.damping_ratio[1]:.2g}")  # fmt: skip
    k_on = int(0.95 * 3000)
    moved = p.frame_position[k_on, 0] - r["imp"].p_d[0]
    print(f"10 N push: the tool yields {1e3 * moved:.3f} mm ({moved * STIFFNESS[0] / 10.0:.3f} of F / k); "
          f"back to {1e3 * abs(p.frame_position[-1, 0] - r['imp'].p_d[0]):.3f} mm after the release")  # fmt: skip
    settled = float(np.mean(c.interaction_wrench[c.t > 1.1, 2]))
    print(f"wall: contact force {settled:.2f} N for k x 1 cm = {STIFFNESS[2] * 0.01:.0f} N; "
          f"warnings: {c.warnings or 'none'}")  # fmt: skip
    col = d.metadata["collision"]
    print(f"collision: detected {1e3 * (col['t'] - 0.3):.1f} ms after the push at {', '.join(col['joints'])}")
    if path is not None:
        print(f"figure written to {plot(r, path)}")
    return r


if __name__ == "__main__":
    import sys

    main(sys.argv[1] if len(sys.argv) > 1 else None)
