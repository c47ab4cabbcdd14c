"""The design commands: ``design`` (:func:`flexjoint.workflow.design` with the options) and ``certify``."""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
import typer

from .._modes import Method
from .._output import check_output
from ..design.budget import DEFAULT_COMMAND_BUDGET
from ..design.gains import Gains
from ..errors import DesignError
from ..model.io import load_model
from ..model.robot import FlexibleJointRobot
from ..reports.actuators import actuator_facts
from ..reports.text import certificate_text, design_text
from ..stability.certificate import DEFAULT_OFFSET_TOLERANCE, certify, check_offset_tolerance
from ..workflow.design import DesignResult, design
from ._common import (
    AmplitudeOption,
    GainsOption,
    ModelArg,
    MoveTimeOption,
    app,
    checked_scenario,
    command_budget,
    controller_for,
    echo_lines,
    parse_configuration,
    parse_floats,
    parse_poles,
    print_json,
)
from .impedance import (
    AxesOption,
    FrameOption,
    ImpedanceOption,
    NullspaceOption,
    SetPointOption,
    StiffnessOption,
    impedance_certificate,
)

#: --scenario of design and certify.
_SCENARIO_HELP = (
    "step, trajectory, disturbance, point_to_point, or none; default trajectory for one joint group, "
    "point_to_point otherwise."
)


def _bandwidths(robot: FlexibleJointRobot, text: str | None) -> float | list[float] | None:
    """``--bandwidth-hz``: numbers (``hold`` is read by the caller)."""
    return None if text is None else _one_or_list(parse_floats(text, "--bandwidth-hz"))


def _one_or_list(values: list[float]) -> float | list[float]:
    return values[0] if len(values) == 1 else values


def _design_from_options(
    robot: Any, method: Method, poles: str | None, bandwidth_hz: str | None, damping_ratio: str | None,
    lqr_q: str | None, lqr_r: float | None, lambda_j: float | None, certified: bool, margin: float,
    budget_share: float, coupled: bool, scenario: Any, q_start: str | None = None,
) -> DesignResult:  # fmt: skip
    """Parse the options of ``design`` and call :func:`~flexjoint.workflow.design` with them (``scenario``: the
    checked one, :func:`~._common.checked_scenario`).

    The combinations the options cannot make are refused here in the options' names (``design``
    refuses them as well, in its arguments' names).
    """
    budget = command_budget(budget_share)
    per_mode = any(o is not None for o in (poles, bandwidth_hz, damping_ratio, lqr_q, lqr_r))
    if coupled and method != Method.MIMO:
        raise DesignError("--coupled", "the MIMO design", "--method siso")
    if certified and (per_mode or lambda_j is not None):
        raise DesignError("--certified", "no per-mode options (the search chooses them)", "options given")
    hold_rule = bandwidth_hz is not None and bandwidth_hz.strip() == "hold"
    if q_start is not None and not hold_rule:
        got = f"--bandwidth-hz {bandwidth_hz}" if bandwidth_hz is not None else "no --bandwidth-hz"
        raise DesignError("--q-start", "--bandwidth-hz hold with it (where the experiment holds the robot)", got)
    if hold_rule:  # the controller that holds an arm in an identification experiment
        from .._checks import as_vector
        from ..workflow import hold_design

        if certified or any(o is not None for o in (poles, damping_ratio, lqr_q, lqr_r, lambda_j)):
            raise DesignError("--bandwidth-hz hold", "no other per-mode option or --certified", "options given")
        start = None if q_start is None else as_vector(parse_floats(q_start, "--q-start"), "--q-start", robot.n)
        return hold_design(robot, q_start=start, method=method, command_budget=budget, scenario=scenario)
    lqr = None
    if lqr_q is not None or lqr_r is not None:
        if lqr_q is None or lqr_r is None:
            raise DesignError("--lqr-q/--lqr-r", "both LQR weights", "only one of them")
        lqr = {"Q": parse_floats(lqr_q, "--lqr-q"), "R": lqr_r}
    return design(
        robot, method=method, certified=certified, command_budget=budget, margin=margin, scenario=scenario,
        poles=None if poles is None else parse_poles(poles),
        bandwidth_hz=_bandwidths(robot, bandwidth_hz),
        damping_ratio=None if damping_ratio is None else _one_or_list(parse_floats(damping_ratio, "--damping-ratio")),
        lqr=lqr, lambda_J=lambda_j, coupled=coupled,
    )  # fmt: skip


@app.command("design")
def design_cmd(
    model: ModelArg,
    method: Annotated[
        Method, typer.Option("--method", help="mimo (modal decoupling) or siso (per joint).")
    ] = Method.MIMO,
    poles: Annotated[
        str | None,
        typer.Option("--poles", help="Four poles [rad/s] per mode: ',' between poles, ';' between modes."),
    ] = None,
    bandwidth_hz: Annotated[
        str | None,
        typer.Option("--bandwidth-hz", help="Bandwidth rule [Hz]: one value, or one per mode (','); 'hold': a third "
                     "of each mode's free resonance at most, the soft controller that holds an arm in an "
                     "identification experiment (identification.experiment.hold_settings)."),
    ] = None,
    damping_ratio: Annotated[
        str | None,
        typer.Option(
            "--damping-ratio",
            "--damping",
            help="Damping ratio of the bandwidth rule: one value, or one per mode (','; default 1).",
        ),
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
    budget_share: Annotated[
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
            help="Scenario of the simulated peak command (and of --certified's no-saturation test): " + _SCENARIO_HELP,
        ),
    ] = None,
    reference: Annotated[
        str | None,
        typer.Option(
            "--reference",
            help="A planner's reference CSV (t, q_d_<joint>) as that scenario instead of --scenario: the peak "
            "command on it, and --certified refuses designs that clip a motor on it.",
        ),
    ] = None,
    amplitude: AmplitudeOption = None,
    move_time: MoveTimeOption = None,
    coupled: Annotated[
        bool,
        typer.Option(
            "--coupled",
            help="Decouple all joints together with the full M(q) at the robot's operating point (home, else "
            "q = 0): the modes see the inertial coupling between groups there.",
        ),
    ] = False,
    impedance: ImpedanceOption = None,
    stiffness: StiffnessOption = None,
    frame: FrameOption = None,
    axes: AxesOption = "world",
    nullspace_stiffness: NullspaceOption = None,
    q_d: SetPointOption = None,
    q_start: Annotated[
        str | None, typer.Option("--q-start", help="With --bandwidth-hz hold: where the experiment holds the robot "
                                 "[rad], one value per joint (','); default its operating point.")
    ] = None,
    output: Annotated[str | None, typer.Option("-o", "--output", help="Write the gains to this JSON file.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the gains as JSON.")] = False,
) -> None:
    """Design the MIMO controller (or the SISO baseline) and print the modes and gains.

    Without per-mode options the paper's bandwidth rule is fitted to the command budget: where a
    motor would command more sensor noise than the budget, the damping, then the bandwidth, of
    the modes driving it are lowered, and the output says which.

    Example: flexjoint design testbed-45 --method siso -o siso.json
    (the peak command on moves of one's own: flexjoint design medical-7dof --amplitude 0.2 --move-time 2;
    on a planner's reference: flexjoint design testbed-45 --certified --reference plan.csv;
    impedance: flexjoint design medical-7dof --impedance joint --stiffness 500 -o imp.json, or
    --impedance cartesian --frame link7 --stiffness 2000,2000,2000,100,100,100 --q-d 0,0.6,0,-1.2,0,0.8,0;
    the soft controller of an identification experiment: --bandwidth-hz hold --q-start 0,1.2,0,1.2,0,1,0)
    """
    if impedance is not None:
        from .impedance import impedance_design

        return impedance_design(load_model(model), impedance, stiffness, damping_ratio, frame, axes,
                                nullspace_stiffness, q_d, output, as_json)  # fmt: skip
    if stiffness is not None or frame is not None or q_d is not None:
        raise DesignError("--stiffness", "--impedance joint or cartesian with --stiffness, --frame or --q-d",
                          "no --impedance")  # fmt: skip
    if output is not None:
        check_output(output, "--output")
    robot = load_model(model)
    sc = checked_scenario(robot, scenario, reference, amplitude, move_time)
    result = _design_from_options(
        robot, method, poles, bandwidth_hz, damping_ratio, lqr_q, lqr_r, lambda_j, certified, margin, budget_share,
        coupled, sc, q_start,
    )  # fmt: skip
    gains = result.gains
    if output is not None:
        gains.save(output)
    facts = actuator_facts(robot, gains, None, sc, peaks=result.peaks)
    if as_json:
        print_json({**gains.to_dict(), **facts.to_dict(result.command_budget)})
    else:
        typer.echo(design_text(robot, gains))
        echo_lines(facts.lines(result.notes, result.command_budget))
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
        str | None, typer.Option("--scenario", help="Scenario of the simulated peak command: " + _SCENARIO_HELP)
    ] = None,
    reference: Annotated[
        str | None,
        typer.Option(
            "--reference",
            help="A reference CSV (t, q_d_<joint>): the scenario of the simulated peak command instead of "
            "--scenario (--scenario none: not simulated), and also check the loop linearised along it (tracking is "
            "not covered by the proof; the output says what the check does and does not show).",
        ),
    ] = None,
    amplitude: AmplitudeOption = None,
    move_time: MoveTimeOption = None,
    q_d: Annotated[
        str | None,
        typer.Option(
            "--q-d",
            help="Desired position [rad] where the loop is linearised (and the noise predicted), one value per "
            "joint in joint order (','); default the model's home, else 0.",
        ),
    ] = None,
    plant: Annotated[
        str | None, typer.Option("--plant", help="A model file of the plant as it is, where it differs from MODEL "
                                 "(the controller's): certified on it, with the rest position it reaches.")
    ] = None,
    offset_tolerance: Annotated[
        float, typer.Option("--offset-tolerance", help="The largest distance of the plant's rest position from q_d "
                            "[rad], per joint, for the extended certificate.")
    ] = DEFAULT_OFFSET_TOLERANCE,
    strict: Annotated[
        bool,
        typer.Option("--strict", help="Exit with code 3 when not certified; refuse gains designed for another model."),
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Check the Lyapunov conditions of the paper for a model and gains, with margins.

    Example: flexjoint design testbed-45 -o g.json && flexjoint certify testbed-45 --gains g.json
    (the peak command on a planner's reference: flexjoint certify testbed-45 --gains g.json --reference plan.csv;
    on the plant as it is: flexjoint certify testbed-45 --gains g.json --plant identified.yaml --q-d 0.4,-0.3;
    an impedance controller: flexjoint design testbed-45 --impedance joint --stiffness 500 -o imp.json &&
    flexjoint certify testbed-45 --gains imp.json, its passivity conditions and the stiffness it can certify)
    """
    robot = load_model(model)
    gains = controller_for(robot, gains_file, strict)
    if not isinstance(gains, Gains):
        for given, name in ((scenario, "--scenario"), (reference, "--reference"), (q_d, "--q-d")):
            if given is not None:
                raise DesignError(name, "no " + name + " with an impedance controller (its set point is its own)",
                                  str(given))  # fmt: skip
        impedance_certificate(robot, gains, alpha, as_json, strict)
        return
    sc = checked_scenario(robot, scenario, reference, amplitude, move_time, none_with_reference=True)
    along: Any = None
    if reference is not None:
        from ..simulation.reference import load_reference
        from ..stability.tracking import along_reference

        ref = load_reference(reference, robot)
        along = along_reference(robot, gains, ref(np.linspace(ref.t_start, ref.t_end, 200)))
    check_offset_tolerance(offset_tolerance, "--offset-tolerance")
    actual = robot if plant is None else load_model(plant)
    if actual.n != robot.n:
        raise DesignError("--plant", f"a plant of the model's {robot.n} joints", f"{actual.n} joints")
    cert = certify(actual, gains, alpha=alpha, q_d=parse_configuration(robot, q_d, "--q-d"),
                   offset_tolerance=offset_tolerance, controller=None if plant is None else robot)  # fmt: skip
    facts = actuator_facts(robot, gains, cert.q_d, sc)
    if as_json:
        along_dict = None if along is None else along.to_dict()
        print_json({**cert.to_dict(), **facts.to_dict(DEFAULT_COMMAND_BUDGET), "along_reference": along_dict})
    else:
        typer.echo(certificate_text(robot, cert))
        echo_lines(facts.lines((), DEFAULT_COMMAND_BUDGET))
        if along is not None:
            typer.echo("")
            echo_lines(along.sentences())
    if strict and not cert.certified:
        raise typer.Exit(3)
