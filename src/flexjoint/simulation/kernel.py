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
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _matvec(A: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    n, m = A.shape
    for i in range(n):
        s = 0.0
        for j in range(m):
            s += A[i, j] * x[j]
        out[i] = s


@njit(cache=True, inline="always")
def _deflection(x: np.ndarray, T: np.ndarray, de: np.ndarray, dde: np.ndarray) -> None:  # pragma: no cover
    """``de = T theta_m - q`` and ``dde = T dtheta_m - dq`` from the state (eq. 6)."""
    n = de.shape[0]
    for i in range(n):
        th = 0.0
        dth = 0.0
        for j in range(n):
            th += T[i, j] * x[j]
            dth += T[i, j] * x[n + j]
        de[i] = th - x[2 * n + i]
        dde[i] = dth - x[3 * n + i]


@njit(cache=True, inline="always")
def _joint_torque(
    x: np.ndarray,
    T: np.ndarray,
    K: np.ndarray,
    D: np.ndarray,
    de: np.ndarray,
    dde: np.ndarray,
    tau_e: np.ndarray,
    tau_jm: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """``tau_e = K Delta + D dDelta`` (link) and ``tau_jm = T^T tau_e`` (motor) from the state.

    Index arithmetic instead of slices: array views cost more than the arithmetic here.
    """
    n = de.shape[0]
    _deflection(x, T, de, dde)
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += K[i, j] * de[j] + D[i, j] * dde[j]
        tau_e[i] = s
    for k in range(n):
        s = 0.0
        for i in range(n):
            s += T[i, k] * tau_e[i]
        tau_jm[k] = s


@njit(cache=True, inline="always")
def _derivative(
    x: np.ndarray,
    u_m: np.ndarray,
    tau_ext: np.ndarray,
    stuck: np.ndarray,
    T: np.ndarray,
    K: np.ndarray,
    D: np.ndarray,
    Jm_inv: np.ndarray,
    M_inv: np.ndarray,
    a: np.ndarray,
    fc: np.ndarray,
    fv: np.ndarray,
    mu: np.ndarray,
    friction: bool,
    dx: np.ndarray,
    de: np.ndarray,
    dde: np.ndarray,
    tau_e: np.ndarray,
    tau_jm: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """``dx = f(x)`` of the plant (module doc); ``de, dde, tau_e, tau_jm`` are work arrays ``(n,)``."""
    n = a.shape[0]
    _joint_torque(x, T, K, D, de, dde, tau_e, tau_jm)
    for k in range(n):
        dx[k] = x[n + k]
        if stuck[k]:
            dx[n + k] = 0.0
            continue
        drive = u_m[k] - tau_jm[k]
        f = 0.0
        if friction:
            c = fc[k] + mu[k] * abs(tau_jm[k])  # load term on the joint torque in motor coordinates
            v = x[n + k]
            if v > 0.0:
                f = c + fv[k] * v
            elif v < 0.0:
                f = -c + fv[k] * v
            elif drive > 0.0:  # just broken away: kinetic friction against the drive
                f = c
            elif drive < 0.0:
                f = -c
        dx[n + k] = (drive - f) * Jm_inv[k]
    for i in range(n):
        de[i] = tau_e[i] - a[i] * np.sin(x[2 * n + i]) + tau_ext[i]
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += M_inv[i, j] * de[j]
        dx[2 * n + i] = x[3 * n + i]
        dx[3 * n + i] = s


@njit(cache=True, inline="always")
def _drive_and_breakaway(
    x: np.ndarray,
    u_m: np.ndarray,
    T: np.ndarray,
    K: np.ndarray,
    D: np.ndarray,
    fc: np.ndarray,
    mu: np.ndarray,
    drive: np.ndarray,
    c: np.ndarray,
    de: np.ndarray,
    dde: np.ndarray,
    tau_e: np.ndarray,
    tau_jm: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """Per motor: the net torque apart from friction, and the breakaway level ``f_c + mu |tau_m|``."""
    _joint_torque(x, T, K, D, de, dde, tau_e, tau_jm)
    for k in range(fc.shape[0]):
        drive[k] = u_m[k] - tau_jm[k]
        c[k] = fc[k] + mu[k] * abs(tau_jm[k])


@njit(cache=True)
def run_loop(
    x: np.ndarray,
    n_steps: int,
    dt: float,
    substeps: int,
    T: np.ndarray,
    K: np.ndarray,
    D: np.ndarray,
    Jm: np.ndarray,
    M_inv: np.ndarray,
    a: np.ndarray,
    fc: np.ndarray,
    fv: np.ndarray,
    mu: np.ndarray,
    eps: float,
    friction: bool,
    G: np.ndarray,
    u0: np.ndarray,
    tau_ext: np.ndarray,
    limit: np.ndarray,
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
    """Run ``n_steps`` controller periods; return the number done (less when diverged).

    Per period ``k``: measure (encoder quantisation, torque noise), estimate the
    derivatives (filtered differences or ideal), observer, command
    ``u_m = G y + u0[k] - r`` saturated at ``limit``, then hold it while the plant
    is integrated over ``dt`` with ``substeps`` RK4 steps and the stiction logic.
    ``tjm_model`` (n, 2n) maps ``[tau; dtau]`` to the joint torque in motor coordinates
    ``T^T (tau + D K^-1 dtau)`` for the observer.
    Recorded at the start of each period: the state, the command, the controller's
    view ``[theta_m, dtheta_m, tau, dtau]`` (measured/estimated), the true friction,
    the observer output and the stuck flags.
    """
    n = a.shape[0]
    h = dt / substeps
    Jm_inv = 1.0 / Jm
    stuck = np.zeros(n, dtype=np.bool_)
    k1 = np.empty(4 * n)
    k2 = np.empty(4 * n)
    k3 = np.empty(4 * n)
    k4 = np.empty(4 * n)
    xs = np.empty(4 * n)
    de = np.empty(n)
    dde = np.empty(n)
    tau_e = np.empty(n)
    tau_jm = np.empty(n)
    y = np.empty(4 * n)
    u = np.empty(n)
    drive = np.empty(n)
    c = np.empty(n)
    prev_th = np.empty(n)
    prev_tau = np.empty(n)
    vel = np.zeros(n)
    dtau = np.zeros(n)
    tau_true = np.empty(n)
    dtau_true = np.empty(n)
    r = np.zeros(n)
    integ = np.zeros(n)
    p0 = np.zeros(n)
    tjm = np.empty(n)
    ext = np.empty(n)
    for k in range(n_steps):
        # ---- true joint torque and rate at the sample
        _deflection(x, T, de, dde)
        _matvec(K, de, tau_true)
        _matvec(K, dde, dtau_true)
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
        _matvec(G, y, u)
        for i in range(n):
            u[i] += u0[k, i]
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
        _drive_and_breakaway(x, u, T, K, D, fc, mu, drive, c, de, dde, tau_e, tau_jm)
        for i in range(n):
            rec_u[k, i] = u[i]
            rec_obs[k, i] = -r[i]
            rec_stuck[k, i] = stuck[i]
            if not friction:
                rec_fric[k, i] = 0.0
            elif stuck[i]:
                rec_fric[k, i] = max(-c[i], min(c[i], drive[i]))
            else:
                v = x[n + i]
                sg = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
                rec_fric[k, i] = c[i] * sg + fv[i] * v
            ext[i] = tau_ext[k, i]
        # ---- plant over one period, zero-order hold
        for _ in range(substeps):
            if friction:
                _drive_and_breakaway(x, u, T, K, D, fc, mu, drive, c, de, dde, tau_e, tau_jm)
                for i in range(n):
                    if stuck[i] and abs(drive[i]) > c[i]:
                        stuck[i] = False
            _derivative(x, u, ext, stuck, T, K, D, Jm_inv, M_inv, a, fc, fv, mu, friction, k1, de, dde, tau_e, tau_jm)
            for i in range(4 * n):
                xs[i] = x[i] + 0.5 * h * k1[i]
            _derivative(xs, u, ext, stuck, T, K, D, Jm_inv, M_inv, a, fc, fv, mu, friction, k2, de, dde, tau_e, tau_jm)
            for i in range(4 * n):
                xs[i] = x[i] + 0.5 * h * k2[i]
            _derivative(xs, u, ext, stuck, T, K, D, Jm_inv, M_inv, a, fc, fv, mu, friction, k3, de, dde, tau_e, tau_jm)
            for i in range(4 * n):
                xs[i] = x[i] + h * k3[i]
            _derivative(xs, u, ext, stuck, T, K, D, Jm_inv, M_inv, a, fc, fv, mu, friction, k4, de, dde, tau_e, tau_jm)
            for i in range(n):
                xs[i] = x[n + i]  # velocities before the step
            for j in range(4 * n):
                x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            if friction:
                for i in range(n):
                    if stuck[i]:
                        continue
                    prev, v = xs[i], x[n + i]
                    if (prev > 0.0 and v <= 0.0) or (prev < 0.0 and v >= 0.0) or abs(v) <= eps:
                        x[n + i] = 0.0
                        _drive_and_breakaway(x, u, T, K, D, fc, mu, drive, c, de, dde, tau_e, tau_jm)
                        if abs(drive[i]) <= c[i]:
                            stuck[i] = True
                        else:
                            x[n + i] = v
        for i in range(4 * n):
            if not np.isfinite(x[i]) or abs(x[i]) > 1e8:
                return k + 1
    return n_steps
