"""Shape control on the paper's actuator with one voltage per chamber (docs/control.md, "A rest
shape as the reference"): the figures the docs quote.

    python tools/shape_control.py [--out results/shape_control]

1. Hold the rest shape of 900, 800, ..., 400 V (solved here as an equilibrium) from rest, a
   -0.5 mN tip-load step at 0.4 s, 2.5 s, with the shape integrators (k_S = 2/s) and without
   (k_S = 0): the shape error (RMS over the mesh nodes of the distance to the held equilibrium's
   centreline, over the length) at the load, its peak, when it is back under 1e-3, at the end.
2. A morph from that shape to the one of 400, 500, ..., 900 V between 0.4 and 0.7 s.
3. Twice the first shape's angles (beyond 1 kV) and the first shape on the paper's one-voltage
   actuator: what is reported.

Writes ``shape_control.csv`` (time, both shape errors, the morph's) in the output folder.
"""

from __future__ import annotations

import argparse
import copy
import csv
import time
import warnings
from pathlib import Path

import numpy as np

import phs_blocks as pb
from phs_blocks.control import ControllerSpec
from phs_blocks.scenario import simulate_closed_loop
from phs_blocks.scenario.yaml_io import load_yaml

SCENARIOS = Path(pb.__file__).parent / "scenarios"
U_A = [900.0, 800.0, 700.0, 600.0, 500.0, 400.0]
U_B = U_A[::-1]


def per_chamber(tip_force: dict) -> pb.Scenario:
    data = copy.deepcopy(dict(load_yaml(SCENARIOS / "paper-6-chambers-tip-load.yaml")))
    data["chambers"] = [dict(c, input=f"u_{i + 1}") for i, c in enumerate(data["chambers"])]
    data["inputs"] = {f"u_{i + 1}": {"kind": "constant", "value": 0.0} for i in range(6)}
    data["inputs"]["tip_force"] = tip_force
    return pb.Scenario.from_dict(data)


def held(sc, system, u):
    eq = sc.equilibrium({**{f"u_{i + 1}": v for i, v in enumerate(u)}, "tip_force": 0.0}, system=system)
    return tuple(float(eq[f"theta_{i}"][0]) for i in range(1, 7)), eq.centreline[0]


def rms(res, centreline) -> np.ndarray:
    return np.sqrt(np.mean(np.sum((res.centreline - centreline) ** 2, axis=-1), axis=-1)) / 0.12


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="results/shape_control")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sc = per_chamber({"kind": "step", "amplitude": -5e-4, "t_on": 0.4})
    system = sc.build()
    angles, centreline = held(sc, system, U_A)
    rows = {}
    for k_S in (2.0, 0.0):
        start = time.perf_counter()
        res = simulate_closed_loop(sc, ControllerSpec(shape=angles, gains=(("k_S", k_S),)), t_end=2.5, system=system)
        wall = time.perf_counter() - start
        e = rms(res, centreline)
        after = res.time > 0.4
        over = np.nonzero(after & (e > 1e-3))[0]
        back = res.time[over[-1] + 1] - 0.4 if over.size and over[-1] + 1 < e.size else float("nan")
        flow = np.max(np.abs(res["E_supplied"]))
        umax = max(res[f"u_{j}"].max() for j in range(1, 7))
        print(f"k_S = {k_S:g}/s: shape error {e[np.argmin(np.abs(res.time - 0.4))]:.2e} L at the load, peak "
              f"{e[after].max():.2e}, back under 1e-3 after {back:.3f} s, {e[-1]:.2e} at 2.5 s; angles off by "
              f"{res['angle_error'][-1]:.1e} rad; largest voltage {umax:.0f} V; closed-loop residual "
              f"{np.max(np.abs(res['closed_loop_residual'])) / flow:.1e} of {flow:.3g} J; {wall:.1f} s wall")
        rows[k_S] = (res.time, e)
    (a, _), (b, shape_b) = held(sc, system, U_A), held(sc, system, U_B)
    free = per_chamber({"kind": "constant", "value": 0.0})
    res = simulate_closed_loop(free, ControllerSpec(shape_profiles=((0.0, a), (0.4, a), (0.7, b))), t_end=1.5,
                               system=system)
    e = rms(res, shape_b)
    print(f"morph 0.4 -> 0.7 s: shape error to the second profile {e[np.argmin(np.abs(res.time - 0.7))]:.2e} L at "
          f"0.7 s, {e[np.argmin(np.abs(res.time - 1.0))]:.2e} at 1.0 s, {e[-1]:.2e} at 1.5 s; voltages held "
          f"{np.round(res.info['shape_profiles'][-1]['voltages'], 1).tolist()} V")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        simulate_closed_loop(free, ControllerSpec(shape=tuple(2 * x for x in a)), t_end=0.05, system=system)
        data = copy.deepcopy(dict(load_yaml(SCENARIOS / "paper-6-chambers-tip-load.yaml")))
        data["inputs"] = {"u_H": {"kind": "constant", "value": 0.0}, "tip_force": {"kind": "constant", "value": 0.0}}
        simulate_closed_loop(pb.Scenario.from_dict(data), ControllerSpec(shape=a), t_end=0.05)
    for w in caught:
        print(f"{w.category.__name__}: {w.message}")
    with open(out / "shape_control.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["time", "shape_error_integral", "shape_error_proportional"])
        t2, e2 = rows[2.0]
        _, e0 = rows[0.0]
        for row in zip(t2, e2, e0):
            writer.writerow([f"{v:.6g}" for v in row])
    print(f"wrote {out / 'shape_control.csv'}")


if __name__ == "__main__":
    main()
