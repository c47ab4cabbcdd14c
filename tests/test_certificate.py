"""The certificate (:func:`flexjoint.stability.certify`), alpha (eq. 12) and the certified design.

The verdicts: ``certified`` (the paper's proof applies and every condition holds),
``locally stable only`` (some condition fails, the linearisation at ``q_d`` is
stable) and ``unstable``. The linearisation used for the latter is checked against
a numerical Jacobian of the simulated closed loop under the runtime controller.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexjoint.design.gains import Gains
from flexjoint.design.state_feedback import design_mimo, design_siso
from flexjoint.errors import DesignError, ValidationError
from flexjoint.model import ConstantInertia, FlexibleJointRobot, Motors, make_group
from flexjoint.runtime.controller import StateFeedbackController
from flexjoint.stability import (
    CertifiedDesign,
    LipschitzResult,
    LyapunovFunction,
    certified_design,
    certify,
    closed_loop_matrix,
    gravity_lipschitz,
)
from strategies import random_robot
from two_link_arm import TwoLinkArmWithJacobian

SETTINGS = settings(max_examples=20, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
seeds = st.integers(0, 2**32 - 1)
MODEL_EQ = "22, 36"


def closed_loop_jacobian(robot: FlexibleJointRobot, gains: object, q_d: np.ndarray) -> np.ndarray:
    """Central-difference Jacobian, at ``[theta_d, 0, q_d, 0]``, of the simulated plant under the runtime law."""
    ctrl = StateFeedbackController(robot, gains, q_d)  # type: ignore[arg-type]
    n = robot.n
    K, D = robot.K, robot.D
    T_inv = np.linalg.inv(robot.T)
    rb = robot.rigid_body

    def f(x: np.ndarray) -> np.ndarray:
        th, dth, q, dq = x[:n], x[n : 2 * n], x[2 * n : 3 * n], x[3 * n :]
        De, dDe = th - q, dth - dq
        u = T_inv.T @ ctrl.motor_command(T_inv @ th, T_inv @ dth, K @ De, K @ dDe)
        thdd = np.linalg.solve(robot.J, u - K @ De - D @ dDe)
        qdd = np.linalg.solve(rb.mass_matrix(q), K @ De + D @ dDe - rb.nonlinear_effects(q, dq) - rb.gravity(q))
        return np.concatenate([dth, thdd, dq, qdd])

    x0 = LyapunovFunction(robot, gains, q_d).equilibrium()  # type: ignore[arg-type]
    h = 1e-6
    cols = [(f(x0 + h * e) - f(x0 - h * e)) / (2 * h) for e in np.eye(4 * n)]
    return np.array(cols).T


# ------------------------------------------------------------ the test-bed
def test_default_mimo_design_is_certified(testbed: FlexibleJointRobot, testbed_mimo) -> None:  # type: ignore[no-untyped-def]
    cert = certify(testbed, testbed_mimo)
    assert cert.certified
    assert cert.verdict == "certified"
    assert cert.paper_proof_applies and cert.extended_certified and cert.locally_stable
    assert cert.failed() == []
    assert all(c.holds and c.margin > 0 for c in cert.conditions)
    assert cert.decay_rate > 0
    assert cert.alpha.alpha == pytest.approx(18.076) and cert.alpha.method == "exact"
    assert cert.limiting().margin == min(c.margin for c in cert.conditions)
    assert {c.equation for c in cert.conditions} == {MODEL_EQ, "48", "43, 48", "44", "52", "53, 54", "60-64", "39"}
    assert any("friction" in note for note in cert.notes)
    data = cert.to_dict()
    assert data["certified"] is True and data["verdict"] == "certified" and data["locally_stable"] is True
    assert len(data["eigenvalues"]) == 4 * testbed.n


def test_verdict_is_the_linearisation_of_the_simulated_loop(
    testbed: FlexibleJointRobot, testbed_mimo, testbed_siso: Gains
) -> None:  # type: ignore[no-untyped-def]
    for gains, q_d in (
        (testbed_mimo, np.array([0.3, -0.4])),
        (testbed_siso, np.zeros(2)),  # the SISO rest point is q_d only without gravity torque at q_d
        (design_mimo(testbed, bandwidth_hz=40.0), np.array([1.0, 0.5])),
    ):
        A = closed_loop_matrix(testbed, gains, q_d)
        Jnum = closed_loop_jacobian(testbed, gains, q_d)
        np.testing.assert_allclose(A, Jnum, rtol=1e-5, atol=1e-5 * np.abs(A).max())
        cert = certify(testbed, gains, q_d=q_d)
        assert cert.locally_stable == bool(np.all(np.linalg.eigvals(Jnum).real < 0))
    # configuration-dependent inertia and gravity (M taken at q_d, G = dg/dq(q_d))
    group = testbed.groups[0]
    pair = make_group(list(group.joints), testbed.joints, group.stiffness, group.damping, "differential")
    robot = FlexibleJointRobot("pendulum", testbed.joints, (pair,), testbed.motors, OffsetPendulum(15.0, 4.0, 0.3))
    q_d = np.array([0.7, -1.1])
    gains = design_mimo(robot, q=q_d)
    A = closed_loop_matrix(robot, gains, q_d)
    np.testing.assert_allclose(A, closed_loop_jacobian(robot, gains, q_d), rtol=1e-5, atol=1e-5 * np.abs(A).max())


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"bandwidth_hz": 2.0},
        {"bandwidth_hz": 5.0},
        {"bandwidth_hz": 20.0, "damping_ratio": 0.7},
        {"bandwidth_hz": 40.0},
    ],
)
def test_siso_design_on_the_coupled_testbed_is_outside_the_proof(testbed: FlexibleJointRobot, options) -> None:  # type: ignore[no-untyped-def]
    gains = design_siso(testbed, **options)
    cert = certify(testbed, gains)
    assert not cert.certified
    assert not cert.paper_proof_applies
    model = [c for c in cert.conditions if c.equation == MODEL_EQ]
    assert len(model) == 1 and not model[0].holds and model[0].margin < 0
    assert any("paper's proof does not apply" in note for note in cert.notes)
    # whatever its eigenvalues: the verdict is never "certified", and follows the linearisation
    stable = bool(np.all(cert.eigenvalues.real < 0))
    assert cert.locally_stable == stable
    assert cert.verdict == ("locally stable only" if stable else "unstable")
    # Note: ``extended_certified`` (the same Lyapunov function on the SISO controller's effective
    # loop, a documented extension beyond the paper) may still be true; the default SISO design is.
    if not options:
        assert cert.extended_certified and stable


def test_destabilising_gains(testbed: FlexibleJointRobot, testbed_mimo) -> None:  # type: ignore[no-untyped-def]
    modal = [[m.k_P, m.k_D, m.k_T, m.k_S] for m in testbed_mimo.modes]
    negative = [list(r) for r in modal]
    negative[0][0] = -1.0  # a negative position gain on the stiff mode
    cert = certify(testbed, design_mimo(testbed, modal_gains=negative))
    assert cert.verdict == "unstable"
    assert not cert.certified and not cert.locally_stable
    assert float(np.max(cert.eigenvalues.real)) >= 0
    failed = {c.name for c in cert.failed()}
    assert "W K_P positive definite (controller potential)" in failed
    # a weak but positive gain: gravity (alpha) is not held, yet the linearisation at q = 0 is stable
    weak = [list(r) for r in modal]
    weak[0][0] = 0.01
    cert = certify(testbed, design_mimo(testbed, modal_gains=weak))
    assert cert.verdict == "locally stable only"
    assert {c.equation for c in cert.failed()} == {"52", "53, 54"}
    # without damping gains the damping condition fails
    undamped = [[r[0], 0.0, r[2], r[3]] for r in modal]
    cert = certify(testbed, design_mimo(testbed, modal_gains=undamped))
    assert not cert.certified
    assert "60-64" in {c.equation for c in cert.failed()}


def test_certify_rejects_gains_of_another_size(testbed: FlexibleJointRobot, testbed_mimo: Gains) -> None:
    other = testbed_mimo
    robot1 = FlexibleJointRobot(
        "one", ("j",), (make_group(["j"], ["j"], 3000.0, 3.0),), Motors.create([0.2]), ConstantInertia([[0.5]], [5.0])
    )
    with pytest.raises(ValidationError, match=r"gains: expected gains for 1 joints, got gains for 2 joints"):
        certify(robot1, other)


@SETTINGS
@given(seed=seeds)
def test_certified_implies_locally_stable_on_random_robots(seed: int) -> None:
    rng = np.random.default_rng(seed)
    robot = random_robot(rng)
    gains = design_mimo(robot)
    cert = certify(robot, gains, q_d=rng.uniform(-1, 1, robot.n))
    if cert.certified:
        assert cert.locally_stable and cert.verdict == "certified"
        assert cert.extended_certified and cert.paper_proof_applies
    else:
        assert cert.verdict == ("locally stable only" if cert.locally_stable else "unstable")
        assert cert.failed()


# ------------------------------------------------------------------ alpha
def OffsetPendulum(c1: float, c2: float, phi: float) -> TwoLinkArmWithJacobian:
    """Two links in a vertical plane, link 2's centre of mass off its axis by ``phi``: a user's rigid body.

    ``U_g = c1 (1 - cos q1) + c2 (1 - cos(q1 + q2 + phi))``.
    """
    return TwoLinkArmWithJacobian(a=1.0, b=0.15, c=0.15, g1=c1, g2=c2, phi=phi)


def grid_max_jacobian_norm(body: TwoLinkArmWithJacobian, points: int = 721) -> float:
    """Largest ``||dg/dq||_2`` on a dense grid of ``[-pi, pi]^2`` (closed form for symmetric 2 x 2)."""
    t = np.linspace(-np.pi, np.pi, points)
    q1, q2 = np.meshgrid(t, t, indexing="ij")
    c = body.g2 * np.cos(q1 + q2 + body.phi)
    a, b, d = body.g1 * np.cos(q1) + c, c, c
    norm = np.abs(0.5 * (a + d)) + np.sqrt((0.5 * (a - d)) ** 2 + b**2)
    return float(norm.max())


@SETTINGS
@given(seed=seeds)
def test_alpha_is_exact_for_constant_inertia(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 6))
    a = rng.uniform(-40.0, 40.0, n)
    lip = gravity_lipschitz(ConstantInertia(np.eye(n), a))
    assert lip.method == "exact" and lip.samples == 0
    assert lip.alpha == float(np.max(np.abs(a)))
    # and it bounds the difference quotients
    body = ConstantInertia(np.eye(n), a)
    for _ in range(50):
        q1, q2 = rng.uniform(-np.pi, np.pi, (2, n))
        ratio = np.linalg.norm(body.gravity(q1) - body.gravity(q2)) / np.linalg.norm(q1 - q2)
        assert ratio <= lip.alpha * (1 + 1e-12)


@settings(max_examples=10, deadline=None, derandomize=True)
@given(c1=st.floats(1.0, 30.0), c2=st.floats(0.5, 20.0), phi=st.floats(-np.pi, np.pi))
def test_alpha_sampled_and_refined_for_a_pendulum(c1: float, c2: float, phi: float) -> None:
    body = OffsetPendulum(c1, c2, phi)
    lip = gravity_lipschitz(body)
    assert lip.method == "sampled+refined" and lip.samples == 2000
    assert lip.q is not None
    assert np.linalg.norm(body.gravity_jacobian(lip.q), 2) == pytest.approx(lip.alpha, rel=1e-12)
    grid = grid_max_jacobian_norm(body)
    assert abs(lip.alpha - grid) <= 0.01 * grid
    # alpha bounds ||g(q1) - g(q2)|| / ||q1 - q2|| over random pairs, and nearly attains it
    rng = np.random.default_rng(12)
    Q1 = rng.uniform(-np.pi, np.pi, (2000, 2))
    Q2 = np.concatenate([rng.uniform(-np.pi, np.pi, (1000, 2)), Q1[1000:] + rng.normal(0, 1e-3, (1000, 2))])
    Q2 = np.clip(Q2, -np.pi, np.pi)
    ratios = [
        np.linalg.norm(body.gravity(a) - body.gravity(b)) / np.linalg.norm(a - b) for a, b in zip(Q1, Q2, strict=True)
    ]
    assert max(ratios) <= lip.alpha * (1 + 1e-9)
    # along the top singular direction of dg/dq at lip.q the quotient is alpha to first order
    ev, vec = np.linalg.eigh(body.gravity_jacobian(lip.q))
    v = vec[:, int(np.argmax(np.abs(ev)))]
    step = 1e-5 * v if np.all(np.abs(lip.q + 1e-5 * v) <= np.pi) else -1e-5 * v
    ratio = np.linalg.norm(body.gravity(lip.q + step) - body.gravity(lip.q)) / np.linalg.norm(step)
    assert ratio == pytest.approx(lip.alpha, rel=1e-3)


def test_alpha_override_and_errors(testbed: FlexibleJointRobot, testbed_mimo) -> None:  # type: ignore[no-untyped-def]
    cert = certify(testbed, testbed_mimo, alpha=5.0)
    assert cert.alpha.alpha == 5.0 and cert.alpha.method == "user"
    assert next(c for c in cert.conditions if c.equation == "44").margin == pytest.approx(
        1 - 5.0 / np.min(np.linalg.eigvalsh(testbed.K))
    )
    given_lip = LipschitzResult(7.5, None, "mine", 3)
    assert certify(testbed, testbed_mimo, alpha=given_lip).alpha is given_lip
    # a huge alpha breaks the gravity conditions (44, 53-54) and certification
    cert = certify(testbed, testbed_mimo, alpha=1e4)
    assert not cert.certified and {"44", "52", "53, 54"} <= {c.equation for c in cert.failed()}
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValidationError, match=r"alpha: expected a non-negative Lipschitz constant"):
            certify(testbed, testbed_mimo, alpha=bad)
    # also when it comes as a LipschitzResult, and through the certified design (which builds one)
    with pytest.raises(ValidationError, match=r"alpha: expected a non-negative Lipschitz constant .* got -2.0"):
        certify(testbed, testbed_mimo, alpha=LipschitzResult(-2.0, None, "user"))
    with pytest.raises(ValidationError, match=r"alpha: expected a non-negative Lipschitz constant .* got nan"):
        certify(testbed, testbed_mimo, alpha=LipschitzResult(float("nan"), None, "user"))
    with pytest.raises(ValidationError, match=r"alpha: expected a non-negative Lipschitz constant .* got -50.0"):
        certified_design(testbed, alpha=-50.0)
    body = OffsetPendulum(10.0, 3.0, 0.2)
    with pytest.raises(ValidationError, match=r"upper: expected upper >= lower for every joint"):
        gravity_lipschitz(body, lower=[0.0, 0.0], upper=[1.0, -1.0])
    with pytest.raises(ValidationError, match=r"samples: expected at least 1"):
        gravity_lipschitz(body, samples=0)
    # a smaller box gives a smaller (or equal) alpha
    assert gravity_lipschitz(body, [-0.1, -0.1], [0.1, 0.1]).alpha <= gravity_lipschitz(body).alpha + 1e-9


# ------------------------------------------------------------ certified design
def test_certified_design_of_the_testbed(
    testbed: FlexibleJointRobot, testbed_mimo, certified_testbed: CertifiedDesign
) -> None:  # type: ignore[no-untyped-def]
    certified = certified_testbed
    gains = certified.gains
    cert = certify(testbed, gains)
    assert cert.certified
    assert min(c.margin for c in cert.conditions) >= 0.05
    assert cert.decay_rate >= certify(testbed, testbed_mimo).decay_rate
    assert gains.design["certified"] is True
    # the search result itself
    assert certified.certificate.certified
    assert np.allclose(certified.gains.K_P, gains.K_P)
    assert isinstance(certified.limited_by, str) and certified.limited_by
    # it names what limited it: a condition, the command budget, the loop as sampled or the torque limit
    assert re.search(r"eq\. \d+|the command budget|the loop as it runs|the torque limit", certified.limited_by)
    assert certified.budget_met and certified.command_noise is not None
    frac = certified.command_noise.fraction_of_limit()
    assert frac is not None and float(np.max(frac)) <= 0.05
    assert certified.evaluated > 0 and certified.lambda_J > 0
    assert certified.speed_factor > 0 and certified.damping_ratio > 0


def test_certified_design_with_a_larger_margin(testbed: FlexibleJointRobot, certified_testbed: CertifiedDesign) -> None:  # type: ignore[no-untyped-def]
    certified = certified_testbed
    strict = certified_design(testbed, margin=0.1)
    assert min(c.margin for c in strict.certificate.conditions) >= 0.1
    assert strict.certificate.decay_rate <= certified.certificate.decay_rate + 1e-9


def test_certified_design_errors(testbed: FlexibleJointRobot) -> None:
    # the SISO controller's diagonal model never matches the coupled plant (eq. 22, 36)
    with pytest.raises(DesignError, match=r"certified design: expected a SISO design certified with margin >= 0.05"):
        certified_design(testbed, method="siso")
    with pytest.raises(DesignError, match=r"method: expected 'mimo' or 'siso'"):
        certified_design(testbed, method="pid")
    with pytest.raises(DesignError, match=r"margin: expected a margin in \[0, 1\)"):
        certified_design(testbed, margin=1.5)


def test_certified_siso_design_on_an_uncoupled_robot() -> None:
    joints = ("a", "b")
    groups = (make_group(["a"], joints, 3000.0, 3.0), make_group(["b"], joints, 2000.0, 1.0))
    robot = FlexibleJointRobot(
        "uncoupled", joints, groups, Motors.create([0.15, 0.15]), ConstantInertia(np.diag([0.7, 0.05]), [18.0, 1.0])
    )
    best = certified_design(robot, method="siso")
    gains, cert = best.gains, best.certificate
    assert certify(robot, gains).to_dict() == cert.to_dict()  # the search's certificate is certify's
    assert cert.certified and min(c.margin for c in cert.conditions) >= 0.05
    assert np.count_nonzero(gains.K_P - np.diag(np.diag(gains.K_P))) == 0
