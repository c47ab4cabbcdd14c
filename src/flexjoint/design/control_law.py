"""The control law as one matrix: eq. 33, torque feedback eq. 22 and eq. 19 folded together.

Every term of the law is linear in the measurements ``y = [theta_m, dtheta_m, tau, dtau]``
(motor positions and velocities in motor coordinates, joint torques and their rates in
link coordinates), so that::

    u_m = G y + u_0(q_d)

with, for the gains' controller model ``(K, D, J)`` and ``A = J (lambda_J K)^-1``::

    G = T^T [ -A K_P T,  -A K_D T,  -A K_T K^-1 + (I - A),  -A K_S K^-1 + (I - A) D K^-1 ]

The runtime controller (:class:`~flexjoint.runtime.StateFeedbackController`) runs it;
the analysis of the sampled loop (:mod:`flexjoint.design.command_noise`) needs the
same matrix, so it lives here, below both.
"""

from __future__ import annotations

import numpy as np

from .._checks import FloatArray
from ..errors import ValidationError
from ..model.robot import FlexibleJointRobot
from .gains import Gains

__all__ = ["motor_command_matrix", "torque_shaping_gain"]


def torque_shaping_gain(robot: FlexibleJointRobot, gains: Gains) -> FloatArray:
    """``A = J (lambda_J K)^-1`` of eq. 22 with the gains' controller model, shape ``(n, n)``."""
    K_c, _, J_c = gains.controller_model(robot.K, robot.D, robot.J)
    return np.asarray(J_c @ np.linalg.inv(gains.lambda_J * K_c))


def motor_command_matrix(robot: FlexibleJointRobot, gains: Gains) -> FloatArray:
    """``G`` of the module doc [N m per unit of y], shape ``(n, 4n)``.

    Raises
    ------
    ValidationError
        If the gains are not for the robot's number of joints.
    """
    n = robot.n
    if gains.n != n:
        raise ValidationError("gains", f"gains for {n} joints", f"gains for {gains.n} joints")
    K_c, D_c, _ = gains.controller_model(robot.K, robot.D, robot.J)
    T = robot.T
    Kc_inv = np.linalg.inv(K_c)
    A = torque_shaping_gain(robot, gains)
    eye = np.eye(n)
    G = np.empty((n, 4 * n))
    G[:, 0:n] = -T.T @ A @ gains.K_P @ T
    G[:, n : 2 * n] = -T.T @ A @ gains.K_D @ T
    G[:, 2 * n : 3 * n] = T.T @ (-A @ gains.K_T @ Kc_inv + (eye - A))
    G[:, 3 * n :] = T.T @ (-A @ gains.K_S @ Kc_inv + (eye - A) @ D_c @ Kc_inv)
    return G
