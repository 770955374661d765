"""IDA-PBC against the shipped PI tip controller on identical plants, in one harness.

    python tools/control_comparison.py [--out DIR] [--json OUT.json] [--no-plot]

Both laws run sampled (zero-order hold, 5 ms; the PI law is ``phs_blocks.control.pi``'s, which
the PI controller FMU runs too, gains Kp 1e5 V/m, Ki 6e5 V/(m s), Kt 6 1/s) on the paper's
actuator (one voltage, 0-1000 V):

* ``step``: a 2 mm tip step at 0.1 s, 4 s;
* ``load``: hold 1.5 mm, a -0.2 mN tip load from 1 s on, 4 s;
* ``K_f +-30 %``, ``alpha +-30 %``: the step, on a plant whose K_f or alpha differs from the
  controller's model (the IDA-PBC's family and inversion use the nominal values).

Prints a markdown table: rise time (10-90 %), overshoot (for the load task: the largest
deviation after the load), settling time (into the 2 % band, after the step or the load),
steady-state error (mean over the last 0.5 s), electrical energy drawn from the amplifier.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PERIOD = 0.005


def scenario(**values):
    import copy

    import phs_blocks as pb
    from phs_blocks.scenario.yaml_io import load_yaml

    data = copy.deepcopy(dict(load_yaml(ROOT / "phs_blocks/scenarios/paper-6-chambers-tip-load.yaml")))
    data["inputs"] = {"u_H": {"kind": "constant", "value": 0.0}, "tip_force": {"kind": "constant", "value": 0.0}}
    sc = pb.Scenario.from_dict(data)
    return sc.with_values(values) if values else sc


def metrics(res, r: float, t_on: float, t_load: float | None = None) -> dict:
    t, y = res.time, res["tip_deflection"]
    after = t >= t_on
    tt, yy = t[after], y[after]
    rise = None
    if (yy >= 0.9 * r).any() and (yy >= 0.1 * r).any():
        rise = float(tt[np.argmax(yy >= 0.9 * r)] - tt[np.argmax(yy >= 0.1 * r)])
    start = t_load if t_load is not None else t_on
    out = np.abs(y - r) > 0.02 * r
    out &= t >= start
    settle = float(t[np.nonzero(out)[0][-1]] - start) if out.any() else 0.0
    if out.any() and out[-1]:
        settle = None
    last = t >= t[-1] - 0.5
    if t_load is not None:  # the load task: the deviation the load causes, not an overshoot
        rise = None
        peak = float(np.max(np.abs(y[t >= start] - r)) / r * 100)
    else:
        peak = float(max(0.0, (y[t >= start].max() - r) / r * 100))
    return {"rise_s": rise, "overshoot_pct": peak,
            "settling_s": settle, "steady_error_pct": float(np.mean(y[last] - r) / r * 100),
            "energy_J": float(res["E_electric"][-1]), "u_max_V": float(res["u_H"].max())}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="results/control_comparison")
    parser.add_argument("--json")
    parser.add_argument("--no-plot", action="store_true")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from phs_blocks.control import ControllerSpec
    from phs_blocks.scenario import simulate_closed_loop
    from phs_blocks.simulate.signals import Constant, Step

    nominal = scenario()
    tasks = {"step": (nominal, Step(2e-3, 0.1), None, 2e-3, 0.1, None),
             "load": (nominal.replace(inputs=(("u_H", Constant(0.0)), ("tip_force", Step(-2e-4, 1.0)))),
                      Constant(1.5e-3), None, 1.5e-3, 0.0, 1.0)}
    for name, key in (("K_f", "K_f"), ("alpha", "alpha")):
        for f in (0.7, 1.3):
            base = getattr(nominal.chambers[0], key)
            tasks[f"{name} {'+' if f > 1 else '-'}30 %"] = (scenario(**{key: base * f}), Step(2e-3, 0.1), nominal,
                                                           2e-3, 0.1, None)
    rows, runs = [], {}
    for task, (plant, reference, model, r, t_on, t_load) in tasks.items():
        for kind in ("ida_pbc", "pi"):
            spec = ControllerSpec(kind=kind, reference=reference, period=PERIOD)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = simulate_closed_loop(plant, spec, t_end=4.0, model=model)
            m = metrics(res, r, t_on, t_load)
            rows.append({"task": task, "controller": kind, **m})
            runs[(task, kind)] = res
            print(task, kind, m, flush=True)
    fmt = lambda v, f: "-" if v is None else format(v, f)  # noqa: E731
    print("\n| task | controller | rise (s) | overshoot (%) (load: peak deviation) | settling 2 % (s) "
          "| steady error (%) | energy (MJ) |")
    print("|---|---|---|---|---|---|---|")
    for row in rows:
        name = "IDA-PBC" if row["controller"] == "ida_pbc" else "PI"
        print(f"| {row['task']} | {name} | {fmt(row['rise_s'], '.3f')} "
              f"| {row['overshoot_pct']:.1f} | {fmt(row['settling_s'], '.2f')} | {row['steady_error_pct']:+.2f} "
              f"| {row['energy_J'] / 1e6:.1f} |")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    if not args.no_plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 8))
        for kind, style in (("ida_pbc", "-"), ("pi", "--")):
            for task, color in (("step", "C0"), ("load", "C1")):
                res = runs[(task, kind)]
                axes[0].plot(res.time, res["tip_deflection"] * 1e3, style, color=color, label=f"{task}, {kind}")
                axes[1].plot(res.time, res["u_H"], style, color=color)
                axes[2].plot(res.time, res["E_electric"] / 1e6, style, color=color)
        axes[0].plot(runs[("step", "ida_pbc")].time, runs[("step", "ida_pbc")]["reference"] * 1e3, "k:", lw=1,
                     label="step reference")
        axes[0].set_ylabel("tip (mm)")
        axes[0].legend(fontsize=7)
        axes[1].set_ylabel("u_H (V)")
        axes[2].set_ylabel("electrical energy (MJ)")
        axes[2].set_xlabel("time (s)")
        fig.tight_layout()
        fig.savefig(out / "comparison.png", dpi=110)
        print(f"wrote {out / 'comparison.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
