"""Controller design: torque shaping, modal decoupling, per-mode state feedback (Sec. III)."""

from .command_noise import CommandNoise, command_noise, sampled_loop
from .control_law import motor_command_matrix
from .gains import Gains, GroupDesign, ModeDesign, load_gains
from .mode_gains import ModeGains, bandwidth_poles, lqr_mode, mode_poles, place_mode
from .state_feedback import design_configuration, design_mimo, design_siso
from .torque_shaping import default_lambda_J

__all__ = [
    "CommandNoise",
    "Gains",
    "GroupDesign",
    "ModeDesign",
    "ModeGains",
    "bandwidth_poles",
    "command_noise",
    "default_lambda_J",
    "design_configuration",
    "design_mimo",
    "design_siso",
    "load_gains",
    "lqr_mode",
    "mode_poles",
    "motor_command_matrix",
    "place_mode",
    "sampled_loop",
]
