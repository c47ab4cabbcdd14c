"""Validation: the identified model simulated on the measured input, against the measurement (Figs. 3-4).

Fit per signal and channel, as in system identification tools::

    fit = 1 - ||y - y_sim|| / ||y - mean(y)||

(1 is perfect, 0 is no better than the mean; it can be negative). Signals: joint
torque ``tau``, motor position ``theta_m`` and velocity ``dtheta_m`` (differences of
the encoder), link position ``q``. The commanded current is the input and is shown,
not fitted. The simulation is open-loop over the whole record, so slow drift of the
positions (gravity and friction are not exactly known) shows as a lower position fit.
The identified model simulates its measurement chain too (offsets and delays).

The check: the *noise-corrected* fit (:func:`~flexjoint.identification.residuals.noise_corrected_fit`),
which is 1 when the model explains everything but the sensor noise, must reach
:data:`FIT_LIMITS` per signal (lower for the positions, where an open-loop run
drifts); a channel below it gets a warning naming it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .._checks import FloatArray
from ..errors import SimulationError
from ..model.robot import FlexibleJointRobot
from ..model.sensors import Sensors
from .data import Measurements
from .experiment import simulate_experiment
from .residuals import excitation_band, noise_corrected_fit

__all__ = ["FIT_LIMITS", "MAX_VALIDATION_SAMPLES", "Validation", "plot_validation", "validate"]

#: Why a closed-loop record without the controller's gains is not validated.
NEEDS_GAINS = ("a closed-loop record is validated in its loop: give the gains of the controller that held the robot "
               "(identify --gains)")  # fmt: skip

#: Steps per sample of the validation run when the identified model has delays: 0, the record's own rate with
#: each late column read band-limited (the simulation at four steps per sample, its columns read linearly
#: between them, held every signal of the run four times over: 2.6 GB of a 600 s record at 3 kHz).
VALIDATION_FINE_STEPS = 0

#: Most samples simulated: a longer record is validated on its first ones (some 130 s at 3 kHz; the simulation of
#: a 600 s record took 5 s, the fit 6 s).
MAX_VALIDATION_SAMPLES = 400_000

#: Seed of the sensor noise of a closed-loop validation's run with the model's sensors (its noise's share).
NOISE_SEED = 7

#: Least noise-corrected fit per signal before a warning.
FIT_LIMITS: dict[str, float] = {"tau": 0.9, "theta_m": 0.8, "dtheta_m": 0.9, "q": 0.8}

#: signal -> (column name of channel k, what it is)
_COLUMN = {"tau": ("tau_{k}", "the torque"), "theta_m": ("theta_m_{k}", "the motor position"),
           "dtheta_m": ("theta_m_{k}", "the motor velocity"), "q": ("q_{k}", "the link position")}  # fmt: skip


@dataclass(eq=False)
class Validation:
    """Measured and simulated signals, the fit of each and the noise-corrected fit, with warnings.

    ``simulated`` is None, every fit NaN and :attr:`undefined` the reason when the identified
    model diverged on the record; a channel whose fit is not a number (a measured signal that
    does not vary) is printed as ``undefined`` too (:meth:`table`), never as ``nan``.
    """

    measured: Measurements
    simulated: Measurements | None
    fits: dict[str, list[float]]
    #: signal -> per channel: the fit with the noise floor's share of the misfit taken out
    model_fits: dict[str, list[float]] = field(default_factory=dict)
    #: one per channel whose model fit is below :data:`FIT_LIMITS`, naming its column
    warnings: list[str] = field(default_factory=list)
    #: why the fits are undefined (the identified model diverged when simulated on the record); None when defined
    undefined: str | None = None
    #: what part of the record was simulated, when not all of it (a record of segments: the first)
    note: str | None = None

    def table(self) -> str:
        """``signal channel fit`` rows, then the noise-corrected fits with their limits; a fit that is
        not a number reads ``undefined``, with the reason below the table."""
        head = f"{'signal':<10} " + " ".join(f"{f'ch {k + 1}':>9}" for k in range(self.measured.n))
        lines = [head]
        for name, vals in self.fits.items():
            lines.append(f"{name:<10} " + " ".join(_percent(v) for v in vals))
        if self.model_fits:
            lines += ["without the noise (limit):"]
            for name, vals in self.model_fits.items():
                lines.append(f"{name:<10} " + " ".join(_percent(v) for v in vals)
                             + f"  ({100 * FIT_LIMITS[name]:.0f} %)")  # fmt: skip
        if self.note is not None:
            lines.append(f"note: {self.note}")
        if self.undefined is not None:
            lines.append(f"undefined: {self.undefined}")
        elif not all(np.isfinite(v) for vals in (*self.fits.values(), *self.model_fits.values()) for v in vals):
            lines.append("undefined: the measured signal does not vary on that channel (no fit relative to its mean)")
        return "\n".join(lines)


def _percent(v: float) -> str:
    """A fit as ``  99.5%``, or ``undefined`` when it is not a finite number (9 characters either way)."""
    return f"{100 * v:>8.1f}%" if np.isfinite(v) else f"{'undefined':>9}"


def _fit(y: FloatArray, y_sim: FloatArray) -> list[float]:
    out = []
    for k in range(y.shape[1]):
        den = float(np.linalg.norm(y[:, k] - y[:, k].mean()))
        out.append(1.0 - float(np.linalg.norm(y[:, k] - y_sim[:, k])) / den if den > 0 else float("nan"))
    return out


def _velocity(theta: FloatArray, t: FloatArray) -> FloatArray:
    return np.asarray(np.gradient(theta, t, axis=0))


def validate(robot: FlexibleJointRobot, data: Measurements, *, substeps: int = 4, gains: object | None = None
             ) -> Validation:  # fmt: skip
    """Simulate ``robot`` (identified, with its measurement chain) under the measured current, or in the loop of a
    closed-loop record; compare with ``data``; warn per channel below :data:`FIT_LIMITS`.

    A closed-loop record (:attr:`~flexjoint.identification.data.Measurements.closed_loop`) is validated in its
    loop: the identified model held by the controller of ``gains`` at the record's first link position, under
    the record's excitation (its current less the controller's share), with the model's sensors free of noise;
    an open-loop replay of its current would let the arm drift under gravity. The loop feeds the sensors'
    noise back into the motion, in the band, so the noise's share of each channel is that of a second run with
    the model's own sensors (its difference from the quiet run), not the floor above the band. Without
    ``gains`` its fits are undefined (said so, with no warning).

    Parameters
    ----------
    robot
        The identified model (:attr:`~flexjoint.identification.result.Identification.robot`), with
        its measurement chain (offsets and delays); simulated open-loop with ideal sensors.
    data
        The measurements to compare with: their current [A] is the input, their ``tau``,
        ``theta_m`` and ``q`` the signals fitted.
    substeps
        Runge-Kutta steps per sample of the simulation.
    gains
        For a closed-loop record: the gains (:class:`~flexjoint.design.gains.Gains`) of the controller that held
        the robot.

    Returns
    -------
    Validation
        The fits per signal and channel, the noise-corrected fits and the warnings; when the
        model diverges on the record, no simulated signals, NaN fits and one warning saying so.
    """
    if data.closed_loop and gains is None:
        nan = {name: [float("nan")] * data.n for name in _COLUMN}
        return Validation(data, None, nan, dict(nan), [], undefined=NEEDS_GAINS)
    segments = data.segments()
    note = None
    if len(segments) > 1:  # the state after a gap is not known: the first segment, from the record's start
        a, b = segments[0]
        note = (f"validated on the first of the record's {len(segments)} segments, t = {data.t[a] - data.t[0]:.4g}"
                f"-{data.t[b - 1] - data.t[0]:.4g} s (the state after a gap is not known)")  # fmt: skip
        data = data.part(a, b)
    if data.t.shape[0] > MAX_VALIDATION_SAMPLES:  # a long record: its first minutes say as much
        whole = data.t[-1] - data.t[0]
        data = data.part(0, MAX_VALIDATION_SAMPLES)
        note = ((note + "; of it, ") if note else "validated on ") + (
            f"the first {data.t[-1] - data.t[0]:.4g} s of {whole:.4g} s (MAX_VALIDATION_SAMPLES)")  # fmt: skip
    out = _validate(robot, data, substeps, gains)
    out.note = note
    return out


def _validate(robot: FlexibleJointRobot, data: Measurements, substeps: int, gains: object | None) -> Validation:
    """:func:`validate` on one segment."""
    # late columns read band-limited at the record's rate (VALIDATION_FINE_STEPS)
    noisy = None
    try:
        if data.closed_loop:
            quiet = replace(robot.sensors, encoder_resolution=0.0, torque_noise=0.0)
            sim = simulate_experiment(robot, data.t, data.excitation, gains=gains, q_start=data.q[0], sensors=quiet,
                                      link_encoder_resolution=0.0, substeps=substeps)  # fmt: skip
            # the loop feeds the sensors' noise back: the motion it drives lies in the band, coloured by the
            # loop, where the floor above the band does not see it; the same run with the model's sensors
            # says how much of each channel it is
            noisy = simulate_experiment(robot, data.t, data.excitation, gains=gains, q_start=data.q[0],
                                        substeps=substeps, seed=NOISE_SEED)  # fmt: skip
        else:
            sim = simulate_experiment(robot, data.t, data.current, sensors=Sensors.ideal(), link_encoder_resolution=0.0,
                                      substeps=substeps, fine_steps=VALIDATION_FINE_STEPS)  # fmt: skip
    except SimulationError as exc:
        return _undefined(data, exc.time)
    for name in ("theta_m", "tau", "q"):  # a run that ends in NaN without raising is a divergence too
        bad = ~np.all(np.isfinite(getattr(sim, name)), axis=1)
        if bad.any():
            return _undefined(data, float(sim.t[int(np.argmax(bad))]))
    pairs = {
        "tau": (data.tau, sim.tau),
        "theta_m": (data.theta_m, sim.theta_m),
        "dtheta_m": (_velocity(data.theta_m, data.t), _velocity(sim.theta_m, sim.t)),
        "q": (data.q, sim.q),
    }
    noise = None if noisy is None else {
        "tau": noisy.tau - sim.tau, "theta_m": noisy.theta_m - sim.theta_m, "q": noisy.q - sim.q,
        "dtheta_m": _velocity(noisy.theta_m, noisy.t) - _velocity(sim.theta_m, sim.t),
    }  # fmt: skip
    rate = data.rate_hz
    band = excitation_band(data.excitation, rate)
    fits, model_fits, warnings = {}, {}, []
    for name, (y, y_sim) in pairs.items():
        fits[name] = _fit(y, y_sim)
        model_fits[name] = [noise_corrected_fit(y[:, k], y_sim[:, k], rate, band,
                                                None if noise is None else noise[name][:, k])
                            for k in range(y.shape[1])]  # fmt: skip
        col, what = _COLUMN[name]
        for k, f in enumerate(model_fits[name]):
            if np.isfinite(f) and f < FIT_LIMITS[name]:
                warnings.append(
                    f"{col.format(k=k + 1)}: the identified model reproduces {100 * f:.0f} % of {what} in the "
                    f"excitation band (validation fit without the noise, limit {100 * FIT_LIMITS[name]:.0f} %): "
                    "the model misses something in this signal (a delay or an offset beyond the measurement model, "
                    "unmodelled dynamics such as backlash or a varying inertia, a drifting sensor)"
                )
    return Validation(data, sim, fits, model_fits, warnings)


def _undefined(data: Measurements, time: float | None) -> Validation:
    """The validation of a model that diverged at ``time`` [s] (None: unknown): NaN fits, the reason, a warning."""
    nan = {name: [float("nan")] * data.n for name in _COLUMN}
    when = "" if time is None else f" at t = {1e3 * time:.4g} ms"
    reason = f"the identified model diverged{when} when simulated on the measured current"
    warning = (f"the identified model diverges{when} when simulated on the measured current: it does not describe "
               "this test-bed (a fault the measurement model does not cover; see the other warnings)")  # fmt: skip
    return Validation(data, None, nan, dict(nan), [warning], undefined=reason)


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
    sim_tau = None if s is None else s.tau
    sim_theta = None if s is None else s.theta_m
    sim_vel = None if s is None else _velocity(s.theta_m, s.t)
    sel = m.t <= m.t[0] + span_s
    paths = []
    panels = (
        ("current_torque.png", (("current [A]", m.current, None), ("tau [N m]", m.tau, sim_tau))),
        (
            "position_velocity.png",
            (
                ("theta_m [rad]", m.theta_m, sim_theta),
                ("dtheta_m [rad/s]", _velocity(m.theta_m, m.t), sim_vel),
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
                    ax.plot(m.t[sel], simu[sel, k], lw=0.8, ls="--", label="simulated (identified model)")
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
