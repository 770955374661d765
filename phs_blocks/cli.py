"""The ``phs-blocks`` command line: a thin shell over scenarios.

User errors (bad scenario, missing file, bad data, an output folder that cannot be written) print
one line and exit with status 2; no traceback, nothing written.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from typing import TYPE_CHECKING, Callable, Sequence

from ._version import __version__
from .core.errors import PhsBlocksError

if TYPE_CHECKING:
    from .scenario import Scenario

# The commands import what they run when they run (``phs-blocks --help`` loads no numpy).

EXIT_USER_ERROR = 2

EXAMPLES = """\
examples:
  phs-blocks scenarios                          list the scenarios shipped with the package
  phs-blocks simulate                           the paper's actuator, a 1 kV pulse -> results/
  phs-blocks simulate paper-6-chambers-negative --out negative
                                                a shipped scenario by name
  phs-blocks simulate my.yaml --out runs/a      your own scenario (start from a shipped one)
  phs-blocks check my.yaml                      validate; print the graph, state layout, structure
  phs-blocks synthesize paper-6-chambers-pulse -o measured.csv --set L_ind=100 --noise 0.01
                                                synthetic measurements to try identification on
  phs-blocks identify paper-6-chambers-pulse --data measured.csv --params L_ind,K_f
  phs-blocks fmu build -o actuator.fmu          an FMI 2.0 co-simulation FMU

A SCENARIO is a YAML file or the name of a shipped one. Docs: README.md,
docs/getting-started.md (every command, in order), docs/scenario-reference.md (every key and
unit), docs/model.md, docs/identification.md, docs/fmu.md.
"""


def wrap_help(text: str, width: int = 88) -> str:
    """A help paragraph wrapped for a terminal (the raw formatter keeps the examples' layout)."""
    import textwrap

    return textwrap.fill(text, width)


def _scenario(path: str | None) -> Scenario:
    from .scenario import load_scenario, resolve_scenario

    return load_scenario(resolve_scenario(path))


def cmd_scenarios(args: argparse.Namespace) -> int:
    from .scenario import DEFAULT_SCENARIO, load_yaml, shipped_scenario, shipped_scenarios

    names = shipped_scenarios()
    width = max(len(n) for n in names)
    for name in names:
        data = load_yaml(shipped_scenario(name))
        description = data.get("description", "") if isinstance(data, dict) else ""
        print(f"{name:<{width}}  {description}")
    print(f"\nrun one by name: phs-blocks simulate {DEFAULT_SCENARIO}; start your own from a copy of one in "
          f"{shipped_scenario().parent}")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    from .core.structure_checks import structure_report
    from .core.system import describe_layout
    from .simulate import state_scales

    sc = _scenario(args.scenario)
    model = sc.interconnection()
    model.check()
    system = model.assemble()
    print(model.describe())
    print()
    print(f"state layout ({system.n_states} states; inputs {', '.join(system.input_names)}):")
    print(describe_layout(system))
    print()
    print(structure_report(system, state_scales(system, {name: 1.0 for name in system.input_names})))
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from .run_files import check_output_folder, write_run

    sc = _scenario(args.scenario)
    if args.method:
        from dataclasses import replace

        sc = sc.replace(simulation=replace(sc.simulation, method=args.method))
    out = check_output_folder(args.out)
    result = sc.simulate(progress=_progress(sc.simulation.t_end, args.quiet))
    written = write_run(sc, result, out, plots=not args.no_plots, animate=args.animate)
    kind = f"{sc.model} model" if sc.chambers else ("a strip without chambers" if sc.beam is not None
                                                    else "a sheet without chambers")
    print(f"scenario {sc.name}: {kind}, {result.info['states']} states")
    print(result.summary())
    _warn_energy_balance(result)
    if written.replaced or written.removed:
        removed = f"; removed the earlier {', '.join(written.removed)}" if written.removed else ""
        print(f"replaced the earlier {', '.join(written.replaced)} in {out}{removed}")
    print("wrote " + ", ".join(str(f) for f in written.files))
    return 0


#: A run whose energy balance is off by more than this fraction of max(|E_supplied|, H) is flagged
#: when it does not say its rtol (otherwise: more than AUDIT_FACTOR x rtol).
ENERGY_WARNING = 1e-3


def _warn_energy_balance(result) -> None:
    if "H" not in result or result.audit_scale == 0:
        return
    from .simulate.run import AUDIT_FACTOR

    error = result.relative_energy_residual
    rtol = result.info.get("rtol")
    limit = ENERGY_WARNING if rtol is None else AUDIT_FACTOR * rtol
    if error > limit:
        print(f"warning: the energy balance is off by {error:.2g} of max(|E_supplied|, H) "
              f"(more than {limit:.2g}): do not trust these results; {_likely_cause(result, error)}",
              file=sys.stderr)


def _likely_cause(result, error: float) -> str:
    """What most likely broke the audit of a run."""
    rtol = result.info.get("rtol")
    if error >= 0.1 or rtol is None:
        return ("likely a stiff or ill-scaled model (a parameter at an extreme magnitude?): check the "
                "parameters, then try a smaller rtol or simulation.method: discrete_gradient")
    return (f"likely the tolerance is too loose for this drive (rtol {rtol:g}): lower simulation.rtol, or use "
            "simulation.method: discrete_gradient, whose balance is exact at every step")


def _progress(t_end: float, quiet: bool) -> Callable[[float], None] | None:
    """A tqdm bar on a terminal, after the run has taken a couple of seconds; else nothing."""
    if quiet or not sys.stderr.isatty():
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    import time

    start = time.perf_counter()
    state: dict = {}

    def update(t: float) -> None:
        if "bar" not in state:
            if time.perf_counter() - start < 2.0:
                return
            state["bar"] = tqdm(total=t_end, unit="s", unit_scale=True, desc="simulating", leave=False)
        bar = state["bar"]
        bar.update(t - bar.n)
        if t >= t_end:
            bar.close()

    return update


#: Subcommands living in their own modules: each has ``register(subparsers)``.
EXTENSIONS = ("phs_blocks.equilibrium_command", "phs_blocks.identify.synthetic", "phs_blocks.identify.command",
              "phs_blocks.fmu.command", "phs_blocks.sweeps.command",
              "phs_blocks.inverse_design.command", "phs_blocks.completion")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="phs-blocks", epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter,
        description=wrap_help("Port-Hamiltonian models of soft actuators (curling HASEL chambers on an "
                              "Euler-Bernoulli strip): check and simulate scenarios, identify parameters from "
                              "measurements, export FMUs."))
    parser.add_argument("--version", action="version", version=f"phs-blocks {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("scenarios", help="list the scenarios shipped with the package",
                       description=wrap_help("List the shipped scenarios; run one by name: phs-blocks simulate NAME."))
    p.set_defaults(func=cmd_scenarios)
    p = sub.add_parser(
        "check", help="validate a scenario and print its assembled graph and state layout",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=wrap_help("Validate a scenario; print the interconnection graph (blocks, ports, connections, "
                              "shared states), the state layout and the structure checks (J = -J^T, R = R^T >= 0)."),
        epilog="examples:\n  phs-blocks check\n  phs-blocks check low-scale-4-chambers\n  phs-blocks check my.yaml")
    p.add_argument("scenario", nargs="?", help="scenario YAML or shipped name (default: the paper scenario)")
    p.set_defaults(func=cmd_check)
    p = sub.add_parser(
        "simulate", help="run a scenario; write results.csv, its units and plots",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=wrap_help("Run a scenario and write DIR/results.csv (SI units; units per column in "
                              "DIR/results.units.json) and the plots tip.png (or angles.png), profile.png, "
                              "energy.png. An earlier run's files in DIR are replaced as a set."),
        epilog="examples:\n  phs-blocks simulate\n  phs-blocks simulate paper-6-chambers-negative --out negative\n"
               "  phs-blocks simulate my.yaml --out runs/a --no-plots")
    p.add_argument("scenario", nargs="?", help="scenario YAML or shipped name (default: the paper scenario)")
    p.add_argument("--out", default="results", metavar="DIR", help="output folder (default: ./results)")
    p.add_argument("--no-plots", action="store_true", help="write only results.csv and results.units.json")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--animate", action="store_true", help="also write shape.gif, the strip's shape over the run")
    p.add_argument("--method", choices=("radau", "discrete_gradient"),
                   help="integrator, in place of the scenario's simulation.method (docs/integrators.md)")
    p.set_defaults(func=cmd_simulate)
    for module in EXTENSIONS:
        try:
            register = importlib.import_module(module).register
        except ModuleNotFoundError as err:
            if err.name is not None and module.startswith(err.name):
                continue  # that part of the package is not installed in this build
            raise
        register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if getattr(args, "scenario", None) is not None:  # every command takes a file or a shipped name
            from .scenario.shipped import resolve_scenario

            args.scenario = str(resolve_scenario(args.scenario))
        return args.func(args)
    except PhsBlocksError as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into e.g. `head`: stop quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
