"""Tracking with the feed-forward (issue 14): the law on the errors to the reference state plus u_d."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.design.budget import budget_design
from flexjoint.model import FlexibleJointRobot, Sensors
from flexjoint.reports.metrics import motor_metrics
from flexjoint.runtime.controller import StateFeedbackController
from flexjoint.runtime.feedforward import reference_states
from flexjoint.simulation.reference import load_reference, through_waypoints


def constant(robot: FlexibleJointRobot, q0: np.ndarray, duration: float = 0.3) -> fj.Scenario:
    ref = through_waypoints(robot, [q0, q0], move_time=duration, dwell=0.0)
    return fj.Scenario.from_reference(robot, ref)


@pytest.mark.parametrize("method", ["mimo", "siso"])
def test_a_constant_reference_gives_the_regulator(testbed: FlexibleJointRobot, method: str) -> None:
    gains = (fj.design_mimo if method == "mimo" else fj.design_siso)(testbed)
    ctrl = StateFeedbackController(testbed, gains)
    q0 = np.array([0.2, -0.1])
    t = np.arange(0.0, 0.05, 1 / 3000)
    D = np.zeros((5, t.size, 2))
    D[0] = q0
    S = reference_states(testbed, t, D, model=gains.controller_model(testbed.K, testbed.D, testbed.J))
    u_track, th_track = ctrl.tracking_offsets(S)
    u_reg, th_reg = ctrl.offsets(S.q_d)
    np.testing.assert_allclose(u_track, u_reg, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(th_track, th_reg, rtol=1e-12, atol=1e-14)
    # and the whole run is the regulator's, sample for sample
    sc = constant(testbed, q0)
    a = fj.simulate(testbed, gains, sc, seed=3)
    b = fj.simulate(testbed, gains, sc, seed=3, feedforward=True)
    np.testing.assert_allclose(b.u_m, a.u_m, rtol=1e-9, atol=1e-9)
    assert b.metadata["feedforward"] is True and a.metadata["feedforward"] is False


def largest_rms(res: fj.SimulationResult) -> float:
    return float(np.max(np.sqrt(np.mean((res.q_d - res.q) ** 2, axis=0))))


@pytest.mark.parametrize("name", ["testbed-45", "medical-7dof"])
def test_feedforward_lowers_the_tracking_error_twenty_times(name: str) -> None:
    """Same gains, same noise seed, friction with the observer: the largest per-joint RMS error falls by at
    least 20 (measured: 138 on the test-bed, 77 on the arm) and no motor is clipped."""
    robot = fj.load_model(name)
    gains = budget_design(robot).gains
    assert gains is not None
    amp = 0.1 * np.where(np.arange(robot.n) % 2 == 0, 1.0, -1.0)
    q0 = robot.operating_point
    ref = through_waypoints(robot, [q0, q0 + amp, q0 - amp, q0], move_time=1.0, dwell=0.3)
    sc = fj.Scenario.from_reference(robot, ref)
    regulator = fj.simulate(robot, gains, sc, seed=0)
    tracking = fj.simulate(robot, gains, sc, seed=0, feedforward=True)
    ratio = largest_rms(regulator) / largest_rms(tracking)
    assert ratio >= 20.0, ratio
    assert all(m["saturation_pct"] == 0.0 for m in motor_metrics(tracking))


def test_on_an_ideal_plant_the_error_is_the_integration_error(testbed: FlexibleJointRobot) -> None:
    """Ideal sensors, no friction, the exact model: the tracking error falls with the controller rate."""
    robot = dataclasses.replace(testbed, motors=dataclasses.replace(testbed.motors, friction=None))
    gains = fj.design_mimo(robot)
    ref = through_waypoints(robot, [[0.0, 0.0], [0.2, -0.15], [0.0, 0.0]], move_time=0.5, dwell=0.1)
    sc = fj.Scenario.from_reference(robot, ref)
    errors = [
        float(np.max(np.abs(fj.simulate(robot, gains, sc, rate_hz=rate, sensors=Sensors.ideal(), friction=False,
                                        feedforward=True).q - ref(np.arange(0, sc.duration + 1e-12, 1 / rate)))))
        for rate in (1500.0, 6000.0)
    ]  # fmt: skip
    assert errors[0] < 1e-4 and errors[1] < errors[0] / 3.0, errors


def test_what_tracking_refuses(testbed: FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    gains = testbed_mimo
    with pytest.raises(fj.ValidationError, match=r"feedforward: expected a scenario with a smooth reference"):
        fj.simulate(testbed, gains, fj.step(testbed), feedforward=True)
    ref = through_waypoints(testbed, [[0.1, 0.0], [0.2, 0.0]])
    with pytest.raises(fj.ValidationError, match=r"q_start: expected the reference's first sample \[0.1, 0.0\] rad"):
        fj.Scenario.from_reference(testbed, ref, q_start=[0.0, 0.0])
    assert fj.Scenario.from_reference(testbed, ref, q_start=[0.1, 0.0]).q_start.tolist() == [0.1, 0.0]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "scenario"), [("testbed-45", "trajectory"), ("medical-7dof", "point_to_point")])
def test_the_cli_feedforward_on_the_built_in_scenarios(name: str, scenario: str, tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """Issue 14, done when 1: the same gains and noise seed, with and without --feedforward: the largest
    per-joint RMS error falls at least 20 times, and no motor command is clipped."""
    import json

    from flexjoint.cli import main

    gains = tmp_path / "g.json"
    assert main(["design", name, "--scenario", "none", "-o", str(gains)]) == 0
    capsys.readouterr()
    runs = {}
    for ff in ([], ["--feedforward"]):
        assert main(["simulate", name, "--gains", str(gains), "--scenario", scenario, "--json", *ff]) == 0
        runs[bool(ff)] = json.loads(capsys.readouterr().out)
    worst = {k: max(m["rms_error_rad"] for m in v["metrics"]) for k, v in runs.items()}
    assert worst[False] / worst[True] >= 20.0, worst
    assert all(m["saturation_pct"] == 0.0 for m in runs[True]["motors"])


def test_the_cli_reference_file(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """A smooth multi-joint motion sampled by a planner (generated here), with and without --feedforward;
    bad files and options are refused in one line."""
    import json

    from flexjoint.cli import main

    robot = fj.load_model("testbed-45")
    t = np.arange(0.0, 2.0, 0.002)
    s = np.sin(np.pi * t / 2.0) ** 2
    path = tmp_path / "plan.csv"
    rows = [f"{a:.6f},{0.12 * b:.9f},{-0.08 * b:.9f}" for a, b in zip(t, s, strict=True)]
    path.write_text("t,q_d_j4,q_d_j5\n" + "\n".join(rows) + "\n")
    gains = tmp_path / "g.json"
    budget_design(robot).gains.save(gains)  # type: ignore[union-attr]
    runs = {}
    for ff in ([], ["--feedforward"]):
        assert main(["simulate", "testbed-45", "--gains", str(gains), "--reference", str(path), "--json", *ff]) == 0
        runs[bool(ff)] = json.loads(capsys.readouterr().out)
    worst = {k: max(m["rms_error_rad"] for m in v["metrics"]) for k, v in runs.items()}
    assert worst[False] / worst[True] >= 20.0, worst
    assert all(m["saturation_pct"] == 0.0 for m in runs[True]["motors"])
    bad = tmp_path / "bad.csv"
    bad.write_text("t,q_d_j4\n" + "\n".join(r.rsplit(",", 1)[0] for r in rows) + "\n")
    assert main(["simulate", "testbed-45", "--gains", str(gains), "--reference", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"flexjoint: error: {bad}: expected the columns t, q_d_j4, q_d_j5, got missing q_d_j5"
    assert main(["simulate", "testbed-45", "--gains", str(gains), "--reference", str(path), "--q-start", "0.1,0"]) == 2
    assert "q_start: expected the reference's first sample [0.0, 0.0] rad" in capsys.readouterr().err
    assert main(["simulate", "testbed-45", "--gains", str(gains), "--scenario", "step", "--feedforward"]) == 2
    assert "--feedforward: expected a smooth reference" in capsys.readouterr().err


def test_smooth_built_in_scenarios(testbed: FlexibleJointRobot, arm: FlexibleJointRobot) -> None:
    """smooth=True: the same waypoints and move centres, degree-9 moves no faster in acceleration."""
    a = fj.make_scenario("point_to_point", arm)
    b = fj.make_scenario("point_to_point", arm, smooth=True)
    assert b.reference is not None and a.reference is None and a.duration == b.duration
    ends = np.array([m[1] for m in a.events["moves"]])
    mids = np.array([0.5 * (m[0] + m[1]) for m in a.events["moves"]])
    np.testing.assert_allclose(a.q_d(ends + 0.2), b.q_d(ends + 0.2), atol=1e-12)  # resting at the same waypoints
    np.testing.assert_allclose(a.q_d(mids), b.q_d(mids), atol=1e-12)  # halfway at the same time
    t = np.linspace(0.0, a.duration, 20001)
    h = t[1] - t[0]
    acc_a = np.max(np.abs(np.diff(a.q_d(t), 2, axis=0))) / h**2
    acc_b = np.max(np.abs(b.reference.derivative(t, 2)))
    assert acc_b <= acc_a * 1.001
    tr = fj.make_scenario("trajectory", testbed, smooth=True)
    assert tr.reference is not None and tr.events["smooth"] is True


def test_compare_with_and_without_the_feedforward(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    from flexjoint.cli import main

    robot = fj.load_model("testbed-45")
    cmp = fj.compare(robot, certified=False, feedforward=True)
    assert set(cmp.results) == {"SISO", "MIMO", "SISO+ff", "MIMO+ff"} and cmp.settings["feedforward"] is True
    assert cmp.settings["scenario"]["smooth"] is True
    for label in ("SISO", "MIMO"):  # the same gains, the same reference: the feed-forward only
        assert cmp.gains[label + "+ff"] is cmp.gains[label]
        np.testing.assert_array_equal(cmp.results[label].q_d, cmp.results[label + "+ff"].q_d)
        assert cmp.largest_rms_error(label + "+ff") < cmp.largest_rms_error(label) / 3.0
    report = cmp.write_report(tmp_path / "r").read_text()
    assert "## Tracking with and without the feed-forward" in report and "| MIMO |" in report
    with pytest.raises(fj.ValidationError, match=r"feedforward: expected a smooth reference"):
        fj.compare(robot, scenario="step", feedforward=True, certified=False)
    assert main(["compare", "testbed-45", "--no-certified", "--feedforward", "-o", str(tmp_path / "c")]) == 0
    assert "tracking, largest RMS position error [rad]: regulator -> with feed-forward" in capsys.readouterr().out


def test_what_flexjoint_says_about_tracking(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """certify --reference: the frozen-time check along the reference and the statement that tracking is not
    proved (the proof covers regulation); a gravity-free constant-inertia plant has linear error dynamics."""
    import json

    from flexjoint.cli import main
    from flexjoint.model import ConstantInertia
    from flexjoint.stability.tracking import along_reference

    robot = fj.load_model("testbed-45")
    gains = fj.design_mimo(robot)
    ref = through_waypoints(robot, [[0.0, 0.0], [0.3, -0.2]], move_time=1.0)
    a = along_reference(robot, gains, ref(np.linspace(0, ref.t_end, 100)))
    assert a.stable_at_every_sample and not a.linear_error_dynamics and 0.0 < a.least_damping <= 1.0
    assert any("tracking is not proved" in line for line in a.sentences())
    flat = dataclasses.replace(robot, rigid_body=ConstantInertia(robot.rigid_body.mass_matrix(np.zeros(2))))
    b = along_reference(flat, gains, ref(np.linspace(0, ref.t_end, 10)))
    assert b.linear_error_dynamics and b.to_dict()["proved"] is True
    t = np.arange(0.0, 2.0, 0.002)
    csv = tmp_path / "plan.csv"
    csv.write_text("t,q_d_j4,q_d_j5\n" + "\n".join(f"{x:.6f},{0.1 * np.sin(x) ** 2:.12f},0" for x in t) + "\n")
    path = tmp_path / "g.json"
    gains.save(path)
    assert main(["certify", "testbed-45", "--gains", str(path), "--reference", str(csv), "--scenario", "none"]) == 0
    out = capsys.readouterr().out
    assert "along the reference (" in out and "tracking is not proved" in out
    assert (
        main(["certify", "testbed-45", "--gains", str(path), "--reference", str(csv), "--scenario", "none", "--json"])
        == 0
    )
    data = json.loads(capsys.readouterr().out)["along_reference"]
    assert data["stable_at_every_sample"] is True and data["proved"] is False


def test_the_tracking_mode_step_by_step(testbed: FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    """set_reference_state per period gives the rows of tracking_offsets (what the simulator precomputes)."""
    gains = testbed_mimo
    ctrl = StateFeedbackController(testbed, gains)
    ref = through_waypoints(testbed, [[0.0, 0.0], [0.1, -0.1]], move_time=0.3, dwell=0.05)
    t = np.arange(0.0, ref.t_end, 1 / 3000)
    S = reference_states(testbed, t, ref.derivatives(t))
    u0, theta = ctrl.tracking_offsets(S)
    for k in (0, len(t) // 3, len(t) // 2, len(t) - 1):
        ctrl.set_reference_state(S.q_d[k], S.theta_d[k], S.dtheta_d[k], S.ddtheta_d[k], S.tau_d[k], S.dtau_d[k])
        np.testing.assert_allclose(ctrl.u0, u0[k], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ctrl.theta_d, theta[k], rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("kind", ["minimum-jerk", "jerk-limited"])
@pytest.mark.parametrize("name", ["testbed-45", "medical-7dof"])
def test_a_planners_csv_with_six_decimals_is_tracked_twenty_times_better(name: str, kind: str,
                                                                          tmp_path: Path) -> None:  # fmt: skip
    """A planner's move written as it comes (1 kHz, 6 decimals) is accepted, and the feed-forward on its fitted
    derivatives lowers the largest per-joint RMS error at least 20 times against the regulator (same gains,
    friction with the observer, the same noise)."""
    from test_reference import planned

    robot = fj.load_model(name)
    gains = budget_design(robot).gains
    assert gains is not None
    t, Q = planned(robot, kind, 1000.0)
    path = tmp_path / "plan.csv"
    header = ",".join(["t", *(f"q_d_{j}" for j in robot.joints)])
    path.write_text(header + "\n" + "\n".join(",".join(f"{v:.6f}" for v in row) for row in np.column_stack([t, Q])))
    sc = fj.Scenario.from_reference(robot, load_reference(path, robot))
    regulator = fj.simulate(robot, gains, sc, seed=0)
    tracking = fj.simulate(robot, gains, sc, seed=0, feedforward=True)
    ratio = largest_rms(regulator) / largest_rms(tracking)
    assert ratio >= 20.0, ratio
