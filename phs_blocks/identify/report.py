"""What an identification writes: report.json, identified.yaml, the figures and a summary.

Everything is computed before anything is written, so a failure leaves no partial output.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..scenario import dump_yaml
from ..simulate.result import write_atomic
from .fit import IdentificationResult


def _number(x: float | None) -> float | None:
    """JSON has no inf or NaN: those become null."""
    return None if x is None or not math.isfinite(x) else float(x)


def report_dict(result: IdentificationResult) -> dict:
    """The content of ``report.json``: the fixed keys of docs/identification.md (``params``,
    ``std_errors``, ``correlation``, ``unidentifiable``, ``fit_identification``,
    ``fit_validation``) and the details behind them."""
    a = result.analysis
    names = list(result.names)
    out: dict = {
        "params": result.params,
        "std_errors": {k: _number(v) for k, v in result.std_errors.items()},
        "correlation": {n: {m: _number(a.correlation[i, j]) for j, m in enumerate(names)} for i, n in enumerate(names)},
        "unidentifiable": a.unidentifiable,
        "fit_identification": result.fit,
    }
    if result.validation is not None:
        out["fit_validation"] = result.validation.fit
    out.update({
        "start": dict(zip(names, result.start.tolist())),
        "units": {p.name: p.unit for p in result.parameters},
        "relative_std_errors": {k: (None if v is None else _number(v / result.params[k]))
                                for k, v in result.std_errors.items()},
        "fit_start": result.fit_start,
        "noise_std": result.noise_std,
        "identifiability": {
            "criterion": ("a direction of the log-parameters is unidentifiable when max(noise, resolution) / "
                          "singular value > max_uncertainty (docs/identification.md)"),
            "resolution": a.resolution,
            "max_uncertainty": a.max_uncertainty,
            "noise": a.noise,
            "directions": [
                {"singular_value": float(s), "uncertainty": _number(u), "identifiable": bool(ok),
                 "vector": dict(zip(names, np.round(a.vectors[:, k], 6).tolist()))}
                for k, (s, u, ok) in enumerate(zip(a.singular_values, a.uncertainty, a.identifiable))
            ],
            "ridges": [
                {"parameters": list(r.parameters), "direction": r.direction, "held_at_start": r.held,
                 "determined": r.determined, "fit_change_per_10_percent": r.sensitivity, "description": r.describe()}
                for r in a.ridges
            ],
            "unidentifiable_at_start": result.analysis_start.unidentifiable,
        },
        "data": {
            "identification": result.experiment.data.source,
            "samples": int(result.experiment.time.size),
            "inputs": {c.name: {"samples": c.samples, "breakpoints": c.breakpoints, "noise_std": c.noise_std,
                                "tolerance": c.tolerance, "rms_deviation": c.rms_deviation,
                                "max_deviation": c.max_deviation} for c in result.experiment.inputs},
        },
        "run": {"iterations": result.iterations, "rounds": result.rounds, "simulations": result.simulations,
                "jobs": result.jobs, "wall_time": result.wall_time, "message": result.message,
                **result.settings},
    })
    if result.validation is not None:
        out["data"]["validation"] = result.validation.experiment.data.source
    return out


def identified_yaml(result: IdentificationResult, folder: Path | None = None) -> str:
    """The identified scenario as YAML: loads with ``load_scenario`` and runs as it is (from
    ``folder``, where it is written: user block modules are named relative to it)."""
    header = ("# Written by phs-blocks identify. The identification experiment (its measured inputs,\n"
              "# reduced to their breakpoints) with the identified parameters.\n")
    return header + dump_yaml(result.scenario().to_dict(relative_to=folder))


def figures(result: IdentificationResult) -> list[tuple[str, object]]:
    """``(file name, matplotlib Figure)``: measured against model for the identification data
    (as the paper's Fig. 7a) and the validation data (Fig. 8a), the input below.

    Raises ImportError without matplotlib.
    """
    from matplotlib.figure import Figure

    out = [("identification.png", _figure(Figure, result.experiment, result.model_tip, result.fit,
                                          "identification", result.start_tip))]
    if result.validation is not None:
        v = result.validation
        out.append(("validation.png", _figure(Figure, v.experiment, v.model_tip, v.fit, "validation", None)))
    return out


def _figure(Figure, experiment, model_tip, fit: float, what: str, start_tip):
    fig = Figure(figsize=(8, 6), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[2, 1])
    t = experiment.data.time  # the data's own clock
    top.plot(t, experiment.tip * 1e3, color="0.6", lw=3.0, alpha=0.7, label="measured")
    if start_tip is not None:
        top.plot(t, start_tip * 1e3, color="tab:orange", lw=1.0, ls="--", label="model, start values")
    top.plot(t, model_tip * 1e3, color="tab:blue", lw=1.6, label="model, identified")
    top.set_ylabel("tip deflection (mm)")
    top.set_title(f"{experiment.scenario.name}: {what}, fit {fit:.2f} %")
    top.legend(loc="best")
    top.grid(alpha=0.3)
    for name, values in experiment.data.inputs:
        bottom.plot(t, values, color="0.6", lw=2.5, alpha=0.7, label=f"{name} measured")
    for c in experiment.inputs:
        pts = np.array(c.table.points)
        bottom.plot(pts[:, 0] + t[0], pts[:, 1], lw=1.4, label=f"{c.name} model ({c.breakpoints} breakpoints)")
    bottom.set_xlabel("time (s)")
    bottom.set_ylabel("input")
    bottom.legend(loc="best", fontsize="small")
    bottom.grid(alpha=0.3)
    return fig


def summary(result: IdentificationResult) -> str:
    """The identified values, standard errors, identifiability and fits, as text."""
    lines = [f"{'parameter':<18}{'start':>13}{'identified':>13}{'std error':>13}  unit"]
    for p, v in zip(result.parameters, result.values):
        se = result.std_errors[p.name]
        se_text = "undetermined" if se is None else f"{se:.4g}"
        lines.append(f"{p.name:<18}{p.start:>13.6g}{v:>13.6g}{se_text:>13}  {p.unit}")
    for ridge in result.analysis.ridges:
        lines.append("unidentifiable: " + ridge.describe())
    strong = [(result.names[i], result.names[j], result.analysis.correlation[i, j])
              for i in range(len(result.names)) for j in range(i + 1, len(result.names))
              if abs(result.analysis.correlation[i, j]) > 0.95]
    for a, b, c in strong:
        lines.append(f"correlation {a} - {b}: {c:+.4f}")
    lines.append(f"fit (identification): {result.fit:.2f} % (start values: {result.fit_start:.2f} %)")
    if result.validation is not None:
        lines.append(f"fit (validation): {result.validation.fit:.2f} %")
    workers = f"{result.jobs} process" + ("es" if result.jobs > 1 else "")
    lines.append(f"{result.iterations} iterations, {result.simulations} simulations on {workers}, "
                 f"{result.wall_time:.1f} s")
    return "\n".join(lines)


def write_outputs(result: IdentificationResult, out: Path, plots: bool = True) -> tuple[list[Path], str | None]:
    """Write ``identified.yaml``, ``report.json`` and the figures to ``out``.

    Returns the files written and, when the figures were skipped, why.
    """
    report = report_dict(result)
    text_yaml = identified_yaml(result, out)
    drawn, skipped = [], None
    if plots:
        try:
            drawn = figures(result)
        except ImportError:
            skipped = "matplotlib is not installed: plots skipped"
    report["plots"] = [name for name, _ in drawn]
    text_json = json.dumps(report, indent=2, allow_nan=False) + "\n"
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "identified.yaml", out / "report.json"]
    write_atomic(files[0], text_yaml)
    write_atomic(files[1], text_json)
    for name, fig in drawn:
        fig.savefig(out / name, dpi=120)
        files.append(out / name)
    return files, skipped
