#!/usr/bin/env python3
"""Sweep benchmark: 64 variants of the paper scenario, serial against a Dask LocalCluster.

1. Serial: each variant's ``simulate()`` in this process, one after the other (bare runs).
2. The sweep machinery on one worker process: planning (every variant validated), the Dask
   round trip (submission, transfer, scheduling: the sweep's time minus the time its tasks
   took on the worker) and the summary of a run: the overhead per variant, against a bare run.
3. A LocalCluster of N worker processes (default 2): its start, and the sweep once the
   workers are warm (phs_blocks imported, a first run done): the speed-up over serial.

The variants are a grid of K_f x voltage amplitude of the full paper run (10 s). The machine
may be shared: serial and cluster runs alternate for --repeat rounds and each figure is the
best round, so the ratios compare like with like.
Usage: python tools/benchmark_sweep.py [--variants 64] [--workers 2] [--repeat 2]
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", type=int, default=64, help="a square number: side x side grid")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=2, help="rounds; each figure is the best")
    args = parser.parse_args()

    import distributed

    import phs_blocks as pb
    from phs_blocks.scenario import SimulationSpec
    from phs_blocks.sweeps import METRICS, execute, plan
    from phs_blocks.sweeps.metrics import metric_names

    load = os.getloadavg()
    side = math.isqrt(args.variants)
    scenario = pb.load_scenario(ROOT / "scenarios" / "paper-6-chambers-pulse.yaml")
    vary = {"K_f": f"2:4:{side}", "inputs.u_H.amplitude": f"500:1500:{side}"}
    n = side * side
    print(f"{n} variants of {scenario.name} ({scenario.simulation.t_end:g} s each): K_f 2..4 x u_H amplitude "
          f"500..1500 V; best of {args.repeat} rounds")

    start = time.perf_counter()
    the_plan = plan(scenario, vary)
    planning = time.perf_counter() - start
    names = [m for m in metric_names(scenario, None) if m != "wall_time"]
    warm_up = plan(scenario.replace(simulation=SimulationSpec(t_end=0.6, output_interval=0.01)),
                   {"K_f": [2.0, 3.0, 4.0, 5.0]})

    def on_cluster(workers: int):
        """Start a LocalCluster, warm its workers, sweep, close: (start time, sweep time, result)."""
        start = time.perf_counter()
        with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                      dashboard_address=":0", silence_logs=logging.ERROR) as lc, \
                distributed.Client(lc) as client:
            client.wait_for_workers(workers)
            started = time.perf_counter() - start
            execute(warm_up, client)
            start = time.perf_counter()
            swept = execute(the_plan, client)
            return started, time.perf_counter() - start, swept

    best = {"serial": np.inf, "metrics": np.inf, "one": np.inf, "round_trip": np.inf, "many": np.inf,
            "start": np.inf}
    identical = True
    for _ in range(args.repeat):
        # serial first, with no cluster alive: a LocalCluster's scheduler runs in this process
        start = time.perf_counter()
        results = [v.simulate() for v in the_plan.variants]
        best["serial"] = min(best["serial"], time.perf_counter() - start)
        start = time.perf_counter()
        serial_rows = [{m: METRICS[m][0](v, r) for m in names} for v, r in zip(the_plan.variants, results)]
        best["metrics"] = min(best["metrics"], time.perf_counter() - start)
        del results
        for workers, label in ((1, "one"), (args.workers, "many")):
            started, took, swept = on_cluster(workers)
            if label == "many" and took < best["many"]:
                best["task_time"] = float(np.sum(swept.table["wall_time"]))
            best[label] = min(best[label], took)
            if label == "one":
                best["round_trip"] = min(best["round_trip"], took - float(np.sum(swept.table["wall_time"])))
            else:
                best["start"] = min(best["start"], started)
            identical &= not any(swept.table["error"]) and all(
                np.array_equal(swept.table[m], [row[m] for row in serial_rows], equal_nan=True) for m in names)

    serial = best["serial"]
    bare = serial / n
    machinery = planning / n + best["round_trip"] / n + best["metrics"] / n
    print(f"serial simulate(), this process:      {serial:7.2f} s  ({bare * 1e3:.0f} ms per variant)")
    print(f"sweep on 1 worker process:            {best['one']:7.2f} s  ({best['one'] / serial:.2f}x serial)")
    print(f"  planning (validate every variant):  {planning / n * 1e3:7.2f} ms per variant")
    print(f"  Dask round trip (submit, transfer): {best['round_trip'] / n * 1e3:7.2f} ms per variant")
    print(f"  metrics of a run:                   {best['metrics'] / n * 1e3:7.2f} ms per variant")
    print(f"  machinery in all:                   {machinery * 1e3:7.2f} ms per variant = "
          f"{machinery / bare * 100:.2f} % of a bare run")
    started = best["start"]
    print(f"LocalCluster of {args.workers} workers: start {started:.2f} s, sweep (warm) {best['many']:.2f} s")
    print(f"speed-up over serial: {serial / best['many']:.2f}x warm, {serial / (started + best['many']):.2f}x "
          f"counting the cluster's start")
    print(f"  (in that sweep: {best['task_time'] / best['many']:.2f} runs at a time; a run took "
          f"{best['task_time'] / n / bare:.2f}x its serial time: other processes on the cores show here)")
    print(f"every sweep's metrics identical to the serial runs': {identical}")
    print(f"load average at the start {load[0]:.2f}, at the end {os.getloadavg()[0]:.2f} "
          f"({os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
