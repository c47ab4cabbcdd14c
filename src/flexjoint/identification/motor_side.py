"""Problem 3 of the identification: the motor side per motor, eq. 4 with eq. 14 of [LeTien2007] while slipping.

Integrated over short windows ``[t_a, t_b]`` in which motor ``k`` slips in one direction
(momentum form)::

    J_m (v_b - v_a) = k_t int i - int y - (f_c s + mu s |tau_m|) (t_b - t_a) - f_v (theta_b - theta_a)

with ``y = (T^T (tau - o + D dDelta))_k``, ``s`` the sign of the velocity, ``J_m`` [kg m^2], ``k_t``
[N m/A], ``f_c`` [N m], ``f_v`` [N m s/rad], ``mu`` [-]. It needs no acceleration and no
filter (friction switches with the velocity's sign, which no filter commutes with, and a
stuck motor breaks any pointwise model of friction), and windows touching the stick band
are left out. Each window's equation is averaged over shifts of the window by up to a third of
its length either way (:func:`averaged`; a sixth, or none, where the motors slip too briefly for it):
exact, since the equation is linear, and its velocity
term becomes a difference of positions over that span. A point derivative of a quantised encoder
carries noise ``q / dt`` (0.009 rad/s for a 21-bit encoder at 3 kHz), which, in a regressor,
biases every motor parameter towards zero by the same factor (errors in variables: 28 % on a
light link, whose torque sensor reads little); averaged over 20 samples it is 70 times smaller.
The damping part of ``y`` integrates exactly to ``(T^T D)_k (Delta_b - Delta_a)``, and its entries (one
per joint the motor drives) are fitted here too, beside the motor's parameters, rather than taken
from the link side's ``D``: ``D`` shows weakly there (a closed-loop record left it 20-300 % off on
``medical-7dof``), and through ``Delta_b - Delta_a``, which follows ``theta_b - theta_a``, its error
went into the viscous friction (25 % off); fitted here, 1.4 % at most.
The torque sensor gives the scale, so the torque constant ``k_t`` is
identifiable; the commanded current ``i`` [A] is the time reference, so this problem
fixes the delays against it.

**Closed loop** (a record with the controller's share of the current): the controller computes
its share from the sensors, so the current holds the torque sensors' noise fed back in the same
period (``-K_T e / k_t`` and more), and the motion it causes follows the other regressors. Where the
excitation is small against the feedback, ordinary least squares then takes the noise's path for
the motor's and biases ``k_t``, ``J_m`` and friction (on a UR5's wrist: 45 % low). So the fit is an
instrumental-variable one (:func:`~flexjoint.identification._regression.iv_lstsq`): the
instruments are the regressors with the current, the motor velocity and position replaced by
their projections on the excitation (:func:`excited_part`: their content at the frequency lines
the excitation holds). The excitation is independent of the sensor noise, so the projections are
too (but for the noise's small share at those lines); the sign and load columns are kept as
they are (they follow the large motion, not the noise). The estimate is consistent whatever the
feedback, provided the excitation is periodic over the record (a multisine on the grid
``k / duration``, as :func:`~flexjoint.identification.excitation.multisine` makes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import FloatArray
from ..errors import ValidationError
from ._regression import Solver, iv_lstsq
from ._signals import cumtrapz, derivative, derivative_at

__all__ = ["MOTOR_PARAMETERS", "MotorSide", "MotorSideFit", "SlipWindows", "excited_part", "slip_windows"]

#: Share of the excitation's largest line power above which a frequency line counts as excited.
LINE_LEVEL = 1e-6


def excited_part(x: FloatArray, excitation: FloatArray) -> FloatArray:
    """The part of the columns of ``x`` (shape ``(N, c)``) at the frequency lines where ``excitation`` (shape
    ``(N, m)``, any unit) has power: the straight line through the ends taken out, the DFT kept at the lines
    above :data:`LINE_LEVEL` of the largest, transformed back (the projection on a periodic excitation)."""
    N = x.shape[0]
    i = np.arange(N, dtype=float)[:, None]
    R = np.fft.rfft(excitation - excitation.mean(axis=0), axis=0)
    power = np.sum(np.abs(R) ** 2, axis=1)
    keep = power > LINE_LEVEL * float(np.max(power))
    line = x[:1] + (x[-1:] - x[:1]) * i / max(N - 1, 1)
    X = np.fft.rfft(x - line, axis=0)
    X[~keep] = 0.0
    return np.asarray(np.fft.irfft(X, n=N, axis=0))

#: The unknowns of each motor, in the order of :attr:`MotorSideFit.motor`: name, unit, may be zero.
MOTOR_PARAMETERS: tuple[tuple[str, str, bool], ...] = (
    ("torque_constant", "N m/A", False), ("J_m", "kg m^2", False), ("f_c", "N m", True),
    ("f_v", "N m s/rad", True), ("mu", "-", True),
)  # fmt: skip

#: Samples the delay search's shifts are padded by beyond the delays' bound (``fit._check_record``): the windows
#: need to slip only as far as the bound itself.
SHIFT_MARGIN = 8

#: Fewest windows of slip a motor's record must hold.
MIN_WINDOWS = 20


@dataclass(frozen=True)
class SlipWindows:
    """The windows of one motor: starts and ends (indices of the trimmed samples) and the velocity's sign."""

    starts: np.ndarray
    ends: np.ndarray
    sign: FloatArray


@dataclass
class MotorSideFit:
    """Per motor: ``k_t, J_m, f_c, f_v, mu``, the residual of its windows and the standard errors."""

    motor: FloatArray  # (n, 5), the order of MOTOR_PARAMETERS
    residuals: list[FloatArray]  # per motor, per window [N m s]
    errors: list[FloatArray]  # per motor, (5,)


def slip_windows(theta_m: FloatArray, k: int, rate_hz: float, edge: int, min_speed: float, window_s: float,
                 pad: int, source: str, spread: int = 0,
                 excluded: np.ndarray | None = None) -> SlipWindows:  # fmt: skip
    """The windows of one-directional slip of motor ``k`` (``theta_m`` [rad], shape ``(N, n)``), faster than
    ``min_speed`` [rad/s], ``window_s`` [s] long, kept where the motor slips ``pad`` samples before and after
    too, so that they hold for every delay, and ``edge`` samples from either end; with ``spread``, each window
    may move by up to that many samples either way (:func:`averaged`) and still slip and stay inside the edges.
    With ``excluded`` (per sample, True: left out, around a gap), no window reaches an excluded sample.

    Raises
    ------
    ValidationError
        Naming ``source`` and the column, when fewer than :data:`MIN_WINDOWS` windows are found.
    """
    v = derivative(theta_m[:, k], 1.0 / rate_hz, 1)
    width = max(4, round(window_s * rate_hz))
    N = v.shape[0]
    pad = pad + spread
    span = width + 2 * pad + 1
    ok = np.zeros(N, dtype=bool)
    allowed = np.ones(N, dtype=bool) if excluded is None else ~excluded
    for mask in ((v > min_speed) & allowed, (v < -min_speed) & allowed):  # one sign over [a - pad, a + width + pad]
        cs = np.concatenate([[0], np.cumsum(mask)])
        a = np.arange(pad, N - width - pad)
        ok[a] |= (cs[a + width + pad + 1] - cs[a - pad]) == span
    ok[: edge + spread] = False
    ok[max(N - edge - width - spread, 0) :] = False
    starts = np.flatnonzero(ok)
    chosen = []
    i = 0
    while i < starts.size:  # greedy, non-overlapping: the next window starts where this one ends
        chosen.append(int(starts[i]))
        i = int(np.searchsorted(starts, starts[i] + width))
    if len(chosen) < MIN_WINDOWS:
        raise ValidationError(
            f"{source}: theta_m_{k + 1}",
            f"motor {k + 1} slipping faster than {min_speed} rad/s for at least {MIN_WINDOWS} windows of {width} "
            "samples",
            f"{len(chosen)} windows",
        )
    a0 = np.array(chosen, dtype=int)
    return SlipWindows(a0 - edge, a0 + width - edge, np.where(v[a0] > 0, 1.0, -1.0))


def averaged(C: FloatArray, index: np.ndarray, spread: int) -> FloatArray:
    """The mean of ``C`` (a running integral, shape ``(M, ...)``) over the instants ``index +- spread`` samples, by
    the trapezoidal rule: the equation of a window averaged over shifts of the window by up to ``spread`` samples
    either way (exact for a linear equation, and its velocity term becomes a difference of positions over
    ``2 spread`` samples, whose quantisation noise is ``spread`` times smaller than a point derivative's)."""
    if spread == 0:
        return np.asarray(C[index])
    out = 0.5 * (C[index - spread] + C[index + spread])
    for s in range(1 - spread, spread):
        out = out + C[index + s]
    return np.asarray(out / (2 * spread))


def mean_velocity(theta: FloatArray, index: np.ndarray, spread: int, dt: float) -> FloatArray:
    """The mean velocity [rad/s] over ``index +- spread`` samples of the positions ``theta`` [rad] (a 1-D column),
    ``(theta[i + spread] - theta[i - spread]) / (2 spread dt)``; the point derivative for ``spread`` 0."""
    if spread == 0:
        return derivative_at(theta, dt, 1, index)
    return np.asarray((theta[index + spread] - theta[index - spread]) / (2 * spread * dt))


class MotorSide:
    """What stays fixed while the delays are searched: each motor's windows and the integral of its current."""

    def __init__(self, current: FloatArray, theta_m: FloatArray, T: FloatArray, rate_hz: float, edge: int,
                 min_speed: float, window_s: float, pad: int, source: str, excitation: FloatArray | None = None,
                 tau: FloatArray | None = None, excluded: np.ndarray | None = None) -> None:  # fmt: skip
        n = current.shape[1]
        self.T, self.dt, self.edge = T, 1.0 / rate_hz, edge
        self.trim = slice(edge, -edge)
        cur = current[self.trim]
        width = max(4, round(window_s * rate_hz))
        slip_pad = max(pad - SHIFT_MARGIN, 0)  # the delays' bound, without the shifter's margin
        #: per motor: the windows of slip (None: too few, :attr:`missing` says why) and the samples its windows'
        #: equation is averaged over either way (:func:`averaged`: the widest its slip allows)
        self.windows: list[SlipWindows | None] = []
        self.spreads: list[int] = []
        #: per motor: why it has no windows (it did not slip enough), or None
        self.missing: list[str | None] = []
        first: ValidationError | None = None
        for k in range(n):
            found, spread, why = None, 0, None
            for spread in dict.fromkeys((width // 3, width // 6, 0)):
                try:
                    found = slip_windows(theta_m, k, rate_hz, edge, min_speed, window_s, slip_pad, source, spread,
                                         excluded)  # fmt: skip
                    break
                except ValidationError as exc:
                    why, first = str(exc), first or exc
            self.windows.append(found)
            self.spreads.append(spread)
            self.missing.append(None if found is not None else why)
        if first is not None and all(w is None for w in self.windows):
            raise first  # no motor slipped: nothing to fit
        self.c_cur = np.concatenate([np.zeros((1, n)), np.cumsum(cur, axis=0)]) * self.dt  # held per sample
        #: per motor: the instruments of a closed-loop record (module doc), or None (open loop: least squares)
        self.instruments: list[FloatArray] | None = None
        if excitation is not None and tau is not None:
            self.instruments = self._instruments(current, theta_m, tau, excitation)

    def _instruments(self, current: FloatArray, theta_m: FloatArray, tau: FloatArray,
                     excitation: FloatArray) -> list[FloatArray]:  # fmt: skip
        """Per motor, the instrument of each regressor column (module doc), shape ``(windows, 5)``."""
        dt, n = self.dt, current.shape[1]
        cur_x = excited_part(current, excitation)[self.trim]
        c_cur = np.concatenate([np.zeros((1, n)), np.cumsum(cur_x, axis=0)]) * dt
        th_x = excited_part(theta_m, excitation)
        tau_m = tau[self.trim] @ self.T
        c_abs = cumtrapz(np.abs(tau_m), dt)
        th = th_x[self.trim]
        none = np.zeros((th.shape[0], n))  # the damping's columns are not taken from here (see fit)
        return [self._columns(k, c_cur, th_x, th, c_abs, none)[1][:, :5] if self.windows[k] is not None
                else np.zeros((0, 5)) for k in range(n)]  # fmt: skip

    def _columns(self, k: int, c_cur: FloatArray, theta_m: FloatArray, th_t: FloatArray, c_abs: FloatArray,
                 Delta: FloatArray, c_tau: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:  # fmt: skip
        """Motor ``k``'s windows averaged over their shifts: the left side ``y`` (zeros without ``c_tau``) and the
        regressor columns of the module doc's equation, shape ``(windows,)`` and ``(windows, 5 + m)``: the five
        motor parameters', then the damping's, one per joint the motor drives (``Delta`` [rad], trimmed)."""
        w, h, dt = self.windows[k], self.spreads[k], self.dt
        assert w is not None
        a0, b0, sgn = w.starts, w.ends, w.sign

        def span(C: FloatArray) -> FloatArray:
            return averaged(C, b0, h) - averaged(C, a0, h)

        v = mean_velocity(theta_m[:, k], np.concatenate([a0, b0]) + self.edge, h, dt)
        X = np.column_stack([
            span(c_cur[:, k]), -(v[a0.size :] - v[: a0.size]), -sgn * (b0 - a0) * dt, -span(th_t[:, k]),
            -sgn * span(c_abs[:, k]), *(-span(Delta[:, j]) for j in np.flatnonzero(self.T[:, k])),
        ])  # fmt: skip
        y = np.zeros(a0.size) if c_tau is None else span(c_tau[:, k])
        return y, X

    def fit(self, theta_m: FloatArray, tau: FloatArray, Delta: FloatArray, solve: Solver,
            nominal: FloatArray) -> MotorSideFit:  # fmt: skip
        """The module doc's equation per motor: ``theta_m`` [rad] on every sample (delay-corrected), ``tau``
        [N m] (offsets taken out) and ``Delta`` [rad] on the trimmed samples, each ``(N, n)``; a motor without
        windows keeps its ``nominal`` parameters (shape ``(n, 5)``, the order of :data:`MOTOR_PARAMETERS`), with
        standard errors of their size (not determined)."""
        T, dt = self.T, self.dt
        th_t = theta_m[self.trim]
        tau_m = tau @ T
        # the trapezoidal rule with its end correction (Euler-Maclaurin), int_a^b x = T - dt^2/12 (x'(b) - x'(a)):
        # fourth order, as the velocity term is exact; the plain rule misses (omega dt)^2 / 12 of the elastic ring
        # (1 % at the test-bed's 114 Hz and 2 kHz), which biased k_t and J_m by 0.05 %, four standard errors
        c_tau = cumtrapz(tau_m, dt)
        c_tau -= dt**2 / 12.0 * np.gradient(tau_m, dt, axis=0)
        c_abs = cumtrapz(np.abs(tau_m), dt)
        n = T.shape[0]
        motor = np.zeros((n, 5))
        residuals: list[FloatArray] = []
        errors: list[FloatArray] = []
        for k in range(n):
            if self.windows[k] is None:  # it did not slip: nothing to fit, the model's values kept
                motor[k] = nominal[k]
                residuals.append(np.zeros(1))
                errors.append(np.maximum(np.abs(nominal[k]), 1.0))
                continue
            y_int, X = self._columns(k, self.c_cur, theta_m, th_t, c_abs, Delta, c_tau)
            if self.instruments is None:
                beta, se = solve(X, y_int, 1)
            else:  # the damping's columns are their own instruments: the deflection follows the large motion
                Z = np.column_stack([self.instruments[k], X[:, 5:]])
                beta, se = iv_lstsq(X, Z, y_int, errors=solve.__name__ == "lstsq")
            residuals.append(y_int - X @ beta)
            motor[k] = beta[:5]
            errors.append(se[:5])
        return MotorSideFit(motor, residuals, errors)
