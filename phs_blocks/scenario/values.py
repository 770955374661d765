"""A scenario's parameters on its parametric engine model (:mod:`phs_blocks.core.values`).

The names are those of the FMU and of identification (:mod:`phs_blocks.scenario.names`): the
beam's ``E``, ``rho``, ``A``, ``I``, ``a_M``, ``a_K``; a chamber parameter alone for every
chamber (``K_f``, priority 0) or with a 1-based suffix for one (``K_f_3``, priority 1); a
scenario block's ``spring.k``; and every block parameter by its block's name
(``chamber3.hydraulics.K_f``, priority 2). On a beam, ``start``, ``L_e`` and ``L_v`` move a
chamber's coupling point (a mesh node): they are fixed, and the engine refuses them with the
reason. A shared parameter starts at chamber 1's value (the FMU's convention).

:func:`variant` gives the scenario with new values and its system, recomputed in C on the
structure of the scenario's assembled system (no assembly).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping

from ..core.errors import PhsBlocksError
from ..core.system import PortHamiltonianSystem
from ..core.values import BLOCK_PRIORITY, FIXED, NONNEGATIVE, POSITIVE, NamedParameter, ValuesTemplate
from ..interconnect.hasel import CHAMBER_POSITIVE
from .names import BEAM_NAMES, CHAMBER_NAMES, resolve_name
from .sections import NONNEGATIVE_PARAMETERS

if TYPE_CHECKING:
    from .spec import Scenario

#: Chamber fields of the chamber's electrical and hydraulic blocks.
ELECTRICS_FIELDS = ("L_p", "L_v", "L_e", "X_h", "w", "h_f", "eps_r", "eps0", "R", "r", "L_ind", "alpha", "beta")
HYDRAULICS_FIELDS = ("L_p", "L_v", "K_l", "K_f", "eta")

#: Why a chamber field is fixed on a beam.
ON_A_BEAM = {
    "start": "it moves the chamber along the strip: its coupling point start + L_e + L_v/2 must be a mesh node "
             "(build the scenario with the new value)",
    "L_e": "it moves the chamber's coupling point start + L_e + L_v/2, which must be a mesh node (build the "
           "scenario with the new value)",
    "L_v": "it moves the chamber's coupling point start + L_e + L_v/2 and its end, which must be mesh nodes "
           "(build the scenario with the new value)",
}
IN_THE_SHEET = {"start": "a chamber's start has no meaning in the low-scale model"}


def _targets(scenario: Scenario, field: str, i: int) -> tuple[str, ...]:
    """The block parameters a chamber field of chamber i (0-based) sets."""
    out = []
    if field == "K_f" and scenario.beam is None:
        return (f"sheet.K_f[{i + 1}]",)
    if field in ELECTRICS_FIELDS:
        out.append(f"chamber{i + 1}.electrics.{field}")
    if field in HYDRAULICS_FIELDS:
        out.append(f"chamber{i + 1}.hydraulics.{field}")
    return tuple(out)


def _flags(field: str) -> int:
    if field in NONNEGATIVE_PARAMETERS:
        return NONNEGATIVE
    if field in CHAMBER_POSITIVE or field in BEAM_NAMES:
        return POSITIVE
    return 0


def scenario_parameters(scenario: Scenario) -> tuple[list[NamedParameter], dict[str, str]]:
    """The scenario's parameter names (aliases of block parameters) and the block parameters
    the scenario's structure fixes, with the reason."""
    names: list[NamedParameter] = []
    fixed: dict[str, str] = {}
    why_of = ON_A_BEAM if scenario.beam is not None else IN_THE_SHEET
    if scenario.beam is not None:
        for f in BEAM_NAMES:
            names.append(NamedParameter(f, (f"beam.{f}",), float(getattr(scenario.beam, f)), _flags(f), 0))
    chambers = scenario.chambers
    for f in CHAMBER_NAMES:
        if f == "coupling":
            continue
        why = why_of.get(f, "")
        per = [NamedParameter(f"{f}_{i + 1}", _targets(scenario, f, i), float(getattr(c, f)),
                              (FIXED if why else _flags(f)), 1, why) for i, c in enumerate(chambers)]
        if why:
            for i in range(len(chambers)):
                for t in _targets(scenario, f, i):
                    fixed[t] = why
        shared = NamedParameter(f, tuple(t for p in per for t in p.targets), per[0].start if per else 0.0,
                                FIXED if why else _flags(f), 0, why)
        names += [shared] + per
    return names, fixed


class ScenarioTemplate(ValuesTemplate):
    """The parametric model of a scenario's system, with the scenario's names."""

    def __init__(self, scenario: Scenario, system: PortHamiltonianSystem | None = None) -> None:
        system = system or scenario.build()
        names, fixed = scenario_parameters(scenario)
        super().__init__(system, names, fixed)
        self.scenario = scenario

    def block_values(self, values: Mapping[str, Any]) -> tuple[Scenario, dict[str, float]]:
        """The scenario with ``values`` (scenario names, as ``Scenario.with_values`` reads them)
        applied, and the block parameters that change, by their block names.

        Raises
        ------
        PhsBlocksError
            An unknown name, or a parameter the structure fixes changed (naming it and why).
        """
        scenario = self.scenario
        new = scenario.with_values(dict(values))
        out: dict[str, float] = {}
        given: dict[str, str] = {}  # block parameter -> the name that set it
        for name in values:
            target = resolve_name(name, scenario)
            if target.kind == "beam":
                sets = {f"beam.{target.field}": float(getattr(new.beam, target.field))}
            elif target.kind == "chamber":
                if target.field == "coupling":
                    raise PhsBlocksError("the coupling of a chamber is structure: build the scenario with it", name)
                sets = {t: float(getattr(new.chambers[i], target.field)) for i in target.chambers
                        for t in _targets(scenario, target.field, i)}
            else:
                spec = next(b for b in new.blocks if b.name == target.block)
                sets = {f"{target.block}.{target.field}": float(spec.values.get(target.field, values[name]))}
            out.update(sets)
            given.update(dict.fromkeys(sets, name))
        for t, value in out.items():
            p = self.parameters.get(t)
            if p is None:
                raise PhsBlocksError(f"{t} is not a parameter of the model's blocks", given[t])
            if p.fixed and value != p.start:
                raise PhsBlocksError(f"fixed: {p.why}", given[t])
        return new, out

    def variant(self, values: Mapping[str, Any]) -> PortHamiltonianSystem:  # type: ignore[override]
        """The system with ``values`` (scenario names, ``K_f_3``; or block names, ``beam.E``)."""
        scenario_names = {k: v for k, v in values.items() if k not in self.parameters or k in self._aliases}
        blocks = {k: float(v) for k, v in values.items() if k not in scenario_names}
        if scenario_names:
            _, out = self.block_values(scenario_names)
            blocks = {**out, **blocks}
        return super().variant(blocks)

    @property
    def _aliases(self) -> set[str]:
        return {p.name for p in self._built.names if p.priority < BLOCK_PRIORITY}


def template(scenario: Scenario, system: PortHamiltonianSystem | None = None) -> ScenarioTemplate:
    """The scenario's template (cached on its system's plan)."""
    system = system or scenario.build()
    cached = system.plan.cache.get("scenario_template")
    if cached is None or cached.scenario != scenario or cached.system is not system:
        cached = system.plan.cache["scenario_template"] = ScenarioTemplate(scenario, system)
    return cached


def variant(scenario: Scenario, values: Mapping[str, Any], system: PortHamiltonianSystem | None = None
            ) -> tuple[Scenario, PortHamiltonianSystem]:
    """``scenario.with_values(values)`` and its system, the values recomputed in C on the
    structure of ``system`` (``scenario.build()`` when not given) instead of assembled again.

    Examples
    --------
    >>> sc2, system2 = variant(sc, {"K_f": 2.5, "E": 3e7})
    >>> result = sc2.simulate(system=system2)
    """
    t = template(scenario, system)
    new, blocks = t.block_values(values)
    return new, ValuesTemplate.variant(t, blocks)


def parametric_entries(scenario: Scenario, system: PortHamiltonianSystem | None = None) -> dict[str, Any]:
    """The named arrays of the scenario's parametric model file, with the scenario's parameter
    names (what a standalone FMU carries)."""
    from ..core.values import parametric_entries as entries

    system = system or scenario.build()
    names, fixed = scenario_parameters(scenario)
    return entries(system, names, fixed)
