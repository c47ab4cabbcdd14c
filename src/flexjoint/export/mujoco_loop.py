"""The exported controller against MuJoCo's plant in one C program, no Python in the loop (``export-c --mujoco``).

:func:`write_mujoco_loop` puts into an export folder the packaged program ``fj_mujoco_loop.c``
(``templates/fj_mujoco_loop.c``) and the robot's plant as MJCF (``fj_mujoco.xml``,
:func:`~flexjoint.model.to_mjcf`, its time step the control period). The program loads the MJCF with MuJoCo's C
API, and every control period reads the sensors from MuJoCo's state (the joint torques from the stiffness
tendons), sets the reference (``fj_feedforward_step`` with the reference's derivatives, or ``fj_set_reference``),
computes the command (``fj_observer_command`` or ``fj_motor_command``), writes it to ``qfrc_applied`` and calls
``mj_step``; it writes the link trajectory and prints the time per period of the controller and of MuJoCo.

:func:`build_mujoco_loop` compiles it against the header and the library the ``mujoco`` wheel ships
(:func:`mujoco_paths`); :func:`run_mujoco_loop` writes a reference table, runs the program and reads what it wrote.
"""

from __future__ import annotations

import re
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._ccode import compiler, no_compiler
from .._checks import FloatArray
from ..errors import CompilerError, ValidationError
from ..model.robot import FlexibleJointRobot
from .c_code import SOURCE
from .tables import template

__all__ = ["MUJOCO_MODEL", "MUJOCO_PROGRAM", "MujocoLoopRun", "build_mujoco_loop", "mujoco_paths",
           "run_mujoco_loop", "write_mujoco_loop"]  # fmt: skip

MUJOCO_PROGRAM = "fj_mujoco_loop.c"
MUJOCO_MODEL = "fj_mujoco.xml"
#: The flags the program is built with (C11: MuJoCo's header needs it)
MUJOCO_CFLAGS = ("-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic")


def write_mujoco_loop(robot: FlexibleJointRobot, directory: str | Path, rate_hz: float, friction: bool = True,
                      name: str = "robot.rigid_body") -> tuple[Path, Path]:  # fmt: skip
    """Write ``fj_mujoco_loop.c`` and ``fj_mujoco.xml`` (the plant, time step ``1 / rate_hz``) into ``directory``.

    Parameters
    ----------
    robot
        A URDF robot (MJCF needs its kinematic tree).
    directory
        The export folder.
    rate_hz
        The control rate [Hz]: MuJoCo steps once per period.
    friction
        Write the motors' friction into the MJCF.
    name
        What the error for a robot without a URDF names.

    Raises
    ------
    ValidationError
        Naming ``name`` for a robot without a URDF.
    """
    from ..model.mjcf import to_mjcf

    try:
        mjcf = to_mjcf(robot, timestep=1.0 / float(rate_hz), friction=friction)
    except ValidationError as exc:
        if exc.name != "robot.rigid_body":
            raise
        raise ValidationError(name, "a URDF robot for MuJoCo's plant (MJCF needs the kinematic tree)",
                              f"a {type(robot.rigid_body).__name__}") from None  # fmt: skip
    d = Path(directory)
    program, model = d / MUJOCO_PROGRAM, d / MUJOCO_MODEL
    program.write_text(template(MUJOCO_PROGRAM), encoding="utf-8")
    model.write_text(mjcf, encoding="utf-8")
    return program, model


def mujoco_paths() -> tuple[Path, Path]:
    """``(include folder, library file)`` of the installed ``mujoco`` wheel.

    Raises
    ------
    CompilerError
        When the wheel has no header or library.
    """
    import mujoco

    root = Path(mujoco.__file__).parent
    libs = sorted(root.glob("libmujoco.so*")) or sorted(root.glob("libmujoco*.dylib"))
    if not (root / "include" / "mujoco" / "mujoco.h").is_file() or not libs:
        raise CompilerError(f"the mujoco wheel at {root} has no include/mujoco/mujoco.h or libmujoco")
    return root / "include", libs[0]


def build_mujoco_loop(directory: str | Path, output: str | Path | None = None) -> Path:
    """Compile the folder's ``fj_mujoco_loop.c`` with its ``fj_controller.c`` against MuJoCo; the executable.

    Parameters
    ----------
    directory
        An export folder with the program (``export-c --mujoco``).
    output
        The executable's path (default ``fj_mujoco_loop`` in the folder).

    Raises
    ------
    CompilerError
        Without a C compiler or MuJoCo's header and library, or when the program does not compile.
    """
    d = Path(directory)
    if not (d / MUJOCO_PROGRAM).is_file():
        raise ValidationError("directory", f"an export folder with {MUJOCO_PROGRAM} (export-c --mujoco)", str(d))
    cc = compiler()
    if cc is None:
        raise no_compiler()
    include, lib = mujoco_paths()
    exe = Path(output) if output is not None else d / "fj_mujoco_loop"
    cmd = [cc, *MUJOCO_CFLAGS, f"-I{d}", f"-I{include}", str(d / MUJOCO_PROGRAM), str(d / SOURCE), "-o", str(exe),
           f"-L{lib.parent}", f"-l:{lib.name}", f"-Wl,-rpath,{lib.parent}", "-lm"]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise CompilerError(f"{d / MUJOCO_PROGRAM} does not compile with {' '.join(MUJOCO_CFLAGS)}: "
                            f"{done.stderr.strip()[:2000]}")  # fmt: skip
    return exe


@dataclass(frozen=True)
class MujocoLoopRun:
    """What the program wrote and printed.

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Period start times [s].
    q : numpy.ndarray, shape (N, n)
        Link positions [rad] at the start of every period, in the header's joint order.
    controller_us, mujoco_us : float
        Mean wall time per period of the controller (sensors, reference, command) and of ``mj_step`` [us].
    mujoco_version : str
        MuJoCo's version string.
    """

    t: FloatArray
    q: FloatArray
    controller_us: float
    mujoco_us: float
    mujoco_version: str


def run_mujoco_loop(executable: str | Path, robot: FlexibleJointRobot, reference: FloatArray, *,
                    model: str | Path, observer: bool, friction_feedforward: bool = True) -> MujocoLoopRun:  # fmt: skip
    """Run the built program on a reference table.

    Parameters
    ----------
    executable
        From :func:`build_mujoco_loop`.
    robot
        The robot (its joint names head the table's columns).
    reference
        One row per control period: ``q_d`` [rad], shape ``(N, n)``; or ``q_d`` and its three derivatives
        (``(N, 4n)``, [rad], [rad/s], [rad/s^2], [rad/s^3]) for the feed-forward.
    model
        The MJCF file (``fj_mujoco.xml`` of the folder, or another plant).
    observer
        Run ``fj_observer_command`` (the friction observer) instead of ``fj_motor_command``.
    friction_feedforward
        With the feed-forward: add its friction term (leave it out for a frictionless plant, as ``simulate``
        does).

    Raises
    ------
    ValidationError
        For a table of another width, or a program that fails (its message).
    """
    ref = np.asarray(reference, dtype=float)
    n = robot.n
    if ref.ndim != 2 or ref.shape[1] not in (n, 4 * n) or not np.all(np.isfinite(ref)):
        raise ValidationError("reference", f"finite rows of q_d ({n} columns) or q_d and three derivatives "
                              f"({4 * n})", f"shape {ref.shape}")  # fmt: skip
    prefixes = ("", "d", "dd", "ddd")[: ref.shape[1] // n]
    header = ",".join(f"{p}q_d_{j}" for p in prefixes for j in robot.joints)
    with tempfile.TemporaryDirectory() as tmp:
        table, out = Path(tmp) / "reference.csv", Path(tmp) / "trajectory.csv"
        np.savetxt(table, ref, delimiter=",", header=header, comments="", fmt="%.17g")
        done = subprocess.run([str(executable), str(model), str(table), str(out), "1" if observer else "0",
                               "1" if friction_feedforward else "0"], capture_output=True, text=True)  # fmt: skip
        if done.returncode != 0:
            raise ValidationError("reference", "a run of fj_mujoco_loop", (done.stderr or done.stdout).strip())
        data = np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2)
    found = re.search(r"controller (\S+) us per period, mj_step (\S+) us per period \(MuJoCo (\S+)\)", done.stdout)
    if found is None:  # pragma: no cover - the program's own line
        raise ValidationError("executable", "fj_mujoco_loop's timing line", done.stdout.strip())
    return MujocoLoopRun(data[:, 0], data[:, 1:], float(found.group(1)), float(found.group(2)), found.group(3))
