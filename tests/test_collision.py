"""External torque estimation and collision detection (issue 28): the link-side momentum observer from the torque
sensors estimates what pushes the arm, detects a 20 N push during point_to_point within 10 ms without a false
detection on the built-in model's noisy sensors, and its reactions stop the arm or make an impedance yield."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from cli_runner import Cli
from design_helpers import DesignOf
from flexjoint.errors import ValidationError
from flexjoint.model.rigid import RigidBody
from flexjoint.model.sensors import Sensors
from flexjoint.runtime.collision import CollisionDetection, calibrated_thresholds
from flexjoint.simulation.interaction import hold_scenario, pushed

DATA = Path(__file__).parent / "data"
RATE = 3000.0


@pytest.fixture(scope="module")
def medical(design_of: DesignOf) -> tuple[fj.FlexibleJointRobot, fj.Gains]:
    robot, result = design_of("medical-7dof")  # fj.design(fj.load_model("medical-7dof"))
    return robot, result.gains


@pytest.mark.parametrize("model", ["medical-7dof", str(DATA / "panda" / "panda.yaml")])
def test_the_coriolis_term_is_the_mass_matrix_s_rate(model: str) -> None:
    """Pinocchio's C^T dq equals dM/dt dq - C dq (central differences, the interface's default), and dq^T C^T dq =
    dq^T C dq (dM/dt - 2C is skew)."""
    rb = fj.load_model(model).rigid_body
    rng = np.random.default_rng(28)
    for _ in range(5):
        q, dq = rng.uniform(-1.5, 1.5, rb.n), rng.uniform(-2.0, 2.0, rb.n)
        ct = rb.coriolis_transpose(q, dq)
        np.testing.assert_allclose(ct, RigidBody.coriolis_transpose(rb, q, dq), atol=1e-7 * (1 + np.max(np.abs(ct))))
        assert float(dq @ ct) == pytest.approx(float(dq @ rb.nonlinear_effects(q, dq)), rel=1e-9, abs=1e-12)


def _filtered(tau_ext: np.ndarray, gain: float, cutoff_hz: float) -> np.ndarray:
    """``tau_ext`` through the observer's two first-order filters, discretised as the observer is (module doc)."""
    dt, a = 1.0 / RATE, 1.0 - np.exp(-2.0 * np.pi * cutoff_hz / RATE)
    s, r, out = np.zeros(tau_ext.shape[1]), np.zeros(tau_ext.shape[1]), np.zeros_like(tau_ext)
    for k, tau in enumerate(tau_ext):
        r = r + a * (s - r)
        out[k] = r
        s = s + gain * dt * (tau - s)  # s_{k+1}: the residual integrates (tau_ext - s) dt, as the observer's does
    return out


def test_with_ideal_sensors_the_estimate_is_the_external_torque_filtered(
        medical: tuple[fj.FlexibleJointRobot, fj.Gains]) -> None:  # fmt: skip
    """During a move, link torques of 5 N m (every joint) switched on and off: the estimate is the true external
    torque through the observer's two first-order filters, within 3 % of the push (measured 2.0 %, where the push
    switches and the elastic modes ring: the observer integrates its period by Euler; 0.2 % before the push).
    Ideal sensors; the observer reads the links only through the torque sensors and the motor encoders."""
    robot, gains = medical
    sc = dataclasses.replace(fj.point_to_point(robot), duration=1.3)
    sc = pushed(robot, sc, joint_torque=5.0, t_start=0.8, t_end=1.0)
    det = CollisionDetection(threshold=100.0)
    run = fj.simulate(robot, gains, sc, collision=det, sensors=Sensors.ideal())
    want = _filtered(run.tau_ext, det.gain, det.cutoff_hz)
    err = np.max(np.abs(run.tau_ext_estimate - want))
    assert err < 0.03 * 5.0, err
    assert run.metadata["collision"]["detected"] is False


def _push_at(robot: fj.FlexibleJointRobot, t: float, force: list[float], tail: float = 0.03) -> fj.Scenario:
    """point_to_point up to ``t + tail`` with a 20 N-class force at the last link from ``t``."""
    sc = dataclasses.replace(fj.point_to_point(robot), duration=t + tail)
    return pushed(robot, sc, wrench=[*force, 0.0, 0.0, 0.0], t_start=t, t_end=t + 0.2)


@pytest.mark.parametrize("model", ["medical-7dof", str(DATA / "panda" / "panda.yaml")])
def test_a_20_N_push_during_point_to_point_is_detected_within_10_ms(model: str, design_of: DesignOf) -> None:
    """Thresholds calibrated on one collision-free run (seed 11, twice its largest estimate, at least 0.3 N m):
    the whole point_to_point run with another noise seed detects nothing (its largest estimate below 0.8 of the
    thresholds; measured at most 0.63 with three seeds); a 20 N push at the last link along each base axis (both
    ways measured), while the arm moves, is detected within 10 ms (measured: 2.7 to 8.7 ms). On
    medical-7dof the push comes at 2.3 s, with the arm bent: at 0.9 s it is near stretched out, where a push along
    the arm (or across it at the wrist) makes less than 1.5 N m at every joint and takes 11 to 86 ms."""
    robot, result = design_of(model)  # fj.design(fj.load_model(model))
    gains = result.gains
    sc = fj.point_to_point(robot)
    cal = fj.simulate(robot, gains, sc, collision=CollisionDetection(), seed=11)
    det = CollisionDetection(threshold=calibrated_thresholds([cal.tau_ext_estimate]))
    free = fj.simulate(robot, gains, sc, collision=det, seed=0)
    assert free.metadata["collision"]["detected"] is False, free.metadata["collision"]
    assert float(np.max(np.abs(free.tau_ext_estimate) / np.asarray(det.threshold))) < 0.8
    t_push = 2.3
    for force in ([20.0, 0.0, 0.0], [0.0, -20.0, 0.0], [0.0, 0.0, 20.0]):
        run = fj.simulate(robot, gains, _push_at(robot, t_push, force), collision=det)
        c = run.metadata["collision"]
        assert c["detected"] and 0.0 <= c["t"] - t_push <= 0.010, (force, c)


def test_stop_holds_the_arm_where_the_collision_was_detected(medical: tuple[fj.FlexibleJointRobot, fj.Gains]) -> None:
    """With the stop reaction the regulator holds the link position the sensors read at the detection: the result's
    q_d is that position from the next period on, and the arm comes to rest within 2 cm rad of it after its
    momentum is spent; without a reaction it moves on to its next waypoint."""
    robot, gains = medical
    sc = pushed(robot, dataclasses.replace(fj.point_to_point(robot), duration=3.3), wrench=[20.0, 0, 0, 0, 0, 0],
                t_start=2.3, t_end=2.5)  # fmt: skip
    stop = fj.simulate(robot, gains, sc, collision=CollisionDetection(reaction="stop"))
    go = fj.simulate(robot, gains, sc, collision=CollisionDetection())
    c = stop.metadata["collision"]
    k = round(c["t"] * RATE)
    assert c["detected"] and c["reaction"] == "stop"
    np.testing.assert_array_equal(stop.q_d[k + 1 :], np.broadcast_to(stop.q_d[k + 1], stop.q_d[k + 1 :].shape))
    assert float(np.max(np.abs(stop.q_d[k + 1] - stop.q[k]))) < 0.01
    assert float(np.max(np.abs(stop.q[-1] - stop.q_d[-1]))) < 0.02
    assert float(np.max(np.abs(stop.dq[-1]))) < 0.01
    assert float(np.max(np.abs(go.q[-1] - stop.q[-1]))) > 0.2
    np.testing.assert_array_equal(go.tau_ext_estimate[: k + 1], stop.tau_ext_estimate[: k + 1])


def test_compliant_makes_an_impedance_yield() -> None:
    """A joint impedance pushed by 5 N m at every joint: without a reaction it yields tau / K_d; with the compliant
    reaction it drops its stiffness on detection and yields far more (gravity compensation and damping only)."""
    robot = fj.load_model("testbed-45")
    imp = fj.design_joint_impedance(robot, 500.0)
    sc = hold_scenario(robot, imp, joint_torque=5.0, t_start=0.2, duration=1.0)
    det = CollisionDetection(threshold=2.0)
    held = fj.simulate(robot, imp, sc, collision=det)
    free = fj.simulate(robot, imp, sc, collision=dataclasses.replace(det, reaction="compliant"))
    assert held.metadata["collision"]["detected"] and free.metadata["collision"]["detected"]
    held_moved = np.abs(held.q[-1] - imp.q_d)
    assert np.allclose(held_moved, 5.0 / 500.0, rtol=0.05)
    assert np.all(np.abs(free.q[-1] - imp.q_d) > 5 * held_moved)


def test_collision_options_are_checked() -> None:
    with pytest.raises(ValidationError, match=r"threshold: expected positive collision thresholds \[N m\], got -1"):
        CollisionDetection(threshold=-1.0)
    with pytest.raises(ValidationError, match="reaction: expected none or stop or compliant, got 'bounce'"):
        CollisionDetection(reaction="bounce")
    with pytest.raises(ValidationError, match=r"gain: expected a positive observer bandwidth \[1/s\], got 0"):
        CollisionDetection(gain=0.0)
    robot = fj.load_model("testbed-45")
    with pytest.raises(ValidationError, match="collision: expected reaction 'none' or 'stop' with state feedback"):
        fj.simulate(robot, fj.design_mimo(robot), fj.step(robot), collision=CollisionDetection(reaction="compliant"))
    with pytest.raises(ValidationError, match="estimates: expected at least one collision-free run's estimate"):
        calibrated_thresholds([])
    with pytest.raises(ValidationError, match=r"factor: expected a margin above 1, got 0\.5"):
        calibrated_thresholds([np.zeros((3, 2))], factor=0.5)


def test_simulate_reports_a_collision(tmp_path: Path, cli: Cli) -> None:
    g = tmp_path / "g.json"
    assert cli("design", "testbed-45", "-o", str(g)).code == 0
    args = ["simulate", "testbed-45", "--gains", str(g), "--scenario", "point_to_point", "--joint-torque", "4",
            "--wrench-start", "0.8", "--wrench-end", "1.0", "--duration", "1.2", "--collision-threshold", "1.5"]
    code, out, err = cli(*args, "-o", str(tmp_path / "run"))
    assert code == 0, err
    assert "collision detected at t = 0.80" in out
    code, out, err = cli(*args, "--json")
    c = json.loads(out)["collision"]
    assert c["detected"] and 0.8 <= c["t"] < 0.81
    header = (tmp_path / "run" / "result.csv").read_text(encoding="utf-8").splitlines()[0]
    assert "tau_ext_estimate_" in header
    code, out, err = cli("simulate", "testbed-45", "--gains", str(g), "--collision-reaction", "stop")
    assert code == 2
    assert err.strip() == ("flexjoint: error: --collision-reaction: expected a --collision-threshold with it, got "
                           "none")
