"""The URDF rigid body (Pinocchio) and the built-in medical-7dof model: identities, not golden numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.errors import ModelFileError
from flexjoint.model.io import load_model, save_model
from flexjoint.model.pinocchio_model import PinocchioModel
from flexjoint.model.worst_case import worst_case_configuration

LIBRARY = Path(fj.__file__).parent / "model" / "library"
URDF = LIBRARY / "medical-7dof.urdf"
JOINTS = [f"j{i}" for i in range(1, 8)]


@pytest.fixture(scope="module")
def arm() -> PinocchioModel:
    return PinocchioModel(URDF, JOINTS)


@pytest.fixture(scope="module")
def configurations(arm: PinocchioModel) -> np.ndarray:
    lo, hi = arm.joint_limits()
    return lo + (hi - lo) * np.random.default_rng(7).random((12, 7))


def test_mass_matrix_is_symmetric_positive_definite(arm: PinocchioModel, configurations: np.ndarray) -> None:
    for q in configurations:
        M = arm.mass_matrix(q)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M)[0] > 0


def test_gravity_is_the_gradient_of_the_potential(arm: PinocchioModel, configurations: np.ndarray) -> None:
    h = 1e-6
    for q in configurations:
        fd = np.array(
            [(arm.potential_energy(q + h * e) - arm.potential_energy(q - h * e)) / (2 * h) for e in np.eye(7)]
        )
        np.testing.assert_allclose(arm.gravity(q), fd, rtol=1e-6, atol=1e-6)


def test_analytic_gravity_jacobian_equals_finite_differences(arm: PinocchioModel, configurations: np.ndarray) -> None:
    h = 1e-6
    for q in configurations:
        fd = np.column_stack([(arm.gravity(q + h * e) - arm.gravity(q - h * e)) / (2 * h) for e in np.eye(7)])
        G = arm.gravity_jacobian(q)
        np.testing.assert_allclose(G, fd, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(G, G.T, atol=1e-9)  # the Hessian of U_g


def test_mdot_minus_2c_is_skew_via_the_energy_balance(arm: PinocchioModel, configurations: np.ndarray) -> None:
    """dq^T (dM/dt - 2 C) dq = 0, with dM/dt along dq by central differences and C dq from Pinocchio."""
    rng = np.random.default_rng(3)
    h = 1e-6
    for q in configurations:
        dq = rng.normal(size=7)
        Mdot = (arm.mass_matrix(q + h * dq) - arm.mass_matrix(q - h * dq)) / (2 * h)
        Cdq = arm.nonlinear_effects(q, dq)
        scale = abs(dq @ Mdot @ dq) + abs(dq @ Cdq) + 1e-12
        assert abs(dq @ Mdot @ dq - 2.0 * dq @ Cdq) / scale < 1e-6


def test_forward_dynamics_inverts_the_equation_of_motion(arm: PinocchioModel, configurations: np.ndarray) -> None:
    rng = np.random.default_rng(4)
    for q in configurations:
        dq, tau = rng.normal(size=7), rng.normal(size=7) * 10
        qdd = arm.forward_dynamics(q, dq, tau)
        np.testing.assert_allclose(
            arm.mass_matrix(q) @ qdd + arm.nonlinear_effects(q, dq) + arm.gravity(q), tau, rtol=1e-9, atol=1e-9
        )


def test_link_terms_and_their_views_equal_the_separate_calls(arm: PinocchioModel, configurations: np.ndarray) -> None:
    """The simulator's per-period terms: M^-1 (upper triangle of the views), C dq + g and dg/dq."""
    rng = np.random.default_rng(5)
    upper = np.triu_indices(7)
    for q in configurations:
        dq = rng.normal(size=7)
        M_inv, b, G = arm.link_terms(q, dq)
        np.testing.assert_allclose(M_inv @ arm.mass_matrix(q), np.eye(7), atol=1e-9)
        np.testing.assert_allclose(b, arm.nonlinear_effects(q, dq) + arm.gravity(q), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(G, arm.gravity_jacobian(q), rtol=1e-12, atol=1e-12)
        Mv, bv, Gv = arm.period_terms(q, dq)
        np.testing.assert_allclose(Mv[upper], M_inv[upper], rtol=1e-12)
        np.testing.assert_allclose(bv, b, rtol=1e-12, atol=1e-12)  # not overwritten by the later calls
        np.testing.assert_allclose(Gv, G, rtol=1e-12, atol=1e-12)


def test_joints_are_matched_by_name_in_any_order(arm: PinocchioModel, configurations: np.ndarray) -> None:
    order = [6, 2, 0, 5, 1, 4, 3]
    other = PinocchioModel(URDF, [JOINTS[i] for i in order])
    for q in configurations[:3]:
        np.testing.assert_allclose(other.gravity(q[order]), arm.gravity(q)[order])
        np.testing.assert_allclose(other.mass_matrix(q[order]), arm.mass_matrix(q)[np.ix_(order, order)])
        M_inv, b, G = other.period_terms(q[order], q[order])  # a permuted model: full, permuted copies
        ix = np.ix_(order, order)
        M_ref, b_ref, G_ref = arm.link_terms(q, q)
        np.testing.assert_allclose(M_inv, M_ref[ix], atol=1e-12)
        np.testing.assert_allclose(b, b_ref[order], atol=1e-12)
        np.testing.assert_allclose(G, G_ref[ix], atol=1e-12)


def test_joint_name_mismatch_is_a_clear_error() -> None:
    with pytest.raises(ModelFileError, match=r"medical-7dof\.urdf: joints: the model's joints \['elbow'\] are not in"):
        PinocchioModel(URDF, [*JOINTS[:6], "elbow"])
    # a URDF joint the model does not list is locked (at 0, within its limits), not refused
    six = PinocchioModel(URDF, JOINTS[:6])
    assert six.n == 6 and six.locked == {"j7": 0.0}
    with pytest.raises(ModelFileError, match="no such URDF file"):
        PinocchioModel(LIBRARY / "nope.urdf", JOINTS)


def test_medical_7dof_is_consistent_with_table_1() -> None:
    robot = load_model("medical-7dof")
    rb = robot.rigid_body
    assert isinstance(rb, PinocchioModel)
    assert 9.0 <= rb.total_mass() <= 11.0  # "about 10 kg"
    assert [g.joints for g in robot.groups] == [("j1",), ("j2", "j3"), ("j4", "j5"), ("j6", "j7")]
    assert all(g.coupling_kind == "differential" for g in robot.groups[1:])
    lo, hi = robot.rigid_body.joint_ranges()
    Q = lo + (hi - lo) * np.random.default_rng(0).random((3000, 7))
    g4 = max(abs(rb.gravity(q)[3]) for q in Q)
    assert g4 == pytest.approx(18.076, rel=0.1), g4  # worst-case gravity torque on joint 4
    wc = worst_case_configuration(rb.mass_matrix, robot.groups[2].indices, rb.joint_ranges(), group=2)  # pair 4-5
    held = robot.worst_case[2]  # what the robot computes with its rigid body: the same search
    assert (wc.group, wc.largest_eigenvalue, wc.samples) == (held.group, held.largest_eigenvalue, held.samples)
    np.testing.assert_array_equal(wc.q, held.q)
    M44 = rb.mass_matrix(wc.q)[3, 3]
    assert M44 == pytest.approx(0.6807, rel=0.2), M44
    pair = robot.groups[2]
    np.testing.assert_array_equal(pair.stiffness, load_model("testbed-45").groups[0].stiffness)


def test_urdf_model_file_round_trip(tmp_path: Path) -> None:
    robot = load_model("medical-7dof")
    out = tmp_path / "sub" / "arm.yaml"
    out.parent.mkdir()
    save_model(robot, out)
    again = load_model(out)
    assert again == robot
    text = out.read_text()
    assert "kind: urdf" in text and "medical-7dof.urdf" in text


def test_urdf_model_file_errors(tmp_path: Path) -> None:
    text = (LIBRARY / "medical-7dof.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("path: medical-7dof.urdf", "path: missing.urdf"))
    with pytest.raises(ModelFileError, match=r"bad\.yaml: rigid_body\.path: expected an existing URDF file"):
        load_model(bad)
    (tmp_path / "medical-7dof.urdf").write_text(URDF.read_text())
    bad.write_text(text.replace("[j1, j2, j3, j4, j5, j6, j7]", "[j1, j2, j3, j4, j5, j6, wrist]").replace(
        "joints: [j6, j7]", "joints: [j6, wrist]"))  # fmt: skip
    expected = r"medical-7dof\.urdf: joints: the model.s joints \[.wrist.\] are not in the URDF"
    with pytest.raises(ModelFileError, match=expected):
        load_model(bad)


def test_whole_robot_mimo_design_is_certified_with_its_alpha() -> None:
    robot = load_model("medical-7dof")
    gains = fj.design_mimo(robot)
    assert gains.is_symmetric()
    cert = fj.certify(robot, gains)
    assert cert.certified, [c for c in cert.conditions if not c.holds]
    assert cert.alpha.method == "sampled+refined" and cert.alpha.q is not None
    # alpha bounds the gravity's difference quotients over the workspace
    lo, hi = robot.rigid_body.joint_ranges()
    rng = np.random.default_rng(1)
    for _ in range(200):
        q1, q2 = lo + (hi - lo) * rng.random(7), lo + (hi - lo) * rng.random(7)
        g1, g2 = robot.rigid_body.gravity(q1), robot.rigid_body.gravity(q2)
        assert np.linalg.norm(g1 - g2) <= cert.alpha.alpha * np.linalg.norm(q1 - q2) * (1 + 1e-9)


def test_the_code_generators_read_plain_data_and_check_against_the_model(
    arm: PinocchioModel, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The generators take a ``URDFSpec`` (what ``urdf_spec`` reads off the model) and a rigid body to
    check against; a spec that does not describe that body is refused, not exported or simulated."""
    import dataclasses
    import pickle

    from flexjoint._ccode import compiler
    from flexjoint.model.gravity_code import urdf_gravity_code
    from flexjoint.model.rigid_body_code import CompiledRigidBody
    from flexjoint.model.symbolic import URDFSpec

    spec = arm.urdf_spec()
    assert spec == URDFSpec(URDF, tuple(JOINTS), (), (0.0, 0.0, -9.81), ("JointModelRZ", "JointModelRY") * 3
                            + ("JointModelRZ",))  # fmt: skip
    assert pickle.loads(pickle.dumps(spec)) == spec
    assert urdf_gravity_code(spec, arm) == arm.gravity_c_code()
    weightless = dataclasses.replace(spec, gravity=(0.0, 0.0, 0.0))
    with pytest.raises(fj.ValidationError, match=r"^robot.rigid_body: expected CasADi's gravity of medical-7dof.urdf "
                       r"equal to Pinocchio's, got a difference of [0-9.e+-]+ N m at q = \["):  # fmt: skip
        urdf_gravity_code(weightless, arm)
    if compiler() is not None:
        monkeypatch.setenv("FLEXJOINT_CACHE", str(tmp_path))
        compiled = CompiledRigidBody(spec, arm)
        assert compiled.library.parent == tmp_path
        assert CompiledRigidBody(spec, arm).library == compiled.library  # one library per spec, built once
        assert pickle.loads(pickle.dumps(compiled)).library == compiled.library
        with pytest.raises(fj.ValidationError, match=r"^robot.rigid_body: expected compiled h equal to Pinocchio's"):
            CompiledRigidBody(weightless, arm)


def test_the_rigid_body_built_with_the_hosts_vector_instructions_computes_the_same_numbers(
    arm: PinocchioModel, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """:func:`~flexjoint.model.rigid_body_code.isa_flags` only speed the code up: built with them and without, the
    terms of 200 seeded configurations and velocities agree to the last bit (ISO C contracts no multiply-add), and
    the stage function's ``M``, ``h`` are the full function's."""
    from flexjoint._ccode import compiler
    from flexjoint.model import rigid_body_code as rbc

    if compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("FLEXJOINT_CACHE", str(tmp_path))
    isa = rbc.isa_flags()
    fast = rbc.CompiledRigidBody(arm.urdf_spec(), arm)
    monkeypatch.setattr(rbc, "isa_flags", lambda: ())
    plain = rbc.CompiledRigidBody(arm.urdf_spec(), arm)
    assert (fast.library != plain.library) == bool(isa)  # the flags are in the cache key
    rng = np.random.default_rng(5)
    lo, hi = arm.joint_ranges()
    for _ in range(200):
        q, dq = rng.uniform(lo, hi), rng.uniform(-2.0, 2.0, arm.n)
        for a, b in zip(fast.terms(q, dq), plain.terms(q, dq), strict=True):
            np.testing.assert_array_equal(a, b)
        M, h, _ = fast.terms(q, dq)
        M_s, h_s, G_s = fast.terms(q, dq, stage=True)
        np.testing.assert_array_equal(M_s, M)
        np.testing.assert_array_equal(h_s, h)
        assert not G_s.any()  # the stage function leaves dg/dq alone
