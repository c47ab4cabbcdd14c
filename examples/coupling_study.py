"""
Where MIMO pays off: coupling strength against bandwidth
========================================================

For which robots does the MIMO controller pay off? SISO against MIMO over coupling strength and bandwidth.
The test-bed's coupling (the off-diagonal terms of ``K`` and ``M``, link coordinates)
is scaled by ``c`` from 0 (two independent joints behind the differential gear) through
the nominal (``c = 1``) to twice it, and the common specification's factor ``f`` on
the group's slowest natural frequency is swept. At each point both controllers are
designed to the same specification (``compare``'s group specification: every
mode/joint at ``f`` times the slowest mode, damping 1, the same ``lambda_J``) and
fitted to the same command budget (5 % of the torque limit in predicted sensor noise per
motor: where a design breaks it, the damping, then the bandwidth, of the modes driving
the noisy motor are lowered), simulated on the paper's trajectory with friction,
observer and sensor noise, and the paper's three claims are checked on the metrics
(``flexjoint.reports.claims``). The map shows, per claim, how much lower MIMO's
metric is than SISO's, in percent (positive: MIMO better); a cell's letters say which
controller the budget changed there (S: SISO, M: MIMO).

The full study (5 x 5 points, three noise seeds each) takes about a minute and a half on two cores;
with the environment variable ``FLEXJOINT_EXAMPLE_QUICK=1`` it runs its small configuration, a 2 x 2
grid (coupling 0 and 1, factor 1 and 1.5) with one seed, in about 8 s. The documentation site runs the
small configuration (below); the full map is the figure of the simulation guide (docs/simulation.md).

Run: ``python examples/coupling_study.py [output.png]``
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

import flexjoint as fj
from flexjoint.model import ConstantInertia, FlexibleJointRobot, make_group

COUPLINGS = (0.0, 0.5, 1.0, 1.5, 2.0)
FACTORS = (0.75, 1.0, 1.5, 2.0, 3.0)


def scaled(robot: FlexibleJointRobot, c: float) -> FlexibleJointRobot:
    """The one-group test-bed with the off-diagonal terms of ``K`` and ``M`` times ``c``."""
    (g,) = robot.groups
    off = np.ones((2, 2)) - np.eye(2)
    K = g.stiffness * (np.eye(2) + c * off)
    held = robot.rigid_body.constant_dynamics()
    assert held is not None, "the study scales a constant mass matrix"
    M, a = held
    group = make_group(list(g.joints), robot.joints, K, g.damping, "differential")
    rb = ConstantInertia(M * (np.eye(2) + c * off), a)
    return FlexibleJointRobot(f"{robot.name} coupling x{c:g}", robot.joints, (group,), robot.motors, rb)


def study(
    couplings: tuple[float, ...] = COUPLINGS, factors: tuple[float, ...] = FACTORS, seeds: tuple[int, ...] = (0, 1, 2)
) -> dict[str, Any]:
    """Claim margins ``(SISO - MIMO) / SISO`` [-] on the grid, shape ``(len(couplings), len(factors))`` per claim,
    the mean over the noise seeds (the torque ripple is a noise figure: one seed is not enough)."""
    base = fj.load_model("testbed-45")
    names = [c for c, *_ in fj.reports.claims.CLAIMS]
    rel = {name: np.full((len(couplings), len(factors)), np.nan) for name in names}
    noise = np.full((len(couplings), len(factors), 2), np.nan)  # each controller's largest noise / limit
    changed = np.full((len(couplings), len(factors)), "", dtype=object)  # which designs the budget changed
    for i, c in enumerate(couplings):
        robot = scaled(base, c)
        for j, f in enumerate(factors):
            runs = []
            for seed in seeds:
                try:
                    runs.append(fj.compare(robot, spec="group", factor=f, certified=False, seed=seed))
                except fj.FlexJointError:
                    break  # a design or a run that cannot be made at this point stays blank
            if len(runs) < len(seeds):
                continue
            for name in names:
                values = [cl.relative for cmp in runs for cl in cmp.claims if cl.claim == name]
                if values and None not in values:
                    rel[name][i, j] = float(np.mean(values))
            fitted = runs[0].settings["budget_changes"]
            changed[i, j] = "".join(label[0] for label in ("SISO", "MIMO") if fitted.get(label))
            lim = np.array(robot.motors.torque_limit)
            for k, label in enumerate(("SISO", "MIMO")):
                noise[i, j, k] = max(m["noise_command_Nm"] / lim[n] for n, m in enumerate(runs[0].motors[label]))
    return {
        "couplings": couplings, "factors": factors, "seeds": seeds, "relative": rel, "noise": noise, "changed": changed,
    }  # fmt: skip


def plot(result: dict[str, Any], path: str | Path) -> Path:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    rel = result["relative"]
    fig, axes = plt.subplots(1, len(rel), figsize=(5.0 * len(rel), 4.2), squeeze=False)
    for ax, (claim, R) in zip(axes[0], rel.items(), strict=True):
        pct = 100.0 * R
        im = ax.imshow(np.clip(pct, -50, 50), origin="lower", cmap="RdBu", vmin=-50, vmax=50, aspect="auto")
        for i in range(pct.shape[0]):
            for j in range(pct.shape[1]):
                if np.isfinite(pct[i, j]):
                    mark = result["changed"][i, j]
                    label = f"{pct[i, j]:+.0f}" + (f"\n{mark}" if mark else "")
                    ax.text(j, i, label, ha="center", va="center", fontsize=8)
        ax.set_xticks(range(len(result["factors"])), [f"{f:g}" for f in result["factors"]])
        ax.set_yticks(range(len(result["couplings"])), [f"{c:g}" for c in result["couplings"]])
        ax.set_xlabel("bandwidth: factor on the slowest natural frequency")
        ax.set_ylabel("coupling: off-diagonal K, M x")
        ax.set_title(
            f"{claim}\nMIMO lower than SISO by [%] (colour clipped at 50)\nS, M: SISO, MIMO fitted to the budget",
            fontsize=9,
        )
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(path: str | Path | None = None, quick: bool = False) -> dict[str, Any]:
    """Run the study (``quick``: a 2 x 2 grid), print the map as text, write the figure when ``path`` is given."""
    result = study((0.0, 1.0), (1.0, 1.5), (0,)) if quick else study()
    for claim, R in result["relative"].items():
        print(
            f"{claim}: MIMO lower than SISO by [%], mean of {len(result['seeds'])} seed(s) "
            "(rows: coupling x, columns: bandwidth factor)"
        )
        print("        " + " ".join(f"{f:>7g}" for f in result["factors"]))
        for c, row in zip(result["couplings"], R, strict=True):
            print(f"  {c:>5g} " + " ".join("      -" if not np.isfinite(v) else f"{100 * v:>+7.1f}" for v in row))
    print("designs the command budget changed (S: SISO, M: MIMO; rows: coupling x, columns: bandwidth factor)")
    for c, row in zip(result["couplings"], result["changed"], strict=True):
        print(f"  {c:>5g} " + " ".join(f"{m or '-':>7}" for m in row))
    if path is not None:
        print(f"map written to {plot(result, path)}")
    return result


if __name__ == "__main__":
    quick = os.environ.get("FLEXJOINT_EXAMPLE_QUICK") == "1"  # the small configuration (the documentation site's)
    main(sys.argv[1] if len(sys.argv) > 1 else "coupling_study.png", quick=quick)
