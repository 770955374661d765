"""Files of a run: results.csv, its units and the plots, written as one set.

The folder is checked before the run (:func:`check_output_folder`), so a bad ``--out`` fails in
a second, not after the simulation. The set is written into a hidden staging folder inside the
output folder and moved into place only when complete, with interrupts held back during the
moves: an interrupted or failed write leaves the earlier set (or nothing), never a CSV without
its plots, and no temporary files.
"""

from __future__ import annotations

import os
import shutil
import signal
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

from .core.paths import writable_folder
from .simulate.result import Result

#: Every file a run may write; a run replaces the whole set (an earlier plot it does not
#: redraw is removed, so the folder never mixes two runs).
RUN_FILES = ("results.csv", "results.units.json", "tip.png", "angles.png", "profile.png", "energy.png", "control.png",
             "shape.gif")


@dataclass(frozen=True)
class WrittenRun:
    """What :func:`write_run` did: the files written, and the earlier ones replaced or removed."""

    files: list[Path]
    replaced: list[str]
    removed: list[str]


def check_output_folder(out: str | Path) -> Path:
    """Raise :class:`PhsBlocksError` unless results can be written to the folder ``out``
    (:func:`phs_blocks.core.paths.writable_folder`: it may not exist yet; an empty string,
    a file or a folder that takes no file is refused). Nothing is left on disk."""
    return writable_folder(out, "--out")


def write_run(scenario, result: Result, out: str | Path, plots: bool = True, animate: bool = False) -> WrittenRun:
    """Write ``results.csv``, ``results.units.json``, (``plots``) the figures and (``animate``)
    ``shape.gif``, the strip's shape over the run, to ``out``."""
    out = Path(out)
    figures = []
    if plots:
        from .run_figures import run_figures

        figures = run_figures(scenario, result)
    created = _missing_parents(out)
    stage = None
    try:
        out.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(dir=out, prefix=".phs-blocks-"))
        names = ["results.csv", "results.units.json"]
        result.to_csv(stage / names[0])
        result.write_units(stage / names[1])
        for name, fig in figures:
            fig.savefig(stage / name, dpi=120)
            names.append(name)
        if animate and result.centreline is not None:
            from .run_figures import shape_animation

            frames = np.unique(np.linspace(0, result.time.size - 1, min(result.time.size, 200)).round().astype(int))
            shape_animation(scenario, _arc_nodes(scenario), result.centreline[frames], result.time[frames],
                            stage / "shape.gif")
            names.append("shape.gif")
        with _interrupts_held():
            replaced = [n for n in names if (out / n).exists()]
            for name in names:
                os.replace(stage / name, out / name)
            removed = [n for n in RUN_FILES if n not in names and (out / n).is_file()]
            for name in removed:
                (out / name).unlink()
            stage.rmdir()
    except BaseException:
        if stage is not None:
            shutil.rmtree(stage, ignore_errors=True)
        for folder in created:  # deepest first; only folders this call made, if still empty
            try:
                folder.rmdir()
            except OSError:
                break
        raise
    finally:
        if figures:
            import matplotlib.pyplot as plt

            for _, fig in figures:
                plt.close(fig)
    return WrittenRun([out / n for n in names], replaced, removed)


def _arc_nodes(scenario) -> np.ndarray:
    """The mesh nodes along the undeformed strip, m."""
    return np.asarray(scenario.beam.mesh(scenario.chambers))


def write_equilibrium(scenario, result: Result, out: str | Path, plots: bool = True) -> list[Path]:
    """Write ``equilibrium.csv`` (and its units) and ``shape.png`` of an equilibrium to ``out``."""
    out = check_output_folder(out)
    out.mkdir(parents=True, exist_ok=True)
    result.to_csv(out / "equilibrium.csv")
    result.write_units(out / "equilibrium.units.json")
    files = [out / "equilibrium.csv", out / "equilibrium.units.json"]
    if plots and result.centreline is not None:
        import matplotlib.pyplot as plt

        from .run_figures import shape_figure

        fig = shape_figure(scenario, _arc_nodes(scenario), result.centreline, result.time, labels=["equilibrium"])
        fig.savefig(out / "shape.png", dpi=120)
        plt.close(fig)
        files.append(out / "shape.png")
    return files


def _missing_parents(out: Path) -> list[Path]:
    """``out`` and its parents that do not exist yet, deepest first."""
    missing = []
    folder = out
    while not folder.exists() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    return missing


@contextmanager
def _interrupts_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back (they arrive when the block ends) where the platform can."""
    signals = {signal.SIGINT, signal.SIGTERM}
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, signals)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)
