"""The Lyapunov function of eq. 41 and its derivative along the closed loop (eq. 55-58).

With ``Delta = theta - q``, ``theta~ = theta_d - theta``, ``q~ = q_d - q``,
``theta_d = q_d + K^-1 g(q_d)`` (eq. 39), ``W = K (K + K_T)^-1`` and the shaped motor
inertia ``B`` (``lambda_J K`` when the controller model matches, see
:mod:`~flexjoint.stability.effective`)::

    V = 1/2 dtheta^T W B dtheta + 1/2 dq^T M(q) dq + 1/2 (theta~ - q~)^T K (theta~ - q~)
        + 1/2 theta~^T W K_P theta~ + U_g(q) - U_g(q_d) + q~^T g(q_d)               (eq. 41)

Along the closed loop (eq. 36-38), using E.2 and eq. 39, re-derived here (eq. 55 as
printed misses the derivative on ``M``)::

    dV/dt = -dtheta^T W (K_D + K_S + D) dtheta + dtheta^T (W (K_S + D) + D) dq - dq^T D dq   (eq. 58)

provided ``W B`` and ``W K_P`` are symmetric (eq. 48): otherwise ``V`` is not a valid
energy and the formula does not hold. When the controller's ``theta_d`` differs from
eq. 39 with the plant's ``K`` (a SISO controller under gravity), the extra term
``dtheta^T W K_P (theta_d,c - theta_d)`` is added, so that the rate stays exact.
State vectors are ``x = [theta, dtheta, q, dq]``, link coordinates, shape ``(4n,)``.
"""

from __future__ import annotations

import numpy as np

from .._checks import FloatArray, as_vector
from ..design.gains import Gains
from ..model.robot import FlexibleJointRobot
from .effective import effective_loop

__all__ = ["LyapunovFunction"]


class LyapunovFunction:
    """``V`` (eq. 41) and ``dV/dt`` (eq. 58) of a robot under given gains, for a desired ``q_d``.

    Parameters
    ----------
    robot, gains
        Plant and controller.
    q_d
        Desired link position [rad], shape ``(n,)``; default the robot's operating point (``home``, else
        zeros).
    """

    def __init__(self, robot: FlexibleJointRobot, gains: Gains, q_d: object | None = None) -> None:
        n = robot.n
        self.robot = robot
        self.n = n
        self.q_d = robot.operating_point if q_d is None else as_vector(q_d, "q_d", n)
        e = effective_loop(robot, gains)
        self.loop = e
        g_d = robot.rigid_body.gravity(self.q_d)
        self.g_d = g_d
        self.theta_d = self.q_d + np.linalg.solve(e.K, g_d)  # eq. 39 with the plant's K
        theta_d_c = self.q_d + np.linalg.solve(e.K_c, g_d)  # what the controller uses
        self._offset = e.W @ e.K_P @ (theta_d_c - self.theta_d)
        WB = e.W @ e.B
        WP = e.W @ e.K_P
        self.kinetic_motor = 0.5 * (WB + WB.T)
        self.controller_potential = 0.5 * (WP + WP.T)
        X = e.W @ (e.K_D + e.K_S + e.D)
        self._X = X
        self._Y = e.W @ (e.K_S + e.D) + e.D
        self.U_d = robot.rigid_body.potential_energy(self.q_d)

    def _split(self, x: object) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        n = self.n
        xv = as_vector(x, "x", 4 * n)
        return xv[:n], xv[n : 2 * n], xv[2 * n : 3 * n], xv[3 * n :]

    def value(self, x: object) -> float:
        """``V(x)`` [J] (eq. 41); zero at the equilibrium ``[theta_d, 0, q_d, 0]``.

        Parameters
        ----------
        x
            State ``[theta, dtheta, q, dq]`` [rad, rad/s, rad, rad/s], link coordinates, shape ``(4n,)``.
        """
        theta, dtheta, q, dq = self._split(x)
        e = self.loop
        th_t = self.theta_d - theta
        q_t = self.q_d - q
        s = th_t - q_t
        M = self.robot.rigid_body.mass_matrix(q)
        return float(
            0.5 * dtheta @ self.kinetic_motor @ dtheta
            + 0.5 * dq @ M @ dq
            + 0.5 * s @ e.K @ s
            + 0.5 * th_t @ self.controller_potential @ th_t
            + self.robot.rigid_body.potential_energy(q)
            - self.U_d
            + q_t @ self.g_d
        )

    def rate(self, x: object) -> float:
        """``dV/dt`` [W] along the closed loop, eq. 58 (see module doc).

        Parameters
        ----------
        x
            State ``[theta, dtheta, q, dq]`` [rad, rad/s, rad, rad/s], link coordinates, shape ``(4n,)``.
        """
        _, dtheta, _, dq = self._split(x)
        D = self.loop.D
        return float(-dtheta @ self._X @ dtheta + dtheta @ self._Y @ dq - dq @ D @ dq + dtheta @ self._offset)

    def equilibrium(self) -> FloatArray:
        """``[theta_d, 0, q_d, 0]``, shape ``(4n,)``."""
        z = np.zeros(self.n)
        return np.concatenate([self.theta_d, z, self.q_d, z])
