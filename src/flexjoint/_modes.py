"""The modes a user picks by name: one type each, checked in one place, shown by the command line as choices.

Each is a ``str`` enumeration, so a member equals its name (``Method.MIMO == "mimo"``), prints as it
(``str(Method.MIMO) == "mimo"``) and serialises to JSON as it; functions that take a mode accept the
plain string as well and turn it into the member with :meth:`Choice.parse`, which raises the one
clear error for anything else.
"""

from __future__ import annotations

from enum import Enum
from typing import TypeVar

from .errors import ValidationError

__all__ = ["Choice", "Compensation", "Integration", "Method"]

C = TypeVar("C", bound="Choice")


class Choice(str, Enum):
    """A mode chosen by name (the base of :class:`Method`, :class:`Compensation`, :class:`Integration`)."""

    def __str__(self) -> str:
        return str(self.value)

    @classmethod
    def names(cls) -> list[str]:
        """The accepted names, in definition order."""
        return [str(m.value) for m in cls]

    @classmethod
    def expected(cls) -> str:
        """What an error message says was expected: ``'a' or 'b'``, or ``one of ['a', 'b', 'c']``."""
        names = cls.names()
        return " or ".join(repr(v) for v in names) if len(names) == 2 else f"one of {names}"

    @classmethod
    def parse(cls: type[C], value: object, name: str, error: type[ValidationError] = ValidationError) -> C:
        """The member named ``value`` (a member or its string).

        Parameters
        ----------
        value
            A member, or the string of one (``"mimo"``).
        name
            The argument's name, for the error message.
        error
            The error to raise for anything else: :class:`~flexjoint.errors.ValidationError` or a subclass.

        Raises
        ------
        ValidationError
            (or ``error``, a subclass) naming ``name``, the accepted names and what came.
        """
        if isinstance(value, cls):
            return value
        if isinstance(value, str):
            for member in cls:
                if member.value == value:
                    return member
        raise error(name, cls.expected(), repr(value))


class Method(Choice):
    """How a controller is designed: ``"mimo"`` (modal decoupling of each joint group) or ``"siso"`` (per joint)."""

    MIMO = "mimo"
    SISO = "siso"


class Compensation(Choice):
    """Friction compensation of a simulated run: none, the true friction cancelled, or the friction observer."""

    NONE = "none"
    EXACT = "exact"
    OBSERVER = "observer"


class Integration(Choice):
    """How a URDF robot's rigid body enters the compiled loop (docs/simulation.md)."""

    FAST = "fast"
    EXACT = "exact"
    PER_PERIOD = "per-period"
