"""A rigid body written as a user would: a planar two-link arm subclassing :class:`flexjoint.model.RigidBody`.

Only the five abstract members are given (``n``, ``M``, ``C dq``, ``g``, ``U_g``) and, if
asked, joint limits; everything else comes from the interface's defaults. The tests use
it to show that a third implementation works everywhere without touching flexjoint.

In a vertical plane, ``q = 0`` hanging, link 2's centre of mass off its axis by ``phi``::

    M(q) = [[a + 2 b cos q2, c + b cos q2], [c + b cos q2, c]]          [kg m^2]
    C(q, dq) dq = b sin q2 [-(2 dq1 dq2 + dq2^2), dq1^2]                  (Christoffel)
    U_g = g1 (1 - cos q1) + g2 (1 - cos(q1 + q2 + phi))                   [J]
"""

from __future__ import annotations

import numpy as np

from flexjoint.model import RigidBody


class TwoLinkArm(RigidBody):
    """The arm of the module doc; ``limits`` [rad] is ``(lower, upper)``, each shape ``(2,)``, or ``None``."""

    n = 2

    def __init__(
        self,
        a: float = 0.9,
        b: float = 0.12,
        c: float = 0.15,
        g1: float = 15.0,
        g2: float = 4.0,
        phi: float = 0.0,
        limits: tuple[object, object] | None = None,
    ) -> None:
        self.a, self.b, self.c, self.g1, self.g2, self.phi = a, b, c, g1, g2, phi
        self.limits = None if limits is None else (np.asarray(limits[0], float), np.asarray(limits[1], float))

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        c2 = np.cos(q[1])
        return np.array([[self.a + 2 * self.b * c2, self.c + self.b * c2], [self.c + self.b * c2, self.c]])

    def nonlinear_effects(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        h = self.b * np.sin(q[1])
        return np.array([-h * (2 * dq[0] * dq[1] + dq[1] ** 2), h * dq[0] ** 2])

    def gravity(self, q: np.ndarray) -> np.ndarray:
        s12 = self.g2 * np.sin(q[0] + q[1] + self.phi)
        return np.array([self.g1 * np.sin(q[0]) + s12, s12])

    def potential_energy(self, q: np.ndarray) -> float:
        return float(self.g1 * (1 - np.cos(q[0])) + self.g2 * (1 - np.cos(q[0] + q[1] + self.phi)))

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        return super().joint_limits() if self.limits is None else (self.limits[0].copy(), self.limits[1].copy())


class TwoLinkArmWithJacobian(TwoLinkArm):
    """The same arm with its gravity Jacobian in closed form (instead of the default central differences)."""

    def gravity_jacobian(self, q: np.ndarray) -> np.ndarray:
        c12 = self.g2 * np.cos(q[0] + q[1] + self.phi)
        return np.array([[self.g1 * np.cos(q[0]) + c12, c12], [c12, c12]])
