"""Excitation signals for the test-bed: commanded motor currents, and synthetic experiments.

:func:`multisine` is a random-phase multisine per motor: equal-amplitude sines on
the frequency grid ``k / duration`` inside the band, independent phases per motor
(seeded), scaled to a peak current. It excites every frequency of the band with the
same power, moves both motors of a coupled pair independently (so that every
entry of ``K_i`` is identifiable), and reverses the motor velocities often (for
Coulomb friction).

:func:`simulate_experiment` runs the robot open-loop under such a current on the
simulator and returns what the test-bed's sensors would record.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._checks import FloatArray
from ..errors import DataError, ValidationError
from ..model.measurement import MeasurementChain
from ..model.robot import FlexibleJointRobot
from ..model.sensors import Sensors
from ..simulation.simulate import simulate_open_loop
from .data import Measurements

__all__ = [
    "load_excitation",
    "multisine",
    "read_excitation",
    "save_excitation",
    "simulate_experiment",
    "write_excitation",
]

#: Link encoder quantum of the synthetic test-bed [rad].
LINK_ENCODER_RESOLUTION = 2.0 * np.pi / 2**20


#: The most sine samples an excitation sums (samples x frequencies x motors): about a minute of work
MAX_SINE_EVALUATIONS = 2e10


def multisine(
    robot: FlexibleJointRobot,
    *,
    band_hz: tuple[float, float] = (0.5, 40.0),
    peak_current: float | None = None,
    duration: float = 20.0,
    rate_hz: float = 2000.0,
    seed: int = 0,
) -> tuple[FloatArray, FloatArray]:
    """A random-phase multisine current per motor.

    Parameters
    ----------
    robot
        The robot to excite: its number of motors ``n``, and its motors' torque limits [N m] and
        torque constants [N m/A] for the default and the largest ``peak_current``.
    band_hz
        ``(f_low, f_high)`` [Hz]. The default reaches well into the joint dynamics, where
        the damping shows; a band ending at 20 Hz leaves ``D``'s small entries about 6 %
        uncertain on the test-bed.
    peak_current
        Peak current [A]; default: the current that gives 40 % of the motor's torque
        limit (or 10 N m without one) through its torque constant (1 N m/A when unknown).
    duration, rate_hz
        [s], [Hz].
    seed
        Seed of the random phases (a non-negative integer): the same seed gives the same current.

    Returns
    -------
    t : numpy.ndarray, shape (N,)
    current : numpy.ndarray, shape (N, n)
        [A], motor coordinates.
    """
    from .._checks import check_samples, check_seed

    if not (np.isfinite(rate_hz) and rate_hz > 0.0):
        raise ValidationError("rate_hz", "a positive sample rate [Hz]", repr(rate_hz))
    check_seed(seed)
    lo, hi = float(band_hz[0]), float(band_hz[1])
    if not (0.0 < lo < hi < rate_hz / 2.0):
        raise ValidationError("band_hz", f"0 < f_low < f_high < rate/2 = {rate_hz / 2:g} Hz", f"({lo:g}, {hi:g})")
    if not (np.isfinite(duration) and duration * lo >= 1.0):
        raise ValidationError("duration", f"at least one period of f_low (>= {1.0 / lo:.3g} s)", repr(duration))
    n = robot.n
    check_samples(duration, rate_hz, 8 * (3 * n + 2) + 8 * 64, "duration")  # the table, and the sines per chunk
    N = round(duration * rate_hz)
    t = np.arange(N) / rate_hz
    freqs = np.arange(int(np.ceil(lo * duration)), int(np.floor(hi * duration)) + 1) / duration
    if freqs.size == 0:  # the sum of no sines is 0, and 0 / max|0| filled the current with NaN
        raise ValidationError(
            "band_hz", f"a band holding a multiple of 1 / duration = {1.0 / duration:.3g} Hz", f"({lo:g}, {hi:g})"
        )
    if peak_current is not None and not (np.isfinite(peak_current) and peak_current > 0.0):
        raise ValidationError("peak_current", "a positive current [A]", repr(peak_current))
    rng = np.random.default_rng(seed)
    kt = robot.motors.torque_constant if robot.motors.torque_constant is not None else np.ones(n)
    lim = robot.motors.torque_limit if robot.motors.torque_limit is not None else np.full(n, 25.0)
    if peak_current is not None and robot.motors.torque_limit is not None:
        most = float(np.min(lim / kt))  # the current at the weakest motor's torque limit
        if peak_current > most:
            raise ValidationError("peak_current", f"a current the motors can take: at most {most:.3g} A (the "
                                  "torque limit through the torque constant)", repr(peak_current))  # fmt: skip
    peak = 0.4 * lim / kt if peak_current is None else np.full(n, float(peak_current))
    if float(N) * freqs.size * n > MAX_SINE_EVALUATIONS:
        raise ValidationError(
            "duration", f"an excitation of at most {MAX_SINE_EVALUATIONS:.0e} sine samples (samples x frequencies x "
            f"motors; {freqs.size} frequencies in the band)", f"{duration:g} s at {rate_hz:g} Hz",
        )  # fmt: skip
    current = np.zeros((N, n))
    for k in range(n):
        phases = rng.uniform(0.0, 2.0 * np.pi, freqs.size)
        sig = np.zeros(N)
        for a in range(0, freqs.size, 64):  # a few frequencies at a time: memory of N x 64, not N x all
            sig += np.sin(2.0 * np.pi * freqs[None, a : a + 64] * t[:, None] + phases[None, a : a + 64]).sum(axis=1)
        current[:, k] = peak[k] * (sig / np.max(np.abs(sig)))
    return t, current


def save_excitation(path: str | Path, t: FloatArray, current: FloatArray) -> Path:
    """Write ``t`` [s], shape ``(N,)``, and ``current`` [A], shape ``(N, n)``, as the CSV columns
    ``t, current_1..current_n`` (atomically); the path written."""
    from .._output import atomic_file, check_finite, check_output

    path = check_output(path, "path")
    n = current.shape[1]
    header = ",".join(["t", *(f"current_{k}" for k in range(1, n + 1))])
    check_finite("excitation", {"t": t, "current": current})
    with atomic_file(path) as tmp:
        np.savetxt(tmp, np.hstack([t[:, None], current]), delimiter=",", header=header, comments="", fmt="%.12g")
    return path


def load_excitation(path: str | Path, n: int) -> tuple[FloatArray, FloatArray]:
    """Read an excitation CSV for ``n`` motors (columns ``t, current_1..current_n``): ``t`` [s], shape
    ``(N,)``, and the current [A], shape ``(N, n)``."""
    from .._csv import read_columns

    need = ["t", *(f"current_{k}" for k in range(1, n + 1))]
    src, table, col = read_columns(path, need, "an excitation CSV file")
    p = Path(src)
    if table.shape[0] < 2:
        raise DataError(src, f"at least 2 rows of {table.shape[1]} values", f"shape {table.shape}")
    t = table[:, col["t"]]
    cur = table[:, [col[f"current_{k}"] for k in range(1, n + 1)]]
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(cur))):
        raise DataError(str(p), "finite values", "NaN or infinity")
    dt = np.diff(t)
    if np.any(dt <= 0) or np.max(np.abs(dt - np.median(dt))) > 0.01 * np.median(dt):
        raise DataError(f"{p}: t", "increasing, regularly sampled time", "irregular or non-increasing steps")
    return t, cur


def write_excitation(path: str | Path, t: FloatArray, current: FloatArray) -> Path:
    """The old name of :func:`save_excitation` (kept for existing code)."""
    return save_excitation(path, t, current)


def read_excitation(path: str | Path, n: int) -> tuple[FloatArray, FloatArray]:
    """The old name of :func:`load_excitation` (kept for existing code)."""
    return load_excitation(path, n)


#: Time steps per sample of the simulation behind a recording with delays: a late column is read
#: between them (linear interpolation: (2 pi f dt / 8)^2 / 8 relative, 3e-5 at 40 Hz and 2 kHz).
DELAY_FINE_STEPS = 8


def simulate_experiment(
    robot: FlexibleJointRobot,
    t: FloatArray,
    current: FloatArray,
    *,
    sensors: Sensors | None = None,
    link_encoder_resolution: float = LINK_ENCODER_RESOLUTION,
    substeps: int = 4,
    seed: int = 0,
    measurement: MeasurementChain | None = None,
    fine_steps: int = DELAY_FINE_STEPS,
) -> Measurements:
    """What the test-bed records under an open-loop commanded current (synthetic measurements).

    The robot starts at rest in its gravity equilibrium at ``q = 0``; the motor torque
    is ``torque_constant * current`` (held between samples); the recording has the
    encoder quantisation and torque-sensor noise of ``sensors`` and a link encoder
    of ``link_encoder_resolution`` [rad], and the torque-sensor offsets and signal
    delays of ``measurement`` (default: the robot's own,
    :attr:`~flexjoint.model.FlexibleJointRobot.measurement`; see
    :mod:`flexjoint.model.measurement`). A late column reads the state of its delay
    before the sample (the robot rests before ``t = 0``; an early column holds its last
    value past the end of the record); with delays the simulation
    runs ``fine_steps`` times finer (default :data:`DELAY_FINE_STEPS`) and the late
    columns are interpolated linearly between its steps.

    Parameters
    ----------
    robot
        The plant (the "true" test-bed), with its motors' torque constants [N m/A] (1 when
        unknown).
    t
        Sample times [s], shape ``(N,)``, regularly spaced; the sample rate is their median step's
        inverse.
    current
        Commanded motor currents [A], motor coordinates, shape ``(N, n)`` (from :func:`multisine`).
    sensors
        Encoder quantisation and torque-sensor noise of the recording; default the robot's own
        (``robot.sensors``).
    link_encoder_resolution
        Quantum of the link-side encoder [rad]; ``0`` records ``q`` unquantised.
    substeps
        Runge-Kutta steps per sample (with delays, shared out over the ``fine_steps`` finer steps).
    seed
        Seed of the torque-sensor noise.
    measurement
        Torque-sensor offsets [N m] and signal delays [s] of the recording
        (:class:`~flexjoint.model.measurement.MeasurementChain`); default the robot's own.
    fine_steps
        Simulation steps per sample when the recording has delays, a whole number from 1 to 64.

    Returns
    -------
    Measurements
        The recorded ``t``, ``current``, ``theta_m``, ``tau`` and ``q``, with the source
        ``"<simulated experiment>"``.
    """
    n = robot.n
    if current.shape != (t.shape[0], n):
        raise ValidationError("current", f"shape ({t.shape[0]}, {n})", str(current.shape))
    chain = robot.measurement if measurement is None else measurement
    if not isinstance(chain, MeasurementChain):
        raise ValidationError("measurement", "a flexjoint.model.MeasurementChain", type(chain).__name__)
    chain = MeasurementChain.create(n, chain.offsets, chain.delays_s)
    sens = (robot.sensors if sensors is None else sensors).check()
    kt = robot.motors.torque_constant if robot.motors.torque_constant is not None else np.ones(n)
    rate = 1.0 / float(np.median(np.diff(t)))
    delays = chain.delay_vector(n)
    if not np.any(delays):
        res = simulate_open_loop(robot, current * kt[None, :], rate_hz=rate, sensors=sens, substeps=substeps,
                                 seed=seed)  # fmt: skip
        theta_m, tau, q = res.theta_m_measured, res.tau_measured, res.q
    else:
        if isinstance(fine_steps, bool) or not isinstance(fine_steps, int) or not 1 <= fine_steps <= 64:
            raise ValidationError("fine_steps", "a whole number of steps per sample from 1 to 64", repr(fine_steps))
        f = fine_steps
        fine = simulate_open_loop(robot, np.repeat(current * kt[None, :], f, axis=0), rate_hz=f * rate,
                                  sensors=Sensors.ideal(), substeps=max(1, -(-substeps // f)), seed=seed)  # fmt: skip
        t_rel = np.arange(t.shape[0]) / rate

        def late(x: FloatArray, d: FloatArray) -> FloatArray:
            return np.column_stack([np.interp(t_rel - d[k], fine.t, x[:, k]) for k in range(n)])

        theta_m = late(fine.theta_m, delays[:n])
        tau = late(fine.tau, delays[n : 2 * n])
        q = late(fine.q, delays[2 * n :])
        theta_m = sens.quantise(theta_m)  # the sensors of the kernel, on the late signals
        tau = tau + sens.torque_noise_samples(tau.shape[0], n, seed)
    tau = tau + chain.offset_vector(n)[None, :]
    if link_encoder_resolution > 0:
        q = np.round(q / link_encoder_resolution) * link_encoder_resolution
    return Measurements(t.copy(), current.copy(), theta_m, tau, q, "<simulated experiment>")
