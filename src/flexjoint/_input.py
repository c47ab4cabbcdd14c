"""Reading input files safely: a leaf helper that every layer may use.

Every JSON and YAML file flexjoint reads goes through here, so that whatever is in the file
ends as a :class:`~flexjoint.errors.ModelFileError` naming the file, never as an exception
from deep inside a parser: a missing file or a folder, unreadable bytes, a file larger than
:data:`MAX_INPUT_BYTES`, a syntax error (with its line), nesting too deep for the parser
(``RecursionError``), and YAML anchors (aliases can make a small file expand to a huge one).
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import yaml

from .errors import ModelFileError

__all__ = ["MAX_INPUT_BYTES", "read_json", "read_text", "yaml_load"]

#: The largest input file read [bytes]: far beyond any model, gains or measurement file of a robot
MAX_INPUT_BYTES = 512 * 1024 * 1024


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of ``path`` (``what``: the kind of file, for the message)."""
    p = Path(path)
    if not p.exists():
        raise ModelFileError(str(p), "", f"no such {what}")
    if p.is_dir():
        raise ModelFileError(str(p), "", f"expected a {what}, got a folder")
    try:
        if p.stat().st_size > MAX_INPUT_BYTES:
            raise ModelFileError(str(p), "", f"larger than {MAX_INPUT_BYTES // 2**20} MiB: not a {what}")
        return p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelFileError(str(p), "", f"cannot be read as a {what} ({' '.join(str(exc).split())[:120]})") from None


def read_json(path: str | Path, what: str) -> Any:
    """The JSON content of ``path`` (module doc)."""
    text = read_text(path, what)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ModelFileError(str(path), "", f"not a readable JSON file (line {exc.lineno}: {exc.msg})") from None
    except RecursionError:
        raise ModelFileError(str(path), "", "not a readable JSON file (nested too deeply)") from None


#: The deepest bracket nesting a YAML file may have (PyYAML parses deep nesting in quadratic time)
MAX_YAML_DEPTH = 100


def _bracket_depth(text: str) -> int:
    """The deepest nesting of ``[`` and ``{`` in ``text`` (brackets in quoted strings count too: an upper bound)."""
    import re

    depth = deepest = 0
    for m in re.finditer(r"[\[\]{}]", text):
        depth += 1 if m.group() in "[{" else -1
        deepest = max(deepest, depth)
    return deepest


#: YAML 1.2's floats: PyYAML (YAML 1.1) reads ``1e-3`` and ``2E5``, without a dot, as text. A digit must
#: follow a leading dot: ``._`` is text (PyYAML drops the underscores and could not read ``.`` as a number)
_FLOAT_12 = re.compile(
    r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)?$|^[-+]?\.(?:inf|Inf|INF)$"
    r"|^\.(?:nan|NaN|NAN)$"
)
_LOADERS: dict[type[Any], type[Any]] = {}


def _yaml12(loader: type[Any]) -> type[Any]:
    """``loader`` with YAML 1.2's float resolver added (``1e-3`` a number, as every engineer writes it)."""
    if loader not in _LOADERS:
        sub: Any = type(f"{loader.__name__}12", (loader,), {})
        sub.yaml_implicit_resolvers = {k: list(v) for k, v in loader.yaml_implicit_resolvers.items()}
        sub.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))
        _LOADERS[loader] = sub
    return _LOADERS[loader]


def yaml_load(text: str, source: str, loader: type[Any] = yaml.SafeLoader) -> Any:
    """The YAML content of ``text`` with a safe ``loader`` (module doc); ``source`` names it in messages."""
    if _bracket_depth(text) > MAX_YAML_DEPTH:
        raise ModelFileError(source, "", f"not a readable YAML file (nested too deeply: more than {MAX_YAML_DEPTH} "
                             "levels of brackets)")  # fmt: skip
    try:
        for event in yaml.parse(text, Loader=loader):
            if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None):
                raise ModelFileError(source, "", "YAML anchors and aliases (&, *) are not accepted")
        return yaml.load(text, Loader=_yaml12(loader))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else ""
        raise ModelFileError(source, where, f"not valid YAML ({getattr(exc, 'problem', None) or exc})") from None
    except RecursionError:
        raise ModelFileError(source, "", "not a readable YAML file (nested too deeply)") from None
