"""The files of a design: ``design.yaml`` (the designed scenario, runs as it is), ``design.csv``
(the achieved shape beside the target), ``design.json`` (values, the objective's history,
provenance), ``design.png`` (both shapes, the chambers drawn on the strip) and, with a Pareto
front, ``pareto.csv`` and ``pareto.png``.

Everything is rendered in memory first and then written through temporary files, so a failure
leaves no half-written set. (A module apart from :class:`~phs_blocks.inverse_design.api.Design`: the
package is imported with ``phs_blocks``, and an FMU carries what that imports, not the plots.)
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import shutil
import tempfile
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .api import Design

#: The files a design writes (the Pareto ones only with a front).
DESIGN_FILES = ("design.yaml", "design.csv", "design.json", "design.png", "pareto.csv", "pareto.png")


def design_yaml(design: "Design", folder: Path | None = None) -> str:
    """The designed scenario as YAML (loads with ``load_scenario`` and runs as it is)."""
    from ..scenario.yaml_io import dump_yaml

    levels = ", ".join(f"{name} = {value:.6g}" for name, value in design.inputs.items())
    header = ("# Written by phs-blocks design: the scenario with the designed values. Its equilibrium\n"
              f"# (each input held at its level: {levels}) has the shape error {design.rms:.3g} of the length\n"
              "# against the target (design.csv).\n")
    return header + dump_yaml(design.scenario.to_dict(relative_to=folder))


def design_csv(design: "Design") -> str:
    """Columns ``s, x_target, y_target, x, y, distance`` (m), and ``angle_target, angle`` (rad)
    when the target gives angles."""
    angles = bool(np.any(~np.isnan(design.target.angle)))
    names = ["s", "x_target", "y_target", "x", "y", "distance"] + (["angle_target", "angle"] if angles else [])
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(names)
    for k in range(design.s.size):
        dist = math.hypot(design.achieved[k, 0] - design.target.x[k], design.achieved[k, 1] - design.target.y[k])
        row = [design.s[k], design.target.x[k], design.target.y[k], design.achieved[k, 0], design.achieved[k, 1], dist]
        if angles:
            row += ["" if np.isnan(design.target.angle[k]) else design.target.angle[k], design.achieved_angle[k]]
        writer.writerow([v if isinstance(v, str) else repr(float(v)) for v in row])
    return buffer.getvalue()


def design_json(design: "Design") -> str:
    """Values, inputs, error, statistics, the target, the history and the Pareto front."""
    from .._version import __version__

    def clean(value):
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, (np.floating, np.integer)):
            return clean(value.item())
        return value

    history = [{k: clean(v) for k, v in asdict(r).items()} for r in design.history]
    report = {
        "phs_blocks": __version__,
        "scenario": design.scenario.name,
        "scenario_sha256": design.scenario.digest(),
        "rms": design.rms,
        "objective": design.objective,
        "peak_voltage": design.peak_voltage,
        "energy": design.energy,
        "values": {k: clean(v) for k, v in design.values.items()},
        "inputs": design.inputs,
        "chamber_angles": design.chamber_angles.tolist(),
        "stats": {k: clean(v) for k, v in design.stats.items()},
        "target": design.target.to_dict(),
        "history": history,
    }
    if design.pareto is not None:
        report["pareto"] = [{k: clean(v) for k, v in q.to_dict().items()} for q in design.pareto]
    return json.dumps(report, indent=2, allow_nan=False) + "\n"


def pareto_csv(design: "Design") -> str:
    """One row per design of the front: cap, peak voltage (V), rms (1), then every value."""
    keys = list(dict.fromkeys(k for q in design.pareto for k in q.values))
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["cap", "peak_voltage", "rms", *keys])
    for q in design.pareto:
        writer.writerow([repr(q.cap), repr(q.peak_voltage), repr(q.rms), *(repr(q.values.get(k, float("nan")))
                                                                           for k in keys)])
    return buffer.getvalue()


def design_figure(design: "Design"):
    """Target and achieved shapes in the plane, the chambers drawn thick on the achieved strip;
    below, the layout along the undeformed strip, each chamber labelled with its input's level."""
    from matplotlib.figure import Figure

    sc = design.scenario
    fig = Figure(figsize=(7.5, 7.0), layout="constrained")
    top, bottom = fig.subplots(2, 1, height_ratios=[4, 1])
    arc, line = design.arc, design.centreline * 1e3
    top.plot(line[:, 0], line[:, 1], color="tab:blue", lw=1.4, label="designed (equilibrium)")
    inputs = list(dict.fromkeys(c.input for c in sc.chambers))
    colors = {name: f"C{(k + 1) % 10}" for k, name in enumerate(inputs)}
    for c in sc.chambers:
        inside = (arc >= c.start) & (arc <= c.end)
        span = np.column_stack([np.interp(arc[inside], arc, line[:, 0]), np.interp(arc[inside], arc, line[:, 1])])
        top.plot(span[:, 0], span[:, 1], color=colors[c.input], lw=5, alpha=0.55, solid_capstyle="butt")
    top.plot(design.target.x * 1e3, design.target.y * 1e3, "o", mfc="none", color="k", ms=5, label="target")
    top.plot(design.achieved[:, 0] * 1e3, design.achieved[:, 1] * 1e3, ".", color="tab:blue", ms=4)
    top.plot([0], [0], "ks", ms=6, label="clamp")
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("x [mm]")
    top.set_ylabel("y [mm]")
    top.set_title(f"{sc.name}: shape error {design.rms:.3g} L, peak voltage {design.peak_voltage:.4g} V", fontsize=10)
    top.grid(alpha=0.3)
    top.legend(fontsize=8, loc="best")
    L = sc.beam.length * 1e3
    bottom.plot([0, L], [0, 0], color="0.4", lw=2)
    for i, c in enumerate(sc.chambers):
        bottom.add_patch(_box(c.start * 1e3, (c.end - c.start) * 1e3, colors[c.input]))
        level = design.inputs.get(c.input, float("nan"))
        bottom.text((c.start + c.end) / 2 * 1e3, 0.75, f"{i + 1}: {c.input}\n{level:.0f} V", ha="center",
                    va="bottom", fontsize=7)
    bottom.set_xlim(-0.02 * L, 1.02 * L)
    bottom.set_ylim(-1, 2.2)
    bottom.set_yticks([])
    bottom.set_xlabel("s along the strip [mm] (chambers: start to end; label: input and level)")
    return fig


def _box(x: float, width: float, color: str):
    from matplotlib.patches import Rectangle

    return Rectangle((x, -0.5), width, 1.0, facecolor=color, edgecolor="k", lw=0.6, alpha=0.6)


def pareto_figure(design: "Design"):
    """Shape error against peak voltage over the front."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 4.2), layout="constrained")
    ax = fig.subplots()
    peak = [q.peak_voltage for q in design.pareto]
    rms = [q.rms for q in design.pareto]
    ax.plot(peak, rms, "o-", color="tab:blue")
    ax.set_yscale("log")
    ax.set_xlabel("peak chamber voltage [V]")
    ax.set_ylabel("shape error [rms / L]")
    ax.set_title(f"{design.scenario.name}: Pareto front", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    return fig


def write_design(design: "Design", out: str | Path, plots: bool = True) -> list[Path]:
    """Write the design's files to the folder ``out`` (created if needed) as one set: either all
    of them are in place afterwards, or (on an error) none of the new ones."""
    from ..run_files import check_output_folder

    out = check_output_folder(out)
    texts = {"design.yaml": design_yaml(design, out), "design.csv": design_csv(design),
             "design.json": design_json(design)}
    if design.pareto is not None:
        texts["pareto.csv"] = pareto_csv(design)
    figures = []
    if plots:
        figures.append(("design.png", design_figure(design)))
        if design.pareto is not None:
            figures.append(("pareto.png", pareto_figure(design)))
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(dir=out, prefix=".phs-blocks-design-"))
    try:
        for name, text in texts.items():
            (stage / name).write_text(text, encoding="utf-8")
        for name, fig in figures:
            fig.savefig(stage / name, dpi=120)
        names = [*texts, *(name for name, _ in figures)]
        for name in names:
            os.replace(stage / name, out / name)
        for name in DESIGN_FILES:  # an earlier design's Pareto files do not belong to this one
            if name not in names and (out / name).is_file():
                (out / name).unlink()
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        if created:
            shutil.rmtree(out, ignore_errors=True)
        raise
    stage.rmdir()
    return [out / name for name in names]
