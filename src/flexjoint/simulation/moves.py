"""The built-in scenarios' default moves: how far (the joint limits) and how fast (the velocity limits).

A rest-to-rest move by ``A`` [rad] in ``T`` [s] peaks half-way at ``15/8 A / T`` as a quintic
(:data:`QUINTIC_PEAK`) and at ``315/128 A / T_s`` as the degree-9 move of :mod:`.reference`
(:data:`SMOOTH_PEAK`), ``T_s`` its own length (:func:`smooth_move_time`). The *default* moves of
:func:`~.scenario.trajectory` and :func:`~.scenario.point_to_point` keep the peak speed of either form
within :data:`VELOCITY_SHARE` of each joint's velocity limit
(:meth:`~flexjoint.model.rigid.RigidBody.velocity_limits`, a URDF's ``<limit velocity>``), so that the
same waypoints serve with and without feed-forward: where the share would be passed, the default
amplitude is made smaller. An amplitude or waypoints given explicitly are taken as given (the caller
chose them; a move faster than the URDF's limit is the caller's experiment, not refused). ``step``
(a jump of ``q_d``, a regulator test of 0.02 rad by default) and ``disturbance`` (``q_d`` held) ask no
speed of the reference and are not bounded.
"""

from __future__ import annotations

import numpy as np

from .._checks import FloatArray, as_array, as_vector
from ..model.robot import FlexibleJointRobot

__all__ = [
    "QUINTIC_PEAK",
    "SMOOTH_PEAK",
    "SMOOTH_STRETCH",
    "TRAJECTORY_AMPLITUDE",
    "VELOCITY_SHARE",
    "default_trajectory_amplitude",
    "default_waypoints",
    "peak_speed_factor",
    "per_joint",
    "smooth_move_time",
    "within_velocity_limits",
]

#: The share of a joint's velocity limit [-] that the default moves' peak speed keeps within: half, so that
#: the robot following them (overshoot, the elastic joints' oscillation) stays below the limit too
VELOCITY_SHARE = 0.5

#: The peak speed of the quintic rest-to-rest move ``10 s^3 - 15 s^4 + 6 s^5`` per amplitude and time [-]:
#: ``15/8`` (at ``s = 1/2``), so ``max |dq_d/dt| = 15/8 A / T``
QUINTIC_PEAK = 15.0 / 8.0

#: The same of the degree-9 move of :mod:`.reference` [-]: ``315/128`` (``630 s^4 (1 - s)^4`` at ``s = 1/2``)
SMOOTH_PEAK = 315.0 / 128.0

#: Length of a smooth (degree-9) move relative to the quintic one with the same peak acceleration:
#: ``sqrt(9.372 / 5.774)``, the ratio of the two polynomials' largest second derivatives.
SMOOTH_STRETCH = float(np.sqrt(9.371976 / 5.773503))

#: The default amplitude of ``trajectory`` [rad], where the velocity limits allow it
TRAJECTORY_AMPLITUDE = 0.1


def per_joint(robot: FlexibleJointRobot, value: object, name: str) -> FloatArray:
    """``value`` (an amplitude [rad], a torque [N m]) as one per joint, shape ``(n,)``: a number for all
    joints, or ``n`` of them, finite; an error names ``name``."""
    a = as_array(value, name)
    return np.full(robot.n, float(a)) if a.ndim == 0 else as_vector(a, name, robot.n)


def smooth_move_time(move_time: float, dwell: float) -> float:
    """The length [s] of ``point_to_point``'s smooth move for a quintic one of ``move_time`` [s]: stretched by
    :data:`SMOOTH_STRETCH` (the same peak acceleration), at most into the whole ``dwell`` [s] before it."""
    return min(move_time * SMOOTH_STRETCH, move_time + dwell)


def peak_speed_factor(move_time: float, smooth_time: float | None = None) -> float:
    """The peak speed per amplitude [1/s] of a move of ``move_time`` [s] as a quintic or, in ``smooth_time``
    [s] (default ``move_time``), as the degree-9 move: the larger of ``15/8 / T`` and ``315/128 / T_s``."""
    return max(QUINTIC_PEAK / move_time, SMOOTH_PEAK / (move_time if smooth_time is None else smooth_time))


def within_velocity_limits(robot: FlexibleJointRobot, amplitude: FloatArray, speed_factor: float) -> FloatArray:
    """``amplitude`` [rad], shape ``(n,)``, made smaller where a move of it peaking at ``speed_factor |A|``
    [rad/s] would pass :data:`VELOCITY_SHARE` of the joint's velocity limit; its sign kept."""
    a = np.asarray(amplitude, dtype=float)
    cap = VELOCITY_SHARE * np.asarray(robot.rigid_body.velocity_limits(), dtype=float) / speed_factor
    return np.asarray(np.sign(a) * np.minimum(np.abs(a), cap))


def default_trajectory_amplitude(robot: FlexibleJointRobot, move_time: float) -> FloatArray:
    """``trajectory``'s default amplitude [rad], shape ``(n,)``: :data:`TRAJECTORY_AMPLITUDE`, smaller where
    a move of it in ``move_time`` [s], quintic or smooth, would pass the velocity share (module doc)."""
    return within_velocity_limits(robot, np.full(robot.n, TRAJECTORY_AMPLITUDE), peak_speed_factor(move_time))


def default_waypoints(
    robot: FlexibleJointRobot, q0: FloatArray, amplitude: object | None, move_time: float, dwell: float
) -> FloatArray:
    """``[q0, q0 + a s, q0 - a s, q0]`` [rad], shape ``(4, n)``, with alternating signs ``s = (+1, -1, +1, ...)``.

    ``a`` is ``amplitude`` [rad] as given, or by default 0.3 times each joint's half range where the
    rigid body limits the joint (0.1 rad where it does not), at most 90 % of the way from ``q0`` to its
    nearer limit, and small enough that the longest move (``2 a``, out to the mirror pose) in
    ``move_time`` [s], quintic or smooth (stretched into ``dwell`` [s]), peaks within
    :data:`VELOCITY_SHARE` of the joint's velocity limit.
    """
    if amplitude is None:
        lo, hi = robot.rigid_body.joint_limits()
        limited = np.isfinite(lo) & np.isfinite(hi)
        a = np.where(limited, 0.3 * 0.5 * (np.where(limited, hi, 0.0) - np.where(limited, lo, 0.0)), 0.1)
        # from a start near a limit, no further than 90 % of the way to it (either sign is used)
        room = np.minimum(np.where(np.isfinite(hi), hi - q0, np.inf), np.where(np.isfinite(lo), q0 - lo, np.inf))
        a = np.minimum(a, 0.9 * room)
        a = within_velocity_limits(robot, a, 2.0 * peak_speed_factor(move_time, smooth_move_time(move_time, dwell)))
    else:
        a = per_joint(robot, amplitude, "amplitude")
    signs = np.where(np.arange(robot.n) % 2 == 0, 1.0, -1.0)
    return np.array([q0, q0 + a * signs, q0 - a * signs, q0])
