"""Transmission coupling (eq. 1-3, 7, 18-20 in [LeTien2007]): properties of T."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from flexjoint import ShapeError, SingularMatrixError
from flexjoint.model import DIFFERENTIAL_GEAR, Transmission, differential_gear
from strategies import invertible_matrices, orthogonal_matrices, partitions, spd_matrices, vectors


@st.composite
def transmissions(draw: st.DrawFn, max_joints: int = 7) -> Transmission:
    """A random block-diagonal T over a random (non-contiguous) partition."""
    n = draw(st.integers(1, max_joints))
    parts = draw(partitions(n))
    return Transmission([draw(invertible_matrices(len(ix))) for ix in parts], parts)


with_vectors = transmissions().flatmap(
    lambda tr: st.tuples(st.just(tr), vectors(tr.n, -10.0, 10.0), vectors(tr.n, -10.0, 10.0))
)


def close(a: float, b: float, x: np.ndarray, y: np.ndarray, T: np.ndarray) -> bool:
    """``a == b`` up to the rounding of ``x^T (T^-1 T) y`` (1-norms: no underflow)."""
    return abs(a - b) <= 1e-12 * np.abs(x).sum() * np.abs(y).sum() * np.linalg.cond(T) + 1e-300


def test_differential_gear_is_eq_3() -> None:
    np.testing.assert_array_equal(DIFFERENTIAL_GEAR, [[0.5, 0.5], [-0.5, 0.5]])
    T = differential_gear()
    np.testing.assert_array_equal(T, DIFFERENTIAL_GEAR)
    T[0, 0] = 7.0  # a copy: the module constant stays
    assert DIFFERENTIAL_GEAR[0, 0] == 0.5


@given(transmissions())
def test_T_is_block_diagonal_and_T_inv_its_inverse(tr: Transmission) -> None:
    n = tr.n
    np.testing.assert_allclose(tr.T @ tr.T_inv, np.eye(n), atol=1e-12)
    np.testing.assert_allclose(tr.T_inv @ tr.T, np.eye(n), atol=1e-12)


def test_T_places_blocks_on_their_indices() -> None:
    A = np.array([[1.0, 2.0], [3.0, 5.0]])
    tr = Transmission([A, [[4.0]]], [(0, 2), (1,)])
    np.testing.assert_array_equal(tr.T, [[1.0, 0.0, 2.0], [0.0, 4.0, 0.0], [3.0, 0.0, 5.0]])
    np.testing.assert_allclose(tr.T_inv[np.ix_([0, 2], [0, 2])], np.linalg.inv(A))
    assert tr.T_inv[0, 1] == tr.T_inv[1, 0] == tr.T_inv[1, 2] == tr.T_inv[2, 1] == 0.0
    # the order of a group's indices is the order of its block's rows and columns
    swapped = Transmission([A, [[4.0]]], [(2, 0), (1,)])
    np.testing.assert_array_equal(swapped.T, [[5.0, 0.0, 3.0], [0.0, 4.0, 0.0], [2.0, 0.0, 1.0]])


@given(with_vectors)
def test_power_is_conserved_through_T(case: tuple) -> None:
    # u = T^-T u_m (eq. 19 without friction) and dtheta = T dtheta_m (eq. 18)
    tr, u_m, dtheta_m = case
    u = tr.torque_to_link(u_m)
    dtheta = tr.to_link(dtheta_m)
    assert close(u_m @ dtheta_m, u @ dtheta, u_m, dtheta_m, tr.T)


@given(with_vectors)
def test_virtual_work_is_conserved_through_T(case: tuple) -> None:
    # tau_m = T^T tau (eq. 2) against theta = T theta_m (eq. 1)
    tr, tau, theta_m = case
    tau_m = tr.torque_to_motor(tau)
    theta = tr.to_link(theta_m)
    np.testing.assert_allclose(tau_m, tr.T.T @ tau)
    assert close(tau_m @ theta_m, tau @ theta, tau, theta_m, tr.T)


@given(with_vectors)
def test_conversions_round_trip(case: tuple) -> None:
    tr, x, y = case
    atol = 1e-11 * (1.0 + np.abs(x).max())
    np.testing.assert_allclose(tr.to_motor(tr.to_link(x)), x, atol=atol)
    np.testing.assert_allclose(tr.to_link(tr.to_motor(x)), x, atol=atol)
    np.testing.assert_allclose(tr.torque_to_link(tr.torque_to_motor(x)), x, atol=atol)
    np.testing.assert_allclose(tr.torque_to_motor(tr.torque_to_link(x)), x, atol=atol)
    # velocities go like positions, torques like their dual: y^T x in both coordinates
    assert close(tr.torque_to_motor(y) @ tr.to_motor(x), y @ x, x, y, tr.T)


@given(transmissions().flatmap(lambda tr: st.tuples(st.just(tr), spd_matrices(tr.n))))
def test_congruence_keeps_symmetry_and_positive_definiteness(case: tuple) -> None:
    tr, J_m = case
    J = tr.inertia_to_link(J_m)
    np.testing.assert_allclose(J, J.T, rtol=0, atol=1e-12 * np.abs(J).max())
    assert np.linalg.eigvalsh(0.5 * (J + J.T)).min() > 0.0
    np.testing.assert_allclose(
        J, np.linalg.inv(tr.T).T @ J_m @ np.linalg.inv(tr.T), rtol=1e-9, atol=1e-12 * np.abs(J).max()
    )
    np.testing.assert_allclose(tr.inertia_to_motor(J), J_m, rtol=1e-9, atol=1e-10 * np.abs(J_m).max())
    np.testing.assert_array_equal(tr.stiffness_to_link(J_m), J)


@given(transmissions().flatmap(lambda tr: st.tuples(st.just(tr), spd_matrices(tr.n), vectors(tr.n))))
def test_kinetic_energy_is_the_same_in_both_coordinates(case: tuple) -> None:
    # dtheta^T J dtheta = dtheta_m^T J_m dtheta_m with J = T^-T J_m T^-1, dtheta = T dtheta_m
    tr, J_m, dtheta_m = case
    e_m = dtheta_m @ J_m @ dtheta_m
    dtheta = tr.to_link(dtheta_m)
    e = dtheta @ tr.inertia_to_link(J_m) @ dtheta
    scale = np.linalg.norm(J_m, 2) * (dtheta_m @ dtheta_m) * np.linalg.cond(tr.T) ** 2
    assert abs(e - e_m) <= 1e-12 * scale + 1e-300


@given(transmissions().flatmap(lambda tr: st.tuples(st.just(tr), vectors(tr.n, -5.0, 5.0), orthogonal_matrices(tr.n))))
def test_congruence_keeps_the_inertia_of_an_indefinite_matrix(case: tuple) -> None:
    # Sylvester's law of inertia: the signs of the eigenvalues survive a congruence
    tr, w, V = case
    w = np.where(np.abs(w) < 0.5, 0.5, w)  # no eigenvalue near zero
    A = V @ np.diag(w) @ V.T
    B = tr.inertia_to_link(0.5 * (A + A.T))
    eig = np.linalg.eigvalsh(0.5 * (B + B.T))
    assert np.sum(eig > 0) == np.sum(w > 0)
    assert np.sum(eig < 0) == np.sum(w < 0)


def test_equal_motors_through_the_differential_look_like_2_j_m() -> None:
    tr = Transmission([DIFFERENTIAL_GEAR], [(0, 1)])
    np.testing.assert_allclose(tr.inertia_to_link(0.1492 * np.eye(2)), 0.2984 * np.eye(2))


def test_singular_block_is_rejected_with_its_index() -> None:
    with pytest.raises(
        SingularMatrixError, match=r"^coupling block 1: expected an invertible matrix .*, got condition number"
    ):
        Transmission([np.eye(1), [[1.0, 1.0], [1.0, 1.0]]], [(0,), (1, 2)])


def test_block_of_the_wrong_size_is_rejected() -> None:
    with pytest.raises(ShapeError, match=r"^coupling block 0: expected shape \(2, 2\), got shape \(3, 3\)"):
        Transmission([np.eye(3)], [(0, 1)])


@pytest.mark.parametrize("method", ["to_link", "to_motor", "torque_to_motor", "torque_to_link"])
def test_vectors_of_the_wrong_length_are_rejected(method: str) -> None:
    tr = Transmission([DIFFERENTIAL_GEAR, [[1.0]]], [(0, 1), (2,)])
    with pytest.raises(ShapeError, match=r": expected shape \(3,\), got shape \(2,\)$"):
        getattr(tr, method)([1.0, 2.0])


def test_matrices_of_the_wrong_size_are_rejected() -> None:
    tr = Transmission([DIFFERENTIAL_GEAR], [(0, 1)])
    with pytest.raises(ShapeError, match=r"^J_m: expected shape \(2, 2\), got shape \(3, 3\)"):
        tr.inertia_to_link(np.eye(3))
    with pytest.raises(ShapeError, match=r"^J: expected shape \(2, 2\), got shape \(1, 1\)"):
        tr.inertia_to_motor(1.0)
