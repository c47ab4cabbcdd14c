"""Double diagonalisation and modal analysis (lemma of Sec. III and eq. 15-16, 24 in [LeTien2007]).

For a symmetric positive definite stiffness ``K`` and mass matrix ``M`` there is an
invertible ``Q`` with ``K = Q Q^T`` and ``M = Q M_Q Q^T``, ``M_Q`` diagonal (eq. 24).
With ``x_Q = Q^T x`` the mechanical system ``f = M xdd + K x`` (eq. 15) falls apart
into the decoupled modes ``f_Q = M_Q xdd_Q + x_Q`` (eq. 16), ``f_Q = Q^-1 f``.

Construction: the Cholesky factor ``K = L L^T``, then the symmetric eigenproblem
``L^-1 M L^-T = V diag(m) V^T`` with orthogonal ``V``; ``Q = L V``. The entries of
``M_Q`` carry the unit [s^2]: mode ``j`` oscillates at ``1 / sqrt(M_Q,j)`` [rad/s]
when the motor is held.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from .._checks import FloatArray, as_matrix, check_positive_definite

__all__ = ["GroupModes", "double_diagonalize", "free_frequencies_hz", "locked_hz"]


def double_diagonalize(K: FloatArray, M: FloatArray) -> tuple[FloatArray, FloatArray]:
    r"""Return ``Q`` and the diagonal of ``M_Q`` with ``K = Q Q^T``, ``M = Q diag(M_Q) Q^T`` (eq. 24).

    Parameters
    ----------
    K
        Stiffness [N m/rad], shape ``(n, n)``, symmetric positive definite.
    M
        Mass matrix [kg m^2], shape ``(n, n)``, symmetric positive definite.

    Returns
    -------
    Q : numpy.ndarray, shape (n, n)
        Invertible, [sqrt(N m/rad)]. Column ``j`` is the mode shape of mode ``j``
        scaled to unit modal stiffness; its largest entry in magnitude is positive.
    M_Q : numpy.ndarray, shape (n,)
        Modal inertias [s^2], ascending (so the stiffest mode, the highest
        frequency, comes first).

    Raises
    ------
    NotPositiveDefiniteError
        If ``K`` or ``M`` is not symmetric positive definite.

    Notes
    -----
    With the Cholesky factor :math:`K = L L^{\mathsf T}` and the symmetric eigenproblem
    :math:`L^{-1} M L^{-\mathsf T} = V \operatorname{diag}(M_Q)\, V^{\mathsf T}` (orthonormal :math:`V`),

    .. math::

        Q = L V, \qquad K = Q Q^{\mathsf T}, \qquad M = Q \operatorname{diag}(M_Q)\, Q^{\mathsf T},

    so that in modal coordinates each mode is a single joint of unit stiffness and inertia
    :math:`M_{Q,j}`, with the natural frequency :math:`1 / (2 \pi \sqrt{M_{Q,j}})` when the motor
    is held.

    Examples
    --------
    The test-bed's coupled pair at ``q = 0``:

    >>> import numpy as np
    >>> import flexjoint as fj
    >>> robot = fj.load_model("testbed-45")
    >>> M = robot.mass_matrix(np.zeros(2))  # [kg m^2]
    >>> Q, M_Q = fj.double_diagonalize(robot.K, M)
    >>> bool(np.allclose(Q @ Q.T, robot.K) and np.allclose(Q @ np.diag(M_Q) @ Q.T, M))
    True
    >>> print(np.round(1 / (2 * np.pi * np.sqrt(M_Q)), 1))  # locked natural frequencies [Hz]
    [112.7  10. ]
    """
    K = check_positive_definite(as_matrix(K, "K"), "K")
    M = check_positive_definite(as_matrix(M, "M", K.shape[0]), "M")
    L = np.linalg.cholesky(K)
    L_inv = np.linalg.inv(L)  # small blocks: one inverse beats two triangular solves in overhead
    S = L_inv @ M @ L_inv.T  # L^-1 M L^-T
    m, V = np.linalg.eigh(0.5 * (S + S.T))
    Q = L @ V
    # a deterministic sign per mode: largest-magnitude entry positive
    idx = np.argmax(np.abs(Q), axis=0)
    signs = np.sign(Q[idx, np.arange(Q.shape[1])])
    Q = Q * signs
    return Q, m


def locked_hz(M_Q: object) -> Any:
    """Natural frequency [Hz] of a mode with the motor held, ``1 / (2 pi sqrt(M_Q))`` (eq. 16, 24).

    ``M_Q`` [s^2] is a modal inertia (a scalar or an array of them); a float for a scalar.
    """
    if isinstance(M_Q, (int, float, np.floating)):  # the design's per-mode call: plain float arithmetic
        return 1.0 / (2.0 * np.pi * float(np.sqrt(M_Q)))
    return 1.0 / (2.0 * np.pi * np.sqrt(np.asarray(M_Q, dtype=float)))


def free_frequencies_hz(K: FloatArray, J: FloatArray, M: FloatArray) -> FloatArray:
    """Resonances [Hz] of the free two-mass system of a group (motor and link both free).

    The ``2n`` degrees of freedom ``[theta, q]`` with mass ``diag(J, M)`` and the
    spring ``K`` between them have ``n`` rigid modes at 0 Hz, dropped here, and ``n``
    resonances, returned ascending, shape ``(n,)``.
    """
    n = K.shape[0]
    Kf = np.block([[K, -K], [-K, K]])
    Mf = scipy.linalg.block_diag(J, M)
    w2 = scipy.linalg.eigh(Kf, Mf, eigvals_only=True)
    w2 = np.sort(np.clip(w2, 0.0, None))[n:]
    return np.sqrt(w2) / (2.0 * np.pi)


@dataclass(frozen=True, eq=False)
class GroupModes:
    """Open-loop modal data of one joint group at one configuration.

    Attributes
    ----------
    group : int
        Index of the group in the robot.
    joints : tuple of str
        The group's joint names, in link order.
    Q : numpy.ndarray, shape (k, k)
        ``K_i = Q Q^T``, ``M_i = Q diag(M_Q) Q^T`` (eq. 24).
    M_Q : numpy.ndarray, shape (k,)
        Modal inertias [s^2], ascending.
    locked_hz : numpy.ndarray, shape (k,)
        Natural frequencies with the motors held, ``1 / (2 pi sqrt(M_Q))`` [Hz].
    free_hz : numpy.ndarray, shape (k,)
        Resonances with the motors free (motor inertia ``J_i`` included) [Hz], ascending.
    """

    group: int
    joints: tuple[str, ...]
    Q: FloatArray
    M_Q: FloatArray
    locked_hz: FloatArray
    free_hz: FloatArray
