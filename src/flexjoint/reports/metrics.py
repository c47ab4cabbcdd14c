"""Performance metrics of a simulation, per joint (link coordinates).

With ``t0`` the scenario's event time (step, start of motion or of the disturbance):

* ``rise_time_s``: from 10 % to 90 % of the commanded change of ``q`` [s];
* ``overshoot_pct``: how far ``q`` goes past the commanded change [%];
* ``settling_time_s``: from ``t0`` until ``q`` stays within 2 % of the change around
  its final target [s] (``None`` when it never settles within the run);
* ``rms_error_rad``, ``peak_error_rad``: of ``q_d - q`` from ``t0`` on [rad];
* ``rms_torque_ripple_Nm``: RMS of the joint torque minus its centred 5 ms moving
  average, from ``t0`` on [N m]: the torque noise the paper's Fig. 5 shows;
* ``torque_response_s``: from ``t0`` until the joint torque first reaches 90 % of its
  largest deviation from its value at ``t0`` [s].

The step metrics are ``None`` for a joint whose commanded change is zero.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._checks import FloatArray
from ..simulation.result import SimulationResult

__all__ = ["METRICS", "metrics"]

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


def _event_time(result: SimulationResult) -> float:
    sc = result.metadata.get("scenario", {})
    for key in ("t_step", "t_on"):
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


def metrics(result: SimulationResult) -> list[dict[str, Any]]:
    """One dict per joint with the metrics of the module doc (``joint`` names the joint)."""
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
        dev = np.abs(tau[i0:] - tau[i0])
        k90 = _first(dev >= 0.9 * dev.max()) if dev.size and dev.max() > 0 else None
        row["torque_response_s"] = None if k90 is None else float(t[i0 + k90] - t0)
        q0, qf = float(qd[0]), float(qd[-1])
        amp = qf - q0
        if abs(amp) < 1e-12:
            row.update({"rise_time_s": None, "overshoot_pct": None, "settling_time_s": None})
        else:
            y = (q[i0:] - q0) / amp
            k10, k90y = _first(y >= 0.1), _first(y >= 0.9)
            row["rise_time_s"] = None if k10 is None or k90y is None else float((k90y - k10) * dt)
            row["overshoot_pct"] = float(max(0.0, float(np.max(y)) - 1.0) * 100.0)
            outside = np.abs(q[i0:] - qf) > 0.02 * abs(amp)
            if outside[-1]:
                row["settling_time_s"] = None
            else:
                last = np.flatnonzero(outside)
                row["settling_time_s"] = float(t[i0 + last[-1] + 1] - t0) if last.size else 0.0
        out.append({k: row.get(k) for k in ("joint", *METRICS)})
    return out
