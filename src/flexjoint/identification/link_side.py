"""Problem 2 of the identification: the link side of a constant-inertia test-bed, eq. 5 of [LeTien2007].

``tau - o = M qdd + a sin(q) - D dDelta`` on the filtered samples: ``M`` [kg m^2] symmetric,
``a`` [N m] a gravity amplitude per joint, ``D`` [N m s/rad] symmetric per group. ``D`` shows
only through ``dDelta``, which is small: it needs excitation near the resonances and long
records. ``sin(q)`` is filtered as a signal, not computed from the filtered ``q``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._checks import FloatArray
from ..model.robot import JointGroup
from ._regression import Solver, sym_pairs, sym_regressor, unpack

__all__ = ["LinkSideFit", "fit_link_side"]


@dataclass
class LinkSideFit:
    """``M``, ``a``, ``D`` (per group and as the whole matrix), the residual and the standard errors."""

    M: FloatArray  # (n, n) [kg m^2]
    a: FloatArray  # (n,) [N m]
    D: list[FloatArray]  # per group, (k, k) [N m s/rad]
    D_full: FloatArray  # (n, n) [N m s/rad], block diagonal
    residual: FloatArray  # rows (sample, joint) [N m]
    M_errors: FloatArray  # per entry of sym_pairs(n) [kg m^2]
    a_errors: FloatArray  # (n,) [N m]
    D_errors: list[FloatArray]  # per group, per entry of sym_pairs(k) [N m s/rad]


def fit_link_side(groups: Sequence[JointGroup], n: int, ddq: FloatArray, sin_q: FloatArray, dDelta: FloatArray,
                  tau: FloatArray, solve: Solver) -> LinkSideFit:  # fmt: skip
    """Eq. 5 on the filtered samples, shape ``(N, n)`` each: ``ddq`` [rad/s^2], ``sin_q``, ``dDelta``
    [rad/s] and ``tau`` [N m] with the offsets taken out."""
    mpairs = sym_pairs(n)
    cols = [sym_regressor(ddq, mpairs)]
    Xa = np.zeros((ddq.shape[0] * n, n))
    for j in range(n):
        Xa[j::n, j] = sin_q[:, j]
    cols.append(Xa)
    for g in groups:
        ix = list(g.indices)
        pairs = sym_pairs(len(ix))
        Xg = np.zeros((ddq.shape[0] * n, len(pairs)))
        sub = sym_regressor(-dDelta[:, ix], pairs)  # rows (sample, i in group)
        for r, i in enumerate(ix):
            Xg[i::n, :] = sub[r :: len(ix), :]
        cols.append(Xg)
    X = np.hstack(cols)
    beta, se = solve(X, tau.ravel(), n)
    residual = tau.ravel() - X @ beta
    nm = len(mpairs)
    M = unpack(beta[:nm], mpairs, n)
    a_grav = beta[nm : nm + n]
    D_blocks, D_errors, off = [], [], nm + n
    D_full = np.zeros((n, n))
    for g in groups:
        pairs = sym_pairs(g.size)
        Dg = unpack(beta[off : off + len(pairs)], pairs, g.size)
        D_blocks.append(Dg)
        D_errors.append(se[off : off + len(pairs)])
        D_full[np.ix_(g.indices, g.indices)] = Dg
        off += len(pairs)
    return LinkSideFit(M, a_grav, D_blocks, D_full, residual, se[:nm], se[nm : nm + n], D_errors)
