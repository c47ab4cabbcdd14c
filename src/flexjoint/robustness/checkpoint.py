"""A study's finished samples on disk as they come, so that a stopped study resumes where it stopped.

:class:`Checkpoint` keeps one file per finished batch (``batch-<first sample>.npz``, each written to a temporary
name and renamed, so a file is whole or absent) and the study's identity (``study.json``: the model, controller,
seed, uncertainty, scenario, settings and the flexjoint version) in a folder, by default ``unfinished/`` of the
study's output folder. Resuming reads the rows of every batch file whose study is the same, and the study
computes only the samples that are missing. Every sample depends only on ``(seed, index)``
(:func:`~flexjoint.model.uncertainty.draw`), so a resumed study has the rows, and the summary, of an uninterrupted
one; resuming with more samples grows it to that size. The folder is removed when the study's results are saved
(a finished study has none left to resume).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from .._json import jsonable
from .._version import __version__
from ..errors import ValidationError

__all__ = ["CHECKPOINT_FOLDER", "Checkpoint"]

#: the checkpoint's folder inside a study's output folder
CHECKPOINT_FOLDER = "unfinished"
_IDENTITY = "study.json"


class Checkpoint:
    """The finished samples of one study in ``directory`` (module doc).

    Parameters
    ----------
    directory
        The checkpoint's folder (made if missing).
    identity
        What makes the study this one (JSON-able; :func:`~flexjoint.robustness.robustness`'s settings).
    resume
        Keep the rows a previous run of the same study left; without it a folder that holds rows is refused, so
        that no finished work is lost by accident.

    Raises
    ------
    ValidationError
        Naming ``checkpoint``: rows there and ``resume`` false; naming ``resume``: rows of another study there
        (with the first setting that differs), or a file that cannot be read.
    """

    def __init__(self, directory: str | Path, identity: dict[str, Any], *, resume: bool = False) -> None:
        self.directory = Path(directory)
        self._identity = json.loads(json.dumps(jsonable({**identity, "flexjoint": __version__}), sort_keys=True))
        self.rows: dict[int, dict[str, Any]] = {}
        stored = self.directory / _IDENTITY
        if stored.exists():
            files = sorted(self.directory.glob("batch-*.npz"))
            if files and not resume:
                raise ValidationError("checkpoint", "a folder without an unfinished study (resume=True, --resume on "
                                      "the command line, continues it)",
                                      f"{len(files)} finished batch file(s) in {self.directory}")  # fmt: skip
            try:
                old = json.loads(stored.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise ValidationError("resume", f"a readable {_IDENTITY} in {self.directory}", str(exc)[:120]) from None
            if old != self._identity:
                key = next(k for k in sorted(set(old) | set(self._identity)) if old.get(k) != self._identity.get(k))
                raise ValidationError("resume", f"a checkpoint of the same study in {self.directory}",
                                      f"one whose {key!r} differs")  # fmt: skip
            for f in files:
                for row in _read(f):
                    self.rows[int(row["sample"])] = row
        self.directory.mkdir(parents=True, exist_ok=True)
        (self.directory / _IDENTITY).write_text(json.dumps(self._identity, sort_keys=True), encoding="utf-8")

    def add(self, rows: list[dict[str, Any]]) -> None:
        """Store a finished batch's rows (a file of their own, renamed into place whole).

        Parameters
        ----------
        rows
            The batch's rows, as :func:`~flexjoint.robustness.sampling.evaluate_batch` returns them.
        """
        if not rows:
            return
        first = min(int(r["sample"]) for r in rows)
        tmp = self.directory / f".batch-{first}.tmp.npz"
        columns: dict[str, Any] = {k: np.array([r[k] for r in rows]) for k in rows[0]}
        np.savez(tmp, **columns)
        os.replace(tmp, self.directory / f"batch-{first}.npz")
        for r in rows:
            self.rows[int(r["sample"])] = r

    def remove(self) -> None:
        """Remove the folder: the study is finished and saved."""
        shutil.rmtree(self.directory, ignore_errors=True)


def _read(path: Path) -> list[dict[str, Any]]:
    """The rows of one batch file, with the Python types :func:`evaluate_batch` gives (bool, int, float)."""
    try:
        with np.load(path) as data:
            columns = {k: data[k] for k in data.files}
    except (OSError, ValueError) as exc:
        raise ValidationError("resume", f"readable batch files in {path.parent}", f"{path.name}: {str(exc)[:100]}") \
            from None  # fmt: skip
    kinds = {"b": bool, "i": int, "u": int, "f": float}
    convert = {k: kinds.get(v.dtype.kind, float) for k, v in columns.items()}
    size = len(next(iter(columns.values()))) if columns else 0
    return [{k: convert[k](v[i]) for k, v in columns.items()} for i in range(size)]
