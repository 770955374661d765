"""``phs-blocks sweep [SCENARIO] --vary KEY=VALUES [--vary ...] [--samples N --seed S] [--zip]
[--scheduler tcp://HOST:PORT | --workers N] [--save-runs] [--resume] [--out DIR]``.

Every name, value and variant is read before anything runs, so a bad ``--vary`` exits with
status 2 and one line naming the key, writing nothing. The variants run in threads of this
process (one per core), or on a Dask scheduler's workers. Progress: a bar over the variants on
a terminal, with the variants per second. The rows are journalled to
``DIR/sweep.partial.jsonl`` as they finish; ``--resume`` runs only what an interrupted sweep
did not finish.
"""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Callable

VALUES_HELP = ("VALUES: a,b,c | start:stop:num | log:start:stop:num | normal(mean,sd) | uniform(lo,hi) "
               "(quote it in the shell)")


def register(subparsers) -> None:
    """Add the ``sweep`` subcommand."""
    p = subparsers.add_parser(
        "sweep", help="run many variants of a scenario, on this machine's cores or a Dask cluster; one table "
                      "row per variant",
        description="Parameter sweeps and Monte Carlo studies: every combination of the --vary values (or the "
                    "draws of a distribution) is a variant, validated like a scenario, run in threads of this "
                    "process (one per core) or on a Dask scheduler's workers, and summarised in one row of "
                    "sweep.csv. See docs/sweep.md.",
        epilog=VALUES_HELP)
    p.add_argument("scenario", nargs="?", help="scenario YAML (default: the shipped paper scenario)")
    p.add_argument("--vary", action="append", required=True, metavar="KEY=VALUES",
                   help="a parameter and its values, repeatable. KEY: model.md names (E, a_K; K_f for every "
                        "chamber), one chamber's chambers[2].K_f (0-based) = K_f_3 (1-based), chambers[*].eta, "
                        "or a key path such as inputs.u_H.amplitude. " + VALUES_HELP)
    p.add_argument("--samples", type=int, help="draws from the distributions (Monte Carlo)")
    p.add_argument("--seed", type=int, help="seed of the draws (default: a fresh one, kept in sweep.json)")
    p.add_argument("--zip", action="store_true", help="zip the lists (equal lengths) instead of a full factorial")
    p.add_argument("--metrics", help="comma-separated metric columns (default: all of them)")
    p.add_argument("--static", action="store_true",
                   help="solve each variant's equilibrium instead of running it (characteristic curves: "
                        "tip_deflection, tip_rotation, tip_x, tip_y, H per variant)")
    p.add_argument("--hold", choices=("peak", "end"),
                   help="with --static: hold each input at its largest value over the run (default; a "
                        "pulse's amplitude) or at its value at t_end")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask scheduler's workers")
    where.add_argument("--workers", type=int, help="threads on this machine (default: one per core)")
    p.add_argument("--save-runs", action="store_true", help="also write every run's results to DIR/runs/")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted sweep into the same --out: run only the variants its journal "
                        "(DIR/sweep.partial.jsonl) does not hold; a Monte Carlo study takes the journal's seed")
    p.add_argument("--out", default="sweep", help="output folder (default: ./sweep)")
    p.add_argument("--no-plots", action="store_true", help="write only sweep.csv and sweep.json")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)


def parse_vary(items: list[str]) -> dict[str, str]:
    """``["K_f=2:4:5", ...]`` -> ``{"K_f": "2:4:5", ...}``."""
    from ..core.errors import SweepError

    vary: dict[str, str] = {}
    for item in items:
        key, sep, values = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise SweepError(f"expected KEY=VALUES, got {item!r}", "--vary")
        if key in vary:
            raise SweepError("is given twice", f"--vary {key}")
        vary[key] = values
    return vary


def cmd_sweep(args: argparse.Namespace) -> int:
    from ..scenario.shipped import shipped_scenario
    from ..core.errors import PhsBlocksError
    from ..core.paths import writable_folder
    from ..scenario import load_scenario
    from .files import JOURNAL, write_sweep
    from .journal import journal_seed
    from .study import execute, plan

    if args.workers is not None and args.workers < 1:
        raise PhsBlocksError(f"must be at least 1, got {args.workers}", "--workers")
    if args.hold and not args.static:
        raise PhsBlocksError("holds the inputs of a static sweep: give --static too", "--hold")
    out = writable_folder(args.out, "--out")  # before anything runs: a file, a folder that takes none
    scenario = load_scenario(args.scenario if args.scenario else shipped_scenario())
    metrics = [m.strip() for m in args.metrics.split(",")] if args.metrics else None
    journal = out / JOURNAL
    if args.resume and args.seed is None:
        args.seed = journal_seed(journal)
    sweep_plan = plan(scenario, parse_vary(args.vary), args.samples, metrics, seed=args.seed,
                      combine="zip" if args.zip else "grid", keep_results=args.save_runs,
                      static=args.static, hold=args.hold or "peak")
    invalid = sum(v is None for v in sweep_plan.variants)
    if args.scheduler:
        where = f"the scheduler {args.scheduler}"
    else:
        n = args.workers or os.cpu_count() or 1
        where = f"{n} thread" + ("s" if n != 1 else "")
    print(f"sweep of {scenario.name}: {describe_plan(sweep_plan)}"
          + (f" ({invalid} invalid)" if invalid else "") + f" on {where}", flush=True)
    runs = Path(tempfile.mkdtemp(prefix="phs-sweep-runs-")) if args.save_runs else None
    progress, close = _progress(len(sweep_plan.variants) - invalid, args.quiet)
    try:
        result = execute(sweep_plan, args.scheduler, workers=args.workers, save_runs=runs, progress=progress,
                         journal=journal, resume=args.resume)
        close()
        files = write_sweep(result, out, plots=not args.no_plots, extra={"command": command_line(args)})
        journal.unlink(missing_ok=True)  # sweep.csv holds every row now
        if runs is not None:
            target = out / "runs"
            if target.exists():
                shutil.rmtree(target)
            shutil.move(str(runs), target)
            files.append(target)
            runs = None
    finally:
        close()
        if runs is not None:
            shutil.rmtree(runs, ignore_errors=True)
    print(summary(result))
    print("wrote " + ", ".join(str(f) for f in files))
    return 0


def command_line(args: argparse.Namespace) -> str:
    """The command that repeats this sweep (with its seed, when it drew any)."""
    words = ["phs-blocks", "sweep"] + ([args.scenario] if args.scenario else [])
    for item in args.vary:
        words += ["--vary", item]
    for option, value in (("--samples", args.samples), ("--seed", args.seed), ("--metrics", args.metrics),
                          ("--scheduler", args.scheduler), ("--workers", args.workers)):
        if value is not None:
            words += [option, str(value)]
    words += [flag for flag, on in (("--zip", args.zip), ("--static", args.static), ("--save-runs", args.save_runs))
              if on]
    if args.hold:
        words += ["--hold", args.hold]
    return shlex.join([*words, "--out", args.out])


def describe_plan(sweep_plan) -> str:
    """``"K_f (5 values) x inputs.u_H.amplitude (2 values): 10 variants"``."""
    from .values import Distribution

    parts = [f"{a.key} ~ {a.spec}" if isinstance(a, Distribution) else f"{a.key} ({len(a.values)} values)"
             for a in sweep_plan.axes]
    joiner = " zipped with " if sweep_plan.combine == "zip" else " x "
    draws = f", {sweep_plan.samples} draws (seed {sweep_plan.seed})" if sweep_plan.monte_carlo else ""
    return f"{joiner.join(parts)}{draws}: {len(sweep_plan.variants)} variants"


def summary(result) -> str:
    """Counts, the first errors, and where the peak tip deflection was largest."""
    import numpy as np

    table = result.table
    ok = table.ok
    resumed = int(result.cluster.get("resumed", 0))
    ran = len(table) - resumed
    rate = f", {ran / result.wall_time:.1f} variants/s" if result.wall_time > 0 and ran > 0 else ""
    lines = [f"{int(ok.sum())} of {len(table)} variants ran in {result.wall_time:.1f} s "
             f"on {result.cluster.get('threads', '?')} worker threads{rate}"
             + (f" ({resumed} from the journal of the interrupted sweep)" if resumed else "")]
    failed = result.failed
    for i in failed[:5]:
        lines.append(f"  variant {i} ({_values(result, i)}): {table[i]['error']}")
    if len(failed) > 5:
        lines.append(f"  ... and {len(failed) - 5} more (the error column of sweep.csv)")
    column = "tip_deflection" if result.plan.static else "peak_tip_deflection"
    if column in table and ok.any():
        peaks = np.abs(table[column])
        i = int(np.nanargmax(np.where(ok, peaks, np.nan)))
        what = "static" if result.plan.static else "peak"
        lines.append(f"largest {what} tip deflection: {table[i][column] * 1e3:.6g} mm "
                     f"(variant {i}: {_values(result, i)})")
    return "\n".join(lines)


def _values(result, i: int) -> str:
    row = result.table[i]
    return ", ".join(f"{k} = {row[k]:g}" if isinstance(row[k], float) else f"{k} = {row[k]}" for k in result.keys)


def _progress(total: int, quiet: bool) -> tuple[Callable[[int, int], None] | None, Callable[[], None]]:
    """A tqdm bar over the variants on a terminal (made at the first finished variant, once the
    cluster runs), else nothing."""
    if quiet or not sys.stderr.isatty():
        return None, lambda: None
    try:
        from tqdm import tqdm
    except ImportError:
        return None, lambda: None
    state: dict = {}

    def update(done: int, _total: int) -> None:
        if "bar" not in state:  # tqdm's rate: variants per second
            state["bar"] = tqdm(total=total, unit="variant", desc="sweep", leave=False, smoothing=0.1)
        bar = state["bar"]
        bar.update(done - bar.n)

    def close() -> None:
        bar = state.pop("bar", None)
        if bar is not None:
            bar.close()

    return update, close
