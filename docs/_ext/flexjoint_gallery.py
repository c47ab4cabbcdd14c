"""The gallery's hooks (docs/conf.py, ``sphinx_gallery_conf``): where an example writes its figure, how the
gallery finds it, and the C example run.

The examples draw their figures into a file named on their command line (``python examples/tracking.py
out.png``) and close them, as a script run from a terminal should. On the site each example is given
a fresh temporary file name (:func:`figure_argument`); after it has run, :func:`written_figures`
moves that file into the gallery's images and returns the reST that shows it. One directory per
example run: parallel-safe, and nothing is written next to the sources.

sphinx-gallery shows an example in another language without running it. The C example
(``examples/realtime_loop.c``) is run here as its comment says to build it: the test-bed's default design
exported (``flexjoint design``, ``flexjoint export-c``), the file compiled with the export's flags and
run; :func:`add_c_output` puts what it printed on its page, as the gallery does for a Python example.
"""

from __future__ import annotations

import atexit
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

from sphinx_gallery.scrapers import figure_rst

#: The figure file each example run was given, by the example's source file.
_FIGURES: dict[str, Path] = {}
#: This process's directory of those files, removed when it ends (an example that draws nothing leaves its own).
_ROOT = Path(tempfile.mkdtemp(prefix="flexjoint-gallery-"))
atexit.register(shutil.rmtree, _ROOT, True)


def figure_argument(gallery_conf: dict[str, Any], script_vars: dict[str, Any]) -> list[str]:
    """``sys.argv[1:]`` of an example on the site: a fresh file for its figure, ``<example>.png``.

    Parameters
    ----------
    gallery_conf : dict
        sphinx-gallery's configuration (unused).
    script_vars : dict
        The run's variables; ``src_file`` is the example's path.
    """
    src = Path(script_vars["src_file"])
    path = Path(tempfile.mkdtemp(prefix=f"{src.stem}-", dir=_ROOT)) / f"{src.stem}.png"
    _FIGURES[str(src)] = path
    return [str(path)]


def written_figures(block: Any, block_vars: dict[str, Any], gallery_conf: dict[str, Any]) -> str:
    """An image scraper: the figure the example wrote to its file, moved into the gallery's images.

    Parameters
    ----------
    block : tuple
        The code block that ran (unused).
    block_vars : dict
        The block's variables: ``src_file`` and ``image_path_iterator``.
    gallery_conf : dict
        sphinx-gallery's configuration; ``src_dir`` is the documentation's source directory.
    """
    path = _FIGURES.get(str(Path(block_vars["src_file"])))
    if path is None or not path.is_file():
        return ""
    image = Path(next(block_vars["image_path_iterator"]))
    image.parent.mkdir(parents=True, exist_ok=True)
    shutil.move(str(path), image)
    shutil.rmtree(path.parent, ignore_errors=True)
    del _FIGURES[str(Path(block_vars["src_file"]))]
    return figure_rst([image], gallery_conf["src_dir"])


#: The C examples run on the site, and the marker of their output on the page sphinx-gallery wrote.
C_EXAMPLES = ("realtime_loop.c",)
_MARK = ".. flexjoint-gallery: the output of the compiled example"


def c_example_output(source: Path) -> str:
    """What the C example ``source`` prints, exported, compiled and run as its comment says.

    Parameters
    ----------
    source : pathlib.Path
        The example's C file.
    """
    import flexjoint as fj
    from flexjoint._ccode import compiler
    from flexjoint.export.compiled import CFLAGS

    cc = compiler()
    if cc is None:
        return "(not run: no C compiler on this machine when the site was built)"
    robot = fj.load_model("testbed-45")
    with tempfile.TemporaryDirectory(prefix="flexjoint-c-example-") as tmp:
        rt, exe = Path(tmp) / "rt", Path(tmp) / "loop"
        fj.export_c(robot, fj.design(robot).gains, rt)
        cmd = [cc, *CFLAGS, f"-I{rt}", str(source), str(rt / "fj_controller.c"), "-o", str(exe), "-lm"]
        subprocess.run(cmd, check=True, capture_output=True, text=True)
        run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60, check=False)
    return run.stdout + (f"(exit code {run.returncode})\n" if run.returncode else "")


def add_c_output(app: Any) -> None:
    """``builder-inited``, after sphinx-gallery: each C example's output on its page (replaced on a rebuild).

    Parameters
    ----------
    app : sphinx.application.Sphinx
        The application; its ``sphinx_gallery_conf`` names the examples and the gallery directories.
    """
    conf = app.config.sphinx_gallery_conf
    examples = Path(app.srcdir) / conf["examples_dirs"]
    gallery = Path(app.srcdir) / conf["gallery_dirs"]
    for name in C_EXAMPLES:
        page = gallery / (Path(name).stem + ".rst")
        if not page.is_file():
            continue
        text = page.read_text(encoding="utf-8")
        if _MARK in text:
            text = text[: text.index(_MARK)] + text[text.index(_MARK + " (end)") + len(_MARK + " (end)") + 1 :]
        anchor = f".. _sphx_glr_download_{conf['gallery_dirs']}_{name.replace('/', '_')}:"
        output = c_example_output(examples / name)
        block = "\n".join(
            [_MARK, "", ".. rst-class:: sphx-glr-script-out", "", " .. code-block:: none", ""]
            + ["    " + line for line in output.splitlines()]
            + ["", _MARK + " (end)", ""]
        )
        page.write_text(text.replace(anchor, block + "\n" + anchor, 1), encoding="utf-8")
