"""Test harness: co-simulate a scenario's FMU in OSP libcosim (libcosimpy) and compare it with the
in-process run.

    python tests/fmu_harness/libcosim.py [SCENARIO] [--fmu FILE.fmu] [--step 0.01] [--t-end 10]
                                 [--json OUT.json]

Without ``--fmu`` the FMU of SCENARIO (default: the shipped paper scenario, a 1 kV pulse) is
built first, in a separate process. libcosim's fixed-step master runs the FMU; the inputs are
set with its override manipulator at every jump of the scenario's (piecewise-constant) signals,
the outputs recorded by a time-series observer. Prints the largest difference of each recorded
output to the in-process simulation, relative to its peak.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

OUTPUTS = ("tip_deflection", "tip_velocity", "theta_6", "Q_1", "V_1", "H", "E_supplied", "E_dissipated")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", help="scenario YAML (default: the shipped paper scenario)")
    parser.add_argument("--fmu", help="an FMU of that scenario (default: build one)")
    parser.add_argument("--step", type=float, help="communication step, s (default: the output interval)")
    parser.add_argument("--t-end", type=float, help="end time, s (default: the scenario's)")
    parser.add_argument("--json", help="also write the comparison here")
    args = parser.parse_args(argv)

    import phs_blocks as pb
    from phs_blocks.scenario import shipped_scenario
    from hosts import build_in_subprocess, compare, run_libcosim

    scenario = pb.load_scenario(args.scenario or shipped_scenario())
    t_end = args.t_end or scenario.simulation.t_end
    step = args.step or scenario.simulation.output_interval
    with tempfile.TemporaryDirectory() as tmp:
        fmu = Path(args.fmu) if args.fmu else build_in_subprocess(args.scenario, Path(tmp) / "actuator.fmu")
        outputs = [name for name in OUTPUTS if name in _output_names(fmu)]
        start = time.perf_counter()
        columns = run_libcosim(fmu, scenario, t_end=t_end, step=step, outputs=outputs)
        wall = time.perf_counter() - start
    reference = scenario.replace(simulation=replace(scenario.simulation, t_end=t_end, output_interval=step)).simulate()
    differences = compare(columns["time"], columns, reference)
    print(f"scenario {scenario.name} in libcosim: {t_end:g} s at {step:g} s steps, {wall:.2f} s wall, "
          f"{len(columns['time'])} samples")
    for name, d in differences.items():
        print(f"  {name:<15} max |FMU - in-process| = {d['max_abs']:.3e}  ({d['relative']:.2e} of the peak "
              f"{d['peak']:.4g})")
    if args.json:
        Path(args.json).write_text(json.dumps({"scenario": scenario.name, "t_end": t_end, "step": step,
                                               "wall_time": wall, "samples": len(columns["time"]),
                                               "last_time": float(columns["time"][-1]),
                                               "differences": differences}, indent=1))
    return 0


def _output_names(fmu: Path) -> set[str]:
    from fmpy import read_model_description

    return {v.name for v in read_model_description(str(fmu)).modelVariables if v.causality == "output"}


if __name__ == "__main__":
    sys.exit(main())
