"""Benchmark: how long a controller design takes (figures only, no pass/fail on time).

Reports the median wall time (``time.perf_counter``) of :func:`flexjoint.design_mimo`
and :func:`flexjoint.design_siso`

* for the built-in coupled test-bed ``testbed-45`` (one differential pair), and
* for a 7-joint robot of one single joint and three coupled pairs (differential
  gears, the layout of the DLR medical robot in [LeTien2007]), built below,

and, for contrast, python-control's general pole placer ``control.place`` on one
coupled pair as a whole: the 8th-order design model after torque feedback (eq. 23),
state ``[theta, dtheta, q, dq]`` of both joints, two inputs ``w``.

Target: under 2 ms for the 7-joint design (median, MIMO, default rule).

Run::

    python bench/bench_design.py [--repetitions 200]
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from collections.abc import Callable
from typing import Any

import control
import numpy as np

import flexjoint
from flexjoint import ConstantInertia, FlexibleJointRobot, Motors, design_mimo, design_siso
from flexjoint.design.mode_gains import place_mode
from flexjoint.model import make_group

#: The stated target for the 7-joint design [s].
TARGET_7_JOINTS = 2e-3


def seven_joint_robot() -> FlexibleJointRobot:
    """One single joint (j1) and three differential pairs (j2-j3, j4-j5, j6-j7), realistic numbers.

    Each pair's stiffness is built like the test-bed's (``model/library/testbed-45.yaml``):
    two motor-side springs ``c1 = 2 c2`` through the differential (``T K_m^-1 T^T``) in series
    with the output shafts ``K_g = diag(g_a, g_b)``; the damping likewise from the harmonic
    drives (``d = eta c``) plus a diagonal bearing part, so it is not proportional to K.
    ``M`` is a full (not block diagonal) constant 7x7 mass matrix of an arm of about 10 kg:
    diagonal from the shoulder (2.5 kg m^2) down to the wrist (6e-3 kg m^2), neighbouring
    joints correlated (``M = S C S``, ``C_ij = 0.3^|i-j|``).
    """
    joints = [f"j{i}" for i in range(1, 8)]
    T = flexjoint.differential_gear()
    groups = [make_group(["j1"], joints, 4000.0, 6.0, None, where="groups[0]")]
    T_inv = np.linalg.inv(T)
    # per pair (shoulder, elbow = the test-bed's values, wrist): motor spring c2 [N m/rad],
    # output shaft g_b [N m/rad], harmonic-drive loss eta [s], output bearings [N m s/rad]
    pairs = (
        (["j2", "j3"], 2200.0, 48000.0, 2.8e-4, (5.0, 0.3)),
        (["j4", "j5"], 1073.1, 23586.4, 2.8e-4, (2.99, 0.1)),
        (["j6", "j7"], 400.0, 9000.0, 3.0e-4, (0.5, 0.05)),
    )
    for gi, (pair, c2, g_b, eta, bearings) in enumerate(pairs, start=1):
        K_m = np.diag([2.0 * c2, c2])
        K_g = np.diag([2.0 * g_b, g_b])
        K = np.linalg.inv(T @ np.linalg.inv(K_m) @ T.T + np.linalg.inv(K_g))
        D = T_inv.T @ (eta * K_m) @ T_inv + np.diag(bearings)
        groups.append(make_group(pair, joints, 0.5 * (K + K.T), 0.5 * (D + D.T), "differential", where=f"groups[{gi}]"))
    s = np.sqrt([2.5, 2.2, 0.9, 0.68, 0.0057, 0.03, 0.006])
    idx = np.arange(7)
    C = 0.3 ** np.abs(idx[:, None] - idx[None, :])
    M = s[:, None] * C * s[None, :]
    motors = Motors.create([0.4, 0.25, 0.25, 0.1492, 0.1492, 0.05, 0.05])
    rigid = ConstantInertia(M, [0.0, 60.0, 25.0, 18.076, 0.0, 1.5, 0.2])
    return FlexibleJointRobot("arm-7", tuple(joints), tuple(groups), motors, rigid, "benchmark 7-joint arm")


def median_time(fn: Callable[[], Any], repetitions: int) -> float:
    """Median of ``repetitions`` timed calls [s], after one warm-up call."""
    fn()
    times = []
    for _ in range(repetitions):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def pair_design_model(robot: FlexibleJointRobot, group: int, lambda_J: float) -> tuple[np.ndarray, np.ndarray]:
    """``A`` (8, 8), ``B`` (8, 2) of one coupled pair after torque feedback (eq. 23), ``M`` at q = 0.

    ``w = lambda_J K thdd + K (theta - q) + D (dtheta - dq)``, ``K (theta - q) + D (dtheta - dq) = M qdd``.
    """
    K, D = robot.block(robot.K, group), robot.block(robot.D, group)
    M = robot.block(robot.mass_matrix(np.zeros(robot.n)), group)
    Ji, Mi = np.linalg.inv(lambda_J * K), np.linalg.inv(M)
    Z, eye = np.zeros((2, 2)), np.eye(2)
    A = np.block(
        [
            [Z, eye, Z, Z],
            [-Ji @ K, -Ji @ D, Ji @ K, Ji @ D],
            [Z, Z, Z, eye],
            [Mi @ K, Mi @ D, -Mi @ K, -Mi @ D],
        ]
    )
    B = np.vstack([Z, Ji, Z, Z])
    return A, B


def main(repetitions: int = 200, place_repetitions: int = 5, quiet: bool = False) -> dict[str, float]:
    """Run the benchmark, print the figures, return them (seconds)."""
    say = (lambda *a: None) if quiet else print

    def row(label: str, what: str, seconds: float, extra: str = "") -> None:
        say(f"  {label:<26} {what:<24} {1e3 * seconds:9.3f} ms{extra}")

    testbed = flexjoint.load_model("testbed-45")
    arm = seven_joint_robot()
    out: dict[str, float] = {}
    say(f"flexjoint design benchmark: median of {repetitions} runs (time.perf_counter)")
    for label, robot in (("testbed-45", testbed), ("arm-7", arm)):
        for fn in (design_mimo, design_siso):
            key = f"{fn.__name__}[{label}]"
            out[key] = median_time(lambda fn=fn, robot=robot: fn(robot), repetitions)
            row(key, f"{robot.n} joints, {len(robot.groups)} groups", out[key])
    poles_arm = [list(-np.array([0.8, 1.0, 1.25, 1.5]) / np.sqrt(m.M_Q)) for m in design_mimo(arm).modes]
    key = "design_mimo[arm-7, poles]"
    out[key] = median_time(lambda: design_mimo(arm, poles=poles_arm), repetitions)
    row("design_mimo[arm-7]", f"{arm.n} joints, given poles", out[key])
    out["place_mode"] = median_time(lambda: place_mode(1e-4, 5e-5, 1e-3, [-50.0, -60.0, -70.0, -80.0]), repetitions)
    row("place_mode (one mode)", "closed form, 4 poles", out["place_mode"])

    # contrast: a general MIMO placer on one coupled pair (8 states, 2 inputs)
    gains = design_mimo(arm, poles=poles_arm)
    A, B = pair_design_model(arm, 2, gains.lambda_J)  # the j4-j5 pair
    pair_poles = np.concatenate([poles_arm[i] for i, m in enumerate(gains.modes) if m.group == 2])
    times = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(place_repetitions):
            t0 = time.perf_counter()
            F = control.place(A, B, pair_poles)
            times.append(time.perf_counter() - t0)
    note = "; its robustness iteration did not converge" if any("onvergence" in str(w.message) for w in caught) else ""
    out["control.place[pair]"] = statistics.median(times)
    ev = np.linalg.eigvals(A - B @ F)
    err = max(np.min(np.abs(ev - p)) / abs(p) for p in pair_poles)
    row(
        "control.place (one pair)",
        "8 states, 2 inputs",
        out["control.place[pair]"],
        f"  (median of {place_repetitions}; worst pole error {err:.1e}{note})",
    )
    t7 = out["design_mimo[arm-7]"]
    verdict = "met" if t7 < TARGET_7_JOINTS else "NOT met"
    say(f"target: design_mimo of the 7-joint robot under {1e3 * TARGET_7_JOINTS:.0f} ms: {verdict} ({1e3 * t7:.3f} ms)")
    return out


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repetitions", type=int, default=200, help="timed runs per figure (default 200)")
    parser.add_argument("--place-repetitions", type=int, default=5, help="timed runs of control.place (default 5)")
    args = parser.parse_args()
    main(args.repetitions, args.place_repetitions)
