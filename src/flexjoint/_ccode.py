"""C as flexjoint writes and builds it: exact double literals, and shared libraries from the system compiler.

Both compiled paths go through :func:`load_library`: the rigid body's terms for the simulation
loop (:class:`~flexjoint.model.rigid_body_code.CompiledRigidBody`) and an exported controller
(:class:`~flexjoint.export.compiled.CompiledController`). The compiler is ``$CC`` or ``cc``
(:func:`compiler`); a library is built once into :func:`cache_directory` (``$FLEXJOINT_CACHE``,
default ``~/.cache/flexjoint``), named by a hash of its sources and flags, and loaded with
:mod:`ctypes`. Without a compiler, or when the code does not compile, :class:`CompilerError`
says so (the compiler's first lines quoted).
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from .errors import CompilerError

__all__ = ["SHARED_FLAGS", "c_double", "cache_directory", "compiler", "load_library", "no_compiler"]

#: What every build adds to its caller's flags: position-independent code linked as a shared library.
SHARED_FLAGS = ("-fPIC", "-shared")
#: The compiler's messages quoted in a :class:`CompilerError` [lines].
QUOTED_LINES = 8

#: The C files of a library: file name -> text (``.c`` files are compiled, the others are headers beside them).
Sources = Mapping[str, str]


def c_double(x: float) -> str:
    """A C double literal that reads back to the same double (the shortest round-trip decimal)."""
    s = repr(float(x))
    return s if any(ch in s for ch in ".en") else s + ".0"


def compiler() -> str | None:
    """The C compiler to use: ``$CC`` or ``cc`` when on the path, else ``None``."""
    return shutil.which(os.environ.get("CC", "cc"))


def no_compiler() -> CompilerError:
    """The error for a machine without the compiler :func:`compiler` looks for."""
    return CompilerError(f"no C compiler: {os.environ.get('CC', 'cc')!r} is not on the path (set CC or install one)")


def cache_directory() -> Path:
    """Where compiled libraries are kept: ``$FLEXJOINT_CACHE`` or ``~/.cache/flexjoint``."""
    return Path(os.environ.get("FLEXJOINT_CACHE", Path.home() / ".cache" / "flexjoint"))


def library_path(stem: str, flags: Sequence[str], key: bytes) -> Path:
    """``cache_directory() / "{stem}-{hash}.so"``, the hash (sha256, 20 hex digits) of the flags and ``key``."""
    digest = hashlib.sha256(json.dumps([stem, list(flags), list(SHARED_FLAGS)]).encode())
    digest.update(key)
    return cache_directory() / f"{stem}-{digest.hexdigest()[:20]}.so"


def _sources_key(sources: Sources) -> bytes:
    return json.dumps(sorted(sources.items())).encode()


def load_library(
    stem: str,
    sources: Sources | Callable[[], Sources],
    *,
    flags: Sequence[str],
    failure: str,
    key: bytes | None = None,
) -> tuple[Path, ctypes.CDLL]:
    """The shared library of ``sources``, built when not cached, and loaded: ``(path, library)``.

    Parameters
    ----------
    stem
        The start of the library's file name (``rigid-body``, ``controller``).
    sources
        The C files, file name -> text; or a function that makes them, called only when the
        library is not cached (with ``key``).
    flags
        The compiler flags (:data:`SHARED_FLAGS` and ``-lm`` are added).
    failure
        The sentence of the error when the code does not compile ("... does not compile").
    key
        What determines the sources, hashed instead of them (for sources that are costly to make).

    Raises
    ------
    CompilerError
        Without a compiler (:func:`no_compiler`), or when the code does not compile.
    """
    if key is None:
        if callable(sources):
            sources = sources()
        key = _sources_key(sources)
    path = library_path(stem, flags, key)
    if not path.is_file():
        _build(path, sources() if callable(sources) else sources, flags, failure)
    return path, ctypes.CDLL(str(path))


def _build(path: Path, sources: Sources, flags: Sequence[str], failure: str) -> None:
    cc = compiler()
    if cc is None:
        raise no_compiler()
    path.parent.mkdir(parents=True, exist_ok=True)
    # built beside the cache (one file system: the move is atomic, parallel builds never see half a library)
    with tempfile.TemporaryDirectory(dir=path.parent, prefix=".build-") as tmp:
        for name, text in sources.items():
            (Path(tmp) / name).write_bytes(text.encode("utf-8", "surrogateescape"))  # a file's bytes as read
        c_files = [name for name in sources if name.endswith(".c")]
        cmd = [os.path.abspath(cc), *flags, *SHARED_FLAGS, *c_files, "-o", path.name, "-lm"]
        done = subprocess.run(cmd, cwd=tmp, capture_output=True, encoding="utf-8", errors="replace", check=False)
        if done.returncode != 0:
            first = "\n".join((done.stderr or done.stdout).strip().splitlines()[:QUOTED_LINES])
            raise CompilerError(f"{failure}:\n{first}")
        os.replace(Path(tmp) / path.name, path)
