"""SISO versus MIMO on the whole 7-DOF arm: point-to-point motions through the workspace.

Default comparison for a robot of several joint groups: every mode (MIMO) or joint
(SISO, diagonal model) at its own natural frequency, damping 1; rest-to-rest motions
of all joints through three waypoints; gravity, friction and the momentum observer on.
The findings asserted are those that hold for this arm: the MIMO design is certified
and SISO only locally stable; both hold every waypoint. Which tracks better depends
on the joint (docs/medical-7dof.md gives the numbers), so no ordering is asserted.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.design.state_feedback import design_mimo, design_siso
from flexjoint.errors import ValidationError
from flexjoint.reports.compare import Comparison, compare, specification
from flexjoint.reports.metrics import metrics
from flexjoint.simulation import point_to_point
from flexjoint.simulation.result import SimulationResult


@pytest.fixture(scope="module")
def cmp(arm: fj.FlexibleJointRobot) -> Comparison:
    return compare(arm)


def test_default_specification_and_scenario(cmp: Comparison, arm: fj.FlexibleJointRobot) -> None:
    sp = cmp.settings
    assert sp["spec"] == "natural" and sp["factor"] == 1.0 and sp["damping_ratio"] == 1.0
    lam = sp["lambda_J"]
    assert sp["mimo_bandwidth_hz"] == pytest.approx([m.locked_hz for m in design_mimo(arm, lambda_J=lam).modes])
    assert sp["siso_bandwidth_hz"] == pytest.approx([m.locked_hz for m in design_siso(arm, lambda_J=lam).modes])
    assert sp["friction"] is True and sp["compensation"] == "observer"
    sc = sp["scenario"]
    assert sc["name"] == "point_to_point" and len(sc["moves"]) == 3
    W = np.asarray(sc["waypoints"])
    lo, hi = arm.rigid_body.joint_limits()
    assert np.all((W >= lo) & (W <= hi))
    assert np.all(np.abs(np.diff(W, axis=0)) > 0.1)  # every joint moves in every move
    for label, res in cmp.results.items():
        assert res.metadata["gravity_compensation"] is True, label
        np.testing.assert_allclose(res.q[0], W[0], atol=1e-12)
        np.testing.assert_allclose(res.q_d[-1], W[-1], atol=1e-12)


def test_mimo_is_certified_and_siso_only_locally_stable(cmp: Comparison) -> None:
    verdicts = {k: c.verdict for k, c in cmp.certificates.items()}
    assert cmp.certificates["MIMO"].certified, verdicts
    assert cmp.certificates["MIMO-certified"].certified, verdicts
    assert verdicts["SISO"] == "locally stable only", verdicts


def test_every_controller_reaches_every_waypoint(cmp: Comparison) -> None:
    for label, rows in cmp.metrics.items():
        for r in rows:
            assert r["settling_time_s"] is not None and r["settling_time_s"] < 1.5, (label, r)
            assert r["overshoot_pct"] < 5.0, (label, r)
            assert r["peak_error_rad"] < 0.35, (label, r)  # lag of a regulator on a 1 s move, no feed-forward
        res = cmp.results[label]
        assert np.max(np.abs(res.q[-1] - res.q_d[-1])) < 5e-3, label  # at rest at the last waypoint


def test_the_group_specification_destabilises_the_arm(arm: fj.FlexibleJointRobot, cmp: Comparison) -> None:
    """Why the arm's default is "natural": one bandwidth per group slows its light roll modes by 10-20 times."""
    lam = cmp.settings["lambda_J"]
    bw = specification(arm, "group", lam)
    assert len(bw["group"]) == 4 and bw["mimo"] != cmp.settings["mimo_bandwidth_hz"]
    for design, key in ((design_siso, "siso"), (design_mimo, "mimo")):
        gains = design(arm, bandwidth_hz=bw[key], lambda_J=lam)
        assert fj.certify(arm, gains).verdict == "unstable", key


def test_bad_specification_is_refused_before_anything_runs(arm: fj.FlexibleJointRobot) -> None:
    with pytest.raises(ValidationError, match=r"spec: expected one of \['group', 'natural'\], got 'fast'"):
        compare(arm, spec="fast")
    with pytest.raises(ValidationError, match=r"factor: expected a positive factor on the natural frequencies, got -1"):
        compare(arm, factor=-1.0)


def test_point_to_point_checks_its_waypoints(arm: fj.FlexibleJointRobot) -> None:
    with pytest.raises(
        ValidationError, match=r"waypoints\[1\]: expected joint j2 within its limits \[-2.094, 2.094\] rad, got 2.5 rad"
    ):
        point_to_point(arm, waypoints=[np.zeros(7), [0.0, 2.5, 0, 0, 0, 0, 0]])
    with pytest.raises(
        ValidationError, match=r"waypoints: expected at least two finite positions .* got shape \(1, 7\)"
    ):
        point_to_point(arm, waypoints=[np.zeros(7)])
    with pytest.raises(ValidationError, match=r"waypoints: .*\(k, 7\), got shape \(2, 3\)"):
        point_to_point(arm, waypoints=np.zeros((2, 3)))
    with pytest.raises(ValidationError, match=r"move_time: expected a positive time \[s\], got 0.0"):
        point_to_point(arm, move_time=0.0)
    with pytest.raises(ValidationError, match=r"dwell: expected a non-negative time \[s\], got -1.0"):
        point_to_point(arm, dwell=-1.0)


def test_point_to_point_reference_rests_at_each_waypoint(arm: fj.FlexibleJointRobot) -> None:
    W = np.array([np.zeros(7), np.full(7, 0.4), np.full(7, -0.2)])
    sc = point_to_point(arm, waypoints=W, move_time=0.5, dwell=0.25)
    assert sc.duration == pytest.approx(0.25 + 2 * 0.75)
    assert sc.events["moves"] == [[0.25, 0.75], [1.0, 1.5]]
    t = np.linspace(0.0, sc.duration, 2001)
    q = sc.q_d(t)
    for (a, b), w0, w1 in zip(sc.events["moves"], W[:-1], W[1:], strict=True):
        np.testing.assert_allclose(q[(t <= a)][-1], w0, atol=1e-12)  # at rest before the move
        np.testing.assert_allclose(
            q[(t >= b) & (t <= b + 0.25)], np.broadcast_to(w1, q[(t >= b) & (t <= b + 0.25)].shape)
        )
    dq = np.gradient(q, t, axis=0)
    assert np.max(np.abs(dq)) == pytest.approx(1.875 * 0.6 / 0.5, rel=1e-3)  # quintic peak speed 15/8 * change / T


def test_metrics_take_the_worst_move() -> None:
    """Two moves of one joint: the first a clean first-order response, the second overshoots by 20 %."""
    dt = 1.0 / 3000.0
    t = np.arange(round(2.0 / dt) + 1) * dt
    moves = [[0.1, 0.1], [1.1, 1.1]]
    q_d = np.where(t >= 1.1, 0.0, np.where(t >= 0.1, 1.0, 0.0))
    s1 = np.clip(t - 0.1, 0.0, None)
    s2 = np.clip(t - 1.1, 0.0, None)
    first = 1.0 - np.exp(-s1 / 0.02)
    second = -(1.0 - np.exp(-s2 / 0.05) * (np.cos(s2 * 40.0) + 0.0))  # an underdamped move back to 0
    q = np.where(t >= 1.1, first + second, first)
    res = SimulationResult(
        t,
        {"q": q[:, None], "q_d": q_d[:, None], "tau": np.zeros((t.size, 1))},
        ("j1",),
        {"scenario": {"name": "point_to_point", "t_start": 0.1, "moves": moves}},
    )
    (m,) = metrics(res)
    y2 = (q[t >= 1.1] - 1.0) / -1.0
    assert m["overshoot_pct"] == pytest.approx(100.0 * (y2.max() - 1.0), rel=1e-9)
    assert m["overshoot_pct"] > 5.0
    single = metrics(
        SimulationResult(
            t[t < 1.1],
            {"q": q[t < 1.1, None], "q_d": q_d[t < 1.1, None], "tau": np.zeros((int(np.sum(t < 1.1)), 1))},
            ("j1",),
            {"scenario": {"name": "step", "t_start": 0.1}},
        )
    )[0]
    assert single["overshoot_pct"] == 0.0
    assert m["settling_time_s"] > single["settling_time_s"]  # the second move settles later
