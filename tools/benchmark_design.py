#!/usr/bin/env python3
"""Inverse-design benchmark: a voltage-only design of the paper's six chambers on the
geometrically exact strip, each chamber driven by its own voltage, as a multiple of one
equilibrium solve, both timed in this run.

The target is the equilibrium of known voltages (a curl of about 165 degrees), sampled at 12
points; the design starts from 8 kV on every chamber. One equilibrium solve is the solve from
rest at the target's voltages (the best of --repeat). The design's time includes its own final
solve from rest (the check of the scenario it returns). Target: under 20 solves' worth.
Usage: python tools/benchmark_design.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

import phs_blocks as pb  # noqa: E402
from timing import best_of  # noqa: E402
from phs_blocks.inverse_design.problem import DesignProblem  # noqa: E402
from phs_blocks.inverse_design.shape import StripShape  # noqa: E402
from phs_blocks.simulate.equilibrium import solve_equilibrium  # noqa: E402

VOLTS = (14000.0, 12000.0, 10000.0, 9000.0, 11000.0, 13000.0)
START = 8000.0
NAMES = tuple(f"u_{c}" for c in "ABCDEF")


def scenario(volts) -> pb.Scenario:
    data = pb.load_scenario(ROOT / "scenarios" / "paper-6-chambers-curl.yaml").to_dict()
    for chamber, name in zip(data["chambers"], NAMES):
        chamber["input"] = name
    data["inputs"] = {name: {"kind": "constant", "value": float(v)} for name, v in zip(NAMES, volts)}
    return pb.Scenario.from_dict(data)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    truth = scenario(VOLTS)
    system = truth.build()
    u = DesignProblem.held_inputs(truth, system)
    eq = solve_equilibrium(system, u)
    s = np.linspace(0.01, 0.12, 12)
    P, psi = StripShape.of(truth, system).at(eq.xt, s)
    target = pb.Target.points(s, P[:, 0], P[:, 1])
    one = best_of(args.repeat, lambda: solve_equilibrium(system, u))
    print(f"one equilibrium solve (from rest, {eq.stats['load_steps']} load steps, tip at "
          f"{np.degrees(psi[-1]):.0f} deg): {one:.3f} s")

    vary = {f"inputs.{name}.value": (0.0, 20000.0) for name in NAMES}
    start = scenario([START] * 6)
    t0 = time.perf_counter()
    design = pb.design(start, target, vary)
    wall = time.perf_counter() - t0
    found = np.array([design.values[f"inputs.{name}.value"] for name in NAMES])
    print(f"voltage-only design, 6 voltages from {START:g} V each: {wall:.3f} s, {design.stats['solves']} "
          f"equilibrium solves ({design.stats['solve_seconds']:.3f} s of it), {len(design.history)} evaluations")
    print(f"  shape error {design.rms:.2e} L; voltages within {np.max(np.abs(found / VOLTS - 1)):.1e} of the truth")
    print(f"ratio: {wall / one:.1f} equilibrium solves' worth (target: under 20)")


if __name__ == "__main__":
    main()
