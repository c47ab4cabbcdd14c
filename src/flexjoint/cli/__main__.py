"""``python -m flexjoint.cli``: the ``flexjoint`` command line."""

import sys

from . import main

sys.exit(main())
