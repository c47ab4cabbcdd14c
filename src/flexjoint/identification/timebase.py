"""A record's real timestamps, lost samples and gaps, put on the one regular time grid the fit works on.

The fit's filter, derivative stencils, delays and motor windows all assume equal steps, so a record
whose samples were taken at their own times (sampling jitter) or that lost samples is **resampled**
onto the grid ``t_0 + k h`` (``h`` the mean step within segments) by :func:`regularise`, instead of being read as if
its steps were equal (which put the viscous friction 19 % off at a jitter of +-5 %):

* a measured column (positions, torques) by cubic interpolation through the four samples around
  each grid instant (Lagrange, on the samples' own times). Its error on a sine of ``w`` rad/s is about
  ``(w h)^4 d / 12`` of its amplitude at a distance ``d`` (in steps, at most the jitter) from a sample:
  below 1e-4 at the test-bed's 114 Hz resonance at 2 kHz for a jitter of 5 %, 3e-7 at 20 Hz
  (``tests/test_measurement_files.py`` measures it);
* a commanded current, which the drive holds from one sample to the next, by its exact mean over each
  grid step (the integral of the held signal, differenced): the motor side integrates the current, and
  that integral is kept to rounding.

A row with a NaN in any column is a lost sample, and a step longer than 1.5 ``h`` is samples that were
never recorded. Either splits the record into **segments**: the grid instants between segments are
filled (linearly, to keep one grid) and marked (:attr:`TimeBase.filled`); the fit leaves them, and the
samples its filter's start-up reaches from them, out of every regression, as it does at the record's
ends, so the segments are fitted together in one least-squares problem each. A record on a regular grid
(steps within :data:`REGULAR` of their mean) without lost samples is returned as it came.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .._checks import FloatArray
from ..errors import DataError

__all__ = ["GAP_FACTOR", "REGULAR", "TimeBase", "regularise", "segments_of"]

#: A step longer than this many median steps is lost samples (a gap).
GAP_FACTOR = 1.5
#: Steps within this share of the mean step count as regular: the printed precision of a time column (twelve
#: digits of 600 s are 1e-9 s, 3e-6 of a 3 kHz step); taking such a sample as on the grid moves a 114 Hz signal by
#: 2e-5 of its amplitude at 3 kHz, below the cubic interpolation's own error.
REGULAR = 1e-4


@dataclass(frozen=True)
class TimeBase:
    """How a record was put on its grid.

    Attributes
    ----------
    step : float
        The grid's step [s], the mean step within the segments.
    filled : numpy.ndarray or None
        Per grid sample, shape ``(N,)``: True where no sample was measured (in a gap); None: none.
    jitter : float
        The largest deviation of a step from the median, in steps (within segments).
    resampled : bool
        The values were interpolated onto the grid (jitter, or a record that does not start on it).
    notes : list of str
        What was done, for the report (the gaps with their times, the resampling and its size).
    """

    step: float
    filled: NDArray[np.bool_] | None = None
    jitter: float = 0.0
    resampled: bool = False
    notes: list[str] = field(default_factory=list)


def segments_of(filled: NDArray[np.bool_] | None, N: int) -> list[tuple[int, int]]:
    """The runs ``[start, stop)`` of measured samples of a grid of ``N`` samples.

    Parameters
    ----------
    filled
        Per sample, True in a gap (:attr:`TimeBase.filled`); None: one segment, the whole record.
    N
        Samples.
    """
    if filled is None or not filled.any():
        return [(0, N)]
    edges = np.flatnonzero(np.diff(np.concatenate([[1], filled.astype(np.int8), [1]])))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _cubic(t: FloatArray, y: FloatArray, g: FloatArray) -> FloatArray:
    """``y`` (shape ``(M, c)``, at the increasing times ``t``) at the times ``g`` by Lagrange interpolation through
    the four samples around each (two before, two after; three or two at a short segment's ends)."""
    M = t.shape[0]
    if M < 4:
        return np.column_stack([np.interp(g, t, y[:, c]) for c in range(y.shape[1])])
    j = np.clip(np.searchsorted(t, g, side="right") - 2, 0, M - 4)
    nodes = t[j[:, None] + np.arange(4)[None, :]] - g[:, None]  # (G, 4), relative: no cancellation
    w = np.ones_like(nodes)
    for a in range(4):
        for b in range(4):
            if a != b:
                w[:, a] *= nodes[:, b] / (nodes[:, b] - nodes[:, a])
    out = np.zeros((g.shape[0], y.shape[1]))
    for a in range(4):
        out += w[:, a : a + 1] * y[j + a]
    return out


def _held_mean(t: FloatArray, y: FloatArray, g: FloatArray, h: float) -> FloatArray:
    """The mean over ``[g_k, g_k + h)`` of ``y`` (shape ``(M, c)``) held from each time ``t_i`` to the next (the
    last held beyond), shape ``(G, c)``."""
    C = np.concatenate([np.zeros((1, y.shape[1])), np.cumsum(y[:-1] * np.diff(t)[:, None], axis=0)])

    def integral(x: FloatArray) -> FloatArray:
        i = np.clip(np.searchsorted(t, x, side="right") - 1, 0, t.shape[0] - 1)
        return np.asarray(C[i] + y[i] * (x - t[i])[:, None])

    return np.asarray((integral(g + h) - integral(g)) / h)


def regularise(t: FloatArray, values: dict[str, FloatArray], held: frozenset[str] | set[str], source: str
               ) -> tuple[FloatArray, dict[str, FloatArray], TimeBase]:  # fmt: skip
    """Put a record on a regular grid (module doc).

    Parameters
    ----------
    t
        The samples' times [s], shape ``(N,)`` (NaN: a lost sample).
    values
        Name -> values, shape ``(N,)`` or ``(N, c)`` (NaN: lost).
    held
        The names of the commanded currents (held between samples: resampled by their means).
    source
        The record, for messages.

    Returns
    -------
    tuple
        The grid [s], the values on it (the same arrays when nothing was to do) and the :class:`TimeBase`.

    Raises
    ------
    DataError
        For time that does not increase, or fewer than 10 measured samples.
    """
    cols = {k: (v[:, None] if v.ndim == 1 else v) for k, v in values.items()}
    lost = ~np.isfinite(t)
    for v in cols.values():
        lost |= np.isnan(v).any(axis=1)
    keep = np.flatnonzero(~lost)
    if keep.size < 10:
        raise DataError(source, "at least 10 samples" + (" with every column measured" if lost.any() else ""),
                        f"{keep.size}")
    tk = t[keep]
    dt = np.diff(tk)
    if np.any(dt <= 0.0):
        i = int(np.flatnonzero(dt <= 0.0)[0])
        raise DataError(f"{source}: t", "increasing time",
                        f"t = {tk[i + 1]:.6g} s after {tk[i]:.6g} s in data row {int(keep[i + 1]) + 1}")  # fmt: skip
    adjacent = np.diff(keep) == 1
    h = float(np.median(dt[adjacent])) if adjacent.any() else float(np.median(dt))
    breaks = ~adjacent | (dt > GAP_FACTOR * h)
    inside = dt[~breaks]
    jitter = float(np.max(np.abs(inside - h)) / h) if inside.size else 0.0
    if inside.size:  # the mean step: the median of jittered steps is off by its sampling spread
        h = float(np.mean(inside))
    if not lost.any() and not breaks.any() and jitter <= REGULAR:
        return t, values, TimeBase(h)
    K = int(np.floor((tk[-1] - tk[0]) / h * (1.0 + 1e-12))) + 1
    g = tk[0] + h * np.arange(K)
    out = {k: np.empty((K, v.shape[1])) for k, v in cols.items()}
    filled = np.ones(K, dtype=bool)
    starts = np.concatenate([[0], np.flatnonzero(breaks) + 1])
    stops = np.concatenate([np.flatnonzero(breaks) + 1, [keep.size]])
    notes: list[str] = []
    for a, b in zip(starts, stops, strict=True):
        ts = tk[a:b]
        ga = int(np.ceil((ts[0] - tk[0]) / h - 1e-9))
        gb = int(np.floor((ts[-1] - tk[0]) / h + 1e-9)) + 1
        if gb <= ga:
            continue
        gs = g[ga:gb]
        on_grid = gs.size == ts.size and bool(np.all(np.abs(ts - gs) <= REGULAR * h))
        for k, v in cols.items():
            vs = v[keep[a:b]]
            if on_grid:  # a regular segment (a gap, no jitter): its samples as they are
                out[k][ga:gb] = vs
            else:
                out[k][ga:gb] = _held_mean(ts, vs, gs, h) if k in held else _cubic(ts, vs, gs)
        filled[ga:gb] = False
    segs = segments_of(filled, K)
    for (_, b), (a2, _) in itertools.pairwise(segs):  # the gaps: linear between their ends
        for v in out.values():
            for c in range(v.shape[1]):
                v[b:a2, c] = np.interp(g[b:a2], [g[b - 1], g[a2]], [v[b - 1, c], v[a2, c]])
        notes.append(f"lost samples from t = {g[b - 1] - g[0]:.6g} s to {g[a2] - g[0]:.6g} s ({a2 - b} samples on the "
                     f"{h * 1e3:.4g} ms grid): the record is fitted as segments, the gap and the filter's start-up "
                     "around it left out")  # fmt: skip
    if jitter > REGULAR:
        notes.append(f"the sample times deviate from the mean step {h * 1e3:.4g} ms by up to {100 * jitter:.3g} % "
                     "of it: the record was resampled onto a regular grid (cubic interpolation on each sample's "
                     "time, the current by its mean over each step)")  # fmt: skip
    result = {k: (out[k][:, 0] if values[k].ndim == 1 else out[k]) for k in values}
    return g, result, TimeBase(h, filled if filled.any() else None, jitter, jitter > REGULAR, notes)
