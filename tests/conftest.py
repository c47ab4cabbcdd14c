"""Test settings and fixtures: the hypothesis profile, the built-in robots, their default designs and the CLI.

The session fixtures are shared by every test file: a test that needs to change one works on a
copy (``dataclasses.replace``, ``.copy()`` of an array). At the end of the session each is compared
with what it held when it was made, so a test that changed one fails there.

The random robots and matrices are in :mod:`strategies` (import them from there;
this file is not meant to be imported).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from cli_runner import Cli, CliDesign, CliResult
from design_helpers import DesignOf
from flexjoint.design.gains import Gains
from flexjoint.design.state_feedback import design_mimo, design_siso
from flexjoint.model import FlexibleJointRobot, load_model
from flexjoint.stability import CertifiedDesign, certified_design
from flexjoint.workflow.design import DesignResult, design

settings.register_profile(
    "flexjoint",
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
settings.load_profile("flexjoint")

T = TypeVar("T")


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--fuzz-cases",
        type=int,
        default=None,
        help="cases of the CLI fuzz campaign (tests/test_fuzz.py), spread over the input kinds; default: the CI share",
    )


def _snapshot(value: object) -> Any:
    """``value`` as plain data: dataclasses field by field, arrays by dtype, shape and bytes, containers item by
    item; anything else as itself (compared with ``==``)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _snapshot(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, np.ndarray):
        return value.dtype.str, value.shape, value.tobytes()
    if isinstance(value, dict):
        return {k: _snapshot(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return type(value), [_snapshot(v) for v in value]
    if isinstance(value, float) and np.isnan(value):
        return "nan"
    return value


def _shared(name: str, value: T) -> Iterator[T]:
    """Yield ``value`` to the session, then check that no test changed it."""
    before = _snapshot(value)
    yield value
    assert _snapshot(value) == before, f"a test changed the session fixture {name!r}: change a copy instead"


# ------------------------------------------------------------------ robots
@pytest.fixture(scope="session")
def testbed() -> Iterator[FlexibleJointRobot]:
    """The built-in coupled joint 4-5 test-bed ([LeTien2007], Table I)."""
    robot = load_model("testbed-45")
    yield from _shared("testbed", robot)
    assert robot == load_model("testbed-45"), "a test changed the session fixture 'testbed'"


@pytest.fixture(scope="session")
def arm() -> Iterator[FlexibleJointRobot]:
    """The built-in 7-joint medical arm (``medical-7dof``: a URDF through Pinocchio, four joint groups).

    Shared: its rigid body keeps its compiled terms once a simulation built them; a test that needs a
    model with nothing compiled on it loads its own.
    """
    robot = load_model("medical-7dof")
    yield from _shared("arm", robot)
    assert robot == load_model("medical-7dof"), "a test changed the session fixture 'arm'"


@pytest.fixture(scope="session")
def arm_mimo(arm: FlexibleJointRobot) -> Iterator[Gains]:
    """``design_mimo(arm)``: the paper's per-group MIMO design of the arm with its default bandwidth rule."""
    yield from _shared("arm_mimo", design_mimo(arm))


# ------------------------------------------------------------------ designs of the test-bed
@pytest.fixture(scope="session")
def testbed_mimo(testbed: FlexibleJointRobot) -> Iterator[Gains]:
    """``design_mimo(testbed)``: the paper's MIMO design with its default bandwidth rule."""
    yield from _shared("testbed_mimo", design_mimo(testbed))


@pytest.fixture(scope="session")
def testbed_siso(testbed: FlexibleJointRobot) -> Iterator[Gains]:
    """``design_siso(testbed)``: the decentralised design with its default bandwidth rule."""
    yield from _shared("testbed_siso", design_siso(testbed))


@pytest.fixture(scope="session")
def certified_testbed(testbed: FlexibleJointRobot) -> Iterator[CertifiedDesign]:
    """``certified_design(testbed)`` with its default arguments (margin 0.05, the default command budget):
    the fastest certified MIMO design, its certificate and what limited it (seconds to search, so searched once)."""
    yield from _shared("certified_testbed", certified_design(testbed))


# ------------------------------------------------------------------ fj.design of a model, made once
@pytest.fixture(scope="session")
def design_of() -> Iterator[DesignOf]:
    """``design_of(model, certified=False)``: a model loaded from its name or file and ``fj.design`` of it with
    its default arguments (or ``certified=True``), each searched once per session (seconds on an arm) and
    shared by the tests that ask for the same one. At the end of the session each is compared with what it
    held when it was made, so a test that changed one fails there."""
    made: dict[tuple[str, bool], tuple[FlexibleJointRobot, DesignResult]] = {}
    before: dict[tuple[str, bool], Any] = {}

    def get(model: str | Path, certified: bool = False) -> tuple[FlexibleJointRobot, DesignResult]:
        key = (str(model), bool(certified))
        if key not in made:
            robot = load_model(model)
            made[key] = (robot, design(robot, certified=certified))
            before[key] = _snapshot(made[key])
        return made[key]

    yield get
    changed = [key for key, value in made.items() if _snapshot(value) != before[key]]
    assert not changed, f"a test changed the session designs {changed}: change a copy instead"


# ------------------------------------------------------------------ the command line
@pytest.fixture
def cli(capsys: pytest.CaptureFixture[str]) -> Cli:
    """``cli(*argv)``: ``flexjoint argv...`` run in this process (:func:`flexjoint.cli.main`), its exit code and
    what it printed (read with ``capsys``, so each call sees only its own output)."""
    from flexjoint.cli import main

    def run(*argv: str) -> CliResult:
        code = main(list(argv))
        out, err = capsys.readouterr()
        return CliResult(code, out, err)

    return run


@pytest.fixture(scope="session")
def cli_design(tmp_path_factory: pytest.TempPathFactory) -> Iterator[CliDesign]:
    """``cli_design(*argv)``: ``flexjoint design argv... -o FILE`` run in this process once per session for each
    ``argv`` (a certified search on an arm takes seconds), its exit code, what it printed and the file it wrote,
    shared by the tests that run the same command. At the end of the session each file is compared with what
    it held when it was written, so a test that changed one fails there."""
    from flexjoint.cli import main

    root = tmp_path_factory.mktemp("cli-design")
    made: dict[tuple[str, ...], tuple[CliResult, Path, bytes]] = {}

    def run(*argv: str) -> tuple[CliResult, Path]:
        if argv not in made:
            path = root / f"{len(made)}" / "g.json"
            path.parent.mkdir()
            out, err = io.StringIO(), io.StringIO()
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                code = main(["design", *argv, "-o", str(path)])
            made[argv] = (CliResult(code, out.getvalue(), err.getvalue()), path,
                          path.read_bytes() if path.exists() else b"")  # fmt: skip
        result, path, _ = made[argv]
        return result, path

    yield run
    changed = [argv for argv, (_, path, data) in made.items() if (path.read_bytes() if path.exists() else b"") != data]
    assert not changed, f"a test changed the gains files of cli_design {changed}: change a copy instead"
