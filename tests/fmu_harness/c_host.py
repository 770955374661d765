"""Test harness: run an actuator FMU from a C program (a host that is not Python) and compare
it with the in-process simulation.

    python tests/fmu_harness/c_host.py FILE.fmu [--t-end 1.5] [--runs N] [--json OUT.json]

Compiles ``c_host/fmu_host.c`` (``fmu_host3.c`` for an FMI 3.0 FMU), runs it on the FMU (u_H = 1 kV from 0.5 s on) with
``N`` instantiations one after the other in one process, and compares each run's tip
deflection with the in-process simulation of the same input. The C host unloads the binary
and returns from ``main``: the exit status shows a crash at unload.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
STEP, T_ON, VALUE = 0.01, 0.5, 1000.0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("fmu")
    parser.add_argument("--t-end", type=float, default=1.5)
    parser.add_argument("--runs", type=int, default=1, help="instantiations in the one process")
    parser.add_argument("--json", help="also write the comparison here")
    args = parser.parse_args(argv)
    from fmpy import extract

    import phs_blocks as pb
    from hosts import compile_c_host, run_c_host
    from phs_blocks.scenario.yaml_io import load_yaml_text
    from phs_blocks.simulate import Pulse

    with tempfile.TemporaryDirectory() as tmp:
        unzipdir = Path(extract(args.fmu, unzipdir=Path(tmp) / "fmu"))
        fmi3 = 'fmiVersion="3.0"' in (unzipdir / "modelDescription.xml").read_text()
        source = "fmu_host3.c" if fmi3 else "fmu_host.c"
        host = compile_c_host(HERE / "c_host" / source, Path(tmp) / "fmu_host")
        done = run_c_host(host, unzipdir, value=VALUE, t_on=T_ON, t_end=args.t_end, step=STEP, runs=args.runs)
        scenario = pb.Scenario.from_dict(load_yaml_text((unzipdir / "resources" / "scenario.yaml").read_text()))
    rows = np.array([[float(v) for v in line.split()] for line in done.stdout.splitlines()]).reshape(-1, 3)
    scenario = scenario.replace(inputs=(("u_H", Pulse(VALUE, T_ON, 1e9)),),
                                simulation=replace(scenario.simulation, t_end=args.t_end, output_interval=STEP))
    ref = scenario.simulate()["tip_deflection"][1:]
    peak = float(np.max(np.abs(ref)))
    diffs = [float(np.max(np.abs(rows[rows[:, 0] == k, 2] - ref))) if np.sum(rows[:, 0] == k) == ref.size
             else None for k in range(args.runs)]
    print(f"C host: exit status {done.returncode}, {len(rows)} steps in {args.runs} runs; tip deflection vs "
          f"in-process: max |diff| {diffs} m, peak {peak * 1e3:.4f} mm")
    if done.stderr:
        print(done.stderr[-2000:], file=sys.stderr)
    if args.json:
        Path(args.json).write_text(json.dumps({"returncode": done.returncode, "steps": len(rows), "runs": args.runs,
                                               "max_abs_differences": diffs, "peak": peak,
                                               "stderr": done.stderr[-2000:]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
