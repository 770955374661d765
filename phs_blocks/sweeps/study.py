"""Sweeps: many variants of one scenario, validated first, run in threads of this process or on
a Dask cluster, one row each.

:func:`plan` turns a scenario and ``vary`` into variants, each a scenario validated like any
other (nothing is submitted before every name and value has been read); :func:`execute` runs a
plan's valid variants and gathers one row per variant in variant order; :func:`sweep` does
both.
"""

from __future__ import annotations

import datetime
import re
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

from .._version import __version__
from ..scenario import Scenario, load_scenario
from .cluster import Cluster, connect
from .journal import Journal
from .threads import ThreadRunner
from ..scenario.cache import prepare
from ..core.errors import SweepError
from .keys import Target, format_path, put, resolve
from .metrics import HOLDS, Outcome, RunMetrics, StaticMetrics, describe_error, evaluate, metric_names, metric_units
from .table import ERROR, SweepTable
from .values import Axis, Distribution, combine as combine_axes, parse_values

if TYPE_CHECKING:
    import pandas
    import xarray

COMBINATIONS = ("grid", "zip")


@dataclass(frozen=True)
class SweepPlan:
    """Everything a sweep runs, validated: the variants and how each is summarised.

    ``variants[i]`` is variant ``i``'s scenario, or None when it is invalid (then
    ``errors[i]`` says why); ``values[i]`` its values in the order of ``targets``.
    """

    scenario: Scenario
    targets: tuple[Target, ...]
    axes: tuple[Axis, ...]
    combine: str
    samples: int | None
    seed: int | None
    values: tuple[tuple, ...]
    variants: tuple[Scenario | None, ...]
    errors: tuple[str, ...]
    metrics: tuple[str, ...]
    runner: RunMetrics | StaticMetrics

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(t.key for t in self.targets)

    @property
    def monte_carlo(self) -> bool:
        return any(isinstance(a, Distribution) for a in self.axes)

    @property
    def static(self) -> bool:
        """Equilibria instead of runs."""
        return isinstance(self.runner, StaticMetrics)


def plan(
    scenario: Scenario | str | Path,
    vary: Mapping[str, Any],
    samples: int | None = None,
    metrics: Sequence[str | Callable] | None = None,
    *,
    seed: int | None = None,
    combine: str = "grid",
    keep_results: bool = False,
    static: bool = False,
    hold: str = "peak",
) -> SweepPlan:
    """Resolve names, read values, combine them and validate every variant (see :func:`sweep`).

    Raises
    ------
    SweepError
        Naming the parameter (or option) at fault; also when every variant is invalid.
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    if combine not in COMBINATIONS:
        raise SweepError(f"expected 'grid' (full factorial) or 'zip', got {combine!r}", "combine")
    if not isinstance(vary, Mapping) or not vary:
        raise SweepError("give at least one parameter to vary, e.g. vary={'K_f': [2, 3, 4]}", "vary")
    base = scenario.to_dict()
    targets = tuple(resolve(key, scenario, base) for key in vary)
    _check_overlaps(targets)
    axes = tuple(parse_values(t.key, spec, t.text) for t, spec in zip(targets, vary.values()))
    if hold not in HOLDS:
        raise SweepError(f"expected 'peak' (each input at its largest value) or 'end' (at t_end), got {hold!r}",
                         "hold")
    names = metric_names(scenario, metrics, static)
    clash = [n for n in names if n in vary or n == ERROR]
    if clash:
        raise SweepError(f"metric {clash[0]!r} would share its column with a varied name or the error", "metrics")
    values, seed, samples = combine_axes(axes, samples, seed, combine == "zip")
    variants, errors = [], []
    for row in values:
        variant, error = _variant(base, targets, row)
        variants.append(variant)
        errors.append(error)
    if all(v is None for v in variants):
        raise SweepError(f"every variant is invalid; variant 0: {errors[0]}", "vary")
    own = metrics is not None and not isinstance(metrics, str)
    chosen = tuple(metrics) if metrics is not None and own else names
    runner = (StaticMetrics(chosen, hold, keep_result=keep_results) if static
              else RunMetrics(chosen, keep_result=keep_results))
    return SweepPlan(scenario, targets, axes, combine, samples, seed, tuple(values), tuple(variants),
                     tuple(errors), names, runner)


def _check_overlaps(targets: Sequence[Target]) -> None:
    seen: dict[tuple, str] = {}
    for t in targets:
        for path in t.paths:
            if path in seen:
                raise SweepError(f"{seen[path]!r} and {t.key!r} both set {format_path(path)}", t.key)
            seen[path] = t.key


def _copied_along(base: dict, targets: Sequence[Target]) -> dict:
    """``base`` with fresh copies of the containers on the targets' paths, the rest shared: what
    :func:`put` writes then leaves ``base`` as it was (a deep copy of the whole mapping was a
    fifth of planning a variant; parsing reads the mapping, never writes it)."""
    data = dict(base)
    for target in targets:
        for path in target.paths:
            node: Any = data
            for part in path[:-1]:
                child = node[part]
                child = dict(child) if isinstance(child, dict) else list(child) if isinstance(child, list) else child
                node[part] = child
                node = child
    return data


def _variant(base: dict, targets: Sequence[Target], row: tuple) -> tuple[Scenario | None, str]:
    data = _copied_along(base, targets)
    for target, value in zip(targets, row):
        put(data, target, value)
    try:
        return Scenario.from_dict(data), ""
    except Exception as err:  # noqa: BLE001 - an invalid variant is recorded, whatever is wrong
        message = describe_error(err)
        path = getattr(err, "path", None)
        owner = next((t.key for t in targets if path in t.key_paths and t.key != path), None)
        return None, f"{message} (set by {owner})" if owner else message


@dataclass
class SweepResult:
    """A finished sweep.

    Attributes
    ----------
    table : SweepTable
        One row per variant, in variant order: the varied values (columns named as given),
        the metrics, and ``error`` (empty for a variant that ran).
    plan : SweepPlan
        The variants and their scenarios.
    cluster : dict
        Scheduler, workers and their package versions.
    wall_time : float
        Seconds from connecting to the cluster to the last row.
    """

    table: SweepTable
    plan: SweepPlan
    cluster: dict = field(default_factory=dict)
    wall_time: float = 0.0
    created: str = ""

    @property
    def keys(self) -> tuple[str, ...]:
        return self.plan.keys

    @property
    def metrics(self) -> tuple[str, ...]:
        return self.plan.metrics

    def to_pandas(self) -> "pandas.DataFrame":
        """:meth:`SweepTable.to_pandas` of :attr:`table` (units in ``df.attrs["units"]``)."""
        return self.table.to_pandas()

    def to_xarray(self) -> "xarray.Dataset":
        """:meth:`SweepTable.to_xarray` of :attr:`table`."""
        return self.table.to_xarray()

    @property
    def failed(self) -> list[int]:
        """Variants that did not run (invalid, or failed on their worker)."""
        return [i for i, row in enumerate(self.table) if row[ERROR]]

    def provenance(self) -> dict[str, Any]:
        """The sweep's definition and provenance (``sweep.json``): package version, the base
        scenario (its hash and mapping), how values were given and combined, the seed, every
        variant's values, hash and error, and the cluster that ran them."""
        p = self.plan
        return {
            "phs_blocks_version": __version__,
            "created": self.created,
            "scenario": {"name": p.scenario.name, "source": p.scenario.source, "hash": p.scenario.digest(),
                         "definition": p.scenario.to_dict()},
            "vary": {a.key: a.spec for a in p.axes},
            "sets": {t.key: list(t.key_paths) for t in p.targets},
            "combine": p.combine,
            "samples": p.samples if p.monte_carlo else None,
            "seed": p.seed,
            "mode": ({"static": True, "hold": p.runner.hold} if isinstance(p.runner, StaticMetrics)
                     else {"static": False}),
            "metrics": metric_units(p.metrics, p.static),
            "variants": [
                {"values": dict(zip(p.keys, values)), "hash": v.digest() if v is not None else None,
                 "error": row[ERROR] or None}
                for values, v, row in zip(p.values, p.variants, self.table)
            ],
            "counts": {"variants": len(self.table), "ran": int(self.table.ok.sum()),
                       "invalid": sum(v is None for v in p.variants),
                       "failed": int((~self.table.ok).sum()) - sum(v is None for v in p.variants)},
            "cluster": self.cluster,
            "wall_time": self.wall_time,
        }


def execute(
    sweep_plan: SweepPlan,
    client: Any = None,
    *,
    workers: int | None = None,
    save_runs: str | Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    journal: str | Path | None = None,
    resume: bool = False,
) -> SweepResult:
    """Run the valid variants of ``sweep_plan``: in threads of this process (``client`` None),
    or on a Dask cluster (see :func:`sweep` for the options)."""
    created = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    if save_runs is not None and not sweep_plan.runner.keep_result:
        raise SweepError("plan the sweep with keep_results=True to save its runs", "save_runs")
    if resume and journal is None:
        raise SweepError("resuming reads the journal of the interrupted sweep: give journal=", "resume")
    started = time.perf_counter()
    book: Journal | None = None
    try:
        if client is None:
            with ThreadRunner(workers) as threads:
                book = Journal.open(journal, sweep_plan, resume) if journal is not None else None
                outcomes = _gather_threads(threads, sweep_plan, save_runs, progress, book)
                described = threads.describe()
        else:
            with connect(client, workers) as cluster:  # the journal once the cluster is there
                book = Journal.open(journal, sweep_plan, resume) if journal is not None else None
                outcomes = _gather(cluster, sweep_plan, save_runs, progress, book)
                described = cluster.describe()
    finally:
        if book is not None:
            book.close()
    rows = []
    for i, values in enumerate(sweep_plan.values):
        row: dict[str, Any] = dict(zip(sweep_plan.keys, values))
        outcome = outcomes.get(i)
        if outcome is None:
            row[ERROR] = sweep_plan.errors[i]
        else:
            row.update(outcome.metrics)
            row[ERROR] = outcome.error
        rows.append(row)
    table = SweepTable([*sweep_plan.keys, *sweep_plan.metrics, ERROR], rows, units=_units(sweep_plan))
    if book is not None:
        described = dict(described, resumed=len(book.done))
    return SweepResult(table, sweep_plan, described, time.perf_counter() - started, created)


def _finished(i: int, outcome: Outcome, save_runs: str | Path | None, outcomes: dict[int, Outcome],
              book: Journal | None) -> None:
    if outcome.result is not None:
        if save_runs is not None:
            outcome.result.to_csv(Path(save_runs) / run_file(i))
        outcome = Outcome(outcome.metrics, outcome.error)
    outcomes[i] = outcome
    if book is not None:
        book.write(i, outcome)


def _gather_threads(threads: ThreadRunner, sweep_plan: SweepPlan, save_runs: str | Path | None,
                    progress: Callable[[int, int], None] | None, book: Journal | None) -> dict[int, Outcome]:
    done = book.done if book is not None else {}
    todo = [i for i, v in enumerate(sweep_plan.variants) if v is not None]
    outcomes = {i: done[i] for i in todo if i in done}
    left = [i for i in todo if i not in outcomes]
    if save_runs is not None:
        Path(save_runs).mkdir(parents=True, exist_ok=True)
    if left:
        try:  # the structure assembled once, here, before the threads ask for its variants
            prepare(sweep_plan.variants[left[0]])  # type: ignore[arg-type]
        except Exception:  # noqa: BLE001 - the variant's own run reports what is wrong
            pass
    if progress is not None and outcomes:
        progress(len(outcomes), len(todo))
    runner = sweep_plan.runner
    for k, outcome in threads.imap(lambda i: evaluate(runner, sweep_plan.variants[i]), left):
        _finished(left[k], outcome, save_runs, outcomes, book)
        if progress is not None:
            progress(len(outcomes), len(todo))
    return outcomes


def _units(sweep_plan: SweepPlan) -> dict[str, str]:
    """The SI unit of every column: a metric's from its definition, a varied name's from the
    model's parameter tables (model.md) when it is one of them, else unknown ("")."""
    from ..scenario.sections import BEAM_PARAMETERS, CHAMBER_PARAMETERS
    parameters = {**{k: u for k, (u, _) in CHAMBER_PARAMETERS.items()}, "eta": "1",
                  **{k: u for k, (u, _) in BEAM_PARAMETERS.items()}}
    units = {}
    for key in sweep_plan.keys:
        field = re.sub(r"^chambers\[[\d*]+\]\.", "", key)
        field = field if field in parameters else re.sub(r"_\d+$", "", field)
        units[key] = parameters.get(field, "")
    units.update({m: d["unit"] for m, d in metric_units(sweep_plan.metrics, sweep_plan.static).items()})
    return units


def _gather(cluster: Cluster, sweep_plan: SweepPlan, save_runs: str | Path | None,
            progress: Callable[[int, int], None] | None, book: Journal | None = None) -> dict[int, Outcome]:
    from distributed import as_completed

    client = cluster.client
    done = book.done if book is not None else {}
    todo = [i for i, v in enumerate(sweep_plan.variants) if v is not None]
    outcomes: dict[int, Outcome] = {i: done[i] for i in todo if i in done}
    left = [i for i in todo if i not in outcomes]
    token = uuid.uuid4().hex[:12]
    keys = [f"phs_blocks-variant-{token}-{i}" for i in left]
    futures = client.map(evaluate, [sweep_plan.runner] * len(left), [sweep_plan.variants[i] for i in left],
                         key=keys, retries=0)
    index = dict(zip(keys, left))
    if save_runs is not None:
        Path(save_runs).mkdir(parents=True, exist_ok=True)
    if progress is not None and outcomes:
        progress(len(outcomes), len(todo))
    try:
        for future in as_completed(futures):
            i = index[future.key]
            if future.status == "finished":
                outcome = future.result()
            else:  # the worker died or could not take the task
                outcome = Outcome({}, describe_error(future.exception()))
            future.release()
            _finished(i, outcome, save_runs, outcomes, book)
            if progress is not None:
                progress(len(outcomes), len(todo))
    finally:
        pending = [f for f in futures if f.status == "pending"]
        if pending:
            client.cancel(pending)
    return outcomes


def run_file(index: int) -> str:
    """File name of variant ``index``'s saved run."""
    return f"variant-{index:05d}.csv"


def sweep(
    scenario: Scenario | str | Path,
    vary: Mapping[str, Any],
    samples: int | None = None,
    metrics: Sequence[str | Callable] | None = None,
    client: Any = None,
    *,
    seed: int | None = None,
    combine: str = "grid",
    workers: int | None = None,
    save_runs: str | Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    static: bool = False,
    hold: str = "peak",
    journal: str | Path | None = None,
    resume: bool = False,
) -> SweepResult:
    """Run many variants of a scenario, in threads of this process or on a Dask cluster; one
    table row per variant.

    Parameters
    ----------
    scenario : Scenario or path
        The base scenario.
    vary : mapping
        Parameter name -> values. Names: model.md's (``E``, ``a_K``; a chamber name alone such
        as ``K_f`` or ``chambers[*].K_f`` sets every chamber), one chamber's as
        ``chambers[2].K_f`` (0-based) or ``K_f_3`` (1-based: the same chamber), any key path
        of the scenario (``inputs.u_H.amplitude``, ``simulation.t_end``), a user block's
        ``block.parameter``. Values: a list or array, or a string ``"a,b,c"``,
        ``"start:stop:num"``, ``"log:start:stop:num"``, ``"normal(mean,sd)"``,
        ``"uniform(lo,hi)"``.
    samples : int, optional
        Draws from the distributions (required with one).
    metrics : sequence, optional
        Metric names (default: every built-in that applies, see
        :data:`~phs_blocks.sweeps.metrics.METRICS`) or functions ``(scenario, result) -> float``.
    client : optional
        None: threads of this process (``workers``, default one per core), the variants'
        systems recomputed in C on the structure assembled once, the runs in the C engine
        with the GIL released. A scheduler address ``"tcp://host:8786"``, or a
        ``distributed.Client`` (left open; a ``LocalCluster``'s for worker processes): Dask.
    seed : int, optional
        Seed of the draws (default: a fresh one, recorded in the provenance).
    combine : {"grid", "zip"}
        Full factorial of the lists and ranges (the first name varies slowest), or zipped.
    save_runs : path, optional
        Folder for every run's full results (``variant-00000.csv``, ...).
    progress : callable, optional
        Called with ``(done, total)`` as variants finish.
    static : bool
        Solve each variant's equilibrium (:meth:`Scenario.equilibrium`) instead of running it:
        the characteristic curves (tip against voltage). Metrics: see
        :data:`~phs_blocks.sweeps.metrics.STATIC_METRICS`.
    hold : {"peak", "end"}
        Static mode: each input held at its value of largest magnitude over the run (a
        pulse's or step's level), or at its value at ``t_end``.
    journal : path, optional
        A file the rows are appended to as the variants finish (JSON lines, flushed each
        time): an interrupted sweep keeps what it finished.
    resume : bool
        Read ``journal`` first and run only the variants it does not hold (the same sweep:
        the journal records the plan's fingerprint and refuses another one).

    Returns
    -------
    SweepResult
        ``.table``: one row per variant in variant order; invalid or failed variants carry
        their error and never stop the others.

    Raises
    ------
    SweepError
        Before anything runs: a name that sets nothing, malformed values, every variant
        invalid, no reachable cluster.
    """
    sweep_plan = plan(scenario, vary, samples, metrics, seed=seed, combine=combine,
                      keep_results=save_runs is not None, static=static, hold=hold)
    return execute(sweep_plan, client, workers=workers, save_runs=save_runs, progress=progress, journal=journal,
                   resume=resume)
