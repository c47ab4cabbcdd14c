"""Writing outputs safely: a leaf helper that every layer may use.

Every file flexjoint writes goes through here, so that three promises hold everywhere:

* **checked before any work**: :func:`check_output` refuses an empty path, an existing path of
  the wrong kind (a file where a folder is wanted, or the reverse), a path under a file, and a
  place that cannot be written, naming the option;
* **atomic**: :func:`atomic_file` writes into a temporary name beside the target and moves it
  into place (``os.replace``) only on success; :func:`output_folder` builds a folder's files in
  a temporary folder beside it and moves them in only when all are written. On any failure the
  temporary is removed and the target is as it was;
* **finite**: :func:`json_text` refuses NaN and infinity (naming the key that holds one), and
  :func:`check_finite` does the same for arrays before a CSV or ``.npz`` is written.

:func:`safe_name` turns user text (a model's name) into a file name that stays in its folder.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from ._json import jsonable
from .errors import ValidationError

__all__ = ["atomic_file", "check_finite", "check_output", "json_text", "output_folder", "safe_name", "write_text"]


def check_output(path: str | Path, name: str, kind: str = "file") -> Path:
    """``path`` as a :class:`~pathlib.Path`, refused before any work when it cannot take a ``kind``
    (``"file"`` or ``"folder"``) of output (module doc); ``name`` is the option or argument to blame."""
    text = str(path)
    if not text.strip():
        raise ValidationError(name, f"a {kind} to write", "an empty path")
    if "\x00" in text:
        raise ValidationError(name, f"a {kind} to write", "a path with a NUL character")
    p = Path(text)
    too_long = [part for part in p.parts if len(os.fsencode(part)) > 255]
    if too_long:
        raise ValidationError(name, f"a {kind} to write", f"a path whose name {too_long[0][:20]}... is longer than 255 "
                              "bytes")  # fmt: skip
    if p.is_symlink() and not p.exists():
        raise ValidationError(name, f"a {kind} to write", f"{text}, a symbolic link to nothing")
    if p.exists() and not (p.is_dir() or p.is_file()):
        raise ValidationError(name, f"a {kind} to write", f"{text}, an existing special file (a device or a pipe)")
    if kind == "folder" and p.exists() and not p.is_dir():
        raise ValidationError(name, "a folder to write into", f"{text}, an existing file")
    if kind == "file" and p.is_dir():
        raise ValidationError(name, "a file to write", f"{text}, an existing folder")
    parent = p.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise ValidationError(name, f"a {kind} to write", f"{text}, which lies under the file {parent}")
    try:  # a real probe: os.access says yes to root on read-only and virtual file systems
        fd, probe = tempfile.mkstemp(prefix=".flexjoint-probe.", dir=parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        why = exc.strerror or type(exc).__name__
        raise ValidationError(name, f"a {kind} in a writable place", f"{text} ({parent}: {why})") from None
    return p


@contextmanager
def atomic_file(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; moved onto ``path`` when the block ends without an
    exception, removed when it raises. The parent folders are made as needed."""
    target = Path(path)
    made = _make_parents(target)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # what a plain write leaves (mkstemp makes it private)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        _remove_parents(made)
        raise


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (:func:`atomic_file`); return the path."""
    with atomic_file(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


@contextmanager
def output_folder(path: str | Path, name: str = "output") -> Iterator[Path]:
    """A temporary folder beside ``path`` to write a folder's files into; when the block ends without an
    exception they are moved into ``path`` (made if missing; files of the same name replaced, others
    left alone), when it raises the temporary folder is removed and ``path`` is untouched."""
    target = check_output(path, name, "folder")
    made = _make_parents(target)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    done = False
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())  # what a plain mkdir leaves (mkdtemp makes it private)
        if not target.exists():
            os.replace(tmp, target)  # the whole folder at once
            return
        for item in sorted(tmp.iterdir()):
            dest = target / item.name
            if dest.is_dir() and not item.is_dir():
                raise ValidationError(name, f"a folder where {item.name} can be written", f"a folder {dest}")
            if dest.is_dir():
                shutil.rmtree(dest)
            os.replace(item, dest)
        done = True
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        if not done and not target.exists():
            _remove_parents(made)


def _make_parents(target: Path) -> list[Path]:
    """Make ``target``'s missing parent folders; return those made, deepest first (to remove on failure)."""
    made: list[Path] = []
    parent = target.parent
    while not parent.exists():
        made.append(parent)
        parent = parent.parent
    target.parent.mkdir(parents=True, exist_ok=True)
    return made


def _remove_parents(made: list[Path]) -> None:
    """Remove the folders :func:`_make_parents` made, when still empty: a failure leaves nothing behind."""
    for d in made:
        try:
            d.rmdir()
        except OSError:
            break


def _umask() -> int:
    """The process's file mode mask (read by setting it, then put back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _first_nonfinite(x: Any, where: str) -> str | None:
    """The key path of the first NaN or infinity in a JSON-like structure, or ``None``."""
    if isinstance(x, dict):
        for k, v in x.items():
            hit = _first_nonfinite(v, f"{where}.{k}" if where else str(k))
            if hit is not None:
                return hit
    elif isinstance(x, (list, tuple)):
        for i, v in enumerate(x):
            hit = _first_nonfinite(v, f"{where}[{i}]")
            if hit is not None:
                return hit
    elif isinstance(x, float) and not np.isfinite(x):
        return f"{where} = {x}"
    return None


def json_text(data: Any, what: str) -> str:
    """``data`` as indented JSON (numpy converted, :func:`~flexjoint._json.jsonable`); NaN and infinity are
    refused with the key that holds one (``what`` names the document)."""
    plain = jsonable(data)
    try:
        return json.dumps(plain, indent=2, allow_nan=False)
    except ValueError:
        where = _first_nonfinite(plain, "") or "a value"
        raise ValidationError(what, "finite numbers to write", where) from None


def check_finite(name: str, values: Any) -> None:
    """Refuse ``values`` (an array, or a mapping of name to array) holding NaN or infinity, naming the
    quantity and the first bad entry, before they are written."""
    items = values.items() if isinstance(values, dict) else [(None, values)]
    for key, v in items:
        a = np.asarray(v)
        if a.dtype.kind in "fc" and not np.all(np.isfinite(a)):
            bad = np.argwhere(~np.isfinite(a))[0]
            label = name if key is None else f"{name}.{key}"
            where = tuple(int(i) for i in bad)
            raise ValidationError(label, "finite numbers to write", f"{a[tuple(bad)]} at index {where}")


_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")


def safe_name(text: str, default: str = "model") -> str:
    """``text`` as a file name that stays in its folder: every run of characters other than letters, digits,
    ``.``, ``_``, ``+`` and ``-`` becomes ``_``, leading dots go; ``default`` when nothing is left."""
    name = _UNSAFE.sub("_", text).lstrip(".")[:120]
    return name if name.strip("_") else default
