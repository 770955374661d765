"""Which physical parameters an identification varies, and how a value vector becomes a scenario.

Names are those of model.md: beam parameters (``E``, ``rho``, ``A``, ``I``, ``a_M``, ``a_K``) and
chamber parameters (``L_ind``, ``K_f``, ``alpha``, ...). A chamber name alone is shared by every
chamber (``K_f`` sets all of them to one value); ``chambers[3].K_f`` is chamber 3's own (0-based,
like the scenario's key paths). Every parameter is positive and is identified through its
logarithm, so positivity holds at every iterate.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, fields, replace
from typing import Sequence

import numpy as np

from ..blocks import ChamberElectrics, HydraulicCoupling
from ..core.block import Block
from ..core.errors import PhsBlocksError
from ..scenario import Scenario
from ..scenario.spec import BEAM_PARAMETERS, CHAMBER_PARAMETERS

#: Chamber parameters that can be identified: every physical one except those that fix where the
#: chamber couples to the beam (the mesh needs a node there, so they cannot vary continuously).
CHAMBER_IDENTIFIABLE: dict[str, tuple[str, str]] = {
    **{k: v for k, v in CHAMBER_PARAMETERS.items() if k not in ("L_e", "L_v")},
    "eta": ("1", "coupling correction factor"),
}

_GEOMETRIC = {
    "L_e": "moves the coupling point start + L_e + L_v/2, where the mesh needs a node",
    "L_v": "moves the coupling point start + L_e + L_v/2, where the mesh needs a node",
    "start": "is the chamber's position, where the mesh needs a node",
}

#: The paper's and other usual spellings, for hints.
_ALIASES = {"L_i": "L_ind", "L": "L_ind", "R_i": "R", "r_i": "r", "eta_i": "eta", "EI": "E",
            "rhoA": "rho", "damping": "a_K", "K_fluid": "K_f", "gamma": "alpha"}

_PER_CHAMBER = re.compile(r"^chambers\[(\d+)\]\.([A-Za-z_][A-Za-z0-9_]*)$")

_ELECTRICS = {f.name for f in fields(ChamberElectrics)}
_HYDRAULICS = {f.name for f in fields(HydraulicCoupling)}


class ParameterError(PhsBlocksError):
    """A parameter list that cannot be identified (unknown name, zero start value, overlap)."""


@dataclass(frozen=True)
class Parameter:
    """One identified quantity.

    Parameters
    ----------
    name : str
        As the user wrote it: ``"a_K"``, ``"K_f"`` (shared) or ``"chambers[3].K_f"``.
    field : str
        The model.md name (``"K_f"``).
    chambers : tuple of int
        0-based indices of the chambers it sets; empty for a beam parameter.
    start : float
        The scenario's value (the identification's starting point).
    unit : str
        SI unit.
    """

    name: str
    field: str
    chambers: tuple[int, ...]
    start: float
    unit: str

    @property
    def on_beam(self) -> bool:
        return not self.chambers


def parameter_names(scenario: Scenario) -> list[str]:
    """Every name :func:`parse_parameters` accepts for ``scenario``."""
    names = list(BEAM_PARAMETERS) + list(CHAMBER_IDENTIFIABLE)
    names += [f"chambers[{i}].{k}" for i in range(len(scenario.chambers)) for k in CHAMBER_IDENTIFIABLE]
    return names


def parse_parameters(text: str | Sequence[str], scenario: Scenario) -> tuple[Parameter, ...]:
    """Read ``"L_ind,a_K,chambers[3].K_f"`` (or a list of names) for ``scenario``.

    Raises
    ------
    ParameterError
        For an unknown name (with a did-you-mean hint), a duplicate, a per-chamber name that a
        shared one already covers, a shared name whose chambers disagree, or a start value that
        is not positive.
    """
    items = [s.strip() for s in (text.split(",") if isinstance(text, str) else text)]
    if scenario.beam is None:
        raise ParameterError("identification fits the tip deflection: it needs a beam scenario "
                             "(the low-scale model has no tip)", "beam")
    if not items or any(not s for s in items):
        raise ParameterError("give a comma-separated list of parameter names, e.g. L_ind,a_K,K_f", "--params")
    out: list[Parameter] = []
    for name in items:
        out.append(_parameter(name, scenario))
    seen: dict[tuple[str, int | None], str] = {}
    for p in out:
        keys = [(p.field, None)] if p.on_beam else [(p.field, i) for i in p.chambers]
        for key in keys:
            if key in seen:
                other = seen[key]
                why = "is given twice" if other == p.name else f"overlaps {other!r} (a shared name sets every chamber)"
                raise ParameterError(f"parameter {p.name!r} {why}", "--params")
            seen[key] = p.name
    return tuple(out)


def _parameter(name: str, scenario: Scenario) -> Parameter:
    n_chambers = len(scenario.chambers)
    match = _PER_CHAMBER.match(name)
    field, index = (match.group(2), int(match.group(1))) if match else (name, None)
    if field in _GEOMETRIC:
        raise ParameterError(f"{name!r} cannot be identified: it {_GEOMETRIC[field]}; the identification "
                             "keeps the mesh", "--params")
    if index is not None:
        if field not in CHAMBER_IDENTIFIABLE:
            raise ParameterError(_unknown(name, scenario), "--params")
        if index >= n_chambers:
            raise ParameterError(f"{name!r}: the scenario has {n_chambers} chambers (chambers[0] .. "
                                 f"chambers[{n_chambers - 1}])", "--params")
        value = getattr(scenario.chambers[index], field)
        parameter = Parameter(name, field, (index,), float(value), CHAMBER_IDENTIFIABLE[field][0])
    elif field in BEAM_PARAMETERS:
        parameter = Parameter(name, field, (), float(getattr(scenario.beam, field)), BEAM_PARAMETERS[field][0])
    elif field in CHAMBER_IDENTIFIABLE:
        values = np.array([getattr(c, field) for c in scenario.chambers], float)
        if np.ptp(values) > 1e-12 * np.max(np.abs(values)):
            listing = ", ".join(f"{v:g}" for v in values)
            raise ParameterError(
                f"{name!r} differs between chambers ({listing}): a shared name needs one common value; "
                f"identify them per chamber (chambers[0].{field}, ...)", "--params")
        parameter = Parameter(name, field, tuple(range(n_chambers)), float(values[0]),
                              CHAMBER_IDENTIFIABLE[field][0])
    else:
        raise ParameterError(_unknown(name, scenario), "--params")
    if not parameter.start > 0:
        where = f"beam.rayleigh.{field}" if field in ("a_M", "a_K") else "the scenario"
        raise ParameterError(
            f"{name!r} starts at {parameter.start:g} in {where}: parameters are identified through their "
            "logarithm and need a positive starting value", "--params")
    return parameter


def _unknown(name: str, scenario: Scenario) -> str:
    valid = parameter_names(scenario)
    field = name.rsplit(".", 1)[-1]
    hint = _ALIASES.get(field)
    if hint is None:
        lowered = {v.lower(): v for v in valid}
        hint = lowered.get(name.lower())
    if hint is None:
        close = difflib.get_close_matches(name, valid, n=1, cutoff=0.6)
        hint = close[0] if close else None
    elif name != field:
        hint = name[: len(name) - len(field)] + hint
    extra = f"; did you mean {hint!r}?" if hint else ""
    return (f"unknown parameter {name!r}{extra} (beam: {', '.join(BEAM_PARAMETERS)}; chambers, shared or "
            f"as chambers[i].NAME: {', '.join(CHAMBER_IDENTIFIABLE)})")


def apply_parameters(scenario: Scenario, parameters: Sequence[Parameter], values: Sequence[float]) -> Scenario:
    """``scenario`` with every parameter set to its value (SI units)."""
    beam_changes = {}
    chamber_changes: dict[int, dict[str, float]] = {}
    for p, v in zip(parameters, values):
        if p.on_beam:
            beam_changes[p.field] = float(v)
        else:
            for i in p.chambers:
                chamber_changes.setdefault(i, {})[p.field] = float(v)
    changes = {}
    if beam_changes:
        changes["beam"] = replace(scenario.beam, **beam_changes)
    if chamber_changes:
        changes["chambers"] = tuple(replace(c, **chamber_changes[i]) if i in chamber_changes else c
                                    for i, c in enumerate(scenario.chambers))
    return scenario.replace(**changes) if changes else scenario


def parameter_blocks(scenario: Scenario, parameters: Sequence[Parameter]) -> dict[str, Block]:
    """The interconnection's blocks that ``parameters`` touch, rebuilt from ``scenario``.

    Block names are those of :func:`~phs_blocks.interconnect.curling_actuator`: ``"beam"``,
    ``"chamber{i}.electrics"`` and ``"chamber{i}.hydraulics"`` (``i`` 1-based).
    """
    out: dict[str, Block] = {}
    for p in parameters:
        if p.on_beam:
            out["beam"] = scenario.beam.block(scenario.chambers)
            continue
        for i in p.chambers:
            chamber = scenario.chambers[i]
            if p.field in _ELECTRICS:
                out[f"chamber{i + 1}.electrics"] = chamber.electrics()
            if p.field in _HYDRAULICS:
                out[f"chamber{i + 1}.hydraulics"] = chamber.hydraulics()
    return out
