"""Transmission coupling between motor and link coordinates (eq. 1-3, 7, 18-20 in [LeTien2007]).

A transmission maps the motor positions ``theta_m`` (motor coordinates) to the
same positions written in link coordinates, ``theta = T theta_m`` (eq. 1), and
by the principle of virtual work the joint torques back, ``tau_m = T^T tau``
(eq. 2). Power is therefore the same in both coordinates:
``tau_m . dtheta_m == tau . dtheta``.

``T`` is block diagonal over the joint groups (eq. 7): the identity for a single
joint, the differential gear block of eq. 3 for a coupled pair, or any invertible
square block for other transmissions (tendon couplings, belts).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._checks import FloatArray, as_matrix, as_vector, check_invertible
from ..errors import ValidationError

__all__ = ["DIFFERENTIAL_GEAR", "Transmission", "differential_gear"]

#: The differential gear block ``T_i`` of eq. 3: ``theta = T_i theta_m`` for a coupled pair.
DIFFERENTIAL_GEAR: FloatArray = np.array([[0.5, 0.5], [-0.5, 0.5]])


def differential_gear() -> FloatArray:
    """Return a copy of the differential gear block ``T_i`` of eq. 3, shape ``(2, 2)``."""
    return DIFFERENTIAL_GEAR.copy()


class Transmission:
    """The coupling matrix ``T`` of a robot, block diagonal over its joint groups.

    Parameters
    ----------
    blocks
        One invertible square block ``T_i`` per group.
    indices
        For each group, the joint indices (link order) it covers; together a
        partition of ``0..n-1``. Motor ``k`` belongs to the same group as joint
        ``k``: a group's motors carry the group's joint indices.

    Attributes
    ----------
    T : numpy.ndarray, shape (n, n)
        ``theta = T theta_m`` [rad] (eq. 1, 7).
    T_inv : numpy.ndarray, shape (n, n)
        Its inverse, block diagonal as well.
    """

    def __init__(self, blocks: Sequence[FloatArray], indices: Sequence[Sequence[int]]) -> None:
        if len(blocks) != len(indices):
            raise ValidationError("blocks", f"one block per group ({len(indices)})", f"{len(blocks)} blocks")
        n = sum(len(ix) for ix in indices)
        if sorted(i for ix in indices for i in ix) != list(range(n)):
            raise ValidationError("indices", f"a partition of 0..{n - 1}", str([list(ix) for ix in indices]))
        self.n = n
        self.T = np.zeros((n, n))
        self.T_inv = np.zeros((n, n))
        for b, (Ti, ix) in enumerate(zip(blocks, indices, strict=True)):
            Ti = as_matrix(Ti, f"coupling block {b}", len(ix))
            check_invertible(Ti, f"coupling block {b}")
            sel = np.ix_(list(ix), list(ix))
            self.T[sel] = Ti
            self.T_inv[sel] = np.linalg.inv(Ti)

    # positions and velocities: theta = T theta_m (eq. 1, 18)
    def to_link(self, theta_m: FloatArray) -> FloatArray:
        """Motor-side position or velocity [rad, rad/s] from motor to link coordinates, ``T theta_m``.

        Parameters
        ----------
        theta_m
            Motor positions [rad] or velocities [rad/s] in motor coordinates, shape ``(n,)``.
        """
        return self.T @ as_vector(theta_m, "theta_m", self.n)

    def to_motor(self, theta: FloatArray) -> FloatArray:
        """Position or velocity [rad, rad/s] from link to motor coordinates, ``T^-1 theta``.

        Parameters
        ----------
        theta
            Motor positions [rad] or velocities [rad/s] in link coordinates, shape ``(n,)``.
        """
        return self.T_inv @ as_vector(theta, "theta", self.n)

    # torques: tau_m = T^T tau (eq. 2)
    def torque_to_motor(self, tau: FloatArray) -> FloatArray:
        """Torque [N m] from link to motor coordinates, ``tau_m = T^T tau`` (eq. 2).

        Parameters
        ----------
        tau
            Joint torques [N m] in link coordinates, shape ``(n,)``.
        """
        return self.T.T @ as_vector(tau, "tau", self.n)

    def torque_to_link(self, tau_m: FloatArray) -> FloatArray:
        """Torque [N m] from motor to link coordinates, ``tau = T^-T tau_m`` (eq. 19).

        Parameters
        ----------
        tau_m
            Torques [N m] in motor coordinates, shape ``(n,)``.
        """
        return self.T_inv.T @ as_vector(tau_m, "tau_m", self.n)

    # inertias and other quadratic forms: congruence (eq. 20)
    def inertia_to_link(self, J_m: FloatArray) -> FloatArray:
        """Inertia [kg m^2] from motor to link coordinates, ``J = T^-T J_m T^-1`` (eq. 20).

        A congruence: it keeps symmetry and positive definiteness.

        Parameters
        ----------
        J_m
            Inertia matrix [kg m^2] in motor coordinates, shape ``(n, n)``.
        """
        J_m = as_matrix(J_m, "J_m", self.n)
        return self.T_inv.T @ J_m @ self.T_inv

    def inertia_to_motor(self, J: FloatArray) -> FloatArray:
        """Inertia [kg m^2] from link to motor coordinates, ``J_m = T^T J T``.

        Parameters
        ----------
        J
            Inertia matrix [kg m^2] in link coordinates, shape ``(n, n)``.
        """
        J = as_matrix(J, "J", self.n)
        return self.T.T @ J @ self.T

    def stiffness_to_link(self, K_m: FloatArray) -> FloatArray:
        """A stiffness or damping matrix from motor to link coordinates, ``T^-T K_m T^-1``.

        Same congruence as :meth:`inertia_to_link`: a spring between motor-side
        coordinates ``x_m`` has energy ``x_m^T K_m x_m / 2`` and ``x_m = T^-1 x``.

        Parameters
        ----------
        K_m
            Stiffness [N m/rad] or damping [N m s/rad] matrix in motor coordinates, shape ``(n, n)``.
        """
        return self.inertia_to_link(K_m)
