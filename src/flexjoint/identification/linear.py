"""The three linear least-squares problems of the identification, for one set of delays.

What stays fixed while the delays are searched (:mod:`flexjoint.identification.delays`) is
held by :class:`LinearFit`: the zero-phase low-pass (4th-order Butterworth, forward and
back), the samples left out at the ends, the motor side's windows and the current. Each
trial set of delay-corrected signals is then solved in turn by

1. the elasticity per group, eq. 6 (:mod:`flexjoint.identification.elasticity`), with the
   torque-sensor offsets;
2. the link side, eq. 5 (:mod:`flexjoint.identification.link_side`), on the torques less
   the offsets of problem 1: ``M``, gravity and ``D`` for a constant-inertia test-bed; ``D`` alone for
   an arm with its URDF, whose rigid-body torque (:meth:`LinearFit.rigid_body_torque`) is taken out
   first (computed once on the record as it came for the delay search, and again on the
   delay-corrected signals for the final fit);
3. the motor side, eq. 4 with eq. 14 (:mod:`flexjoint.identification.motor_side`), with the
   damping's share of its torque fitted alongside.

Problems 1 and 2 see only the delays of the columns against each other; problem 3, which
holds the current, fixes them against the current.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._checks import FloatArray
from ..model.robot import FlexibleJointRobot
from ._regression import lstsq, lstsq_only
from ._signals import derivative_at, edge_samples
from .data import Measurements
from .elasticity import elastic_residual, fit_elasticity
from .link_side import PAYLOAD_ROUNDS, fit_link_damping, fit_link_side, point_mass_moments
from .motor_side import MotorSide

__all__ = ["LinearFit", "Stages", "excluded_samples"]


@dataclass
class Stages:
    """Estimates and residuals of the three least-squares problems for one set of delays."""

    K: list[FloatArray]
    D: list[FloatArray]
    offsets: FloatArray  # (n,) [N m]
    M: FloatArray | None  # None: the URDF's rigid body
    a: FloatArray | None
    motor: FloatArray  # (n, 5): k_t, J_m, f_c, f_v, mu
    residuals: list[FloatArray]  # per group (stage 1), stage 2, per motor (stage 3)
    #: standard errors, when asked for: ``K{g}`` and ``offsets{g}`` per group, ``M``, ``a``, ``D{g}`` per
    #: group, ``motor{k}`` per motor (the order of the entries as in the estimates)
    errors: dict[str, FloatArray] = field(default_factory=dict)
    raw_elastic: FloatArray | None = None  # (N, n) tau - o - K Delta on the samples, unfiltered
    payload: FloatArray | None = None  # (4,) a payload's mass [kg] and first moments [kg m] (--rigid-body)
    payload_scale: FloatArray | None = None  # (4,) the largest joint torque per unit of each [N m/kg, N m/(kg m)]


def _as_slice(rows: np.ndarray) -> slice | np.ndarray:
    """``rows`` (increasing sample indices) as a slice when they are consecutive, else as they are."""
    if rows.size and int(rows[-1]) - int(rows[0]) + 1 == rows.size:
        return slice(int(rows[0]), int(rows[-1]) + 1)
    return rows


def excluded_samples(filled: np.ndarray | None, edge: int) -> np.ndarray | None:
    """Per sample, True within ``edge`` samples of a filled one (``filled``: per sample, True in a gap; None: no
    gap): what the fits leave out around a gap, as they leave out ``edge`` samples at the record's ends."""
    if filled is None or not filled.any():
        return None
    c = np.concatenate([[0], np.cumsum(filled.astype(np.int64))])
    N = filled.shape[0]
    i = np.arange(N)
    lo, hi = np.clip(i - edge, 0, N), np.clip(i + edge + 1, 0, N)
    return np.asarray((c[hi] - c[lo]) > 0)


class LinearFit:
    """What stays fixed while the delays are searched: the filter, the windows, the current.

    Parameters
    ----------
    data, robot
        The measurements and the known structure.
    cutoff_hz
        Cut-off of the zero-phase low-pass [Hz].
    min_speed, motor_window_s
        The motor side's slip threshold [rad/s] and window length [s].
    pad
        Samples the delay search may shift a column by at most (rounded up), with a margin.
    offsets
        Fit a constant offset per torque sensor.
    payload
        With a URDF, fit a payload's mass and first moments on the last link too (in the final fit).
    """

    def __init__(self, data: Measurements, robot: FlexibleJointRobot, cutoff_hz: float, min_speed: float,
                 motor_window_s: float, pad: int, offsets: bool, payload: bool = False) -> None:  # fmt: skip
        self.robot, self.n, self.rate = robot, robot.n, data.rate_hz
        self.dt = 1.0 / self.rate
        from scipy.signal import butter  # here: scipy.signal costs 0.5 s to import, most commands never filter

        self.b, self.a = butter(4, cutoff_hz / (0.5 * self.rate))
        self.edge = edge_samples(self.rate, cutoff_hz, pad)  # filter start-up, and the shifted ends
        self.trim = slice(self.edge, -self.edge)
        self.fit_offsets = offsets
        self.payload = payload and robot.rigid_body.constant_dynamics() is None
        self._cache: dict[str, tuple[FloatArray, FloatArray]] = {}
        self.search_step = max(1, int(self.rate / (4.0 * cutoff_hz)))
        N = data.t.shape[0]
        #: per sample: left out of every regression, as the record's ends are (a gap between segments and the
        #: filter's start-up around it, :mod:`flexjoint.identification.timebase`)
        self.excluded = excluded_samples(data.filled, self.edge)
        self.rows = np.arange(self.edge, N - self.edge)
        if self.excluded is not None:
            self.rows = self.rows[~self.excluded[self.rows]]
        self.search_rows = self.rows[:: self.search_step]
        closed = data.controller_current is not None  # the instruments of a closed-loop record
        self.motor_side = MotorSide(data.current, data.theta_m, robot.T, self.rate, self.edge, min_speed,
                                    motor_window_s, pad, data.source, data.excitation if closed else None,
                                    data.tau if closed else None, self.excluded)  # fmt: skip
        mo, fr = robot.motors, robot.friction
        kt = mo.torque_constant if mo.torque_constant is not None else np.ones(self.n)
        #: the model's motor parameters (the order of MOTOR_PARAMETERS), kept for a motor that did not slip
        self.nominal_motors = np.column_stack([kt, mo.inertia, fr.coulomb, fr.viscous, fr.load])
        #: the URDF's rigid-body torque on the search rows, for the delay search (None: a constant-inertia test-bed)
        self.urdf = robot.rigid_body.constant_dynamics() is None
        self._rb_search = self.rigid_body_torque(self.lp(data.q), self.search_rows) if self.urdf else None

    def rigid_body_torque(self, q: FloatArray, rows: np.ndarray) -> FloatArray:
        """``M(q) qdd + C(q, dq) dq + g(q)`` [N m] of the URDF at the sample indices ``rows``, shape
        ``(rows, n)``, by the recursive Newton-Euler algorithm on the filtered ``q`` [rad] (shape ``(N, n)``)
        and its fourth-order central-difference derivatives."""
        dq, ddq = derivative_at(q, self.dt, 1, rows), derivative_at(q, self.dt, 2, rows)
        rb = self.robot.rigid_body
        return np.array([rb.inverse_dynamics(q[r], dq[i], ddq[i]) for i, r in enumerate(rows)])

    def payload_columns(self, q: FloatArray, rows: np.ndarray) -> FloatArray:
        """The regressor of a payload's mass [kg], first [kg m] and second moments [kg m^2] on the last link
        (:meth:`~flexjoint.model.RigidBody.payload_regressor`) at ``rows``, on the filtered ``q`` [rad] and its
        derivatives: rows ``(sample, joint)``, shape ``(rows n, 10)``."""
        dq, ddq = derivative_at(q, self.dt, 1, rows), derivative_at(q, self.dt, 2, rows)
        rb = self.robot.rigid_body
        Y = [rb.payload_regressor(q[r], dq[i], ddq[i]) for i, r in enumerate(rows)]
        return np.concatenate([np.asarray(y, dtype=float) for y in Y if y is not None], axis=0)

    def forget(self) -> None:
        """Drop the filtered signals kept for the delay search (:meth:`lp`'s keys): the final fit needs none."""
        self._cache.clear()

    def lp(self, x: FloatArray, key: str = "") -> FloatArray:
        """The zero-phase low-pass along time; with a ``key``, the last result is kept and returned again
        while the input is the same (a finite-difference Jacobian moves one column at a time)."""
        if key:
            hit = self._cache.get(key)
            if hit is not None and np.array_equal(hit[0], x):
                return hit[1]
        from scipy.signal import filtfilt

        y = np.asarray(filtfilt(self.b, self.a, x, axis=0))
        if key:
            self._cache[key] = (x.copy(), y)
        return y

    def solve(self, theta_m: FloatArray, tau_raw: FloatArray, q_raw: FloatArray, errors: bool) -> Stages:
        """The three problems of the module doc on (delay-corrected) samples, shape ``(N, n)`` each.

        Without ``errors`` (the delay search), problems 1 and 2 use every ``search_step``-th
        filtered sample: the low-pass leaves nothing between them that the rest do not hold.
        """
        robot, n, dt, T, trim = self.robot, self.n, self.dt, self.robot.T, self.trim
        solve = lstsq if errors else lstsq_only
        cache = not errors  # the final fit's signals are filtered once: no copies kept for another call
        q = self.lp(q_raw, "q" if cache else "")
        tau, sin_q = self.lp(tau_raw, "tau" if cache else ""), self.lp(np.sin(q_raw), "sin q" if cache else "")
        Delta_raw = theta_m @ T.T - q_raw
        Delta = self.lp(Delta_raw, "Delta" if cache else "")
        rows = self.rows if errors else self.search_rows
        ddq, dDelta = derivative_at(q, dt, 2, rows), derivative_at(Delta, dt, 1, rows)
        take = _as_slice(rows)  # consecutive rows (no gap): views, not copies of a long record's signals
        tau, sin_q, Delta = (x[take] for x in (tau, sin_q, Delta))
        tau_r, Delta_r = tau_raw[trim], Delta_raw[trim]

        elastic = fit_elasticity(robot.groups, n, Delta, tau, self.fit_offsets, solve)
        tau_rc = tau_r - elastic.offsets  # on every sample: the motor side and the residual checks
        if self.urdf:
            rb = self.rigid_body_torque(q, rows) if errors or self._rb_search is None else self._rb_search
            extra = self.payload_columns(q, rows) if errors and self.payload else None
            link = fit_link_damping(robot.groups, n, dDelta, tau - elastic.offsets - rb, solve,
                                    None if extra is None else extra[:, :4])  # fmt: skip
            for _ in range(PAYLOAD_ROUNDS if extra is not None else 0):  # a point mass: its moments follow m, m c
                assert link.payload is not None and extra is not None
                second = (extra[:, 4:] @ point_mass_moments(link.payload)).reshape(-1, n)
                link = fit_link_damping(robot.groups, n, dDelta, tau - elastic.offsets - rb - second, solve,
                                        extra[:, :4])  # fmt: skip
        else:
            link = fit_link_side(robot.groups, n, ddq, sin_q, dDelta, tau - elastic.offsets, solve)
        motor = self.motor_side.fit(theta_m, tau_rc, Delta_r, solve, self.nominal_motors)

        residuals = [*elastic.residuals, link.residual, *motor.residuals]
        st = Stages(elastic.K, link.D, elastic.offsets, link.M, link.a, motor.motor, residuals)
        if errors:
            for gi in range(len(robot.groups)):
                st.errors[f"K{gi}"] = elastic.K_errors[gi]
                st.errors[f"offsets{gi}"] = elastic.offset_errors[gi]
                st.errors[f"D{gi}"] = link.D_errors[gi]
            if link.M_errors is not None and link.a_errors is not None:
                st.errors["M"], st.errors["a"] = link.M_errors, link.a_errors
            if link.payload is not None and link.payload_errors is not None and extra is not None:
                st.payload, st.errors["payload"] = link.payload, link.payload_errors
                st.payload_scale = np.max(np.abs(extra[:, :4]), axis=0)
            for k, se in enumerate(motor.errors):
                st.errors[f"motor{k}"] = se
            raw = elastic_residual(robot.groups, elastic.K, tau_rc, Delta_r)
            st.raw_elastic = raw if self.excluded is None else raw[~self.excluded[trim]]  # the segments' samples
        return st
