"""YAML in and out: numbers as numbers, and the line of every key for error messages.

YAML 1.1 (PyYAML) reads ``2.66e7`` or ``5e-6`` as strings because they have no dot; scenarios
are full of such numbers, so the loader resolves every decimal or exponent form as a float.
Mappings and lists remember the line of each key or item (1-based) so that validation errors
can point at ``file:line``.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..core.errors import PhsBlocksError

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
        key = loader.construct_object(key_node, deep=True)
        out[key] = loader.construct_object(value_node, deep=True)
        out.lines[key] = key_node.start_mark.line + 1
    seen = set()
    for key_node, value_node in own:
        key = loader.construct_object(key_node, deep=True)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark
            )
        seen.add(key)
        out[key] = loader.construct_object(value_node, deep=True)
        out.lines[key] = key_node.start_mark.line + 1
    return out


def _sequence(loader: _Loader, node: yaml.SequenceNode) -> LineList:
    out = LineList(loader.construct_object(item, deep=True) for item in node.value)
    out.lines = [item.start_mark.line + 1 for item in node.value]
    return out


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)
_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _sequence)


def load_yaml_text(text: str, source: str = "<string>") -> Any:
    """Parse YAML; a syntax error becomes a :class:`PhsBlocksError` at ``source:line``."""
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        line = f":{mark.line + 1}" if mark is not None else ""
        what = err.problem or str(err)
        raise PhsBlocksError(f"YAML syntax error: {what}", f"{source}{line}") from None
    except yaml.YAMLError as err:
        raise PhsBlocksError(f"YAML error: {err}", source) from None


def load_yaml(path: str | Path) -> Any:
    """Read and parse a YAML file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise PhsBlocksError("file not found", str(path)) from None
    except (OSError, UnicodeDecodeError) as err:
        raise PhsBlocksError(f"cannot read: {err}", str(path)) from None
    return load_yaml_text(text, str(path))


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
