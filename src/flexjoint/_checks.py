"""One set of input checks, used everywhere in flexjoint.

Each check takes the argument's name so that its message can say which argument
is wrong, what was expected and what came (see :mod:`flexjoint.errors`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import (
    NotPositiveDefiniteError,
    NotSymmetricError,
    ShapeError,
    SingularMatrixError,
    ValidationError,
)

FloatArray = NDArray[np.float64]

#: Relative tolerance of the symmetry check: ``|A - A^T| <= SYM_RTOL * |A|``.
SYM_RTOL = 1e-9
#: Largest accepted condition number of a matrix that must be invertible.
MAX_CONDITION = 1e12


def _shape_str(shape: tuple[int | None, ...]) -> str:
    return "(" + ", ".join("n" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"


def _first_non_number(x: Any) -> tuple[bool, Any]:
    """``(found, value)``: the first entry of nested lists that is not an int or float (bools count as not)."""
    if isinstance(x, (list, tuple)):
        for v in x:
            found, bad = _first_non_number(v)
            if found:
                return True, bad
        return False, None
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
        return True, x
    return False, None


def _has_huge_int(x: Any) -> bool:
    """Whether nested lists hold an integer beyond the float range (numpy keeps those as objects)."""
    if isinstance(x, (list, tuple)):
        return any(_has_huge_int(v) for v in x)
    return isinstance(x, int) and not isinstance(x, bool) and abs(x) > 1.7976931348623157e308


def _describe(x: Any, raw: np.ndarray) -> str:
    """``"<type> (<what is not a number>)"`` for the message of :func:`as_array`."""
    kind = raw.dtype.kind
    if isinstance(x, dict):
        return "dict (a mapping, not a list of numbers)"
    if kind == "b":
        detail = "booleans"
    elif kind in "US":
        detail = "text"
    elif kind == "c":
        detail = "complex values"
    else:
        found, bad = _first_non_number(x)
        if not found and _has_huge_int(x):
            detail = "an integer too large for a float"
        elif not found:
            detail = "ragged rows"
        elif isinstance(bad, bool):
            detail = "booleans"
        elif isinstance(bad, str):
            detail = "text"
        else:
            detail = f"{type(bad).__name__} {bad!r} among the entries"
    return f"{type(x).__name__} ({detail})"


def as_array(x: Any, name: str, shape: tuple[int | None, ...] | None = None) -> FloatArray:
    """Return ``x`` as a finite float64 array, optionally of a given shape.

    Parameters
    ----------
    x
        Anything numpy reads as an array of real numbers.
    name
        The argument's name, for the message.
    shape
        Expected shape; ``None`` entries match any length.

    Returns
    -------
    numpy.ndarray
        A float64 copy (or view) of ``x``.

    Raises
    ------
    ShapeError
        If ``x`` is not numeric or has the wrong shape.
    ValidationError
        If ``x`` contains NaN or infinity.
    """
    if x is None:  # numpy would read it as NaN, and the message would blame a NaN never written
        raise ShapeError(name, "an array of real numbers", "NoneType (no value)")
    if isinstance(x, np.ndarray) and x.dtype.kind in "iuf":
        a = x.astype(float, copy=False)
    else:
        try:
            raw = np.asarray(x)
        except (TypeError, ValueError) as exc:  # ragged nested lists
            raise ShapeError(name, "an array of real numbers", f"{type(x).__name__} ({exc})") from None
        if raw.dtype.kind not in "iuf" or (isinstance(x, (list, tuple)) and _first_non_number(x)[0]):
            # strings ("2976"), booleans (YAML 'true'), None inside a list, ragged rows: not numbers
            raise ShapeError(name, "an array of real numbers", _describe(x, raw))
        a = raw.astype(float)
    if shape is not None:
        ok = a.ndim == len(shape) and all(s is None or s == d for s, d in zip(shape, a.shape, strict=False))
        if not ok:
            raise ShapeError(name, f"shape {_shape_str(shape)}", f"shape {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        where = tuple(int(i) for i in bad)
        raise ValidationError(name, "finite values", f"{a[tuple(bad)]} at index {where}")
    return a


def as_vector(x: Any, name: str, n: int | None = None) -> FloatArray:
    """Return ``x`` as a finite vector of shape ``(n,)``; a scalar counts as ``(1,)``."""
    a = as_array(x, name)
    if a.ndim == 0:
        a = a.reshape(1)
    return as_array(a, name, (n,))


def as_matrix(x: Any, name: str, n: int | None = None) -> FloatArray:
    """Return ``x`` as a finite square matrix of shape ``(n, n)``; a scalar counts as ``(1, 1)``."""
    a = as_array(x, name)
    if a.ndim == 0:
        a = a.reshape(1, 1)
    a = as_array(a, name, (n, n))
    if a.shape[0] != a.shape[1]:
        raise ShapeError(name, "a square matrix", f"shape {a.shape}")
    return a


def check_symmetric(A: FloatArray, name: str, rtol: float = SYM_RTOL) -> FloatArray:
    """Check that ``A`` is symmetric within ``rtol`` and return its symmetric part.

    Raises
    ------
    NotSymmetricError
        If ``max|A - A^T| > rtol * max(max|A|, tiny)``.
    """
    asym = float(np.max(np.abs(A - A.T))) if A.size else 0.0
    scale = max(float(np.max(np.abs(A))) if A.size else 0.0, np.finfo(float).tiny)
    if asym > rtol * scale:
        raise NotSymmetricError(name, "a symmetric matrix", f"max|A - A^T| = {asym:.3g} (relative {asym / scale:.3g})")
    return 0.5 * (A + A.T)


def check_positive_definite(A: FloatArray, name: str) -> FloatArray:
    """Check that ``A`` is symmetric positive definite; return its symmetric part.

    Raises
    ------
    NotSymmetricError
        If ``A`` is not symmetric.
    NotPositiveDefiniteError
        If its smallest eigenvalue is not positive.
    """
    S = check_symmetric(A, name)
    eig = np.linalg.eigvalsh(S)
    if eig[0] <= 0.0 or eig[0] <= 1e-14 * max(abs(eig[-1]), np.finfo(float).tiny):
        raise NotPositiveDefiniteError(name, "a positive definite matrix", f"smallest eigenvalue {eig[0]:.6g}")
    return S


def check_invertible(A: FloatArray, name: str, max_condition: float = MAX_CONDITION) -> FloatArray:
    """Check that the square matrix ``A`` is invertible (condition number below the limit).

    Raises
    ------
    SingularMatrixError
        If ``cond(A) > max_condition`` or ``A`` is singular.
    """
    cond = float(np.linalg.cond(A)) if A.size else 1.0
    if not np.isfinite(cond) or cond > max_condition:
        raise SingularMatrixError(
            name,
            f"an invertible matrix (condition number <= {max_condition:.0e})",
            f"condition number {cond:.3g}",
        )
    return A


def check_positive(x: FloatArray, name: str, *, allow_zero: bool = False) -> FloatArray:
    """Check that every entry of ``x`` is positive (or non-negative with ``allow_zero``)."""
    bad = x < 0.0 if allow_zero else x <= 0.0
    if np.any(bad):
        i = int(np.flatnonzero(bad.ravel())[0])
        word = "non-negative" if allow_zero else "positive"
        raise ValidationError(name, f"{word} values", f"{x.ravel()[i]:.6g} at index {i}")
    return x


#: The most memory the arrays of one run may take [bytes] (a simulation's records and results, an
#: excitation); a longer run is refused before it starts, with the bound in the message.
MAX_RUN_BYTES = 2 * 2**30


def check_samples(
    duration: float, rate_hz: float, bytes_per_sample: float, name: str = "duration", max_bytes: float = MAX_RUN_BYTES
) -> int:
    """The number of samples ``floor(duration * rate_hz) + 1`` of a run, refused when its arrays would take more
    than ``max_bytes`` (default :data:`MAX_RUN_BYTES`; ``bytes_per_sample`` each) or the product is not finite."""
    periods = float(duration) * float(rate_hz)
    limit = float(max_bytes) / max(float(bytes_per_sample), 1.0)
    if not (np.isfinite(periods) and periods <= limit):
        raise ValidationError(
            name, f"a run of at most {limit:.3g} samples at {float(rate_hz):g} Hz ({float(max_bytes) / 2**30:g} GiB of "
            f"arrays, about {limit / float(rate_hz):.3g} s)", f"{float(duration):g} s ({periods:.3g} samples)",
        )  # fmt: skip
    return int(np.floor(periods + 1e-9)) + 1


def check_seed(seed: Any, name: str = "seed") -> int:
    """A seed of numpy's generators: a non-negative integer."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValidationError(name, "a non-negative integer", repr(seed)[:40])
    return int(seed)


def check_range(x: FloatArray, name: str, what: str, unit: str, high: float, low: float | None = None) -> FloatArray:
    """Check that every entry of ``x`` lies within ``[low, high]`` (``|x| <= high`` without ``low``): a physical
    quantity of a robot (``what`` in ``unit``), so that absurd but finite numbers are named, not computed with."""
    a = np.asarray(x, dtype=float)
    bad = (np.abs(a) > high) if low is None else ((a > high) | (a < low))
    if np.any(bad):
        i = int(np.flatnonzero(bad.ravel())[0])
        span = f"up to {high:g} {unit} in size" if low is None else f"from {low:g} to {high:g} {unit}"
        raise ValidationError(name, f"{what} {span}", f"{a.ravel()[i]:.6g} at index {i}")
    return x


def check_smallest_eigenvalue(S: FloatArray, name: str, what: str, unit: str, low: float) -> FloatArray:
    """Check that the symmetric ``S`` is at least ``low`` in every direction (its smallest eigenvalue): a
    physical quantity of a robot (``what`` in ``unit``) that :func:`check_range` cannot bound from below entry
    by entry (a coupled block's off-diagonal entries may be zero or negative)."""
    ev = float(np.linalg.eigvalsh(S)[0]) if S.size else low
    if ev < low:
        raise ValidationError(name, f"{what} of at least {low:g} {unit} in every direction",
                              f"smallest eigenvalue {ev:.6g}")  # fmt: skip
    return S
