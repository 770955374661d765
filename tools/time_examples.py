#!/usr/bin/env python3
"""How long the gallery's notebooks take: wall time and the kernel's CPU time, one run each.

    .venv/bin/python tools/time_examples.py [examples/NAME.py ...]

Executes each notebook as tests/test_examples.py does (jupytext + nbclient, a fresh kernel)
with one more cell that reads the kernel process's CPU time (``resource.getrusage``: user +
system, its threads and its finished child processes, such as a compiler, included). The CPU time is what a busy machine
does not inflate the way it inflates the wall time; the load average is printed beside them.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROBE = ("import resource, json\n"
         "_r = [resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]\n"
         "print('CPU' + json.dumps(sum(r.ru_utime + r.ru_stime for r in _r)))")


def main(argv: list[str]) -> int:
    import jupytext
    import nbclient
    import nbformat

    paths = [Path(a) for a in argv] or sorted((ROOT / "examples").glob("*.py"))
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    total_wall = total_cpu = 0.0
    for path in paths:
        notebook = jupytext.read(path)
        notebook.cells.append(nbformat.v4.new_code_cell(PROBE))
        started = time.perf_counter()
        with tempfile.TemporaryDirectory() as folder:
            nbclient.NotebookClient(notebook, timeout=900, kernel_name="python3",
                                    resources={"metadata": {"path": folder}}).execute()
        wall = time.perf_counter() - started
        text = "".join(o.get("text", "") for o in notebook.cells[-1].outputs)
        cpu = json.loads(text.split("CPU", 1)[1])
        total_wall += wall
        total_cpu += cpu
        print(f"{path.stem:<22} wall {wall:6.1f} s   kernel CPU {cpu:6.1f} s")
    print(f"{'all':<22} wall {total_wall:6.1f} s   kernel CPU {total_cpu:6.1f} s")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())} (2 cores)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
