"""The simulation commands: ``simulate`` (one closed loop, its metrics) and ``compare`` (SISO vs MIMO)."""

from __future__ import annotations

from typing import Annotated, Any

import typer

from .._modes import Compensation, Integration
from .._output import check_output, json_text, output_folder
from ..design.budget import DEFAULT_COMMAND_BUDGET
from ..errors import DesignError
from ..model.io import load_model
from ..simulation.simulate import DEFAULT_COMPENSATION, SimulationSettings
from ._common import (
    AmplitudeOption,
    ModelArg,
    MoveTimeOption,
    QStartOption,
    SimulateStrictOption,
    app,
    command_budget,
    controller_for,
    echo_lines,
    move_options,
    parse_configuration,
    print_json,
    progress,
    warn_health,
)
from .interaction import (
    CollisionCutoffOption,
    CollisionGainOption,
    CollisionReactionOption,
    CollisionThresholdOption,
    JointTorqueOption,
    WallOption,
    WrenchEndOption,
    WrenchFileOption,
    WrenchFrameOption,
    WrenchOption,
    WrenchStartOption,
    collision_detection,
    collision_lines,
    interaction_scenario,
)

#: --compensation of simulate and compare.
CompensationOption = Annotated[
    Compensation, typer.Option("--compensation", help="Friction compensation: none, exact or observer.")
]
_DEFAULT_COMPENSATION = Compensation(DEFAULT_COMPENSATION)
_IdealSensorsOption = Annotated[
    bool, typer.Option("--ideal-sensors", help="No quantisation or noise; exact derivatives.")
]


def _metrics_table(rows: list[dict[str, Any]], key: str = "joint") -> str:
    from ..reports.metrics import METRICS, MOTOR_METRICS

    names = METRICS if key == "joint" else MOTOR_METRICS
    heads = [key] + [f"{k.rsplit('_', 1)[0]} [{u}]" for k, u in names.items()]
    body = [[str(r[key])] + ["-" if r[k] is None else f"{r[k]:.4g}" for k in names] for r in rows]
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(heads)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(heads, widths, strict=True))]
    lines += ["  ".join(v.rjust(w) for v, w in zip(b, widths, strict=True)) for b in body]
    return "\n".join(lines)


def _scenario(
    robot: Any, scenario: str, duration: float | None, q_start: str | None, feedforward: bool, reference: str | None,
    moves: dict[str, Any],
) -> Any:  # fmt: skip
    """The scenario of ``simulate``: a planner's reference CSV, or a built-in scenario (smooth for tracking) with
    ``moves`` (:func:`~._common.move_options`)."""
    from ..simulation.scenario import Scenario, make_scenario, smooth_scenario

    kwargs: dict[str, Any] = {**moves} if duration is None else {"duration": duration, **moves}
    start = parse_configuration(robot, q_start, "--q-start")
    if reference is not None:
        from ..simulation.reference import load_reference

        return Scenario.from_reference(robot, load_reference(reference, robot), duration=duration, q_start=start)
    if start is not None:
        kwargs["q_start"] = start
    if feedforward:
        return smooth_scenario(scenario, robot, "--feedforward", **kwargs)
    return make_scenario(scenario, robot, **kwargs)


def _simulated(
    robot: Any, gains: Any, scenario: str, push: tuple[Any, ...], duration: float | None, q_start: str | None,
    feedforward: bool, reference: str | None, amplitude: str | None, move_time: float | None,
) -> Any:  # fmt: skip
    """The scenario ``simulate`` runs: the hold or the contact scenario (an impedance's default for ``step``), or a
    built-in or planner's one (:func:`_scenario`), with ``push = (wall, wrench, frame, joint_torque, start, end,
    wrench_file)``
    (:func:`~.interaction.interaction_scenario`)."""
    wall, wrench, frame, joint_torque, start, end, wrench_file = push
    held = scenario == "hold" or (gains.method.endswith("impedance") and scenario == "step")
    sc: Any = None
    if not (wall or held):
        moves = move_options(robot, scenario, amplitude, move_time, reference)
        sc = _scenario(robot, scenario, duration, q_start, feedforward, reference, moves)
    if wall or held or wrench is not None or joint_torque is not None or wrench_file is not None:
        sc = interaction_scenario(robot, gains, sc, wall, wrench, frame, joint_torque, start, end, duration,
                                  wrench_file)  # fmt: skip
    return sc


_GainsOption = Annotated[
    str | None,
    typer.Option("--gains", help="Gains JSON file (from flexjoint design -o); not needed with --controller."),
]

_ObserverOption = Annotated[
    float | None,
    typer.Option("--observer-bandwidth-hz", help="Bandwidth of the friction observer [Hz] (default 20, or the one "
                 "--controller was exported with: its observer is compiled in)."),
]


def _observer_bandwidth(compiled: Any, given: float | None) -> float:
    """The run's friction-observer bandwidth [Hz]: ``given``, else 20 Hz; with ``--controller`` the one compiled
    in, and another given is refused."""
    own = SimulationSettings().observer_bandwidth_hz if compiled is None else float(compiled.observer_bandwidth_hz)
    if compiled is not None and given is not None and given != own:
        raise DesignError("--observer-bandwidth-hz", f"the {own:g} Hz the --controller was exported with (its "
                          "observer is compiled in: export-c --observer-bandwidth-hz)", f"{given:g}")
    return own if given is None else float(given)


def _controller(robot: Any, gains_file: str | None, controller: str | None, strict: bool) -> tuple[Any, Any]:
    """The gains (or impedance controller) and the compiled controller (``None`` without ``--controller``) of
    ``simulate``."""
    if controller is None:
        if gains_file is None:
            raise DesignError("--gains", "a gains JSON file (or --controller DIR)", "neither")
        return controller_for(robot, gains_file, strict), None
    from ..export import CompiledController, open_controller

    compiled = open_controller(controller)
    other = compiled.designed_for(robot)
    if other is not None:
        if strict:
            raise DesignError("--controller", f"C code made for {robot.name!r} (--strict)", other)
        typer.echo(f"warning: --controller: {other}; --strict refuses it", err=True)
    own = compiled.gains if isinstance(compiled, CompiledController) else compiled.impedance
    return (own if gains_file is None else controller_for(robot, gains_file, strict)), compiled


def _write(output: str, res: Any, rows: list[dict[str, Any]], motors: list[dict[str, Any]], label: str) -> None:
    """The run's folder: result (NPZ, CSV), metrics, figures; every file, or none."""
    from ..reports.plots import plot_commands, plot_errors, plot_interaction, plot_torques

    with output_folder(output, "--output") as out:
        res.save(out / "result.npz")
        res.save(out / "result.csv")
        (out / "metrics.json").write_text(json_text(rows, "metrics"), encoding="utf-8")
        (out / "motors.json").write_text(json_text(motors, "motor metrics"), encoding="utf-8")
        plot_torques({label: res}, out / "torques.png")
        plot_commands({label: res}, out / "commands.png")
        plot_errors({label: res}, out / "errors.png")
        if "energy" in res.series:
            plot_interaction(res, out / "interaction.png")


_FeedforwardOption = Annotated[
    bool,
    typer.Option(
        "--feedforward",
        help="Track with the feed-forward of the elastic joints (a smooth reference: trajectory, "
        "point_to_point or --reference); without it, the regulator on the same reference.",
    ),
]
_NoFrictionFeedforwardOption = Annotated[
    bool, typer.Option("--no-friction-feedforward", help="With --feedforward: leave out the model's friction along "
                       "the reference velocity (fed forward by default; the observer takes the rest).")
]


@app.command("simulate")
def simulate_cmd(
    model: ModelArg,
    gains_file: _GainsOption = None,
    scenario: Annotated[
        str,
        typer.Option("--scenario", help="step, trajectory, disturbance, point_to_point, or hold (hold the set point "
                     "and push: --wrench, --joint-torque; default with an impedance controller)."),
    ] = "step",
    wrench: WrenchOption = None,
    wrench_frame: WrenchFrameOption = None,
    wrench_start: WrenchStartOption = 0.5,
    wrench_end: WrenchEndOption = None,
    wrench_file: WrenchFileOption = None,
    joint_torque: JointTorqueOption = None,
    wall: WallOption = False,
    collision_threshold: CollisionThresholdOption = None,
    collision_gain: CollisionGainOption = 100.0,
    collision_cutoff_hz: CollisionCutoffOption = 50.0,
    collision_reaction: CollisionReactionOption = "none",
    amplitude: AmplitudeOption = None,
    move_time: MoveTimeOption = None,
    duration: Annotated[float | None, typer.Option("--duration", help="Simulated time [s].")] = None,
    compensation: CompensationOption = _DEFAULT_COMPENSATION,
    no_friction: Annotated[bool, typer.Option("--no-friction", help="Simulate without motor friction.")] = False,
    ideal_sensors: _IdealSensorsOption = False,
    rate_hz: Annotated[
        float | None,
        typer.Option("--rate-hz", help="Controller rate [Hz] (default 3000, or the rate --controller was made for)."),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the sensor noise.")] = 0,
    observer_bandwidth_hz: _ObserverOption = None,
    output: Annotated[
        str | None, typer.Option("-o", "--output", help="Folder for result.npz, result.csv, metrics.json, plots.")
    ] = None,
    q_start: QStartOption = None,
    strict: SimulateStrictOption = False,
    feedforward: _FeedforwardOption = False,
    no_friction_feedforward: _NoFrictionFeedforwardOption = False,
    reference: Annotated[
        str | None,
        typer.Option(
            "--reference",
            help="A planner's reference CSV (columns t and q_d_<joint> for every joint) instead of --scenario.",
        ),
    ] = None,
    integration: Annotated[
        Integration | None,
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
    --controller rt; the whole arm through moves of one's own: flexjoint simulate medical-7dof --gains g.json
    --scenario point_to_point --amplitude 0.2 --move-time 2; a collision during a move, detected:
    flexjoint simulate medical-7dof --gains g.json --scenario point_to_point --wrench 20,0,0,0,0,0
    --wrench-start 2.3 --wrench-end 2.5 --collision-threshold 3 --collision-reaction stop)
    """
    from ..model.sensors import Sensors
    from ..reports.metrics import metrics, motor_metrics
    from ..simulation.simulate import check_simulation_options, simulate

    if output is not None:
        check_output(output, "--output", "folder")
    robot = load_model(model)
    gains, compiled = _controller(robot, gains_file, controller, strict)
    rate_hz = rate_hz if rate_hz is not None else (3000.0 if compiled is None else compiled.rate_hz)
    observer_bw = _observer_bandwidth(compiled, observer_bandwidth_hz)
    detection = collision_detection(collision_threshold, collision_gain, collision_reaction, collision_cutoff_hz)
    push = (wall, wrench, wrench_frame, joint_torque, wrench_start, wrench_end, wrench_file)
    sc = _simulated(robot, gains, scenario, push, duration, q_start, feedforward, reference, amplitude, move_time)
    # before any progress line: the options, and the run's size
    check_simulation_options(compensation=compensation.value, rate_hz=rate_hz, seed=seed, duration=sc.duration,
                             n=robot.n, observer_bandwidth_hz=observer_bw)  # fmt: skip
    if not as_json:
        progress(f"simulating {sc.name} for {sc.duration:.3g} s at {rate_hz:.0f} Hz")
    res = simulate(
        robot, gains, sc, rate_hz=rate_hz, friction=not no_friction, compensation=compensation.value,
        sensors=Sensors.ideal() if ideal_sensors else None, seed=seed, feedforward=feedforward,
        progress=None if as_json else (lambda e: progress(f"{e.done:.0f} of {e.total:.0f} s simulated")),
        controller=compiled, integration=None if integration is None else integration.value,
        observer_bandwidth_hz=observer_bw, collision=detection, friction_feedforward=not no_friction_feedforward,
    )  # fmt: skip
    rows, motors = metrics(res), motor_metrics(res)
    if output is not None:
        _write(output, res, rows, motors, gains.method.upper())
    if as_json:
        print_json({"metrics": rows, "motors": motors, "health": res.metadata["health"],
                    "collision": res.metadata.get("collision"), "feedforward_by": res.metadata.get("feedforward_by"),
                    "friction_feedforward": res.metadata.get("friction_feedforward"), "output": output})  # fmt: skip
    else:
        typer.echo(_metrics_table(rows))
        typer.echo("")
        typer.echo(_metrics_table(motors, "motor"))
        echo_lines(collision_lines(res))
        if output is not None:
            typer.echo(f"\nresult, metrics and figures written to {output}/")
    warn_health({"": res}, strict)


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
    amplitude: AmplitudeOption = None,
    move_time: MoveTimeOption = None,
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
    damping_ratio: Annotated[float, typer.Option("--damping-ratio", "--damping", help="Common damping ratio.")] = 1.0,
    duration: Annotated[float | None, typer.Option("--duration", help="Simulated time [s].")] = None,
    compensation: CompensationOption = _DEFAULT_COMPENSATION,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the sensor noise.")] = 0,
    no_certified: Annotated[
        bool, typer.Option("--no-certified", help="Leave out the fastest certified MIMO design.")
    ] = False,
    budget_share: Annotated[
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

    Example: flexjoint compare testbed-45 -o report   (or: flexjoint compare medical-7dof --spec natural;
    on slower moves: flexjoint compare medical-7dof --amplitude 0.3 --move-time 2)
    """
    from ..reports.compare import compare
    from ..reports.text import comparison_lines
    from ..simulation.reference import load_reference

    check_output(output, "--output", "folder")
    robot = load_model(model)
    budget = command_budget(budget_share)
    start = parse_configuration(robot, q_start, "--q-start")
    moves = move_options(robot, scenario, amplitude, move_time, reference)
    sc: Any = scenario
    if moves:  # the built-in scenario with its moves, made here: compare takes it as it is
        from ..simulation.scenario_arg import as_scenario

        sc = as_scenario(robot, scenario, smooth=feedforward, duration=duration, q_start=start, **moves)
        duration, start = None, None
    cmp = compare(
        robot, scenario=sc, spec=spec, factor=factor, bandwidth_hz=bandwidth_hz, damping_ratio=damping_ratio,
        duration=duration, compensation=compensation.value, seed=seed, certified=not no_certified,
        command_budget=budget, q_start=start,
        feedforward=feedforward, reference=None if reference is None else load_reference(reference, robot),
        progress=None if as_json else (lambda e: progress(e.stage)),
    )  # fmt: skip
    if not as_json:
        progress("writing the report")
    report = cmp.write_report(output)
    warn_health(cmp.results, strict=False)
    if as_json:
        print_json({**cmp.to_dict(), "report": str(report)})
        return
    echo_lines(comparison_lines(cmp, report))
