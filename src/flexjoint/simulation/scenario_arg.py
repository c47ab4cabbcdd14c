"""A scenario argument: a built-in scenario's name (with its options) or a :class:`~.scenario.Scenario` as it is.

What the functions that simulate a scenario for a check take (:func:`~flexjoint.reports.actuators.command_peaks`,
:func:`~flexjoint.reports.actuators.saturation_check`, :func:`~flexjoint.workflow.design`,
:func:`~flexjoint.reports.compare.compare`), so that a planner's reference (:meth:`~.scenario.Scenario.from_reference`)
or a move of one's own (``point_to_point(robot, amplitude=..., move_time=...)``) is checked as a name is.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ValidationError
from ..model.robot import FlexibleJointRobot
from .scenario import Scenario, make_scenario, reference_scenario, smooth_scenario

__all__ = ["as_scenario"]


def as_scenario(
    robot: FlexibleJointRobot, scenario: str | Scenario | None, *, smooth: bool = False, **kwargs: Any
) -> Scenario:
    """The scenario of a name, or a :class:`~.scenario.Scenario` as it is (module doc).

    Parameters
    ----------
    robot
        The robot (:class:`~flexjoint.model.robot.FlexibleJointRobot`).
    scenario
        A built-in scenario's name (:func:`~.scenario.make_scenario`), ``None`` for the robot's reference
        scenario (:func:`~.scenario.reference_scenario`), or a :class:`~.scenario.Scenario` made for this
        robot (:meth:`~.scenario.Scenario.from_reference`, :func:`~.scenario.point_to_point` with its
        options, ...), taken as it is.
    smooth
        A smooth scenario with its :class:`~.reference.Reference`, for tracking with feed-forward: a
        built-in one made smooth (:func:`~.scenario.smooth_scenario`), or a Scenario that has a reference.
    **kwargs
        The built-in scenario's options (``duration=``, ``q_start=``, ``amplitude=``, ``move_time=``, ...);
        those given as ``None`` are left out. With a Scenario, none may be given (it has its own).

    Raises
    ------
    ValidationError
        For an unknown name or a bad option (naming ``scenario`` or the option), an option given with a
        Scenario, a Scenario of another number of joints, or one without a reference with ``smooth``.
    """
    options = {k: v for k, v in kwargs.items() if v is not None}
    if isinstance(scenario, Scenario):
        if options:
            first = sorted(options)[0]
            raise ValidationError(first, f"no {first} with a Scenario (it has its own)", f"{first} given")
        if np.shape(scenario.q_start) != (robot.n,):
            got = f"{scenario.name!r} with q_start of shape {np.shape(scenario.q_start)}"
            raise ValidationError("scenario", f"a Scenario of the robot's {robot.n} joints", got)
        if smooth and scenario.reference is None:
            got = f"{scenario.name!r} without one"
            raise ValidationError("scenario", "a smooth Scenario with its Reference (for the feed-forward)", got)
        return scenario
    name = reference_scenario(robot) if scenario is None else scenario
    if not isinstance(name, str):
        raise ValidationError("scenario", "a built-in scenario's name or a Scenario", type(name).__name__)
    return smooth_scenario(name, robot, **options) if smooth else make_scenario(name, robot, **options)
