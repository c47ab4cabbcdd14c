"""Excitation signals for the test-bed: commanded motor currents, and synthetic experiments.

:func:`multisine` is a random-phase multisine per motor: equal-amplitude sines on
the frequency grid ``k / duration`` inside the band, independent phases per motor
(seeded), scaled to a peak current. It excites every frequency of the band with the
same power, moves both motors of a coupled pair independently (so that every
entry of ``K_i`` is identifiable), and reverses the motor velocities often (for
Coulomb friction).

:func:`~flexjoint.identification.experiment.simulate_experiment` (also importable from here) runs the
robot under such a current, open-loop or held by a controller, and returns what its sensors would record.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .._checks import FloatArray
from ..errors import DataError, ValidationError
from ..model.robot import FlexibleJointRobot
from .experiment import LINK_ENCODER_RESOLUTION as LINK_ENCODER_RESOLUTION
from .experiment import simulate_experiment

__all__ = [
    "load_excitation",
    "multisine",
    "peak_currents",
    "read_excitation",
    "save_excitation",
    "simulate_experiment",
    "write_excitation",
]

#: The most sine samples an excitation sums (samples x frequencies x motors): about a minute of work
MAX_SINE_EVALUATIONS = 2e10


def multisine(
    robot: FlexibleJointRobot,
    *,
    band_hz: tuple[float, float] = (0.5, 40.0),
    peak_current: float | Sequence[float] | None = None,
    duration: float = 20.0,
    rate_hz: float = 2000.0,
    seed: int = 0,
    peak_torque: float | Sequence[float] | None = None,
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
        Peak current [A], one for every motor or one per motor, each within its motor's limit
        (the torque limit through the torque constant); default: the current that gives 40 % of
        the motor's torque limit (or 10 N m without one) through its torque constant (1 N m/A
        when unknown).
    duration, rate_hz
        [s], [Hz].
    seed
        Seed of the random phases (a non-negative integer): the same seed gives the same current.
    peak_torque
        The peak as motor torque [N m] instead (one or one per motor, within the torque limits);
        not with ``peak_current``.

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
    rng = np.random.default_rng(seed)
    peak = peak_currents(robot, peak_current, peak_torque)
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


def peak_currents(robot: FlexibleJointRobot, peak_current: float | Sequence[float] | None = None,
                  peak_torque: float | Sequence[float] | None = None) -> FloatArray:  # fmt: skip
    """The peak current of each motor [A], shape ``(n,)``, from :func:`multisine`'s ``peak_current`` [A] or
    ``peak_torque`` [N m] (one value or one per motor; default 40 % of each motor's torque limit), each checked
    against its motor's limit.

    Raises
    ------
    ValidationError
        Naming the argument (and the motor, from 1): not positive and finite, the wrong number of values, beyond
        the motor's limit, or both arguments given.
    """
    n = robot.n
    kt = robot.motors.torque_constant if robot.motors.torque_constant is not None else np.ones(n)
    lim = robot.motors.torque_limit if robot.motors.torque_limit is not None else np.full(n, 25.0)
    if peak_current is not None and peak_torque is not None:
        raise ValidationError("peak_torque", "either peak_current or peak_torque", "both")
    if peak_current is None and peak_torque is None:
        return np.asarray(0.4 * lim / kt, dtype=float)
    name, unit, value, scale = (("peak_current", "A", peak_current, kt) if peak_current is not None
                                else ("peak_torque", "N m", peak_torque, np.ones(n)))  # fmt: skip
    arr = np.atleast_1d(np.asarray(value, dtype=float)) if not isinstance(value, bool) else np.array([np.nan])
    if arr.ndim != 1 or arr.size not in (1, n):
        raise ValidationError(name, f"one value or {n}, one per motor [{unit}]", f"{arr.size} values")
    arr = np.broadcast_to(arr, (n,)).astype(float)
    most = lim / scale
    for k in range(n):
        where = name if isinstance(value, (int, float)) else f"{name}[{k + 1}]"
        if not (np.isfinite(arr[k]) and arr[k] > 0.0):
            what = "current" if name == "peak_current" else "motor torque"
            raise ValidationError(where, f"a positive {what} [{unit}]", repr(float(arr[k])))
        if robot.motors.torque_limit is not None and arr[k] > most[k] * (1 + 1e-12):
            through = "" if name == "peak_torque" else " through its torque constant"
            raise ValidationError(where, f"a peak motor {k + 1} can take: at most {most[k]:.4g} {unit} (its torque "
                                  f"limit {lim[k]:g} N m{through})", f"{arr[k]:.4g} {unit}")  # fmt: skip
    return np.asarray(arr * (1.0 if name == "peak_current" else 1.0 / kt), dtype=float)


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
