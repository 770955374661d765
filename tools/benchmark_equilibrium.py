#!/usr/bin/env python3
"""Equilibrium benchmark: the cost of one Newton iteration of ``solve_equilibrium``, the dense
Newton system (gathered from the engine's Jacobian values, no sparse matrix built, LAPACK)
against the sparse one (scipy.sparse slicing, stacking and SuperLU at every iteration, as
before), in one run.

Cases: the bare geometrically exact strip (24 elements, 144 states, a tip load: large
rotations, many Newton iterations) and the paper scenario's equilibrium at its pulse's level
(66 states, with the chambers' path-driven top films). Each figure is the best of --repeat
solves; the equilibria of both paths are compared (they differ by the rounding of the two
factorisations, well inside Newton's tolerance).
Usage: python tools/benchmark_equilibrium.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()

    import phs_blocks as pb
    from phs_blocks.simulate import equilibrium as eq_module
    from phs_blocks.simulate.equilibrium import solve_equilibrium

    load = os.getloadavg()[0]
    paper = dict(E=2.66e7, I=5e-14, rho=2000.0, A=1.5e-5, a_M=5e-6, a_K=2.28e-2)
    beam = pb.GeometricallyExactBeam(nodes=tuple(np.linspace(0.0, 0.12, 25)), **paper)
    strip = pb.Interconnection("strip")
    strip.add("beam", beam)
    strip.expose(f"beam.{beam.tip_port}", "tip_force")
    bare = strip.assemble()
    sc = pb.load_scenario(ROOT / "scenarios" / "paper-6-chambers-pulse.yaml")
    actuator = sc.build()
    cases = [("bare geometrically exact strip", bare, np.array([-2e-3])),
             ("paper scenario at 1 kV", actuator, np.array([1000.0, 0.0]))]
    print(f"one Newton iteration of solve_equilibrium, best of {args.repeat} (load {load:.2f}, "
          f"{os.cpu_count()} cores)")

    def timed(system, u, dense: bool):
        limit = eq_module.DENSE_UNKNOWNS
        eq_module.DENSE_UNKNOWNS = limit if dense else -1
        system.plan.cache.pop("equilibrium", None)
        try:
            best, result = np.inf, None
            for _ in range(args.repeat):
                start = time.perf_counter()
                result = solve_equilibrium(system, u)
                best = min(best, (time.perf_counter() - start) / result.stats["newton_iterations"])
            return best, result
        finally:
            eq_module.DENSE_UNKNOWNS = limit
            system.plan.cache.pop("equilibrium", None)

    for label, system, u in cases:
        t_sparse, sparse = timed(system, u, False)
        t_dense, dense = timed(system, u, True)
        scale = np.maximum(np.abs(sparse.xt), 1e-300)
        diff = np.max(np.abs(dense.xt - sparse.xt)[np.abs(sparse.xt) > 0] / scale[np.abs(sparse.xt) > 0])
        print(f"  {label} ({system.n_states} states, {sparse.stats['newton_iterations']} iterations): "
              f"sparse {t_sparse * 1e3:.3f} ms, dense {t_dense * 1e3:.3f} ms per iteration: "
              f"{t_sparse / t_dense:.1f}x less; equilibria within {diff:.1e} relative "
              f"(iterations {sparse.stats['newton_iterations']} / {dense.stats['newton_iterations']})")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
