"""``phs-blocks equilibrium``: the static rest state of a scenario under constant inputs."""

from __future__ import annotations

import argparse

import numpy as np

from .core.errors import PhsBlocksError
from .core.options import parse_assignments


def parse_settings(text: str | None) -> dict[str, float]:
    """``"u_H=5000,tip_force=0"`` -> ``{"u_H": 5000.0, "tip_force": 0.0}``
    (:func:`phs_blocks.core.options.parse_assignments`: a name given twice is refused)."""
    return parse_assignments(text, "--set")


def cmd_equilibrium(args: argparse.Namespace) -> int:
    from .run_files import check_output_folder, write_equilibrium
    from .scenario import load_scenario, resolve_scenario

    sc = load_scenario(resolve_scenario(args.scenario))
    values = parse_settings(args.set)
    out = check_output_folder(args.out)
    if sc.beam is None:
        raise PhsBlocksError("the low-scale model has no strip to bend into a shape; give a beam scenario",
                             args.scenario)
    result = sc.equilibrium(values)
    inputs = ", ".join(f"{n} = {result[n][0]:g}" for n in sc.build().input_names)
    print(f"scenario {sc.name}: equilibrium under {inputs}")
    print(f"tip_x = {result['tip_x'][0]:.6g} m, tip_y = {result['tip_y'][0]:.6g} m, "
          f"tip_rotation = {result['tip_rotation'][0]:.6g} rad ({np.degrees(result['tip_rotation'][0]):.4g} deg)")
    files = write_equilibrium(sc, result, out, plots=not args.no_plots)
    print("wrote " + ", ".join(str(f) for f in files))
    return 0


def register(sub) -> None:
    p = sub.add_parser(
        "equilibrium", help="the static rest state under constant inputs; equilibrium.csv and shape.png",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Solve the static equilibrium directly (Newton with continuation in the load, from rest), "
                    "under the inputs' values at t_end or the values given with --set. Prints tip_x, tip_y and "
                    "tip_rotation; writes DIR/equilibrium.csv (the columns of results.csv, one row) and "
                    "DIR/shape.png.",
        epilog="examples:\n  phs-blocks equilibrium paper-6-chambers-curl\n"
               "  phs-blocks equilibrium paper-6-chambers-pulse --set u_H=1000,tip_force=0 --out eq")
    p.add_argument("scenario", nargs="?", help="scenario YAML or shipped name (default: the paper scenario)")
    p.add_argument("--set", metavar="NAME=VALUE,...", help="input values (default: each input's value at t_end)")
    p.add_argument("--out", default="equilibrium", metavar="DIR", help="output folder (default: ./equilibrium)")
    p.add_argument("--no-plots", action="store_true", help="write only equilibrium.csv")
    p.set_defaults(func=cmd_equilibrium)
