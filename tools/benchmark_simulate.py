#!/usr/bin/env python3
"""Simulation benchmark: the engine against a dense scipy baseline, its two paths, the growth with
chambers, the geometrically exact beam, and a cold start.

1. The paper scenario (10 s, 1 kV pulse, rtol 1e-6): phs_blocks' C engine against a
   straightforward dense baseline of the same equations: Definition 1 written out with dense
   matrices (the test suite's independent reference model, tests/reference_hasel.py) and
   integrated by scipy's solve_ivp BDF with its finite-difference Jacobian, piecewise across the
   pulse edges, with the same per-state absolute tolerances. Each side is timed integrating an
   already built model; phs_blocks' model building (graph and assembly) is timed on its own, and
   ``Scenario.simulate()`` as a user calls it (loading the YAML, building, running, the result's
   columns) end to end. The cost of one call into the engine through ctypes is timed too.
2. 6, 12, 24 and 60 chambers at the paper's pitch and mesh rule: wall time and growth factor.
3. The same pulse with the geometrically exact beam, against the linear beam on the same mesh,
   and 6 against 60 chambers.
4. The discrete-gradient method against Radau on the paper scenario (rtol 1e-6): wall time
   ratio, steps, tip difference and the energy-balance residual of each.
5. Cold start: a fresh Python process (empty bytecode and matplotlib caches) that imports
   phs_blocks, loads the shipped paper scenario and runs it.

Machines are noisy: every figure is the minimum over --repeat runs, and the script prints
ratios measured in this one run. Usage: python tools/benchmark_simulate.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import phs_blocks as pb
from phs_blocks.simulate import Constant, Pulse, SolverSettings, output_times, segments, simulate_system
from phs_blocks.simulate.tolerances import tolerances

ROOT = Path(__file__).resolve().parents[1]


def _reference_model():
    """The test suite's independent dense model, loaded by path (it is not part of the package)."""
    spec = importlib.util.spec_from_file_location("reference_hasel", ROOT / "tests" / "reference_hasel.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


reference = _reference_model()
PAPER_BEAM, TABLE1 = reference.PAPER_BEAM, reference.TABLE1

PULSE = Pulse(1000.0, 0.5, 6.0)
SIGNALS = [PULSE, Constant(0.0)]
T_END, INTERVAL, RTOL = 10.0, 0.01, 1e-6
STAGES = pb.scenario.SimulationSpec(T_END, INTERVAL, RTOL).solver().radau_stages  # what scenarios use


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


def build(nodes, chambers, beam_class=pb.EulerBernoulliBeam) -> pb.PortHamiltonianSystem:
    beam = beam_class(nodes=tuple(nodes), **PAPER_BEAM)
    return pb.curling_actuator(beam, [pb.Chamber(**c) for c in chambers]).assemble()


def engine(system, method="radau"):
    return simulate_system(system, SIGNALS, T_END, INTERVAL, SolverSettings(rtol=RTOL, stages=STAGES, method=method))


def scenario_simulate():
    """What a user pays: load the shipped paper scenario and simulate it."""
    from phs_blocks.scenario.shipped import shipped_scenario

    return pb.load_scenario(shipped_scenario()).simulate()


def first_simulate() -> float:
    """``Scenario.simulate()`` end to end with nothing kept from earlier runs (the process's
    first run of this model: the scenario is assembled)."""
    from phs_blocks.scenario import cache

    cache.clear()
    start = time.perf_counter()
    scenario_simulate()
    return time.perf_counter() - start


def call_cost(system) -> tuple[float, float]:
    """Seconds of one evaluation through the binding (ctypes, argument checks, results) and of a
    ctypes call that does nothing in C (the engine's version), each the best of many."""
    from phs_blocks.core.evaluate import evaluator
    from phs_blocks.engine.library import lib

    ev = evaluator(system.plan)
    x, u = system.to_descriptor(system.x0), np.zeros(len(system.input_names))
    best_eval = best_call = np.inf
    for _ in range(20):
        start = time.perf_counter()
        for _ in range(200):
            ev.point(x, u)
        best_eval = min(best_eval, (time.perf_counter() - start) / 200)
        start = time.perf_counter()
        for _ in range(200):
            lib.phs_engine_version()
        best_call = min(best_call, (time.perf_counter() - start) / 200)
    return best_eval, best_call


def baseline(nodes, chambers, system) -> tuple[float, np.ndarray, dict]:
    """solve_ivp BDF (finite-difference Jacobian) on the dense Definition 1, piecewise."""
    atol_descriptor = tolerances(system, SIGNALS, T_END, SolverSettings(rtol=RTOL))[:-2]
    ref = reference.MonolithicDefinition1(nodes, PAPER_BEAM, chambers)
    perm = [system.index(name) for name in ref.names()]
    atol = atol_descriptor[perm]
    nb = ref.nb
    atol[:nb] = np.abs(ref.M) @ atol[:nb]  # momenta p = M v
    times = output_times(T_END, INTERVAL)
    start = time.perf_counter()
    x = np.zeros(ref.n)
    x[2 * nb:2 * nb + ref.l] = [c["L_p"] for c in chambers]
    tip, nfev, steps = [], 0, 0
    for a, b in segments(SIGNALS, T_END):
        u = np.array([PULSE.at(0.5 * (a + b)), 0.0])
        sol = solve_ivp(lambda t, y, u=u: ref.rhs(t, y, u), (a, b), x, method="BDF", rtol=RTOL, atol=atol,
                        dense_output=True)
        if sol.status != 0:
            raise RuntimeError(sol.message)
        inside = times[(times >= a) & (times <= b) if a == 0 else (times > a) & (times <= b)]
        tip.append(sol.sol(inside)[2 * nb - 2] if inside.size else np.empty(0))
        x = sol.y[:, -1]
        nfev, steps = nfev + sol.nfev, steps + sol.t.size - 1
    return time.perf_counter() - start, np.concatenate(tip), dict(steps=steps, f_evals=nfev)


def timed(repeat: int, run):
    """(best wall time, last result) of ``repeat`` calls."""
    best, result = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        result = run()
        best = min(best, time.perf_counter() - start)
    return best, result


COLD = """
import time
start = time.perf_counter()
import phs_blocks as pb
from phs_blocks.scenario import shipped_scenario
result = pb.load_scenario(shipped_scenario()).simulate()
print(time.perf_counter() - start, result.info["engine"], result["tip_deflection"].max())
"""


def cold_start(strict: bool) -> tuple[float, float, str]:
    """Wall time of a fresh process (the whole process from outside, and its own clock from before
    the first import) that runs the shipped paper scenario, with an empty matplotlib cache and a
    copy of phs_blocks without bytecode; ``strict``: no bytecode of any package either (numpy,
    scipy and networkx are compiled from source too, which pip otherwise does at install)."""
    import shutil

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        shutil.copytree(ROOT / "phs_blocks", tmp / "phs_blocks", ignore=shutil.ignore_patterns("__pycache__"))
        env = dict(os.environ, MPLCONFIGDIR=str(tmp / "mpl"), XDG_CACHE_HOME=str(tmp / "cache"),
                   PYTHONPATH=str(tmp), PYTHONDONTWRITEBYTECODE="1")
        if strict:
            env["PYTHONPYCACHEPREFIX"] = str(tmp / "pycache")
        start = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", COLD], capture_output=True, text=True, env=env, check=True,
                             cwd=tmp)
        whole = time.perf_counter() - start
    inside, path, _ = out.stdout.split()
    return whole, float(inside), path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--chambers", default="6,12,24,60")
    parser.add_argument("--skip", default="", help="comma list of sections to skip: growth,exact,dg,cold")
    args = parser.parse_args()
    skip = set(filter(None, args.skip.split(",")))

    nodes, chambers = layout(6)
    t_build, system = timed(args.repeat, lambda: build(nodes, chambers))
    t_compiled, traj = timed(args.repeat, lambda: engine(system))
    t_first = min(first_simulate() for _ in range(args.repeat))
    t_user, _ = timed(args.repeat, scenario_simulate)
    base = [baseline(nodes, chambers, system) for _ in range(args.repeat)]
    t_base, tip_base, s_base = min(base, key=lambda r: r[0])
    tip = traj.x[:, system.index(f"beam.v[{len(nodes) - 1}]")]
    peak = np.max(np.abs(tip))
    s = traj.stats
    print(f"paper scenario, 10 s, rtol {RTOL:g} (minimum of {args.repeat} runs)")
    print(f"  phs_blocks, C engine (Radau IIA, {STAGES} stages):   {t_compiled:7.3f} s  {s['steps']} steps, "
          f"{s['f_evals']} f, {s['jacobians']} J")
    print(f"  dense baseline (solve_ivp BDF, FD Jacobian):     {t_base:7.3f} s  {s_base['steps']} steps, "
          f"{s_base['f_evals']} f")
    print(f"  building the model (graph + assembly):           {t_build:7.3f} s")
    print(f"  Scenario.simulate() end to end (YAML to result): {t_user:7.3f} s (the model kept from an earlier run); "
          f"{t_first:.3f} s assembling it (the process's first run of it)")
    print(f"  speed-up over the baseline: {t_base / t_compiled:.1f}x (run), {t_base / (t_build + t_compiled):.1f}x "
          f"(building + run), {t_base / t_user:.1f}x (Scenario.simulate as a user calls it), "
          f"{t_base / t_first:.1f}x (its first call in a process)")
    print(f"  tip difference to the baseline {np.max(np.abs(tip - tip_base)) / peak:.1e} of the peak")
    t_eval, t_call = call_cost(system)
    print(f"  one evaluation through the binding {t_eval * 1e6:.1f} us (an empty ctypes call {t_call * 1e6:.2f} us); "
          f"a run is one call into the engine")

    if "growth" not in skip:
        print()
        print("growth with the number of chambers (same pitch and mesh rule)")
        base_time = None
        for n in [int(k) for k in args.chambers.split(",")]:
            system_n = build(*layout(n))
            wall, traj_n = timed(args.repeat, lambda: engine(system_n))
            base_time = base_time or wall
            print(f"  {n:3d} chambers {system_n.n_states:5d} states  {wall:7.3f} s  {traj_n.stats['steps']:5d} steps  "
                  f"x{wall / base_time:5.1f} of 6 chambers")

    if "exact" not in skip:
        print()
        print("geometrically exact beam, the same pulse")
        system_ge = build(nodes, chambers, pb.GeometricallyExactBeam)
        t_ge, traj_ge = timed(args.repeat, lambda: engine(system_ge))
        print(f"  paper mesh: linear {t_compiled:.3f} s, geometrically exact {t_ge:.3f} s "
              f"({traj_ge.stats['steps']} steps): x{t_ge / t_compiled:.1f} of the linear run")
        system_ge60 = build(*layout(60), pb.GeometricallyExactBeam)
        t_ge60, traj_ge60 = timed(max(1, args.repeat - 1), lambda: engine(system_ge60))
        print(f"  60 chambers ({system_ge60.n_states} states): {t_ge60:.3f} s ({traj_ge60.stats['steps']} steps): "
              f"x{t_ge60 / t_ge:.1f} of 6 chambers")

    if "dg" not in skip:
        print()
        print(f"discrete gradient against Radau, the paper scenario, rtol {RTOL:g}")
        t_dg, traj_dg = timed(args.repeat, lambda: engine(system, method="discrete_gradient"))
        tip_dg = traj_dg.x[:, system.index(f"beam.v[{len(nodes) - 1}]")]

        def relative(tr):
            return np.max(np.abs(tr.energy_residual)) / max(np.max(np.abs(tr.E_supplied)), np.max(np.abs(tr.H)))

        print(f"  radau:             {t_compiled:7.3f} s  {s['steps']:5d} steps  residual {relative(traj):.1e}")
        print(f"  discrete_gradient: {t_dg:7.3f} s  {traj_dg.stats['steps']:5d} steps  residual {relative(traj_dg):.1e}")
        print(f"  discrete_gradient / radau wall time: x{t_dg / t_compiled:.1f}; tip difference "
              f"{np.max(np.abs(tip_dg - tip)) / peak:.1e} of the peak")

    if "cold" not in skip:
        print()
        print("cold start: a fresh process runs the shipped paper scenario (phs_blocks without bytecode, "
              "empty matplotlib cache)")
        for strict, label in ((False, "packages as pip installs them"), (True, "no bytecode of any package")):
            whole, inside, path = min((cold_start(strict) for _ in range(args.repeat)), key=lambda r: r[0])
            print(f"  {label:<32} {whole:5.2f} s whole process, {inside:5.2f} s from the first import ({path})")


if __name__ == "__main__":
    main()
