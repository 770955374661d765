"""Result columns of a HASEL scenario (docs/scenario-reference.md#results): tip, per-chamber
angles, charges, voltages and drift currents, the states of the scenario's own blocks
(``spring.delta``, momentum form), the energy audit, the conjugate output ``y_<input>`` of every
input an ``expose`` adds, and the inputs."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.system import PortHamiltonianSystem
from ..interconnect.hasel import turns_across
from ..simulate.run import Trajectory

if TYPE_CHECKING:
    from .spec import Scenario


def probes(scenario: "Scenario", system: PortHamiltonianSystem) -> dict[str, tuple[str, Any, str]]:
    """``{column: (source, index, unit)}``: ``source`` is ``"x"`` (descriptor state) or ``"e"``
    (effort: V = Q/C, i_L = phi/L_ind)."""
    out: dict[str, tuple[str, Any, str]] = {}
    if scenario.beam is not None:
        n = len(scenario.beam.mesh(scenario.chambers)) - 1
        out["tip_deflection"] = ("x", system.index(f"beam.v[{n}]"), "m")
        out["tip_rotation"] = ("x", system.index(f"beam.psi[{n}]"), "rad")
        out["tip_velocity"] = ("x", system.index(f"beam.p_v[{n}]"), "m/s")
        out["tip_angular_velocity"] = ("x", system.index(f"beam.p_psi[{n}]"), "rad/s")
    for i, (end, start) in enumerate(_theta_states(scenario), start=1):
        out[f"theta_{i}"] = ("x", system.index(end), "rad") if start is None else \
            ("x-x", (system.index(end), system.index(start)), "rad")
    for kind, state, src, unit in (("l_p", "hydraulics.l_p", "x", "m"), ("Q", "electrics.Q", "x", "C"),
                                   ("V", "electrics.Q", "e", "V"), ("i_L", "electrics.phi", "e", "A")):
        for i in range(1, len(scenario.chambers) + 1):
            out[f"{kind}_{i}"] = (src, system.index(f"chamber{i}.{state}"), unit)
    return out


def chamber_points(scenario: "Scenario", system: PortHamiltonianSystem) -> list[tuple[int | None, int, int, float]]:
    """Per chamber, the strip's node whose position a shape controller measures (the coupling
    point's; the chamber's end, coupled relatively): ``(index of u or None on the linear beam,
    index of v, index of psi, s)``, ``s`` the node's place along the undeformed strip (m)."""
    if scenario.beam is None:
        return []
    beam = scenario.beam.block(scenario.chambers)
    exact = scenario.beam.theory != "linear"
    out = []
    for c in scenario.chambers:
        k = beam.node_at(c.end if c.coupling == "relative" else c.coupling_point)
        out.append((system.index(f"beam.u[{k}]") if exact else None, system.index(f"beam.v[{k}]"),
                    system.index(f"beam.psi[{k}]"), float(beam.nodes[k])))
    return out


def _theta_states(scenario: "Scenario") -> list[tuple[str, str | None]]:
    """Each chamber's angle: the state it is, or (coupled relatively) ``(end, start)``, its
    difference."""
    if scenario.beam is None:
        return [(f"sheet.theta[{i}]", None) for i in range(1, len(scenario.chambers) + 1)]
    beam = scenario.beam.block(scenario.chambers)
    out = []
    for c in scenario.chambers:
        if c.coupling != "relative":
            out.append((f"beam.psi[{beam.node_at(c.coupling_point)}]", None))
        else:
            end, start = beam.node_at(c.end), beam.node_at(c.start)
            out.append((f"beam.psi[{end}]", f"beam.psi[{start}]" if turns_across(beam, c) else None))
    return out


def result_columns(scenario: "Scenario", system: PortHamiltonianSystem, traj: Trajectory):
    """Columns and units of a run, in CSV order."""
    columns: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for name, (src, index, unit) in probes(scenario, system).items():
        if src == "x-x":
            columns[name] = traj.x[:, index[0]] - traj.x[:, index[1]]
        else:
            columns[name] = (traj.x if src == "x" else traj.e)[:, index]
        units[name] = unit
    if scenario.beam is not None:  # the free end's position from the clamp
        n = len(scenario.beam.mesh(scenario.chambers)) - 1
        length = scenario.beam.length
        u = traj.x[:, system.index(f"beam.u[{n}]")] if scenario.beam.theory != "linear" else 0.0
        columns["tip_x"] = length + u * np.ones(traj.time.size)
        columns["tip_y"] = columns["tip_deflection"].copy()
        units["tip_x"] = units["tip_y"] = "m"
    if scenario.blocks:
        x = system.from_descriptor(traj.x)
        for spec in scenario.blocks:
            states = system.blocks.get(spec.name, slice(0, 0))
            for i in range(states.start, states.stop):
                columns[system.state_names[i]] = x[:, i]
                units[system.state_names[i]] = system.state_units[i]
    for name, values, unit in (("H", traj.H, "J"), ("E_supplied", traj.E_supplied, "J"),
                               ("E_dissipated", traj.E_dissipated, "J")):
        columns[name] = values
        units[name] = unit
    for name in scenario.exposed_inputs:
        j = system.input_names.index(name)
        columns[f"y_{name}"] = traj.y[:, j]
        units[f"y_{name}"] = system.output_units[j]
    for j, (name, unit) in enumerate(zip(system.input_names, system.input_units)):
        columns[name] = traj.u[:, j]
        units[name] = unit
    return columns, units
