"""Identification of the joint parameters from test-bed data (Sec. V of [LeTien2007]).

Three linear least-squares problems, each with ordinary standard errors
``sqrt(diag(sigma^2 (X^T X)^-1))`` (``sigma^2`` the residual variance); the regressors
are the signals after one zero-phase low-pass and their central-difference
derivatives (the same linear filter for every signal, so that no signal lags
another and every linear relation of the model survives the filtering):

1. **Elasticity** per group, eq. 6: ``tau_i = K_i Delta_i`` with
   ``Delta = T theta_m - q``; ``K_i`` full and symmetric. Needs the joints of a group
   deflected independently (both motors excited).
2. **Link side** (constant-inertia test-bed), eq. 5:
   ``tau = M qdd + a sin(q) - D dDelta``; ``M`` symmetric, ``a`` per joint, ``D``
   symmetric per group. ``D`` shows only through ``dDelta``, which is small: it needs
   excitation near the resonances and long records.
3. **Motor side** per motor ``k``, eq. 4 with eq. 14 while slipping, integrated over
   short windows in which the motor slips in one direction (momentum form):
   ``J_m (v_b - v_a) = k_t int i - int y - (f_c s + mu s |tau_m|) (t_b - t_a) - f_v (theta_b - theta_a)``
   with ``y = (T^T (tau + D dDelta))_k`` and ``s`` the sign of the velocity. It needs no
   acceleration and no filter (friction switches with the velocity's sign, which no
   filter commutes with), and windows touching the stick band are left out. The
   torque sensor gives the scale, so the torque constant ``k_t`` is identifiable.

Assumptions: the model's joints, groups and couplings ``T`` are known; ``M`` is
constant (the test-bed); measurement noise is white and small against the
excitation; the current is the commanded one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.signal import butter, filtfilt

from .._checks import FloatArray
from ..errors import ValidationError
from ..model.friction import Friction
from ..model.rigid import ConstantInertia
from ..model.robot import FlexibleJointRobot, JointGroup, Motors
from ..model.uncertainty import Uncertainty
from .data import Measurements

__all__ = ["Identification", "Parameter", "identify"]

#: Relative standard error above which a parameter is reported as poorly excited.
POOR_EXCITATION = 0.1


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
        consistent with zero and so is the truth it bounds).
    """

    name: str
    value: float
    std_error: float
    unit: str
    excited: bool


@dataclass(eq=False)
class Identification:
    """Identified parameters, the identified robot and what to watch out for."""

    parameters: list[Parameter]
    robot: FlexibleJointRobot
    warnings: list[str] = field(default_factory=list)
    #: Samples left out at each end, where the zero-phase filter starts up.
    edge_samples: int = 0

    def get(self, name: str) -> Parameter:
        """A parameter by name."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise ValidationError("name", f"one of {[p.name for p in self.parameters]}", repr(name))

    def to_dict(self) -> dict[str, Any]:
        """JSON content: ``stiffness``, ``damping`` (group blocks) and per motor ``inertia``,
        ``torque_constant``, ``coulomb``, ``viscous``, ``load`` at the top level, with the rest."""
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
            "parameters": [
                {"name": p.name, "value": p.value, "std_error": p.std_error, "unit": p.unit, "excited": p.excited}
                for p in self.parameters
            ],
            "warnings": self.warnings,
        }


def _derivative(x: FloatArray, dt: float, order: int) -> FloatArray:
    """First or second time derivative by fourth-order central differences (second order at the ends).

    Their error, ``(omega dt)^4 / 30`` relative, stays below 1e-6 in the band of interest;
    plain central differences would bias inertias by ``(omega dt)^2 / 3``.
    """
    out = np.empty_like(x)
    if order == 1:
        out[2:-2] = (-x[4:] + 8.0 * x[3:-1] - 8.0 * x[1:-3] + x[:-4]) / (12.0 * dt)
        out[:2] = (x[1:3] - x[:2]) / dt
        out[-2:] = (x[-2:] - x[-3:-1]) / dt
    else:
        out[2:-2] = (-x[4:] + 16.0 * x[3:-1] - 30.0 * x[2:-2] + 16.0 * x[1:-3] - x[:-4]) / (12.0 * dt**2)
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


def identify(
    data: Measurements,
    robot: FlexibleJointRobot,
    *,
    cutoff_hz: float = 50.0,
    min_speed: float = 0.05,
    motor_window_s: float = 0.01,
) -> Identification:
    """Identify ``K``, ``D``, motor inertia, torque constant, friction, ``M`` and gravity.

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
    """
    n = robot.n
    rate = data.rate_hz
    dt = 1.0 / rate
    if not (0.0 < cutoff_hz < 0.45 * rate):
        raise ValidationError(
            "cutoff_hz", f"a cut-off between 0 and {0.45 * rate:.0f} Hz (0.45 x the sample rate)", repr(cutoff_hz)
        )
    b, a = butter(4, cutoff_hz / (0.5 * rate))
    edge = int(np.ceil(3.0 * rate / cutoff_hz))  # the filter's start-up transients are left out
    if data.t.shape[0] <= 4 * edge:
        raise ValidationError(
            "data", f"more than {4 * edge} samples for the {cutoff_hz:g} Hz filter", str(data.t.shape[0])
        )

    def lp(x: FloatArray) -> FloatArray:
        return np.asarray(filtfilt(b, a, x, axis=0))

    def d(x: FloatArray) -> FloatArray:
        return _derivative(x, dt, 1)

    def d2(x: FloatArray) -> FloatArray:
        return _derivative(x, dt, 2)

    # One zero-phase low-pass for every signal, then central differences: both are linear and
    # time-invariant, so they commute and keep every linear equation of the model exact (a
    # Savitzky-Golay derivative is not the derivative of the Savitzky-Golay smoothing).
    T = robot.T
    q, tau = lp(data.q), lp(data.tau)
    sin_q = lp(np.sin(data.q))  # filter the regressor, not its argument: keeps the equation exact
    ddq = d2(q)
    Delta = lp(data.theta_m @ T.T - data.q)
    dDelta = d(Delta)
    # the motor side works on the raw samples (see step 3)
    th_raw = data.theta_m
    dth_m = d(th_raw)
    tau_raw = data.tau
    dDelta_raw = d(data.theta_m @ T.T - data.q)
    trim = slice(edge, -edge)
    q, tau, sin_q, ddq, Delta, dDelta, cur, dth_m, tau_raw, dDelta_raw = (
        arr[trim] for arr in (q, tau, sin_q, ddq, Delta, dDelta, data.current, dth_m, tau_raw, dDelta_raw)
    )
    params: list[Parameter] = []
    warnings: list[str] = []

    def add(name: str, v: float, se: float, unit: str, zero_ok: bool = False) -> None:
        rel = se / abs(v) if v != 0 else np.inf
        consistent_zero = zero_ok and abs(v) <= 3.0 * se
        excited = bool(rel <= POOR_EXCITATION or consistent_zero)
        if not excited:
            warnings.append(
                f"{name} is poorly excited by the data (standard error {100 * min(rel, 9.99):.0f} % of the value): "
                "widen the excitation band or raise its amplitude"
            )
        params.append(Parameter(name, float(v), float(se), unit, excited))

    # 1. elasticity per group (eq. 6)
    K_blocks, D_blocks = [], []
    for g in robot.groups:
        ix = list(g.indices)
        k = len(ix)
        pairs = _sym_pairs(k)
        beta, se = _lstsq(_sym_regressor(Delta[:, ix], pairs), tau[:, ix].ravel(), k)
        K_blocks.append(_unpack(beta, pairs, k))
        for (a, b), v, s in zip(pairs, beta, se, strict=True):
            add(f"K[{g.joints[a]},{g.joints[b]}]", v, s, "N m/rad", zero_ok=a != b)

    # 2. link side: tau = M qdd + a sin(q) - D dDelta (constant inertia)
    mpairs = _sym_pairs(n)
    cols = [_sym_regressor(ddq, mpairs)]
    Xa = np.zeros((ddq.shape[0] * n, n))
    for j in range(n):
        Xa[j::n, j] = sin_q[:, j]
    cols.append(Xa)
    dgroups = []
    for g in robot.groups:
        ix = list(g.indices)
        pairs = _sym_pairs(len(ix))
        Xg = np.zeros((ddq.shape[0] * n, len(pairs)))
        sub = _sym_regressor(-dDelta[:, ix], pairs)  # rows (sample, i in group)
        for r, i in enumerate(ix):
            Xg[i::n, :] = sub[r :: len(ix), :]
        cols.append(Xg)
        dgroups.append((g, pairs))
    beta, se = _lstsq(np.hstack(cols), tau.ravel(), n)
    nm = len(mpairs)
    M = _unpack(beta[:nm], mpairs, n)
    for (a, b), v, s in zip(mpairs, beta[:nm], se[:nm], strict=True):
        add(f"M[{robot.joints[a]},{robot.joints[b]}]", v, s, "kg m^2", zero_ok=a != b)
    a_grav = beta[nm : nm + n]
    for j in range(n):
        add(f"a[{robot.joints[j]}]", a_grav[j], se[nm + j], "N m", zero_ok=True)
    off = nm + n
    for g, pairs in dgroups:
        vals = beta[off : off + len(pairs)]
        D_blocks.append(_unpack(vals, pairs, g.size))
        for (a, b), v, s in zip(pairs, vals, se[off : off + len(pairs)], strict=True):
            add(f"D[{g.joints[a]},{g.joints[b]}]", v, s, "N m s/rad", zero_ok=a != b)
        off += len(pairs)
    D_full = np.zeros((n, n))
    for g, Dg in zip(robot.groups, D_blocks, strict=True):
        D_full[np.ix_(g.indices, g.indices)] = Dg

    # 3. motor side, per motor, in integral (momentum) form over windows of pure slip:
    #    J_m (v_b - v_a) = k_t int(i) - int(y) - f_c s (t_b - t_a) - f_v (theta_b - theta_a) - mu s int(|tau_m|)
    #    No acceleration and no filter: friction switches with the sign of the velocity, which no
    #    filter commutes with, and a stuck motor breaks any pointwise model of friction.
    y_m = (tau_raw + dDelta_raw @ D_full.T) @ T  # (T^T (tau + D dDelta))_k
    tau_m = tau_raw @ T
    th_raw_t = th_raw[trim]
    width = max(4, round(motor_window_s * rate))
    inertia, kt, fc, fv, mu = (np.zeros(n) for _ in range(5))
    for k in range(n):
        v = dth_m[:, k]
        slip = np.abs(v) > min_speed
        rows = []
        a0 = 0
        N_t = v.shape[0]
        while a0 + width < N_t:
            b0 = a0 + width
            seg = v[a0 : b0 + 1]
            if slip[a0 : b0 + 1].all() and (np.all(seg > 0) or np.all(seg < 0)):
                sgn = 1.0 if seg[0] > 0 else -1.0
                i_int = float(np.sum(cur[a0:b0, k])) * dt  # the current is held over each sample period
                y_int = float(np.trapezoid(y_m[a0 : b0 + 1, k], dx=dt))
                tm_int = float(np.trapezoid(np.abs(tau_m[a0 : b0 + 1, k]), dx=dt))
                rows.append(
                    (
                        y_int,
                        i_int,
                        -(v[b0] - v[a0]),
                        -sgn * width * dt,
                        -(th_raw_t[b0, k] - th_raw_t[a0, k]),
                        -sgn * tm_int,
                    )
                )
                a0 = b0
            else:
                a0 += 1
        if len(rows) < 20:
            raise ValidationError(
                f"{data.source}: theta_m_{k + 1}",
                f"motor {k + 1} slipping faster than {min_speed} rad/s for at least 20 windows of {width} samples",
                f"{len(rows)} windows",
            )
        R = np.array(rows)
        b, s = _lstsq(R[:, 1:], R[:, 0])
        kt[k], inertia[k], fc[k], fv[k], mu[k] = b
        for name, val, err, unit, z in zip(
            ("torque_constant", "J_m", "f_c", "f_v", "mu"), b, s, ("N m/A", "kg m^2", "N m", "N m s/rad", "-"),
            (False, False, True, True, True), strict=True,
        ):  # fmt: skip
            add(f"{name}[{k + 1}]", val, err, unit, zero_ok=z)

    # the identified robot (physically admissible values)
    groups = []
    for g, Kg, Dg in zip(robot.groups, K_blocks, D_blocks, strict=True):
        if np.linalg.eigvalsh(Kg)[0] <= 0:
            warnings.append(f"the identified K of group {list(g.joints)} is not positive definite: projected")
            Kg = _nearest_pd(Kg, 1e-6 * float(np.max(np.abs(Kg))))
        if np.linalg.eigvalsh(Dg)[0] <= 0:
            warnings.append(f"the identified D of group {list(g.joints)} is not positive definite: projected")
            Dg = _nearest_pd(Dg, 1e-6 * max(float(np.max(np.abs(Dg))), 1e-9))
        groups.append(JointGroup(g.joints, g.indices, g.coupling, Kg, Dg, g.coupling_kind))
    if np.linalg.eigvalsh(M)[0] <= 0:
        warnings.append("the identified M is not positive definite: projected")
        M = _nearest_pd(M, 1e-6 * float(np.max(np.abs(M))))
    if np.any(inertia <= 0) or np.any(kt <= 0):
        raise ValidationError(
            "data", "motor data that give positive inertia and torque constant", f"J_m = {inertia}, k_t = {kt}"
        )
    friction = Friction.create(
        np.clip(fc, 0, None), np.clip(fv, 0, None), np.clip(mu, 0, None), robot.friction.stick_velocity, n=n
    )
    motors = Motors.create(inertia, kt, robot.motors.torque_limit, friction)
    identified = FlexibleJointRobot(
        f"{robot.name}-identified", robot.joints, tuple(groups), motors, ConstantInertia(M, a_grav),
        f"identified from {data.source}", robot.sensors,
    )  # fmt: skip
    return Identification(params, identified, warnings, edge)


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
