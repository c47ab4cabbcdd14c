"""The ``flexjoint`` command line: parses, calls the public API, prints or writes.

Errors reach the user as one line on stderr and exit code 2 (``--debug`` shows
the traceback instead).
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from ._json import jsonable
from ._output import check_output, json_text, output_folder, safe_name, write_text
from ._version import __version__
from .design.budget import DAMPING_FLOOR, DEFAULT_COMMAND_BUDGET, budget_design
from .design.command_noise import command_noise
from .design.gains import Gains, load_gains
from .design.state_feedback import design_mimo, design_siso
from .errors import DesignError, FlexJointError, ValidationError
from .model.io import available_models, load_model
from .reports.actuators import command_peaks, saturation_check
from .reports.text import certificate_text, design_text, model_summary, model_text
from .simulation.scenario import SCENARIOS
from .simulation.simulate import DEFAULT_COMPENSATION
from .stability.certificate import certify
from .stability.certified import certified_design
from .stability.linear import least_damped

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    # plain help: rich markup would read the units "[rad/s]", "[s^2]" of the option help as style tags and drop them
    rich_markup_mode=None,
    help="Model, design, certify and simulate controllers for flexible-joint robots.\n\n"
    "Example: flexjoint show testbed-45",
)

_state = {"debug": False}

#: The model argument every command takes.
ModelArg = Annotated[str, typer.Argument(help="A built-in model name or a model file (YAML).")]
#: The gains file of the commands that run a design.
GainsOption = Annotated[str, typer.Option("--gains", help="Gains JSON file (from flexjoint design -o).")]
#: Refuse gains (or C code) made for another model.
StrictOption = Annotated[
    bool, typer.Option("--strict", help="Refuse gains designed for another model (default: a warning).")
]
#: The same for a command that simulates: also exit 3 when a run looks unstable or overdriven.
SimulateStrictOption = Annotated[
    bool,
    typer.Option(
        "--strict",
        help="Refuse gains designed for another model (default: a warning); exit with code 3 when a run looks "
        "unstable (a motor at its torque limit in more than 5 % of the periods, a joint running away).",
    ),
]


def _print_json(data: Any) -> None:
    typer.echo(json.dumps(data, indent=2))


def _print_version(value: bool) -> None:
    # eager: it must run before click asks for the missing command
    if value:
        typer.echo(f"flexjoint {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks instead of one-line errors.")] = False,
    version: Annotated[
        bool,
        typer.Option("--version", help="Print the version and exit.", callback=_print_version, is_eager=True),
    ] = False,
) -> None:
    _state["debug"] = debug


@app.command("models")
def models_cmd(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """List the built-in models.

    Example: flexjoint models --json
    """
    rows = []
    for name in available_models():
        r = load_model(name)
        rows.append({"name": name, "joints": list(r.joints), "description": r.description})
    if as_json:
        _print_json(rows)
        return
    for row in rows:
        typer.echo(f"{row['name']:<16} {len(row['joints'])} joints  {row['description']}")


@app.command("show")
def show_cmd(
    model: ModelArg,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Print a model in link and motor coordinates with its open-loop modal frequencies.

    Example: flexjoint show testbed-45
    """
    robot = load_model(model)
    if as_json:
        _print_json(model_summary(robot))
    else:
        typer.echo(model_text(robot))


@app.command("export-mjcf")
def export_mjcf_cmd(
    model: ModelArg,
    output: Annotated[str, typer.Option("-o", "--output", help="MJCF file to write.")] = "robot.xml",
    rate_hz: Annotated[float, typer.Option("--rate-hz", help="MuJoCo time step as a rate [Hz].")] = 3000.0,
    integrator: Annotated[
        str, typer.Option("--integrator", help="RK4, implicitfast, implicit or Euler (MuJoCo's names).")
    ] = "RK4",
    no_friction: Annotated[bool, typer.Option("--no-friction", help="Leave out the motor friction.")] = False,
) -> None:
    """Write a URDF robot as a MuJoCo model: links, rotors, elastic joints as tendons (docs/mujoco.md).

    Example: flexjoint export-mjcf medical-7dof -o arm.xml
    """
    from .errors import ValidationError
    from .model.mjcf import to_mjcf

    check_output(output, "--output")
    robot = load_model(model)
    if not (rate_hz > 0.0 and rate_hz < float("inf")):
        raise ValidationError("--rate-hz", "a positive rate [Hz]", repr(rate_hz))
    text = to_mjcf(robot, timestep=1.0 / rate_hz, integrator=integrator, friction=not no_friction)
    write_text(output, text)
    typer.echo(f"{robot.name}: MJCF ({integrator}, time step {1.0 / rate_hz:.4g} s) written to {output}")


def _exported(directory: Path, robot: Any, gains: Gains) -> Any:
    """The :class:`~flexjoint.export.c_code.ExportedController` record of an export moved to ``directory``."""
    from .export.c_code import HEADER, MANIFEST, SOURCE, ExportedController, gains_hash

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
    strict: StrictOption = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print what was written and checked as JSON.")] = False,
) -> None:
    """Write the controller as self-contained C99 for the real-time computer (docs/export-c.md).

    Compiles it with cc -std=c99 -O2 -Wall -Wextra -Werror -pedantic and compares it with the Python
    controller on random inputs (when a C compiler is on the path).

    Example: flexjoint design medical-7dof -o g.json && flexjoint export-c medical-7dof --gains g.json -o rt
    """
    from .errors import ValidationError
    from .export import CompiledController, CompilerError, export_c
    from .export.check import check_export
    from .export.compiled import CFLAGS, compiler

    check_output(output, "--output", "folder")
    robot = load_model(model)
    gains = _gains_for(robot, gains_file, strict)
    if not 0 <= samples <= 10**6:
        raise ValidationError("--samples", "a number of inputs from 0 to 1000000", repr(samples))
    cc = compiler()
    check = None
    # written, compiled and checked in a temporary folder: the folder appears only when all of it passed
    with output_folder(output, "--output") as tmp:
        export_c(robot, gains, tmp, rate_hz=rate_hz, observer_bandwidth_hz=observer_bandwidth_hz,
                 gains_name=Path(gains_file).name)  # fmt: skip
        if samples and cc is not None:
            try:
                check = check_export(robot, CompiledController(tmp), samples=samples)
            except CompilerError as exc:
                raise typer.Exit(_fail(str(exc))) from None
    written = _exported(Path(output), robot, gains)
    info: dict[str, Any] = {
        "directory": str(written.directory), "files": [str(written.header), str(written.source),
        str(written.manifest)], "FJ_N": written.n, "model": robot.name,
        "model_fingerprint": written.model_fingerprint, "gains_sha256": written.gains_sha256, "check": None,
    }  # fmt: skip
    if check is not None:
        info["check"] = {"compiler": cc, "flags": list(CFLAGS), **check.to_dict()}
    if as_json:
        _print_json(info)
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
    if info["check"] is not None and not (info["check"]["nonfinite"] and max(
            info["check"][k] for k in ("set_reference", "motor_command", "set_reference_state")) <= 1e-12):
        raise typer.Exit(_fail("the compiled C code does not agree with the Python controller to 1e-12"))


def _fail(message: str) -> int:
    """A failure that is not bad input (our own code does not compile or agree): one line, exit code 1."""
    _error_line(message)
    return 1


def _error_line(message: str) -> None:
    """``flexjoint: error: <message>`` on stderr, one line always: a compiler's or a parser's message of several
    lines joined with " | ", NUL characters and runs of white space made one space."""
    lines = [" ".join(ln.split()) for ln in message.replace("\x00", " ").splitlines()]
    typer.echo(f"flexjoint: error: {' | '.join(ln for ln in lines if ln)}", err=True)


def _parse_poles(text: str) -> list[list[complex]]:
    """``"-10,-10,-20+5j,-20-5j; -50,-50,-60,-60"``: modes separated by ';', poles by ','."""
    out = []
    for chunk in text.split(";"):
        try:
            out.append([complex(p.strip().replace(" ", "")) for p in chunk.split(",") if p.strip()])
        except ValueError:
            raise DesignError(
                "--poles", "complex numbers such as -20+5j, separated by ',' and ';'", repr(chunk)
            ) from None
    return out


def _parse_floats(text: str, name: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise DesignError(name, "numbers separated by ','", repr(text)) from None


def _parse_configuration(robot: Any, text: str | None, option: str) -> Any:
    """A configuration [rad] from ``a,b,c,...`` in joint order, checked against the joint limits; None: None."""
    if text is None:
        return None
    values = _parse_floats(text, option)
    if len(values) != robot.n:
        raise DesignError(option, f"{robot.n} positions [rad], one per joint ({', '.join(robot.joints)})", repr(text))
    return robot.configuration(values, option)


def _gains_for(robot: Any, gains_file: str, strict: bool) -> Gains:
    """The gains file, checked against the model it was designed for: a warning, or refused with --strict."""
    gains = load_gains(gains_file, robot.n, robot.joints)
    other = gains.designed_for(robot)
    if other is not None:
        if strict:
            raise DesignError("--gains", f"gains designed for {robot.name!r} (--strict)", other)
        typer.echo(f"warning: --gains: {other}; --strict refuses them", err=True)
    return gains


QStartOption = Annotated[
    str | None,
    typer.Option(
        "--q-start",
        help="Start position [rad], one value per joint in joint order (','); default the model's home, else 0.",
    ),
]


def _design_from_options(
    model: str,
    method: str,
    poles: str | None,
    bandwidth_hz: str | None,
    damping: str | None,
    lqr_q: str | None,
    lqr_r: float | None,
    lambda_j: float | None,
    certified: bool = False,
    margin: float = 0.05,
    command_budget: float = DEFAULT_COMMAND_BUDGET,
    coupled: bool = False,
    scenario: str | None = None,
) -> tuple[Any, Gains, list[str]]:
    """The robot, the gains and what the design says about itself (lines to print)."""
    robot = load_model(model)
    if method not in ("mimo", "siso"):
        raise DesignError("--method", "'mimo' or 'siso'", repr(method))
    if not (0.0 <= command_budget < 1.0):
        expected = "a share of the torque limit in [0, 1) (0 for none)"
        raise DesignError("--command-budget", expected, repr(command_budget))
    budget = None if command_budget == 0.0 else command_budget
    if scenario is not None and scenario != "none" and scenario not in SCENARIOS:
        raise DesignError("--scenario", f"one of {sorted(SCENARIOS)} or none", repr(scenario))
    per_mode = any(o is not None for o in (poles, bandwidth_hz, damping, lqr_q, lqr_r))
    if coupled and (method != "mimo" or certified):
        raise DesignError("--coupled", "the MIMO design without --certified", "--method siso or --certified")
    if certified:
        if per_mode or lambda_j is not None:
            raise DesignError("--certified", "no per-mode options (the search chooses them)", "options given")
        check = None if scenario == "none" else saturation_check(robot, scenario)
        best = certified_design(robot, method=method, margin=margin, command_budget=budget, accept=check)
        return robot, best.gains, []
    if not per_mode and not coupled and lambda_j is None:
        fit = budget_design(robot, method=method, command_budget=budget)
        assert fit.gains is not None  # budget_design raises otherwise
        notes = fit.changes(robot)
        if not fit.met and fit.noise is not None and budget is not None:
            worst = fit.worst_motor()
            where = "" if worst is None else f" (motor m{worst[0] + 1}: {100 * worst[1]:.1f} %)"
            notes.append(
                f"warning: the bandwidth rule cannot keep the predicted command noise within {100 * budget:.0f} % of "
                f"the torque limits{where}: lowering the damping to {DAMPING_FLOOR:g} and the speed no longer lowers it"
            )
        return robot, fit.gains, notes
    kwargs: dict[str, Any] = {"lambda_J": lambda_j}
    if poles is not None:
        kwargs["poles"] = _parse_poles(poles)
    if bandwidth_hz is not None:
        bw = _parse_floats(bandwidth_hz, "--bandwidth-hz")
        kwargs["bandwidth_hz"] = bw[0] if len(bw) == 1 else bw
    if damping is not None:
        z = _parse_floats(damping, "--damping")
        kwargs["damping_ratio"] = z[0] if len(z) == 1 else z
    if lqr_q is not None or lqr_r is not None:
        if lqr_q is None or lqr_r is None:
            raise DesignError("--lqr-q/--lqr-r", "both LQR weights", "only one of them")
        kwargs["lqr"] = {"Q": _parse_floats(lqr_q, "--lqr-q"), "R": lqr_r}
    if coupled:
        kwargs["coupled"] = True
    fn = design_mimo if method == "mimo" else design_siso
    return robot, fn(robot, **kwargs), []


@app.command("design")
def design_cmd(
    model: ModelArg,
    method: Annotated[str, typer.Option("--method", help="mimo (modal decoupling) or siso (per joint).")] = "mimo",
    poles: Annotated[
        str | None,
        typer.Option("--poles", help="Four poles [rad/s] per mode: ',' between poles, ';' between modes."),
    ] = None,
    bandwidth_hz: Annotated[
        str | None, typer.Option("--bandwidth-hz", help="Bandwidth rule [Hz]: one value, or one per mode (',').")
    ] = None,
    damping: Annotated[
        str | None, typer.Option("--damping", help="Damping ratio of the bandwidth rule (default 1).")
    ] = None,
    lqr_q: Annotated[str | None, typer.Option("--lqr-q", help="LQR state weights, 4 numbers (',').")] = None,
    lqr_r: Annotated[float | None, typer.Option("--lqr-r", help="LQR input weight.")] = None,
    lambda_j: Annotated[
        float | None, typer.Option("--lambda-j", help="Shaped inertia factor lambda_J [s^2] (eq. 22).")
    ] = None,
    certified: Annotated[
        bool, typer.Option("--certified", help="Search the fastest design whose stability certificate holds.")
    ] = False,
    margin: Annotated[float, typer.Option("--margin", help="Smallest certificate margin for --certified.")] = 0.05,
    command_budget: Annotated[
        float,
        typer.Option(
            "--command-budget",
            help="Largest predicted command noise per motor as a share of its torque limit, for the default "
            "rule and --certified (0 for none: the paper's rule as it is).",
        ),
    ] = DEFAULT_COMMAND_BUDGET,
    scenario: Annotated[
        str | None,
        typer.Option(
            "--scenario",
            help="Scenario of the simulated peak command (and of --certified's no-saturation test): step, "
            "trajectory, disturbance, point_to_point, or none; default trajectory for one joint group, "
            "point_to_point otherwise.",
        ),
    ] = None,
    coupled: Annotated[
        bool,
        typer.Option(
            "--coupled",
            help="Decouple all joints together with the full M(q) at q = 0 (inertial coupling between groups).",
        ),
    ] = False,
    output: Annotated[str | None, typer.Option("-o", "--output", help="Write the gains to this JSON file.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the gains as JSON.")] = False,
) -> None:
    """Design the MIMO controller (or the SISO baseline) and print the modes and gains.

    Without per-mode options the paper's bandwidth rule is fitted to the command budget: where a
    motor would command more sensor noise than the budget, the damping, then the bandwidth, of
    the modes driving it are lowered, and the output says which.

    Example: flexjoint design testbed-45 --method siso -o siso.json
    """
    if output is not None:
        check_output(output, "--output")
    robot, gains, notes = _design_from_options(
        model, method, poles, bandwidth_hz, damping, lqr_q, lqr_r, lambda_j, certified, margin, command_budget,
        coupled, scenario,
    )  # fmt: skip
    if output is not None:
        gains.save(output)
    facts = _actuator_facts(robot, gains, None, scenario)
    if as_json:
        _print_json({**gains.to_dict(), **facts.to_dict()})
    else:
        typer.echo(design_text(robot, gains))
        facts.echo(notes, command_budget or None, gains)
        if output is not None:
            typer.echo(f"\ngains written to {output}")


@app.command("certify")
def certify_cmd(
    model: ModelArg,
    gains_file: GainsOption,
    alpha: Annotated[
        float | None, typer.Option("--alpha", help="Lipschitz constant of gravity [N m/rad] (default: computed).")
    ] = None,
    scenario: Annotated[
        str | None,
        typer.Option(
            "--scenario",
            help="Scenario of the simulated peak command: step, trajectory, disturbance, point_to_point, or none; "
            "default trajectory for one joint group, point_to_point otherwise.",
        ),
    ] = None,
    reference: Annotated[
        str | None,
        typer.Option(
            "--reference",
            help="A reference CSV (t, q_d_<joint>): also check the loop linearised along it (tracking is not "
            "covered by the proof; the output says what the check does and does not show).",
        ),
    ] = None,
    q_d: Annotated[
        str | None,
        typer.Option(
            "--q-d",
            help="Desired position [rad] where the loop is linearised (and the noise predicted), one value per "
            "joint in joint order (','); default the model's home, else 0.",
        ),
    ] = None,
    strict: Annotated[
        bool,
        typer.Option("--strict", help="Exit with code 3 when not certified; refuse gains designed for another model."),
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Check the Lyapunov conditions of the paper for a model and gains, with margins.

    Example: flexjoint design testbed-45 -o g.json && flexjoint certify testbed-45 --gains g.json
    """
    robot = load_model(model)
    gains = _gains_for(robot, gains_file, strict)
    if scenario is not None and scenario != "none" and scenario not in SCENARIOS:
        raise DesignError("--scenario", f"one of {sorted(SCENARIOS)} or none", repr(scenario))
    along = None
    if reference is not None:
        from .simulation.reference import read_reference_csv
        from .stability.tracking import along_reference

        ref = read_reference_csv(reference, robot)
        along = along_reference(robot, gains, ref(np.linspace(ref.t_start, ref.t_end, 200)))
    cert = certify(robot, gains, alpha=alpha, q_d=_parse_configuration(robot, q_d, "--q-d"))
    facts = _actuator_facts(robot, gains, cert.q_d, scenario)
    if as_json:
        _print_json(
            {**cert.to_dict(), **facts.to_dict(), "along_reference": None if along is None else along.to_dict()}
        )
    else:
        typer.echo(certificate_text(robot, cert))
        facts.echo([], DEFAULT_COMMAND_BUDGET, gains)
        if along is not None:
            typer.echo("")
            for line in along.sentences():
                typer.echo(line)
    if strict and not cert.certified:
        raise typer.Exit(3)


@dataclass
class _ActuatorFacts:
    """What design and certify say beside the poles: predicted noise, least-damped modes, simulated peaks."""

    noise: Any
    damped: list[Any]
    peaks: Any
    peak_note: str | None

    def to_dict(self) -> dict[str, Any]:
        return {
            "command_noise": self.noise.to_dict(),
            "least_damped": [d.to_dict() for d in self.damped],
            "command_peaks": None if self.peaks is None else self.peaks.to_dict(),
        }

    def echo(self, notes: list[str], budget: float | None, gains: Gains) -> None:
        typer.echo("")
        typer.echo(self.noise.text())
        for line in notes:
            typer.echo(line)
        _warn_budget(self.noise, budget)
        _say_damping(self.damped, gains)
        if self.peaks is not None:
            typer.echo("")
            typer.echo(self.peaks.text())
            for k in self.peaks.saturated():
                typer.echo(
                    f"warning: motor m{k + 1} is clipped at its torque limit in {self.peaks.saturation_pct[k]:.2f} % "
                    f"of the periods of {self.peaks.scenario}: the certificate assumes no saturation"
                )
        elif self.peak_note:
            typer.echo(f"peak command: {self.peak_note}")


def _actuator_facts(robot: Any, gains: Gains, q_d: Any, scenario: str | None) -> _ActuatorFacts:
    noise = command_noise(robot, gains, q_d=q_d)
    damped = least_damped(robot, gains, q_d)
    peaks, note = None, None
    if scenario == "none":
        note = "not simulated (--scenario none)"
    elif not noise.stable:
        note = "not simulated: the loop sampled at 3000 Hz is unstable"
    else:
        try:
            peaks = command_peaks(robot, gains, scenario)
        except FlexJointError as exc:
            if scenario is not None:
                raise
            note = f"not simulated: {exc}"
    return _ActuatorFacts(noise, damped, peaks, note)


def _warn_budget(noise: Any, budget: float | None) -> None:
    frac = noise.fraction_of_limit()
    if frac is None or budget is None:
        return
    for k, f in enumerate(frac):
        if f > budget:
            typer.echo(
                f"warning: motor m{k + 1}: predicted command noise {100 * f:.1f} % of its torque limit "
                f"(budget {100 * budget:.0f} %): the sensors' noise reaches the motor through the "
                "position, torque and torque-rate feedback; the default rule and --certified fit the budget"
            )


def _say_damping(damped: list[Any], gains: Gains) -> None:
    if len(gains.groups) > 1:
        why = (
            "the per-group design takes each group's block of M and does not see the inertial coupling between "
            "groups (--coupled designs with the full M at one configuration)"
        )
    else:
        why = "gravity, the non-proportional damping, the placed poles and M(q) away from the design leave it so"
    fitted = gains.design.get("fitted_modes") or []
    if not isinstance(fitted, list):  # the design record of a hand-edited file: say nothing rather than guess
        fitted = []
    if fitted:
        why += f"; the command budget lowered the damping or speed of mode(s) {', '.join(map(str, fitted))}"
    for d in damped:
        typer.echo(d.sentence())
        if d.poorly_damped:
            typer.echo(
                f"warning: a mode at {d.frequency_hz:.3g} Hz is damped only {d.damping_ratio:.2f} at {d.where}: {why}"
            )


def _warn_health(results: dict[str, Any], strict: bool) -> None:
    """A warning on stderr per sign of an unstable or overdriven run (:mod:`flexjoint.simulation.health`);
    exit code 3 after them with ``strict``."""
    flagged = False
    for label, res in results.items():
        for line in res.warnings:
            flagged = True
            typer.echo(f"flexjoint: warning: {label + ': ' if label else ''}{line}", err=True)
    if strict and flagged:
        raise typer.Exit(3)


def _progress(msg: str) -> None:
    typer.echo(f"flexjoint: {msg} ...", err=True)


def _metrics_table(rows: list[dict[str, Any]], key: str = "joint") -> str:
    from .reports.metrics import METRICS, MOTOR_METRICS

    names = METRICS if key == "joint" else MOTOR_METRICS
    heads = [key] + [f"{k.rsplit('_', 1)[0]} [{u}]" for k, u in names.items()]
    body = [[str(r[key])] + ["-" if r[k] is None else f"{r[k]:.4g}" for k in names] for r in rows]
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(heads)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(heads, widths, strict=True))]
    lines += ["  ".join(v.rjust(w) for v, w in zip(b, widths, strict=True)) for b in body]
    return "\n".join(lines)


@app.command("simulate")
def simulate_cmd(
    model: ModelArg,
    gains_file: Annotated[
        str | None,
        typer.Option("--gains", help="Gains JSON file (from flexjoint design -o); not needed with --controller."),
    ] = None,
    scenario: Annotated[
        str, typer.Option("--scenario", help="step, trajectory, disturbance or point_to_point.")
    ] = "step",
    duration: Annotated[float | None, typer.Option("--duration", help="Simulated time [s].")] = None,
    compensation: Annotated[
        str, typer.Option("--compensation", help="Friction compensation: none, exact or observer.")
    ] = DEFAULT_COMPENSATION,
    no_friction: Annotated[bool, typer.Option("--no-friction", help="Simulate without motor friction.")] = False,
    ideal_sensors: Annotated[
        bool, typer.Option("--ideal-sensors", help="No quantisation or noise; exact derivatives.")
    ] = False,
    rate_hz: Annotated[
        float | None,
        typer.Option("--rate-hz", help="Controller rate [Hz] (default 3000, or the rate --controller was made for)."),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the sensor noise.")] = 0,
    output: Annotated[
        str | None, typer.Option("-o", "--output", help="Folder for result.npz, result.csv, metrics.json, plots.")
    ] = None,
    q_start: QStartOption = None,
    strict: SimulateStrictOption = False,
    feedforward: Annotated[
        bool,
        typer.Option(
            "--feedforward",
            help="Track with the feed-forward of the elastic joints (a smooth reference: trajectory, "
            "point_to_point or --reference); without it, the regulator on the same reference.",
        ),
    ] = False,
    reference: Annotated[
        str | None,
        typer.Option(
            "--reference",
            help="A planner's reference CSV (columns t and q_d_<joint> for every joint) instead of --scenario.",
        ),
    ] = None,
    integration: Annotated[
        str | None,
        typer.Option(
            "--integration",
            help="URDF robots: fast (default: compiled rigid body, held per period), exact (evaluated at every "
            "integrator stage) or per-period (Pinocchio from Python, the fallback).",
        ),
    ] = None,
    controller: Annotated[
        str | None,
        typer.Option(
            "--controller",
            help="Software in the loop: a folder from flexjoint export-c, compiled with cc and run in place of "
            "the Python controller (its gains, rate and observer bandwidth).",
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the metrics as JSON.")] = False,
) -> None:
    """Simulate the closed loop as it runs on the robot and print per-joint metrics.

    Example: flexjoint design testbed-45 -o g.json && flexjoint simulate testbed-45 --gains g.json -o run
    (tracking: flexjoint simulate testbed-45 --gains g.json --scenario trajectory --feedforward;
    the exported C code: flexjoint export-c testbed-45 --gains g.json -o rt && flexjoint simulate testbed-45
    --controller rt)
    """
    from .model.sensors import Sensors
    from .reports.metrics import metrics, motor_metrics
    from .simulation.scenario import make_scenario, smooth_scenario
    from .simulation.simulate import check_simulation_options, simulate

    if output is not None:
        check_output(output, "--output", "folder")
    robot = load_model(model)
    compiled = None
    if controller is not None:
        from .export import CompiledController

        compiled = CompiledController(controller)
        other = compiled.designed_for(robot)
        if other is not None:
            if strict:
                raise DesignError("--controller", f"C code made for {robot.name!r} (--strict)", other)
            typer.echo(f"warning: --controller: {other}; --strict refuses it", err=True)
        gains = compiled.gains if gains_file is None else _gains_for(robot, gains_file, strict)
    elif gains_file is None:
        raise DesignError("--gains", "a gains JSON file (or --controller DIR)", "neither")
    else:
        gains = _gains_for(robot, gains_file, strict)
    rate_hz = rate_hz if rate_hz is not None else (3000.0 if compiled is None else compiled.rate_hz)
    kwargs: dict[str, Any] = {} if duration is None else {"duration": duration}
    start = _parse_configuration(robot, q_start, "--q-start")
    if reference is not None:
        from .simulation.reference import read_reference_csv
        from .simulation.scenario import Scenario

        sc = Scenario.from_reference(robot, read_reference_csv(reference, robot), duration=duration, q_start=start)
    else:
        if start is not None:
            kwargs["q_start"] = start
        sc = (
            smooth_scenario(scenario, robot, "--feedforward", **kwargs)
            if feedforward
            else make_scenario(scenario, robot, **kwargs)
        )
    # before any progress line: the options, and the run's size
    check_simulation_options(compensation=compensation, rate_hz=rate_hz, seed=seed, duration=sc.duration, n=robot.n)
    if not as_json:
        _progress(f"simulating {sc.name} for {sc.duration:.3g} s at {rate_hz:.0f} Hz")
    res = simulate(
        robot, gains, sc, rate_hz=rate_hz, friction=not no_friction, compensation=compensation,
        sensors=Sensors.ideal() if ideal_sensors else None, seed=seed, feedforward=feedforward,
        progress=None if as_json else (lambda done, total: _progress(f"{done:.0f} of {total:.0f} s simulated")),
        controller=compiled, integration=integration,
        observer_bandwidth_hz=20.0 if compiled is None else compiled.observer_bandwidth_hz,
    )  # fmt: skip
    rows = metrics(res)
    motors = motor_metrics(res)
    if output is not None:
        from .reports.plots import plot_commands, plot_errors, plot_torques

        with output_folder(output, "--output") as out:  # every file, or none
            res.save_npz(out / "result.npz")
            res.save_csv(out / "result.csv")
            (out / "metrics.json").write_text(json_text(rows, "metrics"), encoding="utf-8")
            (out / "motors.json").write_text(json_text(motors, "motor metrics"), encoding="utf-8")
            plot_torques({gains.method.upper(): res}, out / "torques.png")
            plot_commands({gains.method.upper(): res}, out / "commands.png")
            plot_errors({gains.method.upper(): res}, out / "errors.png")
    if as_json:
        _print_json({"metrics": rows, "motors": motors, "health": res.metadata["health"], "output": output})
    else:
        typer.echo(_metrics_table(rows))
        typer.echo("")
        typer.echo(_metrics_table(motors, "motor"))
        if output is not None:
            typer.echo(f"\nresult, metrics and figures written to {output}/")
    _warn_health({"": res}, strict)


@app.command("compare")
def compare_cmd(
    model: ModelArg,
    output: Annotated[str, typer.Option("-o", "--output", help="Folder for the report.")] = "compare-report",
    scenario: Annotated[
        str | None,
        typer.Option(
            "--scenario",
            help="step, trajectory, disturbance or point_to_point (default: trajectory for one joint group, "
            "point_to_point through the workspace for a whole robot).",
        ),
    ] = None,
    spec: Annotated[
        str | None,
        typer.Option(
            "--spec",
            help="group (every mode/joint of a group at factor x its slowest mode) or natural (every mode/joint "
            "at factor x its own natural frequency); default group for one joint group, natural otherwise.",
        ),
    ] = None,
    factor: Annotated[
        float | None, typer.Option("--factor", help="The spec's factor (default 1.5 for group, 1 for natural).")
    ] = None,
    bandwidth_hz: Annotated[
        float | None,
        typer.Option("--bandwidth-hz", help="One bandwidth [Hz] for every mode and joint instead of --spec."),
    ] = None,
    damping: Annotated[float, typer.Option("--damping", help="Common damping ratio.")] = 1.0,
    duration: Annotated[float | None, typer.Option("--duration", help="Simulated time [s].")] = None,
    compensation: Annotated[
        str, typer.Option("--compensation", help="Friction compensation: none, exact or observer.")
    ] = DEFAULT_COMPENSATION,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the sensor noise.")] = 0,
    no_certified: Annotated[
        bool, typer.Option("--no-certified", help="Leave out the fastest certified MIMO design.")
    ] = False,
    command_budget: Annotated[
        float,
        typer.Option(
            "--command-budget",
            help="Fit both designs to this largest predicted command noise per motor, as a share of its torque "
            "limit (0 for the specification as it is).",
        ),
    ] = DEFAULT_COMMAND_BUDGET,
    q_start: QStartOption = None,
    feedforward: Annotated[
        bool,
        typer.Option(
            "--feedforward",
            help="Also run every controller with the feed-forward on the same smooth reference, side by side.",
        ),
    ] = False,
    reference: Annotated[
        str | None,
        typer.Option("--reference", help="A planner's reference CSV (t, q_d_<joint>) instead of --scenario."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print verdicts and metrics as JSON.")] = False,
) -> None:
    """SISO vs MIMO to one specification: design, certify, simulate, report (the paper's Figs. 5-6).

    Example: flexjoint compare testbed-45 -o report   (or: flexjoint compare medical-7dof --spec natural)
    """
    from .reports.compare import FF_SUFFIX, compare
    from .simulation.reference import read_reference_csv

    check_output(output, "--output", "folder")
    robot = load_model(model)
    if not (0.0 <= command_budget < 1.0):
        expected = "a share of the torque limit in [0, 1) (0 for none)"
        raise DesignError("--command-budget", expected, repr(command_budget))
    cmp = compare(
        robot, scenario=scenario, spec=spec, factor=factor, bandwidth_hz=bandwidth_hz, damping=damping,
        duration=duration, compensation=compensation, seed=seed, certified=not no_certified,
        command_budget=command_budget or None, q_start=_parse_configuration(robot, q_start, "--q-start"),
        feedforward=feedforward, reference=None if reference is None else read_reference_csv(reference, robot),
        progress=None if as_json else _progress,
    )  # fmt: skip
    if not as_json:
        _progress("writing the report")
    report = cmp.write_report(output)
    _warn_health(cmp.results, strict=False)
    if as_json:
        _print_json({**cmp.to_dict(), "report": str(report)})
        return
    used = cmp.settings
    typer.echo(
        f"{robot.name}: SISO vs MIMO, {cmp.describe_spec()}, damping {used['damping']:.3g}; "
        f"scenario {used['scenario']['name']} ({used['scenario']['duration']:.3g} s)"
    )
    for label, c in cmp.certificates.items():
        typer.echo(f"  {label}: {c.verdict}")
    for note in used.get("notes", []):
        typer.echo(f"note: {note}")
    typer.echo(cmp.table())
    typer.echo("")
    typer.echo(cmp.motor_table())
    if feedforward:
        typer.echo("\ntracking, largest RMS position error [rad]: regulator -> with feed-forward")
        for label in [k for k in cmp.results if not k.endswith(FF_SUFFIX)]:
            a, b = cmp.largest_rms_error(label), cmp.largest_rms_error(label + FF_SUFFIX)
            typer.echo(f"  {label}: {a:.4g} -> {b:.4g} ({a / b:.3g} times lower)")
    typer.echo("\nthe paper's claims (MIMO against SISO):")
    for claim in cmp.claims:
        typer.echo(f"  {claim.sentence()}")
    typer.echo(f"\nreport: {report}")


@app.command("robustness")
def robustness_cmd(
    model: ModelArg,
    gains_file: GainsOption,
    uncertainty_file: Annotated[
        str, typer.Option("--uncertainty", help="Uncertainty YAML: factor distributions (docs/robustness.md).")
    ],
    samples: Annotated[int, typer.Option("--samples", help="Number of perturbed plants.")] = 1000,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the draws (with the sample index).")] = 0,
    workers: Annotated[
        int | None,
        typer.Option("--workers", help="Worker processes of a local Dask cluster (default: one per core; 1: serial)."),
    ] = None,
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Address of an existing Dask scheduler, tcp://HOST:PORT.")
    ] = None,
    batch_size: Annotated[int | None, typer.Option("--batch-size", help="Samples per task.")] = None,
    threads: Annotated[
        int | None,
        typer.Option("--threads", help="Threads per worker for a task's simulations, side by side (default: one "
                     "per core with --workers 1, else 1)."),
    ] = None,
    scenario: Annotated[
        str | None,
        typer.Option("--scenario", help="Also simulate this scenario on every plant (step, trajectory, ...)."),
    ] = None,
    duration: Annotated[float | None, typer.Option("--duration", help="The scenario's duration [s].")] = None,
    output: Annotated[
        str | None, typer.Option("-o", "--output", help="Folder for samples.csv/.npz, summary.json, figures.")
    ] = None,
    strict: StrictOption = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
) -> None:
    """Monte Carlo robustness: which share of plausible robots the controller keeps stable, and how well.

    Example: flexjoint robustness testbed-45 --gains g.json --uncertainty u.yaml --samples 2000 -o rob
    """
    from .model.uncertainty import load_uncertainty
    from .robustness import robustness

    if output is not None:
        check_output(output, "--output", "folder")
    robot = load_model(model)
    gains = _gains_for(robot, gains_file, strict)
    unc = load_uncertainty(uncertainty_file)
    last = [0.0]

    def report(done: int, total: int) -> None:
        now = time.monotonic()
        if not as_json and (now - last[0] >= 1.0 or done == total):
            last[0] = now
            _progress(f"{done} of {total} samples")

    res = robustness(
        robot, gains, unc, samples, seed=seed, scenario=scenario, duration=duration, workers=workers,
        scheduler=scheduler, batch_size=batch_size, threads=threads, progress=report,
    )  # fmt: skip
    summary = res.to_dict()
    if output is not None:
        res.save(output)
    if as_json:
        _print_json(summary)
        return
    run = res.run
    typer.echo(
        f"{robot.name}, {gains.method.upper()} gains, {summary['samples']} samples "
        f"({run['engine']}, {run['workers']} worker(s) x {run['threads']} thread(s), {run['samples_per_s']:.0f} "
        "samples/s)"
    )
    typer.echo(
        f"  locally stable: {summary['fraction_locally_stable']:.1%} "
        f"(+- {summary['standard_error_locally_stable']:.1%});"
        f" extended certified: {summary['fraction_extended_certified']:.1%}"
    )
    dr = summary["decay_rate"]
    typer.echo(f"  decay rate [1/s]: p01 {dr['p01']:.3g}, p05 {dr['p05']:.3g}, p50 {dr['p50']:.3g}")
    w = summary["worst"]
    typer.echo(f"  worst: sample {w['sample']}, decay rate {w['decay_rate']:.3g} 1/s, factors "
               + ", ".join(f"{k} {v:.3g}" for k, v in w["factors"].items()))  # fmt: skip
    typer.echo("  sensitivity (Spearman rank correlation with the decay rate):")
    for s in summary["sensitivity"]:
        typer.echo(f"    {s['factor']:<28} {s['spearman_decay_rate']:+.2f}")
    for name, q in summary.get("metrics", {}).items():
        if q["p50"] is None:
            typer.echo(f"  {name} [{q['unit']}]: not defined by any sample's run")
            continue
        typer.echo(f"  {name} [{q['unit']}]: p50 {q['p50']:.3g}, p95 {q['p95']:.3g}, p99 {q['p99']:.3g}")
    if summary["redrawn"]:
        typer.echo(f"  {summary['redrawn']} normal draws were non-positive and redrawn")
    if output is not None:
        typer.echo(f"samples, summary and figures written to {output}/")


@app.command("excite")
def excite_cmd(
    model: ModelArg,
    output: Annotated[str, typer.Option("-o", "--output", help="Excitation CSV to write.")] = "excitation.csv",
    band_hz: Annotated[str | None, typer.Option("--band-hz", help="Band f_low,f_high [Hz] (default 0.5,40).")] = None,
    peak_current: Annotated[
        float | None, typer.Option("--peak-current", help="Peak current [A] (default: 40 % of the torque limit).")
    ] = None,
    duration: Annotated[float | None, typer.Option("--duration", help="Length [s] (default 20).")] = None,
    rate_hz: Annotated[float | None, typer.Option("--rate-hz", help="Sample rate [Hz] (default 2000).")] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the phases.")] = 0,
    advice: Annotated[
        str | None,
        typer.Option(
            "--advice",
            help="identification.json of flexjoint identify: its advised band, peak, duration and rate "
            "(the options above still win).",
        ),
    ] = None,
) -> None:
    """Write a random-phase multisine current per motor for a test-bed experiment.

    Example: flexjoint excite testbed-45 -o excitation.csv --band-hz 0.5,40
    """
    from .identification.excitation import multisine, write_excitation

    check_output(output, "--output")
    robot = load_model(model)
    settings: dict[str, Any] = {"band_hz": (0.5, 40.0), "peak_current": None, "duration": 20.0, "rate_hz": 2000.0}
    if advice is not None:
        settings.update(_read_advice(advice))
    if band_hz is not None:
        band = _parse_floats(band_hz, "--band-hz")
        if len(band) != 2:
            raise DesignError("--band-hz", "two frequencies f_low,f_high", repr(band_hz))
        settings["band_hz"] = (band[0], band[1])
    for key, value in (("peak_current", peak_current), ("duration", duration), ("rate_hz", rate_hz)):
        if value is not None:
            settings[key] = value
    t, cur = multisine(robot, seed=seed, **settings)
    lo, hi = settings["band_hz"]
    typer.echo(f"{t.size} samples at {settings['rate_hz']:g} Hz, {lo:g}-{hi:g} Hz, peak {abs(cur).max():.3g} A: "
               f"{write_excitation(output, t, cur)}")  # fmt: skip


def _read_advice(path: str) -> dict[str, Any]:
    """The advised settings of multisine from identify's JSON (``advice``), checked."""
    from ._input import read_json

    data = read_json(path, "--advice")
    adv = data.get("advice", "missing") if isinstance(data, dict) else "missing"
    if adv is None:
        raise DesignError("--advice", "an identification whose advice is not empty (every parameter was well "
                          "excited: nothing to advise)", f"{path}: advice null")  # fmt: skip
    if not isinstance(adv, dict):
        raise DesignError("--advice", "the identification.json of flexjoint identify, with an 'advice' entry", path)
    try:
        band = [float(v) for v in adv["band_hz"]]
        out = {"band_hz": (band[0], band[1]), "peak_current": float(adv["peak_current"]),
               "duration": float(adv["duration_s"]), "rate_hz": float(adv["rate_hz"])}  # fmt: skip
    except (KeyError, TypeError, ValueError, IndexError):
        raise DesignError("--advice", "advice with band_hz [f_low, f_high], peak_current, duration_s and rate_hz "
                          "numbers", path) from None  # fmt: skip
    return out


@app.command("simulate-experiment")
def simulate_experiment_cmd(
    model: ModelArg,
    excitation: Annotated[str, typer.Option("--excitation", help="Excitation CSV (from flexjoint excite).")],
    output: Annotated[str, typer.Option("-o", "--output", help="Measurement CSV to write.")] = "measurements.csv",
    seed: Annotated[int, typer.Option("--seed", help="Seed of the sensor noise.")] = 0,
    offset: Annotated[
        list[str] | None,
        typer.Option("--offset", help="A torque-sensor offset COLUMN=N_m, such as tau_1=0.3; repeat for more "
                     "(over the model file's measurement section)."),
    ] = None,
    delay: Annotated[
        list[str] | None,
        typer.Option("--delay", help="A signal delay COLUMN=SECONDS against the current, such as tau_2=0.001 "
                     "(columns theta_m_k, tau_j, q_j); repeat for more."),
    ] = None,
) -> None:  # fmt: skip
    """Synthetic test-bed measurements: the model under the excitation, with sensor noise and quantisation,
    and the torque-sensor offsets and signal delays of its measurement chain.

    Example: flexjoint simulate-experiment testbed-45 --excitation excitation.csv --offset tau_1=0.3 --delay tau_2=0.001
    """
    from .identification.excitation import read_excitation, simulate_experiment
    from .model.measurement import MeasurementChain

    check_output(output, "--output")
    robot = load_model(model)
    t, cur = read_excitation(excitation, robot.n)
    chain = robot.measurement
    offsets = {**chain.offsets, **_parse_assignments(offset, "--offset")}
    delays = {**chain.delays_s, **_parse_assignments(delay, "--delay")}
    try:
        chain = MeasurementChain.create(robot.n, offsets, delays, where="")
    except ValidationError as exc:  # ".offsets.tau_9" -> "--offset tau_9"
        option, _, column = exc.name.lstrip(".").partition(".")
        raise DesignError(f"--{'offset' if option == 'offsets' else 'delay'} {column}".rstrip(), exc.expected,
                          exc.got) from None  # fmt: skip
    m = simulate_experiment(robot, t, cur, seed=seed, measurement=chain)
    m.write_csv(output)
    extra = "".join(f", {k} {v:+g} N m" for k, v in chain.offsets.items())
    extra += "".join(f", {k} {1e3 * abs(v):g} ms {'late' if v > 0 else 'early'}" for k, v in chain.delays_s.items())
    typer.echo(f"{t.size} samples of t, current, theta_m, tau, q written to {output}{extra}")


def _parse_assignments(items: list[str] | None, option: str) -> dict[str, float]:
    """``["tau_1=0.3", ...]`` -> ``{"tau_1": 0.3}``; the column names are checked by the caller."""
    out: dict[str, float] = {}
    for item in items or []:
        key, eq, value = item.partition("=")
        try:
            if not eq or not key.strip():
                raise ValueError
            out[key.strip()] = float(value)
        except ValueError:
            raise DesignError(option, "COLUMN=VALUE, such as tau_1=0.3", repr(item)) from None
    return out


def _write_identification(
    out: Path, final: Path, data: str, robot: Any, meas: Any, idn: Any, val: Any, save_model: Any, plot_validation: Any
) -> dict[str, Any]:
    """identify's files into ``out`` (a temporary folder that becomes ``final``); the JSON result."""
    from .identification.fit import COLOUR_LIMIT
    from .identification.residuals import plot_residuals

    model_path = save_model(idn.robot, out / f"{safe_name(robot.name)}-identified.yaml")
    figs = plot_validation(val, out)
    if idn.elastic_residual is not None:
        figs.append(plot_residuals(idn.elastic_residual, idn.rate_hz, idn.band_hz, out, COLOUR_LIMIT))
    rows = [
        f"| {p.name} | {p.value:.6g} | {p.std_error:.3g} | {p.unit} | {'yes' if p.excited else 'NO'} |"
        for p in idn.parameters
    ]
    warnings = [*idn.warnings, *val.warnings]
    trustworthy = idn.trustworthy and not val.warnings
    se = {p.name: p.std_error for p in idn.parameters}
    measured = [f"| {k} | offset | {v:+.4g} | {se[f'offset[{k}]']:.2g} | N m |" for k, v in idn.offsets.items()]
    measured += [f"| {k} | delay | {1e3 * v:+.4g} | {1e3 * se[f'delay[{k}]']:.2g} | ms |"
                 for k, v in idn.delays_s.items()]  # fmt: skip
    advice = [] if idn.advice is None else [
        "## Experiment advice", "", *(f"- {r}" for r in idn.advice.reasons), "",
        f"`{idn.advice.command(robot.name)}`", "",
    ]  # fmt: skip
    report = "\n".join(
        [
            f"# Identification of {robot.name} from {data}",
            "",
            f"{meas.t.size} samples at {meas.rate_hz:.0f} Hz, excited {idn.band_hz[0]:.3g}-{idn.band_hz[1]:.3g} Hz. "
            f"Model file: `{model_path.name}`.",
            "",
            "**The standard errors count sensor noise only and are not trustworthy: see the warnings.**"
            if not trustworthy else "Residual checks passed: the standard errors are the noise's.",
            "",
            "| parameter | value | std. error | unit | excited |",
            "|---|---|---|---|---|",
            *rows,
            "",
            "## Measurement chain (against the commanded current)",
            "",
            *(["| column | kind | value | std. error | unit |", "|---|---|---|---|---|", *measured]
              if measured else ["not estimated"]),
            "",
            "## Validation (identified model simulated on the measured current)",
            "",
            "```",
            val.table(),
            "```",
            "",
            *(f"![{f.stem}]({f.name})" for f in figs),
            "",
            *advice,
            *(f"- warning: {w}" for w in warnings),
            "",
        ]
    )  # fmt: skip
    (out / "report.md").write_text(report, encoding="utf-8")
    def finite(fits: dict[str, list[float]]) -> dict[str, list[float | None]]:  # NaN: the model diverged
        return {k: [v if np.isfinite(v) else None for v in vals] for k, vals in fits.items()}

    result = {**idn.to_dict(), "fit": finite(val.fits), "model_fit": finite(val.model_fits), "warnings": warnings,
              "trustworthy": trustworthy, "model_file": str(final / model_path.name),
              "report": str(final / "report.md")}  # fmt: skip
    if idn.advice is not None:
        result["advice"] = idn.advice.to_dict(robot.name)
    (out / "identification.json").write_text(json_text(result, "identification"), encoding="utf-8")
    from .identification.fit import uncertainty_from_identification

    uncertainty_from_identification(idn).save(out / "uncertainty.yaml")  # feeds flexjoint robustness
    return dict(jsonable(result))


@app.command("identify")
def identify_cmd(
    data: Annotated[str, typer.Argument(help="Measurement CSV (t, current_k, theta_m_k, tau_j, q_j).")],
    model: Annotated[str, typer.Option("--model", help="Model file or built-in giving joints, groups, coupling.")],
    output: Annotated[str, typer.Option("-o", "--output", help="Folder for the model file and report.")] = "identified",
    irregular: Annotated[bool, typer.Option("--irregular", help="Accept irregular sampling.")] = False,
    max_delay: Annotated[
        float, typer.Option("--max-delay-samples", help="Bound of the signal delays [samples], either sign.")
    ] = 10.0,
    no_delays: Annotated[bool, typer.Option("--no-delays", help="Take every signal as on time.")] = False,
    no_offsets: Annotated[bool, typer.Option("--no-offsets", help="Take the torque sensors as unbiased.")] = False,
    strict: Annotated[
        bool, typer.Option("--strict", help="Exit with code 3 when a residual check fails (after writing).")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the parameters as JSON.")] = False,
) -> None:
    """Identify stiffness, damping, motor inertia, torque constant, friction, M and gravity from measurements,
    with the torque-sensor offsets and signal delays.

    Example: flexjoint identify measurements.csv --model testbed-45 -o identified
    """
    from .identification.data import read_measurements
    from .identification.fit import check_max_delay, identify
    from .identification.validate import plot_validation, validate
    from .model.io import save_model

    check_output(output, "--output", "folder")
    check_max_delay(max_delay, "--max-delay-samples")
    robot = load_model(model)
    meas = read_measurements(data, robot, irregular=irregular)
    idn = identify(meas, robot, offsets=not no_offsets, delays=not no_delays, max_delay_samples=max_delay)
    val = validate(idn.robot, meas)
    final = Path(output)
    with output_folder(output, "--output") as out:  # every file, or none
        result = _write_identification(out, final, data, robot, meas, idn, val, save_model, plot_validation)
    out, model_path = final, Path(result["model_file"])
    for w in result["warnings"]:
        typer.echo(f"flexjoint: warning: {w}", err=True)
    if not result["trustworthy"]:
        typer.echo("flexjoint: warning: a residual check failed: the standard errors count sensor noise only and "
                   "are not trustworthy", err=True)  # fmt: skip
    if as_json:
        _print_json(jsonable(result))
    else:
        typer.echo(f"{'parameter':<22} {'value':>12} {'std. error':>11}  unit")
        for p in idn.parameters:
            flag = "" if p.excited else "  (poorly excited)"
            typer.echo(f"{p.name:<22} {p.value:>12.6g} {p.std_error:>11.3g}  {p.unit}{flag}")
        typer.echo("\nvalidation fit (1 - ||y - y_sim|| / ||y - mean y||):")
        typer.echo(val.table())
        if idn.advice is not None:
            typer.echo("\nexperiment advice:")
            for r in idn.advice.reasons:
                typer.echo(f"  {r}")
            typer.echo(f"  {idn.advice.command(model)}  (or: flexjoint excite {model} --advice "
                       f"{out / 'identification.json'})")  # fmt: skip
        typer.echo(f"\nidentified model: {model_path}\nreport: {out / 'report.md'}")
        typer.echo(f"uncertainty from the standard errors (for flexjoint robustness): {out / 'uncertainty.yaml'}")
    if strict and not result["trustworthy"]:
        raise typer.Exit(3)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; return the exit code (0 ok, 2 bad input)."""
    args = sys.argv[1:] if argv is None else argv
    debug = "--debug" in args
    import warnings

    shown = warnings.showwarning
    if not debug:  # a Python warning (ours, or numpy's) as one line on stderr, like every other message
        warnings.showwarning = _one_line_warning
    try:
        result = app(args=args, standalone_mode=False, prog_name="flexjoint")
    except typer.Exit as exc:
        return int(exc.exit_code)
    except typer.Abort:
        typer.echo("flexjoint: aborted", err=True)
        return 1
    except FlexJointError as exc:
        if debug:
            raise
        _error_line(str(exc))
        return 2
    except Exception as exc:
        # click's usage errors (typer vendors click in recent releases, so match by shape)
        if not (hasattr(exc, "format_message") and hasattr(exc, "exit_code")) or debug:
            raise
        if type(exc).__name__ == "NoArgsIsHelpError":
            typer.echo(exc.format_message())
            return 2
        line = " ".join(str(exc.format_message()).split())
        typer.echo(f"flexjoint: error: {line} (see 'flexjoint --help')", err=True)
        return int(getattr(exc, "exit_code", 2)) or 2
    finally:
        warnings.showwarning = shown
    return int(result) if isinstance(result, int) else 0


def _one_line_warning(message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
    """``warnings.showwarning`` for the command line: ``flexjoint: warning: <message>``, one line."""
    typer.echo(f"flexjoint: warning: {' '.join(str(message).split())}", err=True)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
