"""The delays of the measured columns against the commanded current, searched by variable projection.

Each measured column ``s`` (``theta_m_k``, ``tau_j``, ``q_j``; the order of
:func:`~flexjoint.model.measurement.delay_columns`) is ``d_s`` late against the current
(:mod:`flexjoint.model.measurement`). The delays enter nonlinearly: for each trial, every
column is read ``d_s`` later and the three linear problems are solved
(:class:`~flexjoint.identification.linear.LinearFit`; in the search, from signals filtered once:
:mod:`flexjoint.identification._delay_residual`), and bounded Gauss-Newton steps, with a trust
region to fall back on, move the delays to minimise their residuals together (:func:`search_delays`).
The final fit reads the columns by band-limited interpolation (:class:`Advance`). A delay found at
its bound is a fault the model does not cover.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._checks import FloatArray
from ..errors import ValidationError
from ._projection import Block
from ._regression import correlation_time
from ._signals import Advance
from .linear import LinearFit

__all__ = [
    "DELAY_FLOOR",
    "DELAY_RESOLUTION",
    "MAX_DELAY_SAMPLES",
    "STEPS",
    "Advance",
    "bound_warning",
    "check_max_delay",
    "columns_at_bound",
    "corrected",
    "gauss_newton",
    "reduced",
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
#: Gauss-Newton steps at most, how many of them may be long (a delay moving :data:`STEP_MAX` samples in one;
#: past those the trust region takes over, as it does on a step that does not descend), and the step below which
#: they stop: ``XTOL (XTOL + |s|)`` [samples], the trust region's test (``scipy.optimize.least_squares``). The limit
#: (0.6 rad at the 50 Hz low-pass's cut-off at 2 kHz) keeps each step where the residual is nearly linear in the
#: delays: towards a delay of 25 samples, an unlimited first step, or long steps all the way, ended in another
#: minimum.
STEPS = 8
LONG_STEPS = 3
STEP_MAX = 4.0
XTOL = 1e-3


def check_max_delay(value: float, name: str = "max_delay_samples") -> float:
    """The bound of the delays [samples]: above 0, at most 1000; returned as a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (np.isfinite(value) and 0 < value <= 1000):
        raise ValidationError(name, "a bound between 0 and 1000 samples", repr(value))
    return float(value)


def corrected(shifters: list[Advance], s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``theta_m``, ``tau``, ``q`` with each column read ``s`` samples later (the delays taken out);
    ``s`` in the order of :func:`~flexjoint.model.measurement.delay_columns`."""
    n = s.size // 3
    return shifters[0](s[:n]), shifters[1](s[n : 2 * n]), shifters[2](s[2 * n :])


def search_delays(problem: LinearFit, shifters: list[Advance], bound: float) -> tuple[FloatArray, FloatArray]:
    """Delays [samples] in the order of :func:`~flexjoint.model.measurement.delay_columns` and their
    standard errors: the three problems' residuals, each block scaled by its RMS, least squares over
    the delays (variable projection: the linear parameters solved for each trial, the Jacobian exact,
    :class:`~flexjoint.identification._delay_residual.DelayResidual`). Gauss-Newton steps from zero, each
    with the scales of the trial it starts from, until they settle (:data:`STEPS`); should they not, a
    trust region from there, solved again with the scales of its solution until they settle (at most
    three times)."""
    from scipy.optimize import least_squares

    from ._delay_residual import DelayResidual

    residual = DelayResidual(problem, shifters)
    memo: dict[bytes, list[Block]] = {}

    def blocks(s: FloatArray) -> list[Block]:
        key = np.asarray(s, dtype=float).tobytes()
        if key not in memo:  # least squares asks for the residual, then the Jacobian, at each point
            memo.clear()
            memo[key] = residual(np.asarray(s, dtype=float))
        return memo[key]

    def rms(bs: list[Block]) -> list[float]:
        return [max(float(np.sqrt(np.mean(b.residual**2))), 1e-300) for b in bs]

    s = np.zeros(3 * problem.n)
    scales = rms(blocks(s))
    settled = False
    for i in range(STEPS):  # Gauss-Newton, the scales those of the last trial, a delay at a bound held there
        jtj, jtr, cost = gauss_newton(blocks(s), scales)
        step = -np.linalg.lstsq(jtj, jtr, rcond=None)[0]
        held = ((s >= bound) & (step > 0)) | ((s <= -bound) & (step < 0))
        if held.any():
            free = ~held
            step = np.zeros_like(s)
            step[free] = -np.linalg.lstsq(jtj[np.ix_(free, free)], jtr[free], rcond=None)[0]
        settled = float(np.linalg.norm(step)) < XTOL * (XTOL + float(np.linalg.norm(s)))
        longest = float(np.max(np.abs(step)))
        if settled or (i >= LONG_STEPS and longest > STEP_MAX):
            break  # settled; or still far off after the long steps: the trust region takes over from here
        trial = np.clip(s + step * min(1.0, STEP_MAX / longest), -bound, bound)
        if gauss_newton(blocks(trial), scales)[2] > cost:
            break  # no descent: the trust region takes over
        s, scales = trial, rms(blocks(trial))
    res: Any = None
    for _ in range(0 if settled else 3):  # the trust region, the blocks weighted by their RMS at the last solution

        def fun(x: FloatArray, scales: list[float] = scales) -> FloatArray:
            return reduced(blocks(x), scales)[0]

        def jac(x: FloatArray, scales: list[float] = scales) -> FloatArray:
            return reduced(blocks(x), scales)[1]

        # x_scale="jac": the common delay (problem 3 alone) is a far softer direction than the delays of the
        # columns against each other (problems 1 and 2); unscaled, the trust region stalls along it
        res = least_squares(fun, s, jac=jac, bounds=(-bound, bound), x_scale="jac", xtol=XTOL, ftol=1e-8)
        s = res.x
        new = rms(blocks(s))
        if max(abs(np.log(a / b)) for a, b in zip(new, scales, strict=True)) < 0.2:
            break
        scales = new
    last = blocks(s)
    jtj, _, rss = gauss_newton(last, scales)
    dof = max(sum(b.residual.size for b in last) - s.size, 1)
    tau = max(correlation_time(b.residual) for b in last)
    cov = tau * rss / dof * np.linalg.pinv(jtj)
    return s, np.sqrt(np.clip(np.diag(cov), 0.0, None))


def gauss_newton(blocks: list[Block], scales: list[float]) -> tuple[FloatArray, FloatArray, float]:
    """``J^T J``, ``J^T r`` and ``r^T r`` of the blocks' residuals, each divided by its scale."""
    w = np.asarray(scales, dtype=float) ** -2.0
    jtj = np.einsum("b,bij->ij", w, np.stack([b.jtj for b in blocks]))
    jtr = np.einsum("b,bi->i", w, np.stack([b.jtr for b in blocks]))
    return jtj, jtr, float(sum(wb * float(b.residual @ b.residual) for wb, b in zip(w, blocks, strict=True)))


def reduced(blocks: list[Block], scales: list[float]) -> tuple[FloatArray, FloatArray]:
    """A least-squares problem equivalent at this point to the blocks' residuals divided by their ``scales``: a
    residual ``f`` and Jacobian ``J`` of ``c + 1`` rows (``c`` delays) with the same ``|f|``, ``J^T J`` and
    ``J^T f``, which are all a Gauss-Newton (trust-region) step reads of them."""
    jtj, jtr, rss = gauss_newton(blocks, scales)
    lam, V = np.linalg.eigh(0.5 * (jtj + jtj.T))
    keep = lam > 1e-14 * max(float(lam[-1]), 1e-300)
    root = np.sqrt(np.where(keep, lam, 1.0))
    R = np.where(keep[:, None], root[:, None] * V.T, 0.0)  # J^T J = R^T R
    z = np.where(keep, (V.T @ jtr) / root, 0.0)  # R^T z = J^T f
    f = np.concatenate([z, [np.sqrt(max(rss - float(z @ z), 0.0))]])
    return f, np.vstack([R, np.zeros((1, R.shape[1]))])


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
