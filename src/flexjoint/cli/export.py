"""The C export command: ``export-c`` (the controller as C99, compiled and checked against the Python one)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from .._output import check_output, output_folder
from ..design.gains import Gains
from ..errors import DesignError, ValidationError
from ..model.io import load_model
from ..model.robot import FlexibleJointRobot
from ._common import GainsOption, ModelArg, StrictOption, app, controller_for, fail, print_json
from .interaction import CollisionCutoffOption, CollisionGainOption, collision_detection

#: The largest relative difference between the compiled C and the Python controller that passes.
AGREEMENT = 1e-12
#: The three entry points compared (keys of the check's record).
_ENTRIES = ("set_reference", "motor_command", "set_reference_state")


def _exported(directory: Path, robot: FlexibleJointRobot, gains: Gains) -> Any:
    """The :class:`~flexjoint.export.c_code.ExportedController` record of an export moved to ``directory``."""
    from ..export.c_code import HEADER, MANIFEST, SOURCE, ExportedController, gains_hash

    return ExportedController(directory, directory / HEADER, directory / SOURCE, directory / MANIFEST, robot.n,
                              robot.fingerprint, gains_hash(gains))  # fmt: skip


@app.command("export-c")
def export_c_cmd(
    model: ModelArg,
    gains_file: GainsOption,
    output: Annotated[
        str, typer.Option("-o", "--output", help="Folder for fj_controller.h, fj_controller.c (and .json).")
    ] = "fj_controller",
    rate_hz: Annotated[
        float, typer.Option("--rate-hz", help="Control rate [Hz] the friction observer integrates at.")
    ] = 3000.0,
    observer_bandwidth_hz: Annotated[
        float, typer.Option("--observer-bandwidth-hz", help="Bandwidth of the friction observer [Hz].")
    ] = 20.0,
    samples: Annotated[
        int,
        typer.Option("--samples", help="Random inputs to compare the compiled C with the Python controller (0: skip)."),
    ] = 2000,
    collision_threshold: Annotated[
        str | None,
        typer.Option("--collision-threshold", help="Add the link-side collision observer (fj_collision_update): a "
                     "collision above T or T1,...,Tn [N m] (per joint)."),
    ] = None,
    collision_gain: CollisionGainOption = 100.0,
    collision_cutoff_hz: CollisionCutoffOption = 50.0,
    feedforward: Annotated[
        bool, typer.Option("--feedforward", help="Add the feed-forward of the elastic joints (fj_feedforward_start, "
                           "fj_feedforward_step): the reference state from q_d and three derivatives, per sample.")
    ] = False,
    mujoco: Annotated[
        bool, typer.Option("--mujoco", help="Also write fj_mujoco_loop.c and fj_mujoco.xml: the controller against "
                           "MuJoCo's plant in one C program (a URDF robot).")
    ] = False,
    strict: StrictOption = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print what was written and checked as JSON.")] = False,
) -> None:
    """Write the controller as self-contained C99 for the real-time computer (docs/export-c.md).

    Compiles it with cc -std=c99 -O2 -Wall -Wextra -Werror -pedantic and compares it with the Python
    controller on random inputs (when a C compiler is on the path).

    Example: flexjoint design medical-7dof -o g.json && flexjoint export-c medical-7dof --gains g.json -o rt
    (with the collision observer: ... -o rt --collision-threshold 3; for tracking on the robot: ... -o rt
    --feedforward; against MuJoCo in C: ... -o rt --feedforward --mujoco)
    """
    from ..export import CompiledController, CompilerError, export_c
    from ..export.check import check_export
    from ..export.compiled import CFLAGS, compiler
    from ..export.mujoco_loop import MUJOCO_MODEL, MUJOCO_PROGRAM, write_mujoco_loop

    check_output(output, "--output", "folder")
    robot = load_model(model)
    gains = controller_for(robot, gains_file, strict)
    if not 0 <= samples <= 10**6:
        raise ValidationError("--samples", "a number of inputs from 0 to 1000000", repr(samples))
    detection = _detection(robot, collision_threshold, collision_gain, collision_cutoff_hz, rate_hz)
    cc = compiler()
    if not isinstance(gains, Gains):
        if feedforward:
            raise ValidationError("--feedforward", "state-feedback gains (an impedance law has no feed-forward)",
                                  f"{gains_file}, impedance gains")  # fmt: skip
        _impedance(robot, gains, gains_file, output, rate_hz, observer_bandwidth_hz, samples, cc, as_json, detection)
        return
    check = None
    # written, compiled and checked in a temporary folder: the folder appears only when all of it passed
    with output_folder(output, "--output") as tmp:
        export_c(robot, gains, tmp, rate_hz=rate_hz, observer_bandwidth_hz=observer_bandwidth_hz,
                 gains_name=Path(gains_file).name, collision=detection, feedforward=feedforward)  # fmt: skip
        if mujoco:
            write_mujoco_loop(robot, tmp, rate_hz, name="--mujoco")
        if samples and cc is not None:
            try:
                check = check_export(robot, CompiledController(tmp), samples=samples)
            except CompilerError as exc:
                raise typer.Exit(fail(str(exc))) from None
    written = _exported(Path(output), robot, gains)
    info: dict[str, Any] = {
        "directory": str(written.directory), "files": [str(written.header), str(written.source),
        str(written.manifest)] + ([str(written.directory / n) for n in (MUJOCO_PROGRAM, MUJOCO_MODEL)]
        if mujoco else []), "FJ_N": written.n, "model": robot.name,
        "model_fingerprint": written.model_fingerprint, "gains_sha256": written.gains_sha256, "check": None,
    }  # fmt: skip
    if check is not None:
        info["check"] = {"compiler": cc, "flags": list(CFLAGS), **check.to_dict()}
    if as_json:
        print_json(info)
    else:
        typer.echo(
            f"{robot.name}: {written.header.name}, {written.source.name} (and {written.manifest.name}) written to "
            f"{written.directory}/ (FJ_N {written.n}, model fingerprint {written.model_fingerprint}, gains sha256 "
            f"{written.gains_sha256[:16]}...)"
        )
        if info["check"] is None:
            why = "--samples 0" if not samples else "no C compiler on the path (set CC)"
            typer.echo(f"not compiled: {why}")
        else:
            c = info["check"]
            typer.echo(
                f"compiled with {Path(str(cc)).name} {' '.join(CFLAGS)}; against the Python controller on {samples} "
                f"random inputs, largest relative difference: fj_set_reference {c['set_reference']:.2g}, "
                f"fj_motor_command {c['motor_command']:.2g} ({c['clipped']:.0%} of them clipped), "
                f"fj_set_reference_state {c['set_reference_state']:.2g}; non-finite inputs "
                + ("rejected as documented" if c["nonfinite"] else "NOT rejected as documented")
            )
            _collision_line(check.collision if check is not None else None)
            _feedforward_line(check.feedforward if check is not None else None)
    c = info["check"]
    if c is not None and not (c["nonfinite"] and max(c[k] for k in _ENTRIES) <= AGREEMENT and _agrees(check)):
        raise typer.Exit(fail("the compiled C code does not agree with the Python controller to 1e-12"))
    if check is not None and check.feedforward is not None and not check.feedforward.passed():
        raise typer.Exit(fail("the compiled feed-forward does not agree with the Python one to 1e-10"))


def _feedforward_line(f: Any) -> None:
    """What the feed-forward's check found (nothing without it)."""
    if f is not None:
        typer.echo(f"feed-forward: fj_feedforward_step and fj_motor_command against reference_states and the Python "
                   f"controller over {f.periods} periods of a smooth reference, largest relative difference "
                   f"{f.motor_command:.2g}; non-finite inputs "
                   + ("rejected as documented" if f.nonfinite else "NOT rejected as documented"))


def _detection(robot: FlexibleJointRobot, threshold: str | None, gain: float, cutoff_hz: float, rate_hz: float) -> Any:
    """The collision observer of the options (``None`` without ``--collision-threshold``), its thresholds one or
    one per joint, its gain below the rate."""
    from ..export.collision import GAIN_EXPECTED

    detection = collision_detection(threshold, gain, "none", cutoff_hz)
    if detection is not None and np.isfinite(rate_hz) and rate_hz > 0.0 and not gain / rate_hz < 1.0:
        raise DesignError("--collision-gain", GAIN_EXPECTED.format(rate_hz=rate_hz), repr(gain))
    count = len(np.atleast_1d(detection.threshold)) if detection is not None else 1
    if count not in (1, robot.n):
        raise DesignError("--collision-threshold", f"one threshold or {robot.n} [N m], one per joint "
                          f"({', '.join(robot.joints)})", f"{count} values")  # fmt: skip
    return detection


def _agrees(check: Any) -> bool:
    """No collision observer, or one that agrees with the Python observer to :data:`AGREEMENT`."""
    return check is None or check.collision is None or check.collision.passed(AGREEMENT)


def _collision_line(c: Any) -> None:
    """What the collision observer's check found (nothing without the observer)."""
    if c is not None:
        typer.echo(f"collision observer: fj_collision_update against the Python observer on {c.samples} calls, "
                   f"largest relative difference {c.estimate:.2g}; detections "
                   + ("equal" if c.detection else "NOT equal") + f" ({c.detected} sequences detected); non-finite "
                   "inputs " + ("rejected as documented" if c.nonfinite else "NOT rejected as documented"))


def _impedance(robot: FlexibleJointRobot, imp: Any, gains_file: str, output: str, rate_hz: float,
               observer_bandwidth_hz: float, samples: int, cc: str | None, as_json: bool,
               detection: Any) -> None:  # fmt: skip
    """``export-c`` of an impedance controller: written, compiled and checked in a temporary folder (the folder
    appears only when it compiled), then reported; exit 1 when the C and the Python law disagree."""
    from ..export import CompiledImpedance, CompilerError, export_impedance_c
    from ..export.check_impedance import check_impedance_export
    from ..export.compiled import CFLAGS

    check = None
    with output_folder(output, "--output") as tmp:
        written = export_impedance_c(robot, imp, tmp, rate_hz=rate_hz, observer_bandwidth_hz=observer_bandwidth_hz,
                                     name=Path(gains_file).name, collision=detection)  # fmt: skip
        if samples and cc is not None:
            try:
                check = check_impedance_export(robot, CompiledImpedance(tmp), samples=samples)
            except CompilerError as exc:
                raise typer.Exit(fail(str(exc))) from None
    d = Path(output)
    info: dict[str, Any] = {
        "directory": str(d), "files": [str(d / p.name) for p in (written.header, written.source, written.manifest)],
        "FJ_N": written.n, "kind": written.kind, "model": robot.name, "model_fingerprint": written.model_fingerprint,
        "impedance_sha256": written.impedance_sha256,
        "check": None if check is None else {"compiler": cc, "flags": list(CFLAGS), **check.to_dict()},
    }  # fmt: skip
    if as_json:
        print_json(info)
    else:
        typer.echo(f"{robot.name}: {written.header.name}, {written.source.name} (and {written.manifest.name}) written "
                   f"to {d}/ ({written.kind.replace('_', ' ')}, FJ_N {written.n}, model fingerprint "
                   f"{written.model_fingerprint}, controller sha256 {written.impedance_sha256[:16]}...)")  # fmt: skip
        if check is None:
            typer.echo(f"not compiled: {'--samples 0' if not samples else 'no C compiler on the path (set CC)'}")
        else:
            typer.echo(
                f"compiled with {Path(str(cc)).name} {' '.join(CFLAGS)}; against the Python law on {samples} random "
                f"inputs, largest relative difference: fj_impedance_command {check.command:.2g} ({check.clipped:.0%} "
                f"of them clipped), fj_impedance_observer_command {check.observer_command:.2g}, q_bar "
                f"{check.q_bar:.2g}; non-finite inputs "
                + ("rejected as documented" if check.nonfinite else "NOT rejected as documented")
            )
            _collision_line(check.collision)
    if check is not None and not (check.nonfinite and check.largest() <= AGREEMENT and _agrees(check)):
        raise typer.Exit(fail("the compiled C code does not agree with the Python impedance law to 1e-12"))
