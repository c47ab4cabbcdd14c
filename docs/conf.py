"""Sphinx configuration of the flexjoint documentation site.

Build it from the repository's root (README.md)::

    pip install ".[docs]" && python -m sphinx -W -b html docs docs/_build/html

``-W`` makes every warning an error: a broken cross-reference, a docstring numpydoc cannot
parse, a parameter missing from a docstring's ``Parameters`` section or an example that fails
stops the build. The pages: the guides (``docs/*.md``, MyST markdown, so that they read the
same on a repository browser), the command line (generated from the command line itself), the
API reference (one page per name of ``flexjoint.__all__``, from the docstrings) and the examples
gallery (``examples/``, run while the site is built).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

# The gallery runs the examples in this process: no display, and the long studies in their small
# configuration (each example's page says what it runs on the site).
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ["FLEXJOINT_EXAMPLE_QUICK"] = "1"

import flexjoint  # noqa: E402

project = "flexjoint"
author = "flexjoint developers"
copyright = "flexjoint developers"
release = flexjoint.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "flexjoint_docs",  # _ext/: MathJax from the site itself, references to public pages, the CLI page
]

root_doc = "index"
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
templates_path = ["_templates"]
exclude_patterns = ["_build", "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.c"]

# every cross-reference must resolve (links to other packages' objects are written as plain literals)
nitpicky = True

# -- the guides (MyST markdown) -----------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 3  # "simulation.md#tracking" links, as on a repository browser
myst_dmath_double_inline = True

# -- the API reference ---------------------------------------------------------------------------------
autosummary_generate = True
autodoc_typehints = "none"  # the docstrings state the types (numpydoc); the annotations name private modules
autodoc_member_order = "bysource"
numpydoc_show_class_members = False  # the class template lists the methods itself
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = True
# a parameter documented but not in the signature fails the build (PR02); one missing from its docstring is
# flexjoint_docs' check (_ext/), which counts a dataclass's Attributes and field comments as documentation
numpydoc_validation_checks = {"PR02"}

# -- the examples gallery ------------------------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"\.py$",  # run every Python example (the C one is shown, not run)
    "example_extensions": {".py", ".c"},
    "image_scrapers": ("matplotlib", "flexjoint_gallery.written_figures"),
    "reset_argv": "flexjoint_gallery.figure_argument",
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_memory": False,
    "capture_repr": (),
    "within_subsection_order": "FileNameSortKey",
    # "Examples using <name>" at the foot of each API page (the templates' minigallery)
    "doc_module": ("flexjoint",),
    "backreferences_dir": "api/backreferences",
}

# -- HTML ----------------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"flexjoint {release}"
html_theme_options = {
    "navbar_align": "left",
    "show_toc_level": 2,
    "header_links_before_dropdown": 6,
    "navigation_with_keys": False,
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version", "theme-version"],
}
html_show_sourcelink = False
html_copy_source = False
# MathJax 3 from the site's own _static/mathjax (copied there by flexjoint_docs), so that the pages typeset
# their equations without a connection
mathjax_path = "mathjax/tex-chtml.js"
