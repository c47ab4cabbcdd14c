"""The column and unit map of a measurement file: which of its columns holds each signal, in which unit.

A YAML file of exactly this form (``flexjoint identify FILE --model M --columns MAP.yaml``)::

    time: {column: Time, unit: ms}           # s, ms, us, epoch s, epoch ms
    signals:
      current_1: {column: I_M1, unit: mA}    # A, mA
      theta_m_1: {column: Enc_M1, unit: deg} # rad, deg, counts (with counts_per_rev: N)
      tau_1: {column: JTS_1, unit: N m}      # N m, N mm
      q_1: {column: Enc_L1, unit: deg}
      # ... every signal the model needs; scale: and offset: optional numbers

The signals are named as in the CSV format of :mod:`flexjoint.identification.data` (``current_k``,
``theta_m_k`` per motor, ``tau_j``, ``q_j`` per joint, counted from 1; ``controller_current_k`` for a
closed-loop record, all or none), or by the model's joint names (``tau_j4``, ``q_j4``). A value is
converted as ``SI = factor(unit) (scale raw + offset)``: ``scale`` and ``offset`` are in the column's
unit (a reversed sensor: ``scale: -1``). ``epoch`` times are absolute (seconds or milliseconds since
1970): the record's time then starts at its first sample.

Without a map, a file's columns are found by the format's names, by the model's joint names
(``tau_j4``) and by the joints' numbers in the model (``tau_4`` for joint ``j4``), in SI units
(:func:`default_map`). Unknown keys, missing signals and unknown units are refused naming the key
(:class:`~flexjoint.errors.ModelFileError`).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import FloatArray
from ..errors import DataError, ModelFileError
from ..model.robot import FlexibleJointRobot

__all__ = ["ANGLE_UNITS", "CURRENT_UNITS", "TIME_UNITS", "TORQUE_UNITS", "ColumnMap", "ColumnSpec", "default_map",
           "load_column_map", "map_for", "parse_column_map", "signal_names"]

#: unit -> SI factor [s per unit]
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "epoch s": 1.0, "epoch ms": 1e-3}
#: [A per unit]
CURRENT_UNITS = {"A": 1.0, "mA": 1e-3}
#: [rad per unit]; ``counts`` needs ``counts_per_rev``
ANGLE_UNITS = {"rad": 1.0, "deg": float(np.pi / 180.0), "counts": 0.0}
#: [N m per unit]
TORQUE_UNITS = {"N m": 1.0, "N mm": 1e-3}
#: signal prefix -> the units it takes and what it is
_KINDS: dict[str, tuple[dict[str, float], str]] = {
    "current": (CURRENT_UNITS, "a current"), "controller_current": (CURRENT_UNITS, "a current"),
    "theta_m": (ANGLE_UNITS, "an angle"), "q": (ANGLE_UNITS, "an angle"), "tau": (TORQUE_UNITS, "a torque"),
}  # fmt: skip
_ENTRY_KEYS = ("column", "unit", "scale", "offset", "counts_per_rev")


def _norm_unit(text: str) -> str:
    """``Nm``, ``N*m``, ``N·m``, ``N.m`` -> ``N m``; ``Nmm`` -> ``N mm``; other text stripped."""
    t = " ".join(str(text).split())
    compact = re.sub(r"[\s*·.]", "", t)
    return {"Nm": "N m", "Nmm": "N mm", "epochs": "epoch s", "epochms": "epoch ms"}.get(compact, t)


@dataclass(frozen=True)
class ColumnSpec:
    """Where one signal is and how to convert it.

    Attributes
    ----------
    signal : str
        ``t``, ``current_1``, ``tau_2``, ...
    column : str
        The file's column.
    unit : str
        Its unit, one of the kind's (module doc).
    factor : float
        SI per unit.
    scale, offset : float
        ``SI = factor (scale raw + offset)``.
    """

    signal: str
    column: str
    unit: str
    factor: float
    scale: float = 1.0
    offset: float = 0.0

    def convert(self, raw: FloatArray) -> FloatArray:
        """The column's values in SI units.

        Parameters
        ----------
        raw
            The file's values, in :attr:`unit`.
        """
        if self.scale == 1.0 and self.offset == 0.0:
            return raw if self.factor == 1.0 else np.asarray(raw * self.factor)
        return np.asarray((self.scale * raw + self.offset) * self.factor)


@dataclass(frozen=True)
class ColumnMap:
    """The signals of a record and where they are (module doc).

    Attributes
    ----------
    time : ColumnSpec
    signals : dict
        Signal -> :class:`ColumnSpec`, in the format's order.
    source : str
        The map file, or ``<default>``.
    epoch : bool
        The time is absolute (``epoch s``, ``epoch ms``).
    """

    time: ColumnSpec
    signals: dict[str, ColumnSpec]
    source: str = "<default>"
    epoch: bool = False

    @property
    def columns(self) -> list[str]:
        """The file's columns the map reads, time first (each once)."""
        return list(dict.fromkeys([self.time.column, *(s.column for s in self.signals.values())]))

    def stated(self, signal: str) -> str:
        """``signal`` with its column and unit, for messages: ``current_1 (column I_M1, mA)``.

        Parameters
        ----------
        signal
            ``t`` or a signal of :attr:`signals`.
        """
        s = self.time if signal == "t" else self.signals[signal]
        return f"{signal} (column {s.column}, {s.unit})"


def signal_names(n: int, closed_loop: bool = False) -> list[str]:
    """The signals of a record for ``n`` motors and joints: ``current_k``, ``theta_m_k``, ``tau_j``, ``q_j``
    (and ``controller_current_k``).

    Parameters
    ----------
    n
        Motors (= joints).
    closed_loop
        With the controller's share of the current.
    """
    out = [f"{p}_{k}" for p in ("current", "theta_m", "tau", "q") for k in range(1, n + 1)]
    return out + ([f"controller_current_{k}" for k in range(1, n + 1)] if closed_loop else [])


def _aliases(joints: Sequence[str]) -> dict[str, str]:
    """Other names of the joint signals: ``tau_j4`` -> ``tau_1`` by the joint's name, and ``tau_4`` -> ``tau_1`` by
    the number the joint's name ends in, where that number is not another joint's place."""
    n = len(joints)
    out: dict[str, str] = {}
    for j, name in enumerate(joints):
        for p in ("tau", "q"):
            out[f"{p}_{name}"] = f"{p}_{j + 1}"
            m = re.search(r"(\d+)$", name)
            if m and not 1 <= int(m.group(1)) <= n:
                out[f"{p}_{int(m.group(1))}"] = f"{p}_{j + 1}"
    return out


def default_map(header: Sequence[str], n: int, joints: Sequence[str]) -> ColumnMap:
    """The map of a file without one: the format's names, or the joints' names and numbers (module doc), in SI.

    Parameters
    ----------
    header
        The file's column names.
    n
        Motors (= joints).
    joints
        The model's joint names, in its order.
    """
    have = set(header)
    alias = _aliases(joints)
    by_signal: dict[str, str] = {}
    for name in header:
        if name in alias and alias[name] not in have:
            by_signal.setdefault(alias[name], name)
    closed = all(f"controller_current_{k}" in have for k in range(1, n + 1))
    signals = {}
    for sig in signal_names(n, closed):
        col = sig if sig in have else by_signal.get(sig, sig)
        unit = "A" if sig.startswith(("current", "controller")) else "N m" if sig.startswith("tau") else "rad"
        signals[sig] = ColumnSpec(sig, col, unit, 1.0)
    return ColumnMap(ColumnSpec("t", "t", "s", 1.0), signals)


def _number(value: Any, source: str, key: str, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise ModelFileError(source, key, f"expected {what}, got {value!r}")
    return float(value)


def _entry(data: Any, signal: str, units: Mapping[str, float], what: str, source: str, key: str) -> ColumnSpec:
    """One entry ``{column, unit, scale?, offset?, counts_per_rev?}`` of the map, checked."""
    if not isinstance(data, Mapping):
        raise ModelFileError(source, key, f"expected a mapping {{column: NAME, unit: UNIT}}, got {data!r}")
    for k in data:
        if k not in _ENTRY_KEYS:
            raise ModelFileError(source, f"{key}.{k}", f"expected one of the keys {', '.join(_ENTRY_KEYS)}, got {k!r}")
    for k in ("column", "unit"):
        if k not in data:
            raise ModelFileError(source, f"{key}.{k}", "expected it (the file's column and its unit), got nothing")
    column = data["column"]
    if isinstance(column, bool) or not isinstance(column, (str, int)) or not str(column).strip():
        raise ModelFileError(source, f"{key}.column", f"expected a column name, got {column!r}")
    unit = _norm_unit(data["unit"])
    if unit not in units:
        raise ModelFileError(source, f"{key}.unit", f"expected {what}'s unit, one of {', '.join(units)}, got "
                             f"{data['unit']!r}")  # fmt: skip
    factor = units[unit]
    if unit == "counts":
        if "counts_per_rev" not in data:
            raise ModelFileError(source, f"{key}.counts_per_rev", "expected the encoder's counts per revolution with "
                                 "unit counts, got nothing")  # fmt: skip
        cpr = _number(data["counts_per_rev"], source, f"{key}.counts_per_rev", "a positive number of counts")
        if cpr <= 0:
            raise ModelFileError(source, f"{key}.counts_per_rev", f"expected a positive number of counts, got {cpr:g}")
        factor = 2.0 * np.pi / cpr
    elif "counts_per_rev" in data:
        raise ModelFileError(source, f"{key}.counts_per_rev", f"expected it only with unit counts, got unit {unit}")
    scale = _number(data.get("scale", 1.0), source, f"{key}.scale", "a number")
    offset = _number(data.get("offset", 0.0), source, f"{key}.offset", "a number")
    if scale == 0.0:
        raise ModelFileError(source, f"{key}.scale", "expected a scale other than 0, got 0")
    return ColumnSpec(signal, str(column), unit, float(factor), scale, offset)


def parse_column_map(data: Any, n: int, joints: Sequence[str], source: str = "<map>") -> ColumnMap:
    """A column map from its YAML content (module doc), checked against a model of ``n`` joints.

    Parameters
    ----------
    data
        The file's content.
    n
        Motors (= joints) of the model.
    joints
        The model's joint names (``tau_j4`` for ``tau_1``).
    source
        The map file, for messages.

    Raises
    ------
    ModelFileError
        Naming the key: an unknown key or signal, a missing signal, an unknown unit, a bad number.
    """
    if not isinstance(data, Mapping):
        raise ModelFileError(source, "", "expected a mapping with the keys time and signals, got "
                             f"{type(data).__name__}")
    for k in data:
        if k not in ("time", "signals"):
            raise ModelFileError(source, str(k), f"expected only the keys time and signals, got {k!r}")
    for k in ("time", "signals"):
        if k not in data:
            raise ModelFileError(source, k, "expected it, got nothing")
    time = _entry(data["time"], "t", TIME_UNITS, "a time", source, "time")
    sigs = data["signals"]
    if not isinstance(sigs, Mapping):
        raise ModelFileError(source, "signals", f"expected a mapping signal -> {{column, unit}}, got {sigs!r}")
    known = signal_names(n, True)
    alias = {a: s for a, s in _aliases(joints).items() if a not in known}
    signals: dict[str, ColumnSpec] = {}
    for key, entry in sigs.items():
        sig = alias.get(str(key), str(key))
        if sig not in known:
            raise ModelFileError(source, f"signals.{key}", f"expected a signal of the model's {n} joints ("
                                 f"{', '.join(signal_names(n))}, controller_current_k, or tau_/q_ with a joint's name: "
                                 f"{', '.join(joints)}), got {key!r}")  # fmt: skip
        if sig in signals:
            raise ModelFileError(source, f"signals.{key}", f"expected each signal once, got {sig} twice")
        units, what = _KINDS[sig.rsplit("_", 1)[0]]
        signals[sig] = _entry(entry, sig, units, what, source, f"signals.{key}")
    missing = [s for s in signal_names(n) if s not in signals]
    if missing:
        raise ModelFileError(source, f"signals.{missing[0]}", f"expected every signal the model needs, got none for "
                             f"{', '.join(missing)}")  # fmt: skip
    ctrl = [s for s in signals if s.startswith("controller_current")]
    if ctrl and len(ctrl) < n:
        absent = [f"controller_current_{k}" for k in range(1, n + 1) if f"controller_current_{k}" not in signals]
        raise ModelFileError(source, f"signals.{absent[0]}", "expected all of controller_current_1.."
                             f"controller_current_{n} (a closed-loop record) or none, got none for it")  # fmt: skip
    order = [s for s in known if s in signals]
    return ColumnMap(time, {s: signals[s] for s in order}, source, time.unit.startswith("epoch"))


def load_column_map(path: str | Path, n: int, joints: Sequence[str]) -> ColumnMap:
    """Read a column map file (module doc).

    Parameters
    ----------
    path
        The YAML file.
    n
        Motors (= joints) of the model.
    joints
        The model's joint names.

    Returns
    -------
    ColumnMap

    Raises
    ------
    ModelFileError
        For a file that cannot be read as YAML, and as :func:`parse_column_map`.
    """
    from .._input import read_text, yaml_load

    src = str(path)
    return parse_column_map(yaml_load(read_text(path, "column map (YAML)"), src), n, joints, src)


def map_for(columns: str | Path | ColumnMap | dict[str, Any] | None, names: list[str], robot: FlexibleJointRobot,
             source: str) -> ColumnMap:  # fmt: skip
    """The column map to read ``names`` (of the record ``source``) with: the one given (a file, its content, a map)
    or the default (a closed-loop record's ``controller_current_1 .. controller_current_n`` all or none)."""
    if columns is None:
        cmap = default_map(names, robot.n, robot.joints)
        share = [f"controller_current_{k}" for k in range(1, robot.n + 1)]
        have = [c for c in share if c in names]
        if have and len(have) < len(share):
            raise DataError(source, f"all of the columns {', '.join(share)} (a closed-loop record) or "
                            "none", f"missing {', '.join(c for c in share if c not in names)}")  # fmt: skip
        return cmap
    if isinstance(columns, ColumnMap):
        return columns
    if isinstance(columns, dict):
        return parse_column_map(columns, robot.n, robot.joints, "<column map>")
    return load_column_map(columns, robot.n, robot.joints)
