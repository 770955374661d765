#!/usr/bin/env python3
"""Build the Reference-FMUs' ``fmusim`` of tag v0.0.39, the C importer of the FMU tests and crash
runs (the build itself is the test harness' tests/fmu_harness/fmusim.py; see its docstring).

    python tools/build_fmusim.py --source REFERENCE_FMUS    # a clone of modelica/Reference-FMUs
    python tools/build_fmusim.py --print                     # where the built fmusim is (or nothing)
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "fmu_harness"))

from fmusim import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
