"""The identification commands: ``excite`` (a multisine current), ``simulate-experiment`` (synthetic
measurements) and ``identify`` (the parameters from measurements, with their report)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from .._json import jsonable
from .._output import check_output, output_folder
from ..errors import DesignError, ValidationError
from ..model.io import load_model
from ._common import ModelArg, app, echo_lines, gains_for, parse_floats, print_json


@app.command("excite")
def excite_cmd(
    model: ModelArg,
    output: Annotated[str, typer.Option("-o", "--output", help="Excitation CSV to write.")] = "excitation.csv",
    band_hz: Annotated[str | None, typer.Option("--band-hz", help="Band f_low,f_high [Hz] (default 0.5,40).")] = None,
    peak_current: Annotated[
        str | None,
        typer.Option("--peak-current", help="Peak current [A]: one for every motor or I1,...,In per motor "
                     "(default: 40 % of each torque limit; with --gains, what the loop allows)."),
    ] = None,
    peak_torque: Annotated[
        str | None, typer.Option("--peak-torque", help="The peak as motor torque [N m] instead: one or per motor.")
    ] = None,
    gains: Annotated[
        str | None,
        typer.Option("--gains", help="Gains JSON of the controller that holds the robot in a closed-loop "
                     "experiment: the peaks are scaled so that each motor's whole command peaks at half its limit."),
    ] = None,
    q_start: Annotated[
        str | None, typer.Option("--q-start", help="With --gains: where the controller holds the robot [rad] "
                                 "(default home).")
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
    """Write a random-phase multisine current per motor for a test-bed experiment, or for an arm held by a
    controller (--gains).

    Example: flexjoint excite testbed-45 -o excitation.csv --band-hz 0.5,40
    (an arm: flexjoint design arm.yaml --bandwidth-hz 10 -o hold.json && flexjoint excite arm.yaml --gains hold.json)
    """
    from ..identification.advice import load_advice_settings
    from ..identification.excitation import multisine, save_excitation

    check_output(output, "--output")
    robot = load_model(model)
    settings: dict[str, Any] = {"band_hz": (0.5, 40.0), "peak_current": None, "duration": 20.0, "rate_hz": 2000.0}
    if advice is not None:
        settings.update(load_advice_settings(advice, "--advice"))
    if band_hz is not None:
        band = parse_floats(band_hz, "--band-hz")
        if len(band) != 2:
            raise DesignError("--band-hz", "two frequencies f_low,f_high", repr(band_hz))
        settings["band_hz"] = (band[0], band[1])
    for key, value in (("duration", duration), ("rate_hz", rate_hz)):
        if value is not None:
            settings[key] = value
    for key, text, option in (("peak_current", peak_current, "--peak-current"),
                              ("peak_torque", peak_torque, "--peak-torque")):  # fmt: skip
        if text is not None:
            values = parse_floats(text, option)
            settings.pop("peak_current", None)
            settings[key] = values[0] if len(values) == 1 else values
    if q_start is not None and gains is None:
        raise DesignError("--q-start", "--gains with it (the controller holds the robot there)", "no --gains")
    t, cur = multisine(robot, seed=seed, **settings)
    if gains is not None and peak_current is None and peak_torque is None:
        from ..identification.experiment import loop_excitation

        start = None if q_start is None else parse_floats(q_start, "--q-start")
        cur = loop_excitation(robot, gains_for(robot, gains, False), t, cur, seed=seed, q_start=start)
    lo, hi = settings["band_hz"]
    shown = ",".join(f"{v:.3g}" for v in np.max(np.abs(cur), axis=0))
    typer.echo(f"{t.size} samples at {settings['rate_hz']:g} Hz, {lo:g}-{hi:g} Hz, peaks {shown} A: "
               f"{save_excitation(output, t, cur)}")  # fmt: skip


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
    gains: Annotated[
        str | None,
        typer.Option("--gains", help="Gains JSON of a controller that holds the robot while the excitation rides on "
                     "its command (closed loop; the log gets controller_current_k)."),
    ] = None,
    q_start: Annotated[
        str | None, typer.Option("--q-start", help="Where the controller holds the robot [rad] (default home).")
    ] = None,
    joint_names: Annotated[
        bool, typer.Option("--joint-names", help="Name the joint columns by the model's joints (tau_j4, q_j4) "
                           "instead of their numbers (tau_1); identify reads either.")
    ] = False,
) -> None:  # fmt: skip
    """Synthetic measurements: the model under the excitation, open-loop (a test-bed) or held by a controller
    (--gains: an arm), with sensor noise and quantisation, and the torque-sensor offsets and signal delays of
    its measurement chain.

    Example: flexjoint simulate-experiment testbed-45 --excitation excitation.csv --offset tau_1=0.3 --delay tau_2=0.001
    (an arm: flexjoint simulate-experiment arm.yaml --gains hold.json --excitation excitation.csv)
    """
    from ..identification.excitation import load_excitation
    from ..identification.experiment import run_experiment
    from ..model.measurement import MeasurementChain

    check_output(output, "--output")
    robot = load_model(model)
    t, cur = load_excitation(excitation, robot.n)
    chain = robot.measurement
    offsets = {**chain.offsets, **_parse_assignments(offset, "--offset")}
    delays = {**chain.delays_s, **_parse_assignments(delay, "--delay")}
    try:
        chain = MeasurementChain.create(robot.n, offsets, delays, where="")
    except ValidationError as exc:  # ".offsets.tau_9" -> "--offset tau_9"
        option, _, column = exc.name.lstrip(".").partition(".")
        raise DesignError(f"--{'offset' if option == 'offsets' else 'delay'} {column}".rstrip(), exc.expected,
                          exc.got) from None  # fmt: skip
    if q_start is not None and gains is None:
        raise DesignError("--q-start", "--gains with it (the controller holds the robot there)", "no --gains")
    start = None if q_start is None else parse_floats(q_start, "--q-start")
    held = None if gains is None else gains_for(robot, gains, False)
    run = run_experiment(robot, t, cur, seed=seed, measurement=chain, gains=held, q_start=start)
    for w in run.warnings:
        typer.echo(f"flexjoint: warning: {w}", err=True)
    m = run.measurements
    m.save_csv(output, robot.joints if joint_names else None)
    extra = "".join(f", {k} {v:+g} N m" for k, v in chain.offsets.items())
    extra += "".join(f", {k} {1e3 * abs(v):g} ms {'late' if v > 0 else 'early'}" for k, v in chain.delays_s.items())
    held_at = "" if gains is None else ", controller_current (closed loop)"
    typer.echo(f"{t.size} samples of t, current, theta_m, tau, q{held_at} written to {output}{extra}")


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


@app.command("identify")
def identify_cmd(
    data: Annotated[str, typer.Argument(help="Measurement file: CSV (any common dialect), Parquet or HDF5, with the "
                                        "columns t, current_k, theta_m_k, tau_j, q_j in SI units, or any with "
                                        "--columns.")],
    model: Annotated[str, typer.Option("--model", help="Model file or built-in giving joints, groups, coupling.")],
    output: Annotated[str, typer.Option("-o", "--output", help="Folder for the model file and report.")] = "identified",
    columns: Annotated[
        str | None, typer.Option("--columns", help="Column and unit map (YAML): which column holds each signal, in "
                                 "which unit (docs/identification.md).")
    ] = None,
    sep: Annotated[
        str | None, typer.Option("--sep", help="CSV separator (one character, or tab, space); default detected.")
    ] = None,
    decimal: Annotated[
        str | None, typer.Option("--decimal", help="CSV decimal mark, . or ,; default detected.")
    ] = None,
    irregular: Annotated[
        bool, typer.Option("--irregular", help="No longer needed (real timestamps are resampled); accepted.")
    ] = False,
    max_delay: Annotated[
        float, typer.Option("--max-delay-samples", help="Bound of the signal delays [samples], either sign.")
    ] = 10.0,
    no_delays: Annotated[bool, typer.Option("--no-delays", help="Take every signal as on time.")] = False,
    no_offsets: Annotated[bool, typer.Option("--no-offsets", help="Take the torque sensors as unbiased.")] = False,
    strict: Annotated[
        bool, typer.Option("--strict", help="Exit with code 3 when a check fails (residuals, validation, a likely "
                           "unit mistake against the model's values), after writing.")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the parameters as JSON.")] = False,
    gains: Annotated[
        str | None,
        typer.Option("--gains", help="Gains JSON of the controller that held the robot (a closed-loop record): the "
                     "identified model is validated in that loop."),
    ] = None,
    rigid_body: Annotated[
        bool, typer.Option("--rigid-body", help="A URDF model: also estimate a payload's mass and first moments "
                           "on the last link (reported with its standard errors, not written into the URDF).")
    ] = False,
) -> None:
    """Identify stiffness, damping, motor inertia, torque constant, friction, M and gravity from measurements,
    with the torque-sensor offsets and signal delays.

    Example: flexjoint identify measurements.csv --model testbed-45 -o identified
    (a DAQ file: flexjoint identify run.csv --model testbed-45 --columns daq.yaml; a closed-loop record of an
    arm: flexjoint identify meas.csv --model arm.yaml --gains hold.json)
    """
    from ..identification.data import load_measurements
    from ..identification.fit import check_max_delay, identify
    from ..identification.report import save_identification, summary_lines, warning_lines
    from ..identification.validate import validate

    check_output(output, "--output", "folder")
    check_max_delay(max_delay, "--max-delay-samples")
    robot = load_model(model)
    meas = load_measurements(data, robot, irregular=irregular, columns=columns, separator=sep, decimal=decimal)
    idn = identify(meas, robot, offsets=not no_offsets, delays=not no_delays, max_delay_samples=max_delay,
                   rigid_body=rigid_body)
    held = None if gains is None else gains_for(robot, gains, False)
    meas = idn.record if idn.record is not None else meas  # a faulty span left out, as the fit left it
    val = validate(idn.robot, meas, gains=held)
    from ..identification.experiment import loop_advice

    idn.advice = loop_advice(idn.advice, robot, meas, gains)  # for a closed-loop record: in the same loop
    with output_folder(output, "--output") as out:  # every file, or none
        result = save_identification(out, robot, data, meas, idn, val, final=Path(output), model=model)
    for w in warning_lines(result):
        typer.echo(f"flexjoint: warning: {w}", err=True)
    if as_json:
        print_json(jsonable(result))
    else:
        echo_lines(summary_lines(idn, val, model, result))
    if result["model_diverges"] or (strict and not result["trustworthy"]):
        raise typer.Exit(3)  # a model that diverges on its own record: always; any other failed check: --strict
