#!/usr/bin/env python3
"""Simulation benchmark: this engine against a dense baseline, and the growth with chambers.

1. The paper scenario (10 s, 1 kV pulse, rtol 1e-6) with phs_blocks and with a straightforward
   dense baseline of the same equations: Definition 1 written out with dense matrices
   (tests/reference_hasel.py, independent of the package) integrated by scipy's solve_ivp BDF
   with its finite-difference Jacobian, piecewise across the pulse edges, with the same
   per-state absolute tolerances.
2. 6, 12, 24 and 60 chambers at the paper's pitch and mesh rule (a node at every coupling point
   and 1 mm past every chamber interface), same pulse: wall time and growth factor.

Machines are noisy: every figure is the minimum over --repeat runs, and the script prints
ratios measured in this one run. Usage: python tools/benchmark_simulate.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import phs_blocks as pb  # noqa: E402
from phs_blocks.simulate import Pulse, SolverSettings, output_times, segments, simulate_system  # noqa: E402
from phs_blocks.simulate.run import tolerances  # noqa: E402
from reference_hasel import PAPER_BEAM, TABLE1, MonolithicDefinition1  # noqa: E402

PULSE = Pulse(1000.0, 0.5, 6.0)
T_END, INTERVAL, RTOL = 10.0, 0.01, 1e-6
STAGES = pb.scenario.SimulationSpec(T_END, INTERVAL, RTOL).solver().stages  # what scenarios use


def layout(n: int) -> tuple[list[float], list[dict]]:
    """The paper's rule for ``n`` chambers: pitch 0.02 m, eta rising linearly to 1 at the tip."""
    length = 0.02 * n
    nodes = [0.0]
    for k in range(n):
        nodes.append(0.02 * k + 0.015)
        nodes.append(0.02 * k + 0.021 if k < n - 1 else length)
    eta = np.linspace(0.1, 1.0, n) if n > 1 else [1.0]
    chambers = [dict(TABLE1, start=0.02 * k, eta=float(eta[k]), input="u_H") for k in range(n)]
    return nodes, chambers


def engine(nodes, chambers) -> tuple[float, np.ndarray, dict]:
    start = time.perf_counter()
    beam = pb.EulerBernoulliBeam(nodes=tuple(nodes), **PAPER_BEAM)
    system = pb.curling_actuator(beam, [pb.Chamber(**c) for c in chambers]).assemble()
    traj = simulate_system(system, [PULSE, pb.simulate.Constant(0.0)], T_END, INTERVAL,
                           SolverSettings(rtol=RTOL, stages=STAGES))
    wall = time.perf_counter() - start
    tip = traj.x[:, system.index(f"beam.v[{len(nodes) - 1}]")]
    return wall, tip, dict(traj.stats, states=system.n_states)


def baseline(nodes, chambers) -> tuple[float, np.ndarray, dict]:
    """solve_ivp BDF (finite-difference Jacobian) on the dense Definition 1, piecewise."""
    beam = pb.EulerBernoulliBeam(nodes=tuple(nodes), **PAPER_BEAM)
    system = pb.curling_actuator(beam, [pb.Chamber(**c) for c in chambers]).assemble()
    signals = [PULSE, pb.simulate.Constant(0.0)]
    atol_descriptor = tolerances(system, signals, T_END, SolverSettings(rtol=RTOL))[:-2]
    ref = MonolithicDefinition1(nodes, PAPER_BEAM, chambers)
    perm = [system.index(name) for name in ref.names()]
    atol = atol_descriptor[perm]
    nb = ref.nb
    atol[:nb] = np.abs(ref.M) @ atol[:nb]  # momenta p = M v
    times = output_times(T_END, INTERVAL)
    start = time.perf_counter()
    x = np.zeros(ref.n)
    x[2 * nb:2 * nb + ref.l] = [c["L_p"] for c in chambers]
    tip, nfev, njev, steps = [], 0, 0, 0
    for a, b in segments(signals, T_END):
        u = np.array([PULSE.at(0.5 * (a + b)), 0.0])
        sol = solve_ivp(lambda t, y, u=u: ref.rhs(t, y, u), (a, b), x, method="BDF", rtol=RTOL, atol=atol,
                        dense_output=True)
        if sol.status != 0:
            raise RuntimeError(sol.message)
        inside = times[(times >= a) & (times <= b) if a == 0 else (times > a) & (times <= b)]
        tip.append(sol.sol(inside)[2 * nb - 2] if inside.size else np.empty(0))
        x = sol.y[:, -1]
        nfev, njev, steps = nfev + sol.nfev, njev + sol.njev, steps + sol.t.size - 1
    wall = time.perf_counter() - start
    return wall, np.concatenate(tip), dict(steps=steps, f_evals=nfev, jacobians=njev, states=ref.n)


def best(run, repeat: int, *args):
    results = [run(*args) for _ in range(repeat)]
    return min(results, key=lambda r: r[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--chambers", default="6,12,24,60")
    args = parser.parse_args()

    nodes, chambers = layout(6)
    t_engine, tip_engine, s_engine = best(engine, args.repeat, nodes, chambers)
    t_base, tip_base, s_base = best(baseline, args.repeat, nodes, chambers)
    peak = np.max(np.abs(tip_engine))
    print("paper scenario, 10 s, rtol 1e-6 (minimum of %d runs)" % args.repeat)
    print(f"  phs_blocks (Radau IIA, {STAGES} stages):            {t_engine:7.3f} s  "
          f"{s_engine['steps']} steps, {s_engine['f_evals']} f, {s_engine['jacobians']} J")
    print(f"  dense baseline (solve_ivp BDF, FD Jacobian):      {t_base:7.3f} s  "
          f"{s_base['steps']} steps, {s_base['f_evals']} f, {s_base['jacobians']} J")
    print(f"  speed-up: {t_base / t_engine:.1f}x   (tip difference {np.max(np.abs(tip_engine - tip_base)) / peak:.1e}"
          " of the peak)")
    print()
    print("growth with the number of chambers (same pitch and mesh rule)")
    base_time = None
    for n in [int(k) for k in args.chambers.split(",")]:
        wall, _, stats = best(engine, args.repeat, *layout(n))
        base_time = base_time or wall
        print(f"  {n:3d} chambers {stats['states']:5d} states  {wall:7.3f} s  {stats['steps']:5d} steps  "
              f"x{wall / base_time:5.1f} of 6 chambers")


if __name__ == "__main__":
    main()
