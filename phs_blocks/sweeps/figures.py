"""Figures of a sweep (matplotlib, no screen needed).

* ``sweep_<name>.png`` for each varied name: the headline metrics against it (one line per
  combination of the other names when there are few, else points);
* ``heatmap.png`` for a grid of two names: the peak tip deflection over both;
* ``histogram.png`` for a Monte Carlo sweep: the distribution of the peak tip deflection
  (one histogram per grid point when there are few).

Each ``*_figure`` returns the figure and the data it plots, so tests can check them.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

import numpy as np

from ..run_figures import pyplot
from .metrics import metric_units
from .values import Distribution

if TYPE_CHECKING:
    from .study import SweepResult

#: Metrics the figures show, when the table has them.
HEADLINE = ("peak_tip_deflection", "peak_time", "settling_time", "E_dissipated")
#: The static mode's.
STATIC_HEADLINE = ("tip_deflection", "tip_rotation", "tip_x", "tip_y")
#: Up to this many lines (or histograms) in one panel; more become points.
MAX_GROUPS = 8


def headline_metrics(result: SweepResult) -> list[str]:
    names = [m for m in (STATIC_HEADLINE if result.plan.static else HEADLINE) if m in result.metrics]
    return names or [m for m in result.metrics if m != "wall_time"][:4]


def _label(name: str) -> str:
    unit = metric_units([name], static=name in STATIC_HEADLINE)[name]["unit"]
    return f"{name} [{unit}]" if unit and unit != "1" else name


def file_slug(name: str) -> str:
    """A file-name-safe form of a parameter name (``chambers[*].eta`` -> ``chambers_all_.eta``)."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name.replace("*", "all"))


def _groups(result: SweepResult, key: str) -> dict[tuple, np.ndarray]:
    """Rows by the values of the other given (not sampled) names, in variant order."""
    plan = result.plan
    others = [i for i, a in enumerate(plan.axes) if a.key != key and not isinstance(a, Distribution)]
    out: dict[tuple, list[int]] = {}
    for row, values in enumerate(plan.values):
        out.setdefault(tuple(values[i] for i in others), []).append(row)
    return {k: np.array(v) for k, v in out.items()}


def metric_figure(result: SweepResult, key: str):
    """The headline metrics against the varied ``key``."""
    plt = pyplot()
    names = headline_metrics(result)
    cols = 2 if len(names) > 1 else 1
    rows = (len(names) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 3.3 * rows), squeeze=False)
    table = result.table
    x = table[key]
    text = not isinstance(x, np.ndarray)
    if text:
        levels = list(dict.fromkeys(x))
        x = np.array([levels.index(v) for v in x], float)
    groups = _groups(result, key)
    plan = result.plan
    others = [a.key for a in plan.axes if a.key != key and not isinstance(a, Distribution)]
    lines = len(groups) <= MAX_GROUPS and not plan.monte_carlo
    for ax, name in zip(axes.flat, names):
        y = table[name]
        if lines:
            for values, rows_ in groups.items():
                label = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                                  for k, v in zip(others, values))
                ax.plot(x[rows_], y[rows_], "o-", ms=3, label=label or None)
        else:
            ax.plot(x, y, ".", ms=4, alpha=0.6)
        ax.set_xlabel(key)
        ax.set_ylabel(_label(name))
        ax.grid(alpha=0.3)
        if text:
            ax.set_xticks(range(len(levels)), levels)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    if lines and others:
        axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"{plan.scenario.name}: sweep of {key}", fontsize=10)
    fig.tight_layout()
    return fig, {"x": x, **{name: table[name] for name in names}}


def heatmap_figure(result: SweepResult, metric: str = "peak_tip_deflection"):
    """``metric`` over a grid of two names (rows: the first, columns: the second)."""
    plt = pyplot()
    plan = result.plan
    first, second = plan.axes[0], plan.axes[1]
    a, b = list(dict.fromkeys(first.values)), list(dict.fromkeys(second.values))
    grid = np.full((len(a), len(b)), np.nan)
    for values, value in zip(plan.values, result.table[metric]):
        grid[a.index(values[0]), b.index(values[1])] = value
    fig, ax = plt.subplots(figsize=(6, 4.5))
    image = ax.imshow(np.ma.masked_invalid(grid), origin="lower", aspect="auto", cmap="viridis")
    ax.set_yticks(range(len(a)), [f"{v:g}" if isinstance(v, float) else str(v) for v in a])
    ax.set_xticks(range(len(b)), [f"{v:g}" if isinstance(v, float) else str(v) for v in b], rotation=45)
    ax.set_ylabel(first.key)
    ax.set_xlabel(second.key)
    fig.colorbar(image, ax=ax, label=_label(metric))
    ax.set_title(f"{plan.scenario.name}: {metric}", fontsize=10)
    fig.tight_layout()
    return fig, {"rows": a, "columns": b, "values": grid}


def histogram_figure(result: SweepResult, metric: str = "peak_tip_deflection"):
    """The distribution of ``metric`` over the draws (per grid point when there are few)."""
    plt = pyplot()
    plan = result.plan
    values = result.table[metric]
    given = [a.key for a in plan.axes if not isinstance(a, Distribution)]
    groups = _groups(result, key="") if given else {(): np.arange(len(values))}
    fig, ax = plt.subplots(figsize=(6, 4))
    finite = values[np.isfinite(values)]
    bins = np.histogram_bin_edges(finite, bins="auto") if finite.size else 10
    if len(groups) <= MAX_GROUPS:
        for point, rows in groups.items():
            label = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in zip(given, point))
            data = values[rows]
            ax.hist(data[np.isfinite(data)], bins=bins, alpha=0.5 if len(groups) > 1 else 0.8, label=label or None)
        if given:
            ax.legend(fontsize=7)
    else:
        ax.hist(finite, bins=bins)
    randoms = ", ".join(f"{a.key} ~ {a.spec}" for a in plan.axes if isinstance(a, Distribution))
    ax.set_xlabel(_label(metric))
    ax.set_ylabel("variants")
    ax.set_title(f"{plan.scenario.name}: {plan.samples} draws of {randoms}", fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig, {"values": values, "bins": bins}


def sweep_figures(result: SweepResult) -> list[tuple[str, object]]:
    """``[(file name, figure), ...]`` for a sweep."""
    plan = result.plan
    figures = [(f"sweep_{file_slug(key)}.png", metric_figure(result, key)[0]) for key in plan.keys]
    given = [a for a in plan.axes if not isinstance(a, Distribution)]
    headline = headline_metrics(result)
    if len(plan.axes) == 2 and len(given) == 2 and plan.combine == "grid" and headline:
        figures.append(("heatmap.png", heatmap_figure(result, headline[0])[0]))
    if plan.monte_carlo and headline:
        figures.append(("histogram.png", histogram_figure(result, headline[0])[0]))
    return figures
