"""A user's own rigid body works everywhere: design, certify, simulate, compare, reports.

The body (:mod:`two_link_arm`) subclasses :class:`flexjoint.model.RigidBody` with only its
five abstract members and joint limits; it carries the test-bed's coupled joint pair
4-5 (differential gear, Table I). Nothing in flexjoint knows the class.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.model import FlexibleJointRobot, RigidBody, make_group
from flexjoint.reports.text import model_summary
from two_link_arm import TwoLinkArm, TwoLinkArmWithJacobian

LIMITS = ([-1.5, -2.0], [1.5, 2.0])


def arm_robot(body: RigidBody | None = None, lambda_D: float | None = None) -> FlexibleJointRobot:
    """The test-bed's pair on the user's arm; with ``lambda_D`` [s] its damping is ``lambda_D K`` (eq. 24 exact)."""
    tb = fj.load_model("testbed-45")
    rb = TwoLinkArm(g1=15.0, g2=4.0, phi=0.2, limits=LIMITS) if body is None else body
    groups = tb.groups
    if lambda_D is not None:
        g = tb.groups[0]
        groups = (make_group(list(g.joints), tb.joints, g.stiffness, lambda_D * g.stiffness, "differential"),)
    return FlexibleJointRobot("user-arm", tb.joints, groups, tb.motors, rb, "testbed pair on a user's arm")


@pytest.fixture(scope="module")
def robot() -> FlexibleJointRobot:
    return arm_robot()


# ------------------------------------------------------------------ the interface's defaults
def test_only_the_abstract_members_are_needed() -> None:
    assert RigidBody.__abstractmethods__ == {"n", "mass_matrix", "nonlinear_effects", "gravity", "potential_energy"}

    class Incomplete(RigidBody):
        n = 1

        def mass_matrix(self, q: np.ndarray) -> np.ndarray:
            return np.eye(1)

    with pytest.raises(TypeError, match="abstract"):
        Incomplete()  # type: ignore[abstract]


def test_a_body_that_is_not_a_rigid_body_is_refused() -> None:
    class DuckTyped:
        n = 2

    with pytest.raises(fj.ValidationError, match=r"rigid_body: expected a flexjoint.model.RigidBody .* got DuckTyped"):
        arm_robot(DuckTyped())  # type: ignore[arg-type]


def test_default_gravity_jacobian_equals_the_closed_form() -> None:
    rng = np.random.default_rng(3)
    plain, exact = TwoLinkArm(phi=0.4), TwoLinkArmWithJacobian(phi=0.4)
    for q in rng.uniform(-3.0, 3.0, (20, 2)):
        G = plain.gravity_jacobian(q)
        np.testing.assert_allclose(G, exact.gravity_jacobian(q), rtol=1e-7, atol=1e-7)
        np.testing.assert_array_equal(G, G.T)


def test_defaults_follow_from_the_abstract_members() -> None:
    rng = np.random.default_rng(4)
    body = TwoLinkArm(phi=0.3)
    q, dq = rng.normal(size=2), rng.normal(size=2)
    M_inv, b, G = body.link_terms(q, dq)
    np.testing.assert_allclose(M_inv @ body.mass_matrix(q), np.eye(2), atol=1e-12)
    np.testing.assert_allclose(b, body.nonlinear_effects(q, dq) + body.gravity(q), rtol=1e-15)
    np.testing.assert_allclose(G, body.gravity_jacobian(q), rtol=1e-15)
    for got, want in zip(body.period_terms(q, dq), (M_inv, b, G), strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-15)
    Q = np.repeat(rng.normal(size=(4, 2)), [3, 1, 2, 5], axis=0)  # runs of equal rows
    np.testing.assert_allclose(body.gravity_batch(Q), np.array([body.gravity(x) for x in Q]), rtol=1e-15)
    assert body.gravity_batch(np.zeros((0, 2))).shape == (0, 2)
    lo, hi = body.joint_limits()
    assert np.all(np.isinf(lo)) and np.all(np.isinf(hi))
    np.testing.assert_array_equal(body.joint_ranges()[0], [-np.pi, -np.pi])
    np.testing.assert_array_equal(TwoLinkArm(limits=LIMITS).joint_ranges()[1], LIMITS[1])
    assert body.constant_dynamics() is None and not body.constant_inertia
    assert body.exact_gravity_lipschitz() is None
    assert body.describe() == {"kind": "TwoLinkArm"}


# ------------------------------------------------------------------ design and certificate
def test_design_at_the_worst_case_places_the_poles(robot: FlexibleJointRobot) -> None:
    (wc,) = robot.worst_case
    lo, hi = LIMITS
    assert np.all(wc.q >= lo) and np.all(wc.q <= hi)
    # the heaviest configuration of a two-link arm is the stretched elbow
    assert abs(np.cos(wc.q[1])) == pytest.approx(1.0, abs=1e-6)
    assert robot.worst_case is robot.worst_case  # searched once
    for design in (fj.design_mimo, fj.design_siso):
        gains = design(robot)
        assert gains.configuration is None
    prop = arm_robot(lambda_D=1e-3)  # D = lambda_D K: the modes decouple exactly (eq. 24-25)
    np.testing.assert_allclose(prop.worst_case[0].q, wc.q)
    poles = [[-150, -160, -170 + 40j, -170 - 40j], [-40, -45, -50 + 10j, -50 - 10j]]
    gains = fj.design_mimo(prop, poles=poles)
    placed = fj.closed_loop_eigenvalues(prop, gains, wc.q, gravity=False)
    requested = np.sort_complex(np.concatenate(poles).astype(complex))
    worst = max(float(np.min(np.abs(placed - p))) / abs(p) for p in requested)
    assert worst < 1e-9, worst  # measured 1e-12


def test_certify_samples_alpha_over_the_limits(robot: FlexibleJointRobot) -> None:
    cert = fj.certify(robot, fj.design_mimo(robot))
    assert cert.alpha.method == "sampled+refined"
    assert cert.alpha.q is not None and np.all(np.abs(cert.alpha.q) <= np.array(LIMITS[1]) + 1e-12)
    # ||dg/dq||_2 at the reported configuration is alpha
    assert np.linalg.norm(robot.rigid_body.gravity_jacobian(cert.alpha.q), 2) == pytest.approx(cert.alpha.alpha)
    assert cert.verdict in ("certified", "locally stable only", "unstable")
    best = fj.certified_design(robot)
    assert best.certificate.certified and best.certificate.to_dict() == fj.certify(robot, best.gains).to_dict()


# ------------------------------------------------------------------ simulation
def test_simulation_converges_to_the_reference(robot: FlexibleJointRobot) -> None:
    gains = fj.certified_design(robot).gains
    q0 = np.array([0.3, -0.4])
    sc = fj.step(robot, amplitude=[0.05, -0.05], t_start=0.05, duration=1.5, q_start=q0)
    res = fj.simulate(robot, gains, sc, sensors=fj.Sensors.ideal(), friction=False)
    np.testing.assert_allclose(res.q[0], q0, atol=1e-12)  # starts at rest where asked
    np.testing.assert_allclose(res.q[-1], q0 + np.array([0.05, -0.05]), atol=2e-4)
    assert np.all(np.abs(res.dq[-1]) < 1e-2)


def test_the_per_period_path_equals_the_held_one_for_a_constant_body() -> None:
    """A user's copy of the test-bed's constant body (no ``constant_dynamics``) runs through the
    per-period path; the rigid body frozen over a period agrees with the held exact one."""
    tb = fj.load_model("testbed-45")
    M, a = tb.rigid_body.constant_dynamics()  # type: ignore[misc]

    class Pendulums(RigidBody):
        n = 2

        def mass_matrix(self, q: np.ndarray) -> np.ndarray:
            return M

        def nonlinear_effects(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
            return np.zeros(2)

        def gravity(self, q: np.ndarray) -> np.ndarray:
            return a * np.sin(q)

        def potential_energy(self, q: np.ndarray) -> float:
            return float(np.sum(a * (1 - np.cos(q))))

    user = FlexibleJointRobot("copy", tb.joints, tb.groups, tb.motors, Pendulums())
    gains = fj.design_mimo(tb)
    sc = fj.trajectory(tb, amplitude=0.3, duration=0.6)
    ref = fj.simulate(tb, gains, sc, friction=False, sensors=fj.Sensors.ideal())
    got = fj.simulate(user, gains, sc, friction=False, sensors=fj.Sensors.ideal())
    err = float(np.max(np.abs(got.q - ref.q)))
    assert 0.0 < err < 1e-9, err  # measured 1.6e-10 rad: gravity linearised over each 0.33 ms period
    np.testing.assert_allclose(got.u_m, ref.u_m, atol=1e-7 * np.max(np.abs(ref.u_m)))  # measured 1e-8


def test_compare_and_reports(robot: FlexibleJointRobot, tmp_path) -> None:  # type: ignore[no-untyped-def]
    cmp = fj.compare(robot, duration=0.4)
    assert set(cmp.certificates) == {"SISO", "MIMO", "MIMO-certified"}
    assert cmp.certificates["MIMO-certified"].certified
    for rows in cmp.metrics.values():
        assert [r["joint"] for r in rows] == list(robot.joints)
    report = cmp.write_report(tmp_path / "report")
    assert report.exists() and (tmp_path / "report" / "torques.png").exists()
    summary = model_summary(robot)
    assert summary["link"]["gravity_amplitude_Nm"] is None and summary["rigid_body"] == {"kind": "TwoLinkArm"}
    with pytest.raises(fj.ValidationError, match=r"robot.rigid_body: expected a rigid body that a model file can "):
        fj.save_model(robot, tmp_path / "arm.yaml")


def test_waypoints_outside_the_user_limits_are_refused(robot: FlexibleJointRobot) -> None:
    with pytest.raises(fj.ValidationError, match=r"waypoints\[1\]: expected joint j5 within its limits \[-2, 2\] rad"):
        fj.point_to_point(robot, waypoints=[[0.0, 0.0], [0.1, 2.5]])
    sc = fj.point_to_point(robot)  # default amplitude: 0.3 of each joint's half range
    np.testing.assert_allclose(sc.events["waypoints"][1], [0.45, -0.6])
