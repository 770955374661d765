"""What a parameter name or key path sets in a scenario: the names of sweeps, of inverse design
and of ``Scenario.with_values`` (re-exported by :mod:`phs_blocks.sweeps.keys`).

A name resolves to one or more key paths of the scenario's mapping (:meth:`Scenario.to_dict`,
the YAML format), so a variant is the base mapping with those values put in and validated like
any scenario. The names are the scenario's one naming rule (:mod:`phs_blocks.scenario.names`,
as for ``with_values``, identification and the FMU):

* model.md's beam names ``E``, ``rho``, ``A``, ``I``, ``a_M``, ``a_K``;
* a chamber parameter alone (``K_f``, ``eta``, ...): every chamber's, set to one value; the
  same as ``chambers[*].K_f``;
* one chamber's, in either spelling: ``chambers[2].K_f`` (0-based list index, as in key paths)
  or ``K_f_3`` (1-based suffix, as ``theta_3`` and the FMU's ``K_f_3``): both name the third
  chamber;
* a user block's parameter (``spring.k``, for ``blocks: {spring: ...}``);

and, beyond the rule, any key path of the scenario: ``inputs.u_H.amplitude``,
``simulation.t_end``, ``beam.rayleigh.a_K``, ``beam.thickness``, ``sheet.inertia[0]``,
``chambers[*].eta``.
"""

from __future__ import annotations

import copy
import difflib
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping

from ..core.errors import PhsBlocksError, ScenarioError, SweepError
from .names import (BEAM_KEYS, CHAMBER_FIELDS, CHAMBER_NAMES, _number, apply_values, find_name,
                    unknown_name)

if TYPE_CHECKING:
    from .spec import Scenario

Path = tuple[str | int, ...]
_SEGMENT = re.compile(r"^(?P<name>[A-Za-z_][A-Za-z0-9_]*)(?P<indices>(?:\[(?:\d+|\*)\])*)$")
_INDEX = re.compile(r"\[(\d+|\*)\]")


@dataclass(frozen=True)
class Target:
    """Where a varied name puts its values.

    Parameters
    ----------
    key : str
        The name as the user wrote it (the table's column).
    paths : tuple of key paths
        Every place in the scenario mapping it sets (several for a shared chamber name).
    text : bool
        True when the values are strings (such as a chamber's ``input``), else numbers.
    """

    key: str
    paths: tuple[Path, ...]
    text: bool = False

    @property
    def key_paths(self) -> tuple[str, ...]:
        return tuple(format_path(p) for p in self.paths)


def format_path(path: Path) -> str:
    """``("chambers", 2, "K_f")`` -> ``"chambers[2].K_f"``."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
    return out


def resolve(key: str, scenario: "Scenario", base: Mapping[str, Any] | None = None) -> Target:
    """The :class:`Target` of ``key`` in ``scenario`` (``base``: its mapping, if at hand).

    Raises
    ------
    SweepError
        Naming the key, for a name that sets nothing in this scenario (with a did-you-mean
        hint), a chamber number out of range, or a whole section instead of a value.
    """
    if not isinstance(key, str) or not key.strip():
        raise SweepError(f"a parameter name must be a non-empty string, got {key!r}", "vary")
    key = key.strip()
    base = scenario.to_dict() if base is None else base
    try:
        named = find_name(key, scenario)
    except PhsBlocksError as err:
        raise SweepError(err.message, key) from None
    paths = named.paths if named is not None else _key_paths(key, base)
    for path in paths:
        _check_leaf(key, path, base, type(scenario))
    present = [_get(base, p) for p in paths if _has(base, p)]
    return Target(key, paths, text=bool(present) and all(isinstance(v, str) for v in present))


def _key_paths(key: str, base: Mapping[str, Any]) -> tuple[Path, ...]:
    """Paths of a key path (``chambers[*].eta`` expands ``*``), or a user block's parameter."""
    segments = key.split(".")
    blocks = base.get("blocks")
    if isinstance(blocks, Mapping) and segments[0] in blocks and segments[0] not in base:
        segments = ["blocks", *segments]
    paths: list[Path] = [()]
    for segment in segments:
        match = _SEGMENT.match(segment)
        if match is None:
            raise SweepError("not a parameter name or key path (such as K_f, chambers[2].K_f, K_f_3, "
                             "inputs.u_H.amplitude)", key)
        grown = []
        for path in paths:
            grown.append((*path, match.group("name")))
        paths = grown
        for index in _INDEX.findall(match.group("indices")):
            grown = []
            for path in paths:
                node = _get(base, path) if _has(base, path) else None
                if not isinstance(node, list):
                    raise SweepError(f"{format_path(path)} is not a list", key)
                if index == "*":
                    grown += [(*path, i) for i in range(len(node))]
                elif int(index) >= len(node):
                    raise SweepError(f"{format_path(path)} has {len(node)} items ({format_path(path)}[0] .. "
                                     f"[{len(node) - 1}], 0-based)", key)
                else:
                    grown.append((*path, int(index)))
            paths = grown
    return tuple(paths)


def _check_leaf(key: str, path: Path, base: Mapping[str, Any], cls: type) -> None:
    """A path must end at a value of the scenario, or at a key its section accepts."""
    if path[0] == "chamber_defaults":
        raise SweepError(f"a sweep sets the chambers themselves: {path[-1]} or chambers[*].{path[-1]} sets every "
                         "chamber", key)
    if len(path) == 1 and path[0] not in base:
        raise SweepError(_unknown(key, base), key)
    for depth in range(1, len(path)):
        if not _has(base, path[:depth]):
            raise SweepError(f"the scenario has no {format_path(path[:depth])}{_hint(key, base)}", key)
    if _has(base, path):
        value = _get(base, path)
        if isinstance(value, Mapping):
            raise SweepError(f"{format_path(path)} is a section; vary one of its keys "
                             f"({', '.join(f'{key}.{k}' for k in value)})", key)
        if isinstance(value, list):
            raise SweepError(f"{format_path(path)} is a list; vary one item ({key}[0]) or all ({key}[*])", key)
        return
    parent = _get(base, path[:-1])
    if not isinstance(parent, Mapping):
        raise SweepError(f"{format_path(path[:-1])} holds no keys", key)
    # A key the base scenario leaves at its default (beam.area, simulation.max_step): ask the
    # scenario parser whether the section accepts it.
    probe = copy.deepcopy(dict(base))
    _get(probe, path[:-1])[path[-1]] = 1.0
    from .parse import parse_scenario

    try:
        parse_scenario(cls, probe)
    except ScenarioError as err:
        if err.path == format_path(path) and err.message.startswith("unknown key"):
            raise SweepError(err.message, key) from None


def _hint(key: str, base: Mapping[str, Any]) -> str:
    names = candidate_names(base)
    hint = {n.lower(): n for n in names}.get(key.lower())
    if hint is None:
        close = difflib.get_close_matches(key, names, n=1, cutoff=0.6)
        hint = close[0] if close else None
    return f"; did you mean {hint!r}?" if hint and hint != key else ""


def _unknown(key: str, base: Mapping[str, Any]) -> str:
    beam = f"beam {', '.join(BEAM_KEYS)}; " if "beam" in base else ""
    return (f"unknown parameter{_hint(key, base)} (names: {beam}chamber ones such as K_f for every chamber, "
            "chambers[i].K_f or K_f_<i+1> for one; any key path such as inputs.u_H.amplitude)")


def candidate_names(base: Mapping[str, Any]) -> list[str]:
    """Every name that sets a value of ``base`` (for hints)."""
    names = list(BEAM_KEYS) if "beam" in base else []
    names += list(CHAMBER_NAMES)
    chambers = base.get("chambers", [])
    names += [f"{k}_{i + 1}" for i in range(len(chambers)) for k in CHAMBER_FIELDS]

    def walk(node: Any, path: Path) -> None:
        if isinstance(node, Mapping):
            for k, v in node.items():
                walk(v, (*path, k))
        elif isinstance(node, list) and node and all(isinstance(v, (Mapping, list)) for v in node):
            for i, v in enumerate(node):
                walk(v, (*path, i))
        elif path and not isinstance(node, list):
            names.append(format_path(path))

    walk(base, ())
    return names


def _has(data: Any, path: Path) -> bool:
    for part in path:
        if isinstance(part, int):
            if not isinstance(data, list) or part >= len(data):
                return False
        elif not isinstance(data, Mapping) or part not in data:
            return False
        data = data[part]
    return True


def _get(data: Any, path: Path) -> Any:
    for part in path:
        data = data[part]
    return data


def put(data: dict, target: Target, value: Any) -> None:
    """Set ``value`` at every path of ``target`` in the mapping ``data`` (in place)."""
    for path in target.paths:
        _get(data, path[:-1])[path[-1]] = value


def with_values(scenario: "Scenario", values: Mapping[str, Any]) -> "Scenario":
    """``scenario`` with the physical parameters named in ``values`` changed, validated.

    Names (:mod:`.names`' rule): beam parameters (``E``, ``rho``, ``A``, ``I``, ``a_M``,
    ``a_K``); a chamber parameter alone sets every chamber (``K_f``), with a 1-based suffix one
    chamber (``K_f_3``, like the ``theta_3`` column) or as a key path, 0-based
    (``chambers[2].K_f``, the same chamber); a user block's as ``block.parameter`` (``spring.k``);
    and, as a sweep takes them, key paths of the YAML format (``simulation.rtol``,
    ``inputs.u_H.amplitude``).

    Raises
    ------
    PhsBlocksError
        For an unknown name (with a hint), two names that set the same thing, or a value that
        is no number (a string, a boolean, an integer beyond the range of a double).
    ScenarioError
        For a value the scenario's rules refuse, at its key path.
    """
    pairs: list = []
    paths: dict[str, Any] = {}
    for name, value in values.items():
        target = find_name(name, scenario)
        if target is not None:
            pairs.append((target, value))
        elif isinstance(name, str) and ("." in name or "[" in name):
            paths[name] = value  # a key path of the format, as a sweep takes it
        else:
            raise PhsBlocksError(unknown_name(name, scenario), name)
    new = apply_values(scenario, pairs)
    return _with_key_paths(new, paths) if paths else new


def _with_key_paths(scenario: "Scenario", values: Mapping[str, Any]) -> "Scenario":
    """``scenario`` with values put at key paths of its mapping (``simulation.rtol``,
    ``inputs.u_H.amplitude``), validated: the sweep's rule (:func:`resolve`)."""
    from dataclasses import replace as dc_replace

    from .parse import parse_scenario

    data = scenario.to_dict()
    for name, value in values.items():
        try:
            target = resolve(name, scenario, data)
        except PhsBlocksError as err:  # the sweep's rule, said as with_values' own
            raise PhsBlocksError(err.message, err.path) from None
        if target.text:
            if not isinstance(value, str):
                raise PhsBlocksError(f"expected a name (a string), got {value!r}"[:120], name)
            put(data, target, value)
        else:
            put(data, target, _number(value, name))
    return dc_replace(parse_scenario(type(scenario), data, None, folder=scenario.folder), source=scenario.source)
