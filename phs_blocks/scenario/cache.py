"""Build once, run many: the assembled systems of scenarios, kept and reused in this process.

A scenario's system depends only on its model: the beam or sheet, the chambers and the
scenario's inputs (not on its signals' shapes, simulation settings or description). Two
levels of reuse:

* the same model again (a scenario loaded twice, a sweep over ``inputs.u_H.amplitude`` or
  ``simulation.rtol``): the same system object, no assembly;
* the same *structure* with other values (a sweep over ``K_f`` or ``E``, Monte Carlo,
  identification): the values recomputed in C on the first system's structure
  (:class:`~phs_blocks.scenario.values.ScenarioTemplate`), bit for bit what assembly gives
  (the tests compare every array and run).

What moves a mesh node (a chamber's ``start``, ``L_e``, ``L_v``), changes the mesh, the coupling,
the inputs or the beam's theory is structure: such a scenario is assembled. So is a variant the
engine refuses (a value of 0 where 0 removes entries from the pattern): zeros, in the template
or the variant, always rebuild. Scenarios with user blocks (``blocks:``) are never kept: their
classes live in files the user may edit between runs.

Loading an unchanged scenario file again gives the scenario read the first time (kept by the
file's name and content), without parsing it again.

The stores are bounded (least recently used first out) and safe to use from several threads.
"""

from __future__ import annotations

import dataclasses
import threading
from collections import OrderedDict
from typing import TYPE_CHECKING, Any, Callable, Hashable

from ..core.system import PortHamiltonianSystem

if TYPE_CHECKING:
    from .spec import Scenario
    from .values import ScenarioTemplate

#: Systems kept by model, and templates kept by structure.
MAX_SYSTEMS = 32
MAX_TEMPLATES = 8

_lock = threading.Lock()
_systems: OrderedDict[Hashable, PortHamiltonianSystem] = OrderedDict()
_templates: OrderedDict[Hashable, Any] = OrderedDict()  # a template, (scenario, system) or False
_counts = {"assembled": 0, "reused": 0, "variants": 0}
#: Scenarios kept by file and content (:func:`~phs_blocks.scenario.spec.load_scenario`).
MAX_LOADED = 16
_loaded: OrderedDict[tuple[str, str], Any] = OrderedDict()

#: Beam fields whose values the engine recomputes.
BEAM_VALUES = ("E", "rho", "A", "I", "a_M", "a_K")
#: Chamber fields that are structure on a beam (a mesh node), and always.
CHAMBER_STRUCTURE = ("start", "L_e", "L_v", "coupling", "input")


def model_key(scenario: Scenario) -> Hashable | None:
    """What the scenario's system depends on, hashable; None when it must not be kept."""
    if scenario.blocks:
        return None
    key = (scenario.name, scenario.beam, scenario.sheet, scenario.chambers, scenario.connections,
           scenario.expose, tuple(name for name, _ in scenario.inputs))
    try:
        hash(key)
    except TypeError:
        return None
    return key


def structure_key(scenario: Scenario) -> Hashable | None:
    """The model key with the values the engine recomputes left out; None when the values are
    not recomputed for such a scenario (the low-scale sheet is assembled each time)."""
    if scenario.blocks or scenario.beam is None:
        return None
    beam = dataclasses.replace(scenario.beam, **dict.fromkeys(BEAM_VALUES, 1.0))
    chambers = tuple(tuple(getattr(c, f) for f in CHAMBER_STRUCTURE) for c in scenario.chambers)
    return (scenario.name, beam, chambers, scenario.connections, scenario.expose,
            tuple(name for name, _ in scenario.inputs))


def _changes(template: ScenarioTemplate, scenario: Scenario) -> dict[str, float] | None:
    """The block parameters that differ from the template's scenario, or None when one cannot be
    recomputed (a zero on either side, a parameter the model does not have)."""
    from .values import ELECTRICS_FIELDS, HYDRAULICS_FIELDS

    base = template.scenario
    out: dict[str, float] = {}
    assert base.beam is not None and scenario.beam is not None
    pairs: list[tuple[str, float, float]] = [(f"beam.{f}", float(getattr(base.beam, f)), float(getattr(scenario.beam, f)))
                                             for f in BEAM_VALUES]
    for i, (old, new) in enumerate(zip(base.chambers, scenario.chambers)):
        if old == new:
            continue
        for f in dataclasses.fields(new):
            a, b = getattr(old, f.name), getattr(new, f.name)
            if a == b:
                continue
            if f.name in CHAMBER_STRUCTURE:
                return None
            if f.name in ELECTRICS_FIELDS:
                pairs.append((f"chamber{i + 1}.electrics.{f.name}", float(a), float(b)))
            if f.name in HYDRAULICS_FIELDS:
                pairs.append((f"chamber{i + 1}.hydraulics.{f.name}", float(a), float(b)))
            if f.name not in ELECTRICS_FIELDS and f.name not in HYDRAULICS_FIELDS:
                return None
    for target, a, b in pairs:
        if a == b:
            continue
        p = template.parameters.get(target)
        if a == 0.0 or b == 0.0 or p is None or p.fixed:
            return None
        out[target] = b
    return out


def _remember(store: OrderedDict, key: Hashable, value: Any, limit: int) -> None:
    store[key] = value
    store.move_to_end(key)
    while len(store) > limit:
        store.popitem(last=False)


def cached_build(scenario: Scenario, assemble: Callable[[Scenario], PortHamiltonianSystem]) -> PortHamiltonianSystem:
    """The system of ``scenario``: kept, a values variant of a kept structure, or ``assemble``-d.

    The template of a structure (its parametric model) is made when a second scenario of that
    structure with other values comes: a scenario run once pays nothing for it."""
    key = model_key(scenario)
    if key is None:
        return assemble(scenario)
    with _lock:
        system = _systems.get(key)
        if system is not None:
            _systems.move_to_end(key)
            _counts["reused"] += 1
            return system
        skey = structure_key(scenario)
        first = _templates.get(skey) if skey is not None else None
    system = _variant(first, skey, scenario) if first else None
    counted = "variants"
    if system is None:
        system = assemble(scenario)
        counted = "assembled"
        if skey is not None and first is None:
            with _lock:
                _remember(_templates, skey, (scenario, system), MAX_TEMPLATES)
    with _lock:
        _counts[counted] += 1
        _remember(_systems, key, system, MAX_SYSTEMS)
    return system


def _variant(first: Any, skey: Hashable, scenario: Scenario) -> PortHamiltonianSystem | None:
    """``scenario``'s system as a values variant of its structure's template (made from the first
    scenario of the structure if it is not yet), or None when it must be assembled."""
    from ..core.values import ValuesTemplate
    from .values import ScenarioTemplate

    template = first
    if isinstance(first, tuple):
        try:
            template = ScenarioTemplate(*first)
        except Exception:  # noqa: BLE001 - not parametric (a block without C formulas): assemble
            template = False
        with _lock:
            _remember(_templates, skey, template, MAX_TEMPLATES)
    if template is False:
        return None
    changes = _changes(template, scenario)
    if changes is None:
        return None
    if not changes:
        return template.system
    try:
        return ValuesTemplate.variant(template, changes)
    except Exception:  # noqa: BLE001 - a value the engine refuses: assembly says why, or builds it
        return None


def prepare(scenario: Scenario) -> PortHamiltonianSystem:
    """Build ``scenario`` and make its structure's template now (before threads ask for
    variants of it at once)."""
    system = scenario.build()
    skey = structure_key(scenario) if model_key(scenario) is not None else None
    with _lock:
        first = _templates.get(skey) if skey is not None else None
    if isinstance(first, tuple):
        _variant(first, skey, scenario)
    return system


def loaded(key: tuple[str, str]) -> Scenario | None:
    """The scenario loaded earlier from this ``(file, content)``, if it is kept."""
    with _lock:
        kept = _loaded.get(key)
        if kept is not None:
            _loaded.move_to_end(key)
        return kept


def keep_loaded(key: tuple[str, str], scenario: Scenario) -> None:
    """Keep a scenario read from ``(file, content)``: loading an unchanged file again gives the
    same (immutable) scenario without parsing it again."""
    with _lock:
        _remember(_loaded, key, scenario, MAX_LOADED)


def clear() -> None:
    """Forget every kept system, template and loaded scenario."""
    with _lock:
        _systems.clear()
        _templates.clear()
        _loaded.clear()


def counts() -> dict[str, int]:
    """How many systems were assembled, reused as they were, and made as values variants."""
    with _lock:
        return dict(_counts)
