"""An attribute kept under its earlier name: :class:`DeprecatedAlias` reads the new one and warns."""

from __future__ import annotations

import warnings
from typing import Any

__all__ = ["DeprecatedAlias"]


class DeprecatedAlias:
    """A read-only class attribute that returns ``getattr(obj, new)`` with a :class:`DeprecationWarning`
    ``"<Class>.<old> is deprecated, use <Class>.<new>"`` (``old`` is the name it is assigned to).

    Parameters
    ----------
    new
        The attribute's current name.
    """

    def __init__(self, new: str) -> None:
        self.new = new
        self.old = new
        self.owner = ""
        self.__doc__ = f"Deprecated name of :attr:`{new}`."

    def __set_name__(self, owner: type, name: str) -> None:
        self.old, self.owner = name, owner.__name__

    def __get__(self, obj: object, objtype: type | None = None) -> Any:
        if obj is None:
            return self
        warnings.warn(
            f"{self.owner}.{self.old} is deprecated, use {self.owner}.{self.new}", DeprecationWarning, stacklevel=2
        )
        return getattr(obj, self.new)
