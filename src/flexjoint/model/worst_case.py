"""The worst-case configuration of each joint group, for a configuration-dependent ``M(q)``.

[LeTien2007] designs constant gains at a "worst case position" and proves stability
for the whole nonlinear robot. Criterion here: the configuration over the joint
ranges that maximises the largest eigenvalue of the group's inertia block ``M_i(q)``
(the heaviest direction: its mode is the slowest, and a design at the largest inertia
keeps the shaped stiffness and damping conditions where the inertia is smaller).
Found by seeded uniform sampling of the joint ranges
(:meth:`~flexjoint.model.rigid.RigidBody.joint_ranges`) and bounded local refinement
(L-BFGS-B) of the best samples. It reads plain data: ``M(q)``, the group's indices and the
box. The robot computes it once per group, on first use, with its rigid body's
:meth:`~flexjoint.model.rigid.RigidBody.mass_matrix` and ``joint_ranges``
(:attr:`~flexjoint.model.robot.FlexibleJointRobot.worst_case`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from .._checks import FloatArray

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
    mass_matrix: Callable[[FloatArray], FloatArray],
    indices: Sequence[int],
    ranges: tuple[FloatArray, FloatArray],
    *,
    group: int = 0,
    samples: int = 1000,
    refine: int = 3,
    seed: int = 0,
) -> WorstCase:
    """The configuration maximising ``lambda_max(M_i(q))`` of the block ``indices`` (module doc).

    Parameters
    ----------
    mass_matrix
        ``q -> M(q)`` [kg m^2], shape ``(n, n)`` (:meth:`~flexjoint.model.rigid.RigidBody.mass_matrix`).
    indices
        The group's joints: rows and columns of its block ``M_i``.
    ranges
        ``(lower, upper)`` [rad], shape ``(n,)`` each: the box searched
        (:meth:`~flexjoint.model.rigid.RigidBody.joint_ranges`).
    group
        The group's number, kept in the result.
    samples, refine, seed
        Uniform samples of the box, how many of the best are refined, the generator's seed.
    """
    ix = np.ix_(indices, indices)
    lo, hi = (np.asarray(v, dtype=float) for v in ranges)
    rng = np.random.default_rng(seed)
    Q = lo + (hi - lo) * rng.random((samples, lo.shape[0]))

    def lam(q: FloatArray) -> float:
        return float(np.linalg.eigvalsh(mass_matrix(q)[ix])[-1])

    vals = np.array([lam(q) for q in Q])
    order = np.argsort(vals)[::-1][:refine]
    best_q, best = Q[order[0]].copy(), float(vals[order[0]])
    for i in order:
        res = scipy.optimize.minimize(lambda q: -lam(q), Q[i], method="L-BFGS-B", bounds=list(zip(lo, hi, strict=True)))
        if -res.fun > best:
            best, best_q = float(-res.fun), np.asarray(res.x, dtype=float)
    return WorstCase(group, best_q, best, samples)
