"""Robustness under parameter uncertainty: Monte Carlo linear stability, certification and simulation.

:func:`robustness` evaluates perturbed plants (:mod:`flexjoint.model.uncertainty`) under a
nominal controller (:mod:`.sampling`), serially or on Dask (:mod:`.study`).
"""

from .sampling import SCENARIO_METRICS, Study, evaluate, evaluate_batch
from .study import RobustnessResult, robustness

__all__ = ["SCENARIO_METRICS", "RobustnessResult", "Study", "evaluate", "evaluate_batch", "robustness"]
