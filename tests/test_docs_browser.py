"""The built documentation site as a reader sees it: pages opened in a headless Chromium.

The front page and one API page (``flexjoint.double_diagonalize``, whose Notes have equations) are
rendered by a real browser: the page has the site's navigation, its equations are typeset by MathJax
(``mjx-container`` elements, no MathJax error) and a screenshot is not blank. The screenshots are kept
in ``docs/_build/screenshots``. Skips, saying why, without Chromium (Debian: ``apt-get install chromium``)
or without a built site; ``FLEXJOINT_SITE_REQUIRED=1`` (CI, after the build) makes a missing site a failure.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from scripts import ROOT

SITE = ROOT / "docs" / "_build" / "html"
SHOTS = ROOT / "docs" / "_build" / "screenshots"
BROWSERS = ("chromium", "chromium-browser", "google-chrome")


def browser() -> str:
    """The Chromium executable, or a skip that says how to get one."""
    for name in BROWSERS:
        found = shutil.which(name)
        if found:
            return found
    pytest.skip("no Chromium found (tried chromium, chromium-browser, google-chrome; Debian: apt-get install "
                "chromium): the built site is not checked in a browser")  # fmt: skip


def page(relative: str) -> Path:
    """A page of the built site, or a skip (a failure under FLEXJOINT_SITE_REQUIRED) when it is not built."""
    path = SITE / relative
    if not path.is_file():
        message = f"the documentation site is not built ({path} missing): python -m sphinx -W -b html docs {SITE}"
        if os.environ.get("FLEXJOINT_SITE_REQUIRED"):
            pytest.fail(message)
        pytest.skip(message)
    return path


def run_chromium(args: list[str], profile: Path) -> str:
    """Headless Chromium with its own profile; its standard output (``--dump-dom``: the DOM after the scripts)."""
    cmd = [browser(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run",
           "--hide-scrollbars", f"--user-data-dir={profile}", "--virtual-time-budget=15000", *args]  # fmt: skip
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180, check=True).stdout


def rendered(path: Path, tmp_path: Path) -> str:
    """The DOM of ``path`` once its scripts (MathJax) have run; a screenshot of it in SHOTS."""
    dom = run_chromium(["--dump-dom", path.as_uri()], tmp_path / "profile-dom")
    SHOTS.mkdir(parents=True, exist_ok=True)
    shot = SHOTS / f"{path.stem}.png"
    shot.unlink(missing_ok=True)
    run_chromium([f"--screenshot={shot}", "--window-size=1280,900", path.as_uri()], tmp_path / "profile-shot")
    assert shot.is_file(), f"Chromium wrote no screenshot of {path}"
    import matplotlib.image

    pixels = matplotlib.image.imread(shot)
    assert pixels.shape[:2] == (900, 1280) and float(np.std(pixels[..., :3])) > 0.05, f"{shot} looks blank"
    return dom


def typeset(dom: str) -> int:
    """How many equations MathJax typeset in a DOM (it fails the test on a MathJax error)."""
    # (the error element's name also appears in MathJax's own style sheet: look for the element)
    assert not re.search(r"<mjx-merror\b|data-mjx-error=", dom), "MathJax reported an error in the page"
    return len(re.findall(r"<mjx-container\b", dom))


def navigation(dom: str) -> list[str]:
    """The link texts of the site's top navigation bar."""
    m = re.search(r'<ul class="[^"]*\bnavbar-nav\b[^"]*">(.*?)</ul>', dom, re.S)
    assert m is not None, "the page has no navigation bar"
    return [
        re.sub(r"<[^>]+>", "", t).strip()
        for t in re.findall(r'<a class="nav-link[^"]*"[^>]*>(.*?)</a>', m.group(1), re.S)
    ]


def test_front_page_renders_with_its_navigation_and_typeset_equations(tmp_path: Path) -> None:
    dom = rendered(page("index.html"), tmp_path)
    assert navigation(dom)[:5] == ["Getting started", "Guides", "Command line", "API reference", "Examples"]
    assert typeset(dom) >= 3  # the plant's display equations and the inline symbols
    assert "M(q)" not in re.sub(r"<mjx-container.*?</mjx-container>", "", dom, flags=re.S), "raw TeX left on the page"


def test_an_api_page_renders_its_reference_and_equations(tmp_path: Path) -> None:
    dom = rendered(page("api/flexjoint.double_diagonalize.html"), tmp_path)
    assert "API reference" in navigation(dom)
    assert 'id="flexjoint.double_diagonalize"' in dom
    assert re.search(r"Parameters.*<strong>K</strong>.*<strong>M</strong>.*Returns.*Raises", dom, re.S)
    assert 'class="bd-sidebar-primary' in dom and "flexjoint.load_model" in dom  # the reference's side navigation
    assert typeset(dom) >= 4  # the Notes' equations


def test_the_checks_catch_what_they_look_for() -> None:
    """The helpers above on a DOM without navigation, with an untypeset or failed equation."""
    with pytest.raises(AssertionError, match="no navigation bar"):
        navigation("<html><body><p>no nav</p></body></html>")
    nav = '<ul class="bd-navbar-elements navbar-nav"><li><a class="nav-link" href="g.html">\n Guides\n</a></li></ul>'
    assert navigation(nav) == ["Guides"]
    assert typeset("<p>$$x$$</p>") == 0
    assert typeset("<mjx-container class='MathJax'></mjx-container><mjx-container>") == 2
    with pytest.raises(AssertionError, match="MathJax reported an error"):
        typeset('<mjx-container><mjx-merror data-mjx-error="Undefined control sequence"></mjx-merror></mjx-container>')
