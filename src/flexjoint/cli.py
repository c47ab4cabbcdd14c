"""The ``flexjoint`` command line: parses, calls the public API, prints or writes.

Errors reach the user as one line on stderr and exit code 2 (``--debug`` shows
the traceback instead).
"""

from __future__ import annotations

import json
import sys
from typing import Annotated, Any

import typer

from . import __version__
from .errors import FlexJointError
from .model.io import available_models, load_model
from .reports.text import model_summary, model_text

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Model, design, certify and simulate controllers for flexible-joint robots.\n\n"
    "Example: flexjoint show testbed-45",
)

_state = {"debug": False}


def _print_json(data: Any) -> None:
    typer.echo(json.dumps(data, indent=2))


@app.callback()
def _root(
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks instead of one-line errors.")] = False,
    version: Annotated[bool, typer.Option("--version", help="Print the version and exit.")] = False,
) -> None:
    _state["debug"] = debug
    if version:
        typer.echo(f"flexjoint {__version__}")
        raise typer.Exit(0)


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
    model: Annotated[str, typer.Argument(help="A built-in model name or a model file (YAML).")],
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


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; return the exit code (0 ok, 2 bad input)."""
    args = sys.argv[1:] if argv is None else argv
    debug = "--debug" in args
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
        typer.echo(f"flexjoint: error: {exc}", err=True)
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
    return int(result) if isinstance(result, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
