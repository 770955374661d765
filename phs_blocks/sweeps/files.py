"""Files of a sweep: sweep.csv, sweep.json and the plots, written once everything is computed."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ..simulate.result import write_atomic
from .study import SweepResult

#: The rows of a running sweep, as they finish (:mod:`.journal`); removed once sweep.csv is written.
JOURNAL = "sweep.partial.jsonl"


def write_sweep(result: SweepResult, out: str | Path, plots: bool = True,
                extra: dict[str, Any] | None = None) -> list[Path]:
    """Write ``sweep.csv``, ``sweep.json`` (provenance, plus ``extra``) and the plots to
    ``out``; returns the files written."""
    out = Path(out)
    figures = []
    if plots:
        from .figures import sweep_figures

        figures = sweep_figures(result)
    provenance = {**(extra or {}), **result.provenance()}
    text = json.dumps(_finite(provenance), indent=1, allow_nan=False) + "\n"
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "sweep.csv", out / "sweep.json"]
    result.table.to_csv(files[0])
    write_atomic(files[1], text)
    for name, fig in figures:
        path = out / name
        fig.savefig(path, dpi=120)
        files.append(path)
    if figures:
        import matplotlib.pyplot as plt

        for _, fig in figures:
            plt.close(fig)
    return files


def _finite(data: Any) -> Any:
    """JSON has no NaN or infinity: they become null."""
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: _finite(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_finite(v) for v in data]
    return data
