"""Test harness: exercise an actuator FMU's state handling in fmpy and report what it did.

    python tests/fmu_harness/state_check.py FILE.fmu [--json OUT.json]

Runs, in this one process (load the FMU in a process that did not build it):

* rollback: get the FMU state at t = 1 s, step to 2 s, set the state back, step to 2 s again;
  the same from the serialised state in a second instance;
* two instances side by side with different ``K_f``, stepped alternately, against each run alone
  and against the in-process simulation of the same parameters;
* reset, then the same run again;
* errors: an invalid parameter, a non-finite input, a fixed parameter set while stepping, an
  input so large that the integrator fails: the status each call returned and what was logged.

Prints a summary; ``--json`` writes the numbers (the tests read them).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time
from pathlib import Path

import numpy as np

STEP = 0.01
PULSE_ON = 0.1  # u_H = 1 kV from this time on


class Host:
    """One extracted FMU and the messages its instances log."""

    def __init__(self, path: str) -> None:
        from fmpy import extract, read_model_description

        self.md = read_model_description(path)
        self.unzipdir = extract(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.messages: list[tuple[str, int, str]] = []

    def instance(self, name: str):
        from hosts import fmpy_instance

        return fmpy_instance(self.unzipdir, self.md, name,
                             lambda who, status, text: self.messages.append((who, status, text)))

    def close(self) -> None:
        shutil.rmtree(self.unzipdir, ignore_errors=True)


def status_of(call) -> int:
    """FMI status of a call through fmpy's raising wrappers (0 OK ... 4 fatal)."""
    from fmpy.fmi1 import FMICallException

    try:
        call()
        return 0
    except FMICallException as err:
        return int(err.status)


def start(host: Host, fmu, parameters: dict[str, float] | None = None) -> None:
    fmu.setupExperiment(tolerance=None, startTime=0.0)
    fmu.enterInitializationMode()
    for name, value in (parameters or {}).items():
        fmu.setReal([host.vr[name]], [value])
    fmu.exitInitializationMode()


def run(host: Host, fmu, t0: float, t1: float) -> np.ndarray:
    """Step from t0 to t1 (u_H = 1 kV after PULSE_ON); outputs after each step, one row each."""
    vrs = [host.vr[n] for n in host.outputs]
    rows = []
    n = round((t1 - t0) / STEP)
    for k in range(n):
        t = t0 + k * STEP
        fmu.setReal([host.vr["u_H"]], [1000.0 if t >= PULSE_ON - 1e-12 else 0.0])
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)
        rows.append(fmu.getReal(vrs))
    return np.array(rows)


def rollback(host: Host) -> dict:
    a = host.instance("rollback")
    start(host, a)
    run(host, a, 0.0, 1.0)
    state = a.getFMUstate()
    first = run(host, a, 1.0, 2.0)
    a.setFMUstate(state)
    again = run(host, a, 1.0, 2.0)
    blob = a.serializeFMUstate(state)
    b = host.instance("from_serialised")
    start(host, b)
    b.setFMUstate(b.deSerializeFMUstate(blob))
    restored = run(host, b, 1.0, 2.0)
    a.freeFMUstate(state)
    for fmu in (a, b):
        fmu.terminate()
        fmu.freeInstance()
    tip = host.outputs.index("tip_deflection")
    return {
        "max_abs_difference": float(np.max(np.abs(first - again))),
        "max_abs_difference_serialised": float(np.max(np.abs(first - restored))),
        "identical": bool(np.array_equal(first, again)),
        "identical_serialised": bool(np.array_equal(first, restored)),
        "serialised_bytes": len(blob),
        "tip_deflection_at_2s": float(first[-1, tip]),
    }


def side_by_side(host: Host, path: str, K_f: float) -> dict:
    tip = host.outputs.index("tip_deflection")
    a, b = host.instance("K_f_default"), host.instance("K_f_changed")
    start(host, a)
    start(host, b, {"K_f": K_f})
    rows_a, rows_b = [], []
    for k in range(round(1.0 / STEP)):
        t = k * STEP
        rows_a.append(run(host, a, t, t + STEP)[0])
        rows_b.append(run(host, b, t, t + STEP)[0])
    rows_a, rows_b = np.array(rows_a), np.array(rows_b)
    solo = host.instance("solo")
    start(host, solo, {"K_f": K_f})
    alone_b = run(host, solo, 0.0, 1.0)
    for fmu in (a, b, solo):
        fmu.terminate()
        fmu.freeInstance()
    reference = in_process_tip(path, {"K_f": K_f}, 1.0)
    peak = float(np.max(np.abs(reference)))
    return {
        "K_f": K_f,
        "tip_default": rows_a[:, tip].tolist(),
        "tip_changed": rows_b[:, tip].tolist(),
        "max_abs_difference_to_alone": float(np.max(np.abs(rows_b - alone_b))),
        "max_abs_difference_to_in_process": float(np.max(np.abs(rows_b[:, tip] - reference))),
        "peak_in_process": peak,
    }


def in_process_tip(path: str, parameters: dict[str, float], t_end: float) -> np.ndarray:
    """Tip deflection at every STEP from the in-process simulation with shared chamber
    parameters changed (the scenario is the one inside the FMU)."""
    import zipfile
    from dataclasses import replace

    import phs_blocks as pb
    from phs_blocks.scenario import SimulationSpec
    from phs_blocks.scenario.yaml_io import load_yaml_text
    from phs_blocks.simulate import Pulse

    with zipfile.ZipFile(path) as z:
        sc = pb.Scenario.from_dict(load_yaml_text(z.read("resources/scenario.yaml").decode()))
    sc = sc.replace(chambers=tuple(replace(c, **parameters) for c in sc.chambers),
                    inputs=(("u_H", Pulse(1000.0, PULSE_ON, 1e9)),),
                    simulation=SimulationSpec(t_end=t_end, output_interval=STEP, rtol=sc.simulation.rtol,
                                              stages=sc.simulation.stages, max_step=sc.simulation.max_step))
    result = sc.simulate()
    return np.asarray(result["tip_deflection"][1:])


def reset(host: Host) -> dict:
    fmu = host.instance("reset")
    start(host, fmu, {"K_f": 2.5})
    first = run(host, fmu, 0.0, 0.5)
    fmu.reset()
    start(host, fmu, {"K_f": 2.5})
    second = run(host, fmu, 0.0, 0.5)
    fmu.terminate()
    fmu.freeInstance()
    return {"identical": bool(np.array_equal(first, second)),
            "max_abs_difference": float(np.max(np.abs(first - second)))}


def errors(host: Host) -> dict:
    out: dict[str, dict] = {}
    vr = host.vr

    def logged(since: int, name: str) -> list[str]:
        return [m for who, status, m in host.messages[since:] if who == name and status >= 3]

    # an invalid parameter: refused (old value kept), initialisation and steps refused
    fmu = host.instance("invalid_parameter")
    mark = len(host.messages)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    set_status = status_of(lambda: fmu.setReal([vr["K_f"]], [-1.0]))
    kept = fmu.getReal([vr["K_f"]])[0]
    exit_status = status_of(fmu.exitInitializationMode)
    step_status = status_of(lambda: fmu.doStep(0.0, STEP))
    out["invalid_parameter"] = {"set_status": set_status, "exit_status": exit_status,
                                "step_status": step_status, "kept_value": kept,
                                "messages": logged(mark, "invalid_parameter")}
    fmu.terminate()
    fmu.freeInstance()

    # the same, corrected before initialisation: runs
    fmu = host.instance("corrected_parameter")
    mark = len(host.messages)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    zero_status = status_of(lambda: fmu.setReal([vr["K_f_2"]], [0.0]))
    fmu.setReal([vr["K_f_2"]], [2.0])
    fmu.exitInitializationMode()
    out["corrected_parameter"] = {"set_zero_status": zero_status,
                                  "step_status": status_of(lambda: fmu.doStep(0.0, STEP)),
                                  "messages": logged(mark, "corrected_parameter")}
    fmu.terminate()
    fmu.freeInstance()

    # a non-finite input: that step is discarded, the next one (finite input) runs
    fmu = host.instance("nan_input")
    start(host, fmu)
    run(host, fmu, 0.0, 0.2)
    mark = len(host.messages)
    nan_set_status = status_of(lambda: fmu.setReal([vr["u_H"]], [math.nan]))
    nan_status = status_of(lambda: fmu.doStep(0.2, STEP))
    fmu.setReal([vr["u_H"]], [1000.0])
    retry_status = status_of(lambda: fmu.doStep(0.2, STEP))
    out["nan_input"] = {"set_status": nan_set_status, "step_status": nan_status, "retry_status": retry_status,
                        "messages": logged(mark, "nan_input")}

    # a fixed parameter set while stepping: refused, steps discarded
    mark = len(host.messages)
    fixed_status = status_of(lambda: fmu.setReal([vr["E"]], [1e7]))
    after_status = status_of(lambda: fmu.doStep(0.2 + STEP, STEP))
    out["parameter_while_stepping"] = {"set_status": fixed_status, "step_status": after_status,
                                       "value": fmu.getReal([vr["E"]])[0],
                                       "messages": logged(mark, "nan_input")}
    fmu.terminate()
    fmu.freeInstance()

    # an input the integrator cannot follow: the step fails, is discarded, the state restores
    fmu = host.instance("solver_failure")
    start(host, fmu)
    run(host, fmu, 0.0, 0.2)
    state = fmu.getFMUstate()
    mark = len(host.messages)
    fmu.setReal([vr["u_H"]], [1e200])
    fail_status = status_of(lambda: fmu.doStep(0.2, STEP))
    fmu.setReal([vr["u_H"]], [1000.0])
    still_status = status_of(lambda: fmu.doStep(0.2, STEP))
    fmu.setFMUstate(state)
    restored_status = status_of(lambda: fmu.doStep(0.2, STEP))
    out["solver_failure"] = {"step_status": fail_status, "next_step_status": still_status,
                             "after_set_state_status": restored_status,
                             "messages": logged(mark, "solver_failure")}
    fmu.freeFMUstate(state)
    fmu.terminate()
    fmu.freeInstance()

    # refusals answered by the call itself: a NaN parameter, a bad state blob
    fmu = host.instance("refusals")
    mark = len(host.messages)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    nan_parameter = status_of(lambda: fmu.setReal([vr["E"]], [math.nan]))
    fmu.setReal([vr["E"]], [2.66e7])
    fmu.exitInitializationMode()
    bad_blob = status_of(lambda: fmu.deSerializeFMUstate(b"not a state"))
    out["refusals"] = {"nan_parameter_status": nan_parameter, "bad_blob_status": bad_blob,
                       "step_status": status_of(lambda: fmu.doStep(0.0, STEP)),
                       "messages": logged(mark, "refusals")}
    fmu.terminate()
    fmu.freeInstance()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("fmu", help="an FMU built by phs-blocks fmu build")
    parser.add_argument("--json", help="write the results here")
    parser.add_argument("--K_f", type=float, default=2.0, help="K_f of the second instance (default 2)")
    args = parser.parse_args(argv)
    host = Host(args.fmu)
    results: dict = {}
    timings: dict[str, float] = {}
    try:
        for name, check in (("rollback", lambda: rollback(host)),
                            ("side_by_side", lambda: side_by_side(host, args.fmu, args.K_f)),
                            ("reset", lambda: reset(host)), ("errors", lambda: errors(host))):
            start_time = time.perf_counter()
            results[name] = check()
            timings[name] = time.perf_counter() - start_time
        results["host_alive"] = True
        results["wall_time"] = timings
    finally:
        host.close()
    r, s = results["rollback"], results["side_by_side"]
    print(f"rollback to t = 1 s, step to 2 s twice: identical {r['identical']} "
          f"(max |diff| {r['max_abs_difference']:.3g}); from the serialised state ({r['serialised_bytes']} "
          f"bytes) in a new instance: identical {r['identical_serialised']}")
    print(f"two instances (K_f = 3, K_f = {s['K_f']:g}) side by side: tip at 1 s "
          f"{s['tip_default'][-1] * 1e3:.4f} mm vs {s['tip_changed'][-1] * 1e3:.4f} mm; "
          f"the second vs alone: {s['max_abs_difference_to_alone']:.3g} m, vs in-process: "
          f"{s['max_abs_difference_to_in_process']:.3g} m (peak {s['peak_in_process'] * 1e3:.4f} mm)")
    print(f"reset and rerun: identical {results['reset']['identical']}")
    for case, info in results["errors"].items():
        statuses = ", ".join(f"{k} {v}" for k, v in info.items() if k.endswith("status"))
        first = info["messages"][0] if info["messages"] else "(no message)"
        print(f"{case}: {statuses}; logged: {first.splitlines()[0]}")
    print("host process alive: True; wall time " + ", ".join(f"{k} {v:.2f} s" for k, v in timings.items()))
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
