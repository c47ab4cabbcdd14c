"""The plant of the compiled loop: eq. 4-6 and 14 with stiction, evaluated and integrated over one period.

The numba-compiled helpers of :func:`~flexjoint.simulation.kernel.run_loop` (called from it, each compiled
once: the flags a period passes are runtime values, never literals, and only the tiny :func:`_span` is inlined;
inlining them all into the loop, with a version per literal flag, took 3 to 4 minutes to compile against 12 s,
for 4 to 7 % of a period): the
plant's derivative (:func:`_derivative`; the module doc of :mod:`.kernel` states the equations), the
compiled rigid body and the mass matrix's factor and inverse, and the integration of a control period
in RK4 steps with the stiction logic (:func:`_advance`). They read the packed parameters ``P`` and the
work rows ``W`` of the layout (:mod:`.layout`) by its slot numbers.

numba keys the cache of :func:`~flexjoint.simulation.kernel.run_loop` to the kernel's file alone, so a
change here must change :data:`~flexjoint.simulation.kernel.PLANT_FINGERPRINT` (the kernel refuses to
import otherwise: :func:`fingerprint`), which rebuilds that cache.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from .layout import (
    _W_C,
    _W_DDE,
    _W_DE,
    _W_DRIVE,
    _W_EXT,
    _W_STUCK,
    _W_TAU_E,
    _W_TAU_JM,
    _W_TAU_K,
    _W_TAU_MK,
    _W_TMP,
    _W_U,
    BLK_D,
    BLK_G_Q,
    BLK_K,
    BLK_M_INV,
    BLK_T,
    BLOCK_END,
    VEC_BIAS,
    VEC_COULOMB,
    VEC_GRAVITY_AMPLITUDE,
    VEC_LOAD,
    VEC_MOTOR_INERTIA_INV,
    VEC_Q_REF,
    VEC_SPAN_HI,
    VEC_SPAN_LO,
    VEC_VISCOUS,
)

__all__ = ["fingerprint"]


def fingerprint() -> str:
    """SHA-256 [16 hex digits] of this module's source: what the kernel's cached machine code was built from."""
    return hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]


@njit(cache=True, nogil=True)
def _cholesky(A: np.ndarray, L: np.ndarray, r: np.ndarray) -> None:  # pragma: no cover - compiled
    """The Cholesky factor ``L`` (lower) of a symmetric positive definite ``A`` (the mass matrix), and the
    reciprocals of its diagonal into ``r`` (so that the solves multiply instead of divide)."""
    n = A.shape[0]
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        L[j, j] = np.sqrt(d)
        r[j] = 1.0 / L[j, j]
        for i in range(j + 1, n):
            v = A[i, j]
            for k in range(j):
                v -= L[i, k] * L[j, k]
            L[i, j] = v * r[j]


@njit(cache=True, nogil=True)
def _cholesky_solve(A: np.ndarray, L: np.ndarray, r: np.ndarray, b: np.ndarray) -> None:  # pragma: no cover
    """``b <- A^-1 b`` for a symmetric positive definite ``A``: factored into ``L``, ``r`` (:func:`_cholesky`),
    then the two triangular solves."""
    n = A.shape[0]
    _cholesky(A, L, r)
    for i in range(n):
        v = b[i]
        for k in range(i):
            v -= L[i, k] * b[k]
        b[i] = v * r[i]
    for i in range(n - 1, -1, -1):
        v = b[i]
        for k in range(i + 1, n):
            v -= L[k, i] * b[k]
        b[i] = v * r[i]


@njit(cache=True, nogil=True)
def _inverse_into(A: np.ndarray, L: np.ndarray, r: np.ndarray, P: np.ndarray, col: int) -> None:  # pragma: no cover
    """``P[:, col:col + n] = A^-1`` for a symmetric positive definite ``A``: ``A = L L^T``, ``L`` inverted in
    place (column by column: the columns to the right still hold ``L``), then ``A^-1 = L^-T L^-1``. About
    ``n^3 / 2`` multiplications and ``n`` divisions, against ``n`` solves of :func:`_cholesky_solve`."""
    n = A.shape[0]
    _cholesky(A, L, r)
    for j in range(n):
        L[j, j] = r[j]
        for i in range(j + 1, n):
            v = L[i, j] * L[j, j]
            for k in range(j + 1, i):
                v += L[i, k] * L[k, j]
            L[i, j] = -v * r[i]
    for i in range(n):
        for j in range(i, n):
            v = 0.0
            for k in range(j, n):
                v += L[k, i] * L[k, j]
            P[i, col + j] = v
            P[j, col + i] = v


@njit(cache=True, inline="always")
def _span(SP: np.ndarray, i: int, b: int) -> tuple[int, int]:  # pragma: no cover - compiled
    """The columns ``[lo, hi)`` of block ``b`` that hold row ``i``'s nonzeros, from :func:`_spans`: a row's sum
    over them only is the sum over the whole row, term for term in the same order."""
    return SP[i, 2 * b], SP[i, 2 * b + 1]


@njit(cache=True, nogil=True)
def _spans(P: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """The blocks' column spans of ``P`` (``VEC_SPAN_LO``, ``VEC_SPAN_HI``) as integers, shape ``(n, 2 BLOCK_END)``,
    ``[lo, hi]`` of block ``b`` at ``2 b``: read once per call of the loop instead of converted at every sum."""
    n = P.shape[0]
    v0 = n * BLOCK_END
    SP = np.empty((n, 2 * BLOCK_END), dtype=np.int64)
    for i in range(n):
        for b in range(BLOCK_END):
            SP[i, 2 * b] = int(P[i, v0 + VEC_SPAN_LO + b])
            SP[i, 2 * b + 1] = int(P[i, v0 + VEC_SPAN_HI + b])
    return SP


@njit(cache=True, nogil=True)
def _rigid_body_at(x: np.ndarray, rigid_fn: Any, RB: np.ndarray, f_M: float, f_g: float) -> None:  # pragma: no cover
    """The compiled rigid body at the state ``x`` into ``RB``: ``M`` (``RB[0]``), ``dg/dq`` (``RB[1]``),
    ``h = C dq + g`` (``RB[3, 0]``) and ``g`` (``RB[4, 0]``), scaled to ``f_M M``, ``f_M C dq + f_g g`` and
    ``f_g dg/dq`` when a factor differs from 1 (a perturbed plant)."""
    n = RB.shape[1]
    rigid_fn(x[2 * n : 3 * n].ctypes.data, x[3 * n :].ctypes.data, RB[0].ctypes.data, RB[3, 0].ctypes.data,
             RB[1].ctypes.data, RB[4, 0].ctypes.data)  # fmt: skip
    if f_M != 1.0 or f_g != 1.0:
        for i in range(n):
            RB[3, 0, i] = f_M * RB[3, 0, i] + (f_g - f_M) * RB[4, 0, i]
            for j in range(n):
                RB[0, i, j] *= f_M
                RB[1, i, j] *= f_g


@njit(cache=True, nogil=True)
def _any_sine(P: np.ndarray) -> bool:  # pragma: no cover - compiled
    """Whether some joint has a ``sin(q)`` gravity (its amplitude in ``P`` is not zero): a value numba cannot
    know at compile time, so the functions taking it are compiled once."""
    v0 = P.shape[0] * BLOCK_END
    for i in range(P.shape[0]):
        if P[i, v0 + VEC_GRAVITY_AMPLITUDE] != 0.0:
            return True
    return False


@njit(cache=True, nogil=True)
def _deflection(x: np.ndarray, P: np.ndarray, SP: np.ndarray, W: np.ndarray) -> None:  # pragma: no cover - compiled
    """``W[DE] = T theta_m - q``, ``W[DDE] = T dtheta_m - dq`` (eq. 6)."""
    n = P.shape[0]
    for i in range(n):
        th = 0.0
        dth = 0.0
        lo, hi = _span(SP, i, BLK_T)
        for j in range(lo, hi):
            th += P[i, n * BLK_T + j] * x[j]
            dth += P[i, n * BLK_T + j] * x[n + j]
        W[_W_DE, i] = th - x[2 * n + i]
        W[_W_DDE, i] = dth - x[3 * n + i]


@njit(cache=True, nogil=True)
def _joint_torque(x: np.ndarray, P: np.ndarray, SP: np.ndarray, W: np.ndarray) -> None:  # pragma: no cover - compiled
    """``W[TAU_E] = K Delta + D dDelta`` (link), ``W[TAU_JM] = T^T W[TAU_E]`` (motor), and the
    elastic joint torque in motor coordinates ``W[TAU_MK] = T^T K Delta``: the ``tau_m`` of the
    load-dependent friction (eq. 14)."""
    n = P.shape[0]
    _deflection(x, P, SP, W)
    for i in range(n):
        s_k = 0.0
        s_d = 0.0
        lo, hi = _span(SP, i, BLK_K)
        for j in range(lo, hi):
            s_k += P[i, n * BLK_K + j] * W[_W_DE, j]
        lo, hi = _span(SP, i, BLK_D)
        for j in range(lo, hi):
            s_d += P[i, n * BLK_D + j] * W[_W_DDE, j]
        W[_W_TAU_K, i] = s_k
        W[_W_TAU_E, i] = s_k + s_d
    # T^T by rows of T: each motor's sum runs over i in the same ascending order
    for k in range(n):
        W[_W_TAU_JM, k] = 0.0
        W[_W_TAU_MK, k] = 0.0
    for i in range(n):
        lo, hi = _span(SP, i, BLK_T)
        for k in range(lo, hi):
            W[_W_TAU_JM, k] += P[i, n * BLK_T + k] * W[_W_TAU_E, i]
            W[_W_TAU_MK, k] += P[i, n * BLK_T + k] * W[_W_TAU_K, i]


@njit(cache=True, nogil=True)
def _drive_and_breakaway(x: np.ndarray, P: np.ndarray, SP: np.ndarray, W: np.ndarray) -> None:  # pragma: no cover
    """Per motor: ``W[DRIVE]``, the net torque apart from friction, and the breakaway level
    ``W[C] = coulomb + load |tau_m|``, ``tau_m = T^T K Delta``."""
    n = P.shape[0]
    _joint_torque(x, P, SP, W)
    v0 = n * BLOCK_END
    for k in range(n):
        W[_W_DRIVE, k] = W[_W_U, k] - W[_W_TAU_JM, k]
        W[_W_C, k] = P[k, v0 + VEC_COULOMB] + P[k, v0 + VEC_LOAD] * abs(W[_W_TAU_MK, k])


@njit(cache=True, nogil=True)
def _derivative(
    x: np.ndarray, P: np.ndarray, SP: np.ndarray, W: np.ndarray, friction: bool, dx: np.ndarray, exact: bool,
    rigid_fn: Any, RB: np.ndarray, f_M: float, f_g: float, sine: bool, torques_ready: bool,
) -> None:  # pragma: no cover - compiled
    """``dx = f(x)`` of the plant (module doc) for the command ``W[U]`` and torque ``W[EXT]``; with ``exact``
    the link side from the compiled rigid body at ``x`` itself (factors ``f_M``, ``f_g``:
    :func:`_rigid_body_at`): ``M(q) qdd = K Delta + D dDelta + tau_ext - h``. ``sine``: some joint has a
    ``sin(q)`` gravity (a constant-inertia model; the others' amplitudes are zero, and the sines are skipped).
    ``torques_ready``: ``W`` holds the joint torques at ``x`` already (:func:`_joint_torque`)."""
    n = P.shape[0]
    v0 = n * BLOCK_END
    if not torques_ready:
        _joint_torque(x, P, SP, W)
    for k in range(n):
        dx[k] = x[n + k]
        if W[_W_STUCK, k] > 0.0:
            dx[n + k] = 0.0
            continue
        drive = W[_W_U, k] - W[_W_TAU_JM, k]
        f = 0.0
        if friction:
            c = P[k, v0 + VEC_COULOMB] + P[k, v0 + VEC_LOAD] * abs(W[_W_TAU_MK, k])  # load term on tau_m = T^T tau
            v = x[n + k]
            if v > 0.0:
                f = c + P[k, v0 + VEC_VISCOUS] * v
            elif v < 0.0:
                f = -c + P[k, v0 + VEC_VISCOUS] * v
            elif drive > 0.0:  # just broken away: kinetic friction against the drive
                f = c
            elif drive < 0.0:
                f = -c
        dx[n + k] = (drive - f) * P[k, v0 + VEC_MOTOR_INERTIA_INV]
    if exact:
        _rigid_body_at(x, rigid_fn, RB, f_M, f_g)
        for i in range(n):
            RB[3, 1, i] = W[_W_TAU_E, i] + W[_W_EXT, i] - RB[3, 0, i]
            dx[2 * n + i] = x[3 * n + i]
        _cholesky_solve(RB[0], RB[2], RB[4, 1], RB[3, 1])
        for i in range(n):
            dx[3 * n + i] = RB[3, 1, i]
        return
    for i in range(n):
        s_g = 0.0
        lo, hi = _span(SP, i, BLK_G_Q)
        for j in range(lo, hi):
            s_g += P[i, n * BLK_G_Q + j] * (x[2 * n + j] - P[j, v0 + VEC_Q_REF])
        tau_link = W[_W_TAU_E, i]
        if sine:  # in the order of the equation: the sum is the same to the last bit either way
            tau_link -= P[i, v0 + VEC_GRAVITY_AMPLITUDE] * np.sin(x[2 * n + i])
        W[_W_TMP, i] = tau_link + W[_W_EXT, i] - P[i, v0 + VEC_BIAS] - s_g
    for i in range(n):
        s = 0.0
        lo, hi = _span(SP, i, BLK_M_INV)
        for j in range(lo, hi):
            s += P[i, n * BLK_M_INV + j] * W[_W_TMP, j]
        dx[2 * n + i] = x[3 * n + i]
        dx[3 * n + i] = s


@njit(cache=True, nogil=True)
def _start_step(
    x: np.ndarray, P: np.ndarray, SP: np.ndarray, W: np.ndarray, friction: bool, k1: np.ndarray, exact: bool,
    rigid_fn: Any, RB: np.ndarray, f_M: float, f_g: float, sine: bool,
) -> None:  # pragma: no cover - compiled
    """An RK4 step's start at ``x``, the torques and breakaway levels in ``W`` (:func:`_drive_and_breakaway`):
    the stuck motors whose drive exceeds their breakaway level break away, and ``k1 = f(x)``."""
    n = P.shape[0]
    if friction:
        for i in range(n):
            if W[_W_STUCK, i] > 0.0 and abs(W[_W_DRIVE, i]) > W[_W_C, i]:
                W[_W_STUCK, i] = 0.0
    _derivative(x, P, SP, W, friction, k1, exact, rigid_fn, RB, f_M, f_g, sine, True)


@njit(cache=True, nogil=True)
def _advance(
    x: np.ndarray, P: np.ndarray, SP: np.ndarray, W: np.ndarray, B: np.ndarray, friction: bool, exact: bool,
    rigid_fn: Any, RB: np.ndarray, f_M: float, f_g: float, sine: bool, dt: float, steps: int, eps: float,
    detect: bool,
) -> bool:  # pragma: no cover - compiled
    """Integrate the plant over one control period ``dt`` [s] in ``steps`` RK4 steps with the stiction logic
    (module doc), the command ``W[U]`` held; the rows ``B[0:5]`` are the stages' scratch, ``SP`` the blocks'
    spans (:func:`_spans`). The first step's breakaway check is made and its first stage is in ``B[0]``
    (:func:`_start_step`).

    With ``detect``, stop at the first friction switch instead of taking it (a slipping motor whose velocity
    crosses zero or enters the stick band, or a stuck motor whose drive ends above its breakaway level) and
    return True: the caller integrates the period again at the full resolution. Returns False otherwise."""
    n = P.shape[0]
    h = dt / steps
    k1, k2, k3, k4, xs = B[0], B[1], B[2], B[3], B[4]
    for step in range(steps):
        if step > 0:
            _drive_and_breakaway(x, P, SP, W)
            _start_step(x, P, SP, W, friction, k1, exact, rigid_fn, RB, f_M, f_g, sine)
        for i in range(4 * n):
            xs[i] = x[i] + 0.5 * h * k1[i]
        _derivative(xs, P, SP, W, friction, k2, exact, rigid_fn, RB, f_M, f_g, sine, False)
        for i in range(4 * n):
            xs[i] = x[i] + 0.5 * h * k2[i]
        _derivative(xs, P, SP, W, friction, k3, exact, rigid_fn, RB, f_M, f_g, sine, False)
        for i in range(4 * n):
            xs[i] = x[i] + h * k3[i]
        _derivative(xs, P, SP, W, friction, k4, exact, rigid_fn, RB, f_M, f_g, sine, False)
        for i in range(n):
            xs[i] = x[n + i]  # velocities before the step
        for j in range(4 * n):
            x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        if not friction:
            continue
        for i in range(n):
            if W[_W_STUCK, i] > 0.0:
                continue
            prev, v = xs[i], x[n + i]
            if (prev > 0.0 and v <= 0.0) or (prev < 0.0 and v >= 0.0) or abs(v) <= eps:
                if detect:
                    return True
                x[n + i] = 0.0
                _drive_and_breakaway(x, P, SP, W)
                if abs(W[_W_DRIVE, i]) <= W[_W_C, i]:
                    W[_W_STUCK, i] = 1.0
                else:
                    x[n + i] = v
    if detect and friction:
        for i in range(n):
            if W[_W_STUCK, i] > 0.0:
                _drive_and_breakaway(x, P, SP, W)
                for j in range(n):
                    if W[_W_STUCK, j] > 0.0 and abs(W[_W_DRIVE, j]) > W[_W_C, j]:
                        return True
                break
    return False
