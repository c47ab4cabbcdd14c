"""Variable projection with derivatives: linear least squares on shifted signals, and how its residual moves.

The delay search (:mod:`flexjoint.identification.delays`) minimises, over the delays ``s``
[samples], the residuals of linear least-squares problems whose regressors and targets are signals
read ``s`` samples later; the linear parameters are solved for each trial (variable projection).
Two tools for it:

* :class:`Shifted` reads signals a fractional number of samples later at fixed sample indices, by
  Lagrange interpolation on :data:`TAPS` samples, with the exact derivative in the shift.
* :func:`gram_block` solves one problem (least squares, or instrumental variables) on signals that
  are linear in some base signals, and gives what a Gauss-Newton step needs of the derivative of its
  residual: with the regressor ``X``, the target ``y`` and their derivatives ``dX``, ``dy`` along a
  direction, ``dbeta = G^-1 (X^T (dy - dX beta) + dX^T r)`` (``G = X^T X``; for instrumental variables
  ``Z``, ``(Z^T X)^-1`` and ``dZ`` in their places) and ``dr = dy - dX beta - X dbeta``: the exact
  Jacobian of the projected residual (Golub and Pereyra's; Kaufman's approximation drops
  ``dX^T r``). It forms neither the regressor's derivatives nor the Jacobian: ``J^T J`` and ``J^T r``
  (:class:`Block`) go through the inner products of the base signals and of their rates.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from .._checks import FloatArray

__all__ = ["ONE_THREAD", "TAPS", "Block", "Shifted", "gram", "gram_block", "lagrange_weights", "sample_map"]

#: Samples of the Lagrange interpolation (even): ``TAPS / 2 - 1`` before the sample a shift falls after, ``TAPS / 2``
#: from it on. Its error on a sine of ``w`` rad per sample is some ``w^TAPS / TAPS!`` of it (8e-8 at 50 Hz and
#: 2 kHz; the delays found on the benchmark's records move by below 1e-5 samples from six samples to eight); the
#: shifts' margin (``motor_side.SHIFT_MARGIN``) must be at least ``TAPS / 2``.
TAPS = 6
_NODES = np.arange(1 - TAPS // 2, TAPS // 2 + 1)
#: ``w_j(mu) = sum_p _COEF[j, p] mu^p``: the Lagrange basis at ``_NODES``, from the Vandermonde matrix.
_COEF = np.linalg.inv(np.vander(_NODES.astype(float), TAPS, increasing=True).T)


@lru_cache(maxsize=64)
def lagrange_weights(s: float) -> tuple[int, FloatArray]:
    """The sample ``k = floor(s)`` and the weights, shape ``(TAPS, 2)``, of the samples ``k + _NODES``: column 0
    reads a signal ``s`` samples later, column 1 its derivative in ``s`` [per sample] (read-only: kept for the
    next call with the same shift)."""
    k = int(np.floor(s))
    p = np.arange(TAPS, dtype=float)
    powers = (s - k) ** p
    slopes = np.concatenate([[0.0], p[1:] * powers[:-1]])
    w = _COEF @ np.column_stack([powers, slopes])
    w.flags.writeable = False
    return k, w


class Shifted:
    """Signals that share one delay, read at fixed sample indices plus a shift ``s`` [samples].

    Parameters
    ----------
    signals
        Shape ``(m, N factor)``, one signal a row, ``factor`` points per sample.
    points
        The sample indices read, at least ``TAPS / 2 + |s|`` samples from either end. Evenly spaced ones are
        read from slices, consecutive ones by correlation (nothing kept), others from gathered samples.
    factor
        Points per sample of ``signals``.
    pairs
        The points are starts, then as many ends: read each end less its start.
    """

    #: Gathered blocks kept, one per whole point of shift (the search stays within one or two of them).
    KEEP = 3

    def __init__(self, signals: FloatArray, points: NDArray[np.intp], factor: int = 1, pairs: bool = False) -> None:
        self.signals = np.asarray(signals, dtype=float)
        self.points, self.factor, self.pairs = points * factor, factor, pairs
        gaps = np.diff(self.points)
        #: the points' spacing when they are evenly spaced, else 0
        self.step = int(gaps[0]) if gaps.size and gaps[0] > 0 and bool(np.all(gaps == gaps[0])) else 0
        self._blocks: dict[int, FloatArray] = {}

    def __call__(self, s: float) -> tuple[FloatArray, FloatArray]:
        """The signals read ``s`` samples later at the points (each end less its start, with ``pairs``), and their
        derivatives in ``s`` [per sample], shape ``(readings, m)`` each."""
        k, w = lagrange_weights(self.factor * s)
        m = self.signals.shape[0]
        if self.step == 1 and not self.pairs:  # consecutive: a correlation per signal
            start = int(self.points[0]) + k + int(_NODES[0])
            x = self.signals[:, start : start + self.points.size + TAPS - 1]
            value = np.column_stack([np.correlate(x[c], w[:, 0]) for c in range(m)])
            return value, self.factor * np.column_stack([np.correlate(x[c], w[:, 1]) for c in range(m)])
        block = self._block(k)
        out = w.T @ block  # (2, m readings)
        return out[0].reshape(m, -1).T, self.factor * out[1].reshape(m, -1).T

    def read_into(self, s: float, value: FloatArray, slope: FloatArray) -> None:
        """:meth:`__call__` into ``value`` and ``slope``, 1-D (``m readings``, signal by signal), for points not
        consecutive."""
        k, w = lagrange_weights(self.factor * s)
        out = w.T @ self._block(k)  # a matrix product, not two matrix-vector ones: those OpenBLAS spreads on threads
        value[:], slope[:] = out[0], out[1]
        if self.factor != 1:
            slope *= self.factor

    def _block(self, k: int) -> FloatArray:
        """The samples the readings weigh for a shift of ``k`` whole points, ``(TAPS, m readings)`` (kept)."""
        block = self._blocks.get(k)
        if block is None:
            if self.step:  # evenly spaced: one slice per sample of the interpolation
                first, stop = int(self.points[0]) + k, int(self.points[0]) + k + self.step * self.points.size
                block = np.stack([self.signals[:, first + j : stop + j : self.step] for j in _NODES])
            else:
                block = self.signals[:, self.points[None, :] + k + _NODES[:, None]].transpose(1, 0, 2)
            if self.pairs:
                half = block.shape[2] // 2
                block = block[:, :, half:] - block[:, :, :half]
            block = np.ascontiguousarray(block).reshape(TAPS, -1)
            if len(self._blocks) >= self.KEEP:
                self._blocks.pop(next(iter(self._blocks)))
            self._blocks[k] = block
        return block


#: Multiply-adds below which OpenBLAS multiplies matrices on one thread (``SMP_THRESHOLD_MIN`` 65536 times
#: ``GEMM_MULTITHREAD_THRESHOLD`` 4): the search's products are small, and on a machine whose other cores are busy a
#: product spread on threads waits for them (a trial took ten times as long).
ONE_THREAD = 65536 * 4


def gram(Z: FloatArray) -> FloatArray:
    """``Z Z^T`` (``Z`` shape ``(r, T)``), summed over pieces of the columns small enough for one thread
    (:data:`ONE_THREAD`)."""
    r, T = Z.shape
    piece = max(1, ONE_THREAD // max(r * r, 1))
    Q = np.zeros((r, r))
    for i in range(0, T, piece):
        Zi = Z[:, i : i + piece]
        Q += Zi @ Zi.T
    return Q


@dataclass
class Block:
    """One problem's residual at a trial and what a Gauss-Newton step needs of its Jacobian ``J = d r / d s``
    (along ``c`` directions), with the problem's solution and its derivatives."""

    residual: FloatArray  # (m,)
    jtj: FloatArray  # (c, c): J^T J
    jtr: FloatArray  # (c,): J^T r
    beta: FloatArray  # (p,): the solution
    dbeta: FloatArray  # (c, p): its derivatives


def sample_map(builder: Callable[[FloatArray], FloatArray], width: int) -> FloatArray:
    """A regressor whose rows for one sample are a fixed linear map of that sample's ``width`` signals ``u_t``, as
    the tensor ``A`` of ``X_t = sum_j u_tj A[j]``, shape ``(width, rows per sample, p)``: ``builder`` (signals
    ``(N, width)`` to the regressor, rows ``(sample, row)``) applied to the unit signals."""
    X = builder(np.eye(width))
    return X.reshape(width, X.shape[0] // width, X.shape[1])


def gram_block(S: FloatArray, D: FloatArray, Q: FloatArray, Mu: FloatArray, My: FloatArray, A: FloatArray,
               du: FloatArray, dy: FloatArray, Az: FloatArray | None = None) -> Block:  # fmt: skip
    """Least squares (instrumental variables with ``Az``) on signals that are linear in some base signals, and
    the :class:`Block` of its residual in ``c`` directions, mostly from the base signals' inner products.

    On each sample ``t`` the base signals are ``S_t``, the problem's signals ``U_t = S_t Mu``, its target
    ``Y_t = S_t My`` and its regressor ``X_t = sum_j U_tj A[j]`` (:func:`sample_map`; the instruments
    ``Z_t = sum_j U_tj Az[j]``). Along direction ``d`` the signals move by ``dU_t = sum_e D_te du[e, d]`` and the
    target by ``dY_t = sum_e D_te dy[e, d]``: ``D_t`` are the rates of some slope entries.

    Parameters
    ----------
    S, D
        The base signals ``(T, b)`` and the slope entries' rates ``(T, e)``.
    Q
        ``[S, D]^T [S, D]``, ``(b + e, b + e)``.
    Mu, My
        The signals' and the target's maps, ``(b, width)`` and ``(b, rows)``.
    A, Az
        The regressor's and the instruments' maps, ``(width, rows, p)``; ``Az`` None: least squares.
    du, dy
        Per slope entry and direction, how it moves the signals and the target, ``(e, c, width)``, ``(e, c, rows)``.

    Returns
    -------
    Block
        The residual ``r = Y - X beta`` (rows ``(sample, row)``), ``J^T J`` and ``J^T r``, and the solution with its
        derivatives, by ``dbeta = G^-1 (Z^T (dY - dX beta) + dZ^T r)`` (``G = Z^T X``) and
        ``dr = dY - dX beta - X dbeta``. The residual and ``J^T r`` are formed on the samples (the signals are
        small differences of large base signals, which their inner products would not resolve); columns are
        scaled to unit norm for conditioning, as in :func:`~flexjoint.identification._regression.lstsq_only`.
    """
    b, (e, c, rows), (width, _, p) = S.shape[1], dy.shape, A.shape
    Qss, Qsd, Qdd = Q[:b, :b], Q[:b, b:], Q[b:, b:]
    A2 = A.reshape(width * rows, p)  # rows (signal, row)
    Z2 = A2 if Az is None else Az.reshape(width * rows, p)
    UU = Mu.T @ Qss @ Mu
    Gx = A2.T @ (UU @ A.reshape(width, rows * p)).reshape(width * rows, p)  # X^T X
    G = Gx if Az is None else Z2.T @ (UU @ A.reshape(width, rows * p)).reshape(width * rows, p)  # Z^T X
    scale = np.sqrt(np.abs(np.diag(Gx))).copy()
    scale[scale == 0.0] = 1.0
    Ginv = _inverse(G / np.outer(scale, scale), symmetric=Az is None) / np.outer(scale, scale)
    beta = Ginv @ (Z2.T @ (Mu.T @ Qss @ My).ravel())
    B = A @ beta  # (width, rows): X_t beta = U_t B
    R = S @ (My - Mu @ B)  # (T, rows)
    F = dy - du @ B  # (e, c, rows): dY - dX beta, per slope entry
    UtM = ((Mu.T @ Qsd) @ F.reshape(e, c * rows)).reshape(width, c, rows).transpose(0, 2, 1).reshape(-1, c)
    DtR = D.T @ R  # (e, rows)
    back = (du.reshape(e, c * width).T @ DtR).reshape(c, width * rows)  # dU^T r, per direction
    P = UtM.T @ A2  # X^T (dY - dX beta)
    dbeta = (P if Az is None else UtM.T @ Z2) + back @ Z2
    dbeta = dbeta @ Ginv.T
    # dr = (dY - dX beta) - X dbeta: J^T J = M - P dbeta^T - dbeta P^T + dbeta X^T X dbeta^T with M the first
    # term's inner products; J^T r = (dY - dX beta)^T r - dbeta X^T r
    M = sum(F[:, :, i].T @ Qdd @ F[:, :, i] for i in range(rows))
    PD = P @ dbeta.T
    jtj = M - PD - PD.T + dbeta @ Gx @ dbeta.T
    jtr = F.transpose(1, 0, 2).reshape(c, e * rows) @ DtR.ravel()
    if Az is not None:  # X^T r = 0 for least squares only
        jtr -= dbeta @ (A2.T @ (Mu.T @ (S.T @ R)).ravel())
    return Block(R.ravel(), jtj, jtr, beta, dbeta)


def _inverse(G: FloatArray, symmetric: bool) -> FloatArray:
    """The (pseudo-)inverse of a small matrix with unit-scaled columns, singular values below ``1e-12`` of the
    largest taken as zero: a combination of the columns the data do not determine (a column not excited)."""
    if not symmetric:
        return np.asarray(np.linalg.pinv(G, rcond=1e-12), dtype=np.float64)
    lam, V = np.linalg.eigh(G)
    keep = np.abs(lam) > 1e-12 * max(float(np.max(np.abs(lam))), 1e-300)
    return np.asarray((V[:, keep] / lam[keep]) @ V[:, keep].T, dtype=np.float64)
