"""Smooth references for trajectory tracking: ``q_d(t)`` with analytic derivatives up to the fourth.

For an elastic-joint robot the link position is a flat output: ``q_d`` and its first
four derivatives fix the motor position, the joint torque and the motor torque that
follow it exactly (the feed-forward). A tracking reference must therefore be
continuous up to its fourth derivative. Two kinds:

* **Moves** (:func:`rest_to_rest`, :func:`through_waypoints`): rest-to-rest motions,
  each the degree-9 polynomial ``s(x) = 126 x^5 - 420 x^6 + 540 x^7 - 315 x^8 + 70 x^9``
  of the normalised time ``x`` in ``[0, 1]``, whose derivatives 1 to 4 vanish at both
  ends: the pieces and the rests between them join with continuous derivatives up to
  the fourth (the quintic of the built-in scenarios is only continuous up to the second).
* **Samples** (:func:`from_samples`, :func:`load_reference`): a reference sampled by
  a user's planner, fitted by a spline of degree 5 (continuous up to the fourth
  derivative) with knots every 20 ms (through every sample when they are sparser), with
  its derivatives from the spline.

Every reference is checked against the joint limits at its samples (moves: at their
waypoints; a move of this polynomial is monotone between them).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import BSpline, make_interp_spline, make_lsq_spline

from .._checks import FloatArray, as_vector
from .._csv import read_columns
from ..errors import DataError, ValidationError
from ..model.robot import FlexibleJointRobot

__all__ = [
    "KNOT_SPACING",
    "MAX_ORDER",
    "Reference",
    "from_samples",
    "load_reference",
    "read_reference_csv",
    "rest_to_rest",
    "smooth_step",
    "through_waypoints",
]

#: The highest derivative a reference provides (the feed-forward needs the fourth).
MAX_ORDER = 4

#: Coefficients of ``s(x)`` by power, degree 9 (module doc).
_NONIC = np.array([0, 0, 0, 0, 0, 126, -420, 540, -315, 70], dtype=float)


def smooth_step(x: FloatArray, order: int = 0) -> FloatArray:
    """``d^order s / dx^order`` of the degree-9 rest-to-rest polynomial (module doc), ``x`` clipped to [0, 1]."""
    if not 0 <= order <= MAX_ORDER:
        raise ValidationError("order", f"a derivative order 0..{MAX_ORDER}", repr(order))
    c = _NONIC.copy()
    for _ in range(order):
        c = np.arange(1, c.size) * c[1:]
    xc = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    inside = (np.asarray(x) >= 0.0) & (np.asarray(x) <= 1.0)
    value = np.polynomial.polynomial.polyval(xc, c)
    return value if order == 0 else np.where(inside, value, 0.0)


@dataclass(frozen=True, eq=False)
class Reference:
    """A reference ``q_d(t)`` [rad] for every joint with its derivatives up to :data:`MAX_ORDER`.

    Attributes
    ----------
    joints : tuple of str
        Link order.
    t_start, t_end : float
        The interval it is defined on [s]; before it the reference rests at its first
        value, after it at its last (the derivatives are zero there).
    kind : str
        ``"moves"`` or ``"samples"``, and where it came from.
    """

    joints: tuple[str, ...]
    t_start: float
    t_end: float
    kind: str
    _evaluate: Callable[[FloatArray, int], FloatArray]

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)

    def __call__(self, t: object) -> FloatArray:
        """``q_d(t)`` [rad], shape ``(N, n)`` for times ``t`` [s] of shape ``(N,)``."""
        return self.derivative(t, 0)

    def derivative(self, t: object, order: int) -> FloatArray:
        """The ``order``-th time derivative [rad/s^order], shape ``(N, n)``."""
        if not (isinstance(order, (int, np.integer)) and 0 <= order <= MAX_ORDER):
            raise ValidationError("order", f"a derivative order 0..{MAX_ORDER}", repr(order))
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        return self._evaluate(tt, int(order))

    def derivatives(self, t: object) -> FloatArray:
        """All derivatives 0..4, shape ``(5, N, n)``."""
        return np.stack([self.derivative(t, k) for k in range(MAX_ORDER + 1)])

    @property
    def start(self) -> FloatArray:
        """``q_d`` at ``t_start`` [rad], shape ``(n,)``."""
        return self(np.array([self.t_start]))[0]


def rest_to_rest(
    robot: FlexibleJointRobot, q_from: object, q_to: object, *, t_start: float = 0.0, move_time: float = 1.0
) -> Reference:
    """One rest-to-rest move from ``q_from`` to ``q_to`` [rad] in ``move_time`` [s] from ``t_start`` [s]."""
    return through_waypoints(
        robot, np.array([as_vector(q_from, "q_from", robot.n), as_vector(q_to, "q_to", robot.n)]),
        move_time=move_time, dwell=0.0, t_start=t_start,
    )  # fmt: skip


def through_waypoints(
    robot: FlexibleJointRobot,
    waypoints: object,
    *,
    move_time: float | Sequence[float] = 1.0,
    dwell: float = 0.5,
    t_start: float = 0.0,
) -> Reference:
    """Rest-to-rest moves through waypoints [rad], shape ``(k, n)``: rest ``dwell`` [s] at each, move between
    consecutive ones in ``move_time`` [s] (one value, or one per move). Waypoints outside the joint limits are
    refused."""
    W = np.asarray(waypoints, dtype=float) if not isinstance(waypoints, str) else np.zeros(0)
    if W.ndim != 2 or W.shape[0] < 2 or W.shape[1] != robot.n or not np.all(np.isfinite(W)):
        raise ValidationError(
            "waypoints", f"at least two finite positions [rad] of shape (k, {robot.n})", f"shape {W.shape}"
        )
    robot.check_within_limits(W, "waypoints")
    moves = np.broadcast_to(np.asarray(move_time, dtype=float), (W.shape[0] - 1,)).copy()
    if not np.all(np.isfinite(moves) & (moves > 0.0)):
        raise ValidationError("move_time", "positive move times [s]", repr(move_time))
    if not (np.isfinite(dwell) and dwell >= 0.0):
        raise ValidationError("dwell", "a non-negative time [s]", repr(dwell))
    starts = t_start + dwell + np.concatenate([[0.0], np.cumsum(moves[:-1] + dwell)])
    t_end = float(starts[-1] + moves[-1] + dwell)

    def evaluate(t: FloatArray, order: int) -> FloatArray:
        out = np.zeros((t.size, robot.n)) if order else np.repeat(W[:1], t.size, axis=0)
        for i, (t0, T) in enumerate(zip(starts, moves, strict=True)):
            x = (t - t0) / T
            s = smooth_step(x, order) / T**order
            out += s[:, None] * (W[i + 1] - W[i])[None, :]
        return out

    return Reference(robot.joints, float(t_start), t_end, "moves", evaluate)


#: Knot spacing [s] of the least-squares spline through a sampled reference (:func:`from_samples`).
KNOT_SPACING = 0.02


def from_samples(
    robot: FlexibleJointRobot,
    t: object,
    q: object,
    *,
    source: str = "reference",
    resolve_tol: float = 0.1,
    knot_spacing: float = KNOT_SPACING,
) -> Reference:
    """A reference through samples ``q`` [rad], shape ``(N, n)``, at times ``t`` [s], shape ``(N,)``.

    A spline of degree 5 (continuous up to the fourth derivative): through every sample when they are
    at least ``knot_spacing`` [s] apart, else fitted by least squares with knots every ``knot_spacing``
    (default 20 ms). The fourth derivative multiplies a sample's error by ``1/h^4`` (a planner's
    rounding to 1e-9 rad at 500 Hz gives about 60 rad/s^4): the knots keep the motion, up to about
    ``1 / (2 knot_spacing)`` Hz, and drop that noise.

    Raises
    ------
    DataError
        Naming ``source`` and the row or column: non-finite values, times not strictly increasing,
        a gap (a step more than twice the median step), fewer than 12 samples, samples outside the joint
        limits, or a sample rate too coarse to resolve the fourth derivative: in the middle 80 % of the
        run, the fourth derivative of the spline through every other sample differs from the full one by
        more than ``resolve_tol`` of its largest value.
    """
    tt = np.asarray(t, dtype=float).ravel()
    Q = np.asarray(q, dtype=float)
    if Q.ndim != 2 or Q.shape != (tt.size, robot.n):
        raise DataError(source, f"samples of shape ({tt.size}, {robot.n})", f"shape {Q.shape}")
    if tt.size < 12:
        raise DataError(source, "at least 12 samples (a degree-5 spline and its fourth derivative)", f"{tt.size}")
    bad_t = np.flatnonzero(~np.isfinite(tt))
    if bad_t.size:
        raise DataError(f"{source}: row {bad_t[0] + 1}", "a finite time t [s]", repr(float(tt[bad_t[0]])))
    bad = np.argwhere(~np.isfinite(Q))
    if bad.size:
        r, c = (int(v) for v in bad[0])
        raise DataError(f"{source}: row {r + 1}, column q_d_{robot.joints[c]}", "a finite position [rad]", "NaN")
    dt = np.diff(tt)
    if np.any(dt <= 0.0):
        k = int(np.flatnonzero(dt <= 0.0)[0])
        what = "a duplicate time" if dt[k] == 0.0 else "a time earlier than the row before"
        raise DataError(f"{source}: row {k + 2}", "strictly increasing times t [s]", f"{what} ({tt[k + 1]:g} s)")
    step = float(np.median(dt))
    gaps = np.flatnonzero(dt > 2.0 * step)
    if gaps.size:
        k = int(gaps[0])
        raise DataError(
            f"{source}: row {k + 2}", f"evenly spaced samples (median step {step:g} s)",
            f"a gap of {dt[k]:g} s after t = {tt[k]:g} s",
        )  # fmt: skip
    try:
        robot.check_within_limits(Q, "row")
    except ValidationError as exc:
        row = exc.name.removeprefix("row[").removesuffix("]")
        raise DataError(f"{source}: row {int(row) + 1}", exc.expected, exc.got) from None
    try:
        spline, half = _fit(tt, Q, knot_spacing)
    except (ValueError, np.linalg.LinAlgError) as exc:  # too few samples between the knots
        raise DataError(source, "samples dense enough for the spline (a few per knot)",
                        f"{tt.size} samples over {tt[-1] - tt[0]:.3g} s ({' '.join(str(exc).split())[:60]})") from None
    lo_t, hi_t = tt[0] + 0.1 * (tt[-1] - tt[0]), tt[-1] - 0.1 * (tt[-1] - tt[0])
    probe = tt[(tt >= lo_t) & (tt <= hi_t)]
    d4, d4_half = spline(probe, 4), half(probe, 4)
    scale = float(np.max(np.abs(d4))) if probe.size else 0.0
    if scale > 0.0:
        change = float(np.max(np.abs(d4 - d4_half))) / scale
        if change > resolve_tol:
            raise DataError(
                source, f"a sample rate that resolves the fourth derivative (it changes by at most "
                f"{100 * resolve_tol:.0f} % when every other sample is dropped)",
                f"{1.0 / step:.4g} Hz, which changes it by {100 * change:.0f} % (too coarse a rate, or samples "
                "written with too few digits)",
            )  # fmt: skip
    t0, t1 = float(tt[0]), float(tt[-1])
    first, last = Q[0].copy(), Q[-1].copy()

    def evaluate(t: FloatArray, order: int) -> FloatArray:
        inside = (t >= t0) & (t <= t1)
        out = np.zeros((t.size, robot.n))
        if np.any(inside):
            out[inside] = spline(t[inside], order)
        if order == 0:
            out[t < t0] = first
            out[t > t1] = last
        return out

    return Reference(robot.joints, t0, t1, f"samples of {source}", evaluate)


def _fit(t: FloatArray, Q: FloatArray, spacing: float) -> tuple[BSpline, BSpline]:
    """The degree-5 spline through (or, with knots every ``spacing`` [s], by least squares near) the
    samples, and the same fit to every other sample (for the resolution check)."""
    step = float(np.median(np.diff(t)))
    every = max(1, round(spacing / step))
    if every == 1:
        return make_interp_spline(t, Q, k=5), make_interp_spline(t[::2], Q[::2], k=5)
    k = 5
    knots = np.concatenate([[t[0]] * (k + 1), t[every:-every:every], [t[-1]] * (k + 1)])
    half = np.arange(0, t.size, 2)
    if half[-1] != t.size - 1:
        half = np.append(half, t.size - 1)
    return make_lsq_spline(t, Q, knots, k=k), make_lsq_spline(t[half], Q[half], knots, k=k)


def load_reference(path: str | Path, robot: FlexibleJointRobot, **kwargs: float) -> Reference:
    """A reference from a CSV with a column ``t`` [s] and ``q_d_<joint>`` [rad] for every joint of the model
    (the names of ``result.csv``; other columns are ignored), through :func:`from_samples`.

    Raises
    ------
    DataError
        Naming the file and the column or row at fault (:func:`from_samples`), or the missing columns.
    """
    need = ["t", *(f"q_d_{j}" for j in robot.joints)]
    src, table, col = read_columns(path, need, "a reference CSV file")
    t = table[:, col["t"]]
    Q = table[:, [col[f"q_d_{j}"] for j in robot.joints]]
    return from_samples(robot, t, Q, source=src, **kwargs)


#: The former name of :func:`load_reference` (deprecated: ``load_`` names the functions that read files).
read_reference_csv = load_reference
