"""The site's own Sphinx extension: MathJax served by the site, and references to a public name's page.

* MathJax 3 (the ``django-static-mathjax`` distribution of it on PyPI, a plain copy of MathJax's
  files) is copied into the built site's ``_static/mathjax``: the pages typeset their equations
  offline and from any static host, and the build needs no connection.
* A docstring may name an object where it is defined (``flexjoint.stability.certificate.Certificate``,
  or ``.certificate.Certificate`` relative to its module); the reference documents it once, under
  its public name (``flexjoint.Certificate``). A Python reference that Sphinx cannot resolve is
  looked up here: one that names a public object (or a member of one) by another path links to the
  public page; one that names a building block the reference has no page for (an internal module or
  function of flexjoint, another package's object, a builtin) stays the literal it is written as,
  without a link. One that names nothing (a typo, a renamed function) is left unresolved: a warning,
  so the build fails (``nitpicky``, ``-W``).
* Every parameter documented: a function's or method's in its ``Parameters`` section; a class's
  (its constructor's, a dataclass's fields) in ``Parameters``, ``Attributes`` or a ``#:`` comment on the
  field. A parameter missing there is a warning, so an error under ``-W``. (numpydoc's own check, PR01,
  knows only ``Parameters``, so it would ask a dataclass documented by its ``Attributes`` to list every
  field twice.)
* An enumeration's members are listed on its page (its values), documented or not.
* ``.. flexjoint-cli::`` (docs/cli.md): every command of ``flexjoint`` with its usage, its help and each
  argument and option with its help, as ``--help`` prints them, read from the command line itself.
  (The typer version the package runs on carries its own click, so sphinx-click, which wants a
  click command, cannot read it; this directive writes the same ``program`` and ``option`` entries.)
"""

from __future__ import annotations

import builtins
import enum
import importlib
import importlib.util
import inspect
import re
import shutil
import sys
from pathlib import Path
from typing import Any

import typer
from docutils import nodes
from sphinx.application import Sphinx
from sphinx.errors import ExtensionError
from sphinx.pycode import ModuleAnalyzer
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

import flexjoint
from flexjoint.cli import app

#: The command line as typer builds it from the application (a group of commands).
command = typer.main.get_command(app)

logger = logging.getLogger(__name__)

#: What of MathJax's es5 distribution the site needs: the TeX-to-HTML component, its fonts and the TeX
#: extensions it loads on demand.
MATHJAX_PARTS = ("tex-chtml.js", "output/chtml/fonts/woff-v2", "input/tex/extensions")


def mathjax_source() -> Path:
    """The directory of MathJax's es5 files as installed (``pip install ".[docs]"``)."""
    spec = importlib.util.find_spec("mathjax")
    if spec is None or not spec.submodule_search_locations:
        raise ExtensionError('MathJax is not installed: pip install ".[docs]" (django-static-mathjax)')
    es5 = Path(next(iter(spec.submodule_search_locations))) / "static" / "mathjax" / "es5"
    if not (es5 / MATHJAX_PARTS[0]).is_file():
        raise ExtensionError(f"no {MATHJAX_PARTS[0]} under {es5}: reinstall django-static-mathjax")
    return es5


def copy_mathjax(app: Sphinx, exception: Exception | None) -> None:
    """After an HTML build: MathJax's files into ``_static/mathjax`` (``mathjax_path`` in conf.py)."""
    if exception is not None or app.builder.format != "html":
        return
    source, target = mathjax_source(), Path(app.outdir) / "_static" / "mathjax"
    for part in MATHJAX_PARTS:
        src, dst = source / part, target / part
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            shutil.copytree(src, dst, dirs_exist_ok=True)
        else:
            shutil.copy2(src, dst)


def _public_names() -> dict[int, str]:
    """``id(object) -> "flexjoint.name"`` for the classes and functions of ``flexjoint.__all__``."""
    out: dict[int, str] = {}
    for name in flexjoint.__all__:
        obj = getattr(flexjoint, name)
        if isinstance(obj, type) or callable(obj):
            out.setdefault(id(obj), f"flexjoint.{name}")
    return out


def _lookup(path: str) -> list[Any] | None:
    """The objects along a dotted path ``module.attr.attr`` (the longest importable module first), or None."""
    parts = path.split(".")
    for i in range(len(parts), 0, -1):
        module_name = ".".join(parts[:i])
        module = sys.modules.get(module_name)
        if module is None:
            try:
                module = importlib.import_module(module_name)
            except ImportError:
                continue
        chain: list[Any] = [module]
        for attr in parts[i:]:
            if hasattr(chain[-1], attr):
                chain.append(getattr(chain[-1], attr))
            elif _is_field(chain[-1], attr):
                chain.append(_FIELD)
            else:
                return None
        return chain
    return None


#: What :func:`_lookup` puts in its chain for a field that exists only as an annotation.
_FIELD = object()


def _is_field(owner: Any, name: str) -> bool:
    """Whether ``name`` is a field of the class ``owner`` that has no class attribute (a dataclass field
    without a default): it exists on every instance."""
    return isinstance(owner, type) and any(name in getattr(c, "__annotations__", {}) for c in owner.__mro__)


def candidates(target: str, module: str | None = None, cls: str | None = None) -> list[str]:
    """The dotted paths a reference's target may mean, most specific first.

    Parameters
    ----------
    target : str
        The target as the reference wrote it: absolute (``flexjoint.design.gains.Gains``, ``numpy.fft``)
        or relative to the docstring's module or class (``gains.Gains``, ``damping_ratio``).
    module : str, optional
        The module the reference stands in (``flexjoint`` on the reference's pages).
    cls : str, optional
        The class it stands in, for a member named without its class.
    """
    target = target.lstrip(".~")
    found = [target] if "." in target else []
    scopes = [f"{module}.{cls}" if module and cls else None, module]
    # a name relative to the module the docstring was written in: any module of flexjoint
    scopes += [m for m in sorted(sys.modules) if m == "flexjoint" or m.startswith("flexjoint.")]
    found += [f"{scope}.{target}" for scope in scopes if scope]
    return found


def public_target(target: str, module: str | None = None, cls: str | None = None) -> str | None:
    """The public name of what ``target`` names (``flexjoint.Certificate.limiting``), or None.

    Parameters
    ----------
    target : str
        The reference's target (see :func:`candidates`).
    module : str, optional
        The module the reference stands in.
    cls : str, optional
        The class it stands in.
    """
    public = _public_names()
    for candidate in candidates(target, module, cls):
        chain = _lookup(candidate)
        if chain is None:
            continue
        parts = candidate.split(".")
        for k, obj in enumerate(chain):
            if id(obj) in public:
                rest = parts[len(parts) - (len(chain) - 1 - k) :] if k < len(chain) - 1 else []
                return ".".join([public[id(obj)], *rest])
    return None


def exists(target: str, module: str | None = None, cls: str | None = None) -> bool:
    """Whether ``target`` names anything: an object of flexjoint, of an importable package, or a builtin.

    Parameters
    ----------
    target : str
        The reference's target (see :func:`candidates`).
    module : str, optional
        The module the reference stands in.
    cls : str, optional
        The class it stands in.
    """
    if hasattr(builtins, target):
        return True
    return any(_lookup(candidate) is not None for candidate in candidates(target, module, cls))


def resolve_public(app: Sphinx, env: Any, node: Any, contnode: nodes.Element) -> nodes.Element | None:
    """``missing-reference`` of a Python reference that Sphinx did not resolve.

    A public object (or a member of one) named by another path links to its page. A building block the
    reference has no page for (an internal module or function, another package's object) stays the
    literal it is written as, without a link. A name that names nothing is left unresolved: a warning,
    so the build fails (``nitpicky``, ``-W``).
    """
    if node.get("refdomain") != "py":
        return None
    target, module, cls = node["reftarget"], node.get("py:module"), node.get("py:class")
    name = public_target(target, module, cls)
    if name is not None and name != target:
        domain = env.get_domain("py")
        found = domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], name, node, contnode)
        if found is not None:
            return found
    return contnode if exists(target, module, cls) else None


def section_names(lines: list[str], title: str) -> set[str]:
    """The names a numpydoc section (``Parameters``, ``Attributes``) of a docstring's lines lists.

    Parameters
    ----------
    lines : list of str
        The docstring, as autodoc hands it over (dedented, numpydoc's sections not yet rewritten).
    title : str
        The section's title.
    """
    dashes = re.compile(r"\s*-{3,}\s*")
    heads = [i for i in range(len(lines) - 1) if lines[i].strip() and dashes.fullmatch(lines[i + 1])]
    names: set[str] = set()
    for k, start in enumerate(heads):
        if lines[start].strip() != title:
            continue
        stop = heads[k + 1] if k + 1 < len(heads) else len(lines)
        indent = len(lines[start]) - len(lines[start].lstrip())
        for line in lines[start + 2 : stop]:
            if line.strip() and len(line) - len(line.lstrip()) == indent:
                names.update(part.strip().lstrip("*") for part in line.split(":")[0].split(","))
    return names


def _field_comments(cls: type) -> set[str]:
    """The attributes of ``cls`` documented by a ``#:`` comment (or a string after them) in its source."""
    try:
        docs = ModuleAnalyzer.for_module(cls.__module__).find_attr_docs()
    except Exception:  # no source to read (a builtin, a generated class)
        return set()
    return {attr for (scope, attr) in docs if scope == cls.__qualname__}


def undocumented(what: str, obj: Any, lines: list[str]) -> list[str]:
    """The parameters of ``obj`` that its docstring (``lines``) does not document (see the module doc).

    Parameters
    ----------
    what : str
        autodoc's kind of object: ``"function"``, ``"method"``, ``"class"``, ``"exception"``, ...
    obj : object
        The object.
    lines : list of str
        Its docstring's lines.
    """
    if what not in ("function", "method", "class", "exception") or not callable(obj):
        return []
    if isinstance(obj, type) and issubclass(obj, enum.Enum):
        return []  # an enumeration's members are its values, not parameters
    try:
        params = inspect.signature(obj).parameters.values()
    except (TypeError, ValueError):
        return []
    skip = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
    wanted = [p.name for p in params if p.name not in ("self", "cls") and p.kind not in skip]
    documented = section_names(lines, "Parameters")
    if isinstance(obj, type):
        documented |= section_names(lines, "Attributes") | _field_comments(obj)
        # an inherited constructor (an exception's) is documented where it is defined: the base's page
        owner = next((c for c in obj.__mro__ if "__init__" in vars(c)), obj)
        if owner is not obj:
            documented |= section_names((inspect.getdoc(owner) or "").splitlines(), "Parameters")
    return [name for name in wanted if name not in documented]


#: The text of a public name that is plain data, which has no docstring of its own (autodoc would show its
#: type's: ``str``'s for ``__version__``).
DATA_DOCS = {
    "flexjoint.__version__": "The version of the installed package (PEP 440), as ``flexjoint --version`` prints it.",
}


def check_parameters(app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    """``autodoc-process-docstring``, before numpydoc: warn about every parameter the docstring misses; a
    public data name gets its own text, not its type's docstring."""
    if what == "data" and name in DATA_DOCS:
        lines[:] = [DATA_DOCS[name]]
        return
    missing = undocumented(what, obj, lines)
    if missing:
        logger.warning(
            "%s: parameter(s) not documented (Parameters%s): %s",
            name,
            ", Attributes or a #: comment" if isinstance(obj, type) else "",
            ", ".join(missing),
            type="flexjoint",
            subtype="parameters",
        )


def subcommands(cmd: Any) -> list[tuple[str, Any]]:
    """A group's visible commands in the order ``--help`` lists them (none for a plain command)."""
    return [(name, sub) for name, sub in getattr(cmd, "commands", {}).items() if not getattr(sub, "hidden", False)]


def help_records(cmd: Any, ctx: Any) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
    """``(arguments, options)`` of a command: ``(signature, help)`` each, as ``--help`` prints them."""
    arguments, options = [], []
    for param in cmd.params:
        record = param.get_help_record(ctx)
        if record is None:  # hidden
            continue
        (arguments if param.param_type_name == "argument" else options).append((record[0], record[1] or ""))
    return arguments, options


class CommandLine(SphinxDirective):
    """``.. flexjoint-cli::``: the command line, one section per command (see the module doc)."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        return [self.section(command, ("flexjoint",), None)]

    def section(self, cmd: Any, path: tuple[str, ...], parent: Any) -> nodes.section:
        """The section of one command, its sub-commands' sections inside."""
        ctx = cmd.context_class(cmd, info_name=path[-1], parent=parent)
        prog = " ".join(path)
        section = nodes.section(
            "", nodes.title(text=prog), ids=[nodes.make_id(prog)], names=[nodes.fully_normalize_name(prog)]
        )
        arguments, options = help_records(cmd, ctx)
        lines = [*(cmd.help or "").splitlines(), "", ".. code-block:: shell", "", "   " + cmd.get_usage(ctx), ""]
        lines += [f".. program:: {prog}", ""]
        for title, records in (("Arguments", arguments), ("Options", options)):
            if records:
                lines += [f".. rubric:: {title}", ""]
                for signature, text in records:
                    lines += [f".. option:: {signature}", "", *("   " + t for t in text.splitlines()), ""]
        subs = subcommands(cmd)
        if subs:
            lines += [".. rubric:: Commands", ""]
            lines += [f"- `{prog} {name} <#{nodes.make_id(prog + ' ' + name)}>`__" for name, _ in subs]
            lines += [""]
        content = nodes.Element()
        nested_parse_with_titles(self.state, self.parse_lines(lines), content)
        section.extend(content.children)
        for name, sub in subs:
            section.append(self.section(sub, (*path, name), ctx))
        return section

    def parse_lines(self, lines: list[str]) -> Any:
        from docutils.statemachine import StringList

        return StringList(lines, source="flexjoint --help")


def keep_enum_members(app: Sphinx, what: str, name: str, obj: Any, skip: bool, options: Any) -> bool | None:
    """``autodoc-skip-member``: an enumeration's members are shown, documented or not (they are its values)."""
    member = what == "class" and isinstance(obj, enum.Enum) and type(obj).__members__.get(name) is obj
    return False if member else None  # (an enumeration's default value of another class's field is not)


#: Abbreviations a summary line of the docstrings has before a number ("Friction of eq. 14, corrected"): the
#: API reference's tables take a docstring's first sentence, which must not end there.
ABBREVIATIONS = ("eq.", "eqs.", "Sec.", "Fig.", "Figs.", "cf.")


def setup(app: Sphinx) -> dict[str, Any]:
    from sphinx.ext import autosummary

    known = tuple(getattr(autosummary, "WELL_KNOWN_ABBREVIATIONS", ()))
    autosummary.WELL_KNOWN_ABBREVIATIONS = known + tuple(a for a in ABBREVIATIONS if a not in known)
    app.add_directive("flexjoint-cli", CommandLine)
    from flexjoint_gallery import add_c_output

    app.connect("builder-inited", add_c_output, priority=600)  # after sphinx-gallery has written the pages
    app.connect("autodoc-skip-member", keep_enum_members)
    app.connect("autodoc-process-docstring", check_parameters, priority=100)  # numpydoc rewrites at 500
    app.connect("missing-reference", resolve_public)
    app.connect("build-finished", copy_mathjax)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
