"""The run's and the sweep's figures draw on the file-only Agg backend in a plain process, and
leave a backend the user's session has chosen (a notebook's inline one, or pyplot already
imported) as it is, so that the user's own plots still show after phs_blocks drew."""

from __future__ import annotations

import subprocess
import sys

import pytest

SCRIPT = """
import sys
import matplotlib
if sys.argv[1] == "chosen":
    matplotlib.use("svg")
    import matplotlib.pyplot
from phs_blocks import run_figures
from phs_blocks.sweeps import figures
assert figures.pyplot is run_figures.pyplot  # one choice of backend for both
run_figures.pyplot()
print(matplotlib.get_backend().lower())
"""


@pytest.mark.slow
@pytest.mark.parametrize("session, backend", [("plain", "agg"), ("chosen", "svg")])
def test_figures_keep_the_backend_a_session_chose(session, backend):
    done = subprocess.run([sys.executable, "-c", SCRIPT, session], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[-1] == backend
