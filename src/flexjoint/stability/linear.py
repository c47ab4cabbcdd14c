"""The closed loop linearised at the desired rest position (link coordinates).

State ``x = [theta, dtheta, q, dq]``, shape ``(4n,)``, as deviations from the
equilibrium. The plant is eq. 17 and 31-32 with ``M = M(q_d)``, the Coriolis terms
vanishing at rest and gravity linearised, ``g(q) ~ g(q_d) + G (q - q_d)`` with
``G = dg/dq(q_d)``. The controller is the full law as it runs: torque feedback (eq. 22)
and eq. 33, both with the gains' own controller model ``(K_c, D_c, J_c)``, so that
the SISO baseline is analysed with the diagonal model it really uses.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .._checks import FloatArray, as_vector
from ..design.gains import Gains
from ..model.robot import FlexibleJointRobot

__all__ = ["closed_loop_eigenvalues", "closed_loop_matrix"]


def closed_loop_matrix(
    robot: FlexibleJointRobot, gains: Gains, q_d: object | None = None, *, gravity: bool = True
) -> FloatArray:
    """System matrix ``A_cl`` of the linearised closed loop, shape ``(4n, 4n)``.

    Parameters
    ----------
    robot, gains
        Plant and controller.
    q_d
        Desired link position [rad], default zeros.
    gravity
        Include the gravity stiffness ``G = dg/dq(q_d)``; ``False`` gives the design model.
    """
    n = robot.n
    qd = np.zeros(n) if q_d is None else as_vector(q_d, "q_d", n)
    K, D, J = robot.K, robot.D, robot.J
    M = robot.mass_matrix(qd)
    G = robot.rigid_body.gravity_jacobian(qd) if gravity else np.zeros((n, n))
    K_c, D_c, J_c = gains.controller_model(K, D, J)
    Kc_inv = np.linalg.inv(K_c)
    A = J_c @ np.linalg.inv(gains.lambda_J * K_c)
    eye = np.eye(n)
    # u = U_th theta + U_dth dtheta + U_De Delta + U_dDe dDelta (eq. 22, 33)
    U_th = -A @ gains.K_P
    U_dth = -A @ gains.K_D
    U_De = -(A @ gains.K_T @ Kc_inv @ K) + (eye - A) @ K
    U_dDe = -(A @ gains.K_S @ Kc_inv @ K) + (eye - A) @ D_c @ Kc_inv @ K
    Ji, Mi = np.linalg.inv(J), np.linalg.inv(M)
    # J thdd = u - K Delta - D dDelta;  M qdd = K Delta + D dDelta - G q
    P_De = U_De - K  # on Delta
    P_dDe = U_dDe - D
    Acl = np.zeros((4 * n, 4 * n))
    th, dth, q, dq = (slice(i * n, (i + 1) * n) for i in range(4))
    Acl[th, dth] = eye
    Acl[q, dq] = eye
    Acl[dth, th] = Ji @ (U_th + P_De)
    Acl[dth, dth] = Ji @ (U_dth + P_dDe)
    Acl[dth, q] = -Ji @ P_De
    Acl[dth, dq] = -Ji @ P_dDe
    Acl[dq, th] = Mi @ K
    Acl[dq, dth] = Mi @ D
    Acl[dq, q] = -Mi @ (K + G)
    Acl[dq, dq] = -Mi @ D
    return Acl


def closed_loop_eigenvalues(
    robot: FlexibleJointRobot, gains: Gains, q_d: object | None = None, *, gravity: bool = True
) -> NDArray[np.complex128]:
    """Eigenvalues [rad/s] of :func:`closed_loop_matrix`, sorted, shape ``(4n,)``."""
    ev = np.linalg.eigvals(closed_loop_matrix(robot, gains, q_d, gravity=gravity)).astype(complex)
    return np.sort_complex(ev)
