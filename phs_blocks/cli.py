"""The ``phs-blocks`` command line: a thin shell over scenarios.

User errors (bad scenario, missing file, bad data) print one line and exit with status 2; no
traceback, nothing written.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from importlib import resources
from pathlib import Path
from typing import Callable, Sequence

from .core.errors import PhsBlocksError

EXIT_USER_ERROR = 2


def shipped_scenario(name: str = "paper-6-chambers-pulse") -> Path:
    """Path of a scenario shipped inside the package."""
    return Path(str(resources.files("phs_blocks") / "scenarios" / f"{name}.yaml"))


def _scenario(path: str | None):
    from .scenario import load_scenario

    return load_scenario(path if path else shipped_scenario())


def cmd_check(args: argparse.Namespace) -> int:
    from .core.checks import structure_report
    from .core.system import describe_layout

    sc = _scenario(args.scenario)
    model = sc.interconnection()
    model.check()
    system = model.assemble()
    print(model.describe())
    print()
    print(f"state layout ({system.n_states} states; inputs {', '.join(system.input_names)}):")
    print(describe_layout(system))
    print()
    print(structure_report(system))
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from .reporting import write_run

    sc = _scenario(args.scenario)
    out = Path(args.out)
    result = sc.simulate(progress=_progress(sc.simulation.t_end, args.quiet))
    files = write_run(sc, result, out, plots=not args.no_plots)
    print(f"scenario {sc.name}: {sc.model} model, {result.info['states']} states")
    print(result.summary())
    print("wrote " + ", ".join(str(f) for f in files))
    return 0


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
EXTENSIONS = ("phs_blocks.fmu.command", "phs_blocks.identify.command", "phs_blocks.sweeps.command")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="phs-blocks", description="Port-Hamiltonian soft-actuator models.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("check", help="validate a scenario and print its assembled graph and state layout")
    p.add_argument("scenario", nargs="?", help="scenario YAML (default: the shipped paper scenario)")
    p.set_defaults(func=cmd_check)
    p = sub.add_parser("simulate", help="run a scenario; write results.csv and plots")
    p.add_argument("scenario", nargs="?", help="scenario YAML (default: the shipped paper scenario)")
    p.add_argument("--out", default="results", help="output folder (default: ./results)")
    p.add_argument("--no-plots", action="store_true", help="write only results.csv")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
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
