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

from . import layout, plant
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
    _W_U,
    BLK_G_Q,
    BLK_GAIN,
    BLK_JOINT_TORQUE_MODEL,
    BLK_K,
    BLK_M_INV,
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
    CF_SMOOTH_STEPS,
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
    VEC_ENCODER_RESOLUTION,
    VEC_MOTOR_INERTIA,
    VEC_Q_REF,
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
from .plant import (
    _advance,
    _any_sine,
    _deflection,
    _drive_and_breakaway,
    _inverse_into,
    _rigid_body_at,
    _span,
    _spans,
    _start_step,
)

__all__ = ["BLOCKS", "BLOCK_END", "CF_END", "CONTROLLER_SIGNATURE", "IN_END", "LAYOUT_FINGERPRINT", "PLANT_FINGERPRINT",
           "RB_COMPILED_EXACT", "RB_COMPILED_PERIOD", "RB_HELD", "RECORDS", "REC_END", "RIGID_BODY_SIGNATURE",
           "SERIES", "SETTINGS", "VECTORS", "VECTOR_END", "KernelData", "controller_function", "fast_entry",
           "fingerprint", "pack", "records", "rigid_body_function", "run", "run_loop", "unpack"]  # fmt: skip

#: The :func:`~.layout.fingerprint` of the layout the compiled code below reads. numba freezes the slot
#: numbers into the machine code and keys its cache to this file alone: a change of the layout must
#: change this line too (then the cache of this file is rebuilt); the import refuses a mismatch.
LAYOUT_FINGERPRINT = "a05693b9e7312b6a"
if layout.fingerprint() != LAYOUT_FINGERPRINT:  # pragma: no cover - a layout changed without the kernel
    raise ImportError(
        f"flexjoint.simulation.kernel reads the layout {LAYOUT_FINGERPRINT}, flexjoint.simulation.layout is "
        f"{layout.fingerprint()}: set LAYOUT_FINGERPRINT to it once the compiled code reads the new slots"
    )
#: :func:`~.plant.fingerprint` of the plant the loop links: numba's cache of :func:`run_loop` is keyed to this
#: file only, so a change of :mod:`.plant` must change this line too (which rebuilds the cache).
PLANT_FINGERPRINT = "e6eaf67f7e59cc4a"
if plant.fingerprint() != PLANT_FINGERPRINT:  # pragma: no cover - the plant changed without the kernel
    raise ImportError(
        f"flexjoint.simulation.kernel was compiled with the plant {PLANT_FINGERPRINT}, flexjoint.simulation.plant "
        f"is {plant.fingerprint()}: set PLANT_FINGERPRINT to it (numba's cache of run_loop is rebuilt then)"
    )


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
    plant is integrated over ``dt`` in RK4 steps with the stiction logic: ``substeps`` of them where a
    motor's friction switches, ``CF_SMOOTH_STEPS`` in a smooth period. A period is tried smooth unless a
    slipping motor is slow enough to stop within it (``|dtheta_m| <= stick_velocity + |ddtheta_m| dt`` at
    its start); a switch found after all (:func:`_advance`) takes the period again from its start in
    ``substeps``.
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
    smooth_steps = min(substeps, int(CF[CF_SMOOTH_STEPS]))
    SP = _spans(P)  # the blocks' column spans, as integers
    sine = _any_sine(P)
    # scratch rows (no allocation per call: the 7-DOF loop calls this once per period)
    y = B[5]
    u = B[6, :n]
    tau_true = B[7, :n]
    dtau_true = B[8, :n]
    tjm = B[9, :n]
    x0 = B[10]  # the period's start, kept while a smooth period is tried
    stuck0 = B[11, :n]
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
        _deflection(x, P, SP, W)
        for i in range(n):
            s_t = 0.0
            s_d = 0.0
            lo, hi = _span(SP, i, BLK_K)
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
                    lo, hi = _span(SP, i, BLK_GAIN + c)
                    for j in range(c * n + lo, c * n + hi):
                        s_u += P[i, n * BLK_GAIN + j] * y[j]
                u[i] = s_u
        # ---- momentum observer on the motor side: r -> -tau_fric
        if observer_bandwidth > 0.0 and not external:
            for i in range(n):
                s_ = 0.0
                for c in range(2):
                    lo, hi = _span(SP, i, BLK_JOINT_TORQUE_MODEL + c)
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
        _drive_and_breakaway(x, P, SP, W)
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
        # ---- plant over one period, zero-order hold: a smooth period in fewer steps (``smooth_steps``)
        _start_step(x, P, SP, W, friction, B[0], exact, rigid_fn, RB, f_M, f_g, sine)
        steps = smooth_steps
        if friction:
            for i in range(n):  # a slipping motor slow enough to stop or reverse within the period
                if W[_W_STUCK, i] == 0.0 and abs(x[n + i]) <= eps + abs(B[0, n + i]) * dt:
                    steps = substeps
        detect = steps < substeps  # a smooth period is tried: a friction switch in it stops it
        if detect:
            for i in range(4 * n):
                x0[i] = x[i]
            for i in range(n):
                stuck0[i] = W[_W_STUCK, i]
        # one call site with runtime flags: numba compiles _advance once, not once per literal argument
        while _advance(x, P, SP, W, B, friction, exact, rigid_fn, RB, f_M, f_g, sine, dt, steps, eps, detect):
            for i in range(4 * n):  # a motor's friction switched after all: the period again, fully resolved
                x[i] = x0[i]
            for i in range(n):
                W[_W_STUCK, i] = stuck0[i]
            steps = substeps
            detect = steps < substeps  # False, as the period's start computes it: one type, one compilation
            _drive_and_breakaway(x, P, SP, W)
            _start_step(x, P, SP, W, friction, B[0], exact, rigid_fn, RB, f_M, f_g, sine)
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
