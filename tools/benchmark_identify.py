#!/usr/bin/env python3
"""Identification benchmark: what each speed measure of ``phs-blocks identify`` buys.

1. Measured input: one simulation driven by a noisy measured input used sample by sample
   (every sample a breakpoint, as a plain table) against the same input reduced to its
   breakpoints (``identify``'s conditioning).
2. Build once, run many: one evaluation whose system is recomputed in C on the structure
   assembled once (a values variant), against assembling the scenario anew.
3. Parallel Jacobian: the simulations of one finite-difference Jacobian on 1 and on N threads,
   and a whole identification on 1 and on N.

The machine may be shared: every figure is the minimum over --repeat runs.
Usage: python tools/benchmark_identify.py [--repeat 3] [--jobs 2]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

import phs_blocks as pb  # noqa: E402
from timing import best_of  # noqa: E402
from phs_blocks.identify import experiment, identify, parse_parameters, read_data  # noqa: E402
from phs_blocks.identify.simulation_pool import Evaluator, SimulationPool  # noqa: E402
from phs_blocks.identify.parameters import apply_parameters  # noqa: E402
from phs_blocks.identify.synthetic import synthetic_data, write_csv  # noqa: E402
from phs_blocks.scenario import SimulationSpec  # noqa: E402
from phs_blocks.simulate import Table  # noqa: E402

TRUTH = {"L_ind": 100.0, "a_K": 0.03, "K_f": 2.5, "alpha": 29.0}
PARAMS = "L_ind,a_M,a_K,K_f,alpha,beta"
SLOW = Table(((0, 0), (0.3, 0), (1.3, 1000), (2.3, 1000), (3.3, 0)))



def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    base = pb.load_scenario(ROOT / "scenarios" / "paper-6-chambers-pulse.yaml")
    scenario = base.replace(simulation=SimulationSpec(4.0, 0.02, 1e-6))
    tmp = Path(tempfile.mkdtemp())

    # 1. measured input, 2 ms samples with 1 % noise
    noisy = synthetic_data(scenario, TRUTH, {"u_H": SLOW}, interval=0.002, noise=0.01, input_noise=0.01, seed=3)
    write_csv(tmp / "noisy.csv", noisy)
    exp = experiment(scenario, read_data(tmp / "noisy.csv", scenario))
    raw = Table(tuple(zip(noisy.time.tolist(), noisy.inputs["u_H"].tolist())))
    raw_scenario = exp.scenario.replace(inputs=(("u_H", raw), *[i for i in exp.scenario.inputs if i[0] != "u_H"]))
    t_raw = best_of(1, raw_scenario.simulate)
    t_cond = best_of(args.repeat, exp.scenario.simulate)
    c = exp.inputs[0]
    print(f"1. measured input ({c.samples} samples, 1 % noise), one 4 s simulation:")
    print(f"   every sample a breakpoint: {t_raw:7.2f} s")
    print(f"   reduced to {c.breakpoints} breakpoints:   {t_cond:7.2f} s   ({t_raw / t_cond:.0f}x; "
          f"rms deviation {c.rms_deviation:.2f} V, noise {c.noise_std:.2f} V)")

    # 2. build once, run many
    write_csv(tmp / "slow.csv", synthetic_data(scenario, TRUTH, {"u_H": SLOW}))
    exp = experiment(scenario, read_data(tmp / "slow.csv", scenario))
    params = parse_parameters(PARAMS, scenario)
    start = np.array([p.start for p in params])
    evaluator = Evaluator(exp, params)
    values = iter(start * (1 + 1e-3 * k) for k in range(10**6))
    t_reuse = best_of(args.repeat, lambda: evaluator.tip(next(values)))

    def fresh():
        variant = apply_parameters(exp.scenario, params, next(values))
        return variant.simulate(system=variant.build(reuse=False))

    t_build = best_of(args.repeat, fresh)
    variant = apply_parameters(exp.scenario, params, next(values))
    t_assemble = best_of(args.repeat, lambda: variant.build(reuse=False))
    print(f"2. one evaluation: values recomputed in C + simulate {t_reuse:.3f} s; assembled anew + simulate "
          f"{t_build:.3f} s (assembly {t_assemble * 1e3:.1f} ms)")

    # 3. parallel Jacobian and a whole identification
    batch = [start * np.exp(1e-3 * np.eye(len(params))[j]) for j in range(len(params))]
    print(f"3. one Jacobian of {len(params)} parameters ({PARAMS}):")
    timings = {}
    for jobs in sorted({1, args.jobs}):
        with SimulationPool(exp, params, jobs) as pool:
            pool.map(batch[:jobs])  # start the workers
            timings[jobs] = best_of(args.repeat, lambda: pool.map(batch))
        print(f"   {jobs} thread{'s' if jobs > 1 else ''}: {timings[jobs]:6.2f} s")
    if args.jobs > 1:
        print(f"   speed-up {timings[1] / timings[args.jobs]:.2f}x on {args.jobs} threads")
    walls = {}
    for jobs in sorted({1, args.jobs}):
        runs = []
        for _ in range(max(1, args.repeat - 1)):
            result = identify(scenario, tmp / "slow.csv", "L_ind,a_K,K_f,alpha", jobs=jobs)
            runs.append(result.wall_time)
        walls[jobs] = min(runs)
        print(f"   identification of L_ind,a_K,K_f,alpha on {jobs}: {walls[jobs]:6.2f} s "
              f"({result.iterations} iterations, {result.simulations} simulations, fit {result.fit:.4f} %)")
    if args.jobs > 1:
        print(f"   speed-up {walls[1] / walls[args.jobs]:.2f}x")
    print(f"load average {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
