"""The variables of an FMU (inputs, outputs, parameters, in value-reference order) and the rules
every FMU applies to them: a parameter's range, the bounds of the model description, the
outputs of states by name. Pure data and functions: no pythonfmu here; :mod:`.interface` makes
a scenario's, :mod:`.assembly` an interconnection's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..core.system import PortHamiltonianSystem
from ..scenario.sections import NONNEGATIVE_PARAMETERS
from ..scenario.user_blocks import field_kind

#: The energy audit's outputs.
ENERGY_TEXT = {"H": "total energy (Hamiltonian)",
               "E_supplied": "energy supplied through the ports since the start",
               "E_dissipated": "energy dissipated since the start"}

#: Outputs read from the descriptor state (others need the efforts: a system evaluation).
STATE_SOURCES = frozenset({"x", "linear", "E_supplied", "E_dissipated"})


@dataclass(frozen=True)
class Variable:
    """One FMU variable.

    Attributes
    ----------
    name : str
    causality : {"input", "output", "parameter"}
    unit : str
        phs_blocks unit string (``"1"`` for none), mapped to FMI units by :mod:`.description`.
    description : str
    start : float or None
        Start value of inputs and parameters.
    """

    name: str
    causality: str
    unit: str
    description: str
    start: float | None = None


@dataclass(frozen=True)
class Output(Variable):
    """An output: ``source`` is ``"x"`` (descriptor state ``index``), ``"linear"``
    (``offset + sum(coefficients * x[index])``, ``index`` a tuple), ``"e"`` (effort ``index``),
    ``"y"`` (conjugate output ``index``), ``"H"``, ``"E_supplied"`` or ``"E_dissipated"``."""

    source: str = "x"
    index: int | tuple[int, ...] = -1
    coefficients: tuple[float, ...] = ()
    offset: float = 0.0


@dataclass(frozen=True)
class Parameter(Variable):
    """A parameter: ``target`` is ``"beam"`` (BeamSpec ``field``), ``"chamber"`` (Chamber
    ``field`` of chamber ``chamber``, 0-based, or of all chambers when None), ``"block"`` (the
    dataclass field ``field`` of the block called ``block``, named ``block.field``) or
    ``"nominal"`` (the typical magnitude of input ``field``, for the absolute tolerances)."""

    target: str = "chamber"
    field: str = ""
    chamber: int | None = None
    block: str | None = None


@dataclass(frozen=True)
class Interface:
    """All variables of one scenario's FMU, in value-reference order."""

    inputs: tuple[Variable, ...]
    outputs: tuple[Output, ...]
    parameters: tuple[Parameter, ...]

    @property
    def variables(self) -> tuple[Variable, ...]:
        return self.inputs + self.outputs + self.parameters

    def parameter(self, name: str) -> Parameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)


def nominal_parameter(name: str, unit: str, start: float) -> Parameter:
    """``<input>_nominal``: the typical largest magnitude of an input (absolute tolerances)."""
    return Parameter(f"{name}_nominal", "parameter", unit,
                     f"typical largest |{name}|: sets the absolute tolerances of the states it drives "
                     "(start: the largest value of its signal)", start, target="nominal", field=name)


def block_parameters(block: str, cls: type, values: Mapping[str, object]) -> list[Parameter]:
    """The FMU parameters ``block.field`` of a block: every field whose value is a real number
    (not a bool; an int only where the field is declared float)."""
    out = []
    for name, value in values.items():
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
            continue
        if isinstance(value, (int, np.integer)) and field_kind(cls, name) != "float":
            continue
        out.append(Parameter(f"{block}.{name}", "parameter", "1",
                             f"parameter {name} of block {block} ({cls.__name__}); checked by the block "
                             "when the FMU initialises", float(value), target="block", field=name, block=block))
    return out


def state_output(system: PortHamiltonianSystem, i: int) -> Output:
    """The output of state ``i`` by its name, in the momentum form (a momentum is ``M v`` of the
    velocities the integrator carries)."""
    name, unit = system.state_names[i], system.state_units[i]
    kinetic = [int(k) for k in np.asarray(system.plan.kinetic).ravel()]
    if i not in kinetic:
        return Output(name, "output", unit, f"state {name}", source="x", index=i)
    mass = system.plan.mass
    row = np.asarray(mass.toarray() if hasattr(mass, "toarray") else mass, float)[kinetic.index(i)]
    nonzero = np.flatnonzero(row)
    return Output(name, "output", unit, f"state {name} (momentum)", source="linear",
                  index=tuple(kinetic[j] for j in nonzero), coefficients=tuple(float(row[j]) for j in nonzero))


def check_value(parameter: Parameter, value: float) -> str | None:
    """Why ``value`` is not acceptable for ``parameter``, or None (a block's parameter: the
    block checks its values itself, when the FMU initialises)."""
    if not math.isfinite(value):
        return f"{parameter.name} = {value!r} is not finite"
    if parameter.target == "block":
        return None
    if parameter.target == "nominal" or parameter.field in NONNEGATIVE_PARAMETERS:
        if value < 0:
            return f"{parameter.name} = {value:g} must not be negative"
    elif value <= 0:
        return f"{parameter.name} = {value:g} must be positive"
    return None


def input_magnitudes(interface: Interface, values: Mapping[str, float]) -> dict[str, float]:
    """Typical largest magnitude of each voltage input (the ``<input>_nominal`` parameters)."""
    return {p.field: float(values.get(p.name, p.start)) for p in interface.parameters if p.target == "nominal"}


#: Outputs bounded by physics: energy dissipated never decreases from 0, a film length is positive.
_OUTPUT_MIN = {"E_dissipated": 0.0}
_OUTPUT_MIN_PREFIXES = ("l_p_",)


def variable_bounds(interface: Interface) -> dict[str, dict[str, str]]:
    """``min``/``nominal`` attributes of the model description, where physics gives them.

    Every parameter but a block's is non-negative (``min="0"``; those that must be positive are
    refused at 0 when set) with its start magnitude as ``nominal``; ``E_dissipated`` and the film lengths
    ``l_p_i`` have ``min="0"``.
    """
    out: dict[str, dict[str, str]] = {}
    for p in interface.parameters:
        attrs = {"min": "0"} if p.target != "block" else {}
        if p.start:
            attrs["nominal"] = repr(abs(float(p.start)))
        out[p.name] = attrs
    for o in interface.outputs:
        if o.name in _OUTPUT_MIN or o.name.startswith(_OUTPUT_MIN_PREFIXES):
            out[o.name] = {"min": repr(_OUTPUT_MIN.get(o.name, 0.0))}
    return out
