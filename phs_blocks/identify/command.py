"""``phs-blocks identify SCENARIO --data MEASURED.csv --params L_ind,a_M,... [--validate OTHER.csv]
[--jobs N | --scheduler tcp://HOST:PORT] [--out DIR]``.

Checks the scenario, the parameter list and both data files before it starts, so bad input
exits with status 2 and one line, writing nothing. Progress: a bar on a terminal (with tqdm), a
line per iteration otherwise.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Callable

from .fit import Progress


def register(subparsers) -> None:
    """Add the ``identify`` subcommand."""
    p = subparsers.add_parser(
        "identify", help="identify parameters from measured tip deflections (Levenberg-Marquardt)",
        description="Identify physical parameters of a scenario from a measured tip deflection: Levenberg-Marquardt "
                    "in log-parameters from the scenario's values, with standard errors, correlations and an "
                    "identifiability report. See docs/identification.md.")
    p.add_argument("scenario", help="scenario YAML (its values are the starting point)")
    p.add_argument("--data", required=True, help="CSV with time, one column per input (e.g. u_H) and tip_deflection")
    p.add_argument("--params", required=True,
                   help="comma-separated names: beam E, rho, A, I, a_M, a_K; chamber ones shared (K_f) or per "
                        "chamber (chambers[3].K_f, 0-based)")
    p.add_argument("--validate", metavar="OTHER.csv", help="validation data: report the identified model's fit")
    p.add_argument("--out", default="identification", help="output folder (default: ./identification)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--jobs", "--workers", dest="jobs", type=int, default=None,
                       help="threads for the simulations (default: number of cores)")
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help="run the simulations on this Dask scheduler's workers (docs/sweep.md)")
    p.add_argument("--max-iterations", type=int, default=50, help="residual evaluations per fit (default 50)")
    p.add_argument("--input-tolerance", type=float, default=2e-3,
                   help="measured inputs are reduced to their breakpoints within this fraction of their peak "
                        "(or 3 noise standard deviations); 0 keeps every sample (default 2e-3)")
    p.add_argument("--max-uncertainty", type=float, default=0.1,
                   help="directions known worse than this (relative) are unidentifiable and held at the start "
                        "values (default 0.1)")
    p.add_argument("--no-plots", action="store_true", help="write only identified.yaml and report.json")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=cmd_identify)


def cmd_identify(args: argparse.Namespace) -> int:
    from ..core.errors import PhsBlocksError
    from ..core.paths import writable_folder
    from ..scenario import load_scenario
    from .data import read_data
    from .fit import identify
    from .parameters import parse_parameters
    from .report import summary, write_outputs

    jobs = args.jobs if args.jobs is not None else os.cpu_count() or 1
    for option, value, low in (("--jobs", jobs, 1), ("--max-iterations", args.max_iterations, 1)):
        if value < low:
            raise PhsBlocksError(f"must be at least {low}, got {value}", option)
    if not 0 <= args.input_tolerance < 1:
        raise PhsBlocksError(f"must be in [0, 1), got {args.input_tolerance:g}", "--input-tolerance")
    if not 0 < args.max_uncertainty < float("inf"):
        raise PhsBlocksError(f"must be a positive finite relative uncertainty (e.g. 0.1; a large value such as 1e6 "
                             f"holds nothing), got {args.max_uncertainty:g}", "--max-uncertainty")
    out = writable_folder(args.out, "--out")  # before anything runs: a file, a folder that takes none
    scenario = load_scenario(args.scenario)
    parameters = parse_parameters(args.params, scenario)
    data = read_data(args.data, scenario)
    validation = read_data(args.validate, scenario) if args.validate else None
    where = f"the Dask scheduler {args.scheduler}" if args.scheduler else (
        f"{jobs} process" + ("es" if jobs > 1 else ""))
    print(f"identify {', '.join(p.name for p in parameters)} of {scenario.name} from {data.source} "
          f"({data.time.size} samples) on {where}")
    progress, close = _progress(args.quiet)
    try:
        result = identify(scenario, data, parameters, validation=validation, jobs=jobs, scheduler=args.scheduler,
                          input_tolerance=args.input_tolerance, max_uncertainty=args.max_uncertainty,
                          max_iterations=args.max_iterations, progress=progress)
    finally:
        close()
    files, skipped = write_outputs(result, out, plots=not args.no_plots)
    for c in result.experiment.inputs:
        print(f"input {c.name}: {c.samples} samples -> {c.breakpoints} breakpoints "
              f"(noise {c.noise_std:.3g}, rms deviation {c.rms_deviation:.3g})")
    print(summary(result))
    if skipped:
        print(skipped)
    print("wrote " + ", ".join(str(f) for f in files))
    return 0


def _progress(quiet: bool) -> tuple[Callable[[Progress], None] | None, Callable[[], None]]:
    """A tqdm bar on a terminal (if tqdm is installed), else a line per iteration on stdout.

    The bar is made at the first iteration, once the worker processes exist (tqdm runs a
    monitor thread, and the workers are forked), and closed when the fit is done.
    """
    if quiet:
        return None, lambda: None
    tqdm = None
    if sys.stderr.isatty():
        try:
            from tqdm import tqdm
        except ImportError:
            tqdm = None
    state: dict = {}

    def say(line: str) -> None:
        if "bar" in state:
            state["bar"].write(line)
        else:
            print(line, flush=True)

    def close() -> None:
        bar = state.pop("bar", None)
        if bar is not None:
            bar.close()

    def show(p: Progress) -> None:
        values = "  ".join(f"{k} {v:.5g}" for k, v in p.values.items())
        if p.stage == "start":
            say(f"start: fit {p.fit:.3f} %  ({values})")
        elif p.stage == "analysis" and p.analysis is not None:
            where = "at the start values" if p.iteration == 0 else f"after iteration {p.iteration}"
            for ridge in p.analysis.ridges:
                say(f"  {where}: {ridge.describe()}")
        elif p.stage == "iteration" and tqdm is not None:
            if "bar" not in state:
                state["bar"] = tqdm(desc="identify", unit="it", leave=False)
            state["bar"].update(1)
            state["bar"].set_postfix_str(f"fit {p.fit:.3f} %, {p.simulations} simulations")
        elif p.stage == "iteration":
            say(f"iteration {p.iteration}: fit {p.fit:.3f} %  {values}  [{p.simulations} simulations, "
                f"{p.elapsed:.1f} s]")
        elif p.stage == "done":
            close()

    return show, close
