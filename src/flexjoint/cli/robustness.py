"""The robustness command: ``robustness`` (Monte Carlo over the plants an uncertainty file allows)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from .._output import check_output
from .._progress import ProgressEvent
from ..errors import ValidationError
from ..model.io import load_model
from ..robustness.checkpoint import CHECKPOINT_FOLDER
from ..stability.certificate import DEFAULT_OFFSET_TOLERANCE, check_offset_tolerance
from ._common import GainsOption, ModelArg, StrictOption, app, echo_lines, gains_for, print_json, progress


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
    offset_tolerance: Annotated[
        float, typer.Option("--offset-tolerance", help="The largest distance [rad] of a plant's rest position from "
                            "q_d, per joint, for the extended certificate (default 1 mrad).")
    ] = DEFAULT_OFFSET_TOLERANCE,
    output: Annotated[
        str | None, typer.Option("-o", "--output", help="Folder for samples.csv/.npz, summary.json, figures.")
    ] = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="Continue the study stopped in the --output folder: the samples it "
                           "finished are kept (in OUTPUT/unfinished while it runs), only the others computed.")
    ] = False,
    strict: StrictOption = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
) -> None:  # fmt: skip
    """Monte Carlo robustness: which share of plausible robots the controller keeps stable, and how well.

    Example: flexjoint robustness testbed-45 --gains g.json --uncertainty u.yaml --samples 2000 -o rob

    Stopped (Ctrl-C, a lost machine), the same command with --resume continues it.
    """
    from ..model.uncertainty import load_uncertainty
    from ..robustness import robustness
    from ..robustness.summary import summary_lines

    if output is not None:
        check_output(output, "--output", "folder")
    elif resume:
        raise ValidationError("--resume", "--output FOLDER: the folder of the study to continue", "no --output")
    check_offset_tolerance(offset_tolerance, "--offset-tolerance")  # named as the option, not the argument
    robot = load_model(model)
    gains = gains_for(robot, gains_file, strict)
    unc = load_uncertainty(uncertainty_file)
    last = [0.0]

    def report(event: ProgressEvent) -> None:
        done, total, now = int(event.done), int(event.total), time.monotonic()
        if not as_json and (now - last[0] >= 1.0 or done == total):
            last[0] = now
            progress(f"{done} of {total} samples" + (f" ({event.stage})" if event.stage else ""))

    kept = None if output is None else Path(output) / CHECKPOINT_FOLDER
    try:
        res = robustness(
            robot, gains, unc, samples, seed=seed, scenario=scenario, duration=duration, workers=workers,
            scheduler=scheduler, batch_size=batch_size, threads=threads, progress=report,
            offset_tolerance=offset_tolerance, checkpoint=kept, resume=resume,
        )  # fmt: skip
    except KeyboardInterrupt:
        where = "" if kept is None else f"; the finished samples are kept in {kept}/: the same command with --resume " \
            "continues it"  # fmt: skip
        typer.echo(f"flexjoint: interrupted{where}", err=True)
        raise typer.Exit(130) from None
    summary = res.to_dict() if as_json else None
    if output is not None:
        res.save(output)
    if summary is not None:
        print_json(summary)
        return
    echo_lines(summary_lines(res, model=robot.name, controller=gains.method))
    if output is not None:
        typer.echo(f"samples, summary and figures written to {output}/")
