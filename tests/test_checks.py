"""The input checks of flexjoint._checks and the exception hierarchy of flexjoint.errors."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from flexjoint import errors
from flexjoint._checks import (
    MAX_CONDITION,
    as_array,
    as_matrix,
    as_vector,
    check_invertible,
    check_positive,
    check_positive_definite,
    check_symmetric,
)
from flexjoint.errors import (
    FlexJointError,
    ModelFileError,
    NotPositiveDefiniteError,
    NotSymmetricError,
    ShapeError,
    SingularMatrixError,
    ValidationError,
)
from strategies import invertible_matrices, sizes, spd_matrices


def message(name: str, expected: str, got: str) -> str:
    """The regular expression of a whole ``name: expected ..., got ...`` message."""
    return "^" + re.escape(f"{name}: expected {expected}, got {got}")


# ----------------------------------------------------------------- exceptions
@pytest.mark.parametrize(
    "cls",
    [
        ValidationError,
        ShapeError,
        NotSymmetricError,
        NotPositiveDefiniteError,
        SingularMatrixError,
        errors.DesignError,
        errors.ControllabilityError,
    ],
)
def test_validation_errors_are_value_errors_and_keep_their_data(cls: type[ValidationError]) -> None:
    exc = cls("K", "a symmetric matrix", "a list")
    assert isinstance(exc, ValueError)
    assert isinstance(exc, FlexJointError)
    assert (exc.name, exc.expected, exc.got) == ("K", "a symmetric matrix", "a list")
    assert str(exc) == "K: expected a symmetric matrix, got a list"
    with pytest.raises(ValueError, match=message("K", "a symmetric matrix", "a list")):
        raise exc


def test_model_file_error_names_file_and_key() -> None:
    exc = ModelFileError("robot.yaml", "groups[0].stiffness", "expected x, got y")
    assert isinstance(exc, ValueError)
    assert isinstance(exc, FlexJointError)
    assert (exc.path, exc.key, exc.message) == ("robot.yaml", "groups[0].stiffness", "expected x, got y")
    assert str(exc) == "robot.yaml: groups[0].stiffness: expected x, got y"
    assert str(ModelFileError("robot.yaml", "", "not a mapping")) == "robot.yaml: not a mapping"


def test_every_error_is_exported_and_a_flexjoint_error() -> None:
    for name in errors.__all__:
        assert issubclass(getattr(errors, name), FlexJointError)


# ------------------------------------------------------------------- as_array
def test_as_array_returns_float64() -> None:
    a = as_array([[1, 2], [3, 4]], "x", (2, None))
    assert a.dtype == np.float64
    np.testing.assert_array_equal(a, [[1.0, 2.0], [3.0, 4.0]])


@pytest.mark.parametrize(
    ("x", "shape", "expected", "got"),
    [
        ([1.0, 2.0, 3.0], (2,), "shape (2,)", "shape (3,)"),
        ([1.0, 2.0, 3.0], (None, 2), "shape (n, 2)", "shape (3,)"),
        ([[1.0, 2.0]], (2, None), "shape (2, n)", "shape (1, 2)"),
        (5.0, (1,), "shape (1,)", "shape ()"),
    ],
)
def test_as_array_wrong_shape(x: object, shape: tuple, expected: str, got: str) -> None:
    with pytest.raises(ShapeError, match=message("x", expected, got)):
        as_array(x, "x", shape)


@pytest.mark.parametrize(
    ("x", "got"),
    [
        ([1.0, float("nan")], "nan at index (1,)"),
        ([[1.0, 2.0], [float("inf"), 0.0]], "inf at index (1, 0)"),
        (float("-inf"), "-inf at index ()"),
    ],
)
def test_as_array_not_finite(x: object, got: str) -> None:
    with pytest.raises(ValidationError, match=message("x", "finite values", got)):
        as_array(x, "x")


@pytest.mark.parametrize(
    ("x", "got"),
    [("abc", "str"), ([[1.0, 2.0], [3.0]], "list"), ({"a": 1}, "dict"), (None, "NoneType"), (1 + 2j, "complex")],
)
def test_as_array_not_numeric(x: object, got: str) -> None:
    with pytest.raises(ShapeError, match=message("stiffness", "an array of real numbers", got)):
        as_array(x, "stiffness")


def test_as_vector_and_as_matrix_accept_a_scalar() -> None:
    assert as_vector(2.0, "v").shape == (1,)
    assert as_matrix(2.0, "A").shape == (1, 1)
    assert as_matrix(2.0, "A", 1)[0, 0] == 2.0


def test_as_vector_wrong_length() -> None:
    with pytest.raises(ShapeError, match=message("v", "shape (3,)", "shape (2,)")):
        as_vector([1.0, 2.0], "v", 3)
    with pytest.raises(ShapeError, match=message("v", "shape (n,)", "shape (2, 2)")):
        as_vector(np.eye(2), "v")


def test_as_matrix_not_square() -> None:
    with pytest.raises(ShapeError, match=message("A", "a square matrix", "shape (2, 3)")):
        as_matrix(np.ones((2, 3)), "A")
    with pytest.raises(ShapeError, match=message("A", "shape (2, 2)", "shape (3, 3)")):
        as_matrix(np.eye(3), "A", 2)


# ------------------------------------------------------------ check_symmetric
@given(spd_matrices(4, 1e-3, 1e3), st.floats(-1.0, 1.0))
def test_check_symmetric_accepts_tiny_asymmetry_and_returns_symmetric_part(S: np.ndarray, e: float) -> None:
    E = np.zeros_like(S)
    E[0, -1] = e * 1e-11 * np.max(np.abs(S))
    out = check_symmetric(S + E, "S")
    np.testing.assert_array_equal(out, out.T)
    np.testing.assert_allclose(out, S + 0.5 * (E + E.T), rtol=0, atol=1e-15 * np.max(np.abs(S)))


@given(spd_matrices(2))
def test_check_symmetric_rejects_asymmetry(S: np.ndarray) -> None:
    A = S.copy()
    A[0, 1] += 1e-6 * np.max(np.abs(S))
    with pytest.raises(NotSymmetricError, match=r"^S: expected a symmetric matrix, got max\|A - A\^T\| = "):
        check_symmetric(A, "S")


# ---------------------------------------------------- check_positive_definite
@given(sizes.flatmap(spd_matrices))
def test_check_positive_definite_accepts_spd(S: np.ndarray) -> None:
    np.testing.assert_array_equal(check_positive_definite(S, "S"), S)


@given(sizes.flatmap(lambda k: st.tuples(spd_matrices(k), st.integers(0, k - 1), st.floats(0.0, 2.0))))
def test_check_positive_definite_rejects_a_non_positive_eigenvalue(case: tuple) -> None:
    S, j, shift = case
    w, V = np.linalg.eigh(S)
    w[j] = -shift * w[-1]  # zero (semidefinite) or negative
    A = V @ np.diag(w) @ V.T
    A = 0.5 * (A + A.T)
    with pytest.raises(
        NotPositiveDefiniteError, match=r"^K: expected a positive definite matrix, got smallest eigenvalue "
    ):
        check_positive_definite(A, "K")


def test_check_positive_definite_reports_the_smallest_eigenvalue() -> None:
    with pytest.raises(
        NotPositiveDefiniteError, match=message("K", "a positive definite matrix", "smallest eigenvalue -1")
    ):
        check_positive_definite(np.diag([2.0, -1.0]), "K")


def test_check_positive_definite_checks_symmetry_first() -> None:
    with pytest.raises(NotSymmetricError, match=r"^K: expected a symmetric matrix"):
        check_positive_definite(np.array([[2.0, 1.0], [0.0, 2.0]]), "K")


# ----------------------------------------------------------- check_invertible
@given(sizes.flatmap(invertible_matrices))
def test_check_invertible_accepts_invertible(T: np.ndarray) -> None:
    assert check_invertible(T, "T") is T


@pytest.mark.parametrize(
    "A",
    [np.zeros((2, 2)), np.array([[1.0, 2.0], [2.0, 4.0]]), np.diag([1.0, 1e-13]), np.ones((3, 3))],
)
def test_check_invertible_rejects_singular(A: np.ndarray) -> None:
    expected = re.escape(f"T_i: expected an invertible matrix (condition number <= {MAX_CONDITION:.0e}), got ")
    with pytest.raises(SingularMatrixError, match="^" + expected + "condition number "):
        check_invertible(A, "T_i")


def test_check_invertible_limit_is_an_argument() -> None:
    A = np.diag([1.0, 1e-3])
    assert check_invertible(A, "T", max_condition=1e4) is A
    with pytest.raises(SingularMatrixError, match=re.escape("(condition number <= 1e+02), got condition number 1e+03")):
        check_invertible(A, "T", max_condition=1e2)


# ------------------------------------------------------------- check_positive
def test_check_positive() -> None:
    assert check_positive(np.array([1.0, 2.0]), "x") is not None
    check_positive(np.array([0.0, 2.0]), "x", allow_zero=True)
    with pytest.raises(ValidationError, match=message("x", "positive values", "0 at index 0")):
        check_positive(np.array([0.0, 2.0]), "x")
    with pytest.raises(ValidationError, match=message("x", "non-negative values", "-1.5 at index 1")):
        check_positive(np.array([0.0, -1.5]), "x", allow_zero=True)


@pytest.mark.parametrize(
    ("x", "got"),
    [
        (["2976", 1.0], r"list \(text\)"),
        ([True, 1.0], r"list \(booleans\)"),
        ([[1.0, None]], r"list \(NoneType None among the entries\)"),
    ],
)
def test_as_array_refuses_text_booleans_and_gaps(x: object, got: str) -> None:
    with pytest.raises(ShapeError, match=r"stiffness: expected an array of real numbers, got " + got):
        as_array(x, "stiffness")
