"""Validation: the identified model simulated on the measured input, against the measurement (Figs. 3-4).

Fit per signal and channel, as in system identification tools::

    fit = 1 - ||y - y_sim|| / ||y - mean(y)||

(1 is perfect, 0 is no better than the mean; it can be negative). Signals: joint
torque ``tau``, motor position ``theta_m`` and velocity ``dtheta_m`` (differences of
the encoder), link position ``q``. The commanded current is the input and is shown,
not fitted. The simulation is open-loop over the whole record, so slow drift of the
positions (gravity and friction are not exactly known) shows as a lower position fit.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._checks import FloatArray
from ..model.robot import FlexibleJointRobot
from ..model.sensors import Sensors
from .data import Measurements
from .excitation import simulate_experiment

__all__ = ["Validation", "plot_validation", "validate"]


@dataclass(eq=False)
class Validation:
    """Measured and simulated signals and the fit of each."""

    measured: Measurements
    simulated: Measurements
    fits: dict[str, list[float]]

    def table(self) -> str:
        """``signal channel fit`` rows."""
        lines = [f"{'signal':<10} " + " ".join(f"{f'ch {k + 1}':>8}" for k in range(self.measured.n))]
        for name, vals in self.fits.items():
            lines.append(f"{name:<10} " + " ".join(f"{100 * v:>7.1f}%" for v in vals))
        return "\n".join(lines)


def _fit(y: FloatArray, y_sim: FloatArray) -> list[float]:
    out = []
    for k in range(y.shape[1]):
        den = float(np.linalg.norm(y[:, k] - y[:, k].mean()))
        out.append(1.0 - float(np.linalg.norm(y[:, k] - y_sim[:, k])) / den if den > 0 else float("nan"))
    return out


def _velocity(theta: FloatArray, t: FloatArray) -> FloatArray:
    return np.asarray(np.gradient(theta, t, axis=0))


def validate(robot: FlexibleJointRobot, data: Measurements, *, substeps: int = 4) -> Validation:
    """Simulate ``robot`` (identified) under the measured current; compare with ``data``."""
    sim = simulate_experiment(robot, data.t, data.current, sensors=Sensors.ideal(), link_encoder_resolution=0.0,
                              substeps=substeps)  # fmt: skip
    fits = {
        "tau": _fit(data.tau, sim.tau),
        "theta_m": _fit(data.theta_m, sim.theta_m),
        "dtheta_m": _fit(_velocity(data.theta_m, data.t), _velocity(sim.theta_m, sim.t)),
        "q": _fit(data.q, sim.q),
    }
    return Validation(data, sim, fits)


def plot_validation(v: Validation, out_dir: str | Path, span_s: float = 2.0) -> list[Path]:
    """Two figures in the style of the paper's Figs. 3-4: current and torque; position and velocity.

    They show the first ``span_s`` seconds [s], where a multisine can still be read.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    m, s = v.measured, v.simulated
    n = m.n
    sel = m.t <= m.t[0] + span_s
    paths = []
    panels = (
        ("current_torque.png", (("current [A]", m.current, None), ("tau [N m]", m.tau, s.tau))),
        (
            "position_velocity.png",
            (
                ("theta_m [rad]", m.theta_m, s.theta_m),
                ("dtheta_m [rad/s]", _velocity(m.theta_m, m.t), _velocity(s.theta_m, s.t)),
            ),
        ),
    )
    for fname, cols in panels:
        fig, axes = plt.subplots(n, 2, figsize=(11, 2.6 * n), sharex=True, squeeze=False)
        for c, (label, meas, simu) in enumerate(cols):
            for k in range(n):
                ax = axes[k, c]
                ax.plot(m.t[sel], meas[sel, k], lw=0.8, label="measured")
                if simu is not None:
                    ax.plot(s.t[sel], simu[sel, k], lw=0.8, ls="--", label="simulated (identified model)")
                ax.set_ylabel(f"{label} {k + 1}")
                ax.grid(True, alpha=0.3)
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        axes[0, -1].legend(loc="best")
        fig.tight_layout()
        p = out / fname
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths
