"""How a test-bed records its signals: torque-sensor offsets and signal delays (part of the robot).

The measurement model of identification (:mod:`flexjoint.identification`). Against
the commanded motor current ``i(t)``, which is the time reference, each recorded
column ``s`` is the true signal ``d_s`` seconds late, and each torque column has a
constant offset ``o_j``::

    theta_m_k(t) = theta_m,k(t - d_theta_m_k)                  (+ quantisation)
    tau_j(t)     = tau_j(t - d_tau_j) + o_j                     (+ noise)
    q_j(t)       = q_j(t - d_q_j)                               (+ quantisation)

Columns are named as in the measurement CSV (:func:`~flexjoint.identification.data.columns_for`):
``theta_m_k`` per motor, ``tau_j`` and ``q_j`` per joint, counted from 1 in the
model's order. A model file may carry them in its ``measurement:`` section (the
identified model file does)::

    measurement:
      offsets: {tau_1: 0.3}                      # [N m]
      delays_s: {tau_1: 0.001, tau_2: 0.001}     # [s], late against the current

They describe the recording only: :func:`~flexjoint.identification.simulate_experiment`
applies them; the closed-loop simulator and the design do not (a controller's own
sensor chain is :class:`~flexjoint.model.sensors.Sensors`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._checks import FloatArray
from ..errors import ValidationError

__all__ = ["MAX_DELAY_S", "MAX_OFFSET", "MeasurementChain", "delay_columns", "offset_columns"]

#: Largest delay a recording may have [s]: beyond it the record and the current are not one experiment.
MAX_DELAY_S = 1.0
#: Largest torque-sensor offset [N m] (a torque sensor's range, as in the measurement checks).
MAX_OFFSET = 1e7


def offset_columns(n: int) -> list[str]:
    """The columns that may have an offset: ``tau_1 .. tau_n``."""
    return [f"tau_{j}" for j in range(1, n + 1)]


def delay_columns(n: int) -> list[str]:
    """The columns that may be late: ``theta_m_1 .. theta_m_n, tau_1 .. tau_n, q_1 .. q_n``."""
    return [f"{p}_{k}" for p in ("theta_m", "tau", "q") for k in range(1, n + 1)]


def _entries(data: Any, where: str, allowed: list[str], limit: float, unit: str) -> dict[str, float]:
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise ValidationError(where, f"a mapping from column names ({', '.join(allowed)}) to values [{unit}]",
                              type(data).__name__)  # fmt: skip
    out: dict[str, float] = {}
    for key, v in data.items():
        if key not in allowed:
            raise ValidationError(f"{where}.{key}", f"a column name, one of {allowed}", repr(key))
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (np.isfinite(v) and abs(v) <= limit):
            raise ValidationError(f"{where}.{key}", f"a finite value within +-{limit:g} {unit}", repr(v))
        out[str(key)] = float(v)
    return out


@dataclass(frozen=True)
class MeasurementChain:
    """Torque-sensor offsets and signal delays of a recording (module doc).

    Attributes
    ----------
    offsets : dict[str, float]
        ``tau_j`` -> offset [N m] added to the reading; missing columns have none.
    delays_s : dict[str, float]
        ``theta_m_k`` / ``tau_j`` / ``q_j`` -> delay [s] against the commanded current
        (negative: the column is early); missing columns are on time.
    """

    offsets: dict[str, float] = field(default_factory=dict)
    delays_s: dict[str, float] = field(default_factory=dict)

    @classmethod
    def create(
        cls, n: int, offsets: Mapping[str, float] | None = None, delays_s: Mapping[str, float] | None = None,
        where: str = "measurement",
    ) -> MeasurementChain:  # fmt: skip
        """A checked chain for ``n`` joints; messages name ``where.offsets.<column>`` and so on.

        Raises
        ------
        ValidationError
            For a column the robot does not have (or that cannot have an offset), a
            value that is not finite, an offset beyond :data:`MAX_OFFSET` N m or a delay
            beyond :data:`MAX_DELAY_S` s.
        """
        off = _entries(offsets, f"{where}.offsets", offset_columns(n), MAX_OFFSET, "N m")
        dly = _entries(delays_s, f"{where}.delays_s", delay_columns(n), MAX_DELAY_S, "s")
        return cls({k: v for k, v in off.items() if v != 0.0}, {k: v for k, v in dly.items() if v != 0.0})

    @property
    def is_ideal(self) -> bool:
        """No offset and no delay."""
        return not self.offsets and not self.delays_s

    def offset_vector(self, n: int) -> FloatArray:
        """Offsets [N m] of ``tau_1 .. tau_n``, shape ``(n,)``."""
        return np.array([self.offsets.get(c, 0.0) for c in offset_columns(n)])

    def delay_vector(self, n: int) -> FloatArray:
        """Delays [s] in the order of :func:`delay_columns`, shape ``(3 n,)``."""
        return np.array([self.delays_s.get(c, 0.0) for c in delay_columns(n)])

    def to_dict(self) -> dict[str, Any]:
        """The ``measurement:`` entry of a model file."""
        out: dict[str, Any] = {}
        if self.offsets:
            out["offsets"] = dict(self.offsets)
        if self.delays_s:
            out["delays_s"] = dict(self.delays_s)
        return out
