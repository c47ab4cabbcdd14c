"""Torque feedback that shapes the motor inertia (eq. 22 in [LeTien2007]).

In link coordinates the motor side is ``u = J thdd + tau + D K^-1 dtau`` (eq. 17).
The inner torque loop::

    u = J (lambda_J K)^-1 w + (I - J (lambda_J K)^-1) (tau + D K^-1 dtau)

turns it into ``w = lambda_J K thdd + tau + D K^-1 dtau`` (eq. 23, 30): the motor
inertia looks like ``lambda_J K``, which ``K`` diagonalises together with ``M``.

Default rule for ``lambda_J`` [s^2]: half the smallest generalised eigenvalue of
``(J, K)`` over all groups, ``lambda_J = 0.5 min eig(K^-1 J)``. Then ``lambda_J K <= J``
in the Loewner order for every group (the torque feedback lightens the motors,
positive feedback of the joint torque) and the apparent motor inertia is at most
half of the real one in every direction, which lifts the reachable bandwidth
without the large feedback gains that a still smaller value would need.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from .._checks import FloatArray
from ..errors import DesignError

if TYPE_CHECKING:
    from ..model.robot import FlexibleJointRobot

__all__ = [
    "DEFAULT_LAMBDA_J_FRACTION",
    "LAMBDA_J_SPAN",
    "MIN_LAMBDA_J",
    "check_lambda_J",
    "default_lambda_J",
    "group_blocks",
    "inertia_ratio_bounds",
    "lambda_J_range",
    "torque_feedback_gain",
]

#: Fraction of ``min eig(K^-1 J)`` that the default ``lambda_J`` takes.
DEFAULT_LAMBDA_J_FRACTION = 0.5


def inertia_ratio_bounds(J: FloatArray, K: FloatArray) -> tuple[float, float]:
    """Smallest and largest generalised eigenvalue of ``(J, K)`` [s^2].

    ``lambda_J K <= J`` holds exactly when ``lambda_J`` is at most the smallest one.
    """
    ev = scipy.linalg.eigh(J, K, eigvals_only=True)
    return float(ev[0]), float(ev[-1])


def default_lambda_J(blocks: list[tuple[FloatArray, FloatArray]], fraction: float = DEFAULT_LAMBDA_J_FRACTION) -> float:
    """The default ``lambda_J`` [s^2] for a list of ``(J_i, K_i)`` group blocks (see module doc)."""
    lo = min(inertia_ratio_bounds(J_i, K_i)[0] for J_i, K_i in blocks)
    return fraction * lo


#: How far a user's ``lambda_J`` may lie from the robot's own ratios ``eig(K^-1 J)``: the shaped inertia
#: ``lambda_J K`` between ``1 / LAMBDA_J_SPAN`` of the smallest and ``LAMBDA_J_SPAN`` times the largest
#: motor inertia (beyond, the torque feedback gains ``J (lambda_J K)^-1`` are not a controller).
LAMBDA_J_SPAN = 1e6

#: The smallest ``lambda_J`` [s^2] a gains file or :class:`~flexjoint.design.gains.Gains` may hold. The lightest
#: motor a model file admits (1e-9 kg m^2) on its stiffest joint (1e9 N m/rad) has ``eig(K^-1 J)`` = 1e-18 s^2;
#: :data:`LAMBDA_J_SPAN` below that is 1e-24 s^2, where every design's ``lambda_J`` lies. Smaller values shape no
#: motor: a subnormal one (below 2.2e-308) makes ``(lambda_J K)^-1`` infinite.
MIN_LAMBDA_J = 1e-24


def group_blocks(robot: FlexibleJointRobot) -> list[tuple[FloatArray, FloatArray]]:
    """The ``(J_i, K_i)`` blocks of the robot's joint groups [kg m^2], [N m/rad], link coordinates."""
    return [(robot.block(robot.J, gi), g.stiffness) for gi, g in enumerate(robot.groups)]


def lambda_J_range(blocks: list[tuple[FloatArray, FloatArray]]) -> tuple[float, float]:
    """The ``lambda_J`` [s^2] a controller of these ``(J_i, K_i)`` blocks may have: from the smallest ratio
    ``eig(K^-1 J)`` over :data:`LAMBDA_J_SPAN` to the largest times it (see :func:`check_lambda_J`).

    Examples
    --------
    >>> import flexjoint as fj
    >>> lo, hi = lambda_J_range(group_blocks(fj.load_model("testbed-45")))
    >>> f"{lo:.2g} to {hi:.2g} s^2"
    '7.9e-11 to 1.5e+02 s^2'
    """
    bounds = [inertia_ratio_bounds(J_i, K_i) for J_i, K_i in blocks]
    return min(b[0] for b in bounds) / LAMBDA_J_SPAN, max(b[1] for b in bounds) * LAMBDA_J_SPAN


def check_lambda_J(lambda_J: float, blocks: list[tuple[FloatArray, FloatArray]] | None = None) -> float:
    """Validate a user's ``lambda_J`` [s^2]: the shaped inertia ``lambda_J K`` must be positive definite
    (``lambda_J > 0``, finite) and, given the ``(J_i, K_i)`` blocks, within :data:`LAMBDA_J_SPAN` of the
    robot's ratios ``eig(K^-1 J)``."""
    try:
        lj = float(lambda_J)
    except (TypeError, ValueError, OverflowError):
        raise DesignError("lambda_J", "a number [s^2]", repr(lambda_J)[:40]) from None
    if not np.isfinite(lj) or lj <= 0.0:
        raise DesignError(
            "lambda_J", "a positive value [s^2] (the shaped inertia lambda_J K must be positive definite)", f"{lj!r}"
        )
    if blocks:
        lo, hi = lambda_J_range(blocks)
        if not lo <= lj <= hi:
            raise DesignError(
                "lambda_J", f"a shaped inertia within {LAMBDA_J_SPAN:.0e} of the motor inertias ({lo:.3g} to "
                f"{hi:.3g} s^2 for this robot)", f"{lj:.3g}",
            )  # fmt: skip
    return lj


def torque_feedback_gain(J: FloatArray, K: FloatArray, lambda_J: float) -> FloatArray:
    """``A = J (lambda_J K)^-1``, shape ``(n, n)``, the gain on ``w`` in eq. 22."""
    return np.asarray(J @ np.linalg.inv(lambda_J * K))
