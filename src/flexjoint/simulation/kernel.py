"""The compiled inner loop: plant (eq. 4-6, 14), sampled controller, sensors, observer.

Everything here is numba-compiled and allocation-free inside the loop; the
readable description of what it does is in :mod:`flexjoint.simulation.simulate`.
All arrays are float64, ``n`` joints.

Plant state ``x = [theta_m, dtheta_m, q, dq]`` (motor side in motor coordinates,
link side in link coordinates), shape ``(4n,)``::

    J_m thdd_m = u_m - T^T (K Delta + D dDelta) - tau_fric_m          (eq. 4)
    M qdd      = K Delta + D dDelta - g(q) + tau_ext                  (eq. 5, constant M)
    Delta      = T theta_m - q                                        (eq. 6)

Stiction: each motor is either slipping or stuck. A stuck motor has zero velocity
and acceleration, the friction balancing its drive torque; it breaks away when
``|drive| > f_c + mu |tau_m|``, and then starts against kinetic friction of the sign
of the drive. A slipping motor sticks when, after an integration step, its
velocity has crossed zero or lies inside the stick band ``|dtheta_m| <= epsilon``
while its drive is below the breakaway level; its velocity is then set to zero.
This is the Karnopp idea with the switch at integration-step resolution: no
chattering around zero velocity and no step-size collapse.

Performance note: numba reference-counts every array passed to a function, even an
inlined one, and for a 2-joint robot those atomic operations cost several times
the arithmetic. The plant's helpers therefore take two packed arrays, the
parameters ``P`` and the work rows ``W`` (layouts below), instead of a dozen
separate ones; measured here, that made one plant evaluation 7x faster.

``P`` has shape ``(n, 5n + 7)``: columns
``[T | K | D | M^-1 | G_q | a, 1/J_m, f_c, f_v, mu, b, q_ref]``, see :func:`pack_parameters`.
``W`` has shape ``(_ROWS, n)``: the rows named by the ``_W_*`` constants; it carries the
stuck flags from one call to the next. ``B`` has shape ``(_B_ROWS, 4n)``: scratch.
``S`` has shape ``(_S_ROWS, n)``: the
controller's memory (derivative filters, observer), also kept between calls, so that
a run can be split into segments (progress reports, a rigid body evaluated per period).

Link side: ``qdd = M^-1 (K Delta + D dDelta + tau_ext - a sin(q) - b - G_q (q - q_ref))``.
For a constant-inertia model ``b = 0``, ``G_q = 0``. For a configuration-dependent one
the caller evaluates ``M^-1``, ``b = C dq + g`` and ``G_q = dg/dq`` at the start of each
control period and holds them over it (gravity linearised about ``q_ref``): the rigid
body moves slowly against a 3 kHz period, the elastic joints are integrated exactly.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# rows of the work array W
_W_DE, _W_DDE, _W_TAU_E, _W_TAU_JM, _W_U, _W_EXT, _W_STUCK, _W_DRIVE, _W_C, _W_TMP, _W_TAU_MK, _W_TAU_K = range(12)
_ROWS = 12
# vector columns of P after the five n x n blocks
_A, _JM_INV, _FC, _FV, _MU, _BIAS, _QREF = range(7)
# rows of the controller memory S
_S_PREV_TH, _S_PREV_TAU, _S_VEL, _S_DTAU, _S_R, _S_INTEG, _S_P0 = range(7)
_S_ROWS = 7
_B_ROWS = 10


@njit(cache=True, inline="always")
def _deflection(x: np.ndarray, P: np.ndarray, W: np.ndarray) -> None:  # pragma: no cover - compiled
    """``W[DE] = T theta_m - q``, ``W[DDE] = T dtheta_m - dq`` (eq. 6)."""
    n = P.shape[0]
    for i in range(n):
        th = 0.0
        dth = 0.0
        for j in range(n):
            th += P[i, j] * x[j]
            dth += P[i, j] * x[n + j]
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
        for j in range(n):
            s_k += P[i, n + j] * W[_W_DE, j]
            s_d += P[i, 2 * n + j] * W[_W_DDE, j]
        W[_W_TAU_K, i] = s_k
        W[_W_TAU_E, i] = s_k + s_d
    for k in range(n):
        s = 0.0
        s_k = 0.0
        for i in range(n):
            s += P[i, k] * W[_W_TAU_E, i]
            s_k += P[i, k] * W[_W_TAU_K, i]
        W[_W_TAU_JM, k] = s
        W[_W_TAU_MK, k] = s_k


@njit(cache=True, inline="always")
def _drive_and_breakaway(x: np.ndarray, P: np.ndarray, W: np.ndarray) -> None:  # pragma: no cover - compiled
    """Per motor: ``W[DRIVE]``, the net torque apart from friction, and ``W[C] = f_c + mu |tau_m|``,
    ``tau_m = T^T K Delta``."""
    n = P.shape[0]
    _joint_torque(x, P, W)
    v0 = 5 * n
    for k in range(n):
        W[_W_DRIVE, k] = W[_W_U, k] - W[_W_TAU_JM, k]
        W[_W_C, k] = P[k, v0 + _FC] + P[k, v0 + _MU] * abs(W[_W_TAU_MK, k])


@njit(cache=True, inline="always")
def _derivative(
    x: np.ndarray, P: np.ndarray, W: np.ndarray, friction: bool, dx: np.ndarray
) -> None:  # pragma: no cover - compiled
    """``dx = f(x)`` of the plant (module doc) for the command ``W[U]`` and torque ``W[EXT]``."""
    n = P.shape[0]
    v0 = 5 * n
    _joint_torque(x, P, W)
    for k in range(n):
        dx[k] = x[n + k]
        if W[_W_STUCK, k] > 0.0:
            dx[n + k] = 0.0
            continue
        drive = W[_W_U, k] - W[_W_TAU_JM, k]
        f = 0.0
        if friction:
            c = P[k, v0 + _FC] + P[k, v0 + _MU] * abs(W[_W_TAU_MK, k])  # load term on tau_m = T^T tau
            v = x[n + k]
            if v > 0.0:
                f = c + P[k, v0 + _FV] * v
            elif v < 0.0:
                f = -c + P[k, v0 + _FV] * v
            elif drive > 0.0:  # just broken away: kinetic friction against the drive
                f = c
            elif drive < 0.0:
                f = -c
        dx[n + k] = (drive - f) * P[k, v0 + _JM_INV]
    for i in range(n):
        s_g = 0.0
        for j in range(n):
            s_g += P[i, 4 * n + j] * (x[2 * n + j] - P[j, v0 + _QREF])
        W[_W_TMP, i] = W[_W_TAU_E, i] - P[i, v0 + _A] * np.sin(x[2 * n + i]) + W[_W_EXT, i] - P[i, v0 + _BIAS] - s_g
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += P[i, 3 * n + j] * W[_W_TMP, j]
        dx[2 * n + i] = x[3 * n + i]
        dx[3 * n + i] = s


def pack_parameters(
    T: np.ndarray,
    K: np.ndarray,
    D: np.ndarray,
    M_inv: np.ndarray,
    a: np.ndarray,
    Jm: np.ndarray,
    fc: np.ndarray,
    fv: np.ndarray,
    mu: np.ndarray,
) -> np.ndarray:
    """The parameter array ``P`` (module doc), with ``G_q = 0``, ``b = 0``, ``q_ref = 0``."""
    n = a.shape[0]
    P = np.zeros((n, 5 * n + 7))
    P[:, :n] = T
    P[:, n : 2 * n] = K
    P[:, 2 * n : 3 * n] = D
    P[:, 3 * n : 4 * n] = M_inv
    v0 = 5 * n
    P[:, v0 + _A] = a
    P[:, v0 + _JM_INV] = 1.0 / Jm
    P[:, v0 + _FC] = fc
    P[:, v0 + _FV] = fv
    P[:, v0 + _MU] = mu
    return P  # fmt: skip


@njit(cache=True)
def run_loop(
    x: np.ndarray,
    k_start: int,
    k_end: int,
    rb_M_inv: np.ndarray,
    rb_bias: np.ndarray,
    rb_G_q: np.ndarray,
    rb_update: bool,
    dt: float,
    substeps: int,
    P: np.ndarray,
    W: np.ndarray,
    S: np.ndarray,
    B: np.ndarray,
    Jm: np.ndarray,
    fv: np.ndarray,
    eps: float,
    friction: bool,
    G: np.ndarray,
    u0: np.ndarray,
    tau_ext: np.ndarray,
    limit: np.ndarray,
    K: np.ndarray,
    enc_res: float,
    tau_noise: np.ndarray,
    filt_alpha: float,
    ideal_derivatives: bool,
    obs_gain: float,
    tjm_model: np.ndarray,
    rec_x: np.ndarray,
    rec_u: np.ndarray,
    rec_meas: np.ndarray,
    rec_fric: np.ndarray,
    rec_obs: np.ndarray,
    rec_stuck: np.ndarray,
) -> int:  # pragma: no cover - compiled
    """Run controller periods ``k_start .. k_end - 1``; return ``k_end``, or the period whose integration diverged.

    Per period ``k``: measure (encoder quantisation, torque noise), estimate the
    derivatives (filtered differences or ideal), observer, command
    ``u_m = G y + u0[k] - r`` saturated at ``limit``, then hold it while the plant
    is integrated over ``dt`` with ``substeps`` RK4 steps and the stiction logic.
    ``tjm_model`` (n, 2n) maps ``[tau; dtau]`` to the joint torque in motor coordinates
    ``T^T (tau + D K^-1 dtau)`` for the observer.
    With ``rb_update`` the rigid body of the period is taken first from ``rb_M_inv``
    (only its upper triangle is read: Pinocchio fills that one), ``rb_bias`` ``= C dq + g``
    and ``rb_G_q`` ``= dg/dq``, evaluated by the caller at the period's start state, and
    linearised about the period's ``q`` (module doc); one period per call then.
    Otherwise they are ignored and ``P`` holds the rigid body.
    Recorded at the start of each period: the state, the command, the controller's
    view ``[theta_m, dtheta_m, tau, dtau]`` (measured/estimated), the true friction,
    the observer output and the stuck flags. ``x``, ``W`` and ``S`` carry the run
    from one call to the next.
    """
    n = P.shape[0]
    h = dt / substeps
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
                    P[i, 3 * n + j] = rb_M_inv[i, j] if i <= j else rb_M_inv[j, i]
                    P[i, 4 * n + j] = rb_G_q[i, j]
                P[i, 5 * n + _BIAS] = rb_bias[i]
                P[i, 5 * n + _QREF] = x[2 * n + i]
        # ---- true joint torque and rate at the sample
        _deflection(x, P, W)
        for i in range(n):
            s_t = 0.0
            s_d = 0.0
            for j in range(n):
                s_t += K[i, j] * W[_W_DE, j]
                s_d += K[i, j] * W[_W_DDE, j]
            tau_true[i] = s_t
            dtau_true[i] = s_d
        # ---- sensors
        for i in range(n):
            th = x[i]
            if enc_res > 0.0:
                th = np.round(th / enc_res) * enc_res
            y[i] = th
            y[2 * n + i] = tau_true[i] + tau_noise[k, i]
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
                vel[i] += filt_alpha * ((y[i] - prev_th[i]) / dt - vel[i])
                dtau[i] += filt_alpha * ((y[2 * n + i] - prev_tau[i]) / dt - dtau[i])
        for i in range(n):
            prev_th[i] = y[i]
            prev_tau[i] = y[2 * n + i]
            y[n + i] = vel[i]
            y[3 * n + i] = dtau[i]
        # ---- control law (precomputed eq. 33 + 22 + 19)
        for i in range(n):
            s_u = u0[k, i]
            for j in range(4 * n):
                s_u += G[i, j] * y[j]
            u[i] = s_u
        # ---- momentum observer on the motor side: r -> -tau_fric
        if obs_gain > 0.0:
            for i in range(n):
                s_ = 0.0
                for j in range(2 * n):
                    s_ += tjm_model[i, j] * y[2 * n + j]
                tjm[i] = s_
            if k == 0:
                for i in range(n):
                    p0[i] = Jm[i] * vel[i]
            for i in range(n):
                r[i] = obs_gain * (Jm[i] * vel[i] - p0[i] - integ[i])
                u[i] -= r[i]
        for i in range(n):
            if u[i] > limit[i]:
                u[i] = limit[i]
            elif u[i] < -limit[i]:
                u[i] = -limit[i]
        if obs_gain > 0.0:
            for i in range(n):
                integ[i] += (u[i] - tjm[i] + r[i]) * dt
        # ---- record
        for i in range(4 * n):
            rec_x[k, i] = x[i]
            rec_meas[k, i] = y[i]
        for i in range(n):
            W[_W_U, i] = u[i]
            W[_W_EXT, i] = tau_ext[k, i]
        _drive_and_breakaway(x, P, W)
        for i in range(n):
            rec_u[k, i] = u[i]
            rec_obs[k, i] = -r[i]
            rec_stuck[k, i] = W[_W_STUCK, i]
            c = W[_W_C, i]
            if not friction:
                rec_fric[k, i] = 0.0
            elif W[_W_STUCK, i] > 0.0:
                rec_fric[k, i] = max(-c, min(c, W[_W_DRIVE, i]))
            else:
                v = x[n + i]
                sg = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
                rec_fric[k, i] = c * sg + fv[i] * v
        # ---- plant over one period, zero-order hold
        for _ in range(substeps):
            if friction:
                _drive_and_breakaway(x, P, W)
                for i in range(n):
                    if W[_W_STUCK, i] > 0.0 and abs(W[_W_DRIVE, i]) > W[_W_C, i]:
                        W[_W_STUCK, i] = 0.0
            _derivative(x, P, W, friction, k1)
            for i in range(4 * n):
                xs[i] = x[i] + 0.5 * h * k1[i]
            _derivative(xs, P, W, friction, k2)
            for i in range(4 * n):
                xs[i] = x[i] + 0.5 * h * k2[i]
            _derivative(xs, P, W, friction, k3)
            for i in range(4 * n):
                xs[i] = x[i] + h * k3[i]
            _derivative(xs, P, W, friction, k4)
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
