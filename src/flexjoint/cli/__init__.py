"""The ``flexjoint`` command line: parses, calls the public API, prints or writes.

One module per command family, each a thin layer over the library (the decisions and the report
text are the library's: :func:`flexjoint.workflow.design`, :mod:`flexjoint.reports.text`,
:mod:`flexjoint.reports.actuators`, :mod:`flexjoint.identification.report`,
:mod:`flexjoint.robustness.summary`):

* :mod:`._common`: the application, the shared options and parsers, the error line, :func:`main`;
* :mod:`.model`: ``models``, ``show``, ``export-mjcf``;
* :mod:`.export`: ``export-c``;
* :mod:`.design`: ``design``, ``certify``;
* :mod:`.simulate`: ``simulate``, ``compare``;
* :mod:`.robustness`: ``robustness``;
* :mod:`.identify`: ``excite``, ``simulate-experiment``, ``identify``.

Errors reach the user as one line on stderr and exit code 2 (``--debug`` shows the traceback instead).
"""

from __future__ import annotations

from ._common import app, main

# the commands register on import, in the order `flexjoint --help` lists them
# isort: off
from . import model as model
from . import export as export
from . import design as design
from . import simulate as simulate
from . import robustness as robustness
from . import identify as identify

# isort: on

__all__ = ["app", "main"]
