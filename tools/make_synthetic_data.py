#!/usr/bin/env python3
"""Synthetic "measured" data for ``phs-blocks identify``; moved into the package.

Use ``phs-blocks synthesize`` (``phs-blocks synthesize --help``); in Python,
``from phs_blocks.identify.synthetic import synthetic_data, write_csv``. This script runs the
same command with the Python of the project's environment:

    .venv/bin/python tools/make_synthetic_data.py scenarios/paper-6-chambers-pulse.yaml -o measured.csv
"""

from __future__ import annotations

import sys

try:
    from phs_blocks.cli import main as _cli
    from phs_blocks.identify.synthetic import SyntheticData, synthetic_data, write_csv  # noqa: F401
except ModuleNotFoundError as err:  # the system Python, not the project's environment
    sys.exit(f"error: {err}; run this with the project's Python (.venv/bin/python), or use `phs-blocks synthesize`")


def main(argv: list[str] | None = None) -> int:
    """``phs-blocks synthesize ARGS``."""
    return _cli(["synthesize", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
