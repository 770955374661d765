"""``python -m phs_blocks``: the ``phs-blocks`` command line (same commands, same exit statuses)."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
