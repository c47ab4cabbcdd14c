"""The worst-case configuration of each joint group, for a configuration-dependent ``M(q)``.

[LeTien2007] designs constant gains at a "worst case position" and proves stability
for the whole nonlinear robot. Criterion here: the configuration over the joint
ranges that maximises the largest eigenvalue of the group's inertia block ``M_i(q)``
(the heaviest direction: its mode is the slowest, and a design at the largest inertia
keeps the shaped stiffness and damping conditions where the inertia is smaller).
Found by seeded uniform sampling of the joint ranges
(:meth:`~flexjoint.model.rigid.RigidBody.joint_ranges`) and bounded local refinement
(L-BFGS-B) of the best samples. The robot computes it once per group, on first use
(:attr:`~flexjoint.model.robot.FlexibleJointRobot.worst_case`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.optimize

from .._checks import FloatArray

if TYPE_CHECKING:  # the robot holds its worst cases (FlexibleJointRobot.worst_case): no import at run time
    from .robot import FlexibleJointRobot

__all__ = ["WorstCase", "worst_case_configuration"]


@dataclass(frozen=True)
class WorstCase:
    """Where a group's inertia is largest.

    Attributes
    ----------
    group : int
    q : numpy.ndarray, shape (n,)
        The configuration [rad].
    largest_eigenvalue : float
        ``lambda_max(M_i(q))`` there [kg m^2].
    samples : int
    """

    group: int
    q: FloatArray
    largest_eigenvalue: float
    samples: int


def worst_case_configuration(
    robot: FlexibleJointRobot, group: int, *, samples: int = 1000, refine: int = 3, seed: int = 0
) -> WorstCase:
    """The configuration maximising ``lambda_max(M_i(q))`` for group ``group`` (module doc)."""
    ix = np.ix_(robot.groups[group].indices, robot.groups[group].indices)
    lo, hi = robot.rigid_body.joint_ranges()
    rng = np.random.default_rng(seed)
    Q = lo + (hi - lo) * rng.random((samples, robot.n))

    def lam(q: FloatArray) -> float:
        return float(np.linalg.eigvalsh(robot.rigid_body.mass_matrix(q)[ix])[-1])

    vals = np.array([lam(q) for q in Q])
    order = np.argsort(vals)[::-1][:refine]
    best_q, best = Q[order[0]].copy(), float(vals[order[0]])
    for i in order:
        res = scipy.optimize.minimize(lambda q: -lam(q), Q[i], method="L-BFGS-B", bounds=list(zip(lo, hi, strict=True)))
        if -res.fun > best:
            best, best_q = float(-res.fun), np.asarray(res.x, dtype=float)
    return WorstCase(group, best_q, best, samples)
