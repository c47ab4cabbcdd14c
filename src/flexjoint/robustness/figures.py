"""The figures of a robustness study: the decay-rate histogram, and the two most influential factors."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .study import RobustnessResult

__all__ = ["plot_robustness"]


def plot_robustness(result: RobustnessResult, directory: str | Path) -> list[Path]:
    """``decay_rate.png`` (histogram, unstable samples left of 0) and ``factors.png`` (the two factors
    with the largest rank correlation with the decay rate, coloured by the verdict); the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = Path(directory)
    decay = result.column("decay_rate")
    stable = result.column("locally_stable").astype(bool)
    certified = result.column("extended_certified").astype(bool)
    fig, ax = plt.subplots(figsize=(6.4, 3.8), constrained_layout=True)
    bins: Any = np.linspace(min(decay.min(), 0.0), decay.max(), 40) if np.ptp(decay) > 0 else 10
    ax.hist(decay[certified], bins=bins, color="tab:green", alpha=0.8, label="extended certified")
    ax.hist(decay[stable & ~certified], bins=bins, color="tab:orange", alpha=0.8, label="locally stable only")
    ax.hist(decay[~stable], bins=bins, color="tab:red", alpha=0.8, label="unstable")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("decay rate  min(-Re λ)  [1/s]")
    ax.set_ylabel("samples")
    ax.set_title(f"{result.settings.get('model')}: {len(decay)} samples, {stable.mean():.1%} locally stable")
    ax.legend()
    p1 = d / "decay_rate.png"
    fig.savefig(p1, dpi=120)
    plt.close(fig)
    ranked = [s["factor"] for s in result.sensitivity()]
    paths = [p1]
    if ranked:
        fx = ranked[0]
        fy = ranked[1] if len(ranked) > 1 else ranked[0]
        fig, ax = plt.subplots(figsize=(5.6, 4.4), constrained_layout=True)
        x, y = result.column(fx), result.column(fy)
        for mask, color, label in ((certified, "tab:green", "extended certified"),
                                   (stable & ~certified, "tab:orange", "locally stable only"),
                                   (~stable, "tab:red", "unstable")):  # fmt: skip
            ax.scatter(x[mask], y[mask], s=10, c=color, label=label)
        ax.set_xlabel(f"{fx} [factor]")
        ax.set_ylabel(f"{fy} [factor]")
        ax.set_title("the two factors that move the decay rate most")
        ax.legend(fontsize=8)
        p2 = d / "factors.png"
        fig.savefig(p2, dpi=120)
        plt.close(fig)
        paths.append(p2)
    return paths
