"""Problem 1 of the identification: the elasticity per joint group, eq. 6 of [LeTien2007].

``tau_i = K_i Delta_i + o_i`` with ``Delta = T theta_m - q`` [rad], ``K_i`` [N m/rad] full
and symmetric (its upper triangle the unknowns) and ``o_i`` [N m] a constant offset per
torque sensor (:mod:`flexjoint.model.measurement`; it holds ``K`` times any misalignment of
the encoders' zeros too: the two cannot be told apart). It needs the joints of a group
deflected independently (both motors excited).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial

import numpy as np

from .._checks import FloatArray
from ..model.robot import JointGroup
from ._regression import Solver, solve_rows, sym_pairs, sym_regressor, unpack

__all__ = ["ElasticityFit", "elastic_residual", "elasticity_regressor", "fit_elasticity"]


@dataclass
class ElasticityFit:
    """``K_i`` per group, the offsets and, per group, the residual and the standard errors."""

    K: list[FloatArray]  # per group, (k, k) [N m/rad]
    offsets: FloatArray  # (n,) [N m], zeros when not fitted
    residuals: list[FloatArray]  # per group, rows (sample, joint of the group) [N m]
    K_errors: list[FloatArray]  # per group, per entry of sym_pairs(k) [N m/rad]
    offset_errors: list[FloatArray]  # per group, per joint [N m] (empty when not fitted)


def fit_elasticity(groups: Sequence[JointGroup], n: int, Delta: FloatArray, tau: FloatArray, fit_offsets: bool,
                   solve: Solver) -> ElasticityFit:  # fmt: skip
    """Eq. 6 per group on the (filtered) samples ``Delta`` [rad] and ``tau`` [N m], shape ``(N, n)`` each."""
    K_blocks, offsets = [], np.zeros(n)
    residuals: list[FloatArray] = []
    K_errors: list[FloatArray] = []
    offset_errors: list[FloatArray] = []
    for g in groups:
        ix = list(g.indices)
        k = len(ix)
        pairs = sym_pairs(k)
        y = tau[:, ix].ravel()
        beta, se, res = solve_rows(partial(_group_rows, Delta, ix, fit_offsets), y, Delta.shape[0], k, solve)
        residuals.append(res)
        K_blocks.append(unpack(beta[: len(pairs)], pairs, k))
        if fit_offsets:
            offsets[ix] = beta[len(pairs) :]
        K_errors.append(se[: len(pairs)])
        offset_errors.append(se[len(pairs) :])
    return ElasticityFit(K_blocks, offsets, residuals, K_errors, offset_errors)


def _group_rows(Delta: FloatArray, ix: list[int], offsets: bool, sl: slice) -> FloatArray:
    """The regressor of one group (indices ``ix``) on the samples ``sl`` of ``Delta`` [rad]."""
    return elasticity_regressor(Delta[sl][:, ix], offsets)


def elasticity_regressor(Delta: FloatArray, offsets: bool, constant: FloatArray | float = 1.0) -> FloatArray:
    """The regressor of eq. 6 for one group: rows ``(sample, joint of the group)``, the columns of ``K``'s upper
    triangle (:func:`~flexjoint.identification._regression.sym_regressor` of ``Delta`` [rad], shape ``(N, k)``),
    then with ``offsets`` one per joint holding ``constant`` (1, or one value per sample: linear in ``Delta`` and
    ``constant`` together)."""
    N, k = Delta.shape
    if not offsets:
        return sym_regressor(Delta, sym_pairs(k))
    pairs = sym_pairs(k)
    X = np.zeros((N * k, len(pairs) + k))  # filled in place: a long record's regressor is held once
    X[:, : len(pairs)] = sym_regressor(Delta, pairs)
    for i in range(k):
        X[i::k, len(pairs) + i] = constant
    return X


def elastic_residual(groups: Sequence[JointGroup], K: list[FloatArray], tau: FloatArray,
                     Delta: FloatArray) -> FloatArray:  # fmt: skip
    """``tau - K Delta`` [N m], shape ``(N, n)``: ``tau`` (offsets taken out) and ``Delta`` [rad] on the samples,
    unfiltered (what the whiteness check of :mod:`flexjoint.identification.residuals` reads)."""
    n = tau.shape[1]
    K_full = np.zeros((n, n))
    for g, Kg in zip(groups, K, strict=True):
        K_full[np.ix_(g.indices, g.indices)] = Kg
    return np.asarray(tau - Delta @ K_full.T)
