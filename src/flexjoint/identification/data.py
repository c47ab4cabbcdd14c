"""Test-bed measurements: the CSV format, reading and the checks before anything is fitted.

One row per sample, SI units, header names exactly:

* ``t`` [s];
* per motor ``k`` (motor coordinates, counted from 1 in the model's order):
  ``current_k`` [A] (the commanded current) and ``theta_m_k`` [rad] (motor position
  after the gear);
* per joint ``j`` (link coordinates, from 1): ``tau_j`` [N m] (joint torque sensor) and
  ``q_j`` [rad] (link-side position);
* optional, for an experiment in closed loop (the excitation riding on a controller's command), per
  motor ``controller_current_k`` [A]: the controller's share of ``current_k`` (the rest is the
  excitation). All or none of them.

Read by :func:`load_measurements`, written by :meth:`Measurements.save_csv`. Refused
with a clear message: missing columns, NaN or infinite values, time that does not
increase, gaps (a step more than 1.5 times the median) and irregular sampling in arrays given as
they are (a file, or a DataFrame through :meth:`Measurements.from_frame`, is resampled onto a regular grid
and split at its gaps first: :mod:`flexjoint.identification.timebase`), and a sample rate below
:data:`MIN_SAMPLES_PER_PERIOD` samples per period of the fastest joint resonance.
Refused too, as data that cannot define a fit: a
column that does not vary by more than its sensor resolves (:data:`SENSOR_FLOORS`, and the
model's ``sensors``: two motor-encoder counts, the torque sensor's noise), so nothing but
quantisation or noise (a column scaled or in the wrong unit); a link position ``q_j`` that
is a copy of a motor position ``theta_m_k`` (two sensors never agree on every sample); and
a deflection ``T theta_m - q`` of a joint that spans no more than the position sensors
resolve (the stiffness cannot be identified); and a torque that falls as its joint deflects
(a static fit ``tau = o + K (T theta_m - q)`` per group of coupled joints with a diagonal
``K[j,j] <= 0``: a spring pushes back, so a sign is reversed or two columns are swapped).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._checks import FloatArray
from ..errors import DataError
from ..model.robot import FlexibleJointRobot
from .columns import ColumnMap, map_for
from .reader import Table, missing_columns, read_table
from .timebase import regularise, segments_of

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "MIN_SAMPLES_PER_PERIOD",
    "SENSOR_FLOORS",
    "SENSOR_RANGES",
    "Measurements",
    "columns_for",
    "controller_columns",
    "load_measurements",
    "read_measurements",
]

#: Fewest samples per period of the highest free resonance accepted for identification.
MIN_SAMPLES_PER_PERIOD = 8


def controller_columns(n: int) -> list[str]:
    """The optional columns of a closed-loop record: ``controller_current_1 .. controller_current_n``."""
    return [f"controller_current_{k}" for k in range(1, n + 1)]


def columns_for(n: int) -> list[str]:
    """The header of a measurement file for ``n`` motors and joints (the required columns)."""
    cols = ["t"]
    cols += [f"current_{k}" for k in range(1, n + 1)]
    cols += [f"theta_m_{k}" for k in range(1, n + 1)]
    cols += [f"tau_{j}" for j in range(1, n + 1)]
    cols += [f"q_{j}" for j in range(1, n + 1)]
    return cols


#: column prefix -> (largest magnitude accepted, unit, what it is): beyond any test-bed's sensor
SENSOR_RANGES: dict[str, tuple[float, str, str]] = {
    "current": (1e4, "A", "a motor current"),
    "theta_m": (1e6, "rad", "a motor position"),
    "tau": (1e7, "N m", "a joint torque"),
    "q": (1e6, "rad", "a link position"),
}

#: column prefix -> (least range accepted, unit): finer than any test-bed's sensor resolves (a column that spans
#: less is nothing but quantisation, or is scaled); the model's sensors can ask for more (:meth:`Measurements.check`)
SENSOR_FLOORS: dict[str, tuple[float, str]] = {
    "current": (1e-9, "A"),
    "theta_m": (1e-12, "rad"),
    "tau": (1e-12, "N m"),
    "q": (1e-12, "rad"),
}


def _floor(name: str, robot: FlexibleJointRobot, k: int | None = None) -> tuple[float, str]:
    """The least range [unit] a ``name`` column (of motor or joint ``k``, from 0; ``None``: the coarsest) must
    span, and why, for ``robot``'s sensors."""
    floor, unit = SENSOR_FLOORS[name]
    why = f"{floor:g} {unit}, finer than any sensor resolves"
    sens = robot.sensors
    res, noise = sens.encoder_resolutions(robot.n), sens.torque_noises(robot.n)
    r = float(np.max(res) if k is None else res[k])
    w = float(np.max(noise) if k is None else noise[k])
    if name == "theta_m" and 2.0 * r > floor:
        floor = 2.0 * r
        why = f"two counts of the model's motor encoder, 2 x {r:.4g} rad"
    elif name == "tau" and w > floor:
        floor = w
        why = f"the model's torque-sensor noise, {w:.4g} N m"
    return floor, why


@dataclass(frozen=True, eq=False)
class Measurements:
    """Checked test-bed data, arrays of shape ``(N,)`` or ``(N, n)``.

    Attributes
    ----------
    t : numpy.ndarray
        [s]; shape ``(N,)``.
    current : numpy.ndarray
        [A], motor coordinates.
    theta_m : numpy.ndarray
        [rad], motor coordinates.
    tau : numpy.ndarray
        [N m], link coordinates.
    q : numpy.ndarray
        [rad], link coordinates.
    source : str
        Where they came from.
    controller_current : numpy.ndarray or None
        [A], motor coordinates: the controller's share of ``current`` (closed loop), or ``None``.
    """

    t: FloatArray
    current: FloatArray
    theta_m: FloatArray
    tau: FloatArray
    q: FloatArray
    source: str = "<arrays>"
    #: [A], motor coordinates, shape ``(N, n)``: the controller's share of ``current`` in a closed-loop
    #: experiment (``None``: open loop, the current is all excitation).
    controller_current: FloatArray | None = None
    #: Per sample, shape ``(N,)``: True where nothing was measured (a gap between segments, filled to keep one
    #: grid, :mod:`flexjoint.identification.timebase`); None: every sample measured.
    filled: NDArray[np.bool_] | None = None
    #: What reading did to the record (gaps, resampling), for the report.
    notes: tuple[str, ...] = ()
    #: Where each signal came from (the column map, default or given), None for arrays.
    column_map: ColumnMap | None = None
    #: Signal -> the unit the file states for its column (a unit row, ``name [unit]``), where it does.
    file_units: tuple[tuple[str, str], ...] = ()

    @classmethod
    def read(cls, path: str | Path, robot: FlexibleJointRobot, *, columns: str | Path | ColumnMap | dict[str, Any] |
             None = None, separator: str | None = None, decimal: str | None = None,
             irregular: bool = False) -> Measurements:  # fmt: skip
        """Read and check a measurement file: CSV of any common dialect, Parquet or HDF5
        (:mod:`flexjoint.identification.reader`), through a column and unit map
        (:mod:`flexjoint.identification.columns`), put on a regular grid (:mod:`flexjoint.identification.timebase`).

        Parameters
        ----------
        path
            The file.
        robot
            The model the data are for (:meth:`check`).
        columns
            The column and unit map: a YAML file, its content as a dict, or a :class:`ColumnMap`; default the
            format's names in SI units (or the model's joint names).
        separator, decimal
            For text: the separator and the decimal mark; default detected.
        irregular
            Passed to :meth:`check` (no longer needed: real timestamps are resampled).

        Returns
        -------
        Measurements
            Checked, with the file as ``source``.

        Raises
        ------
        DataError
            Naming the file and the column or row at fault (a missing column with the header read).
        ModelFileError
            For a column map that cannot be read, naming its key.
        """
        from .reader import check_file, file_kind, sniff

        p = check_file(path, "a measurement CSV file")
        if file_kind(p) == "text":
            dialect, names = sniff(p, separator=separator, decimal=decimal)
            cmap, form = map_for(columns, names, robot, str(p)), dialect.describe()
        else:
            table = read_table(p, None)
            names, cmap, form = table.names, map_for(columns, table.names, robot, str(p)), table.form
        need = cmap.columns
        absent = [c for c in need if c not in names]
        if absent:
            raise missing_columns(str(p), need, absent, names, form)
        table = read_table(p, need, separator=separator, decimal=decimal)
        return _from_table(table, cmap, robot, irregular)

    @classmethod
    def from_frame(cls, frame: pd.DataFrame, robot: FlexibleJointRobot, *, columns: str | Path | ColumnMap |
                   dict[str, Any] | None = None, source: str = "<DataFrame>",
                   irregular: bool = False) -> Measurements:  # fmt: skip
        """Checked measurements from a :class:`pandas.DataFrame` of a record, as :meth:`read` does for a file.

        Parameters
        ----------
        frame
            One row per sample, a column per signal (the format's names, or any with ``columns``).
        robot
            The model the data are for.
        columns
            The column and unit map (:meth:`read`).
        source
            What to call the record in messages.
        irregular
            Passed to :meth:`check`.

        Returns
        -------
        Measurements
        """
        names = [str(c) for c in frame.columns]
        cmap = map_for(columns, names, robot, source)
        absent = [c for c in cmap.columns if c not in names]
        if absent:
            raise missing_columns(source, cmap.columns, absent, names, "a DataFrame")
        from .reader import as_seconds

        cols = {c: as_seconds(frame[c].to_numpy()) for c in cmap.columns}  # date-times as epoch seconds
        return _from_table(Table(source, names, cols, {}, "a DataFrame"), cmap, robot, irregular)

    def segments(self) -> list[tuple[int, int]]:
        """The runs ``[start, stop)`` of measured samples (one, the whole record, without gaps)."""
        return segments_of(self.filled, self.t.shape[0])

    def part(self, start: int, stop: int) -> Measurements:
        """The samples ``[start, stop)`` as measurements of their own.

        Parameters
        ----------
        start, stop
            Sample indices.
        """
        sl = slice(start, stop)
        cc = None if self.controller_current is None else self.controller_current[sl]
        filled = None if self.filled is None or not self.filled[sl].any() else self.filled[sl]
        return Measurements(self.t[sl], self.current[sl], self.theta_m[sl], self.tau[sl], self.q[sl], self.source,
                            cc, filled, self.notes, self.column_map, self.file_units)  # fmt: skip

    @property
    def excitation(self) -> FloatArray:
        """The excitation's share of the commanded current [A], shape ``(N, n)``: ``current`` less the
        controller's share (all of it in an open-loop experiment)."""
        return self.current if self.controller_current is None else self.current - self.controller_current

    @property
    def closed_loop(self) -> bool:
        """The record holds the controller's share of the current (a closed-loop experiment)."""
        return self.controller_current is not None

    @property
    def n(self) -> int:
        """Number of motors (= joints)."""
        return int(self.current.shape[1])

    @property
    def rate_hz(self) -> float:
        """Median sample rate [Hz]."""
        return float(1.0 / np.median(np.diff(self.t)))

    def save_csv(self, path: str | Path, joints: tuple[str, ...] | None = None) -> Path:
        """Write in the CSV format of the module doc (atomically); the path written.

        Parameters
        ----------
        path
            The CSV file to write; checked before any work, and a NaN or infinite value is
            refused, naming its column.
        joints
            The model's joint names: the joint columns named by them (``tau_j4``, ``q_j4``), as the
            reader also takes them; default by their numbers (``tau_1``).

        Returns
        -------
        pathlib.Path
            The file written.
        """
        from .._output import atomic_file, check_finite, check_output

        path = check_output(path, "path")
        blocks = [self.t[:, None], self.current, self.theta_m, self.tau, self.q]
        cols = [c if joints is None or not c.startswith(("tau_", "q_")) else
                f"{c.rsplit('_', 1)[0]}_{joints[int(c.rsplit('_', 1)[1]) - 1]}" for c in columns_for(self.n)]
        if self.controller_current is not None:
            blocks.append(self.controller_current)
            cols += controller_columns(self.n)
        table = np.hstack(blocks)
        check_finite("measurements", dict(zip(cols, table.T, strict=True)))
        with atomic_file(path) as tmp:
            np.savetxt(tmp, table, delimiter=",", header=",".join(cols), comments="", fmt="%.12g")
        return path

    def write_csv(self, path: str | Path) -> Path:
        """The old name of :meth:`save_csv` (kept for existing code).

        Parameters
        ----------
        path
            The CSV file to write (:meth:`save_csv`).
        """
        return self.save_csv(path)

    def check(self, robot: FlexibleJointRobot, *, irregular: bool = False) -> Measurements:
        """Run the checks of the module doc against a model; return ``self``.

        Parameters
        ----------
        robot
            The model the data are for: its number of joints ``n`` fixes the shapes ``(N, n)``,
            its fastest free joint resonance [Hz] the lowest sample rate accepted
            (:data:`MIN_SAMPLES_PER_PERIOD` samples per period).
        irregular
            Accept gaps and irregular sampling (steps that differ from the median by more than
            1 %); time must still increase.

        Returns
        -------
        Measurements
            ``self``.

        Raises
        ------
        DataError
            Naming the source and, where there is one, the column (or ``t``) and row at fault.
        """
        src = self.source
        N = self.t.shape[0]
        if N < 10:
            raise DataError(src, "at least 10 samples", f"{N}")
        for name in ("current", "theta_m", "tau", "q", "controller_current"):
            arr = getattr(self, name)
            if arr is None:
                continue
            if arr.shape != (N, robot.n):
                raise DataError(
                    f"{src}: {name}", f"shape ({N}, {robot.n}) for the model's {robot.n} joints", str(arr.shape)
                )
        for name in ("t", "current", "theta_m", "tau", "q", "controller_current"):
            arr = getattr(self, name)
            if arr is None:
                continue
            bad = np.argwhere(~np.isfinite(arr))
            if bad.size:
                row = int(bad[0][0])
                col = name if arr.ndim == 1 else f"{name}_{int(bad[0][1]) + 1}"
                raise DataError(f"{src}: {col}", "finite values", f"{arr[tuple(bad[0])]} in data row {row + 1}")
        for name, (limit, unit, what) in SENSOR_RANGES.items():
            arr = getattr(self, name)
            for k in range(robot.n):
                col, v = f"{name}_{k + 1}", arr[:, k]
                big = float(np.max(np.abs(v)))
                if big > limit:
                    raise DataError(f"{src}: {col}", f"{what} within {limit:g} {unit} (a sensor's range)",
                                    f"{big:.3g} {unit}{self._read_as(col)}")  # fmt: skip
                if np.ptp(v) == 0.0:
                    expected = (f"{what} that varies (a constant column cannot be fitted: the sensor is stuck, not "
                                "connected, or the axis was not excited)")  # fmt: skip
                    raise DataError(f"{src}: {col}", expected, f"{v[0]:.6g} {unit} in every row")
                floor, why = _floor(name, robot, k)
                if np.ptp(v) < floor:
                    expected = (f"{what} that varies by more than its sensor resolves ({why}): a column "
                                "that spans less is nothing but quantisation or noise (scaled, or in the wrong "
                                "unit?)")  # fmt: skip
                    raise DataError(f"{src}: {col}", expected, f"a range of {np.ptp(v):.3g} {unit}"
                                    f"{self._read_as(col)}")  # fmt: skip
        dt = np.diff(self.t)
        if np.any(dt <= 0.0):
            i = int(np.flatnonzero(dt <= 0.0)[0])
            raise DataError(
                f"{src}: t", "increasing time", f"t = {self.t[i + 1]:.6g} s after {self.t[i]:.6g} s in data row {i + 2}"
            )
        med = float(np.median(dt))
        if not irregular:
            gap = np.flatnonzero(dt > 1.5 * med)
            if gap.size:
                i = int(gap[0])
                raise DataError(
                    f"{src}: t",
                    f"regular sampling (step {med:.4g} s; read the record with Measurements.read or from_frame, "
                    "which split it at its gaps into segments fitted together)",
                    f"a gap of {dt[i]:.4g} s after t = {self.t[i]:.6g} s",
                )
            if np.max(np.abs(dt - med)) > 0.01 * med:
                i = int(np.argmax(np.abs(dt - med)))
                raise DataError(
                    f"{src}: t",
                    "regular sampling (read the record with Measurements.read or from_frame, which resample real "
                    "timestamps onto a regular grid)",
                    f"a step of {dt[i]:.4g} s against the median {med:.4g} s at t = {self.t[i]:.6g} s",
                )
        f_max = max(float(np.max(gm.free_hz)) for gm in robot.modal_analysis())
        need = MIN_SAMPLES_PER_PERIOD * f_max
        if 1.0 / med < need:
            # below 20 Hz no acquisition records a joint: seconds that are ms or us, read as s
            guess = next((u for u, f in (("ms", 1e3), ("us", 1e6)) if f / med >= need), None) if med > 0.05 else None
            hint = "" if guess is None else (f" (time in {guess}? declare it in the column map: time: {{column: ..., "
                                             f"unit: {guess}}})")  # fmt: skip
            raise DataError(
                f"{src}: t",
                f"a sample rate of at least {need:.0f} Hz ({MIN_SAMPLES_PER_PERIOD} samples per period of the "
                f"fastest joint resonance, {f_max:.1f} Hz)",
                f"{1.0 / med:.1f} Hz{hint}",
            )
        self._check_deflection(robot)  # what the data mean, after what they are
        return self

    def stated(self, signal: str) -> str:
        """A signal with the column and unit it was read from (``theta_m_1 (column Enc_M1, deg)``), or its name.

        Parameters
        ----------
        signal
            ``t``, ``current_1``, ...
        """
        cmap = self.column_map
        if cmap is None or (signal != "t" and signal not in cmap.signals):
            return signal
        told = dict(self.file_units).get(signal)
        said = cmap.stated(signal)
        spec = cmap.time if signal == "t" else cmap.signals[signal]
        return said if told is None or told == spec.unit else f"{said[:-1]}; the file says {told})"

    def _read_as(self, signal: str) -> str:
        """`` (read as theta_m_1 (column Enc_M1, deg))`` for a signal read through a map of one's own, else ``""``."""
        if self.column_map is None or self.column_map.source == "<default>":
            return ""
        return f" (read as {self.stated(signal)})"

    def _check_units(self, robot: FlexibleJointRobot, T: FloatArray) -> None:
        """Refuse motor and link positions of one joint whose spans differ by a unit factor: the deflection is
        small, so ``T theta_m`` and ``q`` span alike unless one of them is in another unit."""
        from .plausibility import span_factor

        res = float(np.max(robot.sensors.encoder_resolutions(robot.n)))
        extra = {1.0 / res: f"{1.0 / res:.4g}, the model's motor encoder's counts per radian (counts read as "
                 "radians)"} if res > 0 else {}  # fmt: skip
        through = self.theta_m @ T.T
        for j in range(robot.n):
            hit = span_factor(float(np.ptp(through[:, j])), float(np.ptp(self.q[:, j])), extra)
            if hit is None:
                continue
            _, what, sign = hit
            motors = [f"theta_m_{k + 1}" for k in np.flatnonzero(T[j])]
            named = motors if sign > 0 else [f"q_{j + 1}"]
            bigger = ", ".join(self.stated(m) for m in named)
            raise DataError(f"{self.source}: {', '.join(motors)} / q_{j + 1}",
                            f"motor positions that follow the link position q_{j + 1} through T, in one unit (the "
                            "deflection is small: T theta_m and q span alike)",
                            f"T theta_m spanning {np.ptp(through[:, j]) / np.ptp(self.q[:, j]):.4g} times q_{j + 1}: "
                            f"a factor of {what}; {bigger} look{'s' if len(named) == 1 else ''} read in the wrong "
                            "unit")  # fmt: skip

    def _check_deflection(self, robot: FlexibleJointRobot) -> None:
        """Refuse a link position that copies a motor position, and a joint whose deflection ``T theta_m - q``
        spans no more than the position sensors resolve: the stiffness cannot be identified."""
        src = self.source
        for j in range(robot.n):
            for k in range(robot.n):
                if np.array_equal(self.q[:, j], self.theta_m[:, k]):
                    raise DataError(f"{src}: q_{j + 1}",
                                    f"a link position measured by its own sensor (two sensors never agree on every "
                                    f"sample: a column written twice?); with q_{j + 1} = theta_m_{k + 1} the "
                                    "deflection T theta_m - q is not measured and the stiffness cannot be identified",
                                    f"q_{j + 1} equal to theta_m_{k + 1} in every row")  # fmt: skip
        T = np.asarray(robot.T)
        self._check_units(robot, T)
        Delta = self.theta_m @ T.T - self.q
        res_m, _ = _floor("theta_m", robot)
        res_q, _ = _floor("q", robot)
        for j in range(robot.n):
            floor = 0.5 * res_m * float(np.sum(np.abs(T[j]))) + res_q
            span = float(np.ptp(Delta[:, j]))
            if span <= floor:
                raise DataError(f"{src}: q_{j + 1}",
                                f"a deflection T theta_m - q of joint {j + 1} that the position sensors resolve "
                                f"(a range above {floor:.3g} rad): without it the stiffness cannot be identified "
                                "(q copies the motor position, or the joint is rigid)",
                                f"a range of {span:.3g} rad")  # fmt: skip
        for g in robot.groups:  # a spring: the torque grows with the deflection, whatever the damping and delays
            ix = list(g.indices)
            X = np.hstack([np.ones((Delta.shape[0], 1)), Delta[:, ix]])
            coef = np.linalg.lstsq(X, self.tau[:, ix], rcond=None)[0]
            for a, j in enumerate(ix):
                k_jj = float(coef[1 + a, a])
                if not k_jj > 0.0:
                    raise DataError(f"{src}: tau_{j + 1}",
                                    f"a joint torque that grows with the deflection T theta_m - q of its joint "
                                    f"{robot.joints[j]} (a spring; a static fit tau = o + K (T theta_m - q) gives its "
                                    f"K[{robot.joints[j]},{robot.joints[j]}])",
                                    f"{k_jj:.3g} N m/rad: a sign reversed (tau_{j + 1}, or a theta_m or q column) or "
                                    "two columns swapped?")  # fmt: skip


def load_measurements(path: str | Path, robot: FlexibleJointRobot, *, irregular: bool = False,
                      columns: str | Path | ColumnMap | dict[str, Any] | None = None, separator: str | None = None,
                      decimal: str | None = None) -> Measurements:  # fmt: skip
    """Read and check a measurement CSV (module doc) for a model.

    Parameters
    ----------
    path
        The CSV file, with the header of :func:`columns_for` (``robot.n`` motors and joints).
    robot
        The model the data are for (:meth:`Measurements.check`).
    irregular
        Accept gaps and irregular sampling (:meth:`Measurements.check`; no longer needed: a file's real
        timestamps are resampled and its gaps split it into segments).
    columns
        A column and unit map (:mod:`flexjoint.identification.columns`): a YAML file or its content.
    separator, decimal
        For text: the separator and the decimal mark; default detected.

    Returns
    -------
    Measurements
        Checked, with the file as ``source``.

    Raises
    ------
    DataError
        Naming the file and the column or row at fault.
    """
    return Measurements.read(path, robot, irregular=irregular, columns=columns, separator=separator, decimal=decimal)


def _from_table(table: Table, cmap: ColumnMap, robot: FlexibleJointRobot, irregular: bool) -> Measurements:
    """Measurements from a table read through a map: converted to SI, on a regular grid, checked."""
    src, n = table.source, robot.n
    t = cmap.time.convert(table.columns[cmap.time.column])
    if cmap.epoch and np.isfinite(t).any():  # absolute time: the record starts at its first sample
        t = t - t[np.flatnonzero(np.isfinite(t))[0]]
    blocks: dict[str, FloatArray] = {}
    uses = [s.column for s in cmap.signals.values()]
    for prefix in ("current", "theta_m", "tau", "q", "controller_current"):
        specs = [cmap.signals.get(f"{prefix}_{k}") for k in range(1, n + 1)]
        if all(s is not None for s in specs):
            blocks[prefix] = np.column_stack([s.convert(table.columns[s.column]) for s in specs if s is not None])
            for s in specs:  # a column read once is dropped once used: a long record held once, not twice
                assert s is not None
                uses.remove(s.column)
                if s.column not in uses and s.column != cmap.time.column:
                    table.columns.pop(s.column, None)
    for name, arr in (("t", t), *blocks.items()):  # infinity is a fault, not a lost sample
        bad = np.argwhere(np.isinf(arr))
        if bad.size:
            row = int(bad[0][0])
            col = name if arr.ndim == 1 else f"{name}_{int(bad[0][1]) + 1}"
            raise DataError(f"{src}: {col}", "finite values", f"{arr[tuple(bad[0])]} in data row {row + 1}")
    held = {"current", "controller_current"}
    grid, values, base = regularise(t, blocks, held, src)
    file_units = tuple((sig, table.units[s.column]) for sig, s in [("t", cmap.time), *cmap.signals.items()]
                       if s.column in table.units)  # fmt: skip
    m = Measurements(grid, values["current"], values["theta_m"], values["tau"], values["q"], src,
                     values.get("controller_current"), base.filled, tuple(base.notes), cmap, file_units)  # fmt: skip
    return m.check(robot, irregular=irregular)


def read_measurements(path: str | Path, robot: FlexibleJointRobot, *, irregular: bool = False) -> Measurements:
    """The old name of :func:`load_measurements` (kept for existing code).

    Parameters
    ----------
    path, robot, irregular
        As for :func:`load_measurements`.
    """
    return load_measurements(path, robot, irregular=irregular)
