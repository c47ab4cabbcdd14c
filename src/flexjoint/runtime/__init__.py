"""What runs on the robot: the discrete control law."""

from .controller import StateFeedbackController

__all__ = ["StateFeedbackController"]
