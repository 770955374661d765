"""Design variables: what ``vary`` names, its bounds, and how each one enters the equilibrium.

A name is a sweep name (:mod:`phs_blocks.sweeps.keys`) with bounds ``(LO, HI)``. Each falls in
one of four kinds, which decide how the design handles it:

* ``input``: an input signal's parameter that sets the level the input holds
  (``inputs.u_A.value``, ``inputs.u_H.amplitude``); the equilibrium holds every input at its
  value of largest magnitude over the run (as ``sweep --static``), which must be affine in the
  parameter. Enters ``f`` linearly: exact sensitivities.
* ``layout``: where a chamber sits or how long its electrodes are (``chambers[i].start``,
  ``chambers[i].L_e``): moves mesh nodes. Smooth while the mesh keeps its topology (see
  :mod:`phs_blocks.inverse_design.layout`); sensitivities by differencing the residual at a fixed state.
* ``parameter``: any other block value (``K_f``, ``alpha``, ``E``, ``spring.k``): the residual
  differenced at a fixed state.
* ``path``: ``eta``, ``L_v``, ``L_p``, which change the top films' path relation (and the
  chamber's length): searched without derivatives.

``chambers[*].start`` gives one variable per chamber; a shared name (``K_f``) one variable for
every chamber. ``n_inputs`` (integers) is the number of independent voltage inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any, Mapping

import numpy as np

from ..core.errors import DesignError, PhsBlocksError
from ..sweeps.keys import format_path, resolve

Path = tuple[str | int, ...]

#: The special name for the number of independent voltage inputs.
N_INPUTS = "n_inputs"

#: Chamber fields that move mesh nodes (and nothing else of the top films' path).
LAYOUT_FIELDS = ("start", "L_e")
#: Chamber fields of the top films' path relation ``dl_p = eta d(theta, l_p) dtheta``, l_p(0) = L_p.
PATH_FIELDS = ("eta", "L_v", "L_p")
#: Beam keys the design cannot vary (the mesh is the design's, the theory a choice).
FIXED_BEAM_KEYS = ("length", "nodes", "max_element_length", "theory")


@dataclass(frozen=True)
class Variable:
    """One design variable.

    Attributes
    ----------
    key : str
        Its name (``chambers[2].start``; the user's name, or one expanded from ``[*]``).
    paths : tuple of key paths
        Where it is put in the scenario mapping.
    lo, hi : float
        Bounds (SI units).
    kind : {"input", "layout", "parameter", "path"}
    input : str or None
        For ``kind == "input"``: the input whose level it sets.
    offset, slope : float
        For ``kind == "input"``: the held level is ``offset + slope * value``.
    """

    key: str
    paths: tuple[Path, ...]
    lo: float
    hi: float
    kind: str
    input: str | None = None
    offset: float = 0.0
    slope: float = 1.0

    @property
    def span(self) -> float:
        return self.hi - self.lo

    @property
    def chambers(self) -> tuple[int, ...]:
        """Chambers (0-based) it sets, for a chamber field."""
        return tuple(int(p[1]) for p in self.paths if p[0] == "chambers")

    @property
    def field(self) -> str:
        return str(self.paths[0][-1])


@dataclass(frozen=True)
class Variables:
    """The parsed ``vary``: the continuous variables and the range of ``n_inputs`` (or None)."""

    items: tuple[Variable, ...]
    n_inputs: tuple[int, int] | None = None

    def of_kind(self, *kinds: str) -> tuple[Variable, ...]:
        return tuple(v for v in self.items if v.kind in kinds)


def parse_bounds(key: str, bounds: Any) -> tuple[float, float]:
    """``(LO, HI)`` from a pair of numbers or the text ``"LO:HI"``.

    Raises
    ------
    DesignError
        Naming ``key``: not two finite numbers, or ``LO > HI``.
    """
    given = bounds
    if isinstance(bounds, str):
        bounds = bounds.split(":")
    try:
        lo, hi = (float(b) for b in bounds)
    except (TypeError, ValueError):
        form = "LO:HI" if isinstance(given, str) else "(LO, HI)"
        raise DesignError(f"expected bounds {form}, two numbers, got {given!r}", key) from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise DesignError(f"bounds must be finite, got {lo:g}:{hi:g}", key)
    if lo > hi:
        raise DesignError(f"bounds {lo:g}:{hi:g} have LO > HI", key)
    return lo, hi


def parse_vary(vary: Mapping[str, Any], scenario) -> Variables:
    """The design variables of ``vary`` (name -> bounds) on ``scenario``.

    Raises
    ------
    DesignError
        Naming the key: nothing varied, a name that sets nothing (with a did-you-mean hint), a
        value that cannot be designed (text, the mesh, the simulation settings), bounds that are
        not ``LO <= HI``, a level that is not affine in the signal's parameter, a value set
        twice.
    """
    if scenario.beam is None:
        raise DesignError("the low-scale model has no strip to give a shape; design needs a beam scenario", "beam")
    if not isinstance(vary, Mapping) or not vary:
        raise DesignError("give at least one variable with its bounds, e.g. {'inputs.u_H.amplitude': (0, 20000)}",
                          "vary")
    base = scenario.to_dict()
    items: list[Variable] = []
    n_inputs = None
    seen: dict[Path, str] = {}
    for key, bounds in vary.items():
        if not isinstance(key, str) or not key.strip():
            raise DesignError(f"a variable must be a non-empty name, got {key!r}", "vary")
        key = key.strip()
        lo, hi = parse_bounds(key, bounds)
        if key == N_INPUTS:
            n_inputs = _count_range(lo, hi, len(scenario.chambers))
            continue
        try:
            target = resolve(key, scenario, base)
        except PhsBlocksError as err:
            raise DesignError(err.message, err.path) from None
        if target.text:
            raise DesignError("is a name, not a number; to design which voltage drives which chamber vary "
                              f"{N_INPUTS}=LO:HI (the number of independent inputs)", key)
        split = "[*]" in key
        for path in target.paths:
            if path in seen:
                raise DesignError(f"{format_path(path)} is already set by {seen[path]}", key)
            seen[path] = key
        groups = [(format_path(p), (p,)) for p in target.paths] if split else [(key, target.paths)]
        for name, paths in groups:
            items.append(_variable(name, paths, lo, hi, scenario))
    if not items and n_inputs is None:
        raise DesignError("nothing to design", "vary")
    return Variables(tuple(items), n_inputs)


def _count_range(lo: float, hi: float, chambers: int) -> tuple[int, int]:
    if lo != int(lo) or hi != int(hi) or lo < 1:
        raise DesignError(f"the number of independent voltage inputs is a range of whole numbers >= 1, got "
                          f"{lo:g}:{hi:g}", N_INPUTS)
    if hi > chambers:
        raise DesignError(f"at most one input per chamber: {chambers} chambers, got up to {int(hi)}", N_INPUTS)
    return int(lo), int(hi)


def _variable(key: str, paths: tuple[Path, ...], lo: float, hi: float, scenario) -> Variable:
    head = paths[0]
    if head[0] == "inputs":
        return _input_variable(key, head, lo, hi, scenario)
    if head[0] == "chambers":
        field = str(head[-1])
        kind = "layout" if field in LAYOUT_FIELDS else "path" if field in PATH_FIELDS else "parameter"
        return Variable(key, paths, lo, hi, kind)
    if head[0] == "beam":
        if head[1] in FIXED_BEAM_KEYS:
            raise DesignError(f"beam.{head[1]} is not a design variable (the design meshes the strip itself)", key)
        return Variable(key, paths, lo, hi, "parameter")
    if head[0] == "blocks":
        return Variable(key, paths, lo, hi, "parameter")
    raise DesignError("does not change the equilibrium's shape; vary a chamber's or the beam's "
                      "parameter, a chamber's start or L_e, or an input's level (inputs.u_H.amplitude)", key)


def _input_variable(key: str, path: Path, lo: float, hi: float, scenario) -> Variable:
    name, field = str(path[1]), str(path[-1])
    if len(path) != 3:
        raise DesignError("vary one number of the input's signal (inputs.NAME.value, inputs.NAME.amplitude)", key)
    signal = scenario.signals[name]
    if field not in {f.name for f in fields(signal)} or field == "kind":
        raise DesignError(f"the {type(signal).__name__.lower()} signal of {name} has no number {field!r}", key)
    t_end = scenario.simulation.t_end

    def level(value: float) -> float:
        try:
            return float(replace(signal, **{field: value}).peak(t_end))
        except (TypeError, ValueError, PhsBlocksError) as err:
            raise DesignError(f"cannot set {field} = {value:g}: {err}", key) from None

    a, b = (lo, hi) if hi > lo else (lo - 1.0, lo + 1.0)
    samples = np.linspace(a, b, 5)
    levels = np.array([level(v) for v in samples])
    slope = (levels[-1] - levels[0]) / (b - a)
    offset = levels[0] - slope * a
    scale = max(np.max(np.abs(levels)), 1e-300)
    if slope == 0 or np.max(np.abs(offset + slope * samples - levels)) > 1e-9 * scale:
        raise DesignError(f"the level {name} holds (its value of largest magnitude over the run) is not "
                          f"{'changed' if slope == 0 else 'affine'} by {field} over {lo:g}:{hi:g}; vary the "
                          f"level itself (a constant's value, a pulse's or step's amplitude)", key)
    return Variable(key, (path,), lo, hi, "input", input=name, offset=float(offset), slope=float(slope))


def get_value(data: Mapping[str, Any], path: Path) -> Any:
    for part in path:
        data = data[part]
    return data


def put_value(data: dict, variable: Variable, value: float) -> None:
    """Set ``value`` at every path of ``variable`` in the mapping ``data`` (in place)."""
    for path in variable.paths:
        parent = get_value(data, path[:-1])
        parent[path[-1]] = float(value)
