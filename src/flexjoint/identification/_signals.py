"""The signals before the fits: derivative stencils, the running integral, the samples left out at the ends,
and the band-limited reading of a column a fraction of a sample later (:class:`Advance`).

Every regressor of the elasticity and link-side fits is a signal after one zero-phase
low-pass (4th-order Butterworth, forward and back) and its fourth-order central
differences: both linear and time-invariant, so they commute and each linear relation of
the model holds after the filtering. The motor side integrates instead (:func:`cumtrapz`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .._checks import FloatArray

__all__ = ["Advance", "cumtrapz", "derivative", "derivative_at", "edge_samples"]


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
    if rows.size > 4 and int(rows[-1]) - int(rows[0]) + 1 == rows.size:  # consecutive: slices, no gathered copies
        a, b = int(rows[0]), int(rows[-1]) + 1
        if order == 1:
            return np.asarray((-x[a + 2 : b + 2] + 8.0 * x[a + 1 : b + 1] - 8.0 * x[a - 1 : b - 1] + x[a - 2 : b - 2])
                              / (12.0 * dt))  # fmt: skip
        return np.asarray((-x[a + 2 : b + 2] + 16.0 * x[a + 1 : b + 1] - 30.0 * x[a:b] + 16.0 * x[a - 1 : b - 1]
                           - x[a - 2 : b - 2]) / (12.0 * dt**2))  # fmt: skip
    if order == 1:
        return np.asarray((-x[rows + 2] + 8.0 * x[rows + 1] - 8.0 * x[rows - 1] + x[rows - 2]) / (12.0 * dt))
    return np.asarray(
        (-x[rows + 2] + 16.0 * x[rows + 1] - 30.0 * x[rows] + 16.0 * x[rows - 1] - x[rows - 2]) / (12.0 * dt**2)
    )


def cumtrapz(x: FloatArray, dt: float) -> FloatArray:
    """``c[i] = int_0^{t_i} x`` by the trapezoidal rule, along the first axis of ``x``; ``dt`` [s]."""
    out = np.empty(x.shape)
    out[0] = 0.0
    step = np.add(x[1:], x[:-1])
    step *= 0.5 * dt
    np.cumsum(step, axis=0, out=out[1:])  # in place: a long record's signals held once more, not three times
    return out


def edge_samples(rate_hz: float, cutoff_hz: float, pad: int) -> int:
    """Samples left out at each end: the low-pass's start-up (3 periods of the cut-off) and ``pad``."""
    return int(np.ceil(3.0 * rate_hz / cutoff_hz)) + pad


class Advance:
    """Columns of ``x`` (shape ``(N, c)``) read a fractional number of samples later: ``x(t + s dt)``.

    Band-limited (FFT) interpolation of the columns less the straight line through their
    end points, zero-padded by ``pad`` samples each side so that no end wraps onto the
    other; the first and last ``pad`` samples of a result are not data.
    """

    def __init__(self, x: FloatArray, pad: int, nfft: int | None = None) -> None:
        from scipy.fft import next_fast_len, rfft, rfftfreq

        N = x.shape[0]
        self.x, self.N = x, N
        self.i = np.arange(N, dtype=float)[:, None]
        self.x0, self.slope = x[0], (x[-1] - x[0]) / (N - 1)
        self.nfft = next_fast_len(N + 2 * pad, real=True) if nfft is None else nfft
        #: the spectra of the columns less their lines, one a row, ``(c, F)``; ``R`` the same as columns (padded
        #: here: scipy's own padding, ``n=nfft``, took as long again as the transform)
        padded = np.empty((x.shape[1], self.nfft))
        padded[:, N:] = 0.0
        np.subtract(x.T, self.x0[:, None] + self.slope[:, None] * self.i[:, 0], out=padded[:, :N])
        self.spectra = rfft(padded, axis=1, overwrite_x=True)
        self.R = self.spectra.T
        self.w = 2j * np.pi * rfftfreq(self.nfft)[:, None]  # [rad per sample]
        self.last = np.zeros(x.shape[1])  # the shifts of the columns in ``out``
        self.out: FloatArray | None = None

    def __call__(self, s: FloatArray) -> FloatArray:
        """The columns read ``s`` samples later, shape ``(N, c)``; only the columns whose shift changed
        since the last call are computed again (a finite-difference Jacobian moves one at a time)."""
        if not np.any(s):
            return self.x
        from scipy.fft import irfft

        if self.out is None:
            self.out = self.x.copy()
        for c in np.flatnonzero(s != self.last):
            col = irfft(self.spectra[c] * self.later(float(s[c])), n=self.nfft)[: self.N]
            self.out[:, c] = col + self.x0[c] + self.slope[c] * (self.i[:, 0] + s[c])
            self.last[c] = s[c]
        return self.out.copy()

    def later(self, s: float) -> FloatArray:
        """``exp(i w s)`` at the frequencies ``w`` of the spectra, shape ``(F,)``: a reading ``s`` samples later.
        As ``z^f`` with ``z = exp(2 pi i s / nfft)``, from two short tables (``z^(B a + b) = (z^B)^a z^b``: two
        hundred exponentials instead of ``F``; within 4e-15 of them)."""
        F = self.spectra.shape[1]
        B = int(np.ceil(np.sqrt(F)))
        z = 2j * np.pi * s / self.nfft
        return np.asarray(np.outer(np.exp(z * B * np.arange(-(-F // B))), np.exp(z * np.arange(B))).ravel()[:F])
