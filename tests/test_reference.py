"""Smooth references (issue 14): analytic derivatives up to the fourth, continuity at the joins, and the
checks of a sampled reference, each with its message."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import flexjoint as fj
from flexjoint.model import FlexibleJointRobot
from flexjoint.simulation.reference import (
    from_samples,
    load_reference,
    read_reference_csv,
    rest_to_rest,
    smooth_step,
    through_waypoints,
)


def test_the_rest_to_rest_polynomial() -> None:
    x = np.array([0.0, 1.0])
    assert smooth_step(x).tolist() == [0.0, 1.0]
    for k in range(1, 5):  # derivatives 1..4 vanish at both ends
        np.testing.assert_allclose(smooth_step(x, k), 0.0, atol=1e-9)
    xs = np.linspace(0, 1, 2001)
    assert np.all(np.diff(smooth_step(xs)) >= 0.0)  # monotone: a move stays between its waypoints
    assert smooth_step(np.array([-0.5, 1.5]), 1).tolist() == [0.0, 0.0]
    with pytest.raises(fj.ValidationError, match=r"order: expected a derivative order 0..4, got 5"):
        smooth_step(xs, 5)


@settings(max_examples=15, deadline=None)
@given(a=st.floats(-0.3, 0.3), b=st.floats(-0.3, 0.3), move=st.floats(0.2, 2.0), dwell=st.floats(0.0, 0.5))
def test_moves_have_continuous_derivatives_that_are_the_derivatives(
    testbed: FlexibleJointRobot, a: float, b: float, move: float, dwell: float
) -> None:
    ref = through_waypoints(testbed, [[0.0, 0.0], [a, b], [b, -a]], move_time=move, dwell=dwell)
    t = np.linspace(-0.1, ref.t_end + 0.1, 40001)
    h = t[1] - t[0]
    D = ref.derivatives(t)
    for k in range(4):  # each derivative is the time derivative of the one before (central differences)
        fd = (D[k][2:] - D[k][:-2]) / (2 * h)
        scale = max(float(np.max(np.abs(D[k + 1]))), 1e-12)
        assert float(np.max(np.abs(fd - D[k + 1][1:-1]))) <= 2e-3 * scale + 1e-9, k
    for k in range(5):  # no jumps, even in the fourth derivative, at the joins of moves and rests
        scale = max(float(np.max(np.abs(D[k]))), 1e-12)
        assert float(np.max(np.abs(np.diff(D[k], axis=0)))) <= 0.02 * scale + 1e-12, k
    np.testing.assert_allclose(ref(np.array([ref.t_end + 1.0]))[0], [b, -a], atol=1e-12)


def test_rest_to_rest_and_the_limits(testbed: FlexibleJointRobot) -> None:
    ref = rest_to_rest(testbed, [0.0, 0.0], [0.1, -0.2], t_start=0.2, move_time=0.5)
    assert ref.t_start == 0.2 and ref.t_end == pytest.approx(0.7)
    np.testing.assert_allclose(ref(np.array([0.0, 0.45, 1.0])), [[0, 0], [0.05, -0.1], [0.1, -0.2]], atol=1e-12)
    arm = fj.load_model(Path(__file__).parent / "data" / "gripper_arm" / "arm.yaml")
    with pytest.raises(fj.ValidationError, match=r"waypoints\[1\]: expected joint arm_joint4 within its limits"):
        through_waypoints(arm, [arm.home, np.zeros(7)])
    with pytest.raises(fj.ValidationError, match=r"move_time: expected positive move times"):
        through_waypoints(testbed, [[0, 0], [0.1, 0.1]], move_time=-1.0)


def sampled(testbed: FlexibleJointRobot, rate: float = 500.0, duration: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, duration, 1.0 / rate)
    return t, np.stack([0.1 * np.sin(np.pi * t), 0.05 * (1 - np.cos(0.6 * np.pi * t))], axis=1)


def test_a_sampled_reference_and_its_derivatives(testbed: FlexibleJointRobot) -> None:
    t, Q = sampled(testbed)
    ref = from_samples(testbed, t, Q)
    tt = np.linspace(0.5, 2.5, 200)
    w = np.pi
    exact = [0.1 * np.sin(w * tt), 0.1 * w * np.cos(w * tt), -0.1 * w**2 * np.sin(w * tt),
             -0.1 * w**3 * np.cos(w * tt), 0.1 * w**4 * np.sin(w * tt)]  # fmt: skip
    for k in range(5):
        err = float(np.max(np.abs(ref.derivative(tt, k)[:, 0] - exact[k])))
        assert err <= 1e-3 * 0.1 * w**k, (k, err)  # measured: 3e-4 for the fourth (least squares, 20 ms knots)
    np.testing.assert_allclose(ref.start, Q[0], atol=1e-6)  # a least-squares fit: near the first sample
    assert ref.t_start == 0.0 and ref.t_end == pytest.approx(t[-1])


def write_csv(path: Path, header: list[str], rows: np.ndarray) -> Path:
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(f"{v:.17g}" for v in r) for r in rows) + "\n")
    return path


def test_the_reference_csv_and_its_refusals(testbed: FlexibleJointRobot, tmp_path: Path) -> None:
    t, Q = sampled(testbed)
    header = ["t", "q_d_j4", "q_d_j5", "tau_j4"]
    rows = np.column_stack([t, Q, np.zeros_like(t)])
    ref = load_reference(write_csv(tmp_path / "ok.csv", header, rows), testbed)
    np.testing.assert_allclose(ref(t[:5]), Q[:5], atol=1e-6)
    assert read_reference_csv is load_reference  # the former name

    def refused(name: str, data: np.ndarray, match: str, head: list[str] = header) -> None:
        path = write_csv(tmp_path / name, head, data)
        with pytest.raises(fj.DataError, match=match):
            load_reference(path, testbed)

    refused("missing.csv", rows[:, :2], r"missing\.csv: expected the columns t, q_d_j4, q_d_j5, got missing q_d_j5",
            head=["t", "q_d_j4"])  # fmt: skip
    nan = rows.copy()
    nan[7, 2] = np.nan
    refused("nan.csv", nan, r"nan\.csv: row 8, column q_d_j5: expected a finite position \[rad\], got NaN")
    unsorted = rows.copy()
    unsorted[[10, 11]] = unsorted[[11, 10]]
    refused(
        "unsorted.csv",
        unsorted,
        r"unsorted\.csv: row 12: expected strictly increasing times t \[s\], got a time earlier",
    )
    dup = rows.copy()
    dup[21, 0] = dup[20, 0]
    refused("dup.csv", dup, r"dup\.csv: row 22: expected strictly increasing times t \[s\], got a duplicate time")
    gap = np.delete(rows, slice(100, 110), axis=0)
    refused("gap.csv", gap, r"gap\.csv: row 101: expected evenly spaced samples \(median step 0.002 s\), got a gap")
    coarse = np.column_stack([np.arange(0.0, 3.0, 0.1), 0.1 * np.sin(3 * np.pi * np.arange(0.0, 3.0, 0.1)),
                              np.zeros(30), np.zeros(30)])  # fmt: skip  (1.5 Hz at 10 Hz)
    refused("coarse.csv", coarse, r"coarse\.csv: expected a sample rate and digits that resolve the third derivative "
            r"the feed-forward needs .*got 10 Hz, which changes it by \d+ % at best \(write the samples at a higher "
            r"rate or with more digits")  # fmt: skip
    rounded = rows.copy()
    rounded[:, 1:3] = np.round(rounded[:, 1:3], 4)
    refused("rounded.csv", rounded, r"rounded\.csv: expected samples a spline follows within 1e-05 rad RMS \(written "
            r"with at least 6 decimals, a motion slower than the knots\), got [0-9.e-]+ rad RMS with knots every")
    with pytest.raises(fj.DataError, match=r"nope\.csv: expected a reference CSV file, got no such file"):
        load_reference(tmp_path / "nope.csv", testbed)


def test_a_sampled_reference_within_the_joint_limits(tmp_path: Path) -> None:
    arm = fj.load_model(Path(__file__).parent / "data" / "gripper_arm" / "arm.yaml")
    t = np.arange(0.0, 2.0, 0.002)
    Q = np.repeat(arm.home[None, :], t.size, axis=0)
    Q[:, 3] += 3.0 * np.sin(np.pi * t) ** 2  # joint 4 pushed up through its upper limit
    k = int(np.flatnonzero(Q[:, 3] > -0.0698)[0])
    with pytest.raises(fj.DataError, match=rf"planner: row {k + 1}: expected joint arm_joint4 within its limits"):
        from_samples(arm, t, Q, source="planner")
    with pytest.raises(fj.DataError, match=r"planner: expected at least 12 samples"):
        from_samples(arm, t[:5], Q[:5], source="planner")


def planned(robot: FlexibleJointRobot, kind: str, rate: float = 1000.0, move: float = 1.0) -> tuple[np.ndarray, ...]:
    """A planner's rest-to-rest move of every joint by 0.1 rad (alternating signs) and back, sampled at ``rate``
    [Hz] and written with 6 decimals: a minimum-jerk profile (the 7th-order polynomial, continuous to the third
    derivative) or a jerk-limited one (an S-curve of seven constant-jerk phases, continuous in acceleration)."""
    t = np.arange(0.0, 2 * move + 1.0 + 1e-12, 1.0 / rate)

    def profile(x: np.ndarray) -> np.ndarray:
        x = np.clip(x, 0.0, 1.0)
        if kind == "minimum-jerk":
            return 35 * x**4 - 84 * x**5 + 70 * x**6 - 20 * x**7
        u = np.linspace(0.0, 1.0, 7001)  # jerk +1, 0, -1, 0, -1, 0, +1 in sevenths, integrated three times
        jerk = np.array([1, 0, -1, 0, -1, 0, 1], dtype=float)[np.minimum((u * 7).astype(int), 6)]
        s = np.cumsum(np.cumsum(np.cumsum(jerk)))
        return np.interp(x, u, s / s[-1])

    sign = np.where(np.arange(robot.n) % 2 == 0, 1.0, -1.0)
    s = profile((t - 0.5) / move) - profile((t - 0.5 - move) / move)
    return t, np.round(robot.operating_point + 0.1 * sign * s[:, None], 6)


@pytest.mark.parametrize("kind", ["minimum-jerk", "jerk-limited"])
@pytest.mark.parametrize("rate", [100.0, 1000.0])
def test_a_planners_move_written_with_six_decimals_is_accepted(testbed: FlexibleJointRobot, kind: str,
                                                                rate: float) -> None:  # fmt: skip
    t, Q = planned(testbed, kind, rate)
    ref = from_samples(testbed, t, Q, source="plan.csv")
    assert re.fullmatch(r"samples of plan\.csv \(degree-5 spline, knots every (20|40|80) ms: within [0-9.e-]+ rad RMS "
                        r"of the samples, the jerk to [0-9.]+ % \(every other sample dropped\)\)", ref.kind), ref.kind
    np.testing.assert_allclose(ref(t), Q, atol=2e-5)  # within the rounding and the fit [rad]
