"""Sensor faults a record may hold: a torque sensor stuck at one value, or clipped at its range.

A torque sensor's noise makes two equal samples in a row rare, and many in a row impossible while the
joint moves: a run of at least :data:`STUCK_S` (and :data:`STUCK_SAMPLES` samples) of exactly one value is a
stuck or clipped sensor (clipped when the value is the column's largest or smallest). :func:`leave_out`
finds them and leaves each span out of the fit as a gap between segments
(:mod:`flexjoint.identification.timebase`): the column is filled straight across it, so that the
filter and the delays' interpolation do not ring from it, and the samples are marked as not measured.
Each is reported with its signal, value and time span.

A run is judged only while its joint moves (its motor position through ``T`` spans more than a few
encoder counts): at rest a quantised sensor may read one value. Positions are not judged this way (an
encoder at rest repeats its count), nor is the commanded current (a command may hold).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .data import Measurements

__all__ = ["STUCK_S", "STUCK_SAMPLES", "leave_out", "stuck_runs"]

#: Shortest run of one value that is a fault [s].
STUCK_S = 0.005
#: Fewest samples of such a run.
STUCK_SAMPLES = 10


def stuck_runs(x: np.ndarray, least: int) -> list[tuple[int, int]]:
    """The runs ``[start, stop)`` of at least ``least`` equal consecutive values of ``x`` (shape ``(N,)``).

    Parameters
    ----------
    x
        One column.
    least
        Fewest samples of a run.
    """
    change = np.flatnonzero(np.diff(x) != 0.0) + 1
    starts = np.concatenate([[0], change])
    stops = np.concatenate([change, [x.shape[0]]])
    keep = (stops - starts) >= least
    return [(int(a), int(b)) for a, b in zip(starts[keep], stops[keep], strict=True)]


def leave_out(data: Measurements, T: np.ndarray, moving: float) -> tuple[Measurements, list[str]]:
    """The record with its torque sensors' stuck or clipped spans left out (module doc), and a warning per span.

    Parameters
    ----------
    data
        The measurements.
    T
        The coupling, shape ``(n, n)``: a joint's motor position is ``(T theta_m)_j``.
    moving
        The span of ``(T theta_m)_j`` [rad] above which the joint moves during a run (a joint at rest may read
        one value: such a run is no fault).

    Returns
    -------
    tuple
        The measurements (``data`` itself when nothing was found) and the warnings.
    """
    N = data.t.shape[0]
    rate = data.rate_hz
    least = max(STUCK_SAMPLES, int(np.ceil(STUCK_S * rate)))
    filled = np.zeros(N, dtype=bool) if data.filled is None else data.filled.copy()
    tau = data.tau
    through = data.theta_m @ np.asarray(T).T  # a joint at rest may read one value: judged only while it moves
    warnings: list[str] = []
    for j in range(data.n):
        col = tau[:, j]
        hi, lo = float(np.max(col)), float(np.min(col))
        for a, b in stuck_runs(col, least):
            if filled[a:b].all() or np.ptp(through[a:b, j]) <= moving:
                continue
            v = float(col[a])
            kind = "clipped at the column's largest value" if v == hi else (
                "clipped at the column's smallest value" if v == lo else "stuck")  # fmt: skip
            t0, t1 = data.t[a] - data.t[0], data.t[b - 1] - data.t[0]
            warnings.append(f"{data.stated(f'tau_{j + 1}')}: the torque sensor reads {v:.6g} N m in every sample from "
                            f"t = {t0:.6g} s to {t1:.6g} s ({1e3 * (t1 - t0):.3g} ms, {b - a} samples): {kind}; that "
                            "span is left out of the fit as a gap between segments")  # fmt: skip
            if tau is data.tau:
                tau = tau.copy()
            lo_i, hi_i = max(a - 1, 0), min(b, N - 1)
            tau[a:b, j] = np.interp(data.t[a:b], [data.t[lo_i], data.t[hi_i]], [tau[lo_i, j], tau[hi_i, j]])
            filled[a:b] = True
    if not warnings:
        return data, []
    return replace(data, tau=tau, filled=filled), warnings
