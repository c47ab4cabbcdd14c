"""A seeded fuzz campaign for the ``flexjoint`` command line: mutated inputs, one forked run per case.

The contract it checks (README, ``flexjoint --help``): bad input to any command gives ONE line on
stderr starting with ``flexjoint: error: `` and exit code 2 (progress lines ``flexjoint: ... ...``
and ``warning: ...`` lines may come before it), never a traceback; nothing non-finite is written
into an output file; a failed command leaves no output behind; nothing hangs.

Pieces:

* **bases** (:func:`make_bases`): real input files written once per campaign by the CLI itself
  (``design``, ``excite``, ``simulate-experiment``, ``identify``, ``export-c``) plus the model
  library's YAML/URDF, a reference CSV and the uncertainty example of ``docs/robustness.md``.
  Making them in this process also warms it (imports, numba, matplotlib) for the forked cases.
* **mutators** (``mutate_tree``, ``mutate_text``, ``mutate_csv``, ``mutate_urdf``, the argument
  generators): numpy ``default_rng`` only, so a case is a pure function of ``(seed, index)``
  (:func:`make_case`); the input kind of case ``index`` comes from a fixed schedule
  (:data:`KIND_WEIGHTS`), whatever subset of kinds a campaign runs.
* **runner** (:func:`run_case`): ``flexjoint.cli.main(argv)`` in a forked child (copy of this warm
  process) with cwd = the case's folder, ``RLIMIT_AS`` capped, stdout/stderr captured, a
  ``SIGALRM`` timeout (which also tells where it hung) and a hard kill behind it; then the
  outcome is classified (:data:`OUTCOMES`).
* **campaign** (:func:`campaign`) and the report (:func:`failure_groups`, :func:`format_summary`,
  :func:`write_repros`).
"""

from __future__ import annotations

import contextlib
import copy
import faulthandler
import gc
import hashlib
import io
import json
import math
import multiprocessing
import multiprocessing.connection
import os
import re
import resource
import shlex
import shutil
import signal
import tempfile
import time
import traceback
import xml.etree.ElementTree as ET
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

Entry = Callable[[list[str]], int]

#: Every outcome of a case, best first.
OUTCOMES = ("ok", "refused", "strict", "traceback", "hang", "crash", "nonfinite", "partial", "failed")
#: The outcomes that break the contract. ``crash``: the child died of a signal (segfault, OOM kill);
#: ``failed``: an exit code other than 0, 2 and 3 (the contract's bad-input code is 2).
FAILURES = frozenset({"traceback", "hang", "crash", "nonfinite", "partial", "failed"})

#: Input kinds and their share of a campaign (integer weights of the schedule, see :func:`kind_of`).
KIND_WEIGHTS: dict[str, int] = {
    "baseline": 1,
    "args": 8,
    "output": 4,
    "gains": 6,
    "measurements": 3,
    "excitation": 2,
    "model_yaml": 4,
    "urdf": 4,
    "uncertainty": 3,
    "reference": 3,
    "controller": 3,
}
KINDS = tuple(KIND_WEIGHTS)

COMMANDS = (
    "models", "show", "design", "certify", "simulate", "compare", "export-mjcf", "export-c", "excite",
    "simulate-experiment", "identify", "robustness",
)  # fmt: skip

#: Where each command writes without ``-o`` (None: it writes nothing).
DEFAULT_OUTPUTS: dict[str, str | None] = {
    "models": None, "show": None, "design": None, "certify": None, "simulate": None,
    "compare": "compare-report", "export-mjcf": "robot.xml", "export-c": "fj_controller",
    "excite": "excitation.csv", "simulate-experiment": "measurements.csv", "identify": "identified",
    "robustness": None,
}  # fmt: skip
#: Commands whose ``-o`` is a folder.
FOLDER_OUTPUTS = frozenset({"simulate", "compare", "export-c", "identify", "robustness"})

TB, MED = "testbed-45", "medical-7dof"
TB_JOINTS, MED_JOINTS = ("j4", "j5"), ("j1", "j2", "j3", "j4", "j5", "j6", "j7")
SCENARIOS = ("step", "trajectory", "disturbance", "point_to_point")

#: The uncertainty example of docs/robustness.md.
UNCERTAINTY_EXAMPLE = """\
stiffness:     {distribution: uniform, low: 0.7, high: 1.3}
damping:       {distribution: lognormal, sigma: 0.5}
motor_inertia: {distribution: normal, sigma: 0.05}
link_inertia:  {distribution: uniform, low: 1.0, high: 1.5}
gravity:       {distribution: uniform, low: 0.9, high: 1.3}
coulomb:       {distribution: uniform, low: 0.5, high: 2.0}
viscous:       {distribution: uniform, low: 0.5, high: 2.0}
"""

DEFAULT_TIMEOUT_S = 30.0
#: After the timeout (SIGALRM in the child), how long before the child is killed (stuck in native code).
HARD_KILL_GRACE_S = 10.0
#: The child's address-space cap: at least this, and at least the warm parent's size plus 2 GiB.
MEMORY_LIMIT_BYTES = 4 << 30

_PROGRESS = re.compile(r"^flexjoint: .+ \.\.\.$")
_ERROR = "flexjoint: error: "
_NONFINITE_TOKENS = frozenset({"nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity", "-infinity"})


# ============================================================================ cases
@dataclass(frozen=True)
class Case:
    """One fuzz case: the argv, the input files it needs (relative path -> bytes) and what was mutated."""

    seed: int
    index: int
    kind: str
    command: str
    mutation: str
    argv: tuple[str, ...]
    files: tuple[tuple[str, bytes], ...] = ()
    dirs: tuple[str, ...] = ()
    symlinks: tuple[tuple[str, str], ...] = ()
    timeout_s: float = DEFAULT_TIMEOUT_S

    def materialize(self, workdir: Path) -> None:
        """Write the inputs into ``workdir`` (created)."""
        workdir.mkdir(parents=True, exist_ok=True)
        for d in self.dirs:
            (workdir / d).mkdir(parents=True, exist_ok=True)
        for name, data in self.files:
            p = workdir / name
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_bytes(data)
        for name, target in self.symlinks:
            (workdir / name).symlink_to(target)

    def shell(self) -> str:
        """The command line to reproduce it, from its folder."""
        return "flexjoint " + " ".join(shlex.quote(a) for a in self.argv)

    def input_names(self) -> list[str]:
        return [n for n, _ in self.files] + [f"{d}/" for d in self.dirs] + [f"{n} -> {t}" for n, t in self.symlinks]


@dataclass
class Bases:
    """The real input files every case starts from (name -> bytes), made once per campaign."""

    root: Path
    files: dict[str, bytes]

    def get(self, name: str) -> bytes:
        return self.files[name]

    def text(self, name: str) -> str:
        return self.files[name].decode("utf-8")


def _library_dir() -> Path:
    import flexjoint

    return Path(flexjoint.__file__).resolve().parent / "model" / "library"


def _in_process(argv: list[str], cwd: Path) -> tuple[int, str, str]:
    """``main(argv)`` in this process with cwd ``cwd`` (restored), output captured."""
    from flexjoint.cli import main

    out, err = io.StringIO(), io.StringIO()
    old = Path.cwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(list(argv))
    finally:
        os.chdir(old)
    return code, out.getvalue(), err.getvalue()


def reference_csv(joints: Sequence[str] = TB_JOINTS, amplitude: Sequence[float] = (0.1, -0.05)) -> bytes:
    """A planner's reference: t, q_d_<joint>, a degree-9 rest-to-rest move sampled at 1 kHz."""
    t = np.arange(0.0, 1.5 + 1e-9, 1e-3)
    x = np.clip((t - 0.25) / 1.0, 0.0, 1.0)
    s = np.polynomial.polynomial.polyval(x, [0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
    lines = [",".join(["t", *(f"q_d_{j}" for j in joints)])]
    for k in range(t.size):
        lines.append(",".join([f"{t[k]:.6g}", *(f"{a * s[k]:.12g}" for a in amplitude)]))
    return ("\n".join(lines) + "\n").encode()


def make_bases(root: Path) -> Bases:
    """Write the base inputs under ``root/base`` with the CLI itself (and warm this process); cached."""
    base = root / "base"
    done = base / ".complete"
    names = [
        "g.json", "siso.json", "arm.json", "x.csv", "m.csv", "plan.csv", "tb.yaml", "arm.yaml",
        "medical-7dof.urdf", "u.yaml", "u_id.yaml", "rt/fj_controller.json", "rt/fj_controller.c",
        "rt/fj_controller.h",
    ]  # fmt: skip
    if not done.exists():
        base.mkdir(parents=True, exist_ok=True)
        lib = _library_dir()
        shutil.copy(lib / "testbed-45.yaml", base / "tb.yaml")
        shutil.copy(lib / "medical-7dof.yaml", base / "arm.yaml")
        shutil.copy(lib / "medical-7dof.urdf", base / "medical-7dof.urdf")
        (base / "plan.csv").write_bytes(reference_csv())
        (base / "u.yaml").write_text(UNCERTAINTY_EXAMPLE, encoding="utf-8")
        (base / "warm").mkdir(exist_ok=True)
        steps = [
            ["design", TB, "-o", "g.json"],
            ["design", TB, "--method", "siso", "-o", "siso.json"],
            ["design", MED, "-o", "arm.json"],
            ["excite", TB, "-o", "x.csv", "--duration", "2"],
            ["simulate-experiment", TB, "--excitation", "x.csv", "-o", "m.csv"],
            ["identify", "m.csv", "--model", TB, "-o", "idn"],
            ["export-c", TB, "--gains", "g.json", "-o", "rt", "--samples", "20"],
        ]
        warm = [  # warm-up only (a failure here is the campaign's to find): compiled loops, plots, C code
            ["simulate", TB, "--gains", "g.json", "--duration", "0.05", "-o", "warm/run"],
            ["simulate", TB, "--gains", "g.json", "--reference", "plan.csv", "--feedforward", "--duration", "0.1"],
            ["simulate", MED, "--gains", "arm.json", "--duration", "0.02"],
            ["simulate", TB, "--controller", "rt", "--duration", "0.02"],
            ["certify", MED, "--gains", "arm.json", "--scenario", "none"],
            ["robustness", TB, "--gains", "g.json", "--uncertainty", "u.yaml", "--samples", "4", "--workers", "1",
             "--scenario", "step", "--duration", "0.05", "-o", "warm/rob"],
            ["export-mjcf", MED, "-o", "warm/arm.xml"],
        ]  # fmt: skip
        for argv in steps:
            code, _out, err = _in_process(argv, base)
            if code != 0:
                raise RuntimeError(f"base input failed: flexjoint {' '.join(argv)}: {err.strip()}")
        for argv in warm:
            with contextlib.suppress(Exception):
                _in_process(argv, base)
        shutil.copy(base / "idn" / "uncertainty.yaml", base / "u_id.yaml")
        done.write_text("ok\n", encoding="utf-8")
    return Bases(base, {n: (base / n).read_bytes() for n in names})


# ============================================================================ generators
class Gen:
    """The random source of one case (``default_rng([seed, index])``) and the value generators."""

    def __init__(self, seed: int, index: int) -> None:
        self.rng = np.random.default_rng([seed, index])

    def chance(self, p: float) -> bool:
        return bool(self.rng.random() < p)

    def pick(self, seq: Sequence[Any], weights: Sequence[float] | None = None) -> Any:
        if weights is None:
            return seq[int(self.rng.integers(len(seq)))]
        w = np.asarray(weights, dtype=float)
        return seq[int(self.rng.choice(len(seq), p=w / w.sum()))]

    def integer(self, lo: int, hi: int) -> int:
        """Uniform in [lo, hi]."""
        return int(self.rng.integers(lo, hi + 1))

    def log_uniform(self, lo: float, hi: float) -> float:
        return float(10.0 ** self.rng.uniform(math.log10(lo), math.log10(hi)))

    def plausible(self, lo: float, hi: float) -> float:
        if lo > 0.0 and hi / lo > 10.0:
            return self.log_uniform(lo, hi)
        return float(self.rng.uniform(lo, hi))


#: Numbers as command-line text: specials, overflow, junk.
SPECIAL_FLOAT_TEXT = (
    "nan", "NaN", "-nan", "inf", "-inf", "Infinity", "1e308", "-1e308", "1.8e308", "1e-300", "-1e-300", "5e-324",
    "0", "-0", "0.0", "-1", "-1e-9", "1e400", "1" + "0" * 400, "abc", "", " ", "1,2", "0x10", "1_000", "1e", "--1",
    "\u0661", "+1", "1e-12", "1e12", "1e6", "1e-6", "3", "1e9",
)  # fmt: skip
SPECIAL_INT_TEXT = (
    "-1", "0", "1", "2", "1.5", "abc", "", "1e3", "18446744073709551616", "-9223372036854775809", "1" + "0" * 400,
    "0x10", " 3", "-0", "2147483648", "1000000000", "nan", "inf",
)  # fmt: skip
SPECIAL_WORDS = ("", "abc", "STEP", "step ", "none", "ünïcode", "step,trajectory", "../x", "-", "None", "0", " ")
#: Numbers in structured files (JSON/YAML).
SPECIAL_NUMBERS: tuple[Any, ...] = (
    math.nan, math.inf, -math.inf, 1e308, -1e308, 1e-300, -1e-300, 5e-324, 0.0, -0.0, 0, -1, 1, 10**400, -(10**400),
    2**63, 2**64, 1.7976931348623157e308, 1e16, -1e16,
)  # fmt: skip
SPECIAL_OTHER: tuple[Any, ...] = ("abc", "", "1.0", "nan", None, True, False, [], {}, [1.0], [[1.0]], {"a": 1}, "j9")
SCALE_FACTORS = (1e300, -1.0, 1e-300, 0.0, 1e10, 1e-10, -1e300)
#: Raw JSON tokens (written verbatim): overflow literals, invalid JSON, deep nesting.
RAW_JSON = (
    "1e999", "-1e999", "1" + "0" * 400, "NaN", "-Infinity", "Infinity", "1.7976931348623159e308", "01", "0x10",
    "[" * 100 + "1" + "]" * 100, "[" * 5000 + "]" * 5000, "{" + '"a":{' * 3000 + "}" * 3001, "-", "1e-400", '"\\ud800"',
)  # fmt: skip
#: Raw YAML scalars (written verbatim): YAML 1.1 traps (1e-300 is a string, 1.0e+400 is inf, 12:30 is 750, yes is true).
RAW_YAML = (
    ".nan", ".inf", "-.inf", "1e-300", "1e400", "1.0e+400", "0x10", "0o17", "1_000", "~", "yes", "no", "on",
    "2001-01-01", "12:30", "'1.0'", "null", "!!python/object:os.system", "[" * 3000 + "]" * 3000, "*undefined",
    "!!binary aGVsbG8=", "1.0e-320", "-1.0e+308", "{a: 1, a: 2}",
)  # fmt: skip


@dataclass(frozen=True)
class _Raw:
    """A token written verbatim into a JSON/YAML file by :func:`dump_json` / :func:`dump_yaml`."""

    text: str


def _collect_raw(tree: Any, out: list[str]) -> Any:
    if isinstance(tree, _Raw):
        out.append(tree.text)
        return f"@@RAW_{len(out) - 1}@@"
    if isinstance(tree, dict):
        return {k: _collect_raw(v, out) for k, v in tree.items()}
    if isinstance(tree, list):
        return [_collect_raw(v, out) for v in tree]
    return tree


def _put_raw(text: str, raws: list[str]) -> str:
    return re.sub(r"""['"]?@@RAW_(\d+)@@['"]?""", lambda m: raws[int(m.group(1))], text)


def dump_json(tree: Any) -> bytes:
    raws: list[str] = []
    plain = _collect_raw(tree, raws)
    return _put_raw(json.dumps(plain, indent=2), raws).encode()


def dump_yaml(tree: Any) -> bytes:
    raws: list[str] = []
    plain = _collect_raw(tree, raws)
    return _put_raw(yaml.safe_dump(plain, sort_keys=False, default_flow_style=None, width=10**6), raws).encode()


# ---------------------------------------------------------------- tree mutations (JSON / YAML)
Path_ = tuple[Any, ...]


def _paths(tree: Any, prefix: Path_ = ()) -> Iterator[Path_]:
    yield prefix
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            yield from _paths(v, (*prefix, i))


def _get(tree: Any, path: Path_) -> Any:
    for p in path:
        tree = tree[p]
    return tree


def _set(tree: Any, path: Path_, value: Any) -> Any:
    if not path:
        return value
    _get(tree, path[:-1])[path[-1]] = value
    return tree


def _delete(tree: Any, path: Path_) -> Any:
    if not path:
        return None
    parent = _get(tree, path[:-1])
    del parent[path[-1]]
    return tree


def fmt_path(path: Path_) -> str:
    return "$" + "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in path)


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _map_numbers(tree: Any, fn: Callable[[Any], Any]) -> Any:
    if isinstance(tree, dict):
        return {k: _map_numbers(v, fn) for k, v in tree.items()}
    if isinstance(tree, list):
        return [_map_numbers(v, fn) for v in tree]
    return fn(tree) if _is_number(tree) else tree


def _scale(x: Any, f: float) -> Any:
    try:
        return float(x) * f
    except OverflowError:
        return math.inf


def _special_value(g: Gen, raw: Sequence[str]) -> Any:
    r = g.rng.random()
    if r < 0.55:
        return g.pick(SPECIAL_NUMBERS)
    if r < 0.8:
        return copy.deepcopy(g.pick(SPECIAL_OTHER))
    return _Raw(g.pick(raw))


def mutate_tree(g: Gen, tree: Any, raw: Sequence[str], names: Sequence[str] = ()) -> tuple[Any, str]:
    """One structural mutation of a JSON/YAML tree; ``names``: plausible wrong names (joints)."""
    tree = copy.deepcopy(tree)
    paths = list(_paths(tree))
    if isinstance(tree, dict) and tree and g.chance(0.5):  # spread over the top-level keys
        key = g.pick(list(tree))
        paths = [p for p in paths if p[:1] == (key,)]
    path = paths[g.integer(0, len(paths) - 1)]
    node = _get(tree, path)
    where = fmt_path(path)
    wrong_names = [*names, "j9", "J4", "", "j4 ", "joint_4", "j4\u200b"]
    if _is_number(node):
        op = g.pick(["special", "other", "scale", "delete", "wrap", "raw"], [5, 1.5, 2, 1, 0.5, 1.5])
    elif isinstance(node, str):
        op = g.pick(["name", "special", "delete", "long", "raw"], [3, 2, 1, 0.5, 1])
    elif isinstance(node, list):
        op = g.pick(["drop", "append", "empty", "scalar", "transpose", "fill", "reverse", "deep", "special",
                     "scale_all", "raw"], [2, 2, 1, 1, 1, 2, 1, 0.3, 1, 1.5, 0.7])  # fmt: skip
    elif isinstance(node, dict):
        op = g.pick(["delete_key", "add_key", "rename_key", "empty", "list", "scale_all", "special", "fill"],
                    [3, 1.5, 2, 0.5, 0.5, 1.5, 0.5, 1])  # fmt: skip
    else:
        op = g.pick(["special", "delete", "raw"])
    if not path and op in ("delete", "drop"):
        op = "special"
    desc = f"{where} {op}"
    if op == "special":
        v = _special_value(g, raw)
        tree = _set(tree, path, v)
        desc = f"{where} = {v!r:.40}"
    elif op == "other":
        v = copy.deepcopy(g.pick(SPECIAL_OTHER))
        tree = _set(tree, path, v)
        desc = f"{where} = {v!r:.40}"
    elif op == "raw":
        v = _Raw(g.pick(raw))
        tree = _set(tree, path, v)
        desc = f"{where} = raw {v.text[:30]!r}"
    elif op == "scale":
        f = g.pick(SCALE_FACTORS)
        tree = _set(tree, path, _scale(node, f))
        desc = f"{where} *= {f:g}"
    elif op == "delete":
        tree = _delete(tree, path)
    elif op == "wrap":
        tree = _set(tree, path, [node])
    elif op == "name":
        v = g.pick(wrong_names)
        tree = _set(tree, path, v)
        desc = f"{where} = {v!r}"
    elif op == "long":
        tree = _set(tree, path, node * 1000 if node else "x" * 5000)
    elif op == "drop":
        if node:
            node.pop(g.integer(0, len(node) - 1))
    elif op == "append":
        node.append(copy.deepcopy(node[0]) if node else 1.0)
    elif op == "empty":
        tree = _set(tree, path, type(node)())
    elif op == "scalar":
        tree = _set(tree, path, 1.0)
    elif op == "transpose":
        if node and all(isinstance(r, list) for r in node):
            width = max(len(r) for r in node)
            tree = _set(tree, path, [[r[i] for r in node if i < len(r)] for i in range(width)][::-1] or [[]])
        else:
            tree = _set(tree, path, [[x] for x in node])
    elif op == "fill":
        v = g.pick([math.nan, math.inf, 0.0, -1.0, 1e308, 1e-300, 10**400])
        tree = _set(tree, path, _map_numbers(node, lambda _x: v))
        desc = f"{where} all numbers = {v!r:.20}"
    elif op == "scale_all":
        f = g.pick(SCALE_FACTORS)
        tree = _set(tree, path, _map_numbers(node, lambda x: _scale(x, f)))
        desc = f"{where} all numbers *= {f:g}"
    elif op == "reverse":
        node.reverse()
    elif op == "deep":
        tree = _set(tree, path, _Raw("[" * 3000 + "]" * 3000))
    elif op == "delete_key":
        if node:
            k = g.pick(list(node))
            del node[k]
            desc = f"{fmt_path((*path, k))} deleted"
    elif op == "add_key":
        node[g.pick(["extra", "K_P ", "unknown", "joints2", ""])] = _special_value(g, raw)
    elif op == "rename_key":
        if node:
            k = g.pick(list(node))
            new = g.pick([k.upper() if isinstance(k, str) else 1, f"{k}_x", f" {k}", g.pick(wrong_names) or "x"])
            node[new] = node.pop(k)
            desc = f"{fmt_path((*path, k))} renamed {new!r}"
    elif op == "list":
        tree = _set(tree, path, list(node.values()))
    return tree, desc


# ---------------------------------------------------------------- text mutations
def mutate_bytes(g: Gen, data: bytes) -> tuple[bytes, str]:
    """A byte-level mutation: truncation, junk, encoding."""
    op = g.pick(["truncate", "empty", "junk", "binary", "bom", "latin1", "drop_line", "dup_line", "swap_lines",
                 "crlf", "nul", "double"])  # fmt: skip
    lines = data.split(b"\n")
    if op == "truncate":
        cut = g.integer(0, max(0, len(data) - 1))
        return data[:cut], f"truncated at byte {cut} of {len(data)}"
    if op == "empty":
        return b"", "empty file"
    if op == "junk":
        at = g.integer(0, len(data))
        junk = g.pick([b"}{", b"\x00\x01", b"<<<", b"\"", b":", b"\n- -\n", b"\t"])
        return data[:at] + junk + data[at:], f"junk {junk!r} at byte {at}"
    if op == "binary":
        return bytes(g.rng.integers(0, 256, 512, dtype=np.uint8)), "random binary"
    if op == "bom":
        return b"\xef\xbb\xbf" + data, "UTF-8 BOM"
    if op == "latin1":
        at = g.integer(0, len(data))
        return data[:at] + b"\xff\xfe\xe9" + data[at:], f"invalid UTF-8 at byte {at}"
    if op == "drop_line" and len(lines) > 1:
        k = g.integer(0, len(lines) - 1)
        return b"\n".join(lines[:k] + lines[k + 1 :]), f"line {k + 1} dropped"
    if op == "dup_line" and lines:
        k = g.integer(0, len(lines) - 1)
        return b"\n".join(lines[: k + 1] + lines[k:]), f"line {k + 1} duplicated"
    if op == "swap_lines" and len(lines) > 2:
        a, b = g.integer(0, len(lines) - 1), g.integer(0, len(lines) - 1)
        lines[a], lines[b] = lines[b], lines[a]
        return b"\n".join(lines), f"lines {a + 1} and {b + 1} swapped"
    if op == "crlf":
        return data.replace(b"\n", b"\r\n"), "CRLF line ends"
    if op == "nul":
        return data.replace(b" ", b"\x00", 1), "a NUL byte"
    return data + data, "content doubled"


# ---------------------------------------------------------------- CSV mutations
def _parse_csv(data: bytes) -> tuple[list[str], list[list[str]]]:
    lines = data.decode("utf-8").strip("\n").split("\n")
    return lines[0].split(","), [ln.split(",") for ln in lines[1:]]


def _write_csv(header: list[str], rows: list[list[str]], sep: str = ",", end: str = "\n") -> bytes:
    return (end.join(sep.join(r) for r in [header, *rows]) + end).encode()


def mutate_csv(g: Gen, data: bytes, limit_rows: int | None = None) -> tuple[bytes, str]:
    """A CSV mutation: cells, columns, rows, time axis, format."""
    try:
        header, rows = _parse_csv(data)
    except UnicodeDecodeError:  # already mangled by an earlier mutation
        return mutate_bytes(g, data)
    if limit_rows is not None:
        rows = rows[:limit_rows]
    ncol = len(header)
    data_cols = list(range(1, ncol)) if ncol > 1 else [0]
    op = g.pick(
        ["const_col", "cells", "scale_col", "delete_col", "dup_col", "rename_col", "shuffle_cols", "empty",
         "header_only", "one_row", "two_rows", "few_rows", "short_row", "long_row", "swap_rows", "reverse_time",
         "dup_time", "const_time", "jitter_time", "gap_time", "scale_time", "negative_time", "nonnumeric",
         "semicolon", "quoted", "blank_lines", "comment", "coarse", "zero_all", "bytes", "huge_rows", "spaces",
         "no_header", "nan_col"],
        [3, 4, 3, 2, 2, 2, 1, 1, 1, 1, 1, 1, 1, 1, 1.5, 1, 1.5, 1, 1.5, 1, 1.5, 1, 2, 1, 1, 1, 1, 1, 1, 2, 0.5, 1,
         1, 2],
    )  # fmt: skip

    def col_values(c: int, fn: Callable[[float, int], str]) -> None:
        for i, r in enumerate(rows):
            if c < len(r):
                try:
                    r[c] = fn(float(r[c]), i)
                except ValueError:
                    pass

    desc = op
    if op == "const_col":
        c = g.pick(data_cols)
        v = g.pick(["0", "1", "0.5", "-3"])
        col_values(c, lambda _x, _i: v)
        desc = f"column {header[c]} constant {v}"
    elif op in ("cells", "nonnumeric"):
        pool = (["nan", "NaN", "inf", "-inf", "1e400", "", "1e308", "-1e308"] if op == "cells"
                else ["abc", "1.2.3", "--", "0x1p3", "1e", "true", "'1'", "\u0661"])  # fmt: skip
        k = g.pick([1, 1, 3, 50])
        for _ in range(k):
            if rows:
                i, c = g.integer(0, len(rows) - 1), g.integer(0, ncol - 1)
                if c < len(rows[i]):
                    rows[i][c] = g.pick(pool)
        desc = f"{k} cell(s) set from {pool[:3]}..."
    elif op == "nan_col":
        c = g.pick(data_cols)
        v = g.pick(["nan", "inf", "-inf"])
        col_values(c, lambda _x, _i: v)
        desc = f"column {header[c]} all {v}"
    elif op == "scale_col":
        c, f = g.pick(data_cols), g.pick([1e300, 1e-300, -1.0, 1e20, 1e-20])
        col_values(c, lambda x, _i: repr(x * f))
        desc = f"column {header[c]} scaled by {f:g}"
    elif op == "delete_col":
        c = g.integer(0, ncol - 1)
        desc = f"column {header[c]} deleted"
        header = header[:c] + header[c + 1 :]
        rows = [r[:c] + r[c + 1 :] for r in rows]
    elif op == "dup_col":
        c = g.integer(0, ncol - 1)
        header = [*header, header[c]]
        rows = [[*r, r[c] if c < len(r) else ""] for r in rows]
        desc = f"column {header[c]} duplicated"
    elif op == "rename_col":
        c = g.integer(0, ncol - 1)
        new = g.pick([header[c].upper(), header[c] + "_x", " " + header[c], "q_d_j9", "current_3", "", "T"])
        desc = f"column {header[c]} renamed {new!r}"
        header[c] = new
    elif op == "shuffle_cols":
        perm = g.rng.permutation(ncol)
        header = [header[p] for p in perm]
        rows = [[r[p] if p < len(r) else "" for p in perm] for r in rows]
        desc = f"columns reordered {list(perm)}"
    elif op == "empty":
        return b"", "empty file"
    elif op == "header_only":
        rows = []
    elif op == "one_row":
        rows = rows[:1]
    elif op == "two_rows":
        rows = rows[:2]
    elif op == "few_rows":
        rows = rows[: g.integer(3, 40)]
        desc = f"first {len(rows)} rows only"
    elif op == "short_row" and rows:
        i = g.integer(0, len(rows) - 1)
        rows[i] = rows[i][: g.integer(0, max(0, len(rows[i]) - 1))]
        desc = f"row {i + 2} truncated to {len(rows[i])} cells"
    elif op == "long_row" and rows:
        i = g.integer(0, len(rows) - 1)
        rows[i] = [*rows[i], "1.0"]
        desc = f"row {i + 2} has an extra cell"
    elif op == "swap_rows" and len(rows) > 2:
        a, b = g.integer(0, len(rows) - 1), g.integer(0, len(rows) - 1)
        rows[a], rows[b] = rows[b], rows[a]
        desc = f"rows {a + 2} and {b + 2} swapped (non-monotonic time)"
    elif op == "reverse_time":
        rows = rows[::-1]
    elif op == "dup_time" and len(rows) > 2:
        i = g.integer(1, len(rows) - 1)
        rows[i][0] = rows[i - 1][0]
        desc = f"row {i + 2} repeats the time of the row before"
    elif op == "const_time":
        col_values(0, lambda _x, _i: "0")
    elif op == "jitter_time":
        scale = g.pick([1e-9, 1e-6, 1e-4, 1e-3])
        jit = g.rng.normal(0.0, scale, len(rows))
        col_values(0, lambda x, i: repr(x + float(jit[i])))
        desc = f"time jittered by {scale:g} s"
    elif op == "gap_time" and len(rows) > 10:
        i = g.integer(1, len(rows) - 2)
        rows = rows[:i] + rows[i + g.integer(1, max(1, len(rows) // 4)) :]
        desc = f"rows removed after row {i + 1} (a gap)"
    elif op == "scale_time":
        f = g.pick([1e-300, 1e300, 1e-9, 1e6, -1.0])
        col_values(0, lambda x, _i: repr(x * f))
        desc = f"time scaled by {f:g}"
    elif op == "negative_time":
        col_values(0, lambda x, _i: repr(x - 1e9))
        desc = "time shifted by -1e9 s"
    elif op == "semicolon":
        return _write_csv(header, rows, sep=";"), "';' separated"
    elif op == "quoted":
        return _write_csv([f'"{h}"' for h in header], [[f'"{c}"' for c in r] for r in rows]), "quoted cells"
    elif op == "blank_lines":
        rows = [r if i % 97 else [] for i, r in enumerate(rows)]
        desc = "blank lines between rows"
    elif op == "comment":
        return b"# a comment\n" + _write_csv(header, rows), "a comment line first"
    elif op == "coarse":
        step = g.pick([5, 20, 50, 200])
        rows = rows[::step]
        desc = f"every {step}th row only (coarse sampling)"
    elif op == "zero_all":
        for c in data_cols:
            col_values(c, lambda _x, _i: "0")
        desc = "every data column zero"
    elif op == "bytes":
        return mutate_bytes(g, _write_csv(header, rows))
    elif op == "huge_rows":
        rows = [[*r, *(["0"] * 2000)] for r in rows[:50]]
        header = header + [f"extra_{i}" for i in range(2000)]
        desc = "2000 extra columns"
    elif op == "spaces":
        header = [f" {h} " for h in header]
        rows = [[f" {c} " for c in r] for r in rows]
        desc = "spaces around cells"
    elif op == "no_header":
        return _write_csv(rows[0] if rows else [], rows[1:]), "no header row"
    return _write_csv(header, rows), desc


# ---------------------------------------------------------------- URDF mutations
URDF_VALUES = ("nan", "abc", "", "0", "-1", "1e308", "1e-300", "inf", "-inf", "1 2", "0 0 0", "1e400", "1,0,0", "NaN")


def mutate_urdf(g: Gen, data: bytes) -> tuple[bytes, str]:
    """An XML-level mutation of a URDF: attributes, elements, joint types, names, broken XML."""
    if g.chance(0.12):
        out, desc = mutate_bytes(g, data)
        return out, f"URDF bytes: {desc}"
    root = ET.fromstring(data)
    masses = root.findall(".//inertial/mass")
    inertias = root.findall(".//inertial/inertia")
    joints = root.findall("joint")
    op = g.pick(["mass", "all_masses", "inertia", "all_inertia", "axis", "origin", "limit", "remove", "type",
                 "rename_joint", "parent", "dup_link", "loop", "huge_mass", "not_robot"],
                [3, 2, 2, 1.5, 2, 1, 2, 2, 1.5, 1.5, 1, 1, 0.5, 1, 0.3])  # fmt: skip
    desc = op
    if op == "mass":
        e = g.pick(masses)
        v = g.pick(URDF_VALUES)
        e.set("value", v)
        desc = f"one mass value={v!r}"
    elif op == "all_masses":
        v = g.pick(["0", "-1", "nan", "1e-300", "1e308"])
        for e in masses:
            e.set("value", v)
        desc = f"all masses {v}"
    elif op == "huge_mass":
        for e in masses:
            e.set("value", repr(float(e.get("value", "1")) * g.pick([1e6, 1e12, 1e-12])))
    elif op == "inertia":
        e = g.pick(inertias)
        a = g.pick(["ixx", "iyy", "izz", "ixy", "ixz", "iyz"])
        v = g.pick([*URDF_VALUES, "-0.01", "10"])
        e.set(a, v)
        desc = f"one inertia {a}={v!r}"
    elif op == "all_inertia":
        v = g.pick(["0", "-1", "nan", "1e-300"])
        for e in inertias:
            for a in ("ixx", "iyy", "izz"):
                e.set(a, v)
        desc = f"all inertia diagonals {v}"
    elif op == "axis":
        j = g.pick(joints)
        ax = j.find("axis")
        v = g.pick(["0 0 0", "nan 0 1", "1 1", "1 0 0 0", "abc", "", "1e308 0 0", "0 0 1e-300"])
        if ax is not None:
            ax.set("xyz", v)
        desc = f"joint {j.get('name')} axis xyz={v!r}"
    elif op == "origin":
        o = g.pick(root.findall(".//origin"))
        a = g.pick(["xyz", "rpy"])
        v = g.pick(["nan 0 0", "1e308 0 0", "0 0", "abc", "", "inf inf inf"])
        o.set(a, v)
        desc = f"an origin {a}={v!r}"
    elif op == "limit":
        j = g.pick(joints)
        lim = j.find("limit")
        a = g.pick(["lower", "upper", "effort", "velocity"])
        v = g.pick([*URDF_VALUES, "5", "-5"])
        if lim is not None:
            lim.set(a, v)
        desc = f"joint {j.get('name')} limit {a}={v!r}"
    elif op == "remove":
        tag = g.pick(["inertial", "axis", "limit", "mass", "inertia", "origin", "joint", "link"])
        cands = [(p, c) for p in root.iter() for c in list(p) if c.tag == tag]
        if cands:
            p, c = cands[g.integer(0, len(cands) - 1)]
            p.remove(c)
        desc = f"a <{tag}> removed"
    elif op == "type":
        j = g.pick(joints)
        v = g.pick(["fixed", "continuous", "prismatic", "floating", "planar", "abc", ""])
        j.set("type", v)
        desc = f"joint {j.get('name')} type={v!r}"
    elif op == "rename_joint":
        j = g.pick(joints)
        v = g.pick(["j44", "J4", "", "j1", "j 4"])
        desc = f"joint {j.get('name')} renamed {v!r}"
        j.set("name", v)
    elif op == "parent":
        j = g.pick(joints)
        par = j.find("parent")
        if par is not None:
            par.set("link", g.pick(["nowhere", "", "link7"]))
        desc = f"joint {j.get('name')} parent changed"
    elif op == "dup_link":
        links = root.findall("link")
        links[g.integer(1, len(links) - 1)].set("name", "link1")
    elif op == "loop":
        j = g.pick(joints)
        ch, par = j.find("child"), j.find("parent")
        if ch is not None and par is not None:
            ch.set("link", par.get("link", ""))
        desc = f"joint {j.get('name')} child = parent"
    elif op == "not_robot":
        root.tag = "model"
    return ET.tostring(root), desc


# ============================================================================ argument generators
F, I, L, P, W, B = "float", "int", "list", "poles", "word", "flag"
#: Options per command: kind and plausible values (float/int: range; list: (len_lo, len_hi, lo, hi) or
#: "joints"; word: the valid choices).
OPTION_SPECS: dict[str, dict[str, tuple[str, Any]]] = {
    "models": {"--json": (B, None)},
    "show": {"--json": (B, None)},
    "design": {
        "--method": (W, ("mimo", "siso")), "--poles": (P, None), "--bandwidth-hz": (L, (1, 2, 1.0, 200.0)),
        "--damping": (L, (1, 2, 0.3, 2.0)), "--lqr-q": (L, (4, 4, 1e-3, 1e3)), "--lqr-r": (F, (1e-6, 1.0)),
        "--lambda-j": (F, (1e-6, 1e-3)), "--certified": (B, None), "--margin": (F, (0.0, 0.5)),
        "--command-budget": (F, (0.0, 0.5)), "--scenario": (W, (*SCENARIOS, "none")), "--coupled": (B, None),
        "--amplitude": (L, (1, 2, -0.2, 0.2)), "--move-time": (F, (0.05, 2.0)), "--json": (B, None),
    },
    "certify": {
        "--alpha": (F, (0.0, 100.0)), "--scenario": (W, (*SCENARIOS, "none")), "--q-d": (L, "joints"),
        "--amplitude": (L, (1, 2, -0.2, 0.2)), "--move-time": (F, (0.05, 2.0)), "--strict": (B, None),
        "--json": (B, None),
    },
    "simulate": {
        "--scenario": (W, SCENARIOS), "--duration": (F, (0.01, 0.2)),
        "--compensation": (W, ("none", "exact", "observer")), "--no-friction": (B, None),
        "--ideal-sensors": (B, None), "--rate-hz": (F, (500.0, 10000.0)), "--seed": (I, (0, 100)),
        "--q-start": (L, "joints"), "--strict": (B, None), "--feedforward": (B, None),
        "--integration": (W, ("fast", "exact", "per-period")), "--amplitude": (L, (1, 2, -0.2, 0.2)),
        "--move-time": (F, (0.05, 2.0)), "--json": (B, None),
    },
    "compare": {
        "--scenario": (W, SCENARIOS), "--spec": (W, ("group", "natural")), "--factor": (F, (0.5, 3.0)),
        "--bandwidth-hz": (F, (1.0, 50.0)), "--damping": (F, (0.3, 2.0)), "--duration": (F, (0.05, 0.2)),
        "--compensation": (W, ("none", "exact", "observer")), "--seed": (I, (0, 100)),
        "--command-budget": (F, (0.0, 0.5)), "--q-start": (L, "joints"), "--feedforward": (B, None),
        "--amplitude": (L, (1, 2, -0.2, 0.2)), "--move-time": (F, (0.05, 2.0)), "--json": (B, None),
    },
    "export-mjcf": {
        "--rate-hz": (F, (100.0, 10000.0)), "--integrator": (W, ("RK4", "implicitfast", "implicit", "Euler")),
        "--no-friction": (B, None),
    },
    "export-c": {
        "--rate-hz": (F, (100.0, 10000.0)), "--observer-bandwidth-hz": (F, (1.0, 100.0)),
        "--samples": (I, (0, 50)), "--strict": (B, None), "--json": (B, None),
        "--collision-threshold": (W, ("2", "1,2", "1,2,3", "-1", "0", "x", "", "nan", "1e308")),
        "--collision-gain": (F, (1.0, 500.0)), "--collision-cutoff-hz": (F, (1.0, 1000.0)),
    },
    "excite": {
        "--band-hz": (L, (2, 2, 0.5, 100.0)), "--peak-current": (F, (0.1, 10.0)), "--duration": (F, (2.0, 4.0)),
        "--rate-hz": (F, (200.0, 5000.0)), "--seed": (I, (0, 100)),
        "--advice": (W, ("idn/identification.json", "x.csv", "nope.json", "g.json", "")),
    },
    "simulate-experiment": {
        "--seed": (I, (0, 100)),
        "--offset": (W, ("tau_1=0.3", "tau_2=-1e3", "tau_9=1", "q_1=0.1", "tau_1=nan", "tau_1", "=1", "tau_1=1e8")),
        "--delay": (W, ("tau_1=0.001", "q_2=0.0005", "theta_m_1=-0.002", "tau_1=inf", "tau_3=0.1", "tau_1=2",
                        "theta_m_1=x")),
    },
    "identify": {
        "--irregular": (B, None), "--json": (B, None), "--max-delay-samples": (F, (-1.0, 30.0)),
        "--no-delays": (B, None), "--no-offsets": (B, None), "--strict": (B, None),
    },
    "robustness": {
        "--samples": (I, (1, 20)), "--seed": (I, (0, 100)), "--workers": (I, (1, 2)), "--batch-size": (I, (1, 10)),
        "--threads": (I, (1, 2)), "--scenario": (W, SCENARIOS), "--duration": (F, (0.02, 0.1)),
        "--scheduler": (W, ("tcp://127.0.0.1:1", "abc", "", "tcp://[::1", "inproc://nowhere")),
        "--strict": (B, None), "--json": (B, None),
    },
}
MODEL_ARGS = (
    "", "nope", "testbed-45.yaml", ".", "g.json", "x.csv", "/dev/null", "adir", "TESTBED-45", " testbed-45",
    "a" * 300, "testbed-45/", "/proc/self/status", "plan.csv", "medical-7dof", "testbed-45", "u.yaml",
)  # fmt: skip


def float_text(g: Gen, lo: float, hi: float) -> str:
    if g.chance(0.35):
        return f"{g.plausible(lo, hi):.4g}"
    return str(g.pick(SPECIAL_FLOAT_TEXT))


def int_text(g: Gen, lo: int, hi: int) -> str:
    if g.chance(0.35):
        return str(g.integer(lo, hi))
    return str(g.pick(SPECIAL_INT_TEXT))


def list_text(g: Gen, spec: Any, n_joints: int) -> str:
    if spec == "joints":
        lo_n = hi_n = n_joints
        lo, hi = -0.3, 0.3
    else:
        lo_n, hi_n, lo, hi = spec
    n = g.integer(lo_n, hi_n)
    values = [f"{g.plausible(lo, hi):.4g}" for _ in range(n)]
    op = g.pick(["plain", "short", "long", "special", "seps", "raw"], [3, 1.5, 1.5, 3, 1.5, 1.5])
    if op == "short":
        values = values[: g.integer(0, max(0, n - 1))]
    elif op == "long":
        values += [values[0] if values else "1"] * g.pick([1, 2, 20])
    elif op == "special" and values:
        values[g.integer(0, len(values) - 1)] = g.pick(SPECIAL_FLOAT_TEXT)
    elif op == "seps":
        sep = g.pick([";", ",,", ", ", " ", ",;", "\t"])
        return sep.join(values) + g.pick(["", ",", ";"])
    elif op == "raw":
        return str(g.pick(SPECIAL_FLOAT_TEXT))
    return ",".join(values)


def poles_text(g: Gen, n_modes: int) -> str:
    if g.chance(0.3):
        return g.pick(["", ";", ",", "j", "nan", "-700", "-700,-700,-720,-720", "abc; def", ";;;;",
                       "-1e308,-1e308,-1e308,-1e308; -1e308,-1e308,-1e308,-1e308",
                       "-20+5j,-20-5j,-30,-40"])  # fmt: skip
    modes = []
    for _ in range(n_modes if g.chance(0.7) else g.pick([1, n_modes + 1, 3, 0])):
        poles = [f"{-g.log_uniform(5.0, 3000.0):.4g}" for _ in range(4)]
        r = g.rng.random()
        if r < 0.15:
            re_, im = -g.log_uniform(5, 500), g.log_uniform(1, 500)
            poles[0], poles[1] = f"{re_:.4g}+{im:.4g}j", f"{re_:.4g}-{im:.4g}j"
        elif r < 0.25:
            poles[g.integer(0, 3)] = f"{-g.log_uniform(5, 500):.4g}+{g.log_uniform(1, 500):.4g}j"  # unpaired
        elif r < 0.5:
            poles[g.integer(0, 3)] = g.pick(["0", "10", "nan", "inf", "-inf", "1e-300", "-1e308", "-nanj", "1e400",
                                             "-0", "-1e-300", "abc", "-inf+0j", "0j"])  # fmt: skip
        elif r < 0.6:
            poles = poles[: g.integer(0, 3)] if g.chance(0.5) else [*poles, "-100"]
        elif r < 0.7:
            poles = [poles[0]] * 4  # a quadruple pole
        modes.append(",".join(poles))
    return "; ".join(modes)


def _set_option(argv: list[str], name: str, value: str | None) -> None:
    """Set ``name`` to ``value`` in ``argv`` (replacing an earlier value); ``value`` None: a flag."""
    if value is None:
        if name not in argv:
            argv.append(name)
        return
    if name in argv:
        k = argv.index(name)
        if k + 1 < len(argv):
            argv[k + 1] = value
            return
    argv.extend([name, value])


def _drop_option(argv: list[str], name: str) -> None:
    if name in argv:
        k = argv.index(name)
        del argv[k : k + 2]


def output_path(argv: Sequence[str], command: str) -> str | None:
    """The ``-o`` path the argv names (the last one), else the command's default."""
    out = DEFAULT_OUTPUTS.get(command)
    k = 0
    while k < len(argv):
        a = argv[k]
        if a in ("-o", "--output") and k + 1 < len(argv):
            out = argv[k + 1]
            k += 2
            continue
        if a.startswith("--output="):
            out = a[len("--output=") :]
        elif a.startswith("-o") and len(a) > 2 and not a.startswith("--"):
            out = a[2:]
        k += 1
    return out


# ============================================================================ case generation per kind
@dataclass
class _Draft:
    command: str
    argv: list[str]
    files: dict[str, bytes] = field(default_factory=dict)
    dirs: list[str] = field(default_factory=list)
    symlinks: list[tuple[str, str]] = field(default_factory=list)
    mutation: list[str] = field(default_factory=list)

    def need(self, bases: Bases, *names: str) -> None:
        for n in names:
            self.files.setdefault(n, bases.get(n))

    def need_controller(self, bases: Bases) -> None:
        self.need(bases, "rt/fj_controller.json", "rt/fj_controller.c", "rt/fj_controller.h")


def template(g: Gen, bases: Bases, command: str, model: str | None = None) -> _Draft:
    """The known-good, cheap invocation of ``command`` (random among a few variants)."""
    model = model or (g.pick([TB, TB, TB, MED]) if command in ("show", "design", "certify", "simulate") else TB)
    if command == "export-mjcf":
        model = MED
    d = _Draft(command, [command])
    if command == "models":
        pass
    elif command == "show":
        d.argv.append(model)
    elif command == "design":
        d.argv.append(model)
        if model == MED:
            d.argv += ["--scenario", "none"]
        if g.chance(0.5):
            d.argv += ["-o", "out.json"]
    elif command == "certify":
        gains = "g.json" if model == TB else "arm.json"
        d.need(bases, gains)
        d.argv += [model, "--gains", gains]
        if model == MED:
            d.argv += ["--scenario", "none"]
    elif command == "simulate":
        gains = ("g.json" if g.chance(0.8) else "siso.json") if model == TB else "arm.json"
        d.need(bases, gains)
        d.argv += [model, "--gains", gains, "--duration", "0.05" if model == TB else "0.02"]
        if g.chance(0.25):
            d.argv += ["-o", "run"]
    elif command == "compare":
        d.argv += [TB, "--duration", "0.1", "--no-certified", "-o", "cmp"]
    elif command == "export-mjcf":
        d.argv += [MED, "-o", "arm.xml"]
    elif command == "export-c":
        d.need(bases, "g.json")
        d.argv += [TB, "--gains", "g.json", "-o", "rt_out", "--samples", "20"]
    elif command == "excite":
        d.argv += [TB, "-o", "exc.csv", "--duration", "2"]
    elif command == "simulate-experiment":
        d.need(bases, "x.csv")
        d.argv += [TB, "--excitation", "x.csv", "-o", "meas.csv"]
    elif command == "identify":
        d.need(bases, "m.csv")
        d.argv += ["m.csv", "--model", TB, "-o", "idn"]
    elif command == "robustness":
        d.need(bases, "g.json", "u.yaml")
        d.argv += [TB, "--gains", "g.json", "--uncertainty", "u.yaml", "--samples", "8", "--workers", "1"]
        if g.chance(0.3):
            d.argv += ["-o", "rob"]
        if g.chance(0.25):
            d.argv += ["--scenario", "step", "--duration", "0.05"]
    else:  # pragma: no cover - a command the harness does not know
        raise ValueError(command)
    return d


def _model_of(d: _Draft) -> str:
    if d.command == "identify":
        return d.argv[d.argv.index("--model") + 1] if "--model" in d.argv else TB
    return d.argv[1] if len(d.argv) > 1 else TB


def _gen_baseline(g: Gen, bases: Bases) -> _Draft:
    d = template(g, bases, g.pick(COMMANDS, [0.5, 1, 1, 1, 1, 0.3, 1, 1, 1, 1, 0.5, 1]))
    d.mutation.append("none (known-good)")
    return d


def _gen_args(g: Gen, bases: Bases) -> _Draft:
    cmd = g.pick(COMMANDS, [0.3, 0.7, 2, 1.5, 2, 0.3, 0.7, 1, 1, 0.5, 0.3, 1])
    d = template(g, bases, cmd)
    model = _model_of(d)
    n = len(MED_JOINTS) if model == MED else len(TB_JOINTS)
    specs = OPTION_SPECS[cmd]
    r = g.rng.random()
    if r < 0.1 and cmd != "models":  # the model argument
        v = g.pick(MODEL_ARGS)
        pos = 1 if cmd != "identify" else d.argv.index("--model") + 1
        d.argv[pos] = v
        if v == "adir":
            d.dirs.append("adir")
        if v in ("g.json", "x.csv", "plan.csv", "u.yaml"):
            d.need(bases, v)
        d.mutation.append(f"model {v[:40]!r}")
        return d
    if r < 0.16:  # the command line's shape
        op = g.pick(["unknown", "repeat", "drop_required", "extra_positional", "equals", "debug_like"])
        if op == "unknown":
            d.argv.append(g.pick(["--unknown", "-x", "--gain", "--duration-hz", "--", "---"]))
        elif op == "repeat":
            d.argv += d.argv[-2:]
        elif op == "drop_required":
            for name in ("--gains", "--uncertainty", "--excitation", "--model"):
                _drop_option(d.argv, name)
        elif op == "extra_positional":
            d.argv.append(g.pick(["extra", "testbed-45", "1"]))
        elif op == "equals":
            d.argv.append(g.pick(["--seed=", "--duration=", "--json=1", "-o="]))
        else:
            d.argv.insert(0, g.pick(["--version", "--help-me", "-h"]))
        d.mutation.append(f"argv shape: {op}")
        return d
    k = g.pick([1, 1, 1, 2, 3])
    for name in [g.pick(list(specs)) for _ in range(k)]:
        kind, spec = specs[name]
        if kind == B:
            _set_option(d.argv, name, None)
            d.mutation.append(name)
            continue
        if kind == F:
            v = float_text(g, *spec)
        elif kind == I:
            v = int_text(g, *spec)
        elif kind == L:
            v = list_text(g, spec, n)
        elif kind == P:
            v = poles_text(g, n)
        else:
            v = g.pick(spec) if g.chance(0.5) else g.pick(SPECIAL_WORDS)
        if g.chance(0.3):
            _drop_option(d.argv, name)
            d.argv.append(f"{name}={v}")
        else:
            _set_option(d.argv, name, v)
        d.mutation.append(f"{name} {v[:40]!r}")
    if cmd == "design" and "--poles" in d.argv and model == MED and g.chance(0.5):
        d.argv[d.argv.index("--poles") + 1] = poles_text(g, 4)
    return d


OUTPUT_VARIANTS = (
    "", ".", "existing_file", "existing_dir", "nonempty_dir", "under_file", "/proc/x", "/proc/x/y/z", "/dev/full",
    "/dev/null", "new/sub/out", "long", "newline", "-", "trailing_slash", "dangling", "overwrite", "self_input",
)  # fmt: skip


def _gen_output(g: Gen, bases: Bases) -> _Draft:
    cmd = g.pick(["design", "simulate", "export-c", "export-mjcf", "excite", "simulate-experiment", "identify",
                  "robustness", "compare"], [2, 2, 1.5, 1, 1.5, 1.5, 1, 1, 0.3])  # fmt: skip
    d = template(g, bases, cmd)
    folder = cmd in FOLDER_OUTPUTS
    v = g.pick(OUTPUT_VARIANTS)
    ext = {"design": ".json", "excite": ".csv", "simulate-experiment": ".csv", "export-mjcf": ".xml"}.get(cmd, "")
    if v == "existing_file":
        d.files["existing.txt"] = b"keep me\n"
        path = "existing.txt"
    elif v == "existing_dir":
        d.dirs.append("adir")
        path = "adir"
    elif v == "nonempty_dir":
        d.files["full/keep.txt"] = b"keep me\n"
        path = "full"
    elif v == "under_file":
        d.files["existing.txt"] = b"keep me\n"
        path = "existing.txt/out" + ext
    elif v == "new/sub/out":
        path = "new/sub/out" + ext
    elif v == "long":
        path = "a" * 300 + ext
    elif v == "newline":
        path = "a\nb" + ext
    elif v == "trailing_slash":
        path = "out" + ext + "/"
    elif v == "dangling":
        d.symlinks.append(("dangle", "/nonexistent/flexjoint-fuzz/x"))
        path = "dangle"
    elif v == "overwrite":
        d.files["prev" + ext] = b"previous content\n" if not folder else b""
        if folder:
            d.files.pop("prev", None)
            d.files["prev/old.txt"] = b"previous content\n"
        path = "prev" + ext
    elif v == "self_input":
        inputs = [n for n in d.files if "/" not in n]
        path = g.pick(inputs) if inputs else "."
    else:
        path = v
    _drop_option(d.argv, "-o")
    d.argv += ["-o", path]
    d.mutation.append(f"-o {v}: {path[:40]!r}")
    if g.chance(0.3):  # and a numeric option that may make it fail after the output is named
        spec = OPTION_SPECS[cmd]
        numeric = [k for k, (kind, _) in spec.items() if kind in (F, I)]
        if numeric:
            name = g.pick(numeric)
            kind, rng_ = spec[name]
            val = float_text(g, *rng_) if kind == F else int_text(g, *rng_)
            _set_option(d.argv, name, val)
            d.mutation.append(f"{name} {val!r}")
    return d


def _gen_gains(g: Gen, bases: Bases) -> _Draft:
    cmd = g.pick(["certify", "simulate", "export-c", "robustness"], [3, 3, 2, 1.5])
    base = g.pick(["g.json", "g.json", "siso.json", "arm.json"]) if cmd in ("certify", "simulate") else "g.json"
    d = template(g, bases, cmd, model=MED if base == "arm.json" else TB)
    if "--gains" in d.argv:
        d.argv[d.argv.index("--gains") + 1] = "gains.json"
    d.files.pop("g.json", None)
    d.files.pop("arm.json", None)
    if g.chance(0.15):
        data, desc = mutate_bytes(g, bases.get(base))
        d.mutation.append(f"{base} bytes: {desc}")
    else:
        tree = json.loads(bases.get(base))
        descs = []
        for _ in range(g.pick([1, 1, 1, 2, 3])):
            tree, desc = mutate_tree(g, tree, RAW_JSON, MED_JOINTS if base == "arm.json" else TB_JOINTS)
            descs.append(desc)
        data = dump_json(tree)
        d.mutation.append(f"{base}: " + "; ".join(descs))
    d.files["gains.json"] = data
    if g.chance(0.1):
        _set_option(d.argv, "--strict", None)
        d.mutation.append("--strict")
    return d


def _gen_measurements(g: Gen, bases: Bases) -> _Draft:
    d = template(g, bases, "identify")
    d.files.pop("m.csv")
    data, desc = mutate_csv(g, bases.get("m.csv"))
    if g.chance(0.25):
        data, desc2 = mutate_csv(g, data)
        desc += "; " + desc2
    d.files["meas.csv"] = data
    d.argv[1] = "meas.csv"
    if g.chance(0.2):
        _set_option(d.argv, "--irregular", None)
        desc += "; --irregular"
    d.mutation.append(f"m.csv: {desc}")
    return d


def _gen_excitation(g: Gen, bases: Bases) -> _Draft:
    d = template(g, bases, "simulate-experiment")
    d.files.pop("x.csv")
    data, desc = mutate_csv(g, bases.get("x.csv"))
    d.files["exc.csv"] = data
    d.argv[d.argv.index("--excitation") + 1] = "exc.csv"
    d.mutation.append(f"x.csv: {desc}")
    return d


def _gen_model_yaml(g: Gen, bases: Bases) -> _Draft:
    cmd = g.pick(["show", "design", "certify", "simulate", "excite", "identify", "export-c", "robustness",
                  "simulate-experiment", "export-mjcf", "compare"],
                 [2, 2, 2, 2, 1, 0.5, 1, 1, 1, 0.2, 0.2])  # fmt: skip
    d = template(g, bases, cmd, model=TB)
    if cmd == "identify":
        d.argv[d.argv.index("--model") + 1] = "tb.yaml"
    elif cmd != "models":
        d.argv[1] = "tb.yaml"
    if cmd == "design" and g.chance(0.5):
        _set_option(d.argv, "--scenario", "none")
    r = g.rng.random()
    text = bases.text("tb.yaml")
    if r < 0.12:
        data, desc = mutate_bytes(g, bases.get("tb.yaml"))
    elif r < 0.3:  # a number token in the text: the YAML 1.1 traps
        body = text.index("\nname:")  # after the comments
        nums = list(re.finditer(r"(?<![\w.-])-?\d+\.?\d*(e[-+]?\d+)?(?![\w.])", text[body:]))
        m = g.pick(nums)
        v = g.pick((*RAW_YAML[:12], "-1", "0", "1e-300", "-2976.0", "1.0e-300"))
        data = (text[: body + m.start()] + v + text[body + m.end() :]).encode()
        desc = f"number {m.group()} -> {v}"
    elif r < 0.5:
        tree = yaml.safe_load(text)
        target = g.pick(["stick_velocity", "stiffness", "damping", "inertia", "torque_limit", "torque_constant",
                         "mass_matrix", "gravity_amplitude", "coulomb", "joints", "coupling", "kind"])  # fmt: skip
        v = g.pick([1e-300, -1.0, 0.0, math.nan, math.inf, 1e308, -2976.0, "abc", [], None, 10**400])
        desc = _set_key(tree, target, v)
        data = dump_yaml(tree)
    else:
        tree = yaml.safe_load(text)
        descs = []
        for _ in range(g.pick([1, 1, 2])):
            tree, dd = mutate_tree(g, tree, RAW_YAML, TB_JOINTS)
            descs.append(dd)
        data, desc = dump_yaml(tree), "; ".join(descs)
    d.files["tb.yaml"] = data
    d.mutation.append(f"tb.yaml: {desc}")
    return d


def _set_key(tree: Any, key: str, value: Any) -> str:
    """Set every ``key`` in the tree (any depth) to ``value``."""
    hits: list[str] = []
    for path in list(_paths(tree)):
        if path and path[-1] == key:
            _set(tree, path, copy.deepcopy(value))
            hits.append(fmt_path(path))
    return f"{', '.join(hits) or key + ' (absent)'} = {value!r:.30}"


def _gen_urdf(g: Gen, bases: Bases) -> _Draft:
    cmd = g.pick(["show", "design", "certify", "simulate", "export-mjcf", "export-c"], [2, 1.5, 1.5, 1.5, 2, 0.3])
    d = template(g, bases, cmd, model=MED)
    d.argv[1] = "arm.yaml"
    if cmd == "export-c":
        d.need(bases, "arm.json")
        d.argv[d.argv.index("--gains") + 1] = "arm.json"
        d.files.pop("g.json", None)
    if cmd == "design":
        _set_option(d.argv, "--scenario", "none")
    if cmd == "simulate" and g.chance(0.5):
        _set_option(d.argv, "--integration", g.pick(["per-period", "exact", "fast"]))
    d.need(bases, "arm.yaml")
    if g.chance(0.12):  # the model file's side of the pair
        yml = bases.text("arm.yaml")
        v = g.pick(["missing.urdf", "arm.yaml", "/dev/null", "", "medical-7dof.urdf/", "../medical-7dof.urdf"])
        d.files["arm.yaml"] = yml.replace("path: medical-7dof.urdf", f"path: '{v}'").encode()
        d.need(bases, "medical-7dof.urdf")
        d.mutation.append(f"arm.yaml: rigid_body.path {v!r}")
        return d
    data, desc = mutate_urdf(g, bases.get("medical-7dof.urdf"))
    d.files["medical-7dof.urdf"] = data
    d.mutation.append(f"URDF: {desc}")
    return d


def _gen_uncertainty(g: Gen, bases: Bases) -> _Draft:
    d = template(g, bases, "robustness")
    base = g.pick(["u.yaml", "u_id.yaml"])
    d.files.pop("u.yaml")
    r = g.rng.random()
    if r < 0.12:
        data, desc = mutate_bytes(g, bases.get(base))
    elif r < 0.45:
        tree = yaml.safe_load(bases.text(base)) or {}
        key = g.pick(list(tree)) if tree else "stiffness"
        entry = g.pick([
            {"distribution": "uniform", "low": 1.3, "high": 0.7}, {"distribution": "uniform", "low": 0, "high": 1},
            {"distribution": "uniform", "low": 1e-300, "high": 1e300}, {"distribution": "lognormal", "sigma": 1e308},
            {"distribution": "lognormal", "sigma": 50.0}, {"distribution": "normal", "sigma": 1e6},
            {"distribution": "normal", "sigma": 0.0}, {"distribution": "normal", "sigma": -1},
            {"distribution": "normal", "sigma": math.nan}, {"distribution": "gamma", "k": 1},
            {"distribution": "uniform", "low": math.inf, "high": math.inf}, {"distribution": "normal"},
            {"distribution": "normal", "sigma": 0.1, "low": 1}, {"distribution": None}, {"sigma": 0.1},
            {"distribution": "lognormal", "sigma": 10**400}, "uniform", [0.7, 1.3], None,
            {"distribution": "uniform", "low": "0.7", "high": "1.3"}, {"distribution": "UNIFORM", "low": 1, "high": 2},
            {"distribution": "normal", "sigma": 5.0}, {"distribution": "uniform", "low": 1e-12, "high": 1e-12},
        ])  # fmt: skip
        if g.chance(0.15):
            key = g.pick(["payload", "Stiffness", "", "stiffness ", "K"])
        tree[key] = entry
        data, desc = dump_yaml(tree), f"{key}: {entry!r:.60}"
    else:
        tree = yaml.safe_load(bases.text(base)) or {}
        tree, desc = mutate_tree(g, tree, RAW_YAML)
        data = dump_yaml(tree)
    d.files["unc.yaml"] = data
    d.argv[d.argv.index("--uncertainty") + 1] = "unc.yaml"
    d.mutation.append(f"{base}: {desc}")
    if g.chance(0.3):
        _set_option(d.argv, "--scenario", g.pick(SCENARIOS))
        _set_option(d.argv, "--duration", "0.05")
        d.mutation.append("with a scenario")
    return d


def _gen_reference(g: Gen, bases: Bases) -> _Draft:
    cmd = g.pick(["simulate", "certify", "compare"], [4, 2, 0.3])
    d = template(g, bases, cmd, model=TB)
    if cmd == "simulate":
        _drop_option(d.argv, "--duration")
        if g.chance(0.5):
            _set_option(d.argv, "--duration", g.pick(["0.1", "0.2", "0.05"]))
        if g.chance(0.5):
            _set_option(d.argv, "--feedforward", None)
    if cmd == "compare":
        _drop_option(d.argv, "--duration")
    r = g.rng.random()
    if r < 0.2:
        header, rows = _parse_csv(bases.get("plan.csv"))
        op = g.pick(["outside_limits", "huge", "step", "sparse", "one_joint", "wrong_joint", "extra_joint", "late",
                     "long"])  # fmt: skip
        if op == "outside_limits":
            rows = [[r_[0], *(repr(float(c) * 100.0) for c in r_[1:])] for r_ in rows]
        elif op == "huge":
            rows = [[r_[0], *(repr(float(c) * 1e300) for c in r_[1:])] for r_ in rows]
        elif op == "step":
            rows = [[r_[0], *("0.2" if float(r_[0]) > 0.5 else "0" for _ in r_[1:])] for r_ in rows]
        elif op == "sparse":
            rows = rows[:: g.pick([10, 50, 300])]
        elif op == "one_joint":
            header, rows = header[:2], [r_[:2] for r_ in rows]
        elif op == "wrong_joint":
            header = ["t", "q_d_j4", "q_d_j6"]
        elif op == "extra_joint":
            header, rows = [*header, "q_d_j6"], [[*r_, "0"] for r_ in rows]
        elif op == "late":
            rows = [[repr(float(r_[0]) + 1e6), *r_[1:]] for r_ in rows]
        else:
            rows = [[repr(float(r_[0]) * 1000.0), *r_[1:]] for r_ in rows]
        data, desc = _write_csv(header, rows), op
    else:
        data, desc = mutate_csv(g, bases.get("plan.csv"))
    d.files["plan.csv"] = data
    _set_option(d.argv, "--reference", "plan.csv")
    d.mutation.append(f"plan.csv: {desc}")
    return d


def _gen_controller(g: Gen, bases: Bases) -> _Draft:
    d = template(g, bases, "simulate", model=TB)
    _drop_option(d.argv, "--gains")
    d.files.pop("g.json", None)
    d.files.pop("siso.json", None)
    d.argv += ["--controller", "rt"]
    d.need_controller(bases)
    op = g.pick(["manifest", "manifest", "manifest", "manifest_bytes", "delete", "c_source", "header", "gains_too",
                 "rate", "not_dir"])  # fmt: skip
    if op == "manifest":
        tree = json.loads(bases.get("rt/fj_controller.json"))
        descs = []
        for _ in range(g.pick([1, 1, 2])):
            tree, desc = mutate_tree(g, tree, RAW_JSON, TB_JOINTS)
            descs.append(desc)
        d.files["rt/fj_controller.json"] = dump_json(tree)
        d.mutation.append("fj_controller.json: " + "; ".join(descs))
    elif op == "manifest_bytes":
        data, desc = mutate_bytes(g, bases.get("rt/fj_controller.json"))
        d.files["rt/fj_controller.json"] = data
        d.mutation.append(f"fj_controller.json bytes: {desc}")
    elif op == "delete":
        name = g.pick(["rt/fj_controller.json", "rt/fj_controller.c", "rt/fj_controller.h"])
        del d.files[name]
        d.mutation.append(f"{name} deleted")
    elif op in ("c_source", "header"):
        name = "rt/fj_controller.c" if op == "c_source" else "rt/fj_controller.h"
        text = bases.text(name)
        v = g.pick(["#error fuzz\n", "int x = ;\n", "\n#define FJ_N 3\n", "}", "\x00", ""])
        if g.chance(0.4):
            data, desc = mutate_bytes(g, text.encode())
        else:
            at = g.integer(0, len(text))
            data, desc = (text[:at] + v + text[at:]).encode(), f"{v!r} inserted at {at}"
        d.files[name] = data
        d.mutation.append(f"{name}: {desc}")
    elif op == "gains_too":
        tree = json.loads(bases.get("g.json"))
        tree, desc = mutate_tree(g, tree, RAW_JSON, TB_JOINTS)
        d.files["gains.json"] = dump_json(tree)
        d.argv += ["--gains", "gains.json"]
        d.mutation.append(f"--gains too, g.json: {desc}")
    elif op == "rate":
        v = float_text(g, 500.0, 10000.0)
        d.argv += ["--rate-hz", v]
        d.mutation.append(f"--rate-hz {v!r}")
    else:
        for n in [n for n in d.files if n.startswith("rt/")]:
            del d.files[n]
        d.files["rt"] = b"not a folder\n"
        d.mutation.append("rt is a file")
    return d


_GENERATORS: dict[str, Callable[[Gen, Bases], _Draft]] = {
    "baseline": _gen_baseline, "args": _gen_args, "output": _gen_output, "gains": _gen_gains,
    "measurements": _gen_measurements, "excitation": _gen_excitation, "model_yaml": _gen_model_yaml,
    "urdf": _gen_urdf, "uncertainty": _gen_uncertainty, "reference": _gen_reference, "controller": _gen_controller,
}  # fmt: skip


def _schedule() -> list[str]:
    """The kinds in a smooth weighted round robin (each kind spread evenly over the schedule)."""
    current = dict.fromkeys(KIND_WEIGHTS, 0)
    total = sum(KIND_WEIGHTS.values())
    out = []
    for _ in range(total):
        for k, w in KIND_WEIGHTS.items():
            current[k] += w
        best = max(current, key=lambda k: current[k])
        current[best] -= total
        out.append(best)
    return out


SCHEDULE = _schedule()


def kind_of(index: int) -> str:
    """The input kind of case ``index`` (the same in every campaign)."""
    return SCHEDULE[index % len(SCHEDULE)]


def make_case(seed: int, index: int, bases: Bases, timeout_s: float = DEFAULT_TIMEOUT_S) -> Case:
    """Case ``index`` of the campaign ``seed``: a pure function of the two (and the bases)."""
    kind = kind_of(index)
    g = Gen(seed, index)
    d = _GENERATORS[kind](g, bases)
    return Case(
        seed=seed, index=index, kind=kind, command=d.command, mutation="; ".join(d.mutation) or "none",
        argv=tuple(d.argv), files=tuple(sorted(d.files.items())), dirs=tuple(d.dirs), symlinks=tuple(d.symlinks),
        timeout_s=timeout_s,
    )  # fmt: skip


def known_case(argv: Sequence[str], bases: Bases, files: Sequence[str] = (), kind: str = "manual") -> Case:
    """A hand-written case with some base files."""
    return Case(
        seed=-1, index=-1, kind=kind, command=argv[0] if argv else "", mutation="manual", argv=tuple(argv),
        files=tuple(sorted((n, bases.get(n)) for n in files)),
    )  # fmt: skip


# ============================================================================ runner
class _Hang(BaseException):
    """Raised by SIGALRM in the child (a BaseException: ``except Exception`` in the code cannot swallow it)."""


@dataclass
class Run:
    """What one run gave and how it is classified."""

    outcome: str
    exit_code: int | None
    stdout: str
    stderr: str
    exc_type: str = ""
    message: str = ""
    location: str = ""
    traceback: str = ""
    detail: str = ""
    flags: list[str] = field(default_factory=list)
    seconds: float = 0.0
    cpu_seconds: float = 0.0
    new_paths: list[str] = field(default_factory=list)


def _deepest_location(tb: Any, prefix: str = "flexjoint", drop_last: bool = False) -> str:
    """The innermost frame in the flexjoint package (else the innermost frame), as 'flexjoint/x.py:12 in f'."""
    frames = list(traceback.extract_tb(tb))
    if drop_last:  # the alarm handler
        frames = frames[:-1]
    best = None
    for fr in frames:
        fn = fr.filename.replace(os.sep, "/")
        if f"/{prefix}/" in fn and "/tests/" not in fn:
            best = fr
    if best is None and frames:
        best = frames[-1]
    if best is None:
        return ""
    fn = best.filename.replace(os.sep, "/")
    short = fn[fn.rindex(f"/{prefix}/") + 1 :] if f"/{prefix}/" in fn else fn.rsplit("/", 2)[-1]
    return f"{short}:{best.lineno} in {best.name}"


def _child(entry: Entry | None, argv: list[str], workdir: str, timeout_s: float, result_path: str, tmp: str,
           log_path: str) -> None:  # fmt: skip
    """The forked child: run, write the result as JSON, ``os._exit``."""
    code = 0
    try:
        os.setpgrp()  # its own process group: a hang is killed with everything it started
        fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os.close(fd)
        faulthandler.enable(file=open(log_path, "a"), all_threads=True)  # the file lives as long as the child
        os.environ["TMPDIR"] = tmp
        tempfile.tempdir = None
        with open("/proc/self/statm") as f:
            vm = int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
        limit = max(MEMORY_LIMIT_BYTES, vm + (2 << 30))
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        os.chdir(workdir)
        if entry is None:
            from flexjoint.cli import main as entry_main

            entry = entry_main
        out, err = io.StringIO(), io.StringIO()
        res: dict[str, Any] = {"exit_code": None, "exc_type": "", "message": "", "traceback": "", "location": ""}

        def on_alarm(_sig: int, _frame: Any) -> None:
            raise _Hang()

        signal.signal(signal.SIGALRM, on_alarm)
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            signal.setitimer(signal.ITIMER_REAL, timeout_s)
            try:
                with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                    rc = entry(list(argv))
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0.0)
            res["exit_code"] = rc if isinstance(rc, int) else repr(rc)
        except _Hang as exc:
            res.update(hang=True, location=_deepest_location(exc.__traceback__, drop_last=True),
                       traceback="".join(traceback.format_exception(exc))[-4000:])  # fmt: skip
        except BaseException as exc:  # anything escaping main is a finding
            res.update(
                exc_type=type(exc).__name__,
                message=(str(exc).strip().splitlines() or [""])[0][:500],
                location=_deepest_location(exc.__traceback__),
                traceback="".join(traceback.format_exception(exc))[-8000:],
            )
        res["seconds"] = time.perf_counter() - t0
        res["cpu_seconds"] = time.process_time() - c0
        res["stdout"] = out.getvalue()[-20000:]
        res["stderr"] = err.getvalue()[-20000:]
        gc.collect()
        res["tmp_left"] = sorted(os.listdir(tmp))[:10]
        with open(result_path, "w", encoding="utf-8") as f:
            json.dump(res, f, default=str)
    except BaseException:
        code = 70
        with contextlib.suppress(BaseException), open(result_path + ".err", "w", encoding="utf-8") as f:
            f.write(traceback.format_exc())
    finally:
        os._exit(code)


def _snapshot(root: Path) -> dict[str, tuple[bool, str]]:
    """Every path under ``root`` (relative) -> (is_dir, content digest)."""
    snap: dict[str, tuple[bool, str]] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        rel = os.path.relpath(dirpath, root)
        for dn in dirnames:
            p = os.path.join(dirpath, dn)
            snap[os.path.normpath(os.path.join(rel, dn))] = (True, "link" if os.path.islink(p) else "")
        for fn in filenames:
            p = os.path.join(dirpath, fn)
            key = os.path.normpath(os.path.join(rel, fn))
            try:
                if os.path.islink(p):
                    snap[key] = (False, "link:" + os.readlink(p))
                else:
                    with open(p, "rb") as f:
                        snap[key] = (False, hashlib.sha1(f.read()).hexdigest())
            except OSError as exc:
                snap[key] = (False, f"unreadable:{exc.errno}")
    return snap


@dataclass
class _Handle:
    argv: list[str]
    workdir: Path
    timeout_s: float
    output: str | None
    before: dict[str, tuple[bool, str]]
    proc: Any
    scratch: Path
    started: float
    deadline: float


def _start(argv: Sequence[str], workdir: Path, timeout_s: float, output: str | None, entry: Entry | None,
           grace_s: float = HARD_KILL_GRACE_S) -> _Handle:  # fmt: skip
    workdir = Path(workdir).resolve()
    scratch = Path(tempfile.mkdtemp(prefix="fz-", dir=workdir.parent))
    (scratch / "tmp").mkdir()
    before = _snapshot(workdir)
    ctx = multiprocessing.get_context("fork")
    proc = ctx.Process(
        target=_child,
        args=(entry, list(argv), str(workdir), timeout_s, str(scratch / "result.json"), str(scratch / "tmp"),
              str(scratch / "fd.log")),
        daemon=False,
    )
    now = time.monotonic()
    # the child inherits this process's objects frozen: its gc.collect() (before it lists what it left in its
    # temporary folder) scans only what the case made, not the whole heap of a long test session, page by page
    gc.freeze()
    try:
        proc.start()
    finally:
        gc.unfreeze()
    return _Handle(list(argv), workdir, timeout_s, output, before, proc, scratch, now, now + timeout_s + grace_s)


def _kill_group(pid: int | None) -> None:
    if pid:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(pid, signal.SIGKILL)


def _finish(h: _Handle, killed: bool = False) -> Run:
    if killed:
        _kill_group(h.proc.pid)
        h.proc.kill()
    h.proc.join()
    _kill_group(h.proc.pid)  # anything it started and left running (a Dask worker, a compiler)
    wall = time.monotonic() - h.started
    result_file = h.scratch / "result.json"
    raw: dict[str, Any] | None = None
    if result_file.exists():
        with contextlib.suppress(ValueError):
            raw = json.loads(result_file.read_text(encoding="utf-8"))
    log_file = h.scratch / "fd.log"
    log = log_file.read_text(encoding="utf-8", errors="replace") if log_file.exists() else ""
    after = _snapshot(h.workdir)
    run = classify(raw, h, after, killed=killed, exitcode=h.proc.exitcode, wall=wall, log=log)
    shutil.rmtree(h.scratch, ignore_errors=True)
    return run


def run_case(
    argv: Sequence[str],
    workdir: str | Path,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    *,
    command: str | None = None,
    entry: Entry | None = None,
    grace_s: float = HARD_KILL_GRACE_S,
) -> Run:
    """Run ``flexjoint.cli.main(argv)`` (or ``entry``) in a forked child with cwd ``workdir``; classify it.

    ``workdir`` should hold the inputs and nothing else: whatever appears in it is output.
    """
    cmd = command if command is not None else next((a for a in argv if not a.startswith("-")), "")
    h = _start(argv, Path(workdir), timeout_s, output_path(argv, cmd), entry, grace_s)
    h.proc.join(timeout=max(0.0, h.deadline - time.monotonic()))
    return _finish(h, killed=h.proc.is_alive())


# ---------------------------------------------------------------- classification
def _describe_line(line: str) -> str:
    """A stray stderr line, normalised for grouping (a Python warning by its class and file)."""
    m = re.match(r"^(?:.*/)?([\w.-]+\.py):\d+: (\w+): ", line)
    if m:
        return f"a Python {m.group(2)} from {m.group(1)}"
    return repr(line[:80])


def stderr_problem(stderr: str) -> str | None:
    """None when stderr is the contract's refusal: progress/warning lines, then one ``flexjoint: error:`` line."""
    lines = stderr.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    if not lines:
        return "exit 2 with nothing on stderr"
    if "Traceback (most recent call last)" in stderr:
        return "a traceback on stderr"
    errors = [k for k, ln in enumerate(lines) if ln.startswith(_ERROR)]
    if not errors:
        return f"no '{_ERROR.strip()}' line (last line {_describe_line(lines[-1])})"
    if len(errors) > 1:
        return f"{len(errors)} '{_ERROR.strip()}' lines"
    k = errors[0]
    if k != len(lines) - 1:
        return f"the error message spans {len(lines) - k} lines"
    if not lines[k][len(_ERROR) :].strip():
        return "an empty error message"
    for ln in lines[:k]:
        if not (_PROGRESS.match(ln) or ln.startswith(("warning: ", "flexjoint: warning: "))):
            return f"a stray stderr line before the error: {_describe_line(ln)}"
    return None


def _nonfinite_in_tree(tree: Any, path: str = "$") -> str | None:
    if isinstance(tree, float):
        return None if math.isfinite(tree) else f"{path} = {tree}"
    if isinstance(tree, complex):
        return None if (math.isfinite(tree.real) and math.isfinite(tree.imag)) else f"{path} = {tree}"
    if isinstance(tree, dict):
        for k, v in tree.items():
            hit = _nonfinite_in_tree(v, f"{path}.{k}")
            if hit:
                return hit
    if isinstance(tree, (list, tuple)):
        for i, v in enumerate(tree):
            hit = _nonfinite_in_tree(v, f"{path}[{i}]")
            if hit:
                return hit
    return None


def _recording(tokens: list[str]) -> Callable[[str], float]:
    """A ``json.loads`` ``parse_constant`` that records the NaN/Infinity tokens it meets."""

    def hook(token: str) -> float:
        tokens.append(token)
        return float(token)

    return hook


def _nonfinite_token(cell: str) -> bool:
    c = cell.strip().strip('"').strip()
    if c.lower() in _NONFINITE_TOKENS:
        return True
    try:
        return not math.isfinite(float(c))
    except ValueError:
        return False


def nonfinite_in_file(path: Path) -> str | None:
    """Where a written file holds NaN/inf (None: nowhere, or not a kind that is checked)."""
    suffix = path.suffix.lower()
    try:
        if suffix == ".json":
            tokens: list[str] = []
            tree = json.loads(path.read_text(encoding="utf-8"), parse_constant=_recording(tokens))
            return f"token {tokens[0]}" if tokens else _nonfinite_in_tree(tree)
        if suffix == ".csv":
            with open(path, encoding="utf-8") as f:
                for i, line in enumerate(f):
                    for j, cell in enumerate(line.rstrip("\n").split(",")):
                        if _nonfinite_token(cell):
                            return f"row {i + 1}, column {j + 1}: {cell.strip()!r}"
            return None
        if suffix == ".npz":
            with np.load(path, allow_pickle=False) as z:
                for name in z.files:
                    a = z[name]
                    if a.dtype.kind in "fc" and not np.all(np.isfinite(a)):
                        return f"array {name!r}: {int(np.sum(~np.isfinite(a)))} non-finite"
            return None
        if suffix in (".yaml", ".yml"):
            return _nonfinite_in_tree(yaml.safe_load(path.read_text(encoding="utf-8")))
        if suffix == ".xml":
            for m in re.finditer(r'(\w+)="([^"]*)"', path.read_text(encoding="utf-8")):
                if any(_nonfinite_token(tok) for tok in m.group(2).split()):
                    return f"attribute {m.group(1)}={m.group(2)[:60]!r}"
            return None
    except (ValueError, OSError, yaml.YAMLError) as exc:
        return f"unreadable {suffix} ({type(exc).__name__}: {str(exc)[:80]})"
    return None


def _under(rel: str, out_rel: str | None) -> bool:
    """``rel`` is the output, inside it, or one of its parent folders (made for it)."""
    if out_rel is None:
        return False
    if out_rel in ("", "."):
        return True
    out = out_rel.rstrip("/")
    return rel == out or rel.startswith(out + "/") or out.startswith(rel + "/")


def classify(raw: dict[str, Any] | None, h: _Handle, after: dict[str, tuple[bool, str]], *, killed: bool,
             exitcode: int | None, wall: float, log: str = "") -> Run:  # fmt: skip
    """The outcome of a run from the child's report and the folder before/after (module doc)."""
    if raw is None:
        if killed:
            waited = h.deadline - h.started
            return Run("hang", None, "", "", exc_type="Timeout", message=f"no answer in {waited:.0f} s (killed)",
                       location="(native code: SIGALRM not handled)", detail=log[-2000:], seconds=wall)  # fmt: skip
        err = (h.scratch / "result.json.err")
        msg = err.read_text(encoding="utf-8")[-2000:] if err.exists() else ""
        sig = -exitcode if exitcode is not None and exitcode < 0 else None
        name = signal.Signals(sig).name if sig else f"exit {exitcode}"
        m = re.search(r'File "[^"]*/(flexjoint/[^"]+)", line (\d+) in (\w+)', log)
        where = f"{m.group(1)}:{m.group(2)} in {m.group(3)}" if m else ""
        return Run("crash", None, "", "", exc_type=name, message=f"child died ({name})", location=where,
                   traceback=msg or log[-4000:], detail=log[-2000:], seconds=wall)  # fmt: skip
    stdout, stderr = str(raw.get("stdout", "")), str(raw.get("stderr", ""))
    run = Run("ok", raw.get("exit_code") if isinstance(raw.get("exit_code"), int) else None, stdout, stderr,
              exc_type=str(raw.get("exc_type", "")), message=str(raw.get("message", "")),
              location=str(raw.get("location", "")), traceback=str(raw.get("traceback", "")),
              seconds=float(raw.get("seconds", wall)), cpu_seconds=float(raw.get("cpu_seconds", 0.0)))  # fmt: skip
    if raw.get("tmp_left"):
        run.flags.append(f"tmp-left:{raw['tmp_left'][0]}")
    out_rel = None
    if h.output is not None and not os.path.isabs(h.output):
        out_rel = os.path.normpath(h.output) if h.output not in ("",) else "."
    new = sorted(set(after) - set(h.before))
    changed = sorted(k for k in set(after) & set(h.before) if after[k] != h.before[k] and not after[k][0])
    removed = sorted(set(h.before) - set(after))
    run.new_paths = new
    if raw.get("hang"):
        run.outcome, run.exc_type = "hang", "Timeout"
        run.message = f"still running after {h.timeout_s:g} s"
        return run
    if run.exc_type:
        run.outcome = "traceback"
        return run
    code = raw.get("exit_code")
    if not isinstance(code, int):
        run.outcome, run.exc_type, run.message = "failed", "BadExitCode", f"main returned {code!r}"
        return run
    if code not in (0, 3):  # 3: --strict on a completed run (a failed certificate, a run that looks unstable)
        touched = [p for p in new + changed + removed]
        if touched:
            run.outcome, run.exc_type = "partial", "LeftBehind"
            run.message = f"exit {code}; left: " + ", ".join(touched[:5])
            run.detail = _last_error(stderr)
            return run
    else:
        for rel in new + changed:
            if after[rel][0]:
                continue
            hit = nonfinite_in_file(h.workdir / rel)
            if hit is not None:
                if hit.startswith("unreadable"):
                    run.flags.append(f"unreadable-output:{rel}: {hit}")
                    continue
                run.outcome, run.exc_type = "nonfinite", "NonFinite"
                run.message = f"{rel}: {hit}"
                return run
        strays = [p for p in new + changed if not _under(p, out_rel)]
        if strays or removed:
            run.outcome, run.exc_type = "partial", "Stray"
            run.message = "exit 0; beside the output: " + ", ".join((strays + removed)[:5])
            return run
        if "--json" in h.argv and stdout.strip():
            seen: list[str] = []
            with contextlib.suppress(ValueError):
                tree = json.loads(stdout, parse_constant=_recording(seen))
                if seen or _nonfinite_in_tree(tree):
                    run.flags.append("nonfinite-stdout-json")
        problem = stderr_problem(stderr + "flexjoint: error: x\n")
        if problem is not None:
            run.flags.append(f"stderr-noise-on-success: {problem}")
        if code == 3:
            run.outcome = "strict"
        return run
    if code == 2:
        problem = stderr_problem(stderr)
        if problem is None:
            run.outcome, run.message = "refused", _last_error(stderr)
        else:
            run.outcome, run.exc_type, run.message = "traceback", "IllFormedStderr", problem
            run.detail = next((ln for ln in stderr.splitlines() if ln.startswith(_ERROR)), stderr[:300])[:300]
        return run
    if code == 3:
        run.outcome = "strict"
        return run
    run.outcome, run.exc_type = "failed", f"Exit{code}"
    run.message = (stderr.strip().splitlines() or stdout.strip().splitlines() or [""])[-1][:300]
    return run


def _last_error(stderr: str) -> str:
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    return lines[-1][:400] if lines else ""


# ============================================================================ campaign
@dataclass
class Result:
    """A case and its run."""

    seed: int
    index: int
    kind: str
    command: str
    mutation: str
    argv: list[str]
    inputs: list[str]
    outcome: str
    exit_code: int | None
    exc_type: str
    message: str
    location: str
    traceback: str
    detail: str
    flags: list[str]
    seconds: float
    cpu_seconds: float
    stderr: str

    @property
    def failed(self) -> bool:
        return self.outcome in FAILURES

    def shell(self) -> str:
        return "flexjoint " + " ".join(shlex.quote(a) for a in self.argv)

    def short_shell(self) -> str:
        """:meth:`shell` with tokens over 80 characters abbreviated (the repro folder has the exact one)."""
        return "flexjoint " + " ".join(
            shlex.quote(a) if len(a) <= 80 else f"{shlex.quote(a[:20])}...[{len(a)} chars]" for a in self.argv
        )

    def signature(self) -> tuple[str, ...]:
        """What groups failures: command, kind, outcome, exception type, where and the normalised message."""
        if self.outcome == "partial":
            what = ", ".join(sorted({_normalize(p.split("/")[0]) for p in self.message.split(": ", 1)[-1].split(", ")}))
            return (self.command, self.kind, self.outcome, self.exc_type, f"exit {self.exit_code}", what)
        if self.outcome == "nonfinite":
            f, _, where = self.message.partition(": ")
            return (self.command, self.kind, self.outcome, self.exc_type, Path(f).name, _normalize(where))
        where = re.sub(r":\d+ in ", " in ", self.location)  # not the line: src changes under a long campaign
        return (self.command, self.kind, self.outcome, self.exc_type, where, _normalize(self.message))


def _normalize(text: str) -> str:
    text = re.sub(r"/tmp/[^\s'\":,)]+", "<tmp>", text)
    text = re.sub(r"'[^']*'|\"[^\"]*\"", "'…'", text)
    text = re.sub(r"(?i)\b(nan|inf|infinity)\b", "#", text)
    text = re.sub(r"[-+]?(\d+\.?\d*|\.\d+)(e[-+]?\d+)?", "#", text)
    text = re.sub(r"(#[ ,;x]*)+#", "#", text)
    return text[:200]


def run(case: Case, root: Path) -> Result:
    """Materialise ``case`` under ``root`` and run it (blocking)."""
    return _collect([case], root, jobs=1)[0]


def _result(case: Case, r: Run) -> Result:
    return Result(
        seed=case.seed, index=case.index, kind=case.kind, command=case.command, mutation=case.mutation,
        argv=list(case.argv), inputs=case.input_names(), outcome=r.outcome, exit_code=r.exit_code,
        exc_type=r.exc_type, message=r.message, location=r.location, traceback=r.traceback, detail=r.detail,
        flags=r.flags, seconds=r.seconds, cpu_seconds=r.cpu_seconds, stderr=r.stderr[-3000:],
    )  # fmt: skip


def _collect(cases: Sequence[Case] | Iterator[Case], root: Path, jobs: int = 1, entry: Entry | None = None,
             progress: Callable[[Result], None] | None = None) -> list[Result]:  # fmt: skip
    """Run cases, ``jobs`` forked children at a time; results in case order."""
    root = Path(root)
    (root / "cases").mkdir(parents=True, exist_ok=True)
    it = iter(cases)
    running: dict[int, tuple[Case, _Handle]] = {}
    done: list[tuple[int, Result]] = []
    order = 0
    exhausted = False
    while running or not exhausted:
        while not exhausted and len(running) < max(1, jobs):
            try:
                case = next(it)
            except StopIteration:
                exhausted = True
                break
            case_dir = root / "cases" / f"{order:06d}"
            shutil.rmtree(case_dir, ignore_errors=True)
            work = case_dir / "work"
            case.materialize(work)
            h = _start(case.argv, work, case.timeout_s, output_path(case.argv, case.command), entry)
            running[order] = (case, h)
            order += 1
        if not running:
            break
        now = time.monotonic()
        timeout = max(0.0, min(h.deadline for _, h in running.values()) - now)
        multiprocessing.connection.wait([h.proc.sentinel for _, h in running.values()], timeout=timeout)
        for k in list(running):
            case, h = running[k]
            expired = time.monotonic() >= h.deadline
            if h.proc.is_alive() and not expired:
                continue
            r = _result(case, _finish(h, killed=h.proc.is_alive()))
            shutil.rmtree(h.workdir.parent, ignore_errors=True)
            del running[k]
            done.append((k, r))
            if progress is not None:
                progress(r)
    return [r for _, r in sorted(done, key=lambda kr: kr[0])]


def campaign(seed: int, n_cases: int, kinds: Sequence[str] | None = None, *, jobs: int = 1,
             timeout_s: float = DEFAULT_TIMEOUT_S, bases: Bases | None = None, root: str | Path | None = None,
             start: int = 0, progress: Callable[[Result], None] | None = None) -> list[Result]:  # fmt: skip
    """``n_cases`` cases of campaign ``seed`` (from index ``start``; only the ``kinds`` given, default all)."""
    wanted = set(kinds or KINDS)
    unknown = wanted - set(KINDS)
    if unknown:
        raise ValueError(f"unknown kinds {sorted(unknown)}; known: {KINDS}")
    own = root is None
    work_root = Path(tempfile.mkdtemp(prefix="flexjoint-fuzz-")) if root is None else Path(root)
    try:
        os.environ.setdefault("FLEXJOINT_CACHE", str(work_root / "cache"))
        b = bases if bases is not None else make_bases(work_root)

        def cases() -> Iterator[Case]:
            count, index = 0, start
            while count < n_cases:
                if kind_of(index) in wanted:
                    try:
                        case = make_case(seed, index, b, timeout_s)
                    except Exception as exc:  # a harness bug: name the case
                        raise RuntimeError(f"fuzz harness: case {index} of seed {seed}: {exc!r}") from exc
                    yield case
                    count += 1
                index += 1

        return _collect(cases(), work_root, jobs=jobs, progress=progress)
    finally:
        if own:
            shutil.rmtree(work_root, ignore_errors=True)


# ============================================================================ report
@dataclass
class Group:
    signature: tuple[str, ...]
    results: list[Result]

    @property
    def first(self) -> Result:
        return self.results[0]

    def slug(self, rank: int) -> str:
        c, k, o, e = self.signature[:4]
        return re.sub(r"[^A-Za-z0-9_.-]+", "-", f"{rank:03d}-{c}-{k}-{o}-{e}")[:80]


def failure_groups(results: Sequence[Result]) -> list[Group]:
    """The failures grouped by :meth:`Result.signature`, largest group first."""
    groups: dict[tuple[str, ...], list[Result]] = {}
    for r in results:
        if r.failed:
            groups.setdefault(r.signature(), []).append(r)
    return sorted((Group(s, rs) for s, rs in groups.items()), key=lambda g: (-len(g.results), g.signature))


def format_failure(r: Result) -> str:
    lines = [
        f"{r.outcome}: {r.exc_type} {('at ' + r.location) if r.location else ''}".rstrip(),
        f"  message: {r.message if len(r.message) <= 300 else r.message[:300] + '...'}",
        f"  repro (seed {r.seed}, case {r.index}, kind {r.kind}; inputs {', '.join(r.inputs) or '-'}):",
        f"    {r.short_shell()}",
        f"  mutation: {r.mutation[:300]}",
    ]
    if r.detail:
        lines.append(f"  stderr/log: {r.detail[-300:]!r}")
    return "\n".join(lines)


def format_summary(results: Sequence[Result], wall_s: float | None = None, jobs: int = 1) -> str:
    """Counts per outcome, per kind and command, the timing, and every failure group with one repro."""
    n = len(results)
    out = [f"flexjoint fuzz campaign: {n} cases" + (f", seed {results[0].seed}" if results else "")]
    if wall_s is not None and n:
        out.append(f"wall {wall_s:.1f} s with {jobs} job(s): {wall_s / n:.3f} s per case "
                   f"({wall_s * jobs / n:.3f} s of a job per case)")  # fmt: skip
    if results:
        secs = np.array([r.seconds for r in results])
        out.append(f"time in main per case: mean {secs.mean():.3f} s, median {np.median(secs):.3f} s, "
                   f"p95 {np.quantile(secs, 0.95):.3f} s, max {secs.max():.2f} s")  # fmt: skip
    counts = Counter(r.outcome for r in results)
    out.append("outcomes: " + ", ".join(f"{o} {counts[o]}" for o in OUTCOMES if counts[o]))
    out.append("")
    for label, key in (("kind", "kind"), ("command", "command")):
        names = sorted({getattr(r, key) for r in results})
        present = [o for o in OUTCOMES if counts[o]]
        out.append(f"{label:<20} " + " ".join(f"{o:>9}" for o in present) + "  mean s")
        for nm in names:
            sub = [r for r in results if getattr(r, key) == nm]
            c = Counter(r.outcome for r in sub)
            mean = sum(r.seconds for r in sub) / len(sub)
            out.append(f"{nm:<20} " + " ".join(f"{c[o]:>9}" for o in present) + f"  {mean:.3f}")
        out.append("")
    groups = failure_groups(results)
    out.append(f"failure groups: {len(groups)} ({sum(len(g.results) for g in groups)} failing cases)")
    for rank, g in enumerate(groups, 1):
        cmd, kind, outcome, exc = g.signature[:4]
        out.append(f"\n#{rank} [{len(g.results)}] {cmd} / {kind} / {outcome} / {exc}")
        out.append("  " + format_failure(g.first).replace("\n", "\n  "))
    flags = Counter(f.split(":")[0] for r in results for f in r.flags)
    if flags:
        out.append("\nnotes (not failures): " + ", ".join(f"{k} {v}" for k, v in flags.most_common()))
        for key in flags:
            ex = next(r for r in results if any(f.split(":")[0] == key for f in r.flags))
            note = next(f for f in ex.flags if f.split(":")[0] == key)
            out.append(f"  {note[:200]}\n    e.g. {ex.short_shell()[:300]}")
    return "\n".join(out)


def write_repros(groups: Sequence[Group], bases: Bases, out_dir: str | Path) -> list[Path]:
    """For every group: ``out_dir/<rank>-<...>/work`` with the inputs, ``cmd.sh`` and ``README.txt``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for rank, g in enumerate(groups, 1):
        r = g.first
        case = make_case(r.seed, r.index, bases)
        if list(case.argv) != r.argv:
            raise RuntimeError(f"case {r.index} does not reproduce: {case.argv} != {r.argv}")
        d = out_dir / g.slug(rank)
        shutil.rmtree(d, ignore_errors=True)
        case.materialize(d / "work")
        (d / "cmd.sh").write_text(
            "#!/bin/sh\n# run from anywhere: a fresh copy of work/ each time\nset -u\nhere=$(cd \"$(dirname \"$0\")\" "
            "&& pwd)\nrun=$(mktemp -d)\ncp -a \"$here/work/.\" \"$run/\"\ncd \"$run\" && echo \"in $run\" && "
            f"{case.shell()}\necho \"exit code $?\"\n",
            encoding="utf-8",
        )
        (d / "cmd.sh").chmod(0o755)
        body = [format_failure(r), f"\ncases in this group: {len(g.results)}; others:"]
        body += [f"  case {x.index}: {x.short_shell()[:300]}" for x in g.results[1:6]]
        if r.traceback:
            body += ["", "traceback / stack:", r.traceback]
        if r.stderr:
            body += ["", "stderr:", r.stderr]
        (d / "README.txt").write_text("\n".join(body) + "\n", encoding="utf-8")
        written.append(d)
    return written
