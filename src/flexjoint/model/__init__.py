"""The robot model: coupling, elastic joints, motors, friction and rigid-body dynamics."""

from .coupling import DIFFERENTIAL_GEAR, Transmission, differential_gear
from .friction import Friction
from .group import JointGroup, make_group
from .io import available_models, load_model, model_from_dict, model_to_dict, save_model
from .measurement import MeasurementChain
from .mjcf import to_mjcf
from .modal import GroupModes, double_diagonalize, free_frequencies_hz, locked_hz
from .rigid import ConstantInertia, GravityCode, RigidBody
from .robot import FlexibleJointRobot, Motors
from .sensors import Sensors
from .worst_case import WorstCase, worst_case_configuration

__all__ = [
    "DIFFERENTIAL_GEAR",
    "ConstantInertia",
    "FlexibleJointRobot",
    "Friction",
    "GravityCode",
    "GroupModes",
    "JointGroup",
    "MeasurementChain",
    "Motors",
    "RigidBody",
    "Sensors",
    "Transmission",
    "WorstCase",
    "available_models",
    "differential_gear",
    "double_diagonalize",
    "free_frequencies_hz",
    "load_model",
    "locked_hz",
    "make_group",
    "model_from_dict",
    "model_to_dict",
    "save_model",
    "to_mjcf",
    "worst_case_configuration",
]
