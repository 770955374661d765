"""Which physical parameters an identification varies, and how a value vector becomes a scenario.

Names follow the scenario's one naming rule (:mod:`phs_blocks.scenario.names`): beam parameters
(``E``, ``rho``, ``A``, ``I``, ``a_M``, ``a_K``), chamber parameters (``L_ind``, ``K_f``,
``alpha``, ...) shared by every chamber (``K_f``) or of one chamber, ``K_f_3`` (1-based, like
``theta_3`` and the FMU) or ``chambers[2].K_f`` (0-based key path: the same chamber), and the
parameters of the scenario's own blocks (``spring.k``). Every parameter is positive and is
identified through its logarithm, so positivity holds at every iterate.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, fields, replace
from typing import Sequence

import numpy as np

from ..blocks import ChamberElectrics, HydraulicCoupling
from ..core.block import Block
from ..core.errors import IdentifiedParameterError as ParameterError
from ..core.errors import PhsBlocksError
from ..interconnect.hasel import turns_across
from ..scenario import Scenario
from ..scenario.names import resolve_name
from ..scenario.sections import BEAM_PARAMETERS, CHAMBER_PARAMETERS
from ..scenario.user_blocks import parameter_fields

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

_ELECTRICS = {f.name for f in fields(ChamberElectrics)}
_HYDRAULICS = {f.name for f in fields(HydraulicCoupling)}


@dataclass(frozen=True)
class Parameter:
    """One identified quantity.

    Parameters
    ----------
    name : str
        As the user wrote it: ``"a_K"``, ``"K_f"`` (shared), ``"K_f_4"`` or ``"chambers[3].K_f"``
        (the same chamber), ``"spring.k"``.
    field : str
        The model.md name (``"K_f"``) or the block's field (``"k"``).
    chambers : tuple of int
        0-based indices of the chambers it sets; empty for a beam or block parameter.
    start : float
        The scenario's value (the identification's starting point).
    unit : str
        SI unit ("" for a block parameter: blocks declare none).
    block : str or None
        The scenario block it belongs to (``"spring"``), None otherwise.
    """

    name: str
    field: str
    chambers: tuple[int, ...]
    start: float
    unit: str
    block: str | None = None

    @property
    def on_beam(self) -> bool:
        return not self.chambers and self.block is None


def parameter_names(scenario: Scenario) -> list[str]:
    """Every name :func:`parse_parameters` accepts for ``scenario`` (per chamber in both forms)."""
    n = len(scenario.chambers)
    names = list(BEAM_PARAMETERS) + list(CHAMBER_IDENTIFIABLE)
    names += [f"{k}_{i + 1}" for i in range(n) for k in CHAMBER_IDENTIFIABLE]
    names += [f"chambers[{i}].{k}" for i in range(n) for k in CHAMBER_IDENTIFIABLE]
    for spec in scenario.blocks:
        names += [f"{spec.name}.{k}" for k in parameter_fields(spec.block_class())]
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
    seen: dict[tuple[str, int | str | None], str] = {}
    for p in out:
        keys = [(p.field, p.block)] if not p.chambers else [(p.field, i) for i in p.chambers]
        for key in keys:
            if key in seen:
                other = seen[key]
                if other == p.name:
                    why = "is given twice"
                elif len(p.chambers) == 1 and all(len(q.chambers) == 1 for q in out if q.name == other):
                    why = f"names the same chamber as {other!r} (NAME_i is chambers[i-1].NAME)"
                else:
                    why = f"overlaps {other!r} (a shared name sets every chamber)"
                raise ParameterError(f"parameter {p.name!r} {why}", "--params")
            seen[key] = p.name
    return tuple(out)


def _parameter(name: str, scenario: Scenario) -> Parameter:
    try:
        target = resolve_name(name, scenario)
    except PhsBlocksError as err:
        message = err.message
        if message.startswith("unknown parameter"):
            message = _unknown(name, scenario)
        raise ParameterError(message if message.startswith("unknown") else f"{name!r}: {message}", "--params") from None
    if target.kind == "chamber" and target.field in _GEOMETRIC:
        raise ParameterError(f"{name!r} cannot be identified: it {_GEOMETRIC[target.field]}; the identification "
                             "keeps the mesh", "--params")
    if target.kind == "chamber" and target.field not in CHAMBER_IDENTIFIABLE:
        raise ParameterError(_unknown(name, scenario), "--params")
    if target.kind == "beam":
        parameter = Parameter(name, target.field, (), float(getattr(scenario.beam, target.field)),
                              BEAM_PARAMETERS[target.field][0])
    elif target.kind == "chamber":
        values = np.array(target.values(scenario), float)
        if target.shared and np.ptp(values) > 1e-12 * np.max(np.abs(values)):
            listing = ", ".join(f"{v:g}" for v in values)
            raise ParameterError(
                f"{name!r} differs between chambers ({listing}): a shared name needs one common value; "
                f"identify them per chamber ({target.field}_1, ... or chambers[0].{target.field}, ...)", "--params")
        parameter = Parameter(name, target.field, target.chambers, float(values[0]),
                              CHAMBER_IDENTIFIABLE[target.field][0])
    else:
        value = target.values(scenario)[0]
        if not (isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)):
            raise ParameterError(f"{name!r} is {value!r}: only numbers can be identified", "--params")
        parameter = Parameter(name, target.field, (), float(value), "", block=target.block)
    if not parameter.start > 0:
        where = {"a_M": "beam.rayleigh.a_M", "a_K": "beam.rayleigh.a_K"}.get(parameter.field, "the scenario")
        if parameter.block is not None:
            where = f"blocks.{parameter.block}.{parameter.field}"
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
    blocks = "".join(f"; {b.name}.NAME" for b in scenario.blocks)
    return (f"unknown parameter {name!r}{extra} (beam: {', '.join(BEAM_PARAMETERS)}; chambers, shared, as NAME_i "
            f"(chamber i, 1-based) or chambers[i].NAME (0-based): {', '.join(CHAMBER_IDENTIFIABLE)}{blocks})")


def apply_parameters(scenario: Scenario, parameters: Sequence[Parameter], values: Sequence[float]) -> Scenario:
    """``scenario`` with every parameter set to its value (SI units), validated.

    Raises
    ------
    PhsBlocksError
        A :class:`~phs_blocks.core.errors.ParameterError` or ``ScenarioError`` for values the
        model refuses (e.g. ``L_p <= L_v``).
    """
    beam_changes = {}
    chamber_changes: dict[int, dict[str, float]] = {}
    block_changes: dict[str, dict[str, float]] = {}
    for p, v in zip(parameters, values):
        if p.block is not None:
            block_changes.setdefault(p.block, {})[p.field] = float(v)
        elif p.on_beam:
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
    if block_changes:
        changes["blocks"] = tuple(b.with_values(**block_changes[b.name]) if b.name in block_changes else b
                                  for b in scenario.blocks)
    return scenario.replace(**changes) if changes else scenario


def parameter_blocks(scenario: Scenario, parameters: Sequence[Parameter]) -> dict[str, Block]:
    """The interconnection's blocks that ``parameters`` touch, rebuilt from ``scenario``.

    Block names are those of :func:`~phs_blocks.interconnect.curling_actuator`: ``"beam"``,
    ``"chamber{i}.electrics"`` and ``"chamber{i}.hydraulics"`` (``i`` 1-based), and the
    scenario's own blocks by their names.
    """
    out: dict[str, Block] = {}
    own = {b.name: b for b in scenario.blocks}
    for p in parameters:
        if p.block is not None:
            out[p.block] = own[p.block].block()
            continue
        if p.on_beam:
            out["beam"] = scenario.beam.block(scenario.chambers)
            continue
        beam = scenario.beam.block(scenario.chambers) if scenario.beam is not None else None
        for i in p.chambers:
            chamber = scenario.chambers[i]
            across = beam is not None and turns_across(beam, chamber)
            if p.field in _ELECTRICS:
                out[f"chamber{i + 1}.electrics"] = chamber.electrics(relative=across)
            if p.field in _HYDRAULICS:
                out[f"chamber{i + 1}.hydraulics"] = chamber.hydraulics(relative=across)
    return out
