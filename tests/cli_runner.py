"""The command line run in-process, as the tests see it: the type of conftest.py's ``cli`` fixture and what it returns.

``cli("design", "testbed-45", "--json")`` calls :func:`flexjoint.cli.main` with those words and gives
back the exit code and what the command printed, read through pytest's ``capsys``.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple, Protocol


class CliResult(NamedTuple):
    """One run of ``flexjoint``: exit code, standard output, standard error (unpacks as ``code, out, err``)."""

    code: int
    out: str
    err: str


class Cli(Protocol):
    """``cli(*argv)``: run ``flexjoint argv...`` in this process."""

    def __call__(self, *argv: str) -> CliResult: ...


class CliDesign(Protocol):
    """``cli_design(*argv)``: ``flexjoint design argv... -o FILE`` run once per session for each ``argv``; the run and
    the gains file it wrote (conftest.py's ``cli_design``: read the file, do not change it)."""

    def __call__(self, *argv: str) -> tuple[CliResult, Path]: ...
