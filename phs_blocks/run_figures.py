"""Figures of a run (matplotlib, no screen needed), as in the paper's Fig. 7-9.

* ``tip.png``: tip deflection against time, the input voltage(s) on a second axis (Fig. 7, 8);
* ``profile.png``: the beam's deflection along its length at several instants, reconstructed
  from the Hermite shape functions, with the chambers drawn (Fig. 9);
* ``energy.png``: H, E_supplied, E_dissipated and the energy-balance residual (in J and relative
  to the run's largest E_supplied);
* ``control.png`` (a closed loop): tip against the reference, the voltages, and the closed loop's
  energies and audit residual.

Each ``*_figure`` function returns the figure and the data it plots, so tests can check them.
"""

from __future__ import annotations

import numpy as np

from .blocks.beam import hermite_deflection
from .simulate.result import Result


def pyplot():
    """pyplot, on the file-only Agg backend unless the user's session already chose one (a
    notebook's inline backend, or pyplot imported by the user's own script keeps its own)."""
    import sys

    import matplotlib

    if "matplotlib.pyplot" not in sys.modules and "ipykernel" not in sys.modules:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _title(ax, text: str, width: int = 60) -> None:
    """An axes title wrapped to lines of at most ``width`` characters (a 7 inch figure holds
    about 70 at 10 pt), so a long scenario name does not push it off the figure."""
    import textwrap

    ax.set_title("\n".join(textwrap.wrap(text, width, break_on_hyphens=False)), fontsize=10)


def tip_figure(scenario, result: Result):
    """Tip deflection (mm) and the voltage inputs (kV) against time."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    t = result.time
    ax.plot(t, result["tip_deflection"] * 1e3, color="C0", label="tip deflection")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("tip deflection [mm]", color="C0")
    ax.grid(alpha=0.3)
    twin = ax.twinx()
    voltages = [name for name, unit in result.units.items() if unit == "V" and name in dict(scenario.inputs)]
    for k, name in enumerate(voltages):
        twin.plot(t, result[name] / 1e3, color=f"C{k + 1}", lw=1, ls="--", label=name)
    twin.set_ylabel("input voltage [kV]")
    lines = ax.get_lines() + twin.get_lines()
    ax.legend(lines, [line.get_label() for line in lines], loc="upper right", fontsize=8)
    _title(ax, f"{scenario.name}: tip deflection")
    fig.tight_layout()
    return fig, {"time": t, "tip_deflection": result["tip_deflection"]}


def profile_instants(result: Result, count: int = 6) -> np.ndarray:
    """Indices of ``count`` instants: rest, the peak, and evenly spread others."""
    n = result.time.size
    peak = int(np.argmax(np.abs(result["tip_deflection"])))
    picks = set(np.linspace(0, n - 1, count - 1).round().astype(int)) | {peak}
    return np.array(sorted(picks))


def profile_figure(scenario, result: Result, instants: np.ndarray | None = None, points: int = 400):
    """Deflection ``v(zeta)`` (mm) along the beam at several instants, chambers shaded.

    Returns the figure and ``{"zeta", "time", "v"}`` with ``v`` of shape ``(instants, points)``;
    ``zeta`` includes every mesh node.
    """
    if result.beam is None:
        raise ValueError("the profile needs a beam (the low-scale model has none)")
    plt = pyplot()
    nodes, q = result.beam
    instants = profile_instants(result) if instants is None else np.asarray(instants)
    zeta = np.union1d(np.linspace(0, nodes[-1], points), nodes)
    v = hermite_deflection(nodes, q[instants], zeta)
    fig, ax = plt.subplots(figsize=(7, 4))
    for c in scenario.chambers:
        ax.axvspan(c.start * 1e3, c.end * 1e3, color="0.9", zorder=0)
        ax.axvline(c.coupling_point * 1e3, color="0.7", lw=0.8, zorder=0)
    cmap = plt.get_cmap("viridis")
    for k, i in enumerate(instants):
        ax.plot(zeta * 1e3, v[k] * 1e3, color=cmap(k / max(len(instants) - 1, 1)), label=f"t = {result.time[i]:.3g} s")
    ax.plot(nodes * 1e3, np.concatenate([[0.0], q[instants[-1], 0::2]]) * 1e3, "k.", ms=3, label="nodes (last)")
    ax.set_xlabel("position along the beam [mm]")
    ax.set_ylabel("deflection [mm]")
    _title(ax, f"{scenario.name}: deflection profile (chambers shaded)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig, {"zeta": zeta, "time": result.time[instants], "v": v}


def _chamber_spans(nodes: np.ndarray, xy: np.ndarray, start: float, end: float) -> np.ndarray:
    """Points of the centreline ``xy (nodes, 2)`` between arc lengths ``start`` and ``end``."""
    inside = (nodes > start) & (nodes < end)
    s = np.concatenate([[start], nodes[inside], [end]])
    return np.column_stack([np.interp(s, nodes, xy[:, 0]), np.interp(s, nodes, xy[:, 1])])


def shape_figure(scenario, nodes: np.ndarray, xy: np.ndarray, times: np.ndarray, labels=None):
    """The deformed centreline ``(x, y)`` (mm) in the plane at several instants, equal aspect,
    chambers drawn thick along it and their coupling points marked.

    ``nodes`` (m) along the undeformed strip, ``xy`` (instants, nodes, 2) in m; ``labels`` of the
    shapes (default: their times). Returns the figure.
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 5))
    cmap = plt.get_cmap("viridis")
    for k, (t, shape) in enumerate(zip(times, xy)):
        color = cmap(k / max(len(times) - 1, 1))
        label = f"t = {t:.3g} s" if labels is None else labels[k]
        ax.plot(shape[:, 0] * 1e3, shape[:, 1] * 1e3, color=color, lw=1.2, label=label)
        for c in scenario.chambers:
            span = _chamber_spans(nodes, shape, c.start, c.end) * 1e3
            ax.plot(span[:, 0], span[:, 1], color=color, lw=4, alpha=0.45, solid_capstyle="butt")
            p = _chamber_spans(nodes, shape, c.coupling_point, c.coupling_point)[0] * 1e3
            ax.plot(p[0], p[1], "o", color=color, ms=3)
    ax.plot([0], [0], "ks", ms=6, label="clamp")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    _title(ax, f"{scenario.name}: shape in the plane (chambers thick)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return fig


def shape_animation(scenario, nodes: np.ndarray, xy: np.ndarray, times: np.ndarray, path, fps: int = 20) -> None:
    """An animated GIF of the centreline ``xy (instants, nodes, 2)`` (m) over ``times``."""
    plt = pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    fig, ax = plt.subplots(figsize=(5, 4.5))
    lo, hi = xy.reshape(-1, 2).min(axis=0) * 1e3, xy.reshape(-1, 2).max(axis=0) * 1e3
    pad = 0.05 * max(hi - lo)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.grid(alpha=0.3)
    line, = ax.plot([], [], "k-", lw=1.2)
    spans = [ax.plot([], [], "-", color="tab:orange", lw=4, alpha=0.6)[0] for _ in scenario.chambers]
    label = ax.set_title("")

    def draw(k):
        line.set_data(xy[k, :, 0] * 1e3, xy[k, :, 1] * 1e3)
        for artist, c in zip(spans, scenario.chambers):
            span = _chamber_spans(nodes, xy[k], c.start, c.end) * 1e3
            artist.set_data(span[:, 0], span[:, 1])
        label.set_text(f"{scenario.name}, t = {times[k]:.3f} s")
        return [line, *spans, label]

    animation = FuncAnimation(fig, draw, frames=len(times), blit=False)
    animation.save(str(path), writer=PillowWriter(fps=fps))
    plt.close(fig)


def energy_figure(scenario, result: Result):
    """H, E_supplied, E_dissipated (J) and the energy-balance residual, in J and relative to the
    run's largest E_supplied (right axis).

    Returns the figure and ``{"time", "residual", "relative_residual"}``.
    """
    plt = pyplot()
    fig, (ax, res) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    t = result.time
    for name in ("H", "E_supplied", "E_dissipated"):
        ax.plot(t, result[name], label=name)
    ax.set_ylabel("energy [J]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    _title(ax, f"{scenario.name}: energy")
    residual = result.energy_residual
    scale = result.energy_scale
    res.plot(t, residual, color="C3")
    res.set_ylabel("residual [J]")
    res.set_xlabel("time [s]")
    res.grid(alpha=0.3)
    _title(res, "residual H(t) - H(0) - (E_supplied - E_dissipated)")
    relative = residual / scale if scale > 0 else np.zeros_like(residual)
    if scale > 0:
        right = res.secondary_yaxis("right", functions=(lambda r: r / scale, lambda q: q * scale))
        right.set_ylabel("/ max E_supplied", fontsize=8)
        right.tick_params(labelsize=7)
    fig.tight_layout()
    return fig, {"time": t, "residual": residual, "relative_residual": relative}


def angles_figure(scenario, result: Result):
    """Each chamber's bending angle (rad) against time (the low-scale model has no tip)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for i in range(1, len(scenario.chambers) + 1):
        ax.plot(result.time, result[f"theta_{i}"], label=f"theta_{i}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("bending angle [rad]")
    _title(ax, f"{scenario.name}: chamber angles")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig, {"time": result.time}


def control_figure(scenario, result: Result):
    """A closed loop: tip and reference (mm), the driven voltages (V), the energies (J) with the
    closed-loop audit residual. Returns the figure and ``{"time", "error"}`` (tip - reference, m)."""
    plt = pyplot()
    fig, (top, mid, bottom) = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    t = result.time
    kind = (getattr(scenario, "controller", None) and scenario.controller.kind) or "closed loop"
    if "shape_error" in result:  # a shape controller: the strip's distance from the reference shape
        top.semilogy(t, np.maximum(result["shape_error"], 1e-12), color="C0", label="shape error (RMS / L)")
        top.axhline(1e-3, color="0.5", lw=1, ls=":", label="1e-3")
        top.set_ylabel("shape error [1]")
        _title(top, f"{scenario.name}: {kind} shape control")
    else:
        top.plot(t, result["reference"] * 1e3, color="k", lw=1, label="reference")
        if "reference_filtered" in result:
            top.plot(t, result["reference_filtered"] * 1e3, color="0.5", lw=1, ls=":", label="target (filtered)")
        top.plot(t, result["tip_deflection"] * 1e3, color="C0", label="tip deflection")
        top.set_ylabel("tip [mm]")
        _title(top, f"{scenario.name}: {kind} tip control")
    top.legend(fontsize=8)
    top.grid(alpha=0.3)
    driven = [c.input for c in scenario.chambers]
    for k, name in enumerate(dict.fromkeys(driven)):
        mid.plot(t, result[name], color=f"C{k + 1}", lw=1, label=name)
    mid.set_ylabel("voltage [V]")
    mid.legend(fontsize=8)
    mid.grid(alpha=0.3)
    for name, label in (("H_closed_loop", "H + H_c"), ("E_electric", "E_electric (amplifier)"),
                        ("E_dissipated", "E_dissipated (plant)")):
        bottom.plot(t, result[name], label=label)
    bottom.set_ylabel("energy [J]")
    bottom.set_yscale("symlog", linthresh=1e-3)
    bottom.grid(alpha=0.3)
    twin = bottom.twinx()
    twin.plot(t, result["closed_loop_residual"], color="C3", lw=0.8, label="audit residual")
    twin.set_ylabel("residual [J]", color="C3")
    lines = bottom.get_lines() + twin.get_lines()
    bottom.legend(lines, [line.get_label() for line in lines], fontsize=8, loc="upper left")
    bottom.set_xlabel("time [s]")
    fig.tight_layout()
    return fig, {"time": t, "error": result["tip_deflection"] - result["reference"]}


def run_figures(scenario, result: Result) -> list[tuple[str, object]]:
    """``[(file name, figure), ...]`` for a run."""
    figures = []
    if "tip_deflection" in result:
        figures.append(("tip.png", tip_figure(scenario, result)[0]))
    else:
        figures.append(("angles.png", angles_figure(scenario, result)[0]))
    if result.beam is not None:
        figures.append(("profile.png", profile_figure(scenario, result)[0]))
    elif result.centreline is not None:  # the geometrically exact strip: its shape in the plane
        instants = profile_instants(result)
        nodes = np.asarray(scenario.beam.mesh(scenario.chambers))
        figures.append(("profile.png", shape_figure(scenario, nodes, result.centreline[instants],
                                                    result.time[instants])))
    figures.append(("energy.png", energy_figure(scenario, result)[0]))
    if "closed_loop_residual" in result:
        figures.append(("control.png", control_figure(scenario, result)[0]))
    return figures
