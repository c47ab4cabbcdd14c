"""Problem 2 of the identification: the link side, eq. 5 of [LeTien2007].

A constant-inertia test-bed (:func:`fit_link_side`): ``tau - o = M qdd + a sin(q) - D dDelta`` on the
filtered samples: ``M`` [kg m^2] symmetric, ``a`` [N m] a gravity amplitude per joint, ``D``
[N m s/rad] symmetric per group. ``sin(q)`` is filtered as a signal, not computed from the
filtered ``q``.

An arm with its URDF (:func:`fit_link_damping`): the rigid body is known, so
``tau - o - (M(q) qdd + C(q, dq) dq + g(q)) = -D dDelta`` leaves ``D`` alone to fit (the
rigid-body torque computed by the recursive Newton-Euler algorithm on the filtered ``q`` and
its derivatives).

``D`` shows only through ``dDelta``, which is small: it needs excitation near the resonances and
long records.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._checks import FloatArray
from ..model.robot import JointGroup
from ._regression import Solver, solve_rows, sym_pairs, sym_regressor, unpack

__all__ = ["PAYLOAD_ROUNDS", "LinkSideFit", "damping_regressor", "fit_link_damping", "fit_link_side", "link_regressor",
           "point_mass_moments"]


@dataclass
class LinkSideFit:
    """``M``, ``a``, ``D`` (per group and as the whole matrix), the residual and the standard errors."""

    M: FloatArray | None  # (n, n) [kg m^2]; None: the URDF's
    a: FloatArray | None  # (n,) [N m]; None: the URDF's
    D: list[FloatArray]  # per group, (k, k) [N m s/rad]
    D_full: FloatArray  # (n, n) [N m s/rad], block diagonal
    residual: FloatArray  # rows (sample, joint) [N m]
    M_errors: FloatArray | None  # per entry of sym_pairs(n) [kg m^2]
    a_errors: FloatArray | None  # (n,) [N m]
    D_errors: list[FloatArray]  # per group, per entry of sym_pairs(k) [N m s/rad]
    payload: FloatArray | None = None  # (4,): a payload's mass [kg] and first moments [kg m] on the last link
    payload_errors: FloatArray | None = None  # (4,)


def fit_link_side(groups: Sequence[JointGroup], n: int, ddq: FloatArray, sin_q: FloatArray, dDelta: FloatArray,
                  tau: FloatArray, solve: Solver) -> LinkSideFit:  # fmt: skip
    """Eq. 5 on the filtered samples, shape ``(N, n)`` each: ``ddq`` [rad/s^2], ``sin_q``, ``dDelta``
    [rad/s] and ``tau`` [N m] with the offsets taken out."""
    mpairs = sym_pairs(n)
    beta, se, residual = solve_rows(lambda sl: link_regressor(groups, n, ddq[sl], sin_q[sl], dDelta[sl]),
                                    tau.ravel(), ddq.shape[0], n, solve)  # fmt: skip
    nm = len(mpairs)
    M = unpack(beta[:nm], mpairs, n)
    a_grav = beta[nm : nm + n]
    D_blocks, D_errors, D_full = _damping(groups, n, beta, se, nm + n)
    return LinkSideFit(M, a_grav, D_blocks, D_full, residual, se[:nm], se[nm : nm + n], D_errors)


#: Refits of the payload with the second moments of a point mass at its estimated centre of mass: they follow
#: ``m`` and ``m c`` (:func:`point_mass_moments`), a small correction, settled to 1e-4 in two rounds.
PAYLOAD_ROUNDS = 3


def point_mass_moments(payload: FloatArray) -> FloatArray:
    """The second moments [kg m^2] about the last link's joint frame of a point mass ``m`` [kg] at ``c`` [m],
    ``m (|c|^2 E - c c^T)``, from ``payload = (m, m c_x, m c_y, m c_z)``, shape ``(6,)`` in Pinocchio's order
    ``xx, xy, yy, xz, yz, zz``; zeros for ``m <= 0``. Leaving them out biased the estimate: a 0.5 kg payload 0.16 m
    along the last link's z came out with ``m c_z`` 6.6 % high (7 standard errors) on medical-7dof."""
    m, h = float(payload[0]), np.asarray(payload[1:4], dtype=float)
    if not m > 0.0:
        return np.zeros(6)
    S = (float(h @ h) * np.eye(3) - np.outer(h, h)) / m
    return np.array([S[0, 0], S[0, 1], S[1, 1], S[0, 2], S[1, 2], S[2, 2]])


def fit_link_damping(groups: Sequence[JointGroup], n: int, dDelta: FloatArray, tau_rest: FloatArray,
                     solve: Solver, payload: FloatArray | None = None) -> LinkSideFit:  # fmt: skip
    """``tau_rest = -D dDelta (+ Y phi)`` on the filtered samples, shape ``(N, n)`` each: ``dDelta`` [rad/s] and
    ``tau_rest`` [N m], the torques less the offsets and the URDF's rigid-body torque (module doc); with
    ``payload`` (its regressor ``Y``, rows ``(sample, joint)``, shape ``(N n, 4)``), a payload's mass and first
    moments ``phi`` on the last link too."""
    X = damping_regressor(groups, n, dDelta)
    X = X if payload is None else np.hstack([X, payload])
    beta, se = solve(X, tau_rest.ravel(), n)
    residual = tau_rest.ravel() - X @ beta
    D_blocks, D_errors, D_full = _damping(groups, n, beta, se, 0)
    extra = None if payload is None else (beta[-4:], se[-4:])
    return LinkSideFit(None, None, D_blocks, D_full, residual, None, None, D_errors,
                       *(extra if extra is not None else (None, None)))  # fmt: skip


def link_regressor(groups: Sequence[JointGroup], n: int, ddq: FloatArray, sin_q: FloatArray,
                   dDelta: FloatArray) -> FloatArray:  # fmt: skip
    """The regressor of eq. 5 for a constant-inertia test-bed, rows ``(sample, joint)``: the columns of ``M``'s
    upper triangle, a gravity amplitude per joint, then ``D``'s (:func:`damping_regressor`); ``ddq`` [rad/s^2],
    ``sin_q`` and ``dDelta`` [rad/s] shape ``(N, n)`` each. Linear in the three together."""
    nm = len(sym_pairs(n))
    nd = sum(len(sym_pairs(g.size)) for g in groups)
    X = np.zeros((ddq.shape[0] * n, nm + n + nd))  # filled in place: a long record's regressor is held once
    X[:, :nm] = sym_regressor(ddq, sym_pairs(n))
    for j in range(n):
        X[j::n, nm + j] = sin_q[:, j]
    col = nm + n
    for part in _damping_columns(groups, n, dDelta):
        X[:, col : col + part.shape[1]] = part
        col += part.shape[1]
    return X


def damping_regressor(groups: Sequence[JointGroup], n: int, dDelta: FloatArray) -> FloatArray:
    """The columns of ``-D dDelta`` (``dDelta`` [rad/s], shape ``(N, n)``), per group its upper triangle; rows
    ``(sample, joint)``, shape ``(N n, sum of k (k + 1) / 2)``."""
    return np.hstack(_damping_columns(groups, n, dDelta))


def _damping_columns(groups: Sequence[JointGroup], n: int, dDelta: FloatArray) -> list[FloatArray]:
    """The regressor columns of ``-D dDelta``, per group its upper triangle; rows (sample, joint)."""
    cols = []
    for g in groups:
        ix = list(g.indices)
        pairs = sym_pairs(len(ix))
        Xg = np.zeros((dDelta.shape[0] * n, len(pairs)))
        sub = sym_regressor(-dDelta[:, ix], pairs)  # rows (sample, i in group)
        for r, i in enumerate(ix):
            Xg[i::n, :] = sub[r :: len(ix), :]
        cols.append(Xg)
    return cols


def _damping(groups: Sequence[JointGroup], n: int, beta: FloatArray, se: FloatArray,
             off: int) -> tuple[list[FloatArray], list[FloatArray], FloatArray]:  # fmt: skip
    """``D`` per group, its standard errors per group and the whole block-diagonal ``D`` from the estimates
    ``beta`` and errors ``se`` from column ``off`` on."""
    D_blocks, D_errors = [], []
    D_full = np.zeros((n, n))
    for g in groups:
        pairs = sym_pairs(g.size)
        Dg = unpack(beta[off : off + len(pairs)], pairs, g.size)
        D_blocks.append(Dg)
        D_errors.append(se[off : off + len(pairs)])
        D_full[np.ix_(g.indices, g.indices)] = Dg
        off += len(pairs)
    return D_blocks, D_errors, D_full
