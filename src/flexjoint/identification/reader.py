"""Reading a table of measurements as a data-acquisition system writes it: CSV of any common dialect, Parquet, HDF5.

The format is told by the content, not the name: Parquet by its magic ``PAR1``, HDF5 by its signature;
anything else is read as delimited text. For text, :func:`sniff` detects (each may be set instead):

* the encoding: UTF-8, with or without a byte-order mark (Excel's "CSV UTF-8"), or UTF-16 with its mark
  (Excel's "Unicode text");
* comment lines before the header (starting with ``#``, ``%`` or ``//``; ``#`` comments later in the file too)
  and blank lines;
* the separator: ``,``, ``;``, a tab, ``|`` or white space, as the one that splits the header and the first
  data lines into the same number of fields (more than one);
* the decimal mark: ``,`` when the separator is not a comma and the numbers are written ``1,25``;
* quoting of the header's names (``"Time [ms]"``);
* a unit row: a line after the header whose cells are not numbers (``s;A;rad``), kept as the columns' units.

The data are then read by :func:`pandas.read_csv` (its C parser: a 250 MB file in about a second) after a
check, in pieces of the file and vectorised, that every data line has as many values as the header has names
(a short or long line is refused with its line number; pandas would fill a short one with NaN, which would
read as lost samples). HDF5 is read by h5py: equal-length one-dimensional datasets (a column each, by
their names, in the file's root or its one group), a compound dataset (a column per field), or a
two-dimensional dataset with the names in a ``columns`` attribute. Parquet by pandas (pyarrow).

Every failure is a :class:`~flexjoint.errors.DataError` naming the file and, for a column, the header that
was read.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import FloatArray
from ..errors import DataError

__all__ = ["COMMENT_PREFIXES", "SEPARATORS", "Dialect", "Table", "as_seconds", "check_file", "file_kind",
           "missing_columns", "read_table", "sniff"]

#: Line starts that mark a comment line before the header.
COMMENT_PREFIXES = ("#", "%", "//")
#: Separators tried, in order of preference (``" "`` stands for any white space).
SEPARATORS = (",", ";", "\t", "|", " ")
#: Bytes read to detect the dialect.
HEAD_BYTES = 1 << 16
#: Bytes per piece when counting the values of each line.
PIECE_BYTES = 1 << 24
_NUMBER = re.compile(r"^[-+]?(\d+([.,]\d*)?|[.,]\d+)([eE][-+]?\d+)?$|^[-+]?(nan|inf|infinity)$", re.IGNORECASE)
_DECIMAL_COMMA = re.compile(r"^[-+]?\d*,\d+([eE][-+]?\d+)?$")
_UNIT_SUFFIX = re.compile(r"^(.*?)\s*[\[(]([^\])]*)[\])]\s*$")


@dataclass(frozen=True)
class Dialect:
    """How a text file is written (:func:`sniff`).

    Attributes
    ----------
    encoding : str
        ``utf-8``, ``utf-8-sig`` (a byte-order mark) or ``utf-16``.
    separator : str
        One character; ``" "`` for any white space.
    decimal : str
        ``.`` or ``,``.
    header_line : int
        The header's line in the file, from 0 (after the comment and blank lines before it).
    unit_line : int or None
        The unit row's line, from 0, or None.
    comment : str or None
        ``#`` when later ``#`` comments are skipped too.
    """

    encoding: str = "utf-8"
    separator: str = ","
    decimal: str = "."
    header_line: int = 0
    unit_line: int | None = None
    comment: str | None = None

    def describe(self) -> str:
        """In words, for messages: ``CSV, ';' separated, decimal ',', a byte-order mark, 3 comment lines, ...``."""
        sep = {"\t": "tab", " ": "white space"}.get(self.separator, repr(self.separator))
        parts = [f"text, {sep} separated", f"decimal {self.decimal!r}"]
        if self.encoding != "utf-8":
            parts.append("a byte-order mark" if self.encoding == "utf-8-sig" else self.encoding)
        if self.header_line:
            parts.append(f"{self.header_line} line{'s' if self.header_line > 1 else ''} before the header")
        if self.unit_line is not None:
            parts.append("a unit row")
        return ", ".join(parts)


@dataclass(frozen=True)
class Table:
    """Named columns of numbers as read from a file.

    Attributes
    ----------
    source : str
        The file.
    names : list of str
        The header as read, in the file's order.
    columns : dict
        Name -> values, shape ``(N,)`` (float64); only the columns asked for when reading.
    units : dict
        Name -> the unit the file states (a unit row, or ``name [unit]`` in the header); may be empty.
    form : str
        What the file was read as (``Parquet``, ``HDF5``, or the text dialect in words).
    """

    source: str
    names: list[str]
    columns: dict[str, FloatArray]
    units: dict[str, str] = field(default_factory=dict)
    form: str = ""

    @property
    def rows(self) -> int:
        """Number of samples."""
        return next(iter(self.columns.values())).shape[0] if self.columns else 0


def file_kind(path: Path) -> str:
    """``parquet``, ``hdf5`` or ``text``, from the first bytes.

    Parameters
    ----------
    path
        An existing file.
    """
    with path.open("rb") as f:
        head = f.read(1024)
    if head[:4] == b"PAR1":
        return "parquet"
    sig = b"\x89HDF\r\n\x1a\n"
    if head[:8] == sig or head[512:520] == sig:
        return "hdf5"
    return "text"


def check_file(path: str | Path, what: str) -> Path:
    """``path`` as a :class:`~pathlib.Path`, refused naming it when it is no regular file.

    Parameters
    ----------
    path
        The file.
    what
        What it should be, for the message.
    """
    p = Path(path)
    if not p.exists():
        raise DataError(str(p), what, "no such file")
    if not p.is_file():
        raise DataError(str(p), what, "a folder" if p.is_dir() else "not a regular file")
    return p


def _split(line: str, sep: str) -> list[str]:
    """The cells of one text line (quotes respected)."""
    if sep == " ":
        return line.split()
    return [c.strip() for c in next(csv.reader([line], delimiter=sep, quotechar='"'))]


def sniff(path: str | Path, *, separator: str | None = None, decimal: str | None = None) -> tuple[Dialect, list[str]]:
    """The dialect of a text file and its header's names (module doc).

    Parameters
    ----------
    path
        The file.
    separator
        The separator, one character (``"tab"`` and ``"space"`` spelled out accepted); default detected.
    decimal
        The decimal mark, ``.`` or ``,``; default detected.

    Returns
    -------
    tuple
        The :class:`Dialect` and the header's names.

    Raises
    ------
    DataError
        Naming the file: not text, no header, or no separator that splits the header and the data alike.
    """
    p = Path(path)
    src = str(p)
    with p.open("rb") as f:
        raw = f.read(HEAD_BYTES)
    encoding = "utf-8-sig" if raw.startswith(b"\xef\xbb\xbf") else "utf-8"
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        encoding = "utf-16"
    try:
        text = raw.decode(encoding if encoding != "utf-16" else "utf-16", errors="strict")
    except UnicodeDecodeError as exc:
        if exc.start < len(raw) - 4:  # not a character cut at the end of the piece read
            raise DataError(src, "a measurement file: delimited text (UTF-8 or UTF-16), Parquet or HDF5",
                            f"bytes that are none of them ({' '.join(str(exc).split())[:80]})") from None  # fmt: skip
        text = raw[: exc.start].decode(encoding)
    text = text.lstrip("\ufeff")
    lines = text.splitlines()
    if len(raw) == HEAD_BYTES and lines:
        lines = lines[:-1]  # the last line read may be cut
    i = 0
    while i < len(lines) and (not lines[i].strip() or lines[i].lstrip().startswith(COMMENT_PREFIXES)):
        i += 1
    if i >= len(lines):
        raise DataError(src, "a header of column names", "no line but comments" if lines else "an empty file")
    header_line = i
    later = [ln for ln in lines[i + 1 :] if ln.strip() and not ln.lstrip().startswith(COMMENT_PREFIXES)]
    comment = "#" if any(ln.lstrip().startswith("#") for ln in lines[i + 1 :]) else None
    sep = {"tab": "\t", "\\t": "\t", "space": " "}.get(separator or "", separator)
    if sep is not None and len(sep) != 1:
        raise DataError(src, "a separator of one character (or tab, space)", repr(separator))
    header_text = lines[header_line]
    if sep is None:
        sep = _detect_separator(header_text, later[:20])
        if sep is None:
            raise DataError(src, f"a separator ({', '.join(repr(s) for s in SEPARATORS)}) that splits the header "
                            "and the data lines into as many fields", f"the header {header_text[:200]!r}")  # fmt: skip
    names = _split(header_text, sep)
    unit_line = None
    first = _split(later[0], sep) if later else []
    if first and sum(not _NUMBER.match(c) for c in first if c) > len(first) // 2:
        unit_line = lines.index(later[0], header_line + 1)
        data = later[1:21]
    else:
        data = later[:20]
    if decimal is None:
        cells = [c for ln in data for c in _split(ln, sep)]
        decimal = "," if sep != "," and any(_DECIMAL_COMMA.match(c) for c in cells) else "."
    if decimal not in (".", ","):
        raise DataError(src, "a decimal mark '.' or ','", repr(decimal))
    return Dialect(encoding, sep, decimal, header_line, unit_line, comment), names


def _detect_separator(header: str, data: list[str]) -> str | None:
    """The first of :data:`SEPARATORS` that splits the header into more than one field and every data line
    (but a unit row, checked by count only) into as many."""
    for sep in SEPARATORS:
        try:
            width = len(_split(header, sep))
            if width < 2:
                continue
            alike = sum(len(_split(ln, sep)) == width for ln in data)
            if alike >= 0.8 * len(data):  # a line of another length is refused later, naming it
                return sep
        except csv.Error:
            continue
    return None


def _units(names: list[str], unit_cells: list[str]) -> dict[str, str]:
    """The units stated: a unit row's cells, else ``name [unit]`` / ``name (unit)`` in the header."""
    out: dict[str, str] = {}
    for k, name in enumerate(names):
        if k < len(unit_cells) and unit_cells[k]:
            out[name] = unit_cells[k].strip().strip("[]()")
        elif (m := _UNIT_SUFFIX.match(name)) is not None:
            out[name] = m.group(2).strip()
    return out


def _count_fields(path: Path, dialect: Dialect, width: int, src: str) -> None:
    """Refuse a data line with another number of values than the header has names, naming its line."""
    sep = dialect.separator
    if sep == " " or dialect.encoding == "utf-16":
        return  # white space runs, or two bytes a character: pandas checks the longer lines itself
    nl, sb, quote = ord("\n"), ord(sep), ord('"')
    skip = dialect.header_line + 1 + (dialect.unit_line is not None)
    line_no = 0  # lines before the piece
    carry = b""
    with path.open("rb") as f:
        while True:
            piece = f.read(PIECE_BYTES)
            if not piece and not carry:
                return
            buf = carry + piece
            if piece:
                cut = buf.rfind(b"\n") + 1
                buf, carry = buf[:cut], buf[cut:]
            else:
                carry = b""
                if not buf.endswith(b"\n"):
                    buf += b"\n"
            a = np.frombuffer(buf, dtype=np.uint8)
            ends = np.flatnonzero(a == nl)
            if ends.size == 0:
                continue
            seps = np.searchsorted(np.flatnonzero(a == sb), ends)  # separators before each line's end
            counts = np.diff(np.concatenate([[0], seps])) + 1
            starts = np.concatenate([[0], ends[:-1] + 1])
            cr = (a[np.maximum(ends - 1, 0)] == ord("\r")) & (ends > starts)
            blank = (ends - starts - cr) <= 0
            numbers = np.arange(line_no, line_no + ends.size)
            first = a[np.minimum(starts, a.size - 1)]
            commented = (first == ord("#")) | (first == ord("%")) | (first == quote)
            bad = (counts != width) & ~blank & ~commented & (numbers >= skip)
            if bad.any():
                b = int(np.flatnonzero(bad)[0])
                data_row = int(numbers[b]) - skip + 1
                raise DataError(src, f"rows of numbers, one per sample, each of {width} values as the header names",
                                f"{int(counts[b])} values in line {int(numbers[b]) + 1} of the file "
                                f"(data row {data_row})")  # fmt: skip
            line_no += ends.size


def read_table(
    path: str | Path,
    need: list[str] | None = None,
    *,
    separator: str | None = None,
    decimal: str | None = None,
    what: str = "a measurement file",
) -> Table:
    """Read a file's columns (module doc).

    Parameters
    ----------
    path
        The file: delimited text, Parquet or HDF5, told by its content.
    need
        The columns to read (names as in the header); default all. A name not in the header is refused,
        with the header read.
    separator, decimal
        For text: the separator and decimal mark (:func:`sniff`); default detected.
    what
        What the file should be, for messages.

    Returns
    -------
    Table
        The columns as float64.

    Raises
    ------
    DataError
        Naming the file: missing, not readable in any of the formats, a column missing (with the header
        read), a cell that is not a number (its column and data row), a line of the wrong length.
    """
    p = check_file(path, what)
    src = str(p)
    from .._input import MAX_INPUT_BYTES

    if p.stat().st_size > MAX_INPUT_BYTES:
        raise DataError(src, f"{what} of at most {MAX_INPUT_BYTES // 2**20} MiB", f"{p.stat().st_size // 2**20} MiB")
    kind = file_kind(p)
    if kind == "parquet":
        names, read = _parquet(p, src)
        form, units = "Parquet", _units(names, [])
    elif kind == "hdf5":
        names, read = _hdf5(p, src)
        form, units = "HDF5", _units(names, [])
    else:
        return _read_text(p, src, need, separator, decimal)
    missing = [c for c in (need or []) if c not in names]
    if missing:
        raise missing_columns(src, need or [], missing, names, form)
    cols = {c: read(c) for c in (need if need is not None else names)}
    return Table(src, names, cols, units, form)


def missing_columns(src: str, need: list[str], missing: list[str], names: list[str], form: str) -> DataError:
    """The error for columns not in a file's header: what was needed, what is missing, the header read."""
    shown = ", ".join(names)
    if len(shown) > 400:
        shown = shown[:400] + " ..."
    return DataError(src, f"the columns {', '.join(need)}",
                     f"missing {', '.join(missing)} in the header read ({form}): {shown}")  # fmt: skip


def _read_text(p: Path, src: str, need: list[str] | None, separator: str | None, decimal: str | None) -> Table:
    """A delimited text file's columns (module doc)."""
    import pandas as pd

    dialect, names = sniff(p, separator=separator, decimal=decimal)
    form = dialect.describe()
    if len(set(names)) != len(names):
        twice = sorted({c for c in names if names.count(c) > 1})
        raise DataError(src, "a header whose names differ", f"{', '.join(twice)} more than once in {names}")
    missing = [c for c in (need or []) if c not in names]
    if missing:
        raise missing_columns(src, need or [], missing, names, form)
    _count_fields(p, dialect, len(names), src)
    skip = list(range(dialect.header_line))
    if dialect.unit_line is not None:
        skip.append(dialect.unit_line)
    kw: dict[str, Any] = {"sep": dialect.separator, "decimal": dialect.decimal, "encoding": dialect.encoding,
                          "skiprows": skip, "header": 0, "comment": dialect.comment, "skip_blank_lines": True,
                          "usecols": need, "engine": "c", "quotechar": '"'}  # fmt: skip
    if dialect.separator == " ":
        kw["sep"] = r"\s+"
    try:
        try:  # numbers straight to float64: no column of objects to convert, a third less memory
            frame = pd.read_csv(p, dtype=np.float64, **kw)
        except ValueError:  # a cell that is not a number: read as text, to name it below
            frame = pd.read_csv(p, **kw)
    except (ValueError, UnicodeDecodeError, pd.errors.ParserError) as exc:
        raise DataError(src, "rows of numbers, one per sample", " ".join(str(exc).split())[:200]) from None
    if frame.shape[0] == 0:
        raise DataError(src, "rows of numbers after the header", "none")
    units = _units(names, [] if dialect.unit_line is None else _unit_cells(p, dialect))
    cols: dict[str, FloatArray] = {}
    for name in need if need is not None else names:
        col = frame[name]
        if col.dtype.kind not in "fiu":
            values = pd.to_numeric(col, errors="coerce")
            bad = np.flatnonzero(values.isna().to_numpy() & col.notna().to_numpy())
            if bad.size:
                raise DataError(f"{src}: {name}", "numbers", f"{str(col.iloc[int(bad[0])])[:40]!r} in data row "
                                f"{int(bad[0]) + 1} (read as {form})")  # fmt: skip
            col = values
        cols[name] = np.ascontiguousarray(col.to_numpy(dtype=np.float64))
        del frame[name]  # the frame's copy goes as the column's is taken
    return Table(src, names, cols, units, form)


def _unit_cells(p: Path, dialect: Dialect) -> list[str]:
    """The unit row's cells."""
    with p.open("r", encoding=dialect.encoding, newline="") as f:
        for i, line in enumerate(f):
            if i == dialect.unit_line:
                return _split(line.rstrip("\r\n"), dialect.separator)
    return []


def _parquet(p: Path, src: str) -> tuple[list[str], Any]:
    """A Parquet file's column names and a reader of one column."""
    try:
        import pyarrow.parquet as pq
    except ImportError:  # pragma: no cover - pyarrow is a dependency
        raise DataError(src, "a Parquet file read with pyarrow", "pyarrow not installed") from None
    try:
        pf = pq.ParquetFile(p)
        names = [str(c) for c in pf.schema_arrow.names]
    except Exception as exc:  # pyarrow's own errors: a damaged file
        raise DataError(src, "a readable Parquet file", " ".join(str(exc).split())[:160]) from None

    def read(name: str) -> FloatArray:
        col = pf.read(columns=[name]).column(0)
        try:
            return as_seconds(col.to_numpy())
        except (TypeError, ValueError) as exc:
            raise DataError(f"{src}: {name}", "a column of numbers", f"{col.type} ({exc})") from None

    return names, read


def as_seconds(values: Any) -> FloatArray:
    """A column as float64; date-times (``datetime64``) as seconds from the column's first (exact to the
    nanosecond: seconds since 1970 as float64 would keep only some 0.2 us, a jitter of 5e-4 of a 2 kHz step).

    Parameters
    ----------
    values
        A column's values (an array, or what converts to one).
    """
    a = np.asarray(values)
    if a.dtype.kind == "M":
        lost = np.isnat(a)  # a missing stamp: a lost sample
        ns = a.astype("datetime64[ns]").astype(np.int64)
        first = ns[~lost][0] if (~lost).any() else 0
        out = (ns - first) * 1e-9
        out[lost] = np.nan
        return np.ascontiguousarray(out)
    return np.ascontiguousarray(a.astype(np.float64))


def _hdf5(p: Path, src: str) -> tuple[list[str], Any]:
    """An HDF5 file's column names and a reader of one column (module doc: the layouts read)."""
    try:
        import h5py
    except ImportError:  # pragma: no cover - h5py is a dependency
        raise DataError(src, "an HDF5 file read with h5py", "h5py not installed") from None
    try:
        f = h5py.File(p, "r")
    except OSError as exc:
        raise DataError(src, "a readable HDF5 file", " ".join(str(exc).split())[:160]) from None
    with f:
        found = _hdf5_columns(f)
        if found is None:
            groups = [k for k in f if isinstance(f[k], h5py.Group)]
            found = _hdf5_columns(f[groups[0]]) if len(groups) == 1 else None
        if found is None:
            raise DataError(src, "an HDF5 file of columns: equal-length 1-D datasets, a compound dataset, or a 2-D "
                            "dataset with a 'columns' attribute", f"the datasets {_hdf5_listing(f)}")  # fmt: skip
        names, arrays = found
    return names, lambda name: arrays[name]


def _hdf5_columns(g: Any) -> tuple[list[str], dict[str, FloatArray]] | None:
    """The columns of one HDF5 group, or None when it holds none of the layouts."""
    import h5py

    sets = {k: g[k] for k in g if isinstance(g[k], h5py.Dataset)}
    one = {k: d for k, d in sets.items() if d.ndim == 1 and d.dtype.names is None and d.dtype.kind in "fiu"}
    lengths = {d.shape[0] for d in one.values()}
    if len(one) >= 2 and len(lengths) == 1:
        return list(one), {k: np.asarray(d[()], dtype=np.float64) for k, d in one.items()}
    for d in sets.values():
        if d.dtype.names is not None and d.ndim == 1:
            data = d[()]
            return list(d.dtype.names), {k: np.asarray(data[k], dtype=np.float64) for k in d.dtype.names}
        if d.ndim == 2 and "columns" in d.attrs:
            cols = [c.decode() if isinstance(c, bytes) else str(c) for c in d.attrs["columns"]]
            data = np.asarray(d[()], dtype=np.float64)
            if data.shape[1] != len(cols) and data.shape[0] == len(cols):
                data = data.T
            if data.shape[1] == len(cols):
                return cols, {c: np.ascontiguousarray(data[:, k]) for k, c in enumerate(cols)}
    return None


def _hdf5_listing(f: Any) -> str:
    """The file's datasets with their shapes, for a message."""
    out: list[str] = []
    f.visititems(lambda name, obj: out.append(f"{name} {getattr(obj, 'shape', '')}") if hasattr(obj, "shape") else None)
    text = ", ".join(out) or "none"
    return text[:300]
