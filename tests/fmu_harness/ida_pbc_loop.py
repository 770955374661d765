"""Test harness: the IDA-PBC closed loop as an FMU pair in OSP libcosim, against the same loop in
process.

    python tests/fmu_harness/ida_pbc_loop.py [--scenario SCENARIO] [--out DIR] [--fmus DIR] [--t-end 3]
                                             [--system osp|ssp] [--json OUT.json]

Builds (in a separate process, ``phs-blocks fmu build`` and ``phs-blocks fmu build
--controller``) ``actuator.fmu`` and ``ida_pbc_controller.fmu`` from a scenario
with an ``ida_pbc`` controller section (default: the shipped paper-6-chambers-tip-control),
writes ``OspSystemStructure.xml`` (both simulators stepping at the controller's period; the
actuator's ``tip_deflection``, ``theta_i``, ``l_p_i``, ``i_L_i``, ``V_i`` and, for a shape
controller, ``x_i``, ``y_i`` to the controller, its voltages back) and the same system as an SSP 1.0 package ``closed_loop_ida_pbc.ssp`` (both FMUs
inside, the actuator's input nominal bound), runs one of them in libcosim (``--system``), runs the same loop in process with the co-simulation's
one-period delay (``simulate_closed_loop(..., delay=1)``), and prints the largest tip difference
relative to the largest reference. Writes ``fmu_loop.csv`` (time, reference, both tips, and
both voltages held over the period that ends at that time) in DIR.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
DEFAULT = ROOT / "phs_blocks" / "scenarios" / "paper-6-chambers-tip-control.yaml"


class Parser(argparse.ArgumentParser):
    """Bad arguments: one line on stderr, exit status 2."""

    def error(self, message: str) -> None:
        self.exit(2, f"{self.prog}: {message}\n")


def run_libcosim(structure: Path, t_end: float, period: float, watched: dict) -> dict[str, np.ndarray]:
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    from hosts import nanoseconds, slave_references

    log_output_level(CosimLogLevel.WARNING)
    if structure.suffix == ".ssp":
        execution = CosimExecution.from_ssp_file(str(structure))
    else:
        execution = CosimExecution.from_osp_config_file(str(structure))
    slaves = {name: execution.slave_index_from_instance_name(name) for name in ("actuator", "controller")}
    refs = {i: slave_references(execution, i) for i in slaves.values()}
    n = nanoseconds(t_end) // nanoseconds(period)
    observer = CosimObserver.create_time_series(buffer_size=n + 10)
    execution.add_observer(observer)
    for slave, name in watched.values():
        observer.start_time_series(slaves[slave], refs[slaves[slave]][name], CosimVariableType.REAL)
    if not execution.simulate_until(nanoseconds(t_end)):
        raise RuntimeError(f"libcosim stopped: {execution.status()}")
    out: dict[str, np.ndarray] = {}
    for column, (slave, name) in watched.items():
        times, _, values = observer.time_series_real_samples(slaves[slave], refs[slaves[slave]][name], 1, n)
        out[f"time_{column}"] = np.asarray(times, float) * 1e-9
        out[column] = np.asarray(values, float)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default=str(DEFAULT), help="scenario with an ida_pbc controller section")
    parser.add_argument("--out", default="results/fmu_ida_pbc_loop", help="output folder")
    parser.add_argument("--fmus", help="folder with actuator.fmu and ida_pbc_controller.fmu already built")
    parser.add_argument("--t-end", type=float, default=3.0, help="end time, s (default 3)")
    parser.add_argument("--system", choices=("osp", "ssp"), default="osp",
                        help="run the OspSystemStructure.xml (default) or the closed_loop_ida_pbc.ssp")
    parser.add_argument("--json", help="also write the comparison here")
    args = parser.parse_args(argv)
    if not Path(args.scenario).is_file():
        parser.error(f"--scenario {args.scenario}: no such file")
    if not (math.isfinite(args.t_end) and args.t_end > 0):
        parser.error(f"--t-end {args.t_end:g}: give a positive end time")
    sys.path.insert(0, str(ROOT))
    from hosts import write_osp_system_structure

    import phs_blocks as pb
    from phs_blocks.fmu.ssp import write_ssp
    from phs_blocks.scenario import simulate_closed_loop

    sc = pb.load_scenario(args.scenario)
    if sc.controller is None or sc.controller.kind != "ida_pbc":
        parser.error(f"--scenario {args.scenario}: no ida_pbc controller section")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    folder = Path(args.fmus) if args.fmus else out
    if not args.fmus:
        cli = [sys.executable, "-m", "phs_blocks.cli", "fmu", "build", args.scenario]
        # the actuator FMU a build makes (standalone: it takes the loop's u_H_nominal before
        # initialisation), the plant of a scenario with a controller section: --actuator
        for command in (cli + ["--actuator", "-o", str(out / "actuator.fmu")],
                        cli + ["--controller", "-o", str(out / "ida_pbc_controller.fmu")]):
            done = subprocess.run(command, capture_output=True, text=True)
            if done.returncode != 0:
                print(f"{parser.prog}: building the FMUs failed: {done.stderr.strip().splitlines()[-1]}",
                      file=sys.stderr)
                return 2
    spec = sc.controller
    law = json.loads(_law_json(folder / "ida_pbc_controller.fmu"))
    driven, numbers = law["inputs"], law["numbers"]
    connections = [("actuator", "tip_deflection", "controller", "tip_deflection")]
    connections += [("actuator", f"{kind}_{n}", "controller", f"{kind}_{n}")
                    for kind in ("theta", "l_p", "i_L", "V") + (("x", "y") if "shape" in law else ()) for n in numbers]
    connections += [("controller", name, "actuator", name) for name in driven]
    simulators = {"actuator": folder / "actuator.fmu", "controller": folder / "ida_pbc_controller.fmu"}
    values = {"actuator": {f"{name}_nominal": spec.u_max for name in driven}}
    structure = write_osp_system_structure(out / "OspSystemStructure.xml", simulators, connections,
                                           base_step=spec.period, initial_values=values)
    ssp = write_ssp(out / "closed_loop_ida_pbc.ssp", simulators, connections, parameters=values,
                    base_step=spec.period, stop_time=args.t_end, name="ida_pbc_tip_control")
    if args.system == "ssp":
        structure = ssp
    watched = {"tip": ("actuator", "tip_deflection"), "u": ("actuator", driven[0]),
               "reference": ("controller", "reference")}
    watched.update({f"u:{name}": ("actuator", name) for name in driven[1:]})
    start = time.perf_counter()
    fmu = run_libcosim(structure, args.t_end, spec.period, watched)
    wall = time.perf_counter() - start
    inproc = simulate_closed_loop(sc, t_end=args.t_end, delay=1)
    t = fmu["time_tip"]
    k = np.rint(t / spec.period).astype(int)
    inside = (k >= 1) & (k < inproc.time.size)
    y_in = inproc["tip_deflection"][k[inside]]
    u_in = inproc[driven[0]][k[inside] - 1]  # the observer sees the input of the step that ended at t
    scale = float(np.max(np.abs(inproc["reference"])))
    deviation = float(np.max(np.abs(fmu["tip"][inside] - y_in)) / scale)
    result = {"samples": int(inside.sum()), "relative_tip_difference": deviation, "reference_scale": scale,
              "max_voltage_difference": float(np.max(np.abs(fmu["u"][inside] - u_in))), "wall_time": wall,
              "tip_at_end": float(fmu["tip"][inside][-1]), "reference_at_end": float(inproc["reference"][-1])}
    # every driven voltage (a shape controller drives several)
    result["max_voltage_difference_all"] = max(
        float(np.max(np.abs(fmu["u" if name == driven[0] else f"u:{name}"][inside] - inproc[name][k[inside] - 1])))
        for name in driven)
    if "shape_error" in inproc.columns:
        result["shape_error_at_end"] = float(inproc["shape_error"][-1])
    print(f"IDA-PBC FMU pair in libcosim from {structure.name}, {args.t_end:g} s in {wall:.1f} s wall: the tip differs from the "
          f"in-process loop by at most {deviation:.2e} of the largest reference ({scale * 1e3:.3g} mm); voltages by "
          f"{result['max_voltage_difference']:.3g} V")
    with open(out / "fmu_loop.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time", "reference", "tip_fmu", "tip_in_process", "u_fmu", "u_in_process"])
        for row in zip(t[inside], inproc["reference"][k[inside]], fmu["tip"][inside], y_in, fmu["u"][inside], u_in):
            w.writerow([f"{v:.10g}" for v in row])
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1))
    return 0


def _law_json(fmu: Path) -> str:
    import zipfile

    with zipfile.ZipFile(fmu) as z:
        return z.read("resources/law.json").decode()


if __name__ == "__main__":
    sys.exit(main())
