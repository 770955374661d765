"""Reading and writing scenarios: YAML with numbers as numbers and the line of every key, and the
mapping of the YAML format a scenario is written as (:func:`scenario_to_dict`).

YAML 1.1 (PyYAML) reads ``2.66e7`` or ``5e-6`` as strings because they have no dot; scenarios
are full of such numbers, so the loader resolves every decimal or exponent form as a float.
Mappings and lists remember the line of each key or item (1-based) so that validation errors
can point at ``file:line``. Validation itself is :mod:`.parse`'s.
"""

from __future__ import annotations

import re
from dataclasses import asdict, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from ..control import ControllerSpec
from ..core.errors import PhsBlocksError
from ..core.paths import readable_file
from ..interconnect import Chamber
from ..simulate.signals import SIGNAL_KINDS, Signal

if TYPE_CHECKING:
    from .spec import Scenario

_FLOAT = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)


class LineDict(dict):
    """A mapping that remembers the line of each key (``lines[key]``)."""

    lines: dict

    def __reduce__(self):
        return (dict, (dict(self),))


class LineList(list):
    """A list that remembers the line of each item (``lines[i]``)."""

    lines: list

    def __reduce__(self):
        return (list, (list(self),))


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # libyaml parses 5x faster
    pass


_Loader.yaml_implicit_resolvers = {k: list(v) for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
for first in list("-+0123456789."):
    _Loader.yaml_implicit_resolvers[first] = [
        (tag, rx) for tag, rx in _Loader.yaml_implicit_resolvers.get(first, []) if tag != "tag:yaml.org,2002:float"
    ]
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))


_MERGE = "tag:yaml.org,2002:merge"


def _mapping(loader: _Loader, node: yaml.MappingNode) -> LineDict:
    """A mapping with its key lines; merge keys (``<<: *defaults``) give defaults that the
    mapping's own keys override; an own key given twice is an error."""
    own = [(k, v) for k, v in node.value if k.tag != _MERGE]
    loader.flatten_mapping(node)  # node.value = merged pairs (later merges win), then own pairs
    merged = node.value[: len(node.value) - len(own)]
    out = LineDict()
    out.lines = {}
    for key_node, value_node in merged:
        key = _key(loader, key_node)
        out[key] = loader.construct_object(value_node, deep=True)
        out.lines[key] = key_node.start_mark.line + 1
    seen = set()
    for key_node, value_node in own:
        key = _key(loader, key_node)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark
            )
        seen.add(key)
        out[key] = loader.construct_object(value_node, deep=True)
        out.lines[key] = key_node.start_mark.line + 1
    return out


def _key(loader: _Loader, node: yaml.Node) -> Any:
    """A mapping key: a scalar (a list or mapping as a key, ``? [a, b]``, is refused at its line)."""
    if not isinstance(node, yaml.ScalarNode):
        raise yaml.constructor.ConstructorError(
            None, None, f"a mapping key must be a name, not a {'list' if isinstance(node, yaml.SequenceNode) else 'mapping'}",
            node.start_mark)
    return loader.construct_object(node, deep=True)


#: Most digits of an integer a scenario file may hold (far beyond any supported magnitude, which
#: validation refuses with the key path; Python refuses
#: to read integers of more than 4300 digits from text).
MAX_INTEGER_DIGITS = 4000


def _integer(loader: _Loader, node: yaml.ScalarNode) -> int:
    digits = sum(ch.isdigit() for ch in str(node.value))
    if digits > MAX_INTEGER_DIGITS:
        raise yaml.constructor.ConstructorError(
            None, None, f"a {digits}-digit integer is beyond any supported magnitude (at most "
            f"{MAX_INTEGER_DIGITS} digits)", node.start_mark)
    return yaml.SafeLoader.construct_yaml_int(loader, node)


def _sequence(loader: _Loader, node: yaml.SequenceNode) -> LineList:
    out = LineList(loader.construct_object(item, deep=True) for item in node.value)
    out.lines = [item.start_mark.line + 1 for item in node.value]
    return out


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)
_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _sequence)
_Loader.add_constructor("tag:yaml.org,2002:int", _integer)


def load_yaml_text(text: str, source: str = "<string>") -> Any:
    """Parse YAML; a syntax error becomes a :class:`PhsBlocksError` at ``source:line``."""
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        line = f":{mark.line + 1}" if mark is not None else ""
        what = err.problem or str(err)
        kind = "YAML error" if isinstance(err, yaml.constructor.ConstructorError) else "YAML syntax error"
        raise PhsBlocksError(f"{kind}: {what}", f"{source}{line}") from None
    except yaml.YAMLError as err:
        raise PhsBlocksError(f"YAML error: {err}", source) from None


def read_text(path: str | Path) -> str:
    """A scenario file's content: a readable regular file of UTF-8 text, else a :class:`PhsBlocksError`."""
    path = readable_file(path, "scenario")
    try:
        return path.read_text(encoding="utf-8")
    except OSError as err:
        raise PhsBlocksError(f"cannot read: {err.strerror or err}", str(path)) from None
    except UnicodeDecodeError as err:
        raise PhsBlocksError(f"not UTF-8 text (byte 0x{err.object[err.start]:02x} at offset {err.start})",
                             str(path)) from None


def load_yaml(path: str | Path) -> Any:
    """Read and parse a YAML file."""
    return load_yaml_text(read_text(path), str(path))


class _Dumper(yaml.SafeDumper):
    pass


def _represent_float(dumper: yaml.SafeDumper, value: float):
    text = repr(float(value))
    if text in ("inf", "-inf", "nan"):
        text = {"inf": ".inf", "-inf": "-.inf", "nan": ".nan"}[text]
    return dumper.represent_scalar("tag:yaml.org,2002:float", text)


_Dumper.add_representer(float, _represent_float)
_Dumper.add_representer(LineDict, _Dumper.represent_dict)
_Dumper.add_representer(LineList, _Dumper.represent_list)
_Dumper.add_multi_representer(np.floating, lambda d, v: _represent_float(d, float(v)))
_Dumper.add_multi_representer(np.integer, lambda d, v: d.represent_int(int(v)))
_Dumper.add_representer(np.ndarray, lambda d, v: d.represent_list(v.tolist()))


def dump_yaml(data: Any) -> str:
    """YAML text that :func:`load_yaml_text` reads back to the same values."""
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=None, width=100)


# -- a scenario as the mapping of the YAML format ---------------------------------------------
def scenario_to_dict(scenario: Scenario, relative_to: str | Path | None = None) -> dict[str, Any]:
    """The scenario as a mapping in the YAML format (tables inline); :meth:`Scenario.from_dict`
    reads it back to the same scenario.

    ``relative_to``: the folder the mapping will be written to; a user block module found
    in the scenario's folder is then named by its file relative to it
    (``"../my_blocks.py:Spring"``), so the written file finds it.
    """
    out: dict[str, Any] = {"name": scenario.name}
    if scenario.description:
        out["description"] = scenario.description
    if scenario.beam is not None:
        b = scenario.beam
        beam: dict[str, Any] = {"length": b.length}
        if b.width is not None and b.thickness is not None:
            beam.update(width=b.width, thickness=b.thickness)
            if not np.isclose(b.A, b.width * b.thickness, rtol=1e-15):
                beam["area"] = b.A
            if not np.isclose(b.I, b.width * b.thickness**3 / 12, rtol=1e-15):
                beam["inertia"] = b.I
        else:
            beam.update(area=b.A, inertia=b.I)
        beam.update(density=b.rho, youngs_modulus=b.E, rayleigh={"a_M": b.a_M, "a_K": b.a_K})
        if b.theory != "linear":
            beam["theory"] = b.theory
        if b.nodes is not None:
            beam["nodes"] = list(b.nodes)
        else:
            beam["max_element_length"] = b.max_element_length
        out["beam"] = beam
    if scenario.sheet is not None:
        out["sheet"] = {"inertia": list(scenario.sheet.inertia), "damping": list(scenario.sheet.damping)}
    out["chambers"] = [
        {f.name: getattr(c, f.name) for f in fields(Chamber) if f.name != "coupling" or c.coupling != "absolute"}
        for c in scenario.chambers
    ]
    if scenario.blocks:
        out["blocks"] = {b.name: b.to_dict(relative_to) for b in scenario.blocks}
    if scenario.connections:
        out["connections"] = [list(pair) for pair in scenario.connections]
    if scenario.expose:
        out["expose"] = dict(scenario.expose)
    out["inputs"] = {name: signal_to_dict(s) for name, s in scenario.inputs}
    sim = {"t_end": scenario.simulation.t_end, "output_interval": scenario.simulation.output_interval,
           "rtol": scenario.simulation.rtol}
    if scenario.simulation.stages:
        sim["stages"] = scenario.simulation.stages
    if np.isfinite(scenario.simulation.max_step):
        sim["max_step"] = scenario.simulation.max_step
    if scenario.simulation.method != "radau":
        sim["method"] = scenario.simulation.method
    out["simulation"] = sim
    if scenario.controller is not None:
        out["controller"] = controller_to_dict(scenario.controller)
    return out


def signal_to_dict(signal: Signal) -> dict[str, Any]:
    """A signal as its scenario mapping ``{kind: ..., ...}``."""
    kind = next(k for k, cls in SIGNAL_KINDS.items() if type(signal) is cls)
    data = asdict(signal)
    if kind == "table":
        data = {"points": [list(p) for p in signal.points]}
    return {"kind": kind, **{k: (float(v) if isinstance(v, (int, float)) else v) for k, v in data.items()}}


def controller_to_dict(controller: ControllerSpec) -> dict[str, Any]:
    """A ``controller`` section as its mapping (only the gains that were given)."""
    out: dict[str, Any] = {"kind": controller.kind, "reference": signal_to_dict(controller.reference),
                           "gains": dict(controller.gains), "period": controller.period,
                           "limits": {"u_min": controller.u_min, "u_max": controller.u_max}}
    if controller.inputs:
        out["inputs"] = list(controller.inputs)
    if controller.family_points != 17:
        out["family_points"] = controller.family_points
    if controller.shape:
        out["shape"] = list(controller.shape)
        del out["reference"]
    if controller.shape_profiles:
        out["shape"] = [{"t": t, "angles": list(a)} for t, a in controller.shape_profiles]
        del out["reference"]
    return out
