"""The variables of a scenario's FMU (docs/fmu.md) and how parameter values become a scenario.

Pure functions of a scenario: no pythonfmu here. The order of :attr:`Interface.variables` is the
order of the value references (inputs, outputs, parameters).

Parameters carry the names of model.md, by the scenario's one naming rule
(:mod:`phs_blocks.scenario.names`, also that of sweeps and identification): a chamber parameter
exists shared (``K_f``: every chamber) and per chamber (``K_f_3``: chamber 3, numbered from 1 in
the order the scenario lists the chambers); a block's as ``spring.k``. A parameter counts as
*set* when its value differs from its start value, so a master that writes every start value
back changes nothing, and the order of the writes does not matter: chamber ``i`` takes ``K_f_i``
if set, else ``K_f`` if set, else the scenario's value.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..core.system import PortHamiltonianSystem
from ..scenario.columns import chamber_points, probes
from ..scenario.names import apply_values, resolve_name
from ..scenario.sections import BEAM_PARAMETERS, CHAMBER_PARAMETERS, TIP_FORCE, TIP_MOMENT
from ..scenario.spec import Scenario
from ..scenario.user_blocks import parameter_fields
from ..simulate.signals import Constant, Pulse, Square, Step
from .assembly import Assembly, assembly_interface
from .variables import (ENERGY_TEXT, Interface, Output, Parameter, Variable, block_parameters, nominal_parameter,
                        state_output)

#: Signals whose value only jumps (a step held over each communication step is exact).
PIECEWISE_CONSTANT = (Constant, Step, Pulse, Square)

#: Chamber parameters the FMU exposes. ``L_e`` and ``L_v`` are left out: they move the
#: coupling point ``start + L_e + L_v/2``, which must stay on a mesh node.
CHAMBER_FMU_PARAMETERS: tuple[str, ...] = tuple(p for p in CHAMBER_PARAMETERS if p not in ("L_e", "L_v"))


def fmu_interface(scenario: Scenario | Assembly, system: PortHamiltonianSystem) -> Interface:
    """The FMU variables of ``scenario`` (``system`` is its assembled system).

    Parameters
    ----------
    scenario : Scenario
    system : PortHamiltonianSystem
        ``scenario.build()``.

    Returns
    -------
    Interface
    """
    if isinstance(scenario, Assembly):  # an interconnection built from Python
        return assembly_interface(scenario, system)
    signals = scenario.signals
    inputs = []
    exposed = {name: port for port, name in scenario.expose}
    voltages = [name for name in system.input_names if name not in (TIP_FORCE, TIP_MOMENT)]
    for name, unit in zip(system.input_names, system.input_units):
        if name in exposed:
            text = f"input of port {exposed[name]} (conjugate output: y_{name})"
        elif name == TIP_FORCE:
            text = "vertical force on the free end of the strip (conjugate output: tip_velocity)"
        elif name == TIP_MOMENT:
            text = "moment on the free end of the strip (conjugate output: tip_angular_velocity)"
        else:
            driven = [str(i + 1) for i, c in enumerate(scenario.chambers) if c.input == name]
            text = f"voltage driving chamber{'s' if len(driven) > 1 else ''} {', '.join(driven)}" \
                   f" (conjugate output: y_{name})"
        inputs.append(Variable(name, "input", unit, text, 0.0))
    units = dict(zip(system.input_names, system.input_units))
    return Interface(tuple(inputs), _outputs(scenario, system, voltages), _parameters(scenario, voltages, signals, units))


def _outputs(scenario: Scenario, system: PortHamiltonianSystem, voltages: list[str]) -> tuple[Output, ...]:
    columns = probes(scenario, system)
    text = {
        "tip_deflection": "vertical deflection v of the free end",
        "tip_rotation": "rotation psi of the free end",
        "tip_velocity": "vertical velocity of the free end (conjugate to tip_force)",
        "tip_angular_velocity": "angular velocity of the free end (conjugate to tip_moment)",
        "tip_x": "horizontal position of the free end from the clamp",
        "tip_y": "vertical position of the free end from the clamp",
        "theta": "bending angle of chamber {i} (at its coupling point, or across it)",
        "l_p": "deformed top-film length of chamber {i}",
        "Q": "charge of chamber {i}",
        "V": "capacitor voltage Q/C of chamber {i}",
        "i_L": "drift-inductor current phi/L of chamber {i}",
    }
    out: list[Output] = []
    for name in ("tip_deflection", "tip_rotation", "tip_velocity"):
        if name in columns:
            src, index, unit = columns[name]
            out.append(Output(name, "output", unit, text[name], source=src, index=index))
    if scenario.beam is not None:
        n = len(scenario.beam.mesh(scenario.chambers)) - 1
        if TIP_MOMENT in system.input_names:
            src, index, unit = columns["tip_angular_velocity"]
            out.append(Output("tip_angular_velocity", "output", unit, text["tip_angular_velocity"], source=src,
                              index=index))
        u = (system.index(f"beam.u[{n}]"),) if scenario.beam.theory != "linear" else ()
        out.append(Output("tip_x", "output", "m", text["tip_x"], source="linear", index=u,
                          coefficients=(1.0,) * len(u), offset=float(scenario.beam.length)))
        src, index, unit = columns["tip_deflection"]
        out.append(Output("tip_y", "output", unit, text["tip_y"], source=src, index=index))
    for name in voltages:
        j = system.input_names.index(name)
        if name in scenario.exposed_inputs:
            out.append(Output(f"y_{name}", "output", system.output_units[j], f"output conjugate to {name}: "
                              f"y*{name} is the power supplied through it", source="y", index=j))
        else:
            out.append(Output(f"y_{name}", "output", "A", f"output conjugate to {name}: y*{name} is the "
                              "electrical power supplied", source="y", index=j))
    n = len(scenario.chambers)
    for kind in ("theta", "l_p", "Q", "V", "i_L"):
        for i in range(1, n + 1):
            src, index, unit = columns[f"{kind}_{i}"]
            if src == "x-x":  # an angle across a chamber
                out.append(Output(f"{kind}_{i}", "output", unit, text[kind].format(i=i), source="linear",
                                  index=tuple(index), coefficients=(1.0, -1.0)))
            else:
                out.append(Output(f"{kind}_{i}", "output", unit, text[kind].format(i=i), source=src, index=index))
    if scenario.controller is not None and scenario.controller.profiles:  # what a shape controller measures
        for i, (iu, iv, _, s) in enumerate(chamber_points(scenario, system), start=1):
            out.append(Output(f"x_{i}", "output", "m", f"horizontal position of chamber {i}'s measured node (its "
                              "coupling point) from the clamp", source="linear", index=() if iu is None else (iu,),
                              coefficients=() if iu is None else (1.0,), offset=s))
            out.append(Output(f"y_{i}", "output", "m", f"vertical position of chamber {i}'s measured node",
                              source="x", index=iv))
    for spec in scenario.blocks:  # the states of the scenario's own blocks, by name
        states = system.blocks.get(spec.name, slice(0, 0))
        out += [state_output(system, i) for i in range(states.start, states.stop)]
    out += [Output(name, "output", "J", text, source=name) for name, text in ENERGY_TEXT.items()]
    return tuple(out)


def _parameters(scenario: Scenario, voltages: list[str], signals: Mapping, units: Mapping[str, str]
                ) -> tuple[Parameter, ...]:
    out: list[Parameter] = []
    if scenario.beam is not None:
        for name, (unit, text) in BEAM_PARAMETERS.items():
            out.append(Parameter(name, "parameter", unit, text, float(getattr(scenario.beam, name)),
                                 target="beam", field=name))
    chambers = scenario.chambers
    for name in CHAMBER_FMU_PARAMETERS if chambers else ():  # a strip without chambers has none
        unit, text = CHAMBER_PARAMETERS[name]
        values = [float(getattr(c, name)) for c in chambers]
        note = "" if len(set(values)) == 1 else " (the scenario's chambers differ: start is chamber 1's)"
        out.append(Parameter(name, "parameter", unit, f"{text}, every chamber{note}", values[0],
                             target="chamber", field=name))
    for name in ("eta",) + CHAMBER_FMU_PARAMETERS:
        unit, text = CHAMBER_PARAMETERS.get(name, ("1", "volume-conservation coupling factor"))
        for i, c in enumerate(chambers):
            out.append(Parameter(f"{name}_{i + 1}", "parameter", unit, f"{text}, chamber {i + 1}",
                                 float(getattr(c, name)), target="chamber", field=name, chamber=i))
    for spec in scenario.blocks:
        block_values = {**parameter_fields(spec.block_class()), **spec.values}
        out += block_parameters(spec.name, spec.block_class(), block_values)
    t_end = scenario.simulation.t_end
    exposed = scenario.exposed_inputs
    for name in voltages:
        start = signals[name].magnitude(t_end) if name in signals else 0.0
        if name in exposed:
            out.append(nominal_parameter(name, units[name], float(start)))
            continue
        out.append(Parameter(f"{name}_nominal", "parameter", "V",
                             f"typical largest |{name}|: sets the absolute tolerances of charges and fluxes "
                             "(start: the scenario signal's largest value)", float(start),
                             target="nominal", field=name))
    return tuple(out)


def apply_parameters(scenario: Scenario, interface: Interface, values: Mapping[str, float]) -> Scenario:
    """The scenario with the parameters in ``values`` (name -> value) applied, validated once.

    Values equal to their start are not applied (see the module docstring for the precedence
    of shared and per-chamber values); the names are resolved by the scenario's naming rule
    (:func:`phs_blocks.scenario.names.resolve_name`).

    Raises
    ------
    ScenarioError
        If the new values break a rule of the scenario format (e.g. ``L_p`` <= ``L_v``), at the
        key path (``chambers[2].K_f``, ``blocks.spring.k``).
    """
    if isinstance(scenario, Assembly):  # an interconnection built from Python
        return scenario.with_parameters(interface, values)
    changed = [(resolve_name(p.name, scenario), float(values[p.name])) for p in interface.parameters
               if p.target != "nominal" and p.name in values and values[p.name] != p.start]
    return apply_values(scenario, changed) if changed else scenario


def input_table(scenario: Scenario | Assembly, names: Sequence[str], t_end: float, step: float) -> np.ndarray:
    """fmpy's structured input array for the FMU inputs ``names``.

    Each jump appears twice (left and right value at the same time), which fmpy treats as an
    event: it ends a communication step there and applies the new value; the last row is the
    value just before ``t_end`` (a jump at ``t_end`` is not run). Signals that are not piecewise
    constant are sampled every ``step``.
    """
    signals = [scenario.signals.get(name, Constant(0.0)) for name in names]
    jumps = sorted({t for s in signals for t in s.breakpoints(t_end)})
    grid = set(jumps) | {0.0, t_end}
    if not all(isinstance(s, PIECEWISE_CONSTANT) for s in signals):
        grid |= set(np.arange(0.0, t_end, step).tolist())
    rows = []
    for t in sorted(grid):
        if t in jumps or t == t_end:  # the value before a jump ends the flat stretch
            rows.append((t, *[s.at(t, left=True) for s in signals]))
        if t != t_end:
            rows.append((t, *[s.at(t) for s in signals]))
    return np.array(rows, dtype=[("time", float)] + [(name, float) for name in names])


