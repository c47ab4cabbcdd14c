"""What a rigid body says of its joints beyond their range: the largest torque and the largest speed.

A URDF's ``<limit effort=... velocity=...>`` of each joint (:meth:`RigidBody.effort_limits`,
:meth:`RigidBody.velocity_limits`, ``inf`` where absent or zero) serves twice:

* **effort** is the default of ``motors.torque_limit`` when the model file has none
  (:func:`effort_torque_limit`; a file's ``torque_limit`` always wins). ``torque_limit`` is a
  motor's torque after the gear, in motor coordinates, and the URDF's effort a joint's torque: the
  two are the same only where a motor drives its joint alone. So the effort is taken only when every
  joint has one and every joint group has the identity coupling; otherwise the robot has no torque
  limit, as before the URDF was read, and :func:`torque_limit_origin` says why (a limit on some motors
  only would leave the others unlimited without a word; a coupled pair's motors share both joints'
  efforts through ``T``, which the URDF does not describe).
* **velocity** bounds the built-in scenarios' default moves (:mod:`flexjoint.simulation.moves`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._checks import FloatArray
from .rigid import RigidBody
from .robot import FlexibleJointRobot, JointGroup

__all__ = ["MAX_EFFORT", "effort_torque_limit", "torque_limit_origin"]

#: The largest effort taken as a torque limit [N m], the largest torque limit a model takes: a URDF's
#: larger number is a placeholder for "unlimited" (1e9, 1e30), not a motor's
MAX_EFFORT = 1e6

#: :func:`torque_limit_origin`'s source of a torque limit that is the rigid body's effort
FROM_EFFORT = "urdf effort"


def effort_torque_limit(
    joints: Sequence[str], groups: Sequence[JointGroup], rigid_body: RigidBody
) -> tuple[FloatArray | None, str]:
    """The motors' torque limit [N m] that the rigid body's effort limits give, or ``None``, and why.

    Parameters
    ----------
    joints
        The robot's joints in link order, length ``n`` (for the message).
    groups
        The joint groups (:class:`~flexjoint.model.robot.JointGroup`): the effort is a motor's torque
        only where its group's coupling is the identity.
    rigid_body
        The link side (:class:`~flexjoint.model.rigid.RigidBody`): its :meth:`~RigidBody.effort_limits`.

    Returns
    -------
    limit : numpy.ndarray or None, shape (n,)
        The effort of every joint [N m], when every joint has one (finite, positive, at most
        :data:`MAX_EFFORT`) and every group is uncoupled; else ``None``.
    why : str
        Where the limit comes from, or why there is none (a sentence part: "the URDF gives no effort
        for joint(s) ['b']").
    """
    effort = np.asarray(rigid_body.effort_limits(), dtype=float)
    limited = np.isfinite(effort) & (effort > 0.0) & (effort <= MAX_EFFORT)
    if not np.any(limited):
        return None, "the rigid body gives no effort limits"
    if not np.all(limited):
        missing = [joints[int(i)] for i in np.flatnonzero(~limited)]
        return None, (
            f"the URDF gives no effort for joint(s) {missing} (none, zero or above {MAX_EFFORT:g} N m), and the "
            "limit is taken for all joints or none"
        )
    for g in groups:
        if not np.array_equal(g.coupling, np.eye(g.size)):
            return None, f"joint group {list(g.joints)} is coupled: a motor's torque is not one joint's effort"
    return effort.copy(), "the URDF's <limit effort>"


def torque_limit_origin(robot: FlexibleJointRobot) -> tuple[str | None, str]:
    """Where the robot's torque limit comes from, for the model's summary.

    Parameters
    ----------
    robot
        The robot (:class:`~flexjoint.model.robot.FlexibleJointRobot`).

    Returns
    -------
    source : str or None
        ``"urdf effort"`` when ``motors.torque_limit`` is the rigid body's effort (:func:`effort_torque_limit`),
        ``"model"`` when it is another (the model file's, or the caller's), ``None`` without a limit.
    why : str
        A sentence part: the source in words, or why the URDF's effort is no limit.
    """
    limit, why = effort_torque_limit(robot.joints, robot.groups, robot.rigid_body)
    given = robot.motors.torque_limit
    if given is None:
        return None, why
    if limit is not None and np.array_equal(limit, given):
        return FROM_EFFORT, why
    return "model", "the model's motors.torque_limit"
