#!/usr/bin/env python3
"""Curling dynamics without wasted steps (issue 20): the geometrically exact strip under a
tip-force step and a tip-moment step, before and after.

Two cases on the bare strip (a cantilever pb.GeometricallyExactBeam with the paper's
E = 2.66e7 Pa, I = 5e-14 m^4, rho = 2000 kg/m^3, A = 1.5e-5 m^2, L = 0.12 m, a_M = 5e-6 1/s),
each on the paper's mesh (12 elements of 5-15 mm) and on 24 uniform elements, from rest, 0.5 s,
rtol 1e-6:

- force: a dead tip force P = 2 EI/L^2 (a_K = 2.28e-2 s, the paper's);
- moment: a tip moment M = pi EI/L (half a turn at rest) with a_K = 0.

"before" are the figures of commit 1abfd3d (the engine as it was, measured once with this
script's runs); "after" are measured now. The last column is the largest distance of the tip
from that of the same run at rtol 1e-8, over 501 instants, in units of L.

Usage: python tools/curl_dynamics.py
"""

from __future__ import annotations

import sys
import time
import warnings

import numpy as np

import phs_blocks as pb
from phs_blocks.blocks.geometric_beam import DampingWarning
from phs_blocks.simulate import Constant, SolverSettings, simulate_system

L, E, I, RHO, A = 0.12, 2.66e7, 5e-14, 2000.0, 1.5e-5
EI = E * I
PAPER_NODES = (0, 0.015, 0.021, 0.035, 0.041, 0.055, 0.061, 0.075, 0.081, 0.095, 0.101, 0.115, 0.12)
MESHES = {"paper": PAPER_NODES, "24 el.": tuple(np.linspace(0.0, L, 25))}
CASES = {"force": dict(a_K=2.28e-2, force=2 * EI / L ** 2, moment=0.0),
         "moment": dict(a_K=0.0, force=0.0, moment=np.pi * EI / L)}
#: (accepted, rejected, factorisations, Jacobians) at commit 1abfd3d.
BEFORE = {("force", "paper"): (62, 82, 729, 60), ("force", "24 el."): (133, 203, 1785, 131),
          ("moment", "paper"): (20065, 2883, 25877, 8), ("moment", "24 el."): (19687, 9, 161, 8)}


def run(case: str, mesh: str, rtol: float, t_end: float = 0.5):
    c = CASES[case]
    beam = pb.GeometricallyExactBeam(nodes=MESHES[mesh], E=E, I=I, rho=RHO, A=A, a_M=5e-6, a_K=c["a_K"])
    model = pb.Interconnection()
    model.add("beam", beam)
    model.expose(f"beam.{beam.tip_port}", "tip_force")
    model.expose(f"beam.{beam.tip_torque_port}", "tip_moment")
    system = model.assemble()
    start = time.perf_counter()
    traj = simulate_system(system, [Constant(c["force"]), Constant(c["moment"])], t_end, t_end / 500,
                           SolverSettings(rtol=rtol))
    wall = time.perf_counter() - start
    return traj.stats, beam.centreline(traj.x[:, beam.n_dofs:])[:, -1] / L, wall


def main() -> int:
    said = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DampingWarning)
        print(f"{'case':7s} {'mesh':7s} | {'before: accepted rejected LU Jac':>34s} | "
              f"{'after: accepted rejected LU Jac':>33s} {'wall':>7s} | {'|tip - tip(1e-8)|':>17s}")
        for case in CASES:
            for mesh in MESHES:
                stats, tip, wall = run(case, mesh, 1e-6)
                _, reference, _ = run(case, mesh, 1e-8)
                distance = float(np.max(np.linalg.norm(tip - reference, axis=1)))
                a, r, lu, jac = BEFORE[case, mesh]
                print(f"{case:7s} {mesh:7s} | {a:14d} {r:8d} {lu:6d} {jac:4d} | {stats['steps']:14d} "
                      f"{stats['rejected']:8d} {stats['factorisations']:5d} {stats['jacobians']:4d} {wall:6.2f}s | "
                      f"{distance:15.1e} L")
        said = sorted({str(c.message) for c in caught if issubclass(c.category, DampingWarning)})
    print("\nrejected <= accepted / 4 and at most 3,000 steps for the moment step are the targets.")
    if said:
        print("\nthe a_K = 0 strips said (DampingWarning):")
        for message in said:
            print(" ", message)
    return 0


if __name__ == "__main__":
    sys.exit(main())
