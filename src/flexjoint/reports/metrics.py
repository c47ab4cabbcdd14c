"""Performance metrics of a simulation, per joint (link coordinates).

With ``t0`` the scenario's ``t_start`` (the step, the start of motion or of the disturbance):

* ``rise_time_s``: from 10 % to 90 % of the commanded change of ``q`` [s];
* ``overshoot_pct``: how far ``q`` goes past the commanded change [%];
* ``settling_time_s``: from ``t0`` until ``q`` stays within 2 % of the change around
  its final target [s] (``None`` when it never settles within the run);
* ``rms_error_rad``, ``peak_error_rad``: of ``q_d - q`` from ``t0`` on [rad];
* ``rms_torque_ripple_Nm``: RMS of the joint torque minus its centred 5 ms moving
  average, from ``t0`` on [N m]: the torque noise the paper's Fig. 5 shows;
* ``torque_response_s``: from ``t0`` until the joint torque first reaches half of its
  largest deviation from its value at ``t0`` [s]. Half, not 90 %: a motion whose torque
  has two peaks of nearly the same height (accelerating, then braking) would let the
  sensor noise pick the later one (measured in the coupling study at 90 %: 95, 95 and
  767 ms for three noise seeds of one design).

The step metrics are ``None`` for a joint whose commanded change is zero. For a
scenario of several moves (``events["moves"]``, :func:`~flexjoint.simulation.scenario.point_to_point`)
they are taken per move, from its start to the next one's (the last to the end of
the run), relative to that move's change and start, and the worst move is reported:
the longest rise, settling and torque-response time (``None`` if one move does not
settle before the next starts), the largest overshoot.

Per motor (motor coordinates, named ``m1``, ``m2``, ... in the model's order), of the
command ``u_m`` over the whole run (it holds the load from the start):

* ``rms_command_Nm``: its RMS [N m];
* ``peak_command_Nm``: its largest magnitude [N m];
* ``noise_command_Nm``: the standard deviation of its sample-to-sample differences
  divided by ``sqrt(2)`` [N m]: for white noise on a slow signal this is the noise's
  standard deviation, blind to the smooth part that holds and moves the load;
* ``saturation_pct``: the percentage of control periods in which the command sat at
  the torque limit (clipped) [%]; ``None`` when the run had no limits.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._checks import FloatArray
from ..simulation.result import SimulationResult

__all__ = ["METRICS", "MOTOR_METRICS", "metrics", "motor_metrics"]

#: Metric name -> unit.
METRICS: dict[str, str] = {
    "rise_time_s": "s",
    "overshoot_pct": "%",
    "settling_time_s": "s",
    "rms_error_rad": "rad",
    "peak_error_rad": "rad",
    "rms_torque_ripple_Nm": "N m",
    "torque_response_s": "s",
}


#: Motor metric name -> unit.
MOTOR_METRICS: dict[str, str] = {
    "rms_command_Nm": "N m",
    "peak_command_Nm": "N m",
    "noise_command_Nm": "N m",
    "saturation_pct": "%",
}


def motor_metrics(result: SimulationResult) -> list[dict[str, Any]]:
    """One dict per motor with the command metrics of the module doc (``motor`` names it ``m1``, ...).

    The torque limits are the run's (``metadata["torque_limit_Nm"]``, written by
    :func:`~flexjoint.simulation.simulate`); a clipped command equals the limit exactly.

    Parameters
    ----------
    result
        A simulation (:func:`~flexjoint.simulation.simulate`): its command ``u_m`` and the torque limits in
        its metadata.
    """
    u = result.u_m
    limit = result.metadata.get("torque_limit_Nm")
    out = []
    for k in range(u.shape[1]):
        uk = u[:, k]
        d = np.diff(uk)
        row: dict[str, Any] = {
            "motor": f"m{k + 1}",
            "rms_command_Nm": float(np.sqrt(np.mean(uk**2))) if uk.size else None,
            "peak_command_Nm": float(np.max(np.abs(uk))) if uk.size else None,
            "noise_command_Nm": float(np.std(d) / np.sqrt(2.0)) if d.size else None,
            "saturation_pct": None,
        }
        if limit is not None and limit[k] is not None and np.isfinite(limit[k]) and uk.size:
            row["saturation_pct"] = float(100.0 * np.mean(np.abs(uk) >= float(limit[k])))
        out.append(row)
    return out


def _event_time(result: SimulationResult) -> float:
    """The scenario's ``t_start`` [s] (``t_step`` or ``t_on`` in results saved by flexjoint 0.1), else 0."""
    sc = result.metadata.get("scenario", {})
    for key in ("t_start", "t_step", "t_on"):
        if key in sc:
            return float(sc[key])
    return 0.0


def _moving_average(x: FloatArray, window: int) -> FloatArray:
    if window <= 1:
        return x.copy()
    kernel = np.ones(window) / window
    pad = window // 2
    xp = np.pad(x, (pad, window - 1 - pad), mode="edge")
    return np.convolve(xp, kernel, mode="valid")


def _first(mask: np.ndarray) -> int | None:
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None


def _segments(t: FloatArray, moves: list[list[float]]) -> list[tuple[int, int]]:
    """Sample ranges ``[start of move i, start of move i + 1)``, the last to the end of the run."""
    starts = [int(np.searchsorted(t, m[0] - 1e-9)) for m in moves]
    return [(a, b) for a, b in zip(starts, [*starts[1:], t.size], strict=True) if b > a]


def _torque_response(t: FloatArray, tau: FloatArray, i0: int, i1: int) -> float | None:
    """Time from sample ``i0`` until ``tau`` first reaches half its largest deviation over ``i0 .. i1 - 1`` [s]."""
    dev = np.abs(tau[i0:i1] - tau[i0])
    k50 = _first(dev >= 0.5 * dev.max()) if dev.size and dev.max() > 0 else None
    return None if k50 is None else float(t[i0 + k50] - t[i0])


def _step_metrics(
    t: FloatArray, q: FloatArray, qd: FloatArray, i0: int, i1: int
) -> tuple[float | None, float, float | None] | None:
    """Rise time, overshoot and settling time of ``q`` over samples ``i0 .. i1 - 1`` for the change of
    ``qd`` from the sample before ``i0`` to ``i1 - 1``; ``None`` when ``qd`` does not change."""
    q0, qf = float(qd[max(i0 - 1, 0)]), float(qd[i1 - 1])
    amp = qf - q0
    if abs(amp) < 1e-12:
        return None
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    y = (q[i0:i1] - q0) / amp
    k10, k90 = _first(y >= 0.1), _first(y >= 0.9)
    rise = None if k10 is None or k90 is None else float((k90 - k10) * dt)
    overshoot = float(max(0.0, float(np.max(y)) - 1.0) * 100.0)
    outside = np.abs(q[i0:i1] - qf) > 0.02 * abs(amp)
    if outside[-1]:
        settling = None
    else:
        last = np.flatnonzero(outside)
        settling = float(t[i0 + last[-1] + 1] - t[i0]) if last.size else 0.0
    return rise, overshoot, settling


def metrics(result: SimulationResult) -> list[dict[str, Any]]:
    """One dict per joint with the metrics of the module doc (``joint`` names the joint).

    Parameters
    ----------
    result
        A simulation (:func:`~flexjoint.simulation.simulate`): ``q``, ``q_d`` and ``tau`` per joint, and the
        scenario in its metadata (``t_start``, the moves of a point-to-point run).

    Examples
    --------
    >>> import flexjoint as fj
    >>> robot = fj.load_model("testbed-45")
    >>> run = fj.simulate(robot, fj.design_mimo(robot), fj.step(robot))
    >>> rows = fj.metrics(run)  # one dict per joint
    >>> [row["joint"] for row in rows]
    ['j4', 'j5']
    >>> [round(row["rise_time_s"] * 1e3) for row in rows]  # 10 % to 90 % of the 0.02 rad step [ms]
    [77, 75]
    >>> [round(row["overshoot_pct"], 1) for row in rows]  # [%]
    [0.7, 0.3]
    >>> [round(row["settling_time_s"] * 1e3) for row in rows]  # until within 2 % of the step [ms]
    [145, 121]
    """
    t = result.t
    t0 = _event_time(result)
    sel = t >= t0
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    window = max(1, round(0.005 / dt))
    out = []
    for j, name in enumerate(result.joints):
        q, qd, tau = result.q[:, j], result.q_d[:, j], result.tau[:, j]
        e = (qd - q)[sel]
        row: dict[str, Any] = {
            "joint": name,
            "rms_error_rad": float(np.sqrt(np.mean(e**2))) if e.size else None,
            "peak_error_rad": float(np.max(np.abs(e))) if e.size else None,
        }
        ripple = (tau - _moving_average(tau, window))[sel]
        row["rms_torque_ripple_Nm"] = float(np.sqrt(np.mean(ripple**2))) if ripple.size else None
        i0 = int(np.argmax(sel)) if sel.any() else 0
        moves = result.metadata.get("scenario", {}).get("moves")
        segments = _segments(t, moves) if moves else [(i0, t.size)]
        responses = [_torque_response(t, tau, a, b) for a, b in segments]
        # none when a move never settles in the run, or when the run ends before the first move starts
        row["torque_response_s"] = None if not responses or None in responses else max(
            r for r in responses if r is not None
        )
        steps = [m for a, b in segments if (m := _step_metrics(t, q, qd, a, b)) is not None]
        if not steps:
            row.update({"rise_time_s": None, "overshoot_pct": None, "settling_time_s": None})
        else:  # the worst move
            rises = [m[0] for m in steps]
            settles = [m[2] for m in steps]
            row["rise_time_s"] = None if None in rises else max(r for r in rises if r is not None)
            row["overshoot_pct"] = max(m[1] for m in steps)
            row["settling_time_s"] = None if None in settles else max(x for x in settles if x is not None)
        out.append({k: row.get(k) for k in ("joint", *METRICS)})
    return out
