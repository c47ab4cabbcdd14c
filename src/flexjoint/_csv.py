"""Reading a CSV of numbers with named columns, every failure naming the file (a leaf module)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ._checks import FloatArray
from .errors import DataError

__all__ = ["read_columns"]


def read_columns(path: str | Path, need: Sequence[str], what: str) -> tuple[str, FloatArray, dict[str, int]]:
    """``(source, table, column index by name)`` of a CSV whose header has every column of ``need``.

    Raises
    ------
    DataError
        Naming the file: no such file (``what`` says what was expected), missing columns, or rows that
        are not numbers or have the wrong length. Empty cells read as NaN for the caller's checks.
    """
    p = Path(path)
    src = str(p)
    if not p.exists():
        raise DataError(src, what, "no such file")
    if not p.is_file():
        raise DataError(src, what, "a folder" if p.is_dir() else "not a regular file")
    from ._input import MAX_INPUT_BYTES

    if p.stat().st_size > MAX_INPUT_BYTES:
        raise DataError(src, f"{what} of at most {MAX_INPUT_BYTES // 2**20} MiB", f"{p.stat().st_size // 2**20} MiB")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(src, f"{what} (UTF-8 text)", " ".join(str(exc).split())[:100]) from None
    lines = text.splitlines()
    header = [h.strip() for h in (lines[0] if lines else "").strip().split(",")]
    missing = [c for c in need if c not in header]
    if missing:
        raise DataError(src, f"the columns {', '.join(need)}", f"missing {', '.join(missing)}")
    if not any(line.strip() for line in lines[1:]):  # numpy would warn "Empty input file" on stderr
        raise DataError(src, "rows of numbers after the header", "none")
    try:
        table = np.genfromtxt(lines, delimiter=",", skip_header=1, dtype=float, ndmin=2, filling_values=np.nan)
    except ValueError as exc:
        # numpy's message spans lines ("... !\n    Line #7 (got 10 columns instead of 9)"): keep it on one
        raise DataError(src, "rows of numbers, one per sample", " ".join(str(exc).split())) from None
    if table.ndim != 2 or table.shape[1] != len(header):
        raise DataError(src, f"{len(header)} values per row", f"shape {table.shape}")
    return src, table, {h: i for i, h in enumerate(header)}
