#!/usr/bin/env python3
"""Where a step of the paper run goes in the C engine: block kernels, the evaluation's linear parts
and Jacobian program, LU factorisations, linear solves, and the rest (Newton, error control,
dense output).

Instruction counts under valgrind's callgrind (repeatable on a busy machine, unlike seconds):
the run's integrators (started and stepped by phs_run) inclusive, split by the engine's functions. Kernels are what the evaluation
(phs_point) calls through its kernel pointers; LU and solves are the band routines of band.c.
Needs valgrind on the PATH. Shares are of that total; per step divides by the accepted steps.

Usage: python tools/profile_step.py [--scenario NAME] [--t-end 10]
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

RUN = """
import sys
import phs_blocks as pb
from phs_blocks.scenario.shipped import shipped_scenario
from phs_blocks.simulate import simulate_system
sc = pb.load_scenario(shipped_scenario(sys.argv[1]))
system = sc.build()
traj = simulate_system(system, sc.input_signals(system), float(sys.argv[2]), sc.simulation.output_interval,
                       sc.simulation.solver())
print("STEPS", traj.stats["steps"], traj.stats["f_evals"], traj.stats["factorisations"])
"""


def costs(out: Path) -> tuple[dict[str, int], dict[str, int]]:
    """``(exclusive, inclusive)`` instruction counts by function name of a callgrind output."""
    tables = []
    for inclusive in ("no", "yes"):
        text = subprocess.run(["callgrind_annotate", f"--inclusive={inclusive}", "--threshold=100", str(out)],
                              capture_output=True, text=True, check=True).stdout
        table: dict[str, int] = {}
        for line in text.splitlines():
            m = re.match(r"\s*([\d,]+)\s+\([^)]*\)\s+\S*:([\w.]+)\s", line + " ")
            if m:
                table[m.group(2)] = table.get(m.group(2), 0) + int(m.group(1).replace(",", ""))
        tables.append(table)
    return tables[0], tables[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper-6-chambers-pulse")
    parser.add_argument("--t-end", type=float, default=10.0)
    args = parser.parse_args()
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        print("valgrind (callgrind) is needed: apt install valgrind", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        done = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, "-c",
                               RUN, args.scenario, str(args.t_end)], capture_output=True, text=True)
        if done.returncode != 0:
            print(done.stderr[-2000:], file=sys.stderr)
            return 1
        steps, f_evals, factorisations = map(int, done.stdout.split("STEPS")[1].split())
        exclusive, inclusive = costs(out)
    # the run's integrators: their starts (the first evaluation, the starting step) and their steps
    # (callgrind does not see phs_run itself, entered from libffi)
    total = inclusive.get("phs_integrator_run", 0) + inclusive.get("phs_integrator_start", 0)
    if not total:
        print("the engine's integrators do not appear in the profile", file=sys.stderr)
        return 1
    kernels = inclusive.get("phs_point", 0) - exclusive.get("phs_point", 0)
    evaluation = exclusive.get("phs_point", 0) + sum(exclusive.get(f, 0) for f in ("plan_fun", "plan_jac", "gather")) \
        + inclusive.get("phs_plan_inputs", 0)
    lu = inclusive.get("phs_band_factor", 0) + inclusive.get("phs_band_factor_c", 0)
    solves = inclusive.get("phs_band_solve", 0) + inclusive.get("phs_band_solve_c", 0)
    rest = total - kernels - evaluation - lu - solves
    print(f"{args.scenario}, {args.t_end:g} s: {steps} steps, {f_evals} evaluations, {factorisations} "
          f"factorisations; {total / steps / 1e3:,.0f} thousand instructions a step")
    for name, value in (("block kernels", kernels), ("evaluation (linear parts, Jacobian program)", evaluation),
                        ("LU factorisations", lu), ("linear solves", solves),
                        ("the rest (Newton, error control, dense output)", rest)):
        print(f"  {name:<48} {100 * value / total:5.1f} %   {value / steps / 1e3:8,.1f} k instructions a step")
    return 0


if __name__ == "__main__":
    sys.exit(main())
