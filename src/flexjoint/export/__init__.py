"""The controller off the workstation: C code for the robot's real-time computer.

:func:`export_c` writes the controller as self-contained C99 (:mod:`.c_code`, with the
gravity of :mod:`flexjoint.model.gravity_code`); :class:`CompiledController` compiles such a folder with
the system C compiler and calls it from Python or from the simulation loop
(software-in-the-loop, :mod:`.compiled`).
"""

from .c_code import ExportedController, export_c, gains_hash
from .compiled import CompiledController, CompilerError

__all__ = ["CompiledController", "CompilerError", "ExportedController", "export_c", "gains_hash"]
