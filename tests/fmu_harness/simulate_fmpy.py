"""Test harness: co-simulate a scenario's FMU in fmpy (``simulate_fmu``) and compare it with the
in-process run.

    python tests/fmu_harness/simulate_fmpy.py [SCENARIO] [--fmu FILE.fmu] [--step 0.01] [--t-end 10]
                                      [--out DIR] [--json OUT.json] [--no-plot]

Without ``--fmu`` the FMU of SCENARIO (default: the shipped paper scenario, a 1 kV pulse) is
built first, in a separate process. The FMU's inputs follow the scenario's signals (the pulse
jumps are fmpy input events); the in-process simulation runs the same scenario with its output
interval set to the communication step. Prints the largest difference of every shared column,
relative to its peak; writes ``DIR/fmu_results.csv`` and ``DIR/fmu_vs_in_process.png``.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", help="scenario YAML (default: the shipped paper scenario)")
    parser.add_argument("--fmu", help="an FMU of that scenario (default: build one)")
    parser.add_argument("--step", type=float, help="communication step, s (default: the output interval)")
    parser.add_argument("--t-end", type=float, help="end time, s (default: the scenario's)")
    parser.add_argument("--out", default="results/fmu_fmpy", help="output folder")
    parser.add_argument("--json", help="also write the comparison here")
    parser.add_argument("--no-plot", action="store_true")
    args = parser.parse_args(argv)

    import phs_blocks as pb
    from phs_blocks.scenario import shipped_scenario
    from hosts import build_in_subprocess, compare, run_fmpy

    scenario = pb.load_scenario(args.scenario or shipped_scenario())
    t_end = args.t_end or scenario.simulation.t_end
    step = args.step or scenario.simulation.output_interval
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        fmu = Path(args.fmu) if args.fmu else build_in_subprocess(args.scenario, Path(tmp) / "actuator.fmu")
        messages: list[str] = []
        start = time.perf_counter()
        columns = run_fmpy(fmu, scenario, t_end=t_end, step=step, logger=messages.append)
        fmu_wall = time.perf_counter() - start
    reference_scenario = scenario.replace(simulation=replace(scenario.simulation, t_end=t_end, output_interval=step))
    start = time.perf_counter()
    reference = reference_scenario.simulate()
    in_process_wall = time.perf_counter() - start
    differences = compare(columns["time"], columns, reference)

    print(f"scenario {scenario.name}: {t_end:g} s at {step:g} s communication steps")
    print(f"fmpy: {fmu_wall:.2f} s wall; in-process: {in_process_wall:.2f} s wall")
    for name, d in differences.items():
        print(f"  {name:<15} max |FMU - in-process| = {d['max_abs']:.3e}  ({d['relative']:.2e} of the peak "
              f"{d['peak']:.4g})")
    for m in messages:
        print("FMU log:", m)
    _write_csv(out / "fmu_results.csv", columns)
    if not args.no_plot:
        _plot(out / "fmu_vs_in_process.png", columns, reference)
    if args.json:
        Path(args.json).write_text(json.dumps({
            "scenario": scenario.name, "t_end": t_end, "step": step, "fmpy_wall_time": fmu_wall,
            "in_process_wall_time": in_process_wall, "differences": differences, "messages": messages,
            "samples": len(columns["time"]),
        }, indent=1))
    return 0


def _write_csv(path: Path, columns: dict[str, np.ndarray]) -> None:
    names = list(columns)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for row in zip(*(columns[n] for n in names)):
            w.writerow([f"{v:.10g}" for v in row])


def _plot(path: Path, columns: dict[str, np.ndarray], reference) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no plot")
        return
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    top.plot(reference.time, reference["tip_deflection"] * 1e3, lw=3, alpha=0.4, label="in-process")
    top.plot(columns["time"], columns["tip_deflection"] * 1e3, lw=1, label="FMU in fmpy")
    top.set_ylabel("tip deflection (mm)")
    top.legend()
    index = np.searchsorted(columns["time"], reference.time, side="right") - 1
    bottom.plot(reference.time, (columns["tip_deflection"][index] - reference["tip_deflection"]) * 1e3)
    bottom.set_ylabel("FMU - in-process (mm)")
    bottom.set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


if __name__ == "__main__":
    sys.exit(main())
