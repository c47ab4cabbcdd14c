"""flexjoint: MIMO state-feedback control of flexible-joint robots with coupled joints.

Implements and extends Le Tien, Albu-Schaeffer and Hirzinger, "MIMO State Feedback
Controller for a Flexible Joint Robot with Strong Joint Coupling", ICRA 2007
(cited as [LeTien2007] throughout).
"""

from ._version import __version__
from .design import Gains, design_mimo, design_siso, load_gains
from .errors import (
    ControllabilityError,
    DesignError,
    FlexJointError,
    ModelFileError,
    NotPositiveDefiniteError,
    NotSymmetricError,
    ShapeError,
    SimulationError,
    SingularMatrixError,
    ValidationError,
)
from .model import (
    ConstantInertia,
    FlexibleJointRobot,
    Friction,
    JointGroup,
    Motors,
    RigidBody,
    Transmission,
    available_models,
    differential_gear,
    double_diagonalize,
    load_model,
    save_model,
)
from .runtime import StateFeedbackController
from .simulation import Scenario, Sensors, SimulationResult, load_result, simulate
from .stability import Certificate, LyapunovFunction, certify, closed_loop_eigenvalues, closed_loop_matrix

__all__ = [
    "Certificate",
    "ConstantInertia",
    "ControllabilityError",
    "DesignError",
    "FlexJointError",
    "FlexibleJointRobot",
    "Friction",
    "Gains",
    "JointGroup",
    "LyapunovFunction",
    "ModelFileError",
    "Motors",
    "NotPositiveDefiniteError",
    "NotSymmetricError",
    "RigidBody",
    "Scenario",
    "Sensors",
    "ShapeError",
    "SimulationError",
    "SimulationResult",
    "SingularMatrixError",
    "StateFeedbackController",
    "Transmission",
    "ValidationError",
    "__version__",
    "available_models",
    "certify",
    "closed_loop_eigenvalues",
    "closed_loop_matrix",
    "design_mimo",
    "design_siso",
    "differential_gear",
    "double_diagonalize",
    "load_gains",
    "load_model",
    "load_result",
    "save_model",
    "simulate",
]
