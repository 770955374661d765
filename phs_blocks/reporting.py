"""Files of a run: results.csv and the plots, written only once everything is computed."""

from __future__ import annotations

from pathlib import Path

from .simulate.result import Result


def write_run(scenario, result: Result, out: Path, plots: bool = True) -> list[Path]:
    """Write ``results.csv`` (and the plots) to ``out``; returns the files written."""
    figures = []
    if plots:
        from .plots import run_figures

        figures = run_figures(scenario, result)
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "results.csv"]
    result.to_csv(files[0])
    for name, fig in figures:
        path = out / name
        fig.savefig(path, dpi=120)
        files.append(path)
    if figures:
        import matplotlib.pyplot as plt

        for _, fig in figures:
            plt.close(fig)
    return files
