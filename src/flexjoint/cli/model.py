"""The model commands: ``models`` (the built-in models), ``show`` (a model and its modes), ``export-mjcf``."""

from __future__ import annotations

from typing import Annotated

import typer

from .._output import check_output, write_text
from ..errors import ValidationError
from ..model.io import available_models, load_model
from ..reports.text import model_summary, model_text
from ._common import ModelArg, app, print_json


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
        print_json(rows)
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
        print_json(model_summary(robot))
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
    from ..model.mjcf import to_mjcf

    check_output(output, "--output")
    robot = load_model(model)
    if not (rate_hz > 0.0 and rate_hz < float("inf")):
        raise ValidationError("--rate-hz", "a positive rate [Hz]", repr(rate_hz))
    text = to_mjcf(robot, timestep=1.0 / rate_hz, integrator=integrator, friction=not no_friction)
    write_text(output, text)
    typer.echo(f"{robot.name}: MJCF ({integrator}, time step {1.0 / rate_hz:.4g} s) written to {output}")
