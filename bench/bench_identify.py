"""Identification with offsets and delays: accuracy and time against the fit without them, in one run.

Issue "Identification on real measurements": an offset of 0.3 N m found within
0.05 N m, a delay of 1 ms within 0.2 ms, the stiffness within 2 %; a delay beyond
the bound warned about.

Records of the built-in test-bed (``simulate_experiment``, the default multisine of
``duration`` s, the default sensors), each with a known measurement chain:

* ``clean``; ``offset``: 0.3 N m on ``tau_1``;
* ``torque late``: both torque columns 1 ms late, at 2 kHz and at 3 kHz (three samples, the issue's case);
* ``mixed``: an offset on ``tau_2``, ``theta_m_1`` 0.4 ms, ``tau_1`` 1.3 ms and ``q_2`` 0.7 ms late;
* ``beyond``: ``tau_2`` 8 ms late against the bound of 10 samples (5 ms).

Each is identified twice: without the measurement model (``offsets=False, delays=False``:
the fit before it, the baseline) and with it (the default). Printed: the largest
stiffness error, the largest offset and delay errors, whether the result calls itself
trustworthy, and the times (best of ``repeats``, the two interleaved, wall clock) with the
ratio full / plain per case, then the largest ratio against the issue's goal: the fit with
offsets and delays at most twice the plain fit's time on every case, in the same run
(``docs/identification.md``, "Delays": where the time goes). The times are the machine's:
another process on its cores lengthens both fits, a ratio less.
Run: python bench/bench_identify.py
"""

from __future__ import annotations

import time

import numpy as np

from flexjoint.identification import identify, multisine, simulate_experiment
from flexjoint.model import MeasurementChain, load_model
from flexjoint.model.measurement import delay_columns

CASES: dict[str, tuple[float, dict[str, float], dict[str, float]]] = {
    "clean": (2000.0, {}, {}),
    "offset": (2000.0, {"tau_1": 0.3}, {}),
    "torque late, 2 kHz": (2000.0, {}, {"tau_1": 1e-3, "tau_2": 1e-3}),
    "torque late, 3 kHz": (3000.0, {}, {"tau_1": 1e-3, "tau_2": 1e-3}),
    "mixed": (2000.0, {"tau_2": -0.2}, {"theta_m_1": 0.4e-3, "tau_1": 1.3e-3, "q_2": 0.7e-3}),
    "beyond": (2000.0, {}, {"tau_2": 8e-3}),
}


#: The issue's goal: the fit with offsets and delays at most this many times the plain fit's time, per case.
GOAL = 2.0


def main(duration: float = 20.0, repeats: int = 3, quiet: bool = False, cases: list[str] | None = None) -> dict:
    """Measure and print; return per case the errors and the best times of both fits."""
    say = (lambda *a: None) if quiet else print
    robot = load_model("testbed-45")
    nz = robot.K != 0
    out: dict[str, dict[str, float]] = {}
    say(f"testbed-45, multisine 0.5-40 Hz, {duration:g} s; best of {repeats}")
    head = (f"{'case':<20} {'K err, plain':>13} {'K err':>7} {'offset err':>11} {'delay err':>10} "
            f"{'trusted':>8} {'t plain':>8} {'t':>7} {'ratio':>7}")  # fmt: skip
    say(head)
    for name in cases or list(CASES):
        rate, offsets, delays = CASES[name]
        t, current = multisine(robot, rate_hz=rate, duration=duration)
        data = simulate_experiment(robot, t, current, measurement=MeasurementChain.create(2, offsets, delays))
        times: dict[str, list[float]] = {"plain": [], "full": []}
        results = {}
        for _ in range(repeats):
            for label, kw in (("plain", {"offsets": False, "delays": False}), ("full", {})):
                t0 = time.perf_counter()
                results[label] = identify(data, robot, **kw)  # type: ignore[arg-type]
                times[label].append(time.perf_counter() - t0)
        plain, full = results["plain"], results["full"]
        k_err = {k: float(np.max(np.abs((r.robot.K - robot.K)[nz] / robot.K[nz]))) for k, r in results.items()}
        off_err = max(abs(full.offsets[c] - offsets.get(c, 0.0)) for c in full.offsets)
        dly_err = max(abs(full.delays_s[c] - delays.get(c, 0.0)) for c in delay_columns(2))
        row = {
            "K_error_plain": k_err["plain"], "K_error": k_err["full"], "offset_error_Nm": off_err,
            "delay_error_s": dly_err, "trustworthy": float(full.trustworthy),
            "trustworthy_plain": float(plain.trustworthy), "time_plain_s": min(times["plain"]),
            "time_s": min(times["full"]), "warnings": float(len(full.warnings)),
        }  # fmt: skip
        row["ratio"] = row["time_s"] / row["time_plain_s"]
        out[name] = row
        say(f"{name:<20} {100 * row['K_error_plain']:>12.2f}% {100 * row['K_error']:>6.2f}% "
            f"{row['offset_error_Nm']:>8.4f} Nm {1e3 * row['delay_error_s']:>7.4f}ms "
            f"{'yes' if full.trustworthy else 'NO':>8} {row['time_plain_s']:>7.2f}s {row['time_s']:>6.2f}s "
            f"{row['ratio']:>5.2f}x")  # fmt: skip
    say("'plain': offsets=False, delays=False (the fit without the measurement model, which also judges itself "
        "with the residual checks: trusted " + ", ".join(
            f"{k}: {'yes' if v['trustworthy_plain'] else 'NO'}" for k, v in out.items()) + ")")  # fmt: skip
    worst = max(out, key=lambda k: out[k]["ratio"])
    say(f"largest ratio full / plain: {out[worst]['ratio']:.2f} ({worst}); the goal: at most {GOAL:g}")
    return out


if __name__ == "__main__":
    main()
