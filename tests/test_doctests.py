"""The ``Examples`` sections of the public API run as doctests.

:data:`WITH_EXAMPLES` are the public functions that must have a numpydoc ``Examples`` section:
the ten used in the most files of README.md, docs/, examples/ and tests/ when the list was made
(ties broken by the number of calls), ``certified_design`` left out because its search takes
too long for an example. Extend the list when another function gets an example. Every other
public function or method that has an example is run as well.

An example imports what it uses (it runs with empty globals, as a user would paste it), prints
figures rounded and with their units in a comment, and takes a second or two. Output is
compared with ``ELLIPSIS | NORMALIZE_WHITESPACE``.
"""

from __future__ import annotations

import doctest
import inspect
import itertools
from collections.abc import Callable
from typing import Any

import pytest

import flexjoint
from public_api import public_callables

#: Public functions (names in ``flexjoint``) whose docstrings must carry a doctest example.
WITH_EXAMPLES: tuple[str, ...] = (
    "load_model",
    "design_mimo",
    "simulate",
    "certify",
    "step",
    "trajectory",
    "design_siso",
    "compare",
    "save_model",
    "metrics",
)

FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def examples(func: Callable[..., Any], name: str) -> list[doctest.DocTest]:
    """The doctests in ``func``'s own docstring (not its module's), with empty globals."""
    found = doctest.DocTestFinder(recurse=False).find(func, name, globs={})
    return [test for test in found if test.examples]


def run_examples(tests: list[doctest.DocTest]) -> tuple[int, str]:
    """Run doctests; the number of failed examples and the runner's report of them."""
    runner = doctest.DocTestRunner(verbose=False, optionflags=FLAGS)  # not verbose under pytest -v
    report: list[str] = []
    failed = 0
    for test in tests:
        failed += runner.run(test, out=report.append).failed
    return failed, "".join(report)


def has_examples_section(func: Callable[..., Any]) -> bool:
    lines = (inspect.getdoc(func) or "").splitlines()
    return any(a.strip() == "Examples" and b.strip() == "-" * len("Examples") for a, b in itertools.pairwise(lines))


@pytest.mark.parametrize("name", WITH_EXAMPLES)
def test_listed_function_has_a_passing_example(name: str) -> None:
    func = getattr(flexjoint, name)
    tests = examples(func, name)
    assert tests and has_examples_section(func), f"flexjoint.{name} has no Examples section with a doctest"
    failed, report = run_examples(tests)
    assert failed == 0, f"flexjoint.{name}: {failed} example(s) failed\n{report}"


OTHERS = [(name, func) for name, func in public_callables() if name not in WITH_EXAMPLES and examples(func, name)]


@pytest.mark.parametrize(("name", "func"), OTHERS, ids=[name for name, _ in OTHERS])
def test_other_examples_pass(name: str, func: Callable[..., Any]) -> None:
    failed, report = run_examples(examples(func, name))
    assert failed == 0, f"flexjoint.{name}: {failed} example(s) failed\n{report}"


def test_the_list_names_public_functions() -> None:
    assert len(set(WITH_EXAMPLES)) == len(WITH_EXAMPLES) >= 10
    for name in WITH_EXAMPLES:
        assert name in flexjoint.__all__ and inspect.isfunction(getattr(flexjoint, name)), name


def _good() -> None:
    """Adds.

    Examples
    --------
    >>> 1 + 1
    2
    """


def _bad() -> None:
    """Adds wrongly.

    Examples
    --------
    >>> 1 + 1
    3
    """


def test_the_runner_catches_a_wrong_example() -> None:
    assert run_examples(examples(_good, "_good")) == (0, "")
    failed, report = run_examples(examples(_bad, "_bad"))
    assert failed == 1 and "Expected:\n    3\nGot:\n    2" in report
    assert has_examples_section(_good) and not has_examples_section(test_the_runner_catches_a_wrong_example)
    assert examples(test_the_runner_catches_a_wrong_example, "none") == []
