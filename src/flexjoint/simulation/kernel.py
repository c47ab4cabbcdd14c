"""The compiled inner loop: plant (eq. 4-6, 14), sampled controller, sensors, observer.

Everything here is numba-compiled and allocation-free inside the loop; the
readable description of what it does is in :mod:`flexjoint.simulation.simulate`.
All arrays are float64, ``n`` joints.

Plant state ``x = [theta_m, dtheta_m, q, dq]`` (motor side in motor coordinates,
link side in link coordinates), shape ``(4n,)``; the controller's view
``y = [theta_m, dtheta_m, tau, dtau]`` (measured or estimated), shape ``(4n,)``::

    J_m thdd_m = u_m - T^T (K Delta + D dDelta) - tau_fric_m          (eq. 4)
    M qdd      = K Delta + D dDelta - g(q) + tau_ext                  (eq. 5, constant M)
    Delta      = T theta_m - q                                        (eq. 6)

Stiction: each motor is either slipping or stuck. A stuck motor has zero velocity
and acceleration, the friction balancing its drive torque; it breaks away when
``|drive| > coulomb + load |tau_m|``, and then starts against kinetic friction of the
sign of the drive. A slipping motor sticks when, after an integration step, its
velocity has crossed zero or lies inside the stick band ``|dtheta_m| <= stick_velocity``
while its drive is below the breakaway level; its velocity is then set to zero.
This is the Karnopp idea with the switch at integration-step resolution: no
chattering around zero velocity and no step-size collapse.

The inputs and outputs are seven arrays in a named layout, packed and read in one place
(:mod:`.layout`; its public names and every slot the compiled code reads are importable
from here too): ``P`` the parameters, ``CF`` the
scalar settings, ``IN`` the series per period, ``REC`` the records, and ``W``, ``S``, ``B``
the work rows, the controller's memory and scratch, kept between calls.

Link side: ``qdd = M^-1 (K Delta + D dDelta + tau_ext - a sin(q) - b - G_q (q - q_ref))``.
For a constant-inertia model ``b = 0``, ``G_q = 0``. For a configuration-dependent one
the caller evaluates ``M^-1``, ``b = C dq + g`` and ``G_q = dg/dq`` at the start of each
control period and holds them over it (gravity linearised about ``q_ref``): the rigid
body moves slowly against a 3 kHz period, the elastic joints are integrated exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from . import layout
from .layout import (
    _S_DTAU,
    _S_INTEG,
    _S_P0,
    _S_PREV_TAU,
    _S_PREV_TH,
    _S_R,
    _S_VEL,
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
    BLK_GAIN,
    BLK_JOINT_TORQUE_MODEL,
    BLK_K,
    BLK_M_INV,
    BLK_T,
    BLOCK_END,
    BLOCKS,
    CF_DERIVATIVE_FILTER_COEFFICIENT,
    CF_DT,
    CF_END,
    CF_EXTERNAL_CONTROLLER,
    CF_FRICTION,
    CF_GRAVITY_SCALE,
    CF_IDEAL_DERIVATIVES,
    CF_INERTIA_SCALE,
    CF_OBSERVER_BANDWIDTH,
    CF_RIGID_BODY_MODE,
    CF_RIGID_BODY_PER_PERIOD,
    CF_STICK_VELOCITY,
    CF_SUBSTEPS,
    CONTROLLER_SIGNATURE,
    IN_END,
    IN_FRICTION_FEEDFORWARD,
    IN_TAU_EXT,
    IN_TORQUE_NOISE,
    IN_U0,
    RB_COMPILED_EXACT,
    RB_COMPILED_PERIOD,
    RB_HELD,
    REC_END,
    REC_FRICTION_ESTIMATE_M,
    REC_STUCK,
    REC_TAU_FRIC_M,
    REC_THETA_M,
    REC_THETA_M_MEASURED,
    REC_U_M,
    RECORDS,
    RIGID_BODY_SIGNATURE,
    SERIES,
    SETTINGS,
    VEC_BIAS,
    VEC_COULOMB,
    VEC_ENCODER_RESOLUTION,
    VEC_GRAVITY_AMPLITUDE,
    VEC_LOAD,
    VEC_MOTOR_INERTIA,
    VEC_MOTOR_INERTIA_INV,
    VEC_Q_REF,
    VEC_SPAN_HI,
    VEC_SPAN_LO,
    VEC_TORQUE_LIMIT,
    VEC_VISCOUS,
    VECTOR_END,
    VECTORS,
    KernelData,
    controller_function,
    fingerprint,
    pack,
    records,
    rigid_body_function,
    unpack,
)

__all__ = ["BLOCKS", "BLOCK_END", "CF_END", "CONTROLLER_SIGNATURE", "IN_END", "LAYOUT_FINGERPRINT",
           "RB_COMPILED_EXACT", "RB_COMPILED_PERIOD", "RB_HELD", "RECORDS", "REC_END", "RIGID_BODY_SIGNATURE",
           "SERIES", "SETTINGS", "VECTORS", "VECTOR_END", "KernelData", "controller_function", "fast_entry",
           "fingerprint", "pack", "records", "rigid_body_function", "run", "run_loop", "unpack"]  # fmt: skip

#: The :func:`~.layout.fingerprint` of the layout the compiled code below reads. numba freezes the slot
#: numbers into the machine code and keys its cache to this file alone: a change of the layout must
#: change this line too (then the cache of this file is rebuilt); the import refuses a mismatch.
LAYOUT_FINGERPRINT = "eefb3bd119657f81"
if layout.fingerprint() != LAYOUT_FINGERPRINT:  # pragma: no cover - a layout changed without the kernel
    raise ImportError(
        f"flexjoint.simulation.kernel reads the layout {LAYOUT_FINGERPRINT}, flexjoint.simulation.layout is "
        f"{layout.fingerprint()}: set LAYOUT_FINGERPRINT to it once the compiled code reads the new slots"
    )


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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
def _span(P: np.ndarray, i: int, b: int) -> tuple[int, int]:  # pragma: no cover - compiled
    """The columns ``[lo, hi)`` of block ``b`` that hold row ``i``'s nonzeros (``VEC_SPAN_LO``, ``VEC_SPAN_HI``):
    a row's sum over them only is the sum over the whole row, term for term in the same order."""
    v0 = P.shape[0] * BLOCK_END
    return int(P[i, v0 + VEC_SPAN_LO + b]), int(P[i, v0 + VEC_SPAN_HI + b])


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def _deflection(x: np.ndarray, P: np.ndarray, W: np.ndarray) -> None:  # pragma: no cover - compiled
    """``W[DE] = T theta_m - q``, ``W[DDE] = T dtheta_m - dq`` (eq. 6)."""
    n = P.shape[0]
    for i in range(n):
        th = 0.0
        dth = 0.0
        lo, hi = _span(P, i, BLK_T)
        for j in range(lo, hi):
            th += P[i, n * BLK_T + j] * x[j]
            dth += P[i, n * BLK_T + j] * x[n + j]
        W[_W_DE, i] = th - x[2 * n + i]
        W[_W_DDE, i] = dth - x[3 * n + i]


@njit(cache=True, inline="always")
def _joint_torque(x: np.ndarray, P: np.ndarray, W: np.ndarray) -> None:  # pragma: no cover - compiled
    """``W[TAU_E] = K Delta + D dDelta`` (link), ``W[TAU_JM] = T^T W[TAU_E]`` (motor), and the
    elastic joint torque in motor coordinates ``W[TAU_MK] = T^T K Delta``: the ``tau_m`` of the
    load-dependent friction (eq. 14)."""
    n = P.shape[0]
    _deflection(x, P, W)
    for i in range(n):
        s_k = 0.0
        s_d = 0.0
        lo, hi = _span(P, i, BLK_K)
        for j in range(lo, hi):
            s_k += P[i, n * BLK_K + j] * W[_W_DE, j]
        lo, hi = _span(P, i, BLK_D)
        for j in range(lo, hi):
            s_d += P[i, n * BLK_D + j] * W[_W_DDE, j]
        W[_W_TAU_K, i] = s_k
        W[_W_TAU_E, i] = s_k + s_d
    # T^T by rows of T: each motor's sum runs over i in the same ascending order
    for k in range(n):
        W[_W_TAU_JM, k] = 0.0
        W[_W_TAU_MK, k] = 0.0
    for i in range(n):
        lo, hi = _span(P, i, BLK_T)
        for k in range(lo, hi):
            W[_W_TAU_JM, k] += P[i, n * BLK_T + k] * W[_W_TAU_E, i]
            W[_W_TAU_MK, k] += P[i, n * BLK_T + k] * W[_W_TAU_K, i]


@njit(cache=True, inline="always")
def _drive_and_breakaway(x: np.ndarray, P: np.ndarray, W: np.ndarray) -> None:  # pragma: no cover - compiled
    """Per motor: ``W[DRIVE]``, the net torque apart from friction, and the breakaway level
    ``W[C] = coulomb + load |tau_m|``, ``tau_m = T^T K Delta``."""
    n = P.shape[0]
    _joint_torque(x, P, W)
    v0 = n * BLOCK_END
    for k in range(n):
        W[_W_DRIVE, k] = W[_W_U, k] - W[_W_TAU_JM, k]
        W[_W_C, k] = P[k, v0 + VEC_COULOMB] + P[k, v0 + VEC_LOAD] * abs(W[_W_TAU_MK, k])


@njit(cache=True, inline="always")
def _derivative(
    x: np.ndarray, P: np.ndarray, W: np.ndarray, friction: bool, dx: np.ndarray, exact: bool, rigid_fn: Any,
    RB: np.ndarray, f_M: float, f_g: float, sine: bool, torques_ready: bool,
) -> None:  # pragma: no cover - compiled
    """``dx = f(x)`` of the plant (module doc) for the command ``W[U]`` and torque ``W[EXT]``; with ``exact``
    the link side from the compiled rigid body at ``x`` itself (factors ``f_M``, ``f_g``:
    :func:`_rigid_body_at`): ``M(q) qdd = K Delta + D dDelta + tau_ext - h``. ``sine``: some joint has a
    ``sin(q)`` gravity (a constant-inertia model; the others' amplitudes are zero, and the sines are skipped).
    ``torques_ready``: ``W`` holds the joint torques at ``x`` already (:func:`_joint_torque`)."""
    n = P.shape[0]
    v0 = n * BLOCK_END
    if not torques_ready:
        _joint_torque(x, P, W)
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
        lo, hi = _span(P, i, BLK_G_Q)
        for j in range(lo, hi):
            s_g += P[i, n * BLK_G_Q + j] * (x[2 * n + j] - P[j, v0 + VEC_Q_REF])
        tau_link = W[_W_TAU_E, i]
        if sine:  # in the order of the equation: the sum is the same to the last bit either way
            tau_link -= P[i, v0 + VEC_GRAVITY_AMPLITUDE] * np.sin(x[2 * n + i])
        W[_W_TMP, i] = tau_link + W[_W_EXT, i] - P[i, v0 + VEC_BIAS] - s_g
    for i in range(n):
        s = 0.0
        lo, hi = _span(P, i, BLK_M_INV)
        for j in range(lo, hi):
            s += P[i, n * BLK_M_INV + j] * W[_W_TMP, j]
        dx[2 * n + i] = x[3 * n + i]
        dx[3 * n + i] = s


@njit(cache=True, nogil=True)
def run_loop(
    x: np.ndarray,
    k_start: int,
    k_end: int,
    rb_M_inv: np.ndarray,
    rb_bias: np.ndarray,
    rb_G_q: np.ndarray,
    P: np.ndarray,
    CF: np.ndarray,
    IN: np.ndarray,
    W: np.ndarray,
    S: np.ndarray,
    B: np.ndarray,
    REC: np.ndarray,
    controller: Any,
    controller_memory: np.uint64,
    rigid_fn: Any,
    RB: np.ndarray,
) -> int:  # pragma: no cover - compiled
    """Run controller periods ``k_start .. k_end - 1``; return ``k_end``, or the period whose integration diverged.

    Per period ``k``: measure (encoder quantisation, torque noise), estimate the
    derivatives (filtered differences or ideal), observer, command
    ``u_m = gain y + u0[k] - r`` saturated at ``torque_limit``, then hold it while the
    plant is integrated over ``dt`` with ``substeps`` RK4 steps and the stiction logic.
    With ``rigid_body_per_period`` the rigid body of the period is taken first from
    ``rb_M_inv`` (only its upper triangle is read: Pinocchio fills that one),
    ``rb_bias`` ``= C dq + g`` and ``rb_G_q`` ``= dg/dq``, evaluated by the caller at the
    period's start state, and linearised about the period's ``q`` (module doc); one
    period per call then. Otherwise they are ignored and ``P`` holds the rigid body.
    Recorded at the start of each period (``REC``): the state, the command, the
    controller's view ``y``, the true friction, the observer output and the stuck
    flags. ``x``, ``W`` and ``S`` carry the run from one call to the next. With an external
    controller (``CF_EXTERNAL_CONTROLLER``) the command and friction estimate of each period come
    from ``controller(controller_memory, k, y, out)`` instead (:func:`pack`).
    """
    n = P.shape[0]
    v0 = n * BLOCK_END
    dt = CF[CF_DT]
    substeps = int(CF[CF_SUBSTEPS])
    eps = CF[CF_STICK_VELOCITY]
    friction = CF[CF_FRICTION] > 0.0
    filt = CF[CF_DERIVATIVE_FILTER_COEFFICIENT]
    ideal_derivatives = CF[CF_IDEAL_DERIVATIVES] > 0.0
    observer_bandwidth = CF[CF_OBSERVER_BANDWIDTH]
    rb_update = CF[CF_RIGID_BODY_PER_PERIOD] > 0.0
    external = CF[CF_EXTERNAL_CONTROLLER] > 0.0
    rb_mode = int(CF[CF_RIGID_BODY_MODE])
    exact = rb_mode == RB_COMPILED_EXACT
    f_M = CF[CF_INERTIA_SCALE]
    f_g = CF[CF_GRAVITY_SCALE]
    h = dt / substeps
    sine = False
    for i in range(n):
        if P[i, v0 + VEC_GRAVITY_AMPLITUDE] != 0.0:
            sine = True
    # scratch rows (no allocation per call: the 7-DOF loop calls this once per period)
    k1 = B[0]
    k2 = B[1]
    k3 = B[2]
    k4 = B[3]
    xs = B[4]
    y = B[5]
    u = B[6, :n]
    tau_true = B[7, :n]
    dtau_true = B[8, :n]
    tjm = B[9, :n]
    prev_th = S[_S_PREV_TH]
    prev_tau = S[_S_PREV_TAU]
    vel = S[_S_VEL]
    dtau = S[_S_DTAU]
    r = S[_S_R]
    integ = S[_S_INTEG]
    p0 = S[_S_P0]
    for k in range(k_start, k_end):
        if rb_update:
            for i in range(n):
                for j in range(n):
                    P[i, n * BLK_M_INV + j] = rb_M_inv[i, j] if i <= j else rb_M_inv[j, i]
                    P[i, n * BLK_G_Q + j] = rb_G_q[i, j]
                P[i, v0 + VEC_BIAS] = rb_bias[i]
                P[i, v0 + VEC_Q_REF] = x[2 * n + i]
        elif rb_mode == RB_COMPILED_PERIOD:
            # the compiled rigid body at the period's start, held over it as the per-period path does
            _rigid_body_at(x, rigid_fn, RB, f_M, f_g)
            _inverse_into(RB[0], RB[2], RB[4, 1], P, n * BLK_M_INV)
            for i in range(n):
                for j in range(n):
                    P[i, n * BLK_G_Q + j] = RB[1, i, j]
                P[i, v0 + VEC_BIAS] = RB[3, 0, i]
                P[i, v0 + VEC_Q_REF] = x[2 * n + i]
        # ---- true joint torque and rate at the sample
        _deflection(x, P, W)
        for i in range(n):
            s_t = 0.0
            s_d = 0.0
            lo, hi = _span(P, i, BLK_K)
            for j in range(lo, hi):
                s_t += P[i, n * BLK_K + j] * W[_W_DE, j]
                s_d += P[i, n * BLK_K + j] * W[_W_DDE, j]
            tau_true[i] = s_t
            dtau_true[i] = s_d
        # ---- sensors
        for i in range(n):
            th = x[i]
            enc_res = P[i, v0 + VEC_ENCODER_RESOLUTION]  # per motor
            if enc_res > 0.0:
                th = np.round(th / enc_res) * enc_res
            y[i] = th
            y[2 * n + i] = tau_true[i] + IN[IN_TORQUE_NOISE, k, i]
        # ---- derivatives
        if ideal_derivatives:
            for i in range(n):
                vel[i] = x[n + i]
                dtau[i] = dtau_true[i]
        elif k == 0:
            for i in range(n):
                vel[i] = x[n + i]
                dtau[i] = dtau_true[i]
        else:
            for i in range(n):
                vel[i] += filt * ((y[i] - prev_th[i]) / dt - vel[i])
                dtau[i] += filt * ((y[2 * n + i] - prev_tau[i]) / dt - dtau[i])
        for i in range(n):
            prev_th[i] = y[i]
            prev_tau[i] = y[2 * n + i]
            y[n + i] = vel[i]
            y[3 * n + i] = dtau[i]
        if external:
            # ---- the external controller: u_m into B[6, :n] (= u), its friction estimate -r after it
            controller(controller_memory, k, y.ctypes.data, B[6].ctypes.data)
            for i in range(n):
                r[i] = -B[6, n + i]
        else:
            # ---- control law (precomputed eq. 33 + 22 + 19)
            for i in range(n):
                s_u = IN[IN_U0, k, i]
                for c in range(4):
                    lo, hi = _span(P, i, BLK_GAIN + c)
                    for j in range(c * n + lo, c * n + hi):
                        s_u += P[i, n * BLK_GAIN + j] * y[j]
                u[i] = s_u
        # ---- momentum observer on the motor side: r -> -tau_fric
        if observer_bandwidth > 0.0 and not external:
            for i in range(n):
                s_ = 0.0
                for c in range(2):
                    lo, hi = _span(P, i, BLK_JOINT_TORQUE_MODEL + c)
                    for j in range(c * n + lo, c * n + hi):
                        s_ += P[i, n * BLK_JOINT_TORQUE_MODEL + j] * y[2 * n + j]
                tjm[i] = s_
            if k == 0:
                for i in range(n):
                    p0[i] = P[i, v0 + VEC_MOTOR_INERTIA] * vel[i]
            for i in range(n):
                r[i] = observer_bandwidth * (P[i, v0 + VEC_MOTOR_INERTIA] * vel[i] - p0[i] - integ[i])
                u[i] -= r[i]
        for i in range(n):
            limit = P[i, v0 + VEC_TORQUE_LIMIT]
            if u[i] > limit:
                u[i] = limit
            elif u[i] < -limit:
                u[i] = -limit
        if observer_bandwidth > 0.0 and not external:  # the friction feed-forward is not the observer's input
            for i in range(n):
                integ[i] += (u[i] - tjm[i] + r[i] - IN[IN_FRICTION_FEEDFORWARD, k, i]) * dt
        # ---- record
        for b in range(4):
            for i in range(n):
                REC[REC_THETA_M + b, k, i] = x[b * n + i]
                REC[REC_THETA_M_MEASURED + b, k, i] = y[b * n + i]
        for i in range(n):
            W[_W_U, i] = u[i]
            W[_W_EXT, i] = IN[IN_TAU_EXT, k, i]
        _drive_and_breakaway(x, P, W)
        for i in range(n):
            REC[REC_U_M, k, i] = u[i]
            REC[REC_FRICTION_ESTIMATE_M, k, i] = -r[i]
            REC[REC_STUCK, k, i] = W[_W_STUCK, i]
            c = W[_W_C, i]
            if not friction:
                REC[REC_TAU_FRIC_M, k, i] = 0.0
            elif W[_W_STUCK, i] > 0.0:
                REC[REC_TAU_FRIC_M, k, i] = max(-c, min(c, W[_W_DRIVE, i]))
            else:
                v = x[n + i]
                sg = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
                REC[REC_TAU_FRIC_M, k, i] = c * sg + P[i, v0 + VEC_VISCOUS] * v
        # ---- plant over one period, zero-order hold
        for step in range(substeps):
            if step > 0:  # the first step's torques at x are the record's
                _drive_and_breakaway(x, P, W)
            if friction:
                for i in range(n):
                    if W[_W_STUCK, i] > 0.0 and abs(W[_W_DRIVE, i]) > W[_W_C, i]:
                        W[_W_STUCK, i] = 0.0
            _derivative(x, P, W, friction, k1, exact, rigid_fn, RB, f_M, f_g, sine, True)
            for i in range(4 * n):
                xs[i] = x[i] + 0.5 * h * k1[i]
            _derivative(xs, P, W, friction, k2, exact, rigid_fn, RB, f_M, f_g, sine, False)
            for i in range(4 * n):
                xs[i] = x[i] + 0.5 * h * k2[i]
            _derivative(xs, P, W, friction, k3, exact, rigid_fn, RB, f_M, f_g, sine, False)
            for i in range(4 * n):
                xs[i] = x[i] + h * k3[i]
            _derivative(xs, P, W, friction, k4, exact, rigid_fn, RB, f_M, f_g, sine, False)
            for i in range(n):
                xs[i] = x[n + i]  # velocities before the step
            for j in range(4 * n):
                x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            if friction:
                for i in range(n):
                    if W[_W_STUCK, i] > 0.0:
                        continue
                    prev, v = xs[i], x[n + i]
                    if (prev > 0.0 and v <= 0.0) or (prev < 0.0 and v >= 0.0) or abs(v) <= eps:
                        x[n + i] = 0.0
                        _drive_and_breakaway(x, P, W)
                        if abs(W[_W_DRIVE, i]) <= W[_W_C, i]:
                            W[_W_STUCK, i] = 1.0
                        else:
                            x[n + i] = v
        for i in range(4 * n):
            if not np.isfinite(x[i]) or abs(x[i]) > 1e8:
                return k  # the period whose integration left the finite range
    return k_end


def run(
    x: np.ndarray,
    k_start: int,
    k_end: int,
    rigid_body: tuple[np.ndarray, np.ndarray, np.ndarray],
    data: KernelData,
) -> int:
    """:func:`run_loop` on packed data: ``run_loop(x, k_start, k_end, *rigid_body, *data)``."""
    return int(run_loop(x, k_start, k_end, *rigid_body, *data))  # type: ignore[arg-type]


def fast_entry(x: np.ndarray, rigid_body: tuple[np.ndarray, np.ndarray, np.ndarray], data: KernelData) -> Any:
    """The compiled entry point of :func:`run_loop` for these argument types, without numba's dispatch.

    The 7-DOF loop calls the kernel once per control period, and the dispatcher's type
    resolution costs several microseconds a call. Compiles (or loads) the loop for the
    types first. Falls back to the dispatcher when numba does not expose the entry point.
    """
    args = (x, 0, 0, *rigid_body, *data)
    run_loop(*args)
    try:
        sig = tuple(run_loop.typeof_pyval(v) for v in args)
        return run_loop.overloads[sig].entry_point  # type: ignore[attr-defined]
    except (KeyError, AttributeError):  # pragma: no cover - keep the dispatcher
        return run_loop
