"""The one validation of :meth:`Scenario.replace`'s arguments.

A field is given either as the object the scenario holds (a :class:`SimulationSpec`, a tuple of
:class:`Chamber`, a :class:`ControllerSpec`...) or as the section of the YAML format a user
writes (``simulation={"t_end": 0.5}``, ``chambers=[{"start": 0.01}, ...]``,
``inputs={"u_H": {"kind": "constant", "value": 500}}``); a mapping for ``simulation``,
``beam``, ``sheet`` or ``controller`` changes the keys it gives and keeps the others. Either
way the changed scenario is validated by the rules of the format, once. Anything else (an
unknown field, a number where a section belongs) is a :class:`ScenarioError` naming the field.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any, Mapping

from ..control import ControllerSpec
from ..core.errors import ScenarioError
from ..interconnect import Chamber
from ..simulate.signals import Signal
from .sections import BeamSpec, SheetSpec, SimulationSpec
from .user_blocks import BlockSpec
from .yaml_io import signal_to_dict

if TYPE_CHECKING:
    from .spec import Scenario

#: Fields given as a mapping in the YAML format whose keys are merged over the current section.
MERGED_SECTIONS = {"simulation": SimulationSpec, "beam": BeamSpec, "sheet": SheetSpec, "controller": ControllerSpec}


def replaced(scenario: Scenario, changes: Mapping[str, Any]) -> Scenario:
    """``scenario`` with ``changes`` (field name -> object or YAML section), validated.

    Raises
    ------
    ScenarioError
        Naming the field (``simulation``) or, for a value the format refuses, its key path.
    """
    from .parse import parse_scenario

    known = [f.name for f in dataclasses.fields(scenario)]
    typed: dict[str, Any] = {}
    sections: dict[str, Any] = {}
    for field, value in changes.items():
        if field not in known:
            from .schema import suggest

            hint = suggest(field, known)
            extra = f"; did you mean {hint!r}?" if hint else ""
            raise ScenarioError(f"a scenario has no field {field!r}{extra} (fields: {', '.join(known)})", field)
        if _is_object(field, value):
            typed[field] = value
        else:
            sections[field] = _section(scenario, field, value)
    new = dataclasses.replace(scenario, **typed) if typed else scenario
    if sections:
        data = new.to_dict()
        data.update(sections)
        if "beam" in sections:
            data.pop("sheet", None)
        if "sheet" in sections:
            data.pop("beam", None)
        parsed = parse_scenario(type(scenario), data, None, folder=new.folder)
        return dataclasses.replace(parsed, source=new.source)
    new.validate()
    return new


def _is_object(field: str, value: Any) -> bool:
    """``value`` is what the dataclass holds for ``field`` (else it must be a YAML section)."""
    if field in ("name", "description"):
        if not isinstance(value, str):
            raise ScenarioError(f"expected a string, got {_kind(value)}", field)
        return True
    if field == "source":
        if value is not None and not isinstance(value, str):
            raise ScenarioError(f"expected a file name (a string) or None, got {_kind(value)}", field)
        return True
    if field in MERGED_SECTIONS:
        if isinstance(value, MERGED_SECTIONS[field]) or (value is None and field != "simulation"):
            return True
        if isinstance(value, Mapping):
            return False
        kind = MERGED_SECTIONS[field].__name__
        raise ScenarioError(f"expected a {kind} or a mapping of the YAML section, got {_kind(value)}", field)
    if field == "blocks":
        if _is_list(value) and all(isinstance(b, BlockSpec) for b in value):
            return True
        if isinstance(value, Mapping):
            return False
        raise ScenarioError(f"expected BlockSpecs or a mapping {{name: {{class: ...}}}}, got {_kind(value)}", field)
    if field == "chambers":
        if not _is_list(value):
            raise ScenarioError(f"expected a list of Chamber objects or mappings, got {_kind(value)}", field)
        for i, c in enumerate(value):
            if not isinstance(c, (Chamber, Mapping)):
                raise ScenarioError(f"expected a Chamber or a mapping of its keys, got {_kind(c)}", f"chambers[{i}]")
        return all(isinstance(c, Chamber) for c in value)
    if field == "inputs":
        if isinstance(value, Mapping):
            return False
        if _is_list(value) and all(_is_pair(p) and isinstance(p[1], Signal) for p in value):
            return True
        raise ScenarioError(f"expected a mapping {{input name: signal}}, got {_kind(value)}", field)
    if field in ("connections", "expose"):
        if field == "expose" and isinstance(value, Mapping):
            return False
        if _is_list(value) and all(_is_pair(p) and all(isinstance(s, str) for s in p) for p in value):
            return True
        raise ScenarioError(f"expected pairs of names, got {_kind(value)}", field)
    return True


def _section(scenario: Scenario, field: str, value: Any) -> Any:
    """The YAML section ``field`` becomes with ``value``."""
    if field in MERGED_SECTIONS:
        current = scenario.to_dict().get(field) or {}
        merged = {**current, **value}
        if field == "beam" and ({"width", "thickness"} & set(value)) and not ({"area", "inertia"} & set(value)):
            merged.pop("area", None)  # the cross-section follows the new width and thickness
            merged.pop("inertia", None)
        if field == "beam" and ({"nodes"} & set(value)):
            merged.pop("max_element_length", None)
        if field == "beam" and ({"max_element_length"} & set(value)):
            merged.pop("nodes", None)
        if field == "controller" and "shape" in value:
            merged.pop("reference", None)
        if field == "controller" and "reference" in value:
            merged.pop("shape", None)
        return merged
    if field == "chambers":
        names = [f.name for f in dataclasses.fields(Chamber)]
        return [c if isinstance(c, Mapping) else {n: getattr(c, n) for n in names} for c in value]
    if field == "inputs":
        return {n: signal_to_dict(s) if isinstance(s, Signal) else s for n, s in value.items()}
    return dict(value)


def _is_list(value: Any) -> bool:
    return isinstance(value, (list, tuple))


def _is_pair(value: Any) -> bool:
    return isinstance(value, (list, tuple)) and len(value) == 2


def _kind(value: Any) -> str:
    if value is None:
        return "None"
    if isinstance(value, bool):
        return f"a boolean ({value})"
    if isinstance(value, str):
        return f"a string ({value!r})"
    return f"{type(value).__name__} ({value!r})"[:80]
