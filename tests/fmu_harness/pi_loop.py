"""Test harness: closed loop in OSP libcosim, the actuator FMU driven by the PI tip controller FMU.

    python tests/fmu_harness/pi_loop.py [--scenario SCENARIO] [--out DIR] [--t-end 7.5] [--system osp|ssp]
                                        [--no-anti-windup] [--json OUT.json] [--no-plot]

Builds ``actuator.fmu`` (the scenario's FMU; default: the shipped paper scenario) and
``tip_controller.fmu`` (``phs-blocks fmu build --controller pi``: PI with anti-windup, output
limited to the amplifier's 0-1000 V) in a separate process, then writes, in DIR:

* ``OspSystemStructure.xml``: the two simulators (actuator every 10 ms, controller every 20 ms),
  their connections (``actuator.tip_deflection -> controller.measurement``,
  ``controller.u -> actuator.u_H``) and the controller's gains and limits;
* ``closed_loop.ssp``: the same system as an SSP 1.0 package (both FMUs inside, the gains and
  limits as parameter bindings, OSP annotations for the master's and each FMU's step);
* ``reference.json``: a libcosim scenario stepping the controller's ``reference``: 4 mm at 0.2 s
  (reachable), 7 mm at 3 s (beyond what 1 kV holds: the output saturates), 3 mm at 5 s (where
  anti-windup matters);

runs libcosim from the system file chosen with ``--system`` (default ``osp``) and the
reference file, and writes ``closed_loop.csv`` and ``closed_loop.png``.
Prints the tracking error on each plateau and the voltage range used.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
ACTUATOR_STEP = 0.01
CONTROLLER_STEP = 0.02
#: (time s, reference m)
REFERENCE = ((0.2, 4e-3), (3.0, 7e-3), (5.0, 3e-3))
GAINS = {"Kp": 1.0e5, "Ki": 6.0e5, "Kt": 6.0, "u_min": 0.0, "u_max": 1000.0}


class Parser(argparse.ArgumentParser):
    """Bad arguments: one line on stderr, exit status 2."""

    def error(self, message: str) -> None:
        self.exit(2, f"{self.prog}: {message}\n")


def build(scenario: str | None, out: Path) -> tuple[Path, Path]:
    """Build both FMUs in a fresh interpreter (this one loads them)."""
    import subprocess

    from phs_blocks.scenario import load_scenario

    cli = [sys.executable, "-m", "phs_blocks.cli", "fmu", "build"]
    # the actuator FMU a build makes (standalone: no Python on the host; it takes the loop's
    # u_H_nominal before initialisation); of a scenario with a controller section, --actuator
    alone = ["--actuator"] if scenario and load_scenario(scenario).controller is not None else []
    for command in (cli + [*([scenario] if scenario else []), *alone, "-o", str(out / "actuator.fmu")],
                    cli + ["--controller", "pi", "-o", str(out / "tip_controller.fmu")]):
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise RuntimeError(f"building the FMUs failed: {done.stderr.strip()}")
    return out / "actuator.fmu", out / "tip_controller.fmu"


def write_reference_scenario(path: Path, t_end: float) -> Path:
    """A libcosim scenario file: the reference steps as overrides of ``controller.reference``."""
    events = [{"time": t, "model": "controller", "variable": "reference", "action": "override", "value": r}
              for t, r in REFERENCE]
    path.write_text(json.dumps({"description": "tip-position reference steps", "events": events,
                                "end": t_end}, indent=1))
    return path


def reference_at(t: np.ndarray) -> np.ndarray:
    r = np.zeros_like(t)
    for t_on, value in REFERENCE:
        r[t >= t_on - 1e-9] = value
    return r


def run(structure: Path, scenario_file: Path, t_end: float) -> dict[str, np.ndarray]:
    """Run the system of ``structure`` (an ``OspSystemStructure.xml`` or an ``.ssp``) with the
    reference of ``scenario_file`` in libcosim."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver

    from hosts import nanoseconds, slave_references

    log_output_level(CosimLogLevel.WARNING)
    if structure.suffix == ".ssp":
        execution = CosimExecution.from_ssp_file(str(structure))
    else:
        execution = CosimExecution.from_osp_config_file(str(structure))
    actuator = execution.slave_index_from_instance_name("actuator")
    controller = execution.slave_index_from_instance_name("controller")
    refs = {actuator: slave_references(execution, actuator), controller: slave_references(execution, controller)}
    n = nanoseconds(t_end) // nanoseconds(ACTUATOR_STEP)
    observer = CosimObserver.create_time_series(buffer_size=n + 10)
    execution.add_observer(observer)
    watched = {"tip_deflection": (actuator, "tip_deflection"), "u_H": (actuator, "u_H"),
               "reference": (controller, "reference"), "integral": (controller, "integral")}
    for slave, name in watched.values():
        observer.start_time_series(slave, refs[slave][name], CosimVariableType.REAL)
    manager = CosimManipulator.create_scenario_manager()
    execution.add_manipulator(manager)
    if not execution.load_scenario(manager, str(scenario_file)):
        raise RuntimeError(f"libcosim could not load the scenario {scenario_file}")
    if not execution.simulate_until(nanoseconds(t_end)):
        raise RuntimeError(f"libcosim stopped: {execution.status()}")
    out: dict[str, np.ndarray] = {}
    for column, (slave, name) in watched.items():
        times, _, values = observer.time_series_real_samples(slave, refs[slave][name], 1, n)
        out[f"time_{column}"] = np.asarray(times, float) * 1e-9
        out[column] = np.asarray(values, float)
    return out


def metrics(result: dict[str, np.ndarray]) -> dict:
    """Tracking error at the end of each plateau, settling after each step, voltage range."""
    t, y = result["time_tip_deflection"], result["tip_deflection"]
    u = result["u_H"]
    plateaus = []
    bounds = [t_on for t_on, _ in REFERENCE] + [float(t[-1]) + 1e-9]
    for (t_on, r), t_off in zip(REFERENCE, bounds[1:]):
        inside = (t > t_on) & (t <= t_off)
        if not inside.any():  # the run ends before this reference step
            continue
        times, off = t[inside], np.abs(y[inside] - r) > 0.02 * r
        if not off.any():
            settling = 0.0
        elif off[-1]:
            settling = None  # still outside the 2 % band at the end of the plateau
        else:
            settling = float(times[np.nonzero(off)[0][-1] + 1] - t_on)
        plateaus.append({"t_on": t_on, "reference": r, "tip_at_end": float(y[inside][-1]),
                         "relative_error_at_end": float(abs(y[inside][-1] - r) / r),
                         "settling_time_2pct": settling,
                         "u_max_on_plateau": float(u[inside].max()), "u_min_on_plateau": float(u[inside].min())})
    return {"plateaus": plateaus, "u_min": float(u.min()), "u_max": float(u.max()),
            "samples": int(t.size), "last_time": float(t[-1])}


def main(argv: list[str] | None = None) -> int:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", help="actuator scenario (default: the shipped paper scenario)")
    parser.add_argument("--out", default="results/fmu_closed_loop", help="output folder")
    parser.add_argument("--fmus", help="folder with actuator.fmu and tip_controller.fmu already built")
    parser.add_argument("--t-end", type=float, default=7.5, help="end time, s (default 7.5)")
    parser.add_argument("--system", choices=("osp", "ssp"), default="osp",
                        help="run the OspSystemStructure.xml (default) or the closed_loop.ssp")
    parser.add_argument("--no-anti-windup", action="store_true", help="run with Kt = 0")
    parser.add_argument("--json", help="also write the metrics here")
    parser.add_argument("--no-plot", action="store_true")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.t_end) and args.t_end >= 2 * CONTROLLER_STEP):
        parser.error(f"--t-end {args.t_end:g}: give an end time of at least {2 * CONTROLLER_STEP:g} s")
    if args.fmus:
        actuator, controller = Path(args.fmus) / "actuator.fmu", Path(args.fmus) / "tip_controller.fmu"
        missing = [str(p) for p in (actuator, controller) if not p.is_file()]
        if missing:
            parser.error(f"--fmus {args.fmus}: no {' and no '.join(missing)}")
    if args.scenario and not Path(args.scenario).is_file():
        parser.error(f"--scenario {args.scenario}: no such file")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        parser.error(f"--out {out}: not a folder")
    sys.path.insert(0, str(ROOT))
    from hosts import write_osp_system_structure

    from phs_blocks.fmu.ssp import write_ssp

    out.mkdir(parents=True, exist_ok=True)
    if not args.fmus:
        try:
            actuator, controller = build(args.scenario, out)
        except RuntimeError as err:
            print(f"{parser.prog}: {str(err).splitlines()[-1]}", file=sys.stderr)
            return 2
    gains = dict(GAINS, Kt=0.0 if args.no_anti_windup else GAINS["Kt"])
    simulators = {"actuator": actuator, "controller": controller}
    connections = [("actuator", "tip_deflection", "controller", "measurement"),
                   ("controller", "u", "actuator", "u_H")]
    values = {"controller": gains, "actuator": {"u_H_nominal": gains["u_max"]}}
    structure = write_osp_system_structure(out / "OspSystemStructure.xml", simulators, connections,
                                           base_step=ACTUATOR_STEP, step_sizes={"controller": CONTROLLER_STEP},
                                           initial_values=values)
    ssp = write_ssp(out / "closed_loop.ssp", simulators, connections, parameters=values, base_step=ACTUATOR_STEP,
                    step_sizes={"actuator": ACTUATOR_STEP, "controller": CONTROLLER_STEP}, stop_time=args.t_end,
                    name="tip_control")
    if args.system == "ssp":
        structure = ssp
    scenario_file = write_reference_scenario(out / "reference.json", args.t_end)
    start = time.perf_counter()
    result = run(structure, scenario_file, args.t_end)
    wall = time.perf_counter() - start
    m = dict(metrics(result), wall_time=wall, anti_windup=not args.no_anti_windup, gains=gains)
    print(f"closed loop in libcosim from {structure.name} ({'with' if m['anti_windup'] else 'without'} anti-windup): "
          f"{args.t_end:g} s in {wall:.1f} s wall; u_H within [{m['u_min']:.0f}, {m['u_max']:.0f}] V")
    for p in m["plateaus"]:
        settle = "not settled" if p["settling_time_2pct"] is None else f"settled (2 %) after {p['settling_time_2pct']:.2f} s"
        print(f"  reference {p['reference'] * 1e3:.1f} mm from {p['t_on']:g} s: tip {p['tip_at_end'] * 1e3:.3f} mm at the "
              f"end ({p['relative_error_at_end'] * 100:.2f} % off), {settle}, u_H {p['u_min_on_plateau']:.0f}-"
              f"{p['u_max_on_plateau']:.0f} V")
    with open(out / "closed_loop.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time", "reference", "tip_deflection", "u_H"])
        t = result["time_tip_deflection"]
        for row in zip(t, reference_at(t), result["tip_deflection"], result["u_H"]):
            w.writerow([f"{v:.10g}" for v in row])
    if not args.no_plot:
        plot(out / "closed_loop.png", result, m)
    if args.json:
        Path(args.json).write_text(json.dumps(m, indent=1))
    return 0


def plot(path: Path, result: dict[str, np.ndarray], m: dict) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no plot")
        return
    t = result["time_tip_deflection"]
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7, 5.5))
    top.step(t, reference_at(t) * 1e3, where="post", color="k", lw=1, label="reference")
    top.plot(t, result["tip_deflection"] * 1e3, label="tip deflection (actuator FMU)")
    top.set_ylabel("mm")
    top.legend(loc="lower right")
    top.set_title(f"PI tip control in libcosim, {'with' if m['anti_windup'] else 'without'} anti-windup")
    bottom.plot(t, result["u_H"], label="u_H (controller FMU)")
    bottom.axhline(m["gains"]["u_max"], color="r", lw=0.8, ls="--", label="amplifier limits")
    bottom.axhline(m["gains"]["u_min"], color="r", lw=0.8, ls="--")
    bottom.set_ylabel("V")
    bottom.set_xlabel("time (s)")
    bottom.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


if __name__ == "__main__":
    sys.exit(main())
