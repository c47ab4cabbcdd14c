"""The public API as the documentation tests see it: ``flexjoint.__all__``'s functions and methods."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import flexjoint


def public_callables() -> list[tuple[str, Callable[..., Any]]]:
    """``(name, function)`` for every function of ``flexjoint.__all__`` and every public method, class
    method and static method defined on its classes (exceptions excluded), in ``__all__`` order."""
    out: list[tuple[str, Callable[..., Any]]] = []
    for name in flexjoint.__all__:
        obj = getattr(flexjoint, name)
        if inspect.isfunction(obj):
            out.append((name, obj))
        elif inspect.isclass(obj) and not issubclass(obj, BaseException):
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                if isinstance(member, (classmethod, staticmethod)):
                    out.append((f"{name}.{attr}", member.__func__))
                elif inspect.isfunction(member):
                    out.append((f"{name}.{attr}", member))
    return out
