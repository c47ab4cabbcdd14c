"""Identification of the joint parameters from test-bed data (Sec. V of [LeTien2007]).

Three linear least-squares problems, each with ordinary standard errors
``sqrt(diag(sigma^2 (X^T X)^-1))`` (``sigma^2`` the residual variance); the regressors
are the signals after one zero-phase low-pass and their central-difference
derivatives (the same linear filter for every signal, so that no signal lags
another and every linear relation of the model survives the filtering):

1. **Elasticity** per group, eq. 6: ``tau_i = K_i Delta_i + o_i`` with
   ``Delta = T theta_m - q``; ``K_i`` full and symmetric. Needs the joints of a group
   deflected independently (both motors excited).
2. **Link side** (constant-inertia test-bed), eq. 5:
   ``tau = M qdd + a sin(q) - D dDelta``; ``M`` symmetric, ``a`` per joint, ``D``
   symmetric per group. ``D`` shows only through ``dDelta``, which is small: it needs
   excitation near the resonances and long records.
3. **Motor side** per motor ``k``, eq. 4 with eq. 14 while slipping, integrated over
   short windows in which the motor slips in one direction (momentum form):
   ``J_m (v_b - v_a) = k_t int i - int y - (f_c s + mu s |tau_m|) (t_b - t_a) - f_v (theta_b - theta_a)``
   with ``y = (T^T (tau - o + D dDelta))_k`` (its damping part integrates exactly to
   ``T^T D (Delta_b - Delta_a)``) and ``s`` the sign of the velocity. It needs no
   acceleration and no filter (friction switches with the velocity's sign, which no
   filter commutes with), and windows touching the stick band are left out. The
   torque sensor gives the scale, so the torque constant ``k_t`` is identifiable.

The measurement model (:mod:`flexjoint.model.measurement`): each torque sensor has
a constant offset ``o_j``, a regressor of problem 1 (it then holds ``K`` times any
misalignment of the encoders' zeros too: the two cannot be told apart); each
measured column is ``d_s`` late against the commanded current. The delays enter
nonlinearly: they are searched by variable projection (for each trial, every
column is read ``d_s`` later by band-limited interpolation and the three linear
problems are solved), within a bound. Problems 1 and 2 see only the delays of the
columns against each other; problem 3, which holds the current, fixes them against
the current.

After the fit, the residual of problem 1 on the samples, ``tau - o - K Delta``, is
checked for whiteness (:mod:`flexjoint.identification.residuals`); a coloured
residual or a delay at its bound is a fault the model does not cover, and the
result says so and is not trustworthy.

Assumptions: the model's joints, groups and couplings ``T`` are known; ``M`` is
constant (the test-bed); measurement noise is white and small against the
excitation; the current is the commanded one, and the time reference.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.signal import butter, filtfilt

from .._checks import FloatArray
from ..errors import ValidationError
from ..model.friction import Friction
from ..model.measurement import MAX_DELAY_S, MeasurementChain, delay_columns
from ..model.rigid import RigidBody
from ..model.robot import FlexibleJointRobot, JointGroup, Motors
from ..model.uncertainty import Uncertainty
from .advice import POOR_EXCITATION, ExperimentAdvice, advise
from .data import Measurements
from .residuals import colour_ratio, excitation_band

__all__ = ["POOR_EXCITATION", "Identification", "Parameter", "check_max_delay", "identify"]

_MORE_EXCITATION = "widen the excitation band or raise its amplitude"
#: Default bound of the delays [samples].
MAX_DELAY_SAMPLES = 10.0
#: Standard error [samples] above which a delay is reported as poorly determined.
DELAY_RESOLUTION = 0.1
#: Floor of a delay's standard error [samples]: the interpolation and the motor side's approximations
#: (measured on the simulator's records: the common delay moves by up to 0.03 samples with its step,
#: whose friction switching shifts the motor side by a fraction of a step; the noise alone gives less).
DELAY_FLOOR = 0.03
#: Standard error above which an offset is poorly determined, as a share of its torque signal's standard deviation.
OFFSET_RESOLUTION = 0.01
#: In-band over out-of-band power of a residual above which it is not white (:func:`colour_ratio`).
COLOUR_LIMIT = 3.0


@dataclass(frozen=True)
class Parameter:
    """One identified parameter.

    Attributes
    ----------
    name : str
        ``K[j4,j5]``, ``J_m[1]``, ...
    value, std_error : float
        Estimate and its standard error, in ``unit``.
    unit : str
    excited : bool
        The data determine it (relative standard error below 10 %, or the estimate is
        consistent with zero and so is the truth it bounds; for an offset or a delay,
        a standard error below ``resolution``).
    resolution : float or None
        The standard error [``unit``] that determines an offset or a delay; None for the
        joint parameters, which are judged relative to their value.
    """

    name: str
    value: float
    std_error: float
    unit: str
    excited: bool
    resolution: float | None = None


@dataclass(eq=False)
class Identification:
    """Identified parameters, the identified robot (with its measurement chain) and what to watch out for."""

    parameters: list[Parameter]
    robot: FlexibleJointRobot
    warnings: list[str] = field(default_factory=list)
    #: Samples left out at each end, where the zero-phase filter starts up (and the delays shift).
    edge_samples: int = 0
    #: ``tau_j`` -> torque-sensor offset [N m] (empty when not estimated).
    offsets: dict[str, float] = field(default_factory=dict)
    #: ``theta_m_k`` / ``tau_j`` / ``q_j`` -> delay [s] against the commanded current (empty when not estimated).
    delays_s: dict[str, float] = field(default_factory=dict)
    #: False when a residual check failed or a delay reached its bound: the standard errors count noise only.
    trustworthy: bool = True
    #: ``tau_j`` -> in-band over noise-floor power of the elasticity residual (1 for white; None: not measurable).
    residual_colour: dict[str, float | None] = field(default_factory=dict)
    #: The excitation band of the data [Hz], read off the current.
    band_hz: tuple[float, float] = (0.0, 0.0)
    #: What excitation would determine the poorly excited parameters (None when every one is).
    advice: ExperimentAdvice | None = None
    #: ``tau - o - K Delta`` on the samples inside the edges [N m], shape ``(N - 2 edge, n)``: what the
    #: whiteness check looks at (:func:`~flexjoint.identification.residuals.plot_residuals`).
    elastic_residual: FloatArray | None = None
    #: The sample rate of the data [Hz].
    rate_hz: float = 0.0

    def get(self, name: str) -> Parameter:
        """A parameter by name."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise ValidationError("name", f"one of {[p.name for p in self.parameters]}", repr(name))

    def to_dict(self) -> dict[str, Any]:
        """JSON content: ``stiffness``, ``damping`` (group blocks) and per motor ``inertia``,
        ``torque_constant``, ``coulomb``, ``viscous``, ``load`` at the top level, ``offsets``
        (``tau_j`` -> N m) and ``delays_s`` (column -> s), with the rest."""
        r = self.robot
        fr = r.friction
        kt = r.motors.torque_constant
        held = r.rigid_body.constant_dynamics()  # the identified M and gravity amplitude
        return {
            "stiffness": [g.stiffness.tolist() for g in r.groups],
            "damping": [g.damping.tolist() for g in r.groups],
            "inertia": r.motors.inertia.tolist(),
            "torque_constant": None if kt is None else kt.tolist(),
            "coulomb": fr.coulomb.tolist(),
            "viscous": fr.viscous.tolist(),
            "load": fr.load.tolist(),
            "mass_matrix": None if held is None else held[0].tolist(),
            "gravity_amplitude": None if held is None else held[1].tolist(),
            "offsets": dict(self.offsets),
            "delays_s": dict(self.delays_s),
            "parameters": [
                {"name": p.name, "value": p.value, "std_error": p.std_error, "unit": p.unit, "excited": p.excited}
                for p in self.parameters
            ],
            "trustworthy": self.trustworthy,
            "residual_colour": dict(self.residual_colour),
            "excitation_band_hz": list(self.band_hz),
            "advice": None if self.advice is None else self.advice.to_dict(self.robot.name.removesuffix("-identified")),
            "warnings": self.warnings,
        }


def _derivative(x: FloatArray, dt: float, order: int) -> FloatArray:
    """First or second time derivative by fourth-order central differences (second order at the ends).

    Their error, ``(omega dt)^4 / 30`` relative, stays below 1e-6 in the band of interest;
    plain central differences would bias inertias by ``(omega dt)^2 / 3``.
    """
    out = np.empty_like(x)
    out[2:-2] = _derivative_at(x, dt, order, np.arange(2, x.shape[0] - 2))
    if order == 1:
        out[:2] = (x[1:3] - x[:2]) / dt
        out[-2:] = (x[-2:] - x[-3:-1]) / dt
    else:
        out[:2] = out[2]
        out[-2:] = out[-3]
    return out


def _correlation_time(r: FloatArray, max_lag: int = 400) -> float:
    """Integrated autocorrelation time of residuals [samples], at least 1.

    Filtered data have correlated residuals; ordinary standard errors would claim
    ``tau`` times too many independent samples, so they are scaled by ``sqrt(tau)``.
    """
    r = r - r.mean()
    v = float(r @ r)
    if v == 0.0:
        return 1.0
    tau = 1.0
    for lag in range(1, min(max_lag, r.size // 4)):
        rho = float(r[:-lag] @ r[lag:]) / v
        if rho < 0.05:
            break
        tau += 2.0 * rho
    return tau


def _lstsq(X: FloatArray, y: FloatArray, rows_per_sample: int = 1) -> tuple[FloatArray, FloatArray]:
    """Least squares with standard errors; columns scaled for conditioning.

    The errors allow for correlated residuals (:func:`_correlation_time`, per equation
    when several rows belong to one sample).
    """
    scale = np.sqrt(np.sum(X**2, axis=0))
    scale[scale == 0.0] = 1.0
    Xs = X / scale
    beta_s, *_ = np.linalg.lstsq(Xs, y, rcond=None)
    resid = y - Xs @ beta_s
    dof = max(X.shape[0] - X.shape[1], 1)
    sigma2 = float(resid @ resid) / dof
    tau = max(_correlation_time(resid[j::rows_per_sample]) for j in range(rows_per_sample))
    cov_s = tau * sigma2 * np.linalg.pinv(Xs.T @ Xs)
    return beta_s / scale, np.sqrt(np.clip(np.diag(cov_s), 0.0, None)) / scale


def _sym_pairs(k: int) -> list[tuple[int, int]]:
    return [(a, b) for a in range(k) for b in range(a, k)]


def _sym_regressor(V: FloatArray, pairs: list[tuple[int, int]]) -> FloatArray:
    """Rows ``(sample, i)`` of ``sum_j S_ij V_j`` for symmetric ``S`` parametrised by ``pairs``."""
    N, k = V.shape
    X = np.zeros((N * k, len(pairs)))
    for c, (a, b) in enumerate(pairs):
        X[a::k, c] += V[:, b]
        if a != b:
            X[b::k, c] += V[:, a]
    return X


def _unpack(values: FloatArray, pairs: list[tuple[int, int]], k: int) -> FloatArray:
    S = np.zeros((k, k))
    for v, (a, b) in zip(values, pairs, strict=True):
        S[a, b] = S[b, a] = v
    return S


def _nearest_pd(S: FloatArray, floor: float) -> FloatArray:
    w, V = np.linalg.eigh(0.5 * (S + S.T))
    return np.asarray((V * np.maximum(w, floor)) @ V.T)


class _Advance:
    """Columns of ``x`` (shape ``(N, c)``) read a fractional number of samples later: ``x(t + s dt)``.

    Band-limited (FFT) interpolation of the columns less the straight line through their
    end points, zero-padded by ``pad`` samples each side so that no end wraps onto the
    other; the first and last ``pad`` samples of a result are not data.
    """

    def __init__(self, x: FloatArray, pad: int) -> None:
        from scipy.fft import next_fast_len, rfft, rfftfreq

        N = x.shape[0]
        self.x, self.N = x, N
        self.i = np.arange(N, dtype=float)[:, None]
        self.x0, self.slope = x[0], (x[-1] - x[0]) / (N - 1)
        self.nfft = next_fast_len(N + 2 * pad, real=True)
        self.R = rfft(x - (self.x0 + self.slope * self.i), n=self.nfft, axis=0)
        self.w = 2j * np.pi * rfftfreq(self.nfft)[:, None]  # [rad per sample]
        self.last, self.out = np.zeros(x.shape[1]), x.copy()  # the shifts of the columns in ``out``

    def __call__(self, s: FloatArray) -> FloatArray:
        """The columns read ``s`` samples later, shape ``(N, c)``; only the columns whose shift changed
        since the last call are computed again (a finite-difference Jacobian moves one at a time)."""
        if not np.any(s):
            return self.x
        from scipy.fft import irfft

        for c in np.flatnonzero(s != self.last):
            col = irfft(self.R[:, c] * np.exp(self.w[:, 0] * s[c]), n=self.nfft)[: self.N]
            self.out[:, c] = col + self.x0[c] + self.slope[c] * (self.i[:, 0] + s[c])
            self.last[c] = s[c]
        return self.out.copy()


@dataclass
class _Stages:
    """Estimates and residuals of the three least-squares problems for one set of delays."""

    K: list[FloatArray]
    D: list[FloatArray]
    offsets: FloatArray  # (n,) [N m]
    M: FloatArray
    a: FloatArray
    motor: FloatArray  # (n, 5): k_t, J_m, f_c, f_v, mu
    residuals: list[FloatArray]  # per group (stage 1), stage 2, per motor (stage 3)
    errors: dict[str, FloatArray] = field(default_factory=dict)  # standard errors, when asked for
    raw_elastic: FloatArray | None = None  # (N, n) tau - o - K Delta on the samples, unfiltered


class _Problem:
    """What stays fixed while the delays are searched: the filter, the windows, the current."""

    def __init__(self, data: Measurements, robot: FlexibleJointRobot, cutoff_hz: float, min_speed: float,
                 motor_window_s: float, pad: int, offsets: bool) -> None:  # fmt: skip
        self.robot, self.n, self.rate = robot, robot.n, data.rate_hz
        self.dt = 1.0 / self.rate
        self.b, self.a = butter(4, cutoff_hz / (0.5 * self.rate))
        self.edge = _edge(self.rate, cutoff_hz, pad)  # filter start-up, and the shifted ends
        self.trim = slice(self.edge, -self.edge)
        self.cur = data.current[self.trim]
        self.fit_offsets = offsets
        self._cache: dict[str, tuple[FloatArray, FloatArray]] = {}
        self.search_step = max(1, int(self.rate / (4.0 * cutoff_hz)))
        N = data.t.shape[0]
        self.rows = np.arange(self.edge, N - self.edge)
        self.search_rows = self.rows[:: self.search_step]
        #: per motor: window starts and ends (trimmed sample indices) and the sign of the velocity
        self.window_ends = [self._windows(data, k, min_speed, motor_window_s, pad) for k in range(self.n)]
        self.c_cur = np.concatenate([np.zeros((1, self.n)), np.cumsum(self.cur, axis=0)]) * self.dt  # held per sample

    def lp(self, x: FloatArray, key: str = "") -> FloatArray:
        """The zero-phase low-pass along time; with a ``key``, the last result is kept and returned again
        while the input is the same (a finite-difference Jacobian moves one column at a time)."""
        if key:
            hit = self._cache.get(key)
            if hit is not None and np.array_equal(hit[0], x):
                return hit[1]
        y = np.asarray(filtfilt(self.b, self.a, x, axis=0))
        if key:
            self._cache[key] = (x.copy(), y)
        return y

    def _windows(self, data: Measurements, k: int, min_speed: float, window_s: float,
                 pad: int) -> tuple[np.ndarray, np.ndarray, FloatArray]:  # fmt: skip
        """Starts, ends (trimmed sample indices) and velocity signs of the windows of one-directional slip
        of motor ``k``, kept where the motor slips ``pad`` samples before and after too, so that they hold
        for every delay."""
        v = _derivative(data.theta_m[:, k], self.dt, 1)
        width = max(4, round(window_s * self.rate))
        N = v.shape[0]
        span = width + 2 * pad + 1
        ok = np.zeros(N, dtype=bool)
        for mask in ((v > min_speed), (v < -min_speed)):  # the same sign over [a - pad, a + width + pad]
            cs = np.concatenate([[0], np.cumsum(mask)])
            a = np.arange(pad, N - width - pad)
            ok[a] |= (cs[a + width + pad + 1] - cs[a - pad]) == span
        ok[: self.edge] = False
        ok[max(N - self.edge - width, 0) :] = False
        starts = np.flatnonzero(ok)
        chosen = []
        i = 0
        while i < starts.size:  # greedy, non-overlapping: the next window starts where this one ends
            chosen.append(int(starts[i]))
            i = int(np.searchsorted(starts, starts[i] + width))
        if len(chosen) < 20:
            raise ValidationError(
                f"{data.source}: theta_m_{k + 1}",
                f"motor {k + 1} slipping faster than {min_speed} rad/s for at least 20 windows of {width} samples",
                f"{len(chosen)} windows",
            )
        a0 = np.array(chosen, dtype=int)
        return a0 - self.edge, a0 + width - self.edge, np.where(v[a0] > 0, 1.0, -1.0)

    def solve(self, theta_m: FloatArray, tau_raw: FloatArray, q_raw: FloatArray, errors: bool) -> _Stages:
        """The three problems of the module doc on (delay-corrected) samples, shape ``(N, n)`` each.

        Without ``errors`` (the delay search), problems 1 and 2 use every ``search_step``-th
        filtered sample: the low-pass leaves nothing between them that the rest do not hold.
        """
        robot, n, dt, T, trim = self.robot, self.n, self.dt, self.robot.T, self.trim
        solve = _lstsq if errors else _lstsq_only
        q, tau, sin_q = self.lp(q_raw, "q"), self.lp(tau_raw, "tau"), self.lp(np.sin(q_raw), "sin q")
        Delta_raw = theta_m @ T.T - q_raw
        Delta = self.lp(Delta_raw, "Delta")
        rows = self.rows if errors else self.search_rows
        ddq, dDelta = _derivative_at(q, dt, 2, rows), _derivative_at(Delta, dt, 1, rows)
        q, tau, sin_q, Delta = (x[rows] for x in (q, tau, sin_q, Delta))
        th_t, tau_r, Delta_r = (x[trim] for x in (theta_m, tau_raw, Delta_raw))
        residuals: list[FloatArray] = []
        errs: dict[str, FloatArray] = {}

        # 1. elasticity per group (eq. 6), with a constant offset per torque sensor
        K_blocks, offsets = [], np.zeros(n)
        for gi, g in enumerate(robot.groups):
            ix = list(g.indices)
            k = len(ix)
            pairs = _sym_pairs(k)
            X = _sym_regressor(Delta[:, ix], pairs)
            if self.fit_offsets:
                Xo = np.zeros((X.shape[0], k))
                for i in range(k):
                    Xo[i::k, i] = 1.0
                X = np.hstack([X, Xo])
            y = tau[:, ix].ravel()
            beta, se = solve(X, y, k)
            residuals.append(y - X @ beta)
            K_blocks.append(_unpack(beta[: len(pairs)], pairs, k))
            if self.fit_offsets:
                offsets[ix] = beta[len(pairs) :]
            errs[f"K{gi}"] = se
        tau_c = tau - offsets
        tau_rc = tau_r - offsets  # on every sample: the motor side and the residual checks

        # 2. link side: tau = M qdd + a sin(q) - D dDelta (constant inertia)
        mpairs = _sym_pairs(n)
        cols = [_sym_regressor(ddq, mpairs)]
        Xa = np.zeros((ddq.shape[0] * n, n))
        for j in range(n):
            Xa[j::n, j] = sin_q[:, j]
        cols.append(Xa)
        for g in robot.groups:
            ix = list(g.indices)
            pairs = _sym_pairs(len(ix))
            Xg = np.zeros((ddq.shape[0] * n, len(pairs)))
            sub = _sym_regressor(-dDelta[:, ix], pairs)  # rows (sample, i in group)
            for r, i in enumerate(ix):
                Xg[i::n, :] = sub[r :: len(ix), :]
            cols.append(Xg)
        X = np.hstack(cols)
        beta, se = solve(X, tau_c.ravel(), n)
        residuals.append(tau_c.ravel() - X @ beta)
        errs["link"] = se
        nm = len(mpairs)
        M = _unpack(beta[:nm], mpairs, n)
        a_grav = beta[nm : nm + n]
        D_blocks, off = [], nm + n
        D_full = np.zeros((n, n))
        for g in robot.groups:
            pairs = _sym_pairs(g.size)
            Dg = _unpack(beta[off : off + len(pairs)], pairs, g.size)
            D_blocks.append(Dg)
            D_full[np.ix_(g.indices, g.indices)] = Dg
            off += len(pairs)

        # 3. motor side, per motor, in integral (momentum) form over windows of pure slip:
        #    J_m (v_b - v_a) = k_t int(i) - int(y) - f_c s (t_b - t_a) - f_v (theta_b - theta_a) - mu s int(|tau_m|)
        #    No acceleration and no filter: friction switches with the sign of the velocity, which no
        #    filter commutes with, and a stuck motor breaks any pointwise model of friction.
        #    int(y) = int(T^T tau) + T^T D (Delta_b - Delta_a): the damping term integrates exactly
        tau_m = tau_rc @ T
        c_tau, c_abs = _cumtrapz(tau_m, dt), _cumtrapz(np.abs(tau_m), dt)
        DT = D_full.T @ T
        motor = np.zeros((n, 5))
        for k in range(n):
            a0, b0, sgn = self.window_ends[k]
            v = _derivative_at(theta_m[:, k], dt, 1, np.concatenate([a0, b0]) + self.edge)
            y_int = c_tau[b0, k] - c_tau[a0, k] + (Delta_r[b0] - Delta_r[a0]) @ DT[:, k]
            R = np.column_stack([
                y_int, self.c_cur[b0, k] - self.c_cur[a0, k], -(v[a0.size :] - v[: a0.size]), -sgn * (b0 - a0) * dt,
                -(th_t[b0, k] - th_t[a0, k]), -sgn * (c_abs[b0, k] - c_abs[a0, k]),
            ])  # fmt: skip
            beta, se = solve(R[:, 1:], R[:, 0])
            residuals.append(R[:, 0] - R[:, 1:] @ beta)
            motor[k] = beta
            errs[f"motor{k}"] = se
        st = _Stages(K_blocks, D_blocks, offsets, M, a_grav, motor, residuals, errs if errors else {})
        if errors:
            K_full = np.zeros((n, n))
            for g, Kg in zip(robot.groups, K_blocks, strict=True):
                K_full[np.ix_(g.indices, g.indices)] = Kg
            st.raw_elastic = tau_rc - Delta_r @ K_full.T
        return st


def _edge(rate_hz: float, cutoff_hz: float, pad: int) -> int:
    """Samples left out at each end: the low-pass's start-up (3 periods of the cut-off) and ``pad``."""
    return int(np.ceil(3.0 * rate_hz / cutoff_hz)) + pad


def _cumtrapz(x: FloatArray, dt: float) -> FloatArray:
    """``c[i] = int_0^{t_i} x`` by the trapezoidal rule, along the first axis of ``x``."""
    return np.concatenate([np.zeros((1, *x.shape[1:])), np.cumsum(0.5 * (x[1:] + x[:-1]), axis=0)]) * dt


def _derivative_at(x: FloatArray, dt: float, order: int, rows: FloatArray) -> FloatArray:
    """:func:`_derivative` at the interior ``rows`` only (at least 2 samples from either end)."""
    if order == 1:
        return np.asarray((-x[rows + 2] + 8.0 * x[rows + 1] - 8.0 * x[rows - 1] + x[rows - 2]) / (12.0 * dt))
    return np.asarray(
        (-x[rows + 2] + 16.0 * x[rows + 1] - 30.0 * x[rows] + 16.0 * x[rows - 1] - x[rows - 2]) / (12.0 * dt**2)
    )


def _lstsq_only(X: FloatArray, y: FloatArray, rows_per_sample: int = 1) -> tuple[FloatArray, FloatArray]:
    """:func:`_lstsq` without the standard errors, by the normal equations of the scaled columns
    (the delay search calls it many times; the final fit uses :func:`_lstsq`)."""
    G = X.T @ X
    scale = np.sqrt(np.diag(G)).copy()
    scale[scale == 0.0] = 1.0
    Gs = G / np.outer(scale, scale)
    beta_s = np.linalg.lstsq(Gs, (X.T @ y) / scale, rcond=None)[0]
    return beta_s / scale, np.zeros(X.shape[1])


def _corrected(shifters: list[_Advance], s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``theta_m``, ``tau``, ``q`` with each column read ``s`` samples later (the delays taken out);
    ``s`` in the order of :func:`~flexjoint.model.measurement.delay_columns`."""
    n = s.size // 3
    return shifters[0](s[:n]), shifters[1](s[n : 2 * n]), shifters[2](s[2 * n :])


def _search_delays(problem: _Problem, shifters: list[_Advance], bound: float) -> tuple[FloatArray, FloatArray]:
    """Delays [samples] in the order of :func:`~flexjoint.model.measurement.delay_columns` and their
    standard errors: the three problems' residuals, each block scaled by its RMS, least squares over
    the delays (variable projection: the linear parameters solved for each trial), solved again with
    the scales of the solution until they settle (at most three times)."""
    from scipy.optimize import least_squares

    def blocks(s: FloatArray) -> list[FloatArray]:
        return problem.solve(*_corrected(shifters, s), errors=False).residuals

    def rms(rs: list[FloatArray]) -> list[float]:
        return [max(float(np.sqrt(np.mean(r**2))), 1e-300) for r in rs]

    s = np.zeros(3 * problem.n)
    res: Any = None
    last = blocks(s)
    scales = rms(last)
    for _ in range(3):  # the blocks weighted by their residual's RMS at the last solution

        def fun(x: FloatArray, scales: list[float] = scales) -> FloatArray:
            return np.concatenate([r / c for r, c in zip(blocks(x), scales, strict=True)])

        # x_scale="jac": the common delay (problem 3 alone) is a far softer direction than the delays of the
        # columns against each other (problems 1 and 2); unscaled, the trust region stalls along it
        res = least_squares(fun, s, bounds=(-bound, bound), x_scale="jac", diff_step=1e-6, xtol=1e-3, ftol=1e-8)
        s = res.x
        last = blocks(s)
        new = rms(last)
        if max(abs(np.log(a / b)) for a, b in zip(new, scales, strict=True)) < 0.2:
            break
        scales = new
    J = res.jac
    resid = res.fun
    dof = max(resid.size - s.size, 1)
    sigma2 = float(resid @ resid) / dof
    tau = max(_correlation_time(r) for r in last)
    cov = tau * sigma2 * np.linalg.pinv(J.T @ J)
    return s, np.sqrt(np.clip(np.diag(cov), 0.0, None))


def check_max_delay(value: float, name: str = "max_delay_samples") -> float:
    """The bound of the delays [samples]: above 0, at most 1000; returned as a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (np.isfinite(value) and 0 < value <= 1000):
        raise ValidationError(name, "a bound between 0 and 1000 samples", repr(value))
    return float(value)


def identify(
    data: Measurements,
    robot: FlexibleJointRobot,
    *,
    cutoff_hz: float = 50.0,
    min_speed: float = 0.05,
    motor_window_s: float = 0.01,
    offsets: bool = True,
    delays: bool = True,
    max_delay_samples: float = MAX_DELAY_SAMPLES,
) -> Identification:
    """Identify ``K``, ``D``, motor inertia, torque constant, friction, ``M`` and gravity, with the
    torque-sensor offsets and the signal delays of the measurement model.

    Parameters
    ----------
    data
        Checked measurements (:func:`~flexjoint.identification.data.read_measurements`).
    robot
        The known structure (joints, groups, couplings); its numbers are starting
        knowledge only and are replaced by the identified ones.
    cutoff_hz
        Cut-off of the zero-phase low-pass (4th-order Butterworth, forward and back)
        applied to every signal before differentiation [Hz]: above the excitation band,
        below the noise.
    min_speed
        Motor samples slower than this [rad/s] are left out of the friction fit.
    motor_window_s
        Length of the integration windows of the motor-side fit [s].
    offsets
        Estimate a constant offset per torque sensor (:mod:`flexjoint.model.measurement`).
    delays
        Estimate a delay per measured column against the commanded current.
    max_delay_samples
        Bound of the delays [samples], either sign; a delay found at the bound is
        reported as a fault the measurement model does not cover.
    """
    n = robot.n
    rate = data.rate_hz
    if not (0.0 < cutoff_hz < 0.45 * rate):
        raise ValidationError(
            "cutoff_hz", f"a cut-off between 0 and {0.45 * rate:.0f} Hz (0.45 x the sample rate)", repr(cutoff_hz)
        )
    check_max_delay(max_delay_samples)
    pad = int(np.ceil(max_delay_samples)) + 8 if delays else 0
    edge = _edge(rate, cutoff_hz, pad)
    if data.t.shape[0] <= 4 * edge:
        raise ValidationError(
            "data", f"more than {4 * edge} samples for the {cutoff_hz:g} Hz filter", str(data.t.shape[0])
        )
    problem = _Problem(data, robot, cutoff_hz, min_speed, motor_window_s, pad, offsets)
    columns = delay_columns(n)
    if delays:
        shifters = [_Advance(x, pad) for x in (data.theta_m, data.tau, data.q)]
        s, s_se = _search_delays(problem, shifters, float(max_delay_samples))
        signals = _corrected(shifters, s)
    else:
        s, s_se = np.zeros(3 * n), np.zeros(3 * n)
        signals = (data.theta_m, data.tau, data.q)
    st = problem.solve(*signals, errors=True)

    params: list[Parameter] = []
    warnings: list[str] = []

    def add(name: str, v: float, se: float, unit: str, zero_ok: bool = False, tol: float | None = None) -> None:
        rel = se / abs(v) if v != 0 else np.inf
        if tol is not None:  # an absolute resolution: a delay or an offset may well be zero
            excited = bool(se <= tol)
        else:
            excited = bool(rel <= POOR_EXCITATION or (zero_ok and abs(v) <= 3.0 * se))
        if not excited:
            share = f"{100 * min(rel, 9.99):.0f} % of the value" if tol is None else f"{se:.3g} {unit}"
            warnings.append(f"{name} is poorly excited by the data (standard error {share}): {_MORE_EXCITATION}")
        params.append(Parameter(name, float(v), float(se), unit, excited, tol))

    for gi, g in enumerate(robot.groups):
        pairs = _sym_pairs(g.size)
        se = st.errors[f"K{gi}"]
        for c, (a, b) in enumerate(pairs):
            add(f"K[{g.joints[a]},{g.joints[b]}]", st.K[gi][a, b], se[c], "N m/rad", zero_ok=a != b)
    mpairs = _sym_pairs(n)
    se = st.errors["link"]
    for c, (a, b) in enumerate(mpairs):
        add(f"M[{robot.joints[a]},{robot.joints[b]}]", st.M[a, b], se[c], "kg m^2", zero_ok=a != b)
    nm = len(mpairs)
    for j in range(n):
        add(f"a[{robot.joints[j]}]", st.a[j], se[nm + j], "N m", zero_ok=True)
    off = nm + n
    for gi, g in enumerate(robot.groups):
        pairs = _sym_pairs(g.size)
        for c, (a, b) in enumerate(pairs):
            add(f"D[{g.joints[a]},{g.joints[b]}]", st.D[gi][a, b], se[off + c], "N m s/rad", zero_ok=a != b)
        off += len(pairs)
    for k in range(n):
        for c, (name, unit, z) in enumerate(
            (("torque_constant", "N m/A", False), ("J_m", "kg m^2", False), ("f_c", "N m", True),
             ("f_v", "N m s/rad", True), ("mu", "-", True))
        ):  # fmt: skip
            add(f"{name}[{k + 1}]", st.motor[k, c], st.errors[f"motor{k}"][c], unit, zero_ok=z)
    offset_map: dict[str, float] = {}
    if offsets:
        tau_std = np.std(data.tau, axis=0)
        for gi, g in enumerate(robot.groups):
            se = st.errors[f"K{gi}"][len(_sym_pairs(g.size)) :]
            for r, j in enumerate(g.indices):
                col = f"tau_{j + 1}"
                offset_map[col] = float(st.offsets[j])
                add(f"offset[{col}]", st.offsets[j], se[r], "N m", tol=OFFSET_RESOLUTION * float(tau_std[j]))
    delay_map: dict[str, float] = {}
    at_bound: list[str] = []
    if delays:
        dt = 1.0 / rate
        for c, col in enumerate(columns):
            delay_map[col] = float(s[c] * dt)
            se_c = float(np.hypot(s_se[c], DELAY_FLOOR)) * dt
            add(f"delay[{col}]", s[c] * dt, se_c, "s", tol=DELAY_RESOLUTION * dt)
            if abs(s[c]) >= 0.98 * max_delay_samples:
                at_bound.append(col)
    for col in at_bound:
        warnings.append(
            f"{col}: the delay reached its bound of {max_delay_samples:g} samples ({1e3 * max_delay_samples / rate:.3g}"
            " ms): the signal is further off in time than the measurement model allows (a larger delay, a clock "
            "fault or a dropped sample); the identified parameters are not trustworthy"
        )

    # residual check: is what tau - o - K Delta leaves on the samples white, like sensor noise?
    band = excitation_band(data.current, rate)
    colour: dict[str, float | None] = {}
    assert st.raw_elastic is not None
    for j in range(n):
        col = f"tau_{j + 1}"
        ratio = colour_ratio(st.raw_elastic[:, j], rate, band)
        colour[col] = ratio
        if ratio is not None and ratio > COLOUR_LIMIT and col not in at_bound:
            warnings.append(
                f"{col}: the residual of the elasticity fit (tau - offset - K Delta) has {ratio:.3g} times the "
                f"noise floor's power in the excitation band {band[0]:.3g}-{band[1]:.3g} Hz (white: 1, limit "
                f"{COLOUR_LIMIT:g}): the model misses something in this sensor or its group (a delay beyond the "
                "bound, a nonlinear or hysteretic stiffness, backlash, a sensor fault); the standard errors count "
                "only noise and are not trustworthy"
            )
    trustworthy = not at_bound and all(r is None or r <= COLOUR_LIMIT for r in colour.values())
    if not trustworthy:  # a model that does not fit inflates the errors too: more excitation would not help
        warnings[:] = [w.replace(_MORE_EXCITATION, "the residual checks failed: the model's mismatch, not the "
                                 "excitation, is the likely cause") for w in warnings]  # fmt: skip
    identified = _identified_robot(robot, data, st, offset_map, delay_map, warnings)
    out = Identification(params, identified, warnings, problem.edge, offset_map, delay_map, trustworthy, colour,
                         band, elastic_residual=st.raw_elastic, rate_hz=rate)  # fmt: skip
    out.advice = advise(params, band, identified, data, robot) if trustworthy else None
    return out


def _identified_robot(robot: FlexibleJointRobot, data: Measurements, st: _Stages, offsets: dict[str, float],
                      delays: dict[str, float], warnings: list[str]) -> FlexibleJointRobot:  # fmt: skip
    """The identified robot: physically admissible values (projected, with a warning, where not)."""
    n = robot.n
    groups = []
    for g, Kg, Dg in zip(robot.groups, st.K, st.D, strict=True):
        if np.linalg.eigvalsh(Kg)[0] <= 0:
            warnings.append(f"the identified K of group {list(g.joints)} is not positive definite: projected")
            Kg = _nearest_pd(Kg, 1e-6 * float(np.max(np.abs(Kg))))
        if np.linalg.eigvalsh(Dg)[0] <= 0:
            warnings.append(f"the identified D of group {list(g.joints)} is not positive definite: projected")
            Dg = _nearest_pd(Dg, 1e-6 * max(float(np.max(np.abs(Dg))), 1e-9))
        groups.append(JointGroup(g.joints, g.indices, g.coupling, Kg, Dg, g.coupling_kind))
    M = st.M
    if np.linalg.eigvalsh(M)[0] <= 0:
        warnings.append("the identified M is not positive definite: projected")
        M = _nearest_pd(M, 1e-6 * float(np.max(np.abs(M))))
    kt, inertia, fc, fv, mu = st.motor.T
    if np.any(inertia <= 0) or np.any(kt <= 0):
        raise ValidationError(
            "data", "motor data that give positive inertia and torque constant", f"J_m = {inertia}, k_t = {kt}"
        )
    friction = Friction.create(
        np.clip(fc, 0, None), np.clip(fv, 0, None), np.clip(mu, 0, None), robot.friction.stick_velocity, n=n
    )
    motors = Motors.create(inertia, kt, robot.motors.torque_limit, friction)
    bounded = {k: float(np.clip(v, -MAX_DELAY_S, MAX_DELAY_S)) for k, v in delays.items()}
    chain = MeasurementChain.create(n, offsets, bounded)
    return FlexibleJointRobot(
        f"{robot.name}-identified", robot.joints, tuple(groups), motors, RigidBody.from_constant_dynamics(M, st.a),
        f"identified from {data.source}", robot.sensors, measurement=chain,
    )  # fmt: skip


#: identified parameter name prefix -> uncertainty parameter (:mod:`flexjoint.model.uncertainty`)
_UNCERTAIN = {"K": "stiffness", "D": "damping", "J_m": "motor_inertia", "M": "link_inertia", "a": "gravity",
              "f_c": "coulomb", "f_v": "viscous"}  # fmt: skip


def uncertainty_from_identification(identification: Identification) -> Uncertainty:
    """Normal factor distributions from the standard errors: per parameter kind, ``sigma`` the largest
    relative standard error ``se / |value|`` over its entries (the diagonal ones for ``K``, ``D``, ``M``;
    entries consistent with zero, ``|value| < 3 se``, left out: a factor on them says nothing), so that
    identification feeds a robustness study directly."""
    sigmas: dict[str, float] = {}
    for p in identification.parameters:
        prefix, _, rest = p.name.partition("[")
        key = _UNCERTAIN.get(prefix)
        if key is None or not (np.isfinite(p.value) and np.isfinite(p.std_error)) or abs(p.value) < 3 * p.std_error:
            continue
        if prefix in ("K", "D", "M"):
            a, _, b = rest.rstrip("]").partition(",")
            if a != b:
                continue  # the off-diagonal entries: the factor scales the whole block
        rel = abs(p.std_error / p.value)
        if rel > 0.0:
            sigmas[key] = max(sigmas.get(key, 0.0), rel)
    data = {k: {"distribution": "normal", "sigma": float(s)} for k, s in sigmas.items()}
    return Uncertainty.from_dict(data, "<identification>")
