"""Every parameter of the public API is documented in its docstring's numpydoc ``Parameters`` section.

The API is what ``flexjoint.__all__`` exports: its functions, and the public methods, class
methods and static methods defined on its classes (exceptions excluded). A parameter counts as
documented when a line of the ``Parameters`` section, at the section's indentation, names it:
``name``, ``a, b`` or ``name : type``. ``self``, ``cls``, ``*args`` and ``**kwargs`` are not
checked. One test per function, so that a failure names the function and what it misses.
"""

from __future__ import annotations

import inspect
import re
from collections.abc import Callable
from typing import Any

import pytest

from public_api import public_callables

#: A numpydoc section header: a title line and a line of dashes at the same indentation.
_DASHES = re.compile(r"\s*-{3,}\s*")


def documented_parameters(doc: str) -> set[str]:
    """The names the ``Parameters`` section of a (cleaned) docstring lists; empty without one."""
    lines = doc.splitlines()
    heads = [i for i in range(len(lines) - 1) if _is_header(lines[i], lines[i + 1])]
    start = next((i for i in heads if lines[i].strip() == "Parameters"), None)
    if start is None:
        return set()
    indent = _indent(lines[start])
    stop = next((i for i in heads if i > start), len(lines))
    names: set[str] = set()
    for line in lines[start + 2 : stop]:
        if line.strip() and _indent(line) == indent:
            for part in line.split(":")[0].split(","):
                names.add(part.strip().lstrip("*"))
    return names


def undocumented(func: Callable[..., Any]) -> list[str]:
    """The parameters of ``func``'s signature that its docstring's ``Parameters`` section does not name."""
    listed = documented_parameters(inspect.getdoc(func) or "")
    skip = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
    params = inspect.signature(func).parameters.values()
    return [p.name for p in params if p.name not in ("self", "cls") and p.kind not in skip and p.name not in listed]


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _is_header(title: str, underline: str) -> bool:
    return bool(title.strip()) and _DASHES.fullmatch(underline) is not None and _indent(title) == _indent(underline)


PUBLIC = public_callables()


@pytest.mark.parametrize(("name", "func"), PUBLIC, ids=[name for name, _ in PUBLIC])
def test_parameters_documented(name: str, func: Callable[..., Any]) -> None:
    missing = undocumented(func)
    assert not missing, f"{name}: parameters missing from the docstring's Parameters section: {', '.join(missing)}"


def test_the_api_is_found() -> None:
    names = {name for name, _ in PUBLIC}
    # a function, a method, a class method and a method of a frozen dataclass
    assert {"certify", "Friction.torque", "Friction.create", "FlexibleJointRobot.mass_matrix"} <= names
    assert not any(name.split(".")[0].endswith("Error") for name in names)
    assert not any(name.split(".")[-1].startswith("_") for name in names)


def _one_missing(robot: object, gains: object, q_d: object = None, *, gravity: bool = True) -> None:
    """Something.

    Parameters
    ----------
    robot, gains
        Plant and controller.
    q_d : numpy.ndarray, optional
        Desired position [rad]; this line names ``gravity``
        gravity
        (an indented line is description, not an entry).

    Returns
    -------
    gravity
        A section after Parameters does not document a parameter.
    """


class _Methods:
    def method(self, x: float, *args: object, **kwargs: object) -> None:
        """A method.

        Parameters
        ----------
        x
            A value.
        """

    @classmethod
    def make(cls, y: float) -> None:
        """No Parameters section."""

    @staticmethod
    def pure(z: float) -> None:
        """Also none.

        Notes
        -----
        z
            Named in another section only.
        """


def test_checker_catches_a_missing_parameter() -> None:
    assert undocumented(_one_missing) == ["gravity"]
    assert documented_parameters(inspect.getdoc(_one_missing) or "") == {"robot", "gains", "q_d"}
    assert undocumented(_Methods.method) == []  # self, *args and **kwargs are not checked
    assert undocumented(_Methods.make) == ["y"]  # cls is not checked
    assert undocumented(_Methods.pure) == ["z"]
    assert undocumented(lambda: None) == []


def test_checker_reads_an_indented_docstring() -> None:
    doc = "Summary.\n\n    Parameters\n    ----------\n    a, b : float\n        Values.\n    c\n"
    assert documented_parameters(doc) == {"a", "b", "c"}
    assert documented_parameters("Summary only.") == set()
