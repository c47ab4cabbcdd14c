"""The gallery's hooks (docs/conf.py, ``sphinx_gallery_conf``): where an example writes its figure, and
how the gallery finds it.

The examples draw their figures into a file named on their command line (``python examples/tracking.py
out.png``) and close them, as a script run from a terminal should. On the site each example is given
a fresh temporary file name (:func:`figure_argument`); after it has run, :func:`written_figures`
moves that file into the gallery's images and returns the reST that shows it. One directory per
example run: parallel-safe, and nothing is written next to the sources.
"""

from __future__ import annotations

import atexit
import shutil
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
