#!/usr/bin/env python3
"""Where a step of the paper run goes: evaluation (kernels and the linear parts), Jacobian, LU
factorisations, linear solves, and the rest (the integrator's own work, Python overhead).

numpy path: cProfile of one run, grouped by function. Compiled path: instruction counts of the
same run under valgrind's callgrind (repeatable on a busy machine), grouped the same way; needs
valgrind on the PATH. Shares are of the run's total; per-step figures divide by the steps.

Usage: python tools/profile_step.py [--engine numpy|compiled|both]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "paper-6-chambers-pulse.yaml"

RUN = f"""
import phs_blocks as pb
from phs_blocks.simulate import SolverSettings, simulate_system
sc = pb.load_scenario({str(SCENARIO)!r})
system = sc.build()
signals = sc.input_signals(system)
simulate_system(system, signals, 1.0, 0.01, SolverSettings(rtol=1e-6, stages=7, engine=ENGINE))
traj = simulate_system(system, signals, 10.0, 0.01, SolverSettings(rtol=1e-6, stages=7, engine=ENGINE))
print("STEPS", traj.stats["steps"], traj.stats["wall_time"])
"""

#: the functions of each group (they do not call each other)
NUMPY_GROUPS = {
    "evaluation (kernels, linear parts)": ("integrator.py", "fun"),
    "Jacobian": ("integrator.py", "jac"),
    "LU factorisations": ("radau.py", "_factor"),
    "linear solves": ("radau.py", "_solve"),
}
COMPILED_GROUPS = {
    "evaluation (kernels, linear parts)": ("PlanProblem_fun",),
    "Jacobian": ("PlanProblem_jac",),
    "LU factorisations": ("_factorise", "_factor_mass"),
    "linear solves": ("_solve_real", "_solve_pair", "_solve_mass"),
}


def numpy_profile() -> None:
    sc_globals: dict = {"ENGINE": "numpy"}
    setup, run = RUN.split("traj = ")
    exec(setup, sc_globals)
    prof = cProfile.Profile()
    prof.enable()
    exec("traj = " + run.split("\n")[0], sc_globals)
    prof.disable()
    stats = pstats.Stats(prof).stats
    total = sc_globals["traj"].stats["wall_time"]
    shares = {group: sum(v[3] for (file, _, name), v in stats.items() if file.endswith(f) and name == fn)
              for group, (f, fn) in NUMPY_GROUPS.items()}
    report("numpy path (cProfile, wall time of the 10 s run)", shares, total, "s",
           sc_globals["traj"].stats["steps"])


def compiled_profile() -> None:
    if shutil.which("valgrind") is None:
        print("compiled path: valgrind not found, no instruction counts")
        return
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "run.py"
        script.write_text(RUN.replace("ENGINE", '"compiled"'))
        out = Path(tmp) / "cg.out"
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", "--collect-atstart=no",
                        "--toggle-collect=*RadauCore_5run*", sys.executable, str(script)],
                       check=True, capture_output=True)
        text = subprocess.run(["callgrind_annotate", "--inclusive=yes", str(out)], check=True,
                              capture_output=True, text=True).stdout
    inclusive = {}
    for line in text.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].replace(",", "").isdigit():
            inclusive.setdefault(parts[-2] if parts[-1].startswith("[") else parts[-1], int(parts[0].replace(",", "")))
    total = max(inclusive.values())
    shares = {group: sum(v for name, v in inclusive.items() if any(n in name for n in names))
              for group, names in COMPILED_GROUPS.items()}
    # the wall time of the same run outside valgrind, shared out by instructions (an estimate)
    plain = subprocess.run([sys.executable, "-c", RUN.replace("ENGINE", '"compiled"')], check=True,
                           capture_output=True, text=True).stdout.split()
    steps, wall = int(plain[-2]), float(plain[-1])
    report(f"compiled path (callgrind instruction shares; wall time {wall * 1e3:.1f} ms, shared out by them)",
           {k: v / total * wall for k, v in shares.items()}, wall, "s", steps)


def report(title: str, shares: dict, total: float, unit: str, steps: int | None = None) -> None:
    print(title)
    rest = total - sum(shares.values())
    for group, value in [*shares.items(), ("the rest (integrator, Python)", rest)]:
        per_step = f"   {1e6 * value / steps:7.1f} us/step" if steps else ""
        print(f"  {group:<38} {100 * value / total:5.1f} %{per_step}")
    print(f"  total {total:.4g} {unit}" + (f" over {steps} steps" if steps else ""))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engine", choices=["numpy", "compiled", "both"], default="both")
    args = parser.parse_args()
    if args.engine in ("numpy", "both"):
        numpy_profile()
    if args.engine in ("compiled", "both"):
        compiled_profile()


if __name__ == "__main__":
    main()
