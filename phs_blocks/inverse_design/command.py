"""``phs-blocks design SCENARIO --target TARGET.csv --vary KEY=LO:HI [--vary ...] [--pareto] --out DIR``.

Every argument, the target file and the variables are read and checked before the design
starts, so a bad one exits with status 2 and one line naming it, writing nothing.
"""

from __future__ import annotations

import argparse
import sys
import textwrap

EPILOG = """\
examples:
  phs-blocks design my.yaml --target target.csv --vary inputs.u_A.value=0:30000 \\
      --vary inputs.u_B.value=0:30000 --out design
  phs-blocks design my.yaml --target target.csv --vary 'chambers[*].start=0:0.12' \\
      --vary inputs.u_H.amplitude=0:20000 --out design          (placements too)
  phs-blocks design my.yaml --tip 0.03,0.08,2.5 --vary n_inputs=1:3 --u-max 20000 --out design
  phs-blocks design my.yaml --target target.csv --vary inputs.u_A.value=0:30000 --pareto --out front

TARGET.csv: columns s (m along the undeformed strip from the clamp), x, y (m, the wanted
position at equilibrium, clamp at the origin, strip along +x), optional angle (rad); or
x, y, angle in one row: a tip pose. KEY as for sweep (inputs.u_A.value, chambers[0].start,
chambers[*].start, chambers[2].L_e, K_f, ...), LO:HI its bounds in SI units; n_inputs=LO:HI the
number of independent voltage inputs. docs/design.md explains the method and its limits.
"""


def register(subparsers) -> None:
    """Add the ``design`` subcommand."""
    p = subparsers.add_parser(
        "design", help="inverse design: voltages (and placements, sizes) whose equilibrium holds a target shape",
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG,
        description=textwrap.fill(
            "Find the values of the --vary variables within their bounds whose equilibrium reproduces the target "
            "shape: adjoint gradients of the equilibrium for continuous variables, re-meshing and multistart for "
            "placements. Writes DIR/design.yaml (runs as it is), design.csv (achieved beside target), design.json "
            "(values, history) and design.png.", 88))
    p.add_argument("scenario", help="scenario YAML (a beam scenario, either theory) or shipped name")
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--target", metavar="TARGET.csv", help="the target shape (columns s, x, y[, angle]) or tip pose "
                                                              "(x, y, angle)")
    where.add_argument("--tip", metavar="X,Y[,ANGLE]", help="a tip pose instead of a file: m, m, rad")
    p.add_argument("--vary", action="append", required=True, metavar="KEY=LO:HI",
                   help="a design variable and its bounds, repeatable")
    p.add_argument("--u-max", type=float, metavar="V", help="largest magnitude of every chamber voltage")
    p.add_argument("--min-gap", type=float, default=1e-3, metavar="M",
                   help="least gap of a moved chamber to its neighbours, the clamp and the free end (default 1e-3 m)")
    p.add_argument("--voltage-penalty", type=float, default=0.0, metavar="W",
                   help="weight of the mean squared voltage relative to its bound (default 0)")
    p.add_argument("--energy-penalty", type=float, default=0.0, metavar="W",
                   help="weight of the supplied energy relative to the start design's (default 0)")
    p.add_argument("--hold-time", type=float, default=1.0, metavar="S", help="hold time of the energy penalty (s)")
    p.add_argument("--pareto", nargs="?", const=True, default=False, type=int, metavar="N",
                   help="also the front of shape error against peak voltage (N points, default 8)")
    p.add_argument("--starts", type=int, metavar="N", help="starting layouts when placements vary (default 3)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random starting layouts (default 0)")
    p.add_argument("--tolerance", type=float, default=1e-3, metavar="RMS",
                   help="shape error aimed at, relative to the length (default 1e-3)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--no-plots", action="store_true", help="no design.png / pareto.png")
    p.add_argument("--quiet", action="store_true", help="print only the result")
    p.set_defaults(func=cmd_design)


def parse_vary(items: list[str]) -> dict[str, str]:
    """``["K_f=2:4", ...]`` -> ``{"K_f": "2:4", ...}``."""
    from ..core.errors import DesignError

    vary: dict[str, str] = {}
    for item in items:
        key, sep, bounds = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise DesignError(f"expected KEY=LO:HI, got {item!r}", "--vary")
        if key in vary:
            raise DesignError("is given twice", f"--vary {key}")
        vary[key] = bounds.strip()
    return vary


def parse_tip(text: str):
    from ..core.errors import DesignError
    from .target import Target

    parts = [p.strip() for p in text.split(",")]
    try:
        numbers = [float(p) for p in parts]
    except ValueError:
        numbers = []
    if len(numbers) not in (2, 3) or not all(map(lambda v: v == v and abs(v) != float("inf"), numbers)):
        raise DesignError(f"expected X,Y or X,Y,ANGLE (m, m, rad), got {text!r}", "--tip")
    return Target.tip_pose(*numbers, source="--tip")


def cmd_design(args: argparse.Namespace) -> int:
    from ..core.errors import DesignError
    from ..run_files import check_output_folder
    from ..scenario import load_scenario, resolve_scenario
    from .api import design
    from .files import write_design
    from .target import Target

    sc = load_scenario(resolve_scenario(args.scenario))
    target = parse_tip(args.tip) if args.tip else Target.from_csv(args.target)
    vary = parse_vary(args.vary)
    out = check_output_folder(args.out)
    if args.pareto is not False and args.pareto is not True and args.pareto < 2:
        raise DesignError(f"a front needs at least 2 points, got {args.pareto}", "--pareto")
    for flag, value in (("--u-max", args.u_max), ("--min-gap", args.min_gap), ("--tolerance", args.tolerance),
                        ("--hold-time", args.hold_time)):
        if value is not None and not (value > 0 and value != float("inf")):
            raise DesignError(f"must be a positive number, got {value:g}", flag)
    if args.starts is not None and args.starts < 1:
        raise DesignError(f"must be a whole number >= 1, got {args.starts}", "--starts")
    objective = {"voltage": args.voltage_penalty, "energy": args.energy_penalty, "hold_time": args.hold_time}
    say = None if args.quiet else (lambda line: print(line, flush=True))
    result = design(sc, target, vary, u_max=args.u_max, min_gap=args.min_gap, objective=objective,
                    pareto=args.pareto, starts=args.starts, seed=args.seed, tolerance=args.tolerance, progress=say)
    files = write_design(result, out, plots=not args.no_plots)
    print(f"scenario {sc.name}: shape error {result.rms:.3g} of the length ({result.rms * sc.beam.length:.3g} m), "
          f"peak voltage {result.peak_voltage:.6g} V")
    for key, value in result.values.items():
        print(f"  {key} = {value:.6g}")
    if result.pareto is not None:
        print("pareto front (peak voltage V, rms): " + ", ".join(f"({q.peak_voltage:.4g}, {q.rms:.3g})"
                                                                 for q in result.pareto))
    stats = result.stats
    print(f"{stats['solves']} equilibrium solves ({stats['solve_seconds']:.2f} s), {stats['wall_time']:.1f} s in all; "
          f"{stats['message']}")
    print("wrote " + ", ".join(str(f) for f in files))
    if result.rms > args.tolerance:
        print(f"warning: {stats['message']}", file=sys.stderr)
    return 0
