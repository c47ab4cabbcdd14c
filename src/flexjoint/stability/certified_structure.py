"""A structure of the certified search: how the joints are decoupled, and the default rule fitted in it
(:class:`Structure`); and which certificate condition a design outside the certifiable set breaks
(:func:`structure_limit`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import FloatArray
from ..design.budget import BudgetFit, dominant_joints
from ..design.budget_fitter import DAMPING_RATIO_FLOOR, EXPLORE_DAMPING_RATIOS, structural_violation
from ..design.gains import Gains
from ..design.state_feedback import DEFAULT_DAMPING_RATIO, design_mimo
from ..model.robot import FlexibleJointRobot
from .certificate import gravity_free_conditions
from .certified_result import Candidate

__all__ = ["Structure", "coupled_start", "inertia_couples", "slowed_modes", "softened_modes", "structure_limit"]


def _slowest_pole(zeta: float) -> float:
    """The slowest pole of the bandwidth rule at damping ratio ``zeta``, over its natural frequency [-]."""
    return zeta if zeta < 1.0 else zeta - float(np.sqrt(zeta**2 - 1.0))


@dataclass(frozen=True, eq=False)
class Structure:
    """One way of decoupling the joints, and the default rule fitted in it (stage 1 of the module doc).

    Attributes
    ----------
    name : str
        ``"groups"`` or ``"coupled"``.
    q : numpy.ndarray or None, shape (n,)
        The design configuration [rad] (``None``: each group at its worst case).
    locked_hz : tuple of float
        Each mode's locked natural frequency [Hz], design order.
    speed_factors, damping_ratios : tuple of float
        The default rule's fit (per mode) [-].
    fit : BudgetFit or None
        The fit (``None`` when no design of the rule could be made).
    """

    name: str
    q: FloatArray | None
    locked_hz: tuple[float, ...]
    speed_factors: tuple[float, ...]
    damping_ratios: tuple[float, ...]
    fit: BudgetFit | None

    @property
    def coupled(self) -> bool:
        """All joints decoupled together (the full ``M``)."""
        return self.name == "coupled"

    def slowest_poles(self, damping_factor: float) -> FloatArray:
        """Each mode's slowest placed pole per unit speed factor [1/s] at ``damping_factor`` times the fit's
        damping ratios, shape ``(n_modes,)``.

        Parameters
        ----------
        damping_factor
            The common factor on the fit's damping ratios [-].
        """
        z = self.dampings(damping_factor)
        return np.array([2.0 * np.pi * f * _slowest_pole(v) for f, v in zip(self.locked_hz, z, strict=True)])

    def dampings(self, damping_factor: float) -> tuple[float, ...]:
        """The fit's damping ratios times ``damping_factor``, within the fitter's range [-].

        Parameters
        ----------
        damping_factor
            The common factor [-].
        """
        if damping_factor == 1.0:
            return self.damping_ratios
        return tuple(
            float(np.clip(damping_factor * z, DAMPING_RATIO_FLOOR, EXPLORE_DAMPING_RATIOS[-1]))
            for z in self.damping_ratios
        )


def structure_limit(robot: FlexibleJointRobot, gains: Gains, when: str = "") -> str:
    """The structural condition or the gravity-free certificate condition ``gains`` breaks, or the one with the
    smallest margin: ``"eq. ...: what [joints] (margin ...)"``.

    Parameters
    ----------
    robot, gains
        Plant and design.
    when
        Appended inside the parentheses (``" at 5 % faster"``).
    """
    if (i := structural_violation(gains)) is not None:
        m = gains.modes[i]
        where = ", ".join(m.joints)
        return f"eq. 43: K + K_T positive definite [{where}] (mode {i + 1}: 1 + k_T = {1.0 + m.k_T:.3g}{when})"
    worst = min(gravity_free_conditions(robot, gains), key=lambda c: c.margin)
    return f"eq. {worst.equation}: {worst.name} [{', '.join(worst.group)}] (margin {worst.margin:.3g}{when})"


def slowed_modes(c: Candidate) -> tuple[int, ...]:
    """The modes (1-based) of ``c`` that run slower than the paper's rule (the command budget slowed them)."""
    return tuple(i + 1 for i, v in enumerate(c.speed_factors) if v < 1.0 - 1e-12)


def softened_modes(c: Candidate) -> tuple[int, ...]:
    """The modes (1-based) of ``c`` whose damping ratio differs from the paper's rule's."""
    z = DEFAULT_DAMPING_RATIO
    return tuple(i + 1 for i, v in enumerate(c.damping_ratios) if abs(v - z) > 1e-12 * z)


def inertia_couples(robot: FlexibleJointRobot, q: FloatArray) -> bool:
    """``M(q)`` couples joints of different groups (relative to its diagonal, beyond 1e-9): without it the
    coupled design is the per-group one at ``q``.

    Parameters
    ----------
    robot
        The plant.
    q
        The configuration [rad], shape ``(n,)``.
    """
    M = robot.mass_matrix(q)
    d = np.sqrt(np.abs(np.diag(M)))
    group = np.empty(robot.n, dtype=int)
    for gi, g in enumerate(robot.groups):
        group[list(g.indices)] = gi
    across = group[:, None] != group[None, :]
    return bool(np.any(np.abs(M[across]) > 1e-9 * np.outer(d, d)[across]))


def coupled_start(
    robot: FlexibleJointRobot, made: list[Structure], q: FloatArray | None
) -> tuple[list[float], list[float]] | None:
    """Where the coupled fit starts: each coupled mode at the per-group fit's setting of the mode that moves the
    same joint most (the per-group fit has found what each light joint's noise needs); ``None`` without a
    per-group fit among ``made``.

    Parameters
    ----------
    robot
        The plant.
    made
        The structures made so far.
    q
        The coupled design's configuration [rad].
    """
    groups = next((s for s in made if s.name == "groups"), None)
    if groups is None or groups.fit is None or groups.fit.gains is None:
        return None
    by_joint: dict[int, tuple[float, float]] = {}
    for j, s, z in zip(dominant_joints(groups.fit.gains), groups.speed_factors, groups.damping_ratios, strict=True):
        by_joint.setdefault(j, (s, z))
    coupled = design_mimo(robot, coupled=True, q=q)
    pairs = [by_joint.get(j, (1.0, DEFAULT_DAMPING_RATIO)) for j in dominant_joints(coupled)]
    return [p[0] for p in pairs], [p[1] for p in pairs]
