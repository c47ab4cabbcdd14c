"""Rigid-body dynamics of the link side, eq. 5 and properties E.1-E.3 of [LeTien2007].

The link side obeys ``M(q) qdd + C(q, dq) dq + g(q) = tau + D K^-1 dtau`` (eq. 5).
Everything that provides the four functions of :class:`RigidBody` plugs into the
rest of flexjoint: the constant-inertia test-bed here, a URDF robot later.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from .._checks import FloatArray, as_matrix, as_vector, check_positive_definite

__all__ = ["ConstantInertia", "RigidBody"]


@runtime_checkable
class RigidBody(Protocol):
    """What the link-side dynamics must provide (link coordinates, SI units)."""

    @property
    def n(self) -> int:
        """Number of joints."""
        ...

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """``M(q)`` [kg m^2], shape ``(n, n)``, symmetric positive definite (E.1)."""
        ...

    def nonlinear_effects(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """``C(q, dq) dq`` [N m], shape ``(n,)``: Coriolis and centrifugal torques, no gravity."""
        ...

    def gravity(self, q: FloatArray) -> FloatArray:
        """``g(q) = dU_g/dq`` [N m], shape ``(n,)`` (E.3)."""
        ...

    def gravity_jacobian(self, q: FloatArray) -> FloatArray:
        """``dg/dq`` [N m/rad], shape ``(n, n)``, symmetric (the Hessian of ``U_g``)."""
        ...

    def potential_energy(self, q: FloatArray) -> float:
        """``U_g(q)`` [J], with ``g = dU_g/dq``."""
        ...


class ConstantInertia:
    """Constant mass matrix and pendulum-like gravity: the linear test-bed of the paper.

    ``M(q) = M``, ``C(q, dq) dq = 0`` and ``g_i(q) = a_i sin(q_i)``, so that
    ``U_g(q) = sum_i a_i (1 - cos q_i)`` and ``q = 0`` is the hanging rest position.

    Parameters
    ----------
    mass_matrix
        ``M`` [kg m^2], shape ``(n, n)``, symmetric positive definite.
    gravity_amplitude
        ``a`` [N m], shape ``(n,)``: the largest gravity torque of each joint.
    """

    def __init__(self, mass_matrix: object, gravity_amplitude: object | None = None) -> None:
        M = check_positive_definite(as_matrix(mass_matrix, "mass_matrix"), "mass_matrix")
        n = M.shape[0]
        a = np.zeros(n) if gravity_amplitude is None else as_vector(gravity_amplitude, "gravity_amplitude", n)
        self.M: FloatArray = M
        self.a: FloatArray = a
        self._zeros = np.zeros(n)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.M.shape[0])

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """The constant ``M`` [kg m^2], shape ``(n, n)``."""
        return self.M

    def nonlinear_effects(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """Zero: a constant mass matrix has no Coriolis or centrifugal terms."""
        return self._zeros

    def gravity(self, q: FloatArray) -> FloatArray:
        """``g_i(q) = a_i sin(q_i)`` [N m], shape ``(n,)``."""
        return self.a * np.sin(q)

    def gravity_jacobian(self, q: FloatArray) -> FloatArray:
        """``diag(a_i cos q_i)`` [N m/rad], shape ``(n, n)``."""
        return np.diag(self.a * np.cos(q))

    def potential_energy(self, q: FloatArray) -> float:
        """``U_g(q) = sum_i a_i (1 - cos q_i)`` [J]."""
        return float(np.sum(self.a * (1.0 - np.cos(q))))

    def lipschitz_constant(self) -> float:
        """Exact ``alpha`` of eq. 12: ``max_i |a_i|`` [N m/rad]."""
        return float(np.max(np.abs(self.a))) if self.a.size else 0.0

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ConstantInertia):
            return NotImplemented
        return bool(np.array_equal(self.M, other.M) and np.array_equal(self.a, other.a))

    __hash__ = None  # type: ignore[assignment]
