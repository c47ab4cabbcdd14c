"""Closed-loop simulation of the robot under the sampled controller."""

from ..model.sensors import Sensors
from .result import SIGNALS, SimulationResult, load_result
from .scenario import Scenario, disturbance, make_scenario, point_to_point, step, trajectory
from .settings import SimulationSettings
from .simulate import simulate, simulate_batch

__all__ = [
    "SIGNALS",
    "Scenario",
    "Sensors",
    "SimulationResult",
    "SimulationSettings",
    "disturbance",
    "load_result",
    "make_scenario",
    "point_to_point",
    "simulate",
    "simulate_batch",
    "step",
    "trajectory",
]
