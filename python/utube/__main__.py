"""``python -m utube``: the command line (utube.cli)."""

import sys

from utube.cli import main

sys.exit(main())
