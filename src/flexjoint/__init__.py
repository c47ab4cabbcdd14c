"""flexjoint: MIMO state-feedback control of flexible-joint robots with coupled joints.

Implements and extends Le Tien, Albu-Schaeffer and Hirzinger, "MIMO State Feedback
Controller for a Flexible Joint Robot with Strong Joint Coupling", ICRA 2007
(cited as [LeTien2007] throughout).
"""

from .errors import (
    ControllabilityError,
    DesignError,
    FlexJointError,
    ModelFileError,
    NotPositiveDefiniteError,
    NotSymmetricError,
    ShapeError,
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

__version__ = "0.1.0"

__all__ = [
    "ConstantInertia",
    "ControllabilityError",
    "DesignError",
    "FlexJointError",
    "FlexibleJointRobot",
    "Friction",
    "JointGroup",
    "ModelFileError",
    "Motors",
    "NotPositiveDefiniteError",
    "NotSymmetricError",
    "RigidBody",
    "ShapeError",
    "SingularMatrixError",
    "Transmission",
    "ValidationError",
    "__version__",
    "available_models",
    "differential_gear",
    "double_diagonalize",
    "load_model",
    "save_model",
]
