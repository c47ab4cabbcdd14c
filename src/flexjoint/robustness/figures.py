"""The figures of a robustness study: the decay-rate histogram; the decay rate against the most influential factor."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .study import RobustnessResult

__all__ = ["plot_robustness"]


def plot_robustness(result: RobustnessResult, directory: str | Path) -> list[Path]:
    """``decay_rate.png`` (histogram, unstable samples left of 0) and ``factors.png`` (the factor with the
    largest rank correlation with the decay rate against it, coloured by the second, or by the certificate's
    margin when there is one factor; unstable and uncertified samples ringed); the paths."""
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
    if ranked:  # the most influential factor against the decay rate, coloured by the second (or the margin)
        fx = ranked[0]
        fig, ax = plt.subplots(figsize=(6.0, 4.4), constrained_layout=True)
        x = result.column(fx)
        if len(ranked) > 1:
            colour, what = result.column(ranked[1]).astype(float), f"{ranked[1]} [factor]"
        else:
            colour, what = result.column("smallest_margin").astype(float), "smallest certificate margin [-]"
        shown = ax.scatter(x, decay, s=12, c=colour, cmap="viridis")
        fig.colorbar(shown, ax=ax, label=what)
        if (~stable).any():
            ax.scatter(x[~stable], decay[~stable], s=30, facecolors="none", edgecolors="tab:red", label="unstable")
        if (stable & ~certified).any():
            ax.scatter(x[stable & ~certified], decay[stable & ~certified], s=30, marker="s", facecolors="none",
                       edgecolors="tab:orange", label="locally stable, not extended certified")  # fmt: skip
        if (~stable).any():  # the stability boundary, where a sample crosses it
            ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xlabel(f"{fx} [factor]")
        ax.set_ylabel("decay rate  min(-Re λ)  [1/s]")
        ax.set_title("the factor that moves the decay rate most", fontsize=10)
        if (~stable).any() or (stable & ~certified).any():
            ax.legend(fontsize=8)
        p2 = d / "factors.png"
        fig.savefig(p2, dpi=120)
        plt.close(fig)
        paths.append(p2)
    return paths
