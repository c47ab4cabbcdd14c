"""Link-side dynamics: ConstantInertia against properties E.1-E.3 of [LeTien2007]."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from flexjoint import NotPositiveDefiniteError, ShapeError
from flexjoint.model import ConstantInertia, RigidBody
from strategies import spd_matrices, vectors


@st.composite
def bodies(draw: st.DrawFn) -> ConstantInertia:
    n = draw(st.integers(1, 5))
    return ConstantInertia(draw(spd_matrices(n, 1e-3, 10.0)), draw(vectors(n, -50.0, 50.0)))


def with_points(k: int) -> st.SearchStrategy[tuple]:
    """A body and ``k`` configurations [rad]."""
    return bodies().flatmap(lambda b: st.tuples(st.just(b), *[vectors(b.n, -7.0, 7.0)] * k))


H = 1e-6  # finite-difference step [rad]


def gradient(f, q: np.ndarray) -> np.ndarray:
    """Central differences of a scalar or vector function, one column per coordinate."""
    cols = [(np.asarray(f(q + H * e)) - np.asarray(f(q - H * e))) / (2 * H) for e in np.eye(q.size)]
    return np.stack(cols, axis=-1)


def test_is_a_rigid_body() -> None:
    assert isinstance(ConstantInertia(np.eye(2)), RigidBody)


@given(with_points(2))
def test_mass_matrix_is_constant_spd_and_no_coriolis(case: tuple) -> None:
    body, q, dq = case
    M = body.mass_matrix(q)
    np.testing.assert_array_equal(M, body.mass_matrix(np.zeros(body.n)))
    np.testing.assert_array_equal(M, M.T)
    assert np.linalg.eigvalsh(M).min() > 0.0
    np.testing.assert_array_equal(body.nonlinear_effects(q, dq), np.zeros(body.n))


@given(with_points(1))
def test_gravity_is_the_gradient_of_the_potential(case: tuple) -> None:
    body, q = case
    np.testing.assert_allclose(
        gradient(body.potential_energy, q), body.gravity(q), rtol=1e-6, atol=1e-7 * (1 + np.abs(body.a).max())
    )


@given(with_points(1))
def test_gravity_jacobian_is_the_derivative_of_gravity(case: tuple) -> None:
    body, q = case
    G = body.gravity_jacobian(q)
    assert G.shape == (body.n, body.n)
    np.testing.assert_array_equal(G, G.T)  # the Hessian of U_g
    np.testing.assert_allclose(gradient(body.gravity, q), G, rtol=1e-6, atol=1e-7 * (1 + np.abs(body.a).max()))


def test_hanging_rest_position() -> None:
    body = ConstantInertia(np.eye(2), [3.0, 4.0])
    assert body.potential_energy(np.zeros(2)) == 0.0
    np.testing.assert_array_equal(body.gravity(np.zeros(2)), [0.0, 0.0])
    np.testing.assert_allclose(body.gravity(np.array([np.pi / 2, -np.pi / 2])), [3.0, -4.0])
    assert ConstantInertia(np.eye(3)).exact_gravity_lipschitz() == 0.0  # no gravity by default


@given(with_points(2))
def test_lipschitz_constant_bounds_gravity(case: tuple) -> None:
    # eq. 12: ||g(q1) - g(q2)|| <= alpha ||q1 - q2||, and the implied eq. 13
    body, q1, q2 = case
    alpha = body.exact_gravity_lipschitz()
    d = np.linalg.norm(q1 - q2)
    assert np.linalg.norm(body.gravity(q1) - body.gravity(q2)) <= alpha * d * (1 + 1e-12) + 1e-12
    lhs = abs(body.potential_energy(q2) - body.potential_energy(q1) + (q1 - q2) @ body.gravity(q2))
    assert lhs <= 0.5 * alpha * d**2 * (1 + 1e-9) + 1e-9


@given(bodies())
def test_lipschitz_constant_is_tight(body: ConstantInertia) -> None:
    # near the rest position of the joint with the largest amplitude the bound is reached
    alpha = body.exact_gravity_lipschitz()
    i = int(np.argmax(np.abs(body.a)))
    q = np.zeros(body.n)
    q[i] = 1e-4
    ratio = np.linalg.norm(body.gravity(q) - body.gravity(np.zeros(body.n))) / 1e-4
    assert ratio == pytest.approx(alpha, rel=1e-7, abs=1e-12)
    np.testing.assert_allclose(alpha, np.linalg.norm(body.gravity_jacobian(np.zeros(body.n)), 2))


def test_equality() -> None:
    M = np.array([[2.0, 0.5], [0.5, 1.0]])
    a = ConstantInertia(M, [1.0, 2.0])
    assert a == ConstantInertia(M.copy(), [1.0, 2.0])
    assert a != ConstantInertia(M, [1.0, 2.5])
    assert a != ConstantInertia(2 * M, [1.0, 2.0])
    assert a != "M"
    with pytest.raises(TypeError):
        hash(a)


@pytest.mark.parametrize(
    ("M", "a", "error", "match"),
    [
        (
            np.diag([1.0, -1.0]),
            None,
            NotPositiveDefiniteError,
            r"^mass_matrix: expected a positive definite matrix, got smallest eigenvalue -1$",
        ),
        (np.ones((2, 3)), None, ShapeError, r"^mass_matrix: expected a square matrix, got shape \(2, 3\)$"),
        (np.eye(2), [1.0, 2.0, 3.0], ShapeError, r"^gravity_amplitude: expected shape \(2,\), got shape \(3,\)$"),
        (np.eye(2), [1.0, np.inf], ValueError, r"^gravity_amplitude: expected finite values, got inf at index \(1,\)$"),
    ],
)
def test_bad_parameters_are_rejected(M: np.ndarray, a: object, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        ConstantInertia(M, a)
    with pytest.raises(error, match=match):  # the interface's constructor checks the same way
        RigidBody.from_constant_dynamics(M, a)


@given(bodies())
def test_a_body_from_its_constant_dynamics_is_that_body(body: ConstantInertia) -> None:
    """``RigidBody.from_constant_dynamics`` (what a layer outside the model builds a constant body with)
    inverts :meth:`RigidBody.constant_dynamics`."""
    M, a = body.constant_dynamics()
    made = RigidBody.from_constant_dynamics(M, a)
    assert made == body and made.constant_inertia
    held = made.constant_dynamics()
    assert held is not None
    np.testing.assert_array_equal(held[0], M)
    np.testing.assert_array_equal(held[1], a)
    np.testing.assert_array_equal(RigidBody.from_constant_dynamics(M).gravity(np.ones(body.n)), np.zeros(body.n))


def test_the_gravity_code_record_lives_in_the_interface() -> None:
    """``GravityCode`` is the interface's (``rigid``); the generators' module still names it."""
    from flexjoint.model import GravityCode, gravity_code, rigid

    assert gravity_code.GravityCode is rigid.GravityCode is GravityCode
    code = ConstantInertia(np.eye(2), [18.0, 1.0]).gravity_c_code()
    assert isinstance(code, GravityCode)
    assert "g[0] = 18.0 * sin(q[0]);" in code.source and "g[1] = 1.0 * sin(q[1]);" in code.source
    assert gravity_code.constant_inertia_gravity_code([18.0, 1.0]) == code
