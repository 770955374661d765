#!/usr/bin/env python3
"""Sweep benchmark: 64 variants of the paper scenario, bare integrations against the sweep in
one thread and in one thread per core; optionally a Dask LocalCluster and a Monte Carlo study.

1. Bare integrations: every variant's system built beforehand (outside the clock), then
   ``simulate_system`` on each (tolerances, the engine's run, the outputs): what the sweep
   cannot avoid.
2. The sweep on 1 thread (``pb.sweep(..., workers=1)``: planning with every variant validated,
   the variants' systems recomputed in C on the structure assembled once, the runs, the
   metrics): its cost per variant against a bare integration.
3. The sweep on N threads (default: one per core): the speed-up over 1 thread. On a machine
   whose cores other processes use, this cannot reach N: the load is printed.
4. ``--dask``: the same on a LocalCluster of N worker processes (warm), for comparison.
5. ``--monte-carlo S``: S draws of K_f ~ normal(3, 0.3), alpha ~ normal(30.5, 1.5) of the paper
   run in threads: the wall time, variants per second, and a random subset of --check rows
   compared with serial runs of systems assembled from scratch, to the bit.

The variants are a grid of K_f x voltage amplitude of the full paper run (10 s). Rounds of the
serial and threaded sweeps alternate (--repeat) and each figure is the best round, so the
ratios compare like with like in one run.
Usage: python tools/benchmark_sweep.py [--variants 64] [--workers 2] [--repeat 2] [--dask]
       [--monte-carlo 10000 --check 200]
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
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--repeat", type=int, default=2, help="rounds; each figure is the best")
    parser.add_argument("--dask", action="store_true", help="also on a Dask LocalCluster")
    parser.add_argument("--monte-carlo", type=int, default=0, metavar="S", help="also S Monte Carlo draws")
    parser.add_argument("--check", type=int, default=200, help="Monte Carlo rows checked against serial runs")
    args = parser.parse_args()

    import phs_blocks as pb
    from phs_blocks.scenario import cache
    from phs_blocks.simulate import simulate_system
    from phs_blocks.sweeps import METRICS, execute, plan
    from phs_blocks.sweeps.metrics import metric_names

    load = os.getloadavg()
    side = math.isqrt(args.variants)
    scenario = pb.load_scenario(ROOT / "scenarios" / "paper-6-chambers-pulse.yaml")
    vary = {"K_f": f"2:4:{side}", "inputs.u_H.amplitude": f"500:1500:{side}"}
    n = side * side
    print(f"{n} variants of {scenario.name} ({scenario.simulation.t_end:g} s each): K_f 2..4 x u_H amplitude "
          f"500..1500 V; best of {args.repeat} rounds; {os.cpu_count()} cores, load {load[0]:.2f}")
    names = [m for m in metric_names(scenario, None) if m != "wall_time"]

    reference = plan(scenario, vary)
    systems = [v.build(reuse=False) for v in reference.variants]
    serial_rows = []
    for v, system in zip(reference.variants, systems):
        r = v.simulate(system=system)
        serial_rows.append({m: METRICS[m][0](v, r) for m in names})

    def bare() -> float:
        start = time.perf_counter()
        for v, system in zip(reference.variants, systems):
            sim = v.simulation
            simulate_system(system, v.input_signals(system), sim.t_end, sim.output_interval, sim.solver())
        return time.perf_counter() - start

    def swept(workers: int) -> tuple[float, object]:
        cache.clear()  # nothing kept from an earlier round: the sweep assembles its structure once
        start = time.perf_counter()
        result = pb.sweep(scenario, vary, workers=workers)
        return time.perf_counter() - start, result

    best = {"bare": np.inf, "one": np.inf, "many": np.inf}
    identical = True
    for _ in range(args.repeat):
        best["bare"] = min(best["bare"], bare())
        for label, workers in (("one", 1), ("many", args.workers)):
            took, result = swept(workers)
            best[label] = min(best[label], took)
            identical &= not result.failed and all(
                np.array_equal(result.table[m], [row[m] for row in serial_rows], equal_nan=True) for m in names)
    per_bare = best["bare"] / n
    print(f"bare integrations (systems built beforehand): {best['bare']:6.2f} s  ({per_bare * 1e3:.1f} ms per variant)")
    print(f"sweep on 1 thread (planning, values in C, runs, metrics): {best['one']:6.2f} s  "
          f"({best['one'] / n * 1e3:.1f} ms per variant = {best['one'] / best['bare']:.2f}x a bare integration)")
    print(f"sweep on {args.workers} threads: {best['many']:6.2f} s  ({best['one'] / best['many']:.2f}x faster than "
          f"1 thread, {best['bare'] / best['many']:.2f}x the bare integrations one after the other)")
    print(f"every sweep's metrics identical to runs of systems assembled from scratch: {identical}")

    if args.dask:
        import distributed

        warm_up = plan(scenario.replace(simulation=pb.scenario.SimulationSpec(t_end=0.6, output_interval=0.01)),
                       {"K_f": [2.0, 3.0, 4.0, 5.0]})
        start = time.perf_counter()
        with distributed.LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                                      dashboard_address=":0", silence_logs=logging.ERROR) as lc, \
                distributed.Client(lc) as client:
            client.wait_for_workers(args.workers)
            started = time.perf_counter() - start
            execute(warm_up, client)
            start = time.perf_counter()
            result = execute(reference, client)
            took = time.perf_counter() - start
        same = all(np.array_equal(result.table[m], [row[m] for row in serial_rows], equal_nan=True) for m in names)
        print(f"Dask LocalCluster of {args.workers} processes: start {started:.2f} s, sweep (warm) {took:.2f} s "
              f"({best['one'] / took:.2f}x 1 thread; threads {took / best['many']:.2f}x faster); identical: {same}")

    if args.monte_carlo:
        draws = {"K_f": "normal(3, 0.3)", "alpha": "normal(30.5, 1.5)"}
        cache.clear()
        start = time.perf_counter()
        result = pb.sweep(scenario, draws, samples=args.monte_carlo, seed=2026, workers=args.workers,
                          metrics=["peak_tip_deflection", "peak_time", "E_supplied", "steps"])
        took = time.perf_counter() - start
        rng = np.random.default_rng(1)
        rows = sorted(rng.choice(args.monte_carlo, size=min(args.check, args.monte_carlo), replace=False))
        same = True
        for i in rows:
            v = result.plan.variants[i]
            r = v.simulate(system=v.build(reuse=False))
            row = result.table[int(i)]
            same &= all(row[m] == METRICS[m][0](v, r) for m in ("peak_tip_deflection", "peak_time", "E_supplied",
                                                                  "steps"))
        print(f"Monte Carlo, {args.monte_carlo} draws of the paper run on {args.workers} threads: {took:.1f} s "
              f"({args.monte_carlo / took:.1f} variants/s), {len(result.failed)} failed; {len(rows)} random rows "
              f"identical to serial runs assembled from scratch: {same}")
    print(f"load average at the start {load[0]:.2f}, at the end {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
