"""The closed loop written in the paper's form (eq. 36-38 of [LeTien2007]), for any gains.

The stability analysis of Sec. IV assumes that torque feedback has made the motor
side ``lambda_J K thdd + K Delta + D dDelta = w`` (eq. 36) and that eq. 38 acts on it
with the plant's own ``K``. A controller whose model ``(K_c, D_c, J_c)`` differs from
the plant (the SISO baseline uses the diagonals) still gives a closed loop of the
same shape, derived here from eq. 17, 22 and 33 with ``A = J_c (lambda_J K_c)^-1``::

    B thdd = K_P (theta_d - theta) - K_D dtheta - (K + K_T') Delta - (K_S' + D) dDelta + ...

    B    = A^-1 J                                 (shaped motor inertia; lambda_J K when matched)
    K_T' = K_T K_c^-1 K                           (effective torque gain)
    K_S' = K_S K_c^-1 K + A^-1 D - (A^-1 - I) D_c K_c^-1 K - D

and the gravity feed-forward ``(K_c + K_T) K_c^-1 g(q_d)`` equals ``(K + K_T') K^-1 g(q_d)``
exactly. With the plant's model all three reduce to the paper's ``lambda_J K``,
``K_T``, ``K_S``. The Lyapunov function and every condition are then evaluated on
``(B, K_P, K_D, K_T', K_S')`` with the robot's actual ``K`` and ``D``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import FloatArray
from ..design.gains import Gains
from ..model.robot import FlexibleJointRobot

__all__ = ["EffectiveLoop", "effective_loop", "inverse_or_nan"]


def inverse_or_nan(A: FloatArray) -> FloatArray:
    """``A^-1``, or a matrix of NaN when ``A`` is singular or not finite: a condition that needs it then fails
    (:func:`~flexjoint.stability.conditions.pd_margin` gives -1) instead of the analysis stopping."""
    if not np.all(np.isfinite(A)):
        return np.full(A.shape, np.nan)
    try:
        return np.asarray(np.linalg.inv(A))
    except np.linalg.LinAlgError:  # exactly singular: K + K_T = 0 in some direction
        return np.full(A.shape, np.nan)


@dataclass(frozen=True)
class EffectiveLoop:
    """The closed loop in the form of eq. 36-38, link coordinates, all ``(n, n)``.

    Attributes
    ----------
    K, D : plant stiffness [N m/rad] and damping [N m s/rad].
    B : shaped motor inertia [kg m^2] (``lambda_J K`` when the controller model matches).
    K_P, K_D, K_T, K_S : effective gains [N m/rad], [N m s/rad], [N m/rad], [N m s/rad].
    W : ``K (K + K_T)^-1`` [-]; NaN when ``K + K_T`` is singular.
    K_c : the controller's stiffness model, used in ``theta_d`` (eq. 39).
    """

    K: FloatArray
    D: FloatArray
    B: FloatArray
    K_P: FloatArray
    K_D: FloatArray
    K_T: FloatArray
    K_S: FloatArray
    W: FloatArray
    K_c: FloatArray


def effective_loop(robot: FlexibleJointRobot, gains: Gains, *, K: FloatArray | None = None,
                   D: FloatArray | None = None, J: FloatArray | None = None) -> EffectiveLoop:  # fmt: skip
    """Rewrite plant plus controller in the paper's form (see module doc).

    Parameters
    ----------
    robot, gains
        Plant and controller.
    K, D, J
        The plant's stiffness [N m/rad], damping [N m s/rad] and motor inertia [kg m^2] (link coordinates,
        ``(n, n)``) where they differ from ``robot``'s (which of a perturbed plant's errors matters: a robustness
        study puts one back at a time); default ``robot``'s.
    """
    K = robot.K if K is None else K
    D = robot.D if D is None else D
    J = robot.J if J is None else J
    K_c, D_c, J_c = gains.controller_model(K, D, J)
    Kc_inv = np.linalg.inv(K_c)
    A_inv = np.linalg.inv(J_c @ np.linalg.inv(gains.lambda_J * K_c))  # = lambda_J K_c J_c^-1
    B = A_inv @ J
    K_T = gains.K_T @ Kc_inv @ K
    K_S = gains.K_S @ Kc_inv @ K + A_inv @ D - (A_inv - np.eye(robot.n)) @ D_c @ Kc_inv @ K - D
    W = K @ inverse_or_nan(K + K_T)  # NaN where K + K_T is singular (eq. 43 fails there)
    return EffectiveLoop(K, D, B, gains.K_P, gains.K_D, K_T, K_S, W, K_c)
