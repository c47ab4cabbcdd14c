"""The one progress protocol: every long call (a simulation, a batch, a comparison, a robustness study)
reports through a callable that takes a :class:`ProgressEvent`."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["ProgressCallback", "ProgressEvent", "report"]


@dataclass(frozen=True)
class ProgressEvent:
    """How far a long call is.

    Attributes
    ----------
    done, total : float
        Work done and the whole, in ``unit`` (``total`` 0 when it is not known yet).
    unit : str
        What is counted: ``"s"`` (simulated seconds), ``"samples"``, ``"runs"``, ``"steps"``.
    stage : str
        What is being done now, for a person (``"simulating MIMO"``); may be empty.
    """

    done: float
    total: float
    unit: str
    stage: str = ""

    @property
    def fraction(self) -> float | None:
        """``done / total`` in [0, 1], or ``None`` when the total is not known."""
        return None if self.total <= 0 else min(1.0, max(0.0, self.done / self.total))

    def text(self) -> str:
        """One line for a person: ``"simulating MIMO: 2 of 6 steps"``, ``"1 of 2 s"``."""
        count = f"{self.done:.4g} of {self.total:.4g} {self.unit}" if self.total > 0 else f"{self.done:.4g} {self.unit}"
        return f"{self.stage}: {count}" if self.stage else count


#: A progress callback: called with each :class:`ProgressEvent`, its return value ignored.
ProgressCallback = Callable[[ProgressEvent], None]


def report(progress: ProgressCallback | None, done: float, total: float, unit: str, stage: str = "") -> None:
    """Call ``progress`` with one event, if there is a callback."""
    if progress is not None:
        progress(ProgressEvent(float(done), float(total), unit, stage))
