"""Figures in the style of the paper's Figs. 5-6: controllers overlaid, one row per joint.

Matplotlib with the non-interactive Agg backend, written to PNG files.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from ..simulation.result import SimulationResult

__all__ = ["plot_errors", "plot_torques"]


def _pyplot():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def plot_torques(results: Mapping[str, SimulationResult], path: str | Path) -> Path:
    """Joint torques [N m] and motor commands [N m] per joint, controllers overlaid (cf. Fig. 5)."""
    plt = _pyplot()
    first = next(iter(results.values()))
    n = first.n
    fig, axes = plt.subplots(n, 2, figsize=(11, 2.6 * n), sharex=True, squeeze=False)
    for label, res in results.items():
        for j in range(n):
            axes[j, 0].plot(res.t, res.tau[:, j], label=label, lw=1.0)
            axes[j, 1].plot(res.t, res.u_m[:, j], label=label, lw=1.0)
    for j, name in enumerate(first.joints):
        axes[j, 0].set_ylabel(f"tau {name} [N m]")
        axes[j, 1].set_ylabel(f"u_m motor {j + 1} [N m]")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="best")
    axes[0, 0].set_title("joint torque (link coordinates)")
    axes[0, 1].set_title("motor torque command (motor coordinates)")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_errors(results: Mapping[str, SimulationResult], path: str | Path) -> Path:
    """Position errors ``q_d - q`` [rad] and link velocity ``dq`` [rad/s] per joint, overlaid (cf. Fig. 6)."""
    plt = _pyplot()
    first = next(iter(results.values()))
    n = first.n
    fig, axes = plt.subplots(n, 2, figsize=(11, 2.6 * n), sharex=True, squeeze=False)
    for label, res in results.items():
        dq_d = (res.q_d[1:] - res.q_d[:-1]) / (res.t[1] - res.t[0])
        for j in range(n):
            axes[j, 0].plot(res.t, res.q_d[:, j] - res.q[:, j], label=label, lw=1.0)
            axes[j, 1].plot(res.t[1:], dq_d[:, j] - res.dq[1:, j], label=label, lw=1.0)
    for j, name in enumerate(first.joints):
        axes[j, 0].set_ylabel(f"q_d - q {name} [rad]")
        axes[j, 1].set_ylabel(f"dq_d - dq {name} [rad/s]")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="best")
    axes[0, 0].set_title("position error")
    axes[0, 1].set_title("velocity error")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
