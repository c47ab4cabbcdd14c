"""The delays of the measured columns against the commanded current, searched by variable projection.

Each measured column ``s`` (``theta_m_k``, ``tau_j``, ``q_j``; the order of
:func:`~flexjoint.model.measurement.delay_columns`) is ``d_s`` late against the current
(:mod:`flexjoint.model.measurement`). The delays enter nonlinearly: for each trial, every
column is read ``d_s`` later by band-limited interpolation (:class:`Advance`) and the three
linear problems are solved (:class:`~flexjoint.identification.linear.LinearFit`); a bounded
nonlinear least squares moves the delays to minimise their residuals together. A delay
found at its bound is a fault the model does not cover.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._checks import FloatArray
from ..errors import ValidationError
from ._regression import correlation_time
from .linear import LinearFit

__all__ = [
    "DELAY_FLOOR",
    "DELAY_RESOLUTION",
    "MAX_DELAY_SAMPLES",
    "Advance",
    "bound_warning",
    "check_max_delay",
    "columns_at_bound",
    "corrected",
    "search_delays",
]

#: Default bound of the delays [samples].
MAX_DELAY_SAMPLES = 10.0
#: Standard error [samples] above which a delay is reported as poorly determined.
DELAY_RESOLUTION = 0.1
#: Floor of a delay's standard error [samples]: the interpolation and the motor side's approximations
#: (measured on the simulator's records: the common delay moves by up to 0.03 samples with its step,
#: whose friction switching shifts the motor side by a fraction of a step; the noise alone gives less).
DELAY_FLOOR = 0.03
#: Share of the bound at which a delay counts as having reached it.
AT_BOUND = 0.98


def check_max_delay(value: float, name: str = "max_delay_samples") -> float:
    """The bound of the delays [samples]: above 0, at most 1000; returned as a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (np.isfinite(value) and 0 < value <= 1000):
        raise ValidationError(name, "a bound between 0 and 1000 samples", repr(value))
    return float(value)


class Advance:
    """Columns of ``x`` (shape ``(N, c)``) read a fractional number of samples later: ``x(t + s dt)``.

    Band-limited (FFT) interpolation of the columns less the straight line through their
    end points, zero-padded by ``pad`` samples each side so that no end wraps onto the
    other; the first and last ``pad`` samples of a result are not data.
    """

    def __init__(self, x: FloatArray, pad: int) -> None:
        from scipy.fft import next_fast_len, rfft, rfftfreq

        N = x.shape[0]
        self.x, self.N = x, N
        self.i = np.arange(N, dtype=float)[:, None]
        self.x0, self.slope = x[0], (x[-1] - x[0]) / (N - 1)
        self.nfft = next_fast_len(N + 2 * pad, real=True)
        self.R = rfft(x - (self.x0 + self.slope * self.i), n=self.nfft, axis=0)
        self.w = 2j * np.pi * rfftfreq(self.nfft)[:, None]  # [rad per sample]
        self.last, self.out = np.zeros(x.shape[1]), x.copy()  # the shifts of the columns in ``out``

    def __call__(self, s: FloatArray) -> FloatArray:
        """The columns read ``s`` samples later, shape ``(N, c)``; only the columns whose shift changed
        since the last call are computed again (a finite-difference Jacobian moves one at a time)."""
        if not np.any(s):
            return self.x
        from scipy.fft import irfft

        for c in np.flatnonzero(s != self.last):
            col = irfft(self.R[:, c] * np.exp(self.w[:, 0] * s[c]), n=self.nfft)[: self.N]
            self.out[:, c] = col + self.x0[c] + self.slope[c] * (self.i[:, 0] + s[c])
            self.last[c] = s[c]
        return self.out.copy()


def corrected(shifters: list[Advance], s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``theta_m``, ``tau``, ``q`` with each column read ``s`` samples later (the delays taken out);
    ``s`` in the order of :func:`~flexjoint.model.measurement.delay_columns`."""
    n = s.size // 3
    return shifters[0](s[:n]), shifters[1](s[n : 2 * n]), shifters[2](s[2 * n :])


def search_delays(problem: LinearFit, shifters: list[Advance], bound: float) -> tuple[FloatArray, FloatArray]:
    """Delays [samples] in the order of :func:`~flexjoint.model.measurement.delay_columns` and their
    standard errors: the three problems' residuals, each block scaled by its RMS, least squares over
    the delays (variable projection: the linear parameters solved for each trial), solved again with
    the scales of the solution until they settle (at most three times)."""
    from scipy.optimize import least_squares

    def blocks(s: FloatArray) -> list[FloatArray]:
        return problem.solve(*corrected(shifters, s), errors=False).residuals

    def rms(rs: list[FloatArray]) -> list[float]:
        return [max(float(np.sqrt(np.mean(r**2))), 1e-300) for r in rs]

    s = np.zeros(3 * problem.n)
    res: Any = None
    last = blocks(s)
    scales = rms(last)
    for _ in range(3):  # the blocks weighted by their residual's RMS at the last solution

        def fun(x: FloatArray, scales: list[float] = scales) -> FloatArray:
            return np.concatenate([r / c for r, c in zip(blocks(x), scales, strict=True)])

        # x_scale="jac": the common delay (problem 3 alone) is a far softer direction than the delays of the
        # columns against each other (problems 1 and 2); unscaled, the trust region stalls along it
        res = least_squares(fun, s, bounds=(-bound, bound), x_scale="jac", diff_step=1e-6, xtol=1e-3, ftol=1e-8)
        s = res.x
        last = blocks(s)
        new = rms(last)
        if max(abs(np.log(a / b)) for a, b in zip(new, scales, strict=True)) < 0.2:
            break
        scales = new
    J = res.jac
    resid = res.fun
    dof = max(resid.size - s.size, 1)
    sigma2 = float(resid @ resid) / dof
    tau = max(correlation_time(r) for r in last)
    cov = tau * sigma2 * np.linalg.pinv(J.T @ J)
    return s, np.sqrt(np.clip(np.diag(cov), 0.0, None))


def columns_at_bound(s: FloatArray, columns: list[str], bound: float) -> list[str]:
    """The columns whose delay ``s`` [samples] reached the ``bound`` [samples] (within 2 %)."""
    return [col for c, col in enumerate(columns) if abs(s[c]) >= AT_BOUND * bound]


def bound_warning(column: str, bound: float, rate_hz: float) -> str:
    """The warning for a delay at its ``bound`` [samples] at ``rate_hz`` [Hz]."""
    return (
        f"{column}: the delay reached its bound of {bound:g} samples ({1e3 * bound / rate_hz:.3g}"
        " ms): the signal is further off in time than the measurement model allows (a larger delay, a clock "
        "fault or a dropped sample); the identified parameters are not trustworthy"
    )
