"""The result of a closed-loop simulation: named, unit-documented signals and the run's metadata."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import FloatArray
from .._json import jsonable
from ..errors import ValidationError

__all__ = ["ALWAYS", "OPTIONAL_SIGNALS", "SERIES", "SIGNALS", "LazySeries", "SimulationResult", "load_result"]

#: Every signal: (description, unit, coordinates). All have shape (N, n) except ``t`` (N,).
SIGNALS: dict[str, tuple[str, str, str]] = {
    "q_d": ("desired link position", "rad", "link"),
    "theta_d": ("desired motor position, eq. 39 (controller's model)", "rad", "link"),
    "q": ("link position", "rad", "link"),
    "dq": ("link velocity", "rad/s", "link"),
    "theta_m": ("motor position", "rad", "motor"),
    "dtheta_m": ("motor velocity", "rad/s", "motor"),
    "theta": ("motor position, T theta_m", "rad", "link"),
    "dtheta": ("motor velocity, T dtheta_m", "rad/s", "link"),
    "tau": ("joint torque K (theta - q)", "N m", "link"),
    "tau_ext": ("external link-side torque", "N m", "link"),
    "tau_ext_estimate": ("external torque estimated by the collision observer", "N m", "link"),
    "u_m": ("motor torque command (after saturation)", "N m", "motor"),
    "tau_fric_m": ("friction torque on the motors", "N m", "motor"),
    "friction_estimate_m": ("friction compensation added by the controller", "N m", "motor"),
    "theta_m_measured": ("encoder reading", "rad", "motor"),
    "dtheta_m_estimated": ("controller's motor velocity", "rad/s", "motor"),
    "tau_measured": ("torque sensor reading", "N m", "link"),
    "dtau_estimated": ("controller's joint torque rate", "N m/s", "link"),
    "stuck": ("motor held by static friction (1) or slipping (0)", "-", "motor"),
}

#: The signals a run has only when asked for: the collision observer's estimate (``collision=``)
OPTIONAL_SIGNALS = ("tau_ext_estimate",)
#: The signals every closed-loop run has, in order
ALWAYS = tuple(name for name in SIGNALS if name not in OPTIONAL_SIGNALS)

#: Every series that is not one value per joint: (description, unit, column names); shape (N, len(columns)).
SERIES: dict[str, tuple[str, str, tuple[str, ...]]] = {
    "frame_position": ("the interaction frame's origin, base axes", "m", ("frame_x", "frame_y", "frame_z")),
    "frame_rotation": ("the interaction frame's rotation vector log(R), base axes", "rad",
                       ("frame_rx", "frame_ry", "frame_rz")),
    "interaction_wrench": ("the wrench on the arm at the frame (pushes and the wall), base axes", "N, N m",
                           ("force_x", "force_y", "force_z", "moment_x", "moment_y", "moment_z")),
    "energy": ("the storage function's terms (docs/impedance.md) and their sum", "J",
               ("energy_link_kinetic", "energy_motor_kinetic", "energy_elastic", "energy_gravity",
                "energy_controller", "energy_storage")),
}  # fmt: skip


#: The file formats of :meth:`SimulationResult.save`, by suffix.
SAVERS = (".npz", ".csv")


class LazySeries(Mapping[str, FloatArray]):
    """Series whose names are known and whose values are computed on first use (an impedance run's energy terms
    take a Python loop over the periods: a run that never reads them does not pay for them). Pickled as the plain
    mapping of its values.

    Parameters
    ----------
    names
        The series it holds, keys of :data:`SERIES`.
    make
        ``make()``: every series by name.
    """

    def __init__(self, names: tuple[str, ...], make: Callable[[], dict[str, FloatArray]]) -> None:
        self._names, self._make = names, make
        self._values: dict[str, FloatArray] | None = None

    def __getitem__(self, key: str) -> FloatArray:
        if key not in self._names:
            raise KeyError(key)
        if self._values is None:
            self._values = self._make()
        return self._values[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return (dict, (dict(self.items()),))


@dataclass(eq=False)
class SimulationResult:
    """Signals sampled at the controller rate, and how the run was made.

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Sample times [s].
    signals : dict of str to numpy.ndarray, each of shape (N, n)
        See :data:`SIGNALS` for names, units and coordinates.
    joints : tuple of str
        Link order; motor ``k`` is column ``k`` of the motor signals.
    metadata : dict
        Everything needed to reproduce the run (model, gains, scenario, rates, seed, ...).
    series : mapping of str to numpy.ndarray
        What is not one value per joint (:data:`SERIES`): an impedance run's frame pose, the wrench on the arm and
        the energy terms (a :class:`LazySeries`, computed when first read); empty for others.
    """

    t: FloatArray
    signals: dict[str, FloatArray]
    joints: tuple[str, ...]
    metadata: dict[str, Any] = field(default_factory=dict)
    series: Mapping[str, FloatArray] = field(default_factory=dict)

    def __getattr__(self, name: str) -> FloatArray:
        for where in ("signals", "series"):
            got = self.__dict__.get(where, {})
            if name in got:
                return got[name]
        raise AttributeError(name)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)

    @property
    def warnings(self) -> list[str]:
        """One line per sign of an unstable or overdriven loop (``metadata["health"]``,
        :mod:`~flexjoint.simulation.health`); empty for a healthy run."""
        from .health import describe

        return [describe(f) for f in self.metadata.get("health", [])]

    def unit(self, name: str) -> str:
        """The unit of a signal.

        Parameters
        ----------
        name
            A signal's name, a key of :data:`SIGNALS` (``"q"``, ``"tau"``, ``"u_m"``, ...).

        Returns
        -------
        str
            Its unit (``"rad"``, ``"N m"``, ...; ``"-"`` for a flag).

        Raises
        ------
        KeyError
            For a name that is no signal.
        """
        return SIGNALS[name][1] if name in SIGNALS else SERIES[name][1]

    def column_names(self) -> list[str]:
        """``t`` then ``<signal>_<joint>`` for link signals and ``<signal>_<k>`` (1-based) for motor signals."""
        cols = ["t"]
        for name in SIGNALS:
            if name in self.signals:
                coord = SIGNALS[name][2]
                cols += [f"{name}_{j}" if coord == "link" else f"{name}_{k + 1}" for k, j in enumerate(self.joints)]
        for name, (_, _, columns) in SERIES.items():
            if name in self.series:
                cols += list(columns)
        return cols

    def as_table(self) -> FloatArray:
        """All signals side by side, shape ``(N, 1 + n * signals)``, columns as :meth:`column_names`."""
        parts = [self.t[:, None]] + [self.signals[name] for name in SIGNALS if name in self.signals]
        parts += [self.series[name] for name in SERIES if name in self.series]
        return np.hstack(parts)

    def to_dataframe(self) -> Any:
        """A pandas DataFrame with one column per signal and joint (see :meth:`column_names`)."""
        import pandas as pd

        return pd.DataFrame(self.as_table(), columns=self.column_names())

    def save(self, path: str | Path) -> Path:
        """Write the result to ``path`` in the format its suffix names: ``.npz`` (:meth:`save_npz`) or ``.csv``
        (:meth:`save_csv`); :func:`load_result` reads either back.

        Parameters
        ----------
        path
            The file to write, ending in ``.npz`` or ``.csv``; checked before any work, its parent folders made
            as needed.

        Returns
        -------
        pathlib.Path
            The file written.

        Raises
        ------
        ValidationError
            For another suffix, and as :meth:`save_npz` and :meth:`save_csv` do.
        """
        suffix = Path(path).suffix.lower()
        if suffix not in SAVERS:
            raise ValidationError("path", "a file name ending in .npz or .csv", repr(str(path)))
        return self.save_npz(path) if suffix == ".npz" else self.save_csv(path)

    def save_csv(self, path: str | Path) -> Path:
        """Write the table as CSV with a header line; metadata goes to ``<path>.json`` beside it (:meth:`save`
        chooses this for a ``.csv`` file).

        Parameters
        ----------
        path
            The CSV file to write: a header line of :meth:`column_names`, then one row per sample (17
            significant digits); the metadata goes to ``<path>.json``. Both are written atomically, the parent
            folders made as needed.

        Returns
        -------
        pathlib.Path
            The CSV file written.

        Raises
        ------
        ValidationError
            For a path that cannot take a file, or a signal or metadata value that is not finite.
        """
        from .._output import atomic_file, check_finite, check_output, json_text, write_text

        path = check_output(path, "path")
        check_finite("result", self.signals)
        check_finite("result", dict(self.series.items()))
        meta = json_text(self._meta(), "result metadata")
        with atomic_file(path) as tmp:
            np.savetxt(tmp, self.as_table(), delimiter=",", header=",".join(self.column_names()), comments="",
                       fmt="%.17g")  # fmt: skip
        write_text(path.with_suffix(path.suffix + ".json"), meta)
        return path

    def save_npz(self, path: str | Path) -> Path:
        """Write every signal and the metadata (as JSON) to a compressed NPZ file (:meth:`save` chooses this for a
        ``.npz`` file).

        Parameters
        ----------
        path
            The file to write, atomically (its parent folders made as needed): the arrays ``t``, every signal
            and ``meta`` (the joints, the signals' names and the metadata as JSON text). No ``.npz`` is added to
            the name.

        Returns
        -------
        pathlib.Path
            The file written.

        Raises
        ------
        ValidationError
            For a path that cannot take a file, or a signal or metadata value that is not finite.
        """
        from .._output import atomic_file, check_finite, check_output, json_text

        path = check_output(path, "path")
        check_finite("result", self.signals)
        check_finite("result", dict(self.series.items()))
        arrays: dict[str, Any] = {"t": self.t, "meta": np.array(json_text(self._meta(), "result metadata")),
                                  **self.signals, **{f"series_{k}": v for k, v in self.series.items()}}  # fmt: skip
        with atomic_file(path) as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)  # a file object: numpy adds no ".npz" to the temporary name
        return path

    def _meta(self) -> dict[str, Any]:
        names = [name for name in SIGNALS if name in self.signals]
        series = [name for name in SERIES if name in self.series]
        return {"joints": list(self.joints), "signals": names, "series": series, "metadata": jsonable(self.metadata)}

    def equals(self, other: SimulationResult) -> bool:
        """Same joints, signals and time base (exactly).

        Parameters
        ----------
        other
            The result to compare with; its :attr:`metadata` is not compared.

        Returns
        -------
        bool
            True when the joints, the signals' names, ``t`` and every signal are equal (:func:`numpy.array_equal`).
        """
        return (
            self.joints == other.joints
            and np.array_equal(self.t, other.t)
            and self.signals.keys() == other.signals.keys()
            and all(np.array_equal(v, other.signals[k]) for k, v in self.signals.items())
            and self.series.keys() == other.series.keys()
            and all(np.array_equal(v, other.series[k]) for k, v in self.series.items())
        )


def load_result(path: str | Path) -> SimulationResult:
    """Load a result saved with :meth:`SimulationResult.save` (a ``.npz`` file, else CSV with its JSON side file).

    Parameters
    ----------
    path
        The saved file: a ``.npz`` file (:meth:`SimulationResult.save_npz`), or any other name read as the CSV
        table of :meth:`SimulationResult.save_csv`, with its metadata from ``<path>.json`` beside it.

    Returns
    -------
    SimulationResult
        The signals, joints and metadata as saved (the metadata as JSON data: arrays become lists).

    Raises
    ------
    ValidationError
        For a path that is no file.
    """
    path = Path(path)
    if not path.is_file():
        raise ValidationError("path", "a saved simulation result (.npz or .csv)", f"no file {path}")
    if path.suffix.lower() == ".npz":
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            signals = {k: np.array(data[k]) for k in meta["signals"]}
            series = {k: np.array(data[f"series_{k}"]) for k in meta.get("series", [])}
            t = np.array(data["t"])
        return SimulationResult(t, signals, tuple(meta["joints"]), meta["metadata"], series)
    meta = json.loads(path.with_suffix(path.suffix + ".json").read_text(encoding="utf-8"))
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    n = len(meta["joints"])
    signals = {}
    for i, name in enumerate(meta["signals"]):
        signals[name] = table[:, 1 + i * n : 1 + (i + 1) * n].copy()
    col, series = 1 + len(meta["signals"]) * n, {}
    for name in meta.get("series", []):
        width = len(SERIES[name][2])
        series[name] = table[:, col : col + width].copy()
        col += width
    return SimulationResult(table[:, 0].copy(), signals, tuple(meta["joints"]), meta["metadata"], series)
