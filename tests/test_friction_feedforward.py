"""The friction feed-forward (``simulate --feedforward``, on by default, ``--no-friction-feedforward``): the model's
slip friction along the reference velocity, smoothed through zero; the observer estimates what it leaves; the
breakaway spikes of stiction no longer dominate the tracking error."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import flexjoint as fj
from flexjoint.cli import main
from flexjoint.design.budget import budget_design
from flexjoint.model.friction import Friction
from flexjoint.runtime.controller import StateFeedbackController
from flexjoint.runtime.feedforward import FRICTION_SMOOTHING_SHARE, friction_feedforward, reference_states


@settings(max_examples=40, deadline=None)
@given(v=st.floats(-5.0, 5.0), tau=st.floats(-50.0, 50.0), fc=st.floats(0.0, 5.0), fv=st.floats(0.0, 3.0),
       mu=st.floats(0.0, 0.1))  # fmt: skip
def test_it_is_the_slip_law_outside_the_stick_band_and_smooth_through_zero(v: float, tau: float, fc: float,
                                                                          fv: float, mu: float) -> None:  # fmt: skip
    """One motor, ``T = 1``: outside ten stick bands the feed-forward is eq. 14's slip branch to 1e-8 of the
    breakaway level (``tanh`` of at least 33 is 1 to 1e-28); at zero velocity it is zero; it is odd in ``v``."""
    robot = fj.load_model("testbed-45")
    fr = Friction.create([fc, fc], [fv, fv], [mu, mu], 1e-3, n=2)
    tr = robot.transmission
    dtheta = np.array([[v, 0.0]]) @ tr.T.T  # motor velocity v on motor 1, link coordinates
    tau_d = np.array([[tau, 0.0]]) @ tr.T_inv  # joint torques whose T^T tau is (tau, 0)
    u = friction_feedforward(fr, tr, dtheta, tau_d)[0]
    v_m, tau_m = np.array([v, 0.0]), np.array([tau, 0.0])
    if abs(v) > 10 * fr.stick_velocity:
        np.testing.assert_allclose(u, fr.slip_torque(v_m, tau_m), rtol=0, atol=1e-8 * (1 + fc + mu * abs(tau)))
    assert u[1] == pytest.approx(0.0, abs=1e-12)  # the motor at rest
    np.testing.assert_allclose(friction_feedforward(fr, tr, -dtheta, tau_d)[0], -u, rtol=1e-12, atol=1e-12)
    slope = (fc + mu * abs(tau)) / (FRICTION_SMOOTHING_SHARE * fr.stick_velocity) + fv  # d u / d v at zero
    small = 1e-9
    u0 = friction_feedforward(fr, tr, np.array([[small, 0.0]]) @ tr.T.T, tau_d)[0][0]
    assert u0 == pytest.approx(slope * small, rel=1e-6, abs=1e-15)


def test_the_controller_adds_it_per_period_as_the_offsets_do(testbed: fj.FlexibleJointRobot,
                                                             testbed_mimo: fj.Gains) -> None:  # fmt: skip
    """``set_reference_state(..., friction_m=row)`` is row ``k`` of ``tracking_offsets`` with the friction."""
    ctrl = StateFeedbackController(testbed, testbed_mimo)
    sc = fj.make_scenario("trajectory", testbed, smooth=True)
    t = np.arange(0.0, 1.0, 1 / 3000)
    S = reference_states(testbed, t, sc.reference.derivatives(t), friction=testbed.friction)
    assert S.u_friction_m is not None and np.abs(S.u_friction_m).max() > 0.5 * testbed.friction.coulomb.max()
    u0, _ = ctrl.tracking_offsets(S)
    for k in (0, len(t) // 3, len(t) // 2):
        ctrl.set_reference_state(S.q_d[k], S.theta_d[k], S.dtheta_d[k], S.ddtheta_d[k], S.tau_d[k], S.dtau_d[k],
                                 friction_m=S.u_friction_m[k])  # fmt: skip
        np.testing.assert_allclose(ctrl.u0, u0[k], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", ["testbed-45", "medical-7dof"])
def test_it_lowers_the_error_and_stiction_no_longer_dominates_it(name: str) -> None:
    """The tracking example's runs (default sensors, friction, the observer): with the friction fed forward the
    worst joint's RMS error falls at least twice (measured 4.7 times on both) and its peak is within 3 times its
    RMS (measured 2.3 and 2.4; without the friction term 2.6 and 2.8, on the arm's joint 1 5.6), and the
    observer estimates what the feed-forward leaves: its estimate plus the feed-forward is the friction."""
    robot = fj.load_model(name)
    gains = budget_design(robot).gains
    sc = fj.make_scenario("trajectory" if name == "testbed-45" else "point_to_point", robot, smooth=True)
    off = fj.simulate(robot, gains, sc, seed=0, feedforward=True, friction_feedforward=False)
    on = fj.simulate(robot, gains, sc, seed=0, feedforward=True)
    assert on.metadata["friction_feedforward"] and not off.metadata["friction_feedforward"]

    def rms_peak(r: fj.SimulationResult) -> tuple[np.ndarray, np.ndarray]:
        e = r.q_d - r.q
        return np.sqrt(np.mean(e**2, axis=0)), np.abs(e).max(axis=0)

    (rms_off, _), (rms_on, peak_on) = rms_peak(off), rms_peak(on)
    assert rms_off.max() >= 2.0 * rms_on.max(), (rms_off.max(), rms_on.max())
    worst = int(np.argmax(rms_on))
    assert peak_on[worst] <= 3.0 * rms_on[worst], (peak_on[worst], rms_on[worst])
    # during the fastest slipping the observer's estimate and the feed-forward together are the friction
    S = reference_states(robot, on.t, sc.reference.derivatives(on.t),
                         model=gains.controller_model(robot.K, robot.D, robot.J), friction=robot.friction)  # fmt: skip
    assert S.u_friction_m is not None
    fast = np.abs(S.dtheta_m_d) > 0.5 * np.abs(S.dtheta_m_d).max(axis=0)
    total = on.signals["friction_estimate_m"] + S.u_friction_m
    miss = np.abs(total - on.signals["tau_fric_m"])[fast]
    assert np.median(miss) < 0.05 * robot.friction.coulomb.max(), np.median(miss)


def test_the_command_line_switches_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    gains = tmp_path / "g.json"
    assert main(["design", "testbed-45", "-o", str(gains)]) == 0
    runs = {}
    for flag in ([], ["--no-friction-feedforward"]):
        capsys.readouterr()
        assert main(["simulate", "testbed-45", "--gains", str(gains), "--scenario", "trajectory", "--feedforward",
                     "--json", *flag]) == 0  # fmt: skip
        runs[bool(flag)] = json.loads(capsys.readouterr().out)
    assert runs[False]["friction_feedforward"] is True and runs[True]["friction_feedforward"] is False
    worst = {k: max(m["rms_error_rad"] for m in r["metrics"]) for k, r in runs.items()}
    assert worst[True] > 2.0 * worst[False], worst
    assert main(["simulate", "--help"]) == 0
    assert "--no-friction-feedforward" in capsys.readouterr().out
