"""What the certified search yields: the chosen :class:`CertifiedDesign`, and the :class:`Candidate` records
it compares (:mod:`flexjoint.stability.certified_search`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from .._alias import DeprecatedAlias
from ..design.command_noise import CommandNoise
from ..design.gains import Gains
from .certificate import Certificate
from .linear import LeastDamped

__all__ = ["Accept", "Candidate", "CertifiedDesign", "best_candidate"]

#: An acceptance test of a candidate's gains: ``None`` when accepted, else why not.
Accept = Callable[[Gains], "str | None"]


@dataclass(frozen=True, eq=False)
class CertifiedDesign:
    """The chosen design, its certificate and what limited it (:func:`~flexjoint.stability.certified.certified_design`).

    ``structure`` is ``"groups"`` (each joint group decoupled on its own, at its worst case or at ``q``) or
    ``"coupled"`` (all joints decoupled together with the full ``M`` at the operating point);
    ``speed_factor`` is how much faster than the default rule's fit the search made its slowest modes
    (1: the default rule's design), ``damping_ratio`` its common factor on the fit's damping ratios;
    ``speed_factors`` and ``damping_ratios`` are the per-mode ones; ``slowed_modes`` and
    ``softened_modes`` the modes (1-based, design order) whose speed, respectively damping, the command
    budget lowered below the paper's rule; ``command_noise`` the design's predicted command noise;
    ``budget_met`` is false when no certified design of the search space keeps within the command budget
    (the fastest certified one is returned then, and ``limited_by`` says so and names the motor);
    ``saturation_free`` is the verdict of ``accept`` (``None`` without it); ``least_damped`` the
    least-damped mode at the operating point and at each group's worst case, and ``damping_floor_met``
    whether every one of them is damped at least the search's floor (``limited_by`` says by how much
    when not).

    Attributes
    ----------
    gains : Gains
        The chosen design.
    certificate : Certificate
        Its certificate.
    speed_factor : float
        The common speed factor [-] on the default rule's fit (above).
    damping_ratio : float
        The common factor [-] on the fit's damping ratios.
    lambda_J : float
        The design's ``lambda_J`` [s^2].
    limited_by : str
        What stopped the search just beyond this design, in words.
    evaluated : int
        How many candidates the search evaluated.
    speed_factors : tuple of float
        Per mode, in design order [-].
    slowed_modes : tuple of int
        The modes (1-based) whose speed the command budget lowered.
    command_noise : CommandNoise or None
        The predicted command noise of the design.
    budget_met : bool
        Whether the design keeps within the command budget.
    damping_ratios : tuple of float
        Per mode, in design order [-].
    softened_modes : tuple of int
        The modes (1-based) whose damping the command budget lowered.
    saturation_free : bool or None
        The verdict of ``accept``; ``None`` without it.
    structure : str
        ``"groups"`` or ``"coupled"``.
    least_damped : tuple of LeastDamped
        The least-damped mode at the operating point and at each group's worst case.
    damping_floor_met : bool
        Whether every one of them is damped at least the search's floor.
    """

    gains: Gains
    certificate: Certificate
    speed_factor: float
    damping_ratio: float
    lambda_J: float
    limited_by: str
    evaluated: int
    speed_factors: tuple[float, ...] = ()
    slowed_modes: tuple[int, ...] = ()
    command_noise: CommandNoise | None = None
    budget_met: bool = True
    damping_ratios: tuple[float, ...] = ()
    softened_modes: tuple[int, ...] = ()
    saturation_free: bool | None = None
    structure: str = "groups"
    least_damped: tuple[LeastDamped, ...] = ()
    damping_floor_met: bool = True

    speed = DeprecatedAlias("speed_factor")

    damping = DeprecatedAlias("damping_ratio")

    speeds = DeprecatedAlias("speed_factors")

    dampings = DeprecatedAlias("damping_ratios")


@dataclass(frozen=True, eq=False)
class Candidate:
    """One design the search evaluated (:meth:`CertifiedSearch.evaluate`).

    Attributes
    ----------
    structure : str
        ``"groups"`` or ``"coupled"`` (:class:`CertifiedDesign`).
    speed_factor, damping_ratio : float
        How much faster than the default rule's fit its slowest modes are, and the common factor on the
        fit's damping ratios [-].
    lambda_J : float
        Its shaped inertia [s^2].
    gains : Gains
        The design.
    certificate : Certificate
        Its certificate.
    sampled_decay_rate : float
        ``-ln(spectral radius) * rate_hz`` of its loop as sampled [1/s] (0 when not predicted).
    decay_rate : float
        The objective: the smaller of ``sampled_decay_rate`` and the continuous loop's
        ``certificate.decay_rate`` [1/s].
    smallest_margin : float
        The smallest margin of the certificate's conditions (the objective's tie-break).
    speed_factors, damping_ratios : tuple of float
        The per-mode speed factors and damping ratios.
    meets_margin : bool
        Certified, with every margin at least the search's ``margin``.
    below_floor : LeastDamped or None
        The least-damped mode at the operating point when it is less damped than the search's floor
        (checked only when it meets the margin), else ``None``.
    within_budget : bool
        Its loop as sampled is stable and its predicted command noise within the search's budget.
    least_damped : tuple of LeastDamped
        The least-damped mode at the operating point and at each group's worst case (when it meets the
        margin and the floor at the operating point; else empty).
    floor : float or None
        The search's damping floor [-].
    noise : CommandNoise or None
        The predicted command noise (when it was predicted).
    """

    speed_factor: float
    damping_ratio: float
    lambda_J: float
    gains: Gains
    certificate: Certificate
    sampled_decay_rate: float
    decay_rate: float
    smallest_margin: float
    speed_factors: tuple[float, ...]
    damping_ratios: tuple[float, ...]
    meets_margin: bool
    below_floor: LeastDamped | None
    within_budget: bool = True
    structure: str = "groups"
    least_damped: tuple[LeastDamped, ...] = ()
    floor: float | None = None
    noise: CommandNoise | None = None

    @property
    def feasible(self) -> bool:
        """It meets the margin, the damping floor at the operating point and the command budget."""
        return self.meets_margin and self.below_floor is None and self.within_budget

    @property
    def floor_met(self) -> bool:
        """Its least-damped mode at every place :attr:`least_damped` lists is damped at least :attr:`floor`."""
        return self.floor is None or all(d.damping_ratio >= self.floor for d in self.least_damped)

    @property
    def objective(self) -> tuple[bool, float, float]:
        """``(floor_met, decay_rate, smallest_margin)``, compared as a tuple: larger is better."""
        return self.floor_met, self.decay_rate, self.smallest_margin


def best_candidate(pool: Sequence[Candidate]) -> Candidate | None:
    """The first candidate of the largest objective."""
    return max(pool, key=lambda c: c.objective) if pool else None
