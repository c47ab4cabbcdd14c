"""docs/architecture.md against the code: its tables say what the code is, so a change of either shows here.

The layer table must list every part of ``tests/test_structure.py``'s ``LAYERS`` at its layer, the
rigid-body table every public member of :class:`flexjoint.RigidBody` (``abstract`` exactly for the
abstract ones), the names table only names the source uses, and the public-API paragraph only names
that ``import flexjoint`` gives. (The kernel's table is checked by ``tests/test_kernel_layout.py``.)
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import flexjoint as fj
from test_structure import LAYERS, PACKAGE

DOC = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"
TEXT = DOC.read_text(encoding="utf-8")
SOURCE = "\n".join(p.read_text(encoding="utf-8") for p in sorted(PACKAGE.rglob("*.py")))


def section(title: str) -> str:
    """The text of the ``## title`` section, up to the next ``## ``."""
    m = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", TEXT, re.S | re.M)
    assert m is not None, f"docs/architecture.md has no section {title!r}"
    return m.group(1)


def table(text: str, head: str) -> list[list[str]]:
    """The rows (cells stripped) of the markdown table whose header row starts with ``| head |``."""
    lines = text.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith(f"| {head} |"))
    rows = []
    for ln in lines[start + 2 :]:
        if not ln.startswith("|"):
            break
        rows.append([c.strip() for c in ln.strip().strip("|").split("|")])
    return rows


def ticked(cell: str) -> list[str]:
    """The ``backticked`` names of a cell."""
    return re.findall(r"`([^`]+)`", cell)


def test_the_layer_table_is_the_structure_test_s() -> None:
    documented: dict[str, int] = {}
    for row in table(section("Layers"), "layer"):
        for part in ticked(row[1]):
            documented[part.removeprefix("flexjoint/")] = int(row[0])
    assert documented == LAYERS


def test_the_rigid_body_table_lists_every_member_of_the_interface() -> None:
    rows = table(section("The rigid-body interface"), "member")
    documented = {re.match(r"(?:RigidBody\.)?(\w+)", ticked(r[0])[0]).group(1): r[2] for r in rows}  # type: ignore[union-attr]
    members = {m for m in dir(fj.RigidBody) if not m.startswith("_")}
    assert set(documented) == members
    abstract = {m for m, default in documented.items() if default == "abstract"}
    assert abstract == set(fj.RigidBody.__abstractmethods__)


@pytest.mark.parametrize("row", table(section("One name per concept"), "concept"), ids=lambda r: r[0])
def test_every_name_of_the_names_table_is_used_by_the_code(row: list[str]) -> None:
    names = {w for cell in ticked(row[1]) for w in re.findall(r"[A-Za-z_][A-Za-z_0-9]*", cell)}
    names = {w for w in names if not w.endswith("_")}  # a prefix (`load_`) names a family, not a name
    names -= {"pi", "n", "f_c", "f_v", "mu", "alpha", "M_Q", "JSON", "YAML"}  # formula symbols and words
    unused = sorted(w for w in names if not re.search(rf"\b{re.escape(w)}\b", SOURCE))
    assert not unused, f"{row[0]}: {unused} do not occur in the source"


def test_the_public_api_paragraph_names_only_what_flexjoint_exports() -> None:
    names = {n for n in ticked(section("The public API")) if re.fullmatch(r"[A-Za-z_]\w*", n)}
    assert names, "the section names no function"
    assert names - {"flexjoint.errors"} <= set(fj.__all__), sorted(names - set(fj.__all__))
