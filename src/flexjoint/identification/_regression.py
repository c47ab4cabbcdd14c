"""Linear least squares with standard errors, and the regressors of symmetric matrices.

The standard errors are ordinary ones, ``sqrt(diag(sigma^2 (X^T X)^-1))`` with ``sigma^2`` the
residual variance, scaled by the residuals' integrated autocorrelation time
(:func:`correlation_time`): the regressors are filtered signals, whose residuals are correlated.
A symmetric ``S`` (``K_i``, ``D_i``, ``M``) enters a regression through its upper triangle
(:func:`sym_pairs`), one unknown per pair ``(a, b)`` with ``a <= b``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .._checks import FloatArray
from ._projection import gram

__all__ = ["Solver", "correlation_time", "iv_lstsq", "lstsq", "lstsq_only", "nearest_pd", "solve_rows", "sym_pairs",
           "sym_regressor", "unpack"]

#: A least-squares solver ``(X, y, rows_per_sample) -> (beta, standard errors)``: :func:`lstsq` or :func:`lstsq_only`.
Solver = Callable[[FloatArray, FloatArray, int], tuple[FloatArray, FloatArray]]


def correlation_time(r: FloatArray, max_lag: int = 400) -> float:
    """Integrated autocorrelation time of residuals [samples], at least 1.

    Filtered data have correlated residuals; ordinary standard errors would claim
    ``tau`` times too many independent samples, so they are scaled by ``sqrt(tau)``.
    """
    r = r - r.mean()
    v = float(r @ r)
    if v == 0.0:
        return 1.0
    tau = 1.0
    for lag in range(1, min(max_lag, r.size // 4)):
        rho = float(r[:-lag] @ r[lag:]) / v
        if rho < 0.05:
            break
        tau += 2.0 * rho
    return tau


#: Rows above which :func:`lstsq` solves the normal equations of the scaled columns instead of factorising the
#: regressor: LAPACK's least squares copies it twice more (2.6 GB for the link side of a 600 s record at 3 kHz),
#: and with unit-scaled columns their condition squared stays far from the precision (the estimates agree to
#: 2e-9 of themselves on a 60 s record of the test-bed at 3 kHz, the factorisation's and these).
LARGE_ROWS = 1_000_000


def lstsq(X: FloatArray, y: FloatArray, rows_per_sample: int = 1) -> tuple[FloatArray, FloatArray]:
    """Least squares with standard errors; columns scaled for conditioning.

    The errors allow for correlated residuals (:func:`correlation_time`, per equation
    when several rows belong to one sample). Above :data:`LARGE_ROWS` rows, by the normal equations.
    """
    if X.shape[0] > LARGE_ROWS:  # a long record: the normal equations of the scaled columns, no copy of X
        G = gram(X.T)
        scale = np.sqrt(np.diag(G)).copy()
        scale[scale == 0.0] = 1.0
        Gs = G / np.outer(scale, scale)
        beta_s = np.linalg.lstsq(Gs, (X.T @ y) / scale, rcond=None)[0]
        resid = y - X @ (beta_s / scale)
    else:
        scale = np.sqrt(np.sum(X**2, axis=0))
        scale[scale == 0.0] = 1.0
        Xs = X / scale
        beta_s, *_ = np.linalg.lstsq(Xs, y, rcond=None)
        resid = y - Xs @ beta_s
        Gs = Xs.T @ Xs
    return beta_s / scale, _errors(resid, Gs, scale, X.shape[1], rows_per_sample)


def _errors(resid: FloatArray, Gs: FloatArray, scale: FloatArray, p: int, rows_per_sample: int) -> FloatArray:
    """The standard errors of :func:`lstsq` from its residual, the scaled columns' Gram matrix and their scales."""
    dof = max(resid.shape[0] - p, 1)
    sigma2 = float(resid @ resid) / dof
    tau = max(correlation_time(resid[j::rows_per_sample]) for j in range(rows_per_sample))
    cov_s = tau * sigma2 * np.linalg.pinv(Gs)
    return np.asarray(np.sqrt(np.clip(np.diag(cov_s), 0.0, None)) / scale)


#: Samples per piece of a regressor built piecewise (:func:`solve_rows`).
PIECE_SAMPLES = 1 << 16


def solve_rows(build: Callable[[slice], FloatArray], y: FloatArray, samples: int, rows_per_sample: int,
               solve: Solver) -> tuple[FloatArray, FloatArray, FloatArray]:  # fmt: skip
    """``solve`` on the regressor ``build(slice(None))`` (rows ``(sample, row)``), and its residual; for :func:`lstsq`
    above :data:`LARGE_ROWS` rows, by the normal equations summed over pieces of :data:`PIECE_SAMPLES` samples,
    the regressor never held whole (a 600 s record's link side at 3 kHz: 0.4 GB less), the same estimates and
    standard errors as :func:`lstsq`'s normal equations.

    Parameters
    ----------
    build
        The regressor's rows of the samples of a slice.
    y
        The target, rows ``(sample, row)``, shape ``(samples rows_per_sample,)``.
    samples, rows_per_sample
        Samples, and rows per sample.
    solve
        :func:`lstsq` or :func:`lstsq_only`.

    Returns
    -------
    tuple
        The estimates, their standard errors and the residual ``y - X beta``.
    """
    r = rows_per_sample
    if solve is not lstsq or samples * r <= LARGE_ROWS:
        X = build(slice(None))
        beta, se = solve(X, y, r)
        return beta, se, y - X @ beta
    pieces = [slice(a, min(a + PIECE_SAMPLES, samples)) for a in range(0, samples, PIECE_SAMPLES)]
    G: FloatArray | None = None
    b: FloatArray | None = None
    for sl in pieces:
        Xc, yc = build(sl), y[sl.start * r : sl.stop * r]
        G = Xc.T @ Xc if G is None else G + Xc.T @ Xc
        b = Xc.T @ yc if b is None else b + Xc.T @ yc
    assert G is not None and b is not None
    scale = np.sqrt(np.diag(G)).copy()
    scale[scale == 0.0] = 1.0
    Gs = G / np.outer(scale, scale)
    beta = np.linalg.lstsq(Gs, b / scale, rcond=None)[0] / scale
    resid = np.concatenate([y[sl.start * r : sl.stop * r] - build(sl) @ beta for sl in pieces])
    return beta, _errors(resid, Gs, scale, G.shape[0], r), resid


def lstsq_only(X: FloatArray, y: FloatArray, rows_per_sample: int = 1) -> tuple[FloatArray, FloatArray]:
    """:func:`lstsq` without the standard errors (zeros), by the normal equations of the scaled columns
    (the delay search calls it many times; the final fit uses :func:`lstsq`)."""
    G = X.T @ X
    scale = np.sqrt(np.diag(G)).copy()
    scale[scale == 0.0] = 1.0
    Gs = G / np.outer(scale, scale)
    beta_s = np.linalg.lstsq(Gs, (X.T @ y) / scale, rcond=None)[0]
    return beta_s / scale, np.zeros(X.shape[1])


def iv_lstsq(X: FloatArray, Z: FloatArray, y: FloatArray, errors: bool = True) -> tuple[FloatArray, FloatArray]:
    """Instrumental variables: ``beta = (Z^T X)^-1 Z^T y`` for regressors ``X`` and instruments ``Z`` (both
    ``(rows, p)``), columns scaled for conditioning; with ``errors``, the standard errors of
    ``sigma^2 (Z^T X)^-1 Z^T Z (X^T Z)^-1`` (``sigma^2`` the residual variance, scaled as in :func:`lstsq`),
    else zeros. Consistent where ``X`` is correlated with the noise of ``y`` and ``Z`` is not."""
    scale = np.sqrt(np.sum(X**2, axis=0))
    scale[scale == 0.0] = 1.0
    zs = np.sqrt(np.sum(Z**2, axis=0))
    zs[zs == 0.0] = 1.0
    Xs, Zs = X / scale, Z / zs
    A = Zs.T @ Xs
    beta_s = np.linalg.lstsq(A, Zs.T @ y, rcond=None)[0]
    if not errors:
        return beta_s / scale, np.zeros(X.shape[1])
    resid = y - Xs @ beta_s
    sigma2 = float(resid @ resid) / max(X.shape[0] - X.shape[1], 1)
    Ainv = np.linalg.pinv(A)
    cov_s = correlation_time(resid) * sigma2 * Ainv @ (Zs.T @ Zs) @ Ainv.T
    return beta_s / scale, np.sqrt(np.clip(np.diag(cov_s), 0.0, None)) / scale


def sym_pairs(k: int) -> list[tuple[int, int]]:
    """The entries ``(a, b)``, ``a <= b``, of a symmetric ``(k, k)`` matrix, row by row."""
    return [(a, b) for a in range(k) for b in range(a, k)]


def sym_regressor(V: FloatArray, pairs: list[tuple[int, int]]) -> FloatArray:
    """Rows ``(sample, i)`` of ``sum_j S_ij V_j`` for symmetric ``S`` parametrised by ``pairs``;
    ``V`` shape ``(N, k)``, the result ``(N k, len(pairs))``."""
    N, k = V.shape
    X = np.zeros((N * k, len(pairs)))
    for c, (a, b) in enumerate(pairs):
        X[a::k, c] += V[:, b]
        if a != b:
            X[b::k, c] += V[:, a]
    return X


def unpack(values: FloatArray, pairs: list[tuple[int, int]], k: int) -> FloatArray:
    """The symmetric ``(k, k)`` matrix whose entries ``pairs`` are ``values``."""
    S = np.zeros((k, k))
    for v, (a, b) in zip(values, pairs, strict=True):
        S[a, b] = S[b, a] = v
    return S


def nearest_pd(S: FloatArray, floor: float) -> FloatArray:
    """The symmetric part of ``S`` with its eigenvalues raised to at least ``floor``."""
    w, V = np.linalg.eigh(0.5 * (S + S.T))
    return np.asarray((V * np.maximum(w, floor)) @ V.T)
