"""Helpers shared by the design, controller and mode-gain tests (not generators: those are in :mod:`strategies`)."""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np
from scipy.optimize import linear_sum_assignment

from flexjoint.model import FlexibleJointRobot, make_group
from flexjoint.workflow.design import DesignResult


class DesignOf(Protocol):
    """The type of conftest.py's session fixture ``design_of``: ``design_of(model, certified=False)`` is
    ``(robot, fj.design(robot, certified=certified))`` with ``robot = load_model(model)``, made once per session."""

    def __call__(self, model: str | Path, certified: bool = False) -> tuple[FlexibleJointRobot, DesignResult]: ...


def matched_error(actual: np.ndarray, requested: np.ndarray) -> float:
    """Largest relative distance ``|a - p| / |p|`` under the best one-to-one matching of the two sets."""
    assert actual.shape == requested.shape
    cost = np.abs(actual[:, None] - requested[None, :]) / np.abs(requested)[None, :]
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].max())


def proportional(robot: FlexibleJointRobot, lambda_D: float | None = None) -> FlexibleJointRobot:
    """The same robot with ``D_i = lambda_D K_i`` (default: the design's fit, ``trace(K^-1 D) / n``)."""
    if lambda_D is None:
        lambda_D = float(np.trace(np.linalg.solve(robot.K, robot.D))) / robot.n
    groups = [make_group(g.joints, robot.joints, g.stiffness, lambda_D * g.stiffness, g.coupling) for g in robot.groups]
    return FlexibleJointRobot(robot.name, robot.joints, tuple(groups), robot.motors, robot.rigid_body)
