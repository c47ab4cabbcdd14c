"""Smooth references for trajectory tracking: ``q_d(t)`` with analytic derivatives up to the fourth.

For an elastic-joint robot the link position is a flat output: ``q_d`` and its first
three derivatives (with the joint damping; four without it) fix the motor position, the
joint torque and the motor torque that follow it exactly (the feed-forward,
:mod:`flexjoint.runtime.feedforward`). A tracking reference must therefore be continuous
up to its third derivative; the moves here are so up to the fourth. Two kinds:

* **Moves** (:func:`rest_to_rest`, :func:`through_waypoints`): rest-to-rest motions,
  each the degree-9 polynomial ``s(x) = 126 x^5 - 420 x^6 + 540 x^7 - 315 x^8 + 70 x^9``
  of the normalised time ``x`` in ``[0, 1]``, whose derivatives 1 to 4 vanish at both
  ends: the pieces and the rests between them join with continuous derivatives up to
  the fourth (the quintic of the built-in scenarios is only continuous up to the second).
* **Samples** (:func:`from_samples`, :func:`load_reference`): a reference sampled by
  a user's planner, fitted by a spline of degree 5 (continuous up to the fourth
  derivative) with knots every 20, 40 or 80 ms, the finest that resolves the third
  derivative the feed-forward needs (through every sample when they are sparser), with
  its derivatives from the spline. A planner's output at 100 Hz to 1 kHz written with 6
  decimals passes; the fit says how well it follows the samples and their jerk.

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
    "FEEDFORWARD_ORDER",
    "KNOT_SPACING",
    "KNOT_SPACINGS",
    "MAX_FIT_RMS",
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


#: Knot spacings [s] the least-squares spline through a sampled reference tries, finest first (:func:`from_samples`).
KNOT_SPACINGS = (0.02, 0.04, 0.08)

#: The finest of them (the former single spacing).
KNOT_SPACING = KNOT_SPACINGS[0]

#: The derivative the feed-forward needs (:mod:`flexjoint.runtime.feedforward`: with the joint damping, the third).
FEEDFORWARD_ORDER = 3

#: Largest RMS distance [rad] of the spline from the samples: a coarser knot spacing may smooth the planner's
#: rounding, not its motion.
MAX_FIT_RMS = 1e-5


def from_samples(
    robot: FlexibleJointRobot,
    t: object,
    q: object,
    *,
    source: str = "reference",
    resolve_tol: float = 0.1,
    knot_spacing: float | None = None,
) -> Reference:
    """A reference through samples ``q`` [rad], shape ``(N, n)``, at times ``t`` [s], shape ``(N,)``.

    A spline of degree 5 (continuous up to the fourth derivative): through every sample when they are
    at least the knot spacing apart, else fitted by least squares with knots every ``knot_spacing`` [s]. The
    third derivative (what the feed-forward needs) multiplies a sample's error by about ``1/h^3``: a planner
    writing 6 decimals (1 urad) at 1 kHz gives a jerk noise of the size of a move's own. The knots keep the
    motion, up to about ``1 / (2 spacing)`` Hz, and drop that noise; by default the finest of
    :data:`KNOT_SPACINGS` that resolves the third derivative and stays within :data:`MAX_FIT_RMS` of the
    samples. What was chosen, and how well, is in :attr:`Reference.kind`. A jerk-limited profile (piecewise
    constant jerk, continuous acceleration) is smoothed over a knot spacing at each jerk step: its third
    derivative is then followed only as closely as the stated change says.

    Raises
    ------
    DataError
        Naming ``source`` and the row or column: non-finite values, times not strictly increasing,
        a gap (a step more than twice the median step), fewer than 12 samples, samples outside the joint
        limits, or samples too coarse or written with too few digits to resolve the third derivative at any
        knot spacing within :data:`MAX_FIT_RMS`: in the middle 80 % of the run, the third derivative of the
        spline through every other sample differs from the full one by more than ``resolve_tol`` of its
        largest value.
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
    spline, spacing, change, rms = _resolved(tt, Q, source, resolve_tol,
                                             KNOT_SPACINGS if knot_spacing is None else (knot_spacing,))  # fmt: skip
    knots = "through every sample" if spacing <= step else f"knots every {1e3 * spacing:.3g} ms"
    how = (f"degree-5 spline, {knots}: within {rms:.2g} rad RMS of the samples, the jerk to {100 * change:.2g} % "
           "(every other sample dropped)")  # fmt: skip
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

    return Reference(robot.joints, t0, t1, f"samples of {source} ({how})", evaluate)


def _resolved(t: FloatArray, Q: FloatArray, source: str, tol: float,
              spacings: Sequence[float]) -> tuple[BSpline, float, float, float]:  # fmt: skip
    """The spline of the finest ``spacings`` [s] that resolves the third derivative (module doc) within
    :data:`MAX_FIT_RMS` of the samples: ``(spline, spacing, change, rms)``; else the refusal, with the best
    change found."""
    lo_t, hi_t = t[0] + 0.1 * (t[-1] - t[0]), t[-1] - 0.1 * (t[-1] - t[0])
    probe = t[(t >= lo_t) & (t <= hi_t)]
    best, failed, far = np.inf, None, None
    for spacing in spacings:
        try:
            spline, half = _fit(t, Q, spacing)
        except (ValueError, np.linalg.LinAlgError) as exc:  # too few samples between the knots: coarser ones
            failed = failed or " ".join(str(exc).split())[:60]
            continue
        rms = float(np.sqrt(np.mean((spline(t) - Q) ** 2)))
        d3, d3_half = spline(probe, FEEDFORWARD_ORDER), half(probe, FEEDFORWARD_ORDER)
        scale = float(np.max(np.abs(d3))) if probe.size else 0.0
        change = float(np.max(np.abs(d3 - d3_half))) / scale if scale > 0.0 else 0.0
        if rms > MAX_FIT_RMS:  # samples rounded coarser than that, or coarser knots smoothing the motion itself
            far = far or (rms, spacing)
            break
        best = min(best, change)
        if change <= tol:
            return spline, spacing, change, rms
    step = float(np.median(np.diff(t)))
    if not np.isfinite(best) and far is not None:
        raise DataError(source, f"samples a spline follows within {MAX_FIT_RMS:g} rad RMS (written with at least 6 "
                        "decimals, a motion slower than the knots)",
                        f"{far[0]:.2g} rad RMS with knots every {1e3 * far[1]:.3g} ms")  # fmt: skip
    if not np.isfinite(best):
        raise DataError(source, "samples dense enough for the spline (a few per knot)",
                        f"{t.size} samples over {t[-1] - t[0]:.3g} s ({failed})")  # fmt: skip
    raise DataError(
        source, f"a sample rate and digits that resolve the third derivative the feed-forward needs (it changes "
        f"by at most {100 * tol:.0f} % when every other sample is dropped, with knots up to "
        f"{1e3 * spacings[-1]:.3g} ms apart and the spline within {MAX_FIT_RMS:g} rad of the samples)",
        f"{1.0 / step:.4g} Hz, which changes it by {100 * best:.0f} % at best (write the samples at a higher rate "
        "or with more digits, at least 6 decimals, or smooth the planner's output)",
    )  # fmt: skip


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
