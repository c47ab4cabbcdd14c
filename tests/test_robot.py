"""The flexible-joint robot (eq. 4-8, 17-20) and its modal analysis (eq. 15-16, 24)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given
from hypothesis import strategies as st

from flexjoint import NotPositiveDefiniteError, NotSymmetricError, ShapeError, SingularMatrixError, ValidationError
from flexjoint.model import (
    DIFFERENTIAL_GEAR,
    ConstantInertia,
    FlexibleJointRobot,
    Friction,
    Motors,
    double_diagonalize,
    free_frequencies_hz,
    make_group,
)
from strategies import robots, sizes, spd_matrices, vectors


def group_mask(robot: FlexibleJointRobot) -> np.ndarray:
    """True where joints ``i`` and ``j`` are in the same group."""
    mask = np.zeros((robot.n, robot.n), dtype=bool)
    for g in robot.groups:
        mask[np.ix_(g.indices, g.indices)] = True
    return mask


def small_robot(**changes: object) -> FlexibleJointRobot:
    """Joints a, b, c; the non-contiguous pair (a, c) coupled by a differential, b alone."""
    joints = ("a", "b", "c")
    K = np.array([[300.0, -50.0], [-50.0, 200.0]])
    args: dict = {
        "name": "small",
        "joints": joints,
        "groups": (
            make_group(["a", "c"], joints, K, 0.01 * K, "differential"),
            make_group(["b"], joints, 100.0, 0.5),
        ),
        "motors": Motors.create([0.1, 0.2, 0.3]),
        "rigid_body": ConstantInertia(np.diag([1.0, 0.5, 0.25]) + 0.05, [10.0, 0.0, 1.0]),
    }
    args.update(changes)
    return FlexibleJointRobot(**args)


# ------------------------------------------------------------ block structure
@given(robots())
def test_K_D_T_J_are_block_diagonal_over_the_groups(robot: FlexibleJointRobot) -> None:
    off = ~group_mask(robot)
    for A in (robot.K, robot.D, robot.T, robot.transmission.T_inv, robot.J):
        assert np.all(A[off] == 0.0)
    for gi, g in enumerate(robot.groups):
        np.testing.assert_array_equal(robot.block(robot.K, gi), g.stiffness)
        np.testing.assert_array_equal(robot.block(robot.D, gi), g.damping)
        np.testing.assert_array_equal(robot.block(robot.T, gi), g.coupling)
    for A in (robot.K, robot.D, robot.J):
        np.testing.assert_array_equal(A, A.T)
        assert np.linalg.eigvalsh(A).min() > 0.0
    np.testing.assert_array_equal(robot.J_m, np.diag(robot.motors.inertia))
    Ti = np.linalg.inv(robot.T)
    np.testing.assert_allclose(robot.J, Ti.T @ robot.J_m @ Ti, rtol=1e-9, atol=1e-12 * np.abs(robot.J).max())


def test_non_contiguous_group_is_placed_on_its_joints() -> None:
    r = small_robot()
    np.testing.assert_array_equal(r.K, [[300.0, 0.0, -50.0], [0.0, 100.0, 0.0], [-50.0, 0.0, 200.0]])
    np.testing.assert_allclose(r.D, [[3.0, 0.0, -0.5], [0.0, 0.5, 0.0], [-0.5, 0.0, 2.0]], rtol=1e-15)
    np.testing.assert_array_equal(r.T, [[0.5, 0.0, 0.5], [0.0, 1.0, 0.0], [-0.5, 0.0, 0.5]])
    # motors a, c (0.1, 0.3) behind one differential: J = T^-T J_m T^-1 couples (a, c) only
    np.testing.assert_allclose(r.J, [[0.4, 0.0, 0.2], [0.0, 0.2, 0.0], [0.2, 0.0, 0.4]], rtol=1e-15)


@given(robots())
def test_group_of_and_index(robot: FlexibleJointRobot) -> None:
    for i, name in enumerate(robot.joints):
        assert robot.index(name) == i
        gi = robot.group_of(name)
        assert robot.group_of(i) == gi
        assert name in robot.groups[gi].joints
        assert i in robot.groups[gi].indices
    for g in robot.groups:  # groups are in link order and their indices match their names
        assert list(g.indices) == sorted(g.indices)
        assert tuple(robot.joints[i] for i in g.indices) == g.joints


def test_unknown_joint_is_rejected() -> None:
    r = small_robot()
    with pytest.raises(ValidationError, match=r"^joint: expected one of \['a', 'b', 'c'\], got 'z'$"):
        r.index("z")
    with pytest.raises(ValidationError, match=r"^joint: expected one of \['a', 'b', 'c'\], got 'z'$"):
        r.group_of("z")
    with pytest.raises(ValidationError, match=r"^joint: expected an index in 0\.\.2, got 3$"):
        r.group_of(3)


def test_make_group_sorts_to_link_order() -> None:
    joints = ["j1", "j2", "j3"]
    K = np.array([[3.0, 1.0], [1.0, 2.0]])  # in the order written: j3, j1
    T = np.array([[1.0, 2.0], [0.0, 1.0]])
    g = make_group(["j3", "j1"], joints, K, 2 * K, T)
    assert g.joints == ("j1", "j3")
    assert g.indices == (0, 2)
    assert g.size == 2
    np.testing.assert_array_equal(g.stiffness, [[2.0, 1.0], [1.0, 3.0]])
    np.testing.assert_array_equal(g.damping, [[4.0, 2.0], [2.0, 6.0]])
    np.testing.assert_array_equal(g.coupling, [[1.0, 0.0], [2.0, 1.0]])
    assert g.coupling_kind == "matrix"
    # a differential written against link order is no longer the block of eq. 3
    d = make_group(["j3", "j1"], joints, K, K, "differential")
    np.testing.assert_array_equal(d.coupling, DIFFERENTIAL_GEAR[::-1, ::-1])
    assert d.coupling_kind == "matrix"
    assert make_group(["j1", "j3"], joints, K, K, "differential").coupling_kind == "differential"
    assert make_group(["j2"], joints, 1.0, 1.0).coupling_kind == "identity"


@pytest.mark.parametrize(
    ("args", "error", "match"),
    [
        (
            (["j1", "j9"], [[1.0, 0.0], [0.0, 1.0]], np.eye(2), None),
            ValidationError,
            r"^g\.joints: expected names among \['j1', 'j2', 'j3'\], got unknown \['j9'\]$",
        ),
        (
            (["j1", "j2", "j3"], np.eye(3), np.eye(3), "differential"),
            ValidationError,
            r"^g\.coupling: expected a group of 2 joints for 'differential', got 3 joints$",
        ),
        (
            (["j1"], 1.0, 1.0, "diff"),
            ValidationError,
            r"^g\.coupling: expected 'identity', 'differential' or a square matrix, got 'diff'$",
        ),
        (
            (["j1", "j2"], np.eye(2), np.eye(2), [[1.0, 2.0], [0.5, 1.0]]),
            SingularMatrixError,
            r"^g\.coupling: expected an invertible matrix",
        ),
        (
            (["j1", "j2"], np.eye(2), np.eye(2), np.eye(3)),
            ShapeError,
            r"^g\.coupling: expected shape \(2, 2\), got shape \(3, 3\)$",
        ),
        (
            (["j1", "j2"], [[1.0, 0.5], [0.0, 1.0]], np.eye(2), None),
            NotSymmetricError,
            r"^g\.stiffness: expected a symmetric matrix",
        ),
        (
            (["j1", "j2"], np.eye(2), [[1.0, 2.0], [2.0, 1.0]], None),
            NotPositiveDefiniteError,
            r"^g\.damping: expected a positive definite matrix, got smallest eigenvalue -1$",
        ),
        (
            (["j1", "j2"], 1.0, np.eye(2), None),
            ShapeError,
            r"^g\.stiffness: expected shape \(2, 2\), got shape \(1, 1\)$",
        ),
    ],
)
def test_make_group_rejects_bad_input(args: tuple, error: type, match: str) -> None:
    joints, K, D, T = args
    with pytest.raises(error, match=match):
        make_group(joints, ["j1", "j2", "j3"], K, D, T, where="g")


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"joints": ("a", "b", "a")}, r"^joints: expected unique joint names, got duplicates \['a'\]$"),
        ({"groups": None}, r"^groups: expected a partition of the 3 joints, got group indices \[0, 2\]$"),
        ({"motors": Motors.create([0.1, 0.2])}, r"^motors: expected 3 motors \(one per joint\), got 2$"),
        ({"rigid_body": ConstantInertia(np.eye(2))}, r"^rigid_body: expected dynamics of 3 joints, got 2$"),
    ],
)
def test_robot_rejects_inconsistent_parts(changes: dict, match: str) -> None:
    if changes.get("groups", 0) is None:
        changes["groups"] = small_robot().groups[:1]
    with pytest.raises(ValidationError, match=match):
        small_robot(**changes)


def test_groups_overlapping_are_rejected() -> None:
    r = small_robot()
    with pytest.raises(
        ValidationError, match=r"^groups: expected a partition of the 3 joints, got group indices \[0, 1, 1, 2\]$"
    ):
        small_robot(groups=(r.groups[0], r.groups[1], r.groups[1]))


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        (
            {"inertia": [0.1, -0.1]},
            ValidationError,
            r"^motors\.inertia: expected positive values, got -0\.1 at index 1$",
        ),
        (
            {"inertia": [0.1, 0.1], "torque_limit": [1.0]},
            ShapeError,
            r"^motors\.torque_limit: expected shape \(2,\), got shape \(1,\)$",
        ),
        (
            {"inertia": [0.1, 0.1], "torque_constant": [1.0, 0.0]},
            ValidationError,
            r"^motors\.torque_constant: expected positive values, got 0 at index 1$",
        ),
        (
            {"inertia": [0.1, 0.1], "friction": Friction.none(3)},
            ValidationError,
            r"^motors\.friction: expected 2 motors, got 3$",
        ),
    ],
)
def test_motors_reject_bad_input(kwargs: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        Motors.create(**kwargs)


# -------------------------------------------------------- command conversions
@given(robots().flatmap(lambda r: st.tuples(st.just(r), *[vectors(r.n, -10.0, 10.0)] * 3)))
def test_motor_and_link_commands_round_trip_with_friction(case: tuple) -> None:
    robot, u_m, f, dtheta_m = case
    tol = 1e-10 * (1.0 + np.abs(u_m).max() + np.abs(f).max())
    u = robot.motor_command_to_link(u_m, f)
    np.testing.assert_allclose(u, np.linalg.solve(robot.T.T, u_m - f), rtol=1e-9, atol=tol)  # eq. 19
    np.testing.assert_allclose(robot.link_command_to_motor(u, f), u_m, rtol=1e-9, atol=tol)
    np.testing.assert_allclose(
        robot.motor_command_to_link(robot.link_command_to_motor(u_m, f), f), u_m, rtol=1e-9, atol=tol
    )
    np.testing.assert_allclose(robot.motor_command_to_link(u_m), robot.transmission.torque_to_link(u_m))
    np.testing.assert_allclose(robot.link_command_to_motor(u), robot.transmission.torque_to_motor(u))
    # the power that reaches the joints is the motor power minus what friction takes
    dtheta = robot.transmission.to_link(dtheta_m)
    scale = np.abs(u_m - f).sum() * np.abs(dtheta_m).sum() * np.linalg.cond(robot.T)
    assert abs(u @ dtheta - (u_m - f) @ dtheta_m) <= 1e-12 * scale + 1e-300


def test_command_of_the_wrong_length_is_rejected() -> None:
    r = small_robot()
    with pytest.raises(ShapeError, match=r"^u_m: expected shape \(3,\), got shape \(2,\)$"):
        r.motor_command_to_link([1.0, 2.0])
    with pytest.raises(ShapeError, match=r"^tau_fric_m: expected shape \(3,\), got shape \(1,\)$"):
        r.link_command_to_motor(np.zeros(3), [1.0])


def test_friction_defaults_to_none() -> None:
    r = small_robot()
    assert r.motors.friction is None
    assert r.friction.is_zero()
    assert r.friction.n == 3


def test_is_coupled(testbed: FlexibleJointRobot) -> None:
    assert testbed.is_coupled()
    assert small_robot().is_coupled()
    joints = ("a", "b")
    diagonal = FlexibleJointRobot(
        "diag",
        joints,
        (make_group(["a"], joints, 1.0, 1.0), make_group(["b"], joints, 2.0, 1.0)),
        Motors.create([1.0, 1.0]),
        ConstantInertia(np.diag([1.0, 2.0])),
    )
    assert not diagonal.is_coupled()
    full_M = dataclasses.replace(diagonal, rigid_body=ConstantInertia([[1.0, 0.1], [0.1, 2.0]]))
    assert full_M.is_coupled()


def test_equality() -> None:
    r = small_robot()
    assert r == small_robot()
    assert r != small_robot(name="other")
    assert r != small_robot(motors=Motors.create([0.1, 0.2, 0.31]))
    assert r != small_robot(rigid_body=ConstantInertia(np.eye(3)))
    assert r != small_robot(motors=Motors.create([0.1, 0.2, 0.3], friction=Friction.none(3)))
    assert r != small_robot(motors=Motors.create([0.1, 0.2, 0.3], torque_limit=[1.0, 1.0, 1.0]))
    assert r != small_robot(motors=Motors.create([0.1, 0.2, 0.3], torque_constant=[1.0, 1.0, 1.0]))
    f = {"coulomb": [1.0, 1.0, 1.0], "viscous": [0.5, 0.5, 0.5], "load": [0.0, 0.1, 0.0], "stick_velocity": 1e-3}
    with_friction = small_robot(motors=Motors.create([0.1, 0.2, 0.3], friction=Friction.create(**f)))
    assert with_friction == small_robot(motors=Motors.create([0.1, 0.2, 0.3], friction=Friction.create(**f)))
    for key, value in (
        ("coulomb", [1.0, 1.1, 1.0]),
        ("viscous", [0.5, 0.5, 0.6]),
        ("load", [0.0] * 3),
        ("stick_velocity", 2e-3),
    ):
        other = Friction.create(**{**f, key: value})
        assert with_friction != small_robot(motors=Motors.create([0.1, 0.2, 0.3], friction=other)), key
    g0 = r.groups[0]
    stiffer = dataclasses.replace(g0, stiffness=g0.stiffness * 1.01)
    assert r != small_robot(groups=(stiffer, r.groups[1]))
    assert r != 3
    with pytest.raises(TypeError):
        hash(r)


# ------------------------------------------------------- double diagonalising
pairs = sizes.flatmap(lambda k: st.tuples(spd_matrices(k), spd_matrices(k, 1e-4, 1e1)))


@given(pairs)
def test_double_diagonalize(case: tuple) -> None:
    K, M = case
    Q, M_Q = double_diagonalize(K, M)
    k = K.shape[0]
    assert Q.shape == (k, k)
    assert M_Q.shape == (k,)
    np.testing.assert_allclose(Q @ Q.T, K, rtol=1e-9, atol=1e-11 * np.abs(K).max())
    np.testing.assert_allclose(Q @ np.diag(M_Q) @ Q.T, M, rtol=1e-8, atol=1e-10 * np.abs(M).max())
    assert np.all(M_Q > 0.0)
    assert np.all(np.diff(M_Q) >= 0.0)
    # f_Q = Q^-1 f decouples eq. 15: Q^-1 M Q^-T = M_Q, Q^-1 K Q^-T = I (eq. 16)
    Qi = np.linalg.inv(Q)
    np.testing.assert_allclose(Qi @ K @ Qi.T, np.eye(k), atol=1e-8)
    # sign convention: the largest entry of each mode shape is positive
    cols = np.arange(k)
    assert np.all(Q[np.argmax(np.abs(Q), axis=0), cols] > 0.0)


@given(pairs)
def test_modal_inertias_are_the_generalized_eigenvalues(case: tuple) -> None:
    # K x = w^2 M x: w^2 = 1 / M_Q
    K, M = case
    _, M_Q = double_diagonalize(K, M)
    w2 = scipy.linalg.eigh(K, M, eigvals_only=True)
    np.testing.assert_allclose(np.sort(1.0 / M_Q), w2, rtol=1e-8)


@given(sizes.flatmap(lambda k: st.tuples(spd_matrices(k), spd_matrices(k, 1e-4, 1e1), spd_matrices(k, 1e-4, 1e1))))
def test_free_frequencies(case: tuple) -> None:
    # motor and link free: J thdd = -K e, M qdd = K e with e = theta - q, so
    # edd = -(J^-1 + M^-1) K e: the resonances are the eigenvalues of (J^-1 + M^-1) K
    K, J, M = case
    w2 = np.linalg.eigvals((np.linalg.inv(J) + np.linalg.inv(M)) @ K).real
    expected = np.sort(np.sqrt(w2)) / (2 * np.pi)
    free = free_frequencies_hz(K, J, M)
    assert free.shape == (K.shape[0],)
    assert np.all(np.diff(free) >= 0.0)
    np.testing.assert_allclose(free, expected, rtol=1e-6)


def test_free_frequency_of_one_two_mass_system() -> None:
    k, j, m = 1000.0, 0.5, 2.0
    hz = free_frequencies_hz(np.array([[k]]), np.array([[j]]), np.array([[m]]))
    np.testing.assert_allclose(hz, [np.sqrt(k * (1 / j + 1 / m)) / (2 * np.pi)])


@given(robots(), st.floats(-3.0, 3.0))
def test_modal_analysis(robot: FlexibleJointRobot, q0: float) -> None:
    q = np.full(robot.n, q0)
    modes = robot.modal_analysis(q)
    assert len(modes) == len(robot.groups)
    M = robot.mass_matrix(q)
    for gi, (g, gm) in enumerate(zip(robot.groups, modes, strict=True)):
        k = g.size
        assert gm.group == gi
        assert gm.joints == g.joints
        assert gm.Q.shape == (k, k)
        for name in ("M_Q", "locked_hz", "free_hz"):
            assert getattr(gm, name).shape == (k,)
        M_i = M[np.ix_(g.indices, g.indices)]
        np.testing.assert_allclose(gm.Q @ gm.Q.T, g.stiffness, rtol=1e-9, atol=1e-11 * np.abs(g.stiffness).max())
        np.testing.assert_allclose(gm.Q @ np.diag(gm.M_Q) @ gm.Q.T, M_i, rtol=1e-8, atol=1e-10 * np.abs(M_i).max())
        w2 = scipy.linalg.eigh(g.stiffness, M_i, eigvals_only=True)
        np.testing.assert_allclose(np.sort(gm.locked_hz), np.sqrt(w2) / (2 * np.pi), rtol=1e-8)
        np.testing.assert_allclose(gm.locked_hz, 1.0 / (2 * np.pi * np.sqrt(gm.M_Q)))
        J_i = robot.J[np.ix_(g.indices, g.indices)]
        np.testing.assert_allclose(gm.free_hz, free_frequencies_hz(g.stiffness, J_i, M_i))
        # freeing the motors only raises each resonance (interlacing, motor inertia finite)
        assert np.all(np.sort(gm.free_hz) >= np.sort(gm.locked_hz) * (1 - 1e-9))


def test_modal_analysis_defaults_to_zero_configuration(testbed: FlexibleJointRobot) -> None:
    a, b = testbed.modal_analysis(), testbed.modal_analysis(np.zeros(2))
    np.testing.assert_array_equal(a[0].Q, b[0].Q)
    with pytest.raises(ShapeError, match=r"^q: expected shape \(2,\), got shape \(3,\)$"):
        testbed.modal_analysis(np.zeros(3))


@pytest.mark.parametrize(
    ("K", "M", "error", "match"),
    [
        (np.diag([1.0, -1.0]), np.eye(2), NotPositiveDefiniteError, r"^K: expected a positive definite matrix"),
        (
            np.eye(2),
            np.diag([1.0, 0.0]),
            NotPositiveDefiniteError,
            r"^M: expected a positive definite matrix, got smallest eigenvalue 0$",
        ),
        (np.eye(2), np.eye(3), ShapeError, r"^M: expected shape \(2, 2\), got shape \(3, 3\)$"),
        (np.array([[1.0, 0.2], [0.0, 1.0]]), np.eye(2), NotSymmetricError, r"^K: expected a symmetric matrix"),
    ],
)
def test_double_diagonalize_rejects_bad_input(K: np.ndarray, M: np.ndarray, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        double_diagonalize(K, M)


def test_the_worst_case_search_reads_plain_data() -> None:
    """``worst_case_configuration`` needs no robot: ``M(q)``, the group's indices and the box. Here the
    block of joint 0 is ``2 + cos(q_1)`` (largest, 3, at ``q_1 = 0``) and joint 1's is constant."""
    from flexjoint.model import worst_case_configuration

    def mass_matrix(q: np.ndarray) -> np.ndarray:
        return np.diag([2.0 + np.cos(q[1]), 1.0])

    box = (np.array([-1.0, -2.0]), np.array([1.0, 2.5]))
    wc = worst_case_configuration(mass_matrix, (0,), box, group=4, samples=50, seed=3)
    assert (wc.group, wc.samples) == (4, 50)
    assert wc.largest_eigenvalue == pytest.approx(3.0, abs=1e-9) and abs(wc.q[1]) < 1e-4
    assert np.all(box[0] <= wc.q) and np.all(wc.q <= box[1])
    again = worst_case_configuration(mass_matrix, (0,), box, group=4, samples=50, seed=3)
    np.testing.assert_array_equal(again.q, wc.q)  # seeded
