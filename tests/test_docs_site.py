"""The built documentation site against the code (docs/check_site.py), and the gallery against examples/.

Reads ``docs/_build/html``; skips, saying how to build it, when the site is not built, and fails then
under ``FLEXJOINT_SITE_REQUIRED=1`` (CI runs these after building the site). The checks' parsers are
tested on HTML as Sphinx writes it, so that a check that finds nothing fails.
"""

from __future__ import annotations

import inspect
import os
import re
import shutil
from pathlib import Path

import pytest

from scripts import ROOT, load_script

check = load_script("docs/check_site.py")
SITE = ROOT / "docs" / "_build" / "html"
EXAMPLES = sorted(p for p in (ROOT / "examples").iterdir() if p.suffix in (".py", ".c"))


def built_site() -> Path:
    """The built site, or a skip (a failure under FLEXJOINT_SITE_REQUIRED) when it is not built."""
    if (SITE / "index.html").is_file():
        return SITE
    message = f"the documentation site is not built ({SITE}): python -m sphinx -W -b html docs docs/_build/html"
    if os.environ.get("FLEXJOINT_SITE_REQUIRED"):
        pytest.fail(message)
    pytest.skip(message)


def test_every_public_name_has_a_page_with_its_parameters() -> None:
    problems = check.api_problems(built_site())
    assert not problems, "\n".join(problems)


def test_every_command_and_option_is_on_the_command_line_page() -> None:
    problems = check.cli_problems(built_site())
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_the_gallery_shows_every_example_with_its_output_and_figure(path: Path) -> None:
    """Each example has its page with what it printed (the C one compiled and run with the exported test-bed,
    where the machine that built the site has a compiler), and one that draws (its ``main`` takes a figure
    path) the figure it drew."""
    page = built_site() / "auto_examples" / f"{path.stem}.html"
    assert page.is_file(), f"{path.name} has no gallery page"
    text = page.read_text(encoding="utf-8")
    assert path.stem in text
    assert re.search(r'class="[^"]*\bsphx-glr-script-out\b', text), f"{path.name}: no printed output on its page"
    if path.suffix != ".py":
        ran = "period 1500: non-finite measurement, zero command" in text
        assert ran or "not run: no C compiler" in text, f"{path.name}: neither its output nor why it did not run"
        return
    main = load_script(f"examples/{path.name}").main
    if "path" in inspect.signature(main).parameters:
        assert re.search(rf'<img[^>]+src="[^"]*sphx_glr_{path.stem}_001\.png"', text), f"{path.name}: no figure"
        assert (built_site() / "_images" / f"sphx_glr_{path.stem}_001.png").is_file()


def test_the_front_page_links_every_part() -> None:
    text = (built_site() / "index.html").read_text(encoding="utf-8")
    for target in ("getting-started.html", "guides.html", "cli.html", "api.html", "auto_examples/index.html"):
        assert f'href="{target}"' in text, target


# -- the checks themselves, on HTML as Sphinx and numpydoc write it -----------------------------------------

PAGE = """
<dl class="py function">
<dt class="sig sig-object py" id="flexjoint.f">
<span class="sig-name descname"><span class="pre">f</span></span></dt>
<dd><p>Summary.</p>
<dl class="field-list">
<dt class="field-odd">Parameters<span class="colon">:</span></dt>
<dd class="field-odd"><dl>
<dt><strong>robot</strong><span class="classifier">FlexibleJointRobot</span></dt>
<dd><p>The plant.</p>
</dd>
<dt><strong>a, b</strong><span class="classifier">float</span></dt>
<dd><p>Gains [N m/rad].</p>
</dd>
<dt><strong>empty</strong></dt>
<dd></dd>
</dl>
</dd>
<dt class="field-even">Returns<span class="colon">:</span></dt>
<dd class="field-even"><dl>
<dt><strong>out</strong><span class="classifier">float</span></dt>
<dd><p>Not a parameter.</p>
</dd>
</dl>
</dd>
</dl>
</dd></dl>
<dl class="py method">
<dt class="sig sig-object py" id="flexjoint.C.m">
<dd><p>No parameters.</p></dd></dl>
"""


def test_the_parsers_read_parameters_as_rendered() -> None:
    parts = check.sections(PAGE)
    assert list(parts) == ["flexjoint.f", "flexjoint.C.m"]
    listed = check.documented_parameters(parts["flexjoint.f"])
    assert listed == {"robot": "The plant.", "a": "Gains [N m/rad].", "b": "Gains [N m/rad].", "empty": ""}
    assert check.documented_parameters(parts["flexjoint.C.m"]) == {}


def test_the_api_check_names_what_is_missing(tmp_path: Path) -> None:
    """A copy of the built site with a parameter entry removed, a page removed: both named."""
    site = tmp_path / "html"
    shutil.copytree(built_site() / "api", site / "api")
    page = site / "api" / "flexjoint.certify.html"
    text = page.read_text(encoding="utf-8")
    cut, n = re.subn(r"<dt><strong>q_d</strong>.*?</dd>", "", text, count=1, flags=re.S)
    assert n == 1
    page.write_text(cut, encoding="utf-8")
    (site / "api" / "flexjoint.simulate.html").unlink()
    problems = check.api_problems(site)
    assert "flexjoint.certify: parameter 'q_d' is not in its page's Parameters list" in problems
    assert "flexjoint.simulate: no API page (api/flexjoint.simulate.html)" in problems
    assert len(problems) == 2, problems


def test_the_cli_check_names_what_is_missing(tmp_path: Path) -> None:
    text = (built_site() / "cli.html").read_text(encoding="utf-8")
    anchor = check.option_anchor(("flexjoint", "design"), "--poles")
    assert f'id="{anchor}"' in text
    (tmp_path / "cli.html").write_text(text.replace(f'id="{anchor}"', 'id="gone"'), encoding="utf-8")
    assert check.cli_problems(tmp_path) == ["flexjoint design: --poles is not on cli.html"]
    assert check.cli_problems(tmp_path / "none") == ["no command-line page (cli.html)"]


def test_option_anchors_as_sphinx_makes_them() -> None:
    assert check.option_anchor(("flexjoint", "design"), "--lqr-q") == "cmdoption-flexjoint-design-lqr-q"
    assert check.option_anchor(("flexjoint", "export-c"), "-o") == "cmdoption-flexjoint-export-c-o"
    assert check.option_anchor(("flexjoint", "show"), "arg-MODEL") == "cmdoption-flexjoint-show-arg-model"
