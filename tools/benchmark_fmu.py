"""Benchmark: the paper scenario as an FMU in fmpy against the in-process simulation, one run.

    python tools/benchmark_fmu.py [--step 0.001] [--repeat 3] [--json OUT.json] [--standalone-only]

Builds the FMU of the shipped paper scenario (10 s, 1 kV pulse) in a separate process, then
times, in this process, each the best of ``--repeat`` runs:

* the in-process simulation of the same scenario with its output interval set to the
  communication step (``Scenario.simulate``);
* the FMU in fmpy's ``simulate_fmu`` at that communication step, recording ``tip_deflection``
  (what a controller reads), and recording every output (37 of them; the voltages, currents and
  energies need a system evaluation at each step);
* the same, the master setting no input: the FMU follows its scenario's own signals
  (``use_scenario_inputs``, as ``fmpy simulate actuator.fmu`` runs it), so fmpy's input
  interpolation (about a third of the time above) drops out;
* the bare loop: fmpy's ``FMU2Slave`` instantiated once, then ``doStep`` and one ``getReal`` of
  the tip per communication step, nothing recorded (what a master's own loop costs at least).

Prints wall times, real-time factors (simulated time / wall time) and the ratio of each FMU run
to the in-process one. Timings are of this machine now: the load average is printed with them.

Then the standalone FMU (the C engine inside, no Python) beside the Python-hosted one, the input
fed by the master at every step: in the Reference-FMUs' ``fmusim`` 0.0.39 (``--input-file``,
process start and unzipping included; its real-time factor must be 300x at least), and in the
same fmpy ``FMU2Slave`` loop (``setReal`` of ``u_H``, ``doStep``, ``getReal`` of the tip) over the
standalone FMU, the Python-hosted one and a trivial C FMU built beside them (the Reference-FMUs'
``Feedthrough``: fmpy's own floor; the standalone FMU must be within 1.5x of it). fmusim and the
Reference-FMUs come from ``tools/build_fmusim.py`` (``--reference-fmus``, else
``$PHS_BLOCKS_REFERENCE_FMUS``); without them those cases are left out, said so.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "fmu_harness"))  # the FMU hosts
from timing import best_of  # noqa: E402


class Parser(argparse.ArgumentParser):
    """Bad arguments: one line on stderr, exit status 2."""

    def error(self, message: str) -> None:
        self.exit(2, f"{self.prog}: {message}\n")


def main(argv: list[str] | None = None) -> int:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--step", type=float, default=1e-3, help="communication step, s (default 1 ms)")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each case; the best counts")
    parser.add_argument("--json", help="also write the figures here")
    parser.add_argument("--standalone-only", action="store_true",
                        help="only the standalone FMU's cases (fmusim, fmpy's loop beside the Python-hosted FMU and "
                             "the trivial C FMU), not the Python-hosted FMU's against in-process")
    parser.add_argument("--reference-fmus", help="a clone or git directory of modelica/Reference-FMUs (fmusim and "
                        "the trivial FMU; default: $PHS_BLOCKS_REFERENCE_FMUS)")
    args = parser.parse_args(argv)
    if not 0 < args.step <= 1:
        parser.error(f"--step {args.step:g}: give a communication step in (0, 1] s")
    if args.repeat < 1:
        parser.error(f"--repeat {args.repeat}: give at least 1")

    import phs_blocks as pb
    from phs_blocks.scenario import shipped_scenario
    from fmpy import simulate_fmu

    from hosts import build_in_subprocess, run_fmpy

    scenario = pb.load_scenario(shipped_scenario())
    t_end = scenario.simulation.t_end
    if args.standalone_only:
        load_before = os.getloadavg()
        print(f"paper scenario, {t_end:g} s simulated, {args.step * 1e3:g} ms communication steps; best of "
              f"{args.repeat}; {os.cpu_count()} cores, load average {load_before[0]:.2f} before")
        standalone = standalone_cases(scenario, args.step, args.repeat, args.reference_fmus)
        print(f"load average {os.getloadavg()[0]:.2f} after")
        if args.json:
            Path(args.json).write_text(json.dumps({"step": args.step, "t_end": t_end, "repeat": args.repeat,
                                                   "load_average": [load_before[0], os.getloadavg()[0]],
                                                   "standalone": standalone}, indent=1))
        return 0
    reference = scenario.replace(simulation=replace(scenario.simulation, output_interval=args.step))
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        fmu = build_in_subprocess(None, Path(tmp) / "paper.fmu", kind="python")
        run_fmpy(fmu, scenario, t_end=0.1, step=args.step, outputs=["tip_deflection"])  # warm up
        cases = {
            "in_process": best_of(args.repeat, reference.simulate),
            "fmpy_tip_deflection": best_of(args.repeat, lambda: run_fmpy(
                fmu, scenario, step=args.step, outputs=["tip_deflection"])),
            "fmpy_all_outputs": best_of(args.repeat, lambda: run_fmpy(fmu, scenario, step=args.step)),
            "fmpy_own_inputs": best_of(args.repeat, lambda: simulate_fmu(
                str(fmu), start_time=0.0, stop_time=t_end, output_interval=args.step, output=["tip_deflection"])),
            "bare_loop": bare_loop(fmu, t_end, args.step, args.repeat),
        }
    load_after = os.getloadavg()
    steps = round(t_end / args.step)
    print(f"paper scenario, {t_end:g} s simulated, {args.step * 1e3:g} ms communication steps ({steps} steps); "
          f"best of {args.repeat}; {os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
          f"load average {load_before[0]:.2f} before, {load_after[0]:.2f} after")
    print(f"{'case':<34}{'wall (s)':>10}{'real-time factor':>18}{'ratio to in-process':>22}")
    labels = {"in_process": "in-process Scenario.simulate",
              "fmpy_tip_deflection": "FMU in fmpy, tip_deflection",
              "fmpy_all_outputs": "FMU in fmpy, all 37 outputs",
              "fmpy_own_inputs": "FMU in fmpy, tip, its own inputs",
              "bare_loop": "FMU2Slave doStep loop, tip only"}
    figures = {}
    for name, wall in cases.items():
        figures[name] = {"wall_time": wall, "real_time_factor": t_end / wall, "ratio_to_in_process": wall / cases["in_process"]}
        print(f"{labels[name]:<34}{wall:>10.3f}{t_end / wall:>17.1f}x{wall / cases['in_process']:>21.2f}x")
    standalone = standalone_cases(scenario, args.step, args.repeat, args.reference_fmus)
    if args.json:
        Path(args.json).write_text(json.dumps({"step": args.step, "t_end": t_end, "repeat": args.repeat,
                                               "load_average": [load_before[0], load_after[0]],
                                               "cases": figures, "standalone": standalone}, indent=1))
    return 0


def standalone_cases(scenario, step: float, repeat: int, reference_fmus: str | None) -> dict:
    """The standalone FMU in fmusim and in fmpy's loop, beside the Python-hosted FMU and fmpy's
    floor (a trivial C FMU), the input fed by the master; prints the table and the ratios."""
    import subprocess

    from fmusim import build_reference_fmu, find_fmusim

    t_end = scenario.simulation.t_end
    steps = round(t_end / step)
    source = reference_fmus or os.environ.get("PHS_BLOCKS_REFERENCE_FMUS")
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        fmus = {}
        for kind in ("standalone", "python"):
            fmus[kind] = folder / f"{kind}.fmu"
            subprocess.run([sys.executable, "-m", "phs_blocks.cli", "fmu", "build", f"--{kind}", "-o",
                            str(fmus[kind])], check=True, capture_output=True)
        inputs = folder / "inputs.csv"  # the pulse as fmusim reads a piecewise-constant input: its jumps
        pulse = scenario.signals["u_H"]
        rows = [(0.0, pulse.at(0.0))]
        for t in sorted(pulse.breakpoints(t_end)):
            rows += [(t, pulse.at(t, left=True)), (t, pulse.at(t))]
        rows.append((t_end, pulse.at(t_end)))
        inputs.write_text("time,u_H\n" + "".join(f"{t!r},{v!r}\n" for t, v in rows))
        fmusim = find_fmusim()
        if fmusim is not None:
            import resource

            cpu = []

            def run_fmusim():
                before = resource.getrusage(resource.RUSAGE_CHILDREN)
                subprocess.run([str(fmusim), "--interface-type", "cs", "--output-interval", repr(step),
                                "--stop-time", repr(t_end), "--input-file", str(inputs), "--output-variable",
                                "tip_deflection", "--output-file", str(folder / "fmusim.csv"),
                                str(fmus["standalone"])], check=True, capture_output=True)
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
            out["fmusim_standalone"] = best_of(repeat, run_fmusim)
            out["fmusim_standalone_cpu"] = min(cpu)
        else:
            print("no fmusim 0.0.39 (python tools/build_fmusim.py --source REFERENCE_FMUS): fmusim left out")
        loops = {"standalone": (fmus["standalone"], "u_H", "tip_deflection"),
                 "python": (fmus["python"], "u_H", "tip_deflection")}
        if source:
            trivial = build_reference_fmu(Path(source), "Feedthrough", folder / "Feedthrough.fmu")
            loops["trivial"] = (trivial, "Float64_continuous_input", "Float64_continuous_output")
        else:
            print("no Reference-FMUs source (--reference-fmus): fmpy's floor left out")
        for name, (fmu, input_name, output_name) in loops.items():
            out[f"fmpy_loop_{name}"] = master_loop(fmu, input_name, output_name, pulse, t_end, step, repeat)
    labels = {"fmusim_standalone": "standalone FMU in fmusim (process)",
              "fmusim_standalone_cpu": "  the same, CPU time of the process", "fmpy_loop_standalone":
              "standalone FMU, fmpy FMU2Slave loop", "fmpy_loop_python": "Python-hosted FMU, same loop",
              "fmpy_loop_trivial": "trivial C FMU (Feedthrough), same loop"}
    print(f"\ninput fed by the master, {steps} steps of {step * 1e3:g} ms, best of {repeat}")
    print(f"{'case':<42}{'wall (s)':>10}{'real-time factor':>18}")
    for name, wall in out.items():
        print(f"{labels[name]:<42}{wall:>10.3f}{t_end / wall:>17.1f}x")
    if "fmpy_loop_trivial" in out:
        print(f"standalone / trivial C FMU in fmpy's loop: {out['fmpy_loop_standalone'] / out['fmpy_loop_trivial']:.2f}x "
              f"(bound 1.5x); Python-hosted / trivial: {out['fmpy_loop_python'] / out['fmpy_loop_trivial']:.2f}x")
    if "fmusim_standalone" in out:
        print(f"standalone in fmusim: {t_end / out['fmusim_standalone']:.0f}x real time in wall time, "
              f"{t_end / out['fmusim_standalone_cpu']:.0f}x in CPU time (bound 300x; process start, unzipping and "
              "the model description's schema check included)")
    print(f"Python-hosted / standalone in fmpy's loop: {out['fmpy_loop_python'] / out['fmpy_loop_standalone']:.1f}x")
    return {name: {"wall_time": wall, "real_time_factor": t_end / wall} for name, wall in out.items()}


def master_loop(fmu: Path, input_name: str, output_name: str, signal, t_end: float, step: float,
                repeat: int) -> float:
    """Best wall time of fmpy's ``FMU2Slave`` loop: ``setReal`` of the input (the signal at the
    step's start), ``doStep``, ``getReal`` of the output, one instance per repetition
    (instantiation and initialisation not timed)."""
    import time

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu))
    unzipped = extract(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    u, y = [vr[input_name]], [vr[output_name]]
    steps = round(t_end / step)
    values = [float(signal.at(n * step)) for n in range(steps)]
    best = float("inf")
    for k in range(repeat):
        instance = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=f"loop{k}")
        instance.instantiate()
        instance.setupExperiment(startTime=0.0, stopTime=t_end)
        instance.enterInitializationMode()
        instance.exitInitializationMode()
        start = time.perf_counter()
        t = 0.0
        for n in range(steps):
            instance.setReal(u, [values[n]])
            instance.doStep(t, step)
            t += step
            instance.getReal(y)
        best = min(best, time.perf_counter() - start)
        instance.terminate()
        instance.freeInstance()
    return best


def bare_loop(fmu: Path, t_end: float, step: float, repeat: int) -> float:
    """Best wall time of ``doStep`` + ``getReal(tip_deflection)`` over the run, one instance per
    repetition (instantiation and initialisation not timed)."""
    import time

    from fmpy import extract, read_model_description

    from hosts import fmpy_instance

    md = read_model_description(str(fmu))
    unzipped = extract(str(fmu))
    tip = next(v.valueReference for v in md.modelVariables if v.name == "tip_deflection")
    steps = round(t_end / step)
    best = float("inf")
    for k in range(repeat):
        instance = fmpy_instance(unzipped, md, f"bare{k}", logger=lambda *_: None)
        instance.setupExperiment(startTime=0.0)
        instance.enterInitializationMode()
        instance.exitInitializationMode()
        start = time.perf_counter()
        for n in range(steps):
            instance.doStep(n * step, step)
            instance.getReal([tip])
        best = min(best, time.perf_counter() - start)
        instance.terminate()
        instance.freeInstance()
    return best


if __name__ == "__main__":
    sys.exit(main())
