"""
Tracking with the feed-forward of the elastic joints
====================================================

Tracking with and without the feed-forward of the elastic joints, on both built-in robots. The default
design of each robot, the same noise seed, friction with the observer: the regulator on the built-in
motion (quintic moves) against tracking with the feed-forward on the same motion made smooth (degree-9
moves, ``smooth=True``), the model's friction fed forward along it. Prints the largest per-joint RMS
error of each and their ratio, the worst joint's peak error against its RMS, and draws the position
error of the worst joint.

Run: ``python examples/tracking.py [output.png]``
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

import flexjoint as fj
from flexjoint.design.budget import budget_design

CASES = (("testbed-45", "trajectory"), ("medical-7dof", "point_to_point"))


def run(name: str, scenario: str) -> dict[str, Any]:
    robot = fj.load_model(name)
    gains = budget_design(robot).gains
    regulator = fj.simulate(robot, gains, fj.make_scenario(scenario, robot), seed=0)
    tracking = fj.simulate(robot, gains, fj.make_scenario(scenario, robot, smooth=True), seed=0, feedforward=True)
    rms = {
        k: np.sqrt(np.mean((r.q_d - r.q) ** 2, axis=0)) for k, r in (("regulator", regulator), ("tracking", tracking))
    }
    return {"robot": robot, "regulator": regulator, "tracking": tracking, "rms": rms}


def plot(results: dict[str, dict[str, Any]], path: str | Path) -> Path:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(results), figsize=(6.0 * len(results), 6.6), squeeze=False)
    for col, (name, r) in enumerate(results.items()):
        ax = axes[0][col]
        j = int(np.argmax(r["rms"]["regulator"]))
        for label in ("regulator", "tracking"):
            res = r[label]
            text = "regulator (quintic moves)" if label == "regulator" else "feed-forward (smooth moves)"
            ax.plot(res.t, 1e3 * (res.q_d[:, j] - res.q[:, j]), lw=1.0,
                    label=f"{text}: {1e3 * r['rms'][label][j]:.3g} mrad RMS")  # fmt: skip
        ax.set_title(f"{name}: position error of {r['robot'].joints[j]}")
        ax.set_ylabel("q_d - q [mrad]")
        ax.legend(loc="best", fontsize=8)
        # the feed-forward's own error, on its scale: the joint it leaves worst
        ax = axes[1][col]
        res = r["tracking"]
        k = int(np.argmax(r["rms"]["tracking"]))
        e = 1e6 * (res.q_d[:, k] - res.q[:, k])
        rms = 1e6 * r["rms"]["tracking"][k]
        ax.plot(res.t, e, lw=0.8, color="tab:orange")
        for sign in (-1.0, 1.0):
            ax.axhline(sign * 3.0 * rms, color="0.5", lw=0.8, ls="--")
        ax.set_title(f"feed-forward with friction: {r['robot'].joints[k]}, {rms:.3g} urad RMS, peak "
                     f"{np.max(np.abs(e)) / rms:.2g} x RMS (dashed: 3 x RMS)", fontsize=9)  # fmt: skip
        ax.set_ylabel("q_d - q [urad]")
        for a in axes[:, col]:
            a.set_xlabel("t [s]")
            a.grid(True, alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(path: str | Path | None = None) -> dict[str, dict[str, Any]]:
    results = {name: run(name, scenario) for name, scenario in CASES}
    for name, r in results.items():
        a, b = float(np.max(r["rms"]["regulator"])), float(np.max(r["rms"]["tracking"]))
        peak = max(
            float(np.max(np.abs(r["tracking"].u_m[:, k]) / lim)) for k, lim in enumerate(r["robot"].motors.torque_limit)
        )
        e = r["tracking"].q_d - r["tracking"].q
        worst = int(np.argmax(r["rms"]["tracking"]))
        spike = float(np.max(np.abs(e[:, worst]))) / b
        print(f"{name}: largest RMS error {1e3 * a:.3g} mrad (regulator) -> {1e3 * b:.3g} mrad (feed-forward), "
              f"{a / b:.0f} times lower, its peak {spike:.2g} times its RMS; peak command {100 * peak:.0f} % of a "
              "limit")  # fmt: skip
    if path is not None:
        print(f"figure written to {plot(results, path)}")
    return results


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tracking.png")
