"""Checks of the built documentation site against the code it documents.

Run after the build (README)::

    python -m sphinx -W -b html docs docs/_build/html
    python docs/check_site.py docs/_build/html

* the API reference: a page for every name of ``flexjoint.__all__`` (``api/flexjoint.<name>.html``) that
  documents the object, and for every function and public method on it, each parameter of its
  signature in the rendered ``Parameters`` list with a description; for a class, each parameter of its
  constructor (a dataclass's fields) in its ``Parameters`` or ``Attributes`` list or described as an
  attribute of its own;
* the command line: every command of ``flexjoint --help`` (and its sub-commands) on ``cli.html``, with
  every option and argument it takes.

Prints one line per problem and exits 1 when there is one (``tests/test_docs_site.py`` runs the same
checks under pytest).
"""

from __future__ import annotations

import enum
import html
import inspect
import re
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import typer

import flexjoint
from flexjoint.cli import app

#: The start of an object's description in Sphinx's HTML: ``<dt class="sig sig-object py" id="flexjoint.x">``.
_OBJECT = re.compile(r'<dt class="sig sig-object py[^"]*" id="([^"]+)"')
#: A field of a field list (numpydoc's sections: Parameters, Returns, Raises, ...).
_FIELD = re.compile(r'<dt class="field-(?:odd|even)">(.*?)<span class="colon">', re.S)
#: A parameter entry of numpydoc's Parameters list, and the description after it.
_ENTRY = re.compile(r"<dt><strong>(.*?)</strong>.*?</dt>\s*<dd>(.*?)</dd>", re.S)
_TAG = re.compile(r"<[^>]+>")
_SKIP = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)


def signature_parameters(func: Callable[..., Any]) -> list[str]:
    """The parameters a docstring must document: the signature's, less ``self``, ``cls``, ``*args``, ``**kw``."""
    try:
        params = inspect.signature(func).parameters.values()
    except (TypeError, ValueError):  # a builtin without a signature
        return []
    return [p.name for p in params if p.name not in ("self", "cls") and p.kind not in _SKIP]


def sections(page: str) -> dict[str, str]:
    """The HTML of each object described on a page, by its id (a class's text ends where its members start)."""
    marks = list(_OBJECT.finditer(page))
    ends = [m.start() for m in marks[1:]] + [len(page)]
    return {m.group(1): page[m.start() : end] for m, end in zip(marks, ends, strict=True)}


def documented_parameters(section: str, fields: tuple[str, ...] = ("Parameters",)) -> dict[str, str]:
    """``name -> description text`` of the rendered ``fields`` (numpydoc's Parameters, Attributes) of one
    object's section."""
    found = list(_FIELD.finditer(section))
    out: dict[str, str] = {}
    for i, field in enumerate(found):
        if _TAG.sub("", field.group(1)).strip() not in fields:
            continue
        end = found[i + 1].start() if i + 1 < len(found) else len(section)
        for entry in _ENTRY.finditer(section[field.end() : end]):
            text = html.unescape(_TAG.sub("", entry.group(2))).strip()
            for name in html.unescape(_TAG.sub("", entry.group(1))).split(","):
                out[name.strip().lstrip("*")] = text
    return out


def described_attributes(page: dict[str, str], owner: str) -> dict[str, str]:
    """``name -> description text`` of the attributes described as objects of their own on a class's page
    (a field documented by a ``#:`` comment)."""
    out: dict[str, str] = {}
    for ident, section in page.items():
        if ident.startswith(owner + ".") and ident.count(".") == owner.count(".") + 1:
            body = section.split("</dt>", 1)[-1]
            out[ident.rsplit(".", 1)[1]] = html.unescape(_TAG.sub("", body)).strip()
    return out


def public_objects() -> Iterator[tuple[str, Any]]:
    """``(public name, object)`` for ``flexjoint.__all__``: every name, then the public methods of its classes."""
    for name in flexjoint.__all__:
        obj = getattr(flexjoint, name)
        yield name, obj
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                if isinstance(member, (classmethod, staticmethod)):
                    yield f"{name}.{attr}", member.__func__
                elif inspect.isfunction(member):
                    yield f"{name}.{attr}", member


def api_problems(site: Path) -> list[str]:
    """What the API reference of the built ``site`` lacks: pages, objects, parameters, descriptions."""
    problems: list[str] = []
    pages: dict[str, dict[str, str]] = {}
    for name, obj in public_objects():
        top = name.split(".")[0]
        if top not in pages:
            path = site / "api" / f"flexjoint.{top}.html"
            if not path.is_file():
                problems.append(f"flexjoint.{top}: no API page ({path.relative_to(site)})")
                pages[top] = {}
                continue
            pages[top] = sections(path.read_text(encoding="utf-8"))
        if not pages[top]:
            continue
        section = pages[top].get(f"flexjoint.{name}")
        if section is None:
            problems.append(f"flexjoint.{name}: not described on api/flexjoint.{top}.html")
            continue
        if inspect.isclass(obj) and issubclass(obj, (BaseException, enum.Enum)):
            continue  # an exception's constructor is its base's (on that page), an enumeration has values
        if not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        if inspect.isclass(obj):  # a dataclass's fields: Parameters, Attributes or an attribute of its own
            listed = documented_parameters(section, ("Parameters", "Attributes"))
            for field, text in described_attributes(pages[top], f"flexjoint.{name}").items():
                listed[field] = listed.get(field) or text
        else:
            listed = documented_parameters(section)
        for param in signature_parameters(obj):
            if param not in listed:
                problems.append(f"flexjoint.{name}: parameter {param!r} is not in its page's Parameters list")
            elif not listed[param]:
                problems.append(f"flexjoint.{name}: parameter {param!r} has no description on its page")
    return problems


def commands(group: Any, path: tuple[str, ...] = ("flexjoint",)) -> Iterator[tuple[tuple[str, ...], Any]]:
    """Every command of the command line with its path (``("flexjoint", "design")``), the root first."""
    yield path, group
    for name, sub in getattr(group, "commands", {}).items():
        if not getattr(sub, "hidden", False):
            yield from commands(sub, (*path, name))


def option_anchor(path: tuple[str, ...], opt: str) -> str:
    """The id Sphinx gives ``.. option:: opt`` of ``.. program:: <path>`` (docs/_ext writes those)."""
    return "cmdoption-" + re.sub(r"[^a-z0-9]+", "-", " ".join(path).lower() + "-" + opt.lower()).strip("-")


def cli_problems(site: Path) -> list[str]:
    """What the command-line page of the built ``site`` lacks: a command, an option or an argument."""
    path = site / "cli.html"
    if not path.is_file():
        return [f"no command-line page ({path.relative_to(site)})"]
    ids = set(re.findall(r'\bid="([^"]+)"', path.read_text(encoding="utf-8")))
    problems: list[str] = []
    root = typer.main.get_command(app)
    for cmd_path, cmd in commands(root):
        prog = " ".join(cmd_path)
        section = re.sub(r"[^a-z0-9]+", "-", prog.lower()).strip("-")
        if section not in ids:
            problems.append(f"{prog}: no section on cli.html")
        for param in cmd.params:
            if getattr(param, "hidden", False):
                continue
            if param.param_type_name == "argument":
                opts = [f"arg-{param.name}"]
            else:
                opts = [*param.opts, *param.secondary_opts]
            for opt in opts:
                if option_anchor(cmd_path, opt) not in ids:
                    problems.append(f"{prog}: {opt} is not on cli.html")
    return problems


def main(argv: list[str] | None = None) -> int:
    """Check the site at ``argv[0]`` (default ``docs/_build/html``); print the problems, 1 if any."""
    args = sys.argv[1:] if argv is None else argv
    site = Path(args[0] if args else Path(__file__).parent / "_build" / "html")
    if not (site / "index.html").is_file():
        print(f"no built site at {site}: python -m sphinx -W -b html docs docs/_build/html")
        return 1
    problems = api_problems(site) + cli_problems(site)
    for line in problems:
        print(line)
    print(
        f"{site}: {len(problems)} problem(s)"
        if problems
        else f"{site}: the API reference and the command line are complete"
    )
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
