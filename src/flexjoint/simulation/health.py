"""Signs of an unstable or overdriven loop in a simulation that stayed finite.

The divergence check of the loop fires only when a state leaves the finite range; a torque
limit keeps an unstable loop bounded, and the link then runs off while the command sits at
the limit. :func:`loop_health` reads a finished run and names what an engineer would call
not working:

* **saturation**: a motor's command at its torque limit in more than
  :data:`SATURATION_SHARE` of the control periods (the command budget is exhausted, or the
  loop fights an instability with all it has);
* **runaway**: a joint's error ``|q_d - q|`` [rad] that, over the last window of the run
  (a tenth of it, at least :data:`WINDOW_S`), exceeds the reference's own span on that joint
  by more than :data:`RUNAWAY_RAD` and is still larger than over the window before: the
  link is further from its target than any commanded motion explains, and not coming back.

Each flag names the motor or joint and the time it began [s]. :func:`simulate` records
them in ``metadata["health"]`` (a list, empty for a healthy run); the API raises nothing.
The command line prints each as a warning and exits with code 3 under ``--strict``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._checks import FloatArray

__all__ = ["RUNAWAY_RAD", "SATURATION_SHARE", "WINDOW_S", "describe", "loop_health"]

#: share of the periods at a torque limit above which a motor is flagged [-]
SATURATION_SHARE = 0.05
#: how far beyond the reference's span a joint's final error must be to be a runaway [rad]
RUNAWAY_RAD = 0.05
#: the shortest window over which the final error is judged [s]
WINDOW_S = 0.05


def loop_health(
    t: FloatArray,
    q_d: FloatArray,
    q: FloatArray,
    u_m: FloatArray,
    torque_limit: FloatArray | None,
    joints: tuple[str, ...],
) -> list[dict[str, Any]]:
    """The flags of a run (module doc): ``t`` ``(N,)`` [s], ``q_d``, ``q`` ``(N, n)`` [rad], ``u_m`` ``(N, n)``
    [N m] after saturation, ``torque_limit`` ``(n,)`` [N m] or ``None`` (no limits)."""
    flags: list[dict[str, Any]] = []
    N = t.size
    if N < 2:
        return flags
    if torque_limit is not None:
        at_limit = np.abs(u_m) >= np.asarray(torque_limit, dtype=float)[None, :] * (1.0 - 1e-12)
        shares = np.count_nonzero(at_limit, axis=0) / N if at_limit.any() else np.zeros(u_m.shape[1])
        for k in range(u_m.shape[1]):
            share = float(shares[k])
            if share > SATURATION_SHARE:
                flags.append({
                    "kind": "saturation", "motor": k + 1, "time_s": float(t[int(np.argmax(at_limit[:, k]))]),
                    "share": share,
                })  # fmt: skip
    dt = float(t[1] - t[0])
    w = max(1, round(max(WINDOW_S, 0.1 * float(t[-1] - t[0])) / dt))
    if N >= 2 * w:
        err = np.abs(q_d - q)
        by_joint = np.ascontiguousarray(q_d.T)  # a row per joint: numpy reduces rows several times faster than columns
        span = by_joint.max(axis=1) - by_joint.min(axis=1)
        last = err[-w:].max(axis=0)
        before = err[-2 * w : -w].max(axis=0)
        for j, name in enumerate(joints):
            bound = span[j] + RUNAWAY_RAD
            if last[j] > bound and last[j] > before[j]:
                flags.append({
                    "kind": "runaway", "joint": name, "time_s": float(t[int(np.argmax(err[:, j] > bound))]),
                    "error_rad": float(last[j]),
                })  # fmt: skip
    return flags


def describe(flag: dict[str, Any]) -> str:
    """One line for a flag of :func:`loop_health`."""
    if flag["kind"] == "saturation":
        return (
            f"motor {flag['motor']} is at its torque limit in {100 * flag['share']:.0f} % of the periods (from t = "
            f"{flag['time_s']:.3g} s): the loop is unstable or the command exceeds what the motor can give"
        )
    return (
        f"joint {flag['joint']} runs away: its error grows to {flag['error_rad']:.3g} rad at the end, beyond the "
        f"reference's motion since t = {flag['time_s']:.3g} s; the closed loop is unstable"
    )
