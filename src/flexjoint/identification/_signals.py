"""The signals before the fits: derivative stencils, the running integral, the samples left out at the ends.

Every regressor of the elasticity and link-side fits is a signal after one zero-phase
low-pass (4th-order Butterworth, forward and back) and its fourth-order central
differences: both linear and time-invariant, so they commute and each linear relation of
the model holds after the filtering. The motor side integrates instead (:func:`cumtrapz`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .._checks import FloatArray

__all__ = ["cumtrapz", "derivative", "derivative_at", "edge_samples"]


def derivative(x: FloatArray, dt: float, order: int) -> FloatArray:
    """First or second time derivative by fourth-order central differences (second order at the ends).

    Their error, ``(omega dt)^4 / 30`` relative, stays below 1e-6 in the band of interest;
    plain central differences would bias inertias by ``(omega dt)^2 / 3``. ``dt`` [s].
    """
    out = np.empty_like(x)
    out[2:-2] = derivative_at(x, dt, order, np.arange(2, x.shape[0] - 2))
    if order == 1:
        out[:2] = (x[1:3] - x[:2]) / dt
        out[-2:] = (x[-2:] - x[-3:-1]) / dt
    else:
        out[:2] = out[2]
        out[-2:] = out[-3]
    return out


def derivative_at(x: FloatArray, dt: float, order: int, rows: NDArray[np.intp]) -> FloatArray:
    """:func:`derivative` at the interior ``rows`` (sample indices, at least 2 from either end) only."""
    if order == 1:
        return np.asarray((-x[rows + 2] + 8.0 * x[rows + 1] - 8.0 * x[rows - 1] + x[rows - 2]) / (12.0 * dt))
    return np.asarray(
        (-x[rows + 2] + 16.0 * x[rows + 1] - 30.0 * x[rows] + 16.0 * x[rows - 1] - x[rows - 2]) / (12.0 * dt**2)
    )


def cumtrapz(x: FloatArray, dt: float) -> FloatArray:
    """``c[i] = int_0^{t_i} x`` by the trapezoidal rule, along the first axis of ``x``; ``dt`` [s]."""
    return np.concatenate([np.zeros((1, *x.shape[1:])), np.cumsum(0.5 * (x[1:] + x[:-1]), axis=0)]) * dt


def edge_samples(rate_hz: float, cutoff_hz: float, pad: int) -> int:
    """Samples left out at each end: the low-pass's start-up (3 periods of the cut-off) and ``pad``."""
    return int(np.ceil(3.0 * rate_hz / cutoff_hz)) + pad
