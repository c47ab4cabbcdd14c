"""The documentation site's Sphinx extension (docs/_ext/flexjoint_docs.py): the parameter check and the
resolution of references. Needs Sphinx (``pip install ".[docs]"``); skips, saying so, without it."""

from __future__ import annotations

import inspect
import sys
from dataclasses import dataclass

import pytest

from scripts import ROOT

pytest.importorskip("sphinx", reason='Sphinx is not installed (pip install ".[docs]"): the extension is not tested')
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
import flexjoint_docs as ext


def lines(func: object) -> list[str]:
    return (inspect.getdoc(func) or "").splitlines()


def _two(a: float, b: float, *args: float, **kwargs: float) -> None:
    """Two values.

    Parameters
    ----------
    a : float
        The first [m]; this line names ``b``
        b
        (an indented line is description).
    """


@dataclass
class _Record:
    """A record.

    Attributes
    ----------
    x : float
        [s].
    """

    x: float
    #: [m], documented by its comment.
    y: float
    z: float


def test_a_missing_parameter_is_named() -> None:
    assert ext.undocumented("function", _two, lines(_two)) == ["b"]
    assert ext.section_names(lines(_two), "Parameters") == {"a"}
    assert ext.section_names(lines(_two), "Returns") == set()


def test_a_class_counts_its_attributes_and_field_comments() -> None:
    assert ext.undocumented("class", _Record, lines(_Record)) == ["z"]


def test_an_exception_inherits_its_constructors_parameters() -> None:
    import flexjoint as fj

    assert ext.undocumented("exception", fj.ShapeError, lines(fj.ShapeError)) == []
    assert ext.undocumented("class", fj.Compensation, lines(fj.Compensation)) == []  # an enumeration


def test_references_by_another_path_reach_the_public_page() -> None:
    assert ext.public_target("flexjoint.stability.certificate.Certificate.limiting") == "flexjoint.Certificate.limiting"
    assert ext.public_target("certified.certified_design") == "flexjoint.certified_design"
    assert ext.public_target("flexjoint.stability.linear.least_damped") is None  # no page: a building block
    assert ext.exists("flexjoint.stability.linear.least_damped") and ext.exists("numpy.fft")
    assert ext.exists("ValueError")  # a builtin
    assert ext.exists("damping_ratio", "flexjoint", "Comparison")
    assert ext.exists("speed_factor", "flexjoint", "CertifiedDesign")  # a dataclass field without a default
    assert not ext.exists("flexjoint.stability.no_such_function")
    assert not ext.exists("no_such_name_anywhere")


def test_plain_data_gets_its_own_text() -> None:
    lines = ["str(object='') -> str", "Create a new string object from the given object."]
    ext.check_parameters(None, "data", "flexjoint.__version__", "0.2.0", None, lines)  # type: ignore[arg-type]
    assert lines == [ext.DATA_DOCS["flexjoint.__version__"]] and "version" in lines[0]


class _App:
    """What the extension's setup calls on Sphinx's application, recorded."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, str]] = []

    def connect(self, event: str, handler: object, priority: int = 500) -> None:
        self.calls.append(("connect", event))

    def add_directive(self, name: str, cls: object) -> None:
        self.calls.append(("directive", name))


def test_setup_connects_its_handlers_and_keeps_summaries_whole_at_eq() -> None:
    from sphinx.ext import autosummary

    app = _App()
    assert ext.setup(app)["parallel_read_safe"]  # type: ignore[arg-type]
    assert ("directive", "flexjoint-cli") in app.calls
    for event in ("autodoc-process-docstring", "missing-reference", "build-finished", "autodoc-skip-member"):
        assert ("connect", event) in app.calls, event
    assert {"eq.", "Sec.", "Fig.", "e.g."} <= set(autosummary.WELL_KNOWN_ABBREVIATIONS)


def test_the_c_example_says_why_it_did_not_run_without_a_compiler(monkeypatch: pytest.MonkeyPatch) -> None:
    import flexjoint_gallery

    monkeypatch.setenv("CC", "no-such-compiler-here")
    out = flexjoint_gallery.c_example_output(ROOT / "examples" / "realtime_loop.c")
    assert out == "(not run: no C compiler on this machine when the site was built)"
