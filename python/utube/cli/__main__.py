"""``python -m utube.cli``: the command line, as ``utube`` and ``python -m utube``."""

import sys

from utube.cli import main

sys.exit(main())
