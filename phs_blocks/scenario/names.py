"""The one naming rule for a scenario's parameters: ``with_values`` (:mod:`.key_paths`), sweeps,
identification and the FMU's parameters all resolve names here.

* beam: ``E``, ``rho``, ``A``, ``I``, ``a_M``, ``a_K`` (model.md's names);
* a chamber parameter alone sets every chamber: ``K_f``;
* one chamber, 1-based like the result columns (``theta_3``) and the FMU: ``K_f_3``;
* the same chamber as a key path, 0-based like error messages: ``chambers[2].K_f``;
* a parameter of a block the scenario adds (``blocks:``): ``spring.k``.

Where a shared name and a per-chamber name are given together, the per-chamber value wins for
its chamber (as in the FMU). :attr:`Target.paths` says where the YAML format keeps what a name
sets (a sweep also takes any other key path of the format, ``inputs.u_H.amplitude``).
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING, Any, Sequence

from ..core.errors import ParameterError, PhsBlocksError, ScenarioError
from ..interconnect import Chamber
from .user_blocks import parameter_fields

if TYPE_CHECKING:
    from .spec import Scenario

#: Beam parameter names (fields of BeamSpec).
BEAM_NAMES = ("E", "rho", "A", "I", "a_M", "a_K")

#: Where the YAML format keeps the beam's parameters.
BEAM_KEYS: dict[str, tuple[str, ...]] = {
    "E": ("beam", "youngs_modulus"),
    "rho": ("beam", "density"),
    "A": ("beam", "area"),
    "I": ("beam", "inertia"),
    "a_M": ("beam", "rayleigh", "a_M"),
    "a_K": ("beam", "rayleigh", "a_K"),
}

#: Chamber parameter names a name alone sets in every chamber (every field of Chamber but its input).
CHAMBER_NAMES = tuple(f.name for f in fields(Chamber) if f.name != "input")

#: Names of one chamber (``K_f_3``, ``chambers[2].K_f``): every field of Chamber.
CHAMBER_FIELDS = tuple(f.name for f in fields(Chamber))

#: Chamber fields that hold text (an input's name, the coupling), not numbers.
TEXT_FIELDS = frozenset({"input", "coupling"})

_KEY_PATH = re.compile(r"^chambers\[(\d+)\]\.([A-Za-z_][A-Za-z0-9_]*)$")
_SUFFIX = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*?)_(\d+)$")
_BLOCK = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\.([A-Za-z_][A-Za-z0-9_]*)$")


@dataclass(frozen=True)
class Target:
    """What a parameter name sets.

    Attributes
    ----------
    name : str
        As written (``"K_f_3"``).
    kind : {"beam", "chamber", "block"}
    field : str
        The field (``"K_f"``, ``"k"``).
    chambers : tuple of int
        0-based indices of the chambers it sets (all of them for a shared name).
    block : str or None
        The block's name for ``kind == "block"``.
    shared : bool
        A chamber name without an index (sets every chamber).
    """

    name: str
    kind: str
    field: str
    chambers: tuple[int, ...] = ()
    block: str | None = None
    shared: bool = False

    def values(self, scenario: "Scenario") -> list[Any]:
        """The scenario's current value(s): one per chamber set, else one."""
        if self.kind == "beam":
            return [getattr(scenario.beam, self.field)]
        if self.kind == "chamber":
            return [getattr(scenario.chambers[i], self.field) for i in self.chambers]
        spec = next(b for b in scenario.blocks if b.name == self.block)
        values = spec.values
        if self.field in values:
            return [values[self.field]]
        return [parameter_fields(spec.block_class())[self.field]]

    @property
    def key(self) -> tuple:
        """Identity of what is set, for overlaps (``K_f_3`` and ``chambers[2].K_f`` are one)."""
        return (self.kind, self.field, self.block, self.chambers)

    @property
    def paths(self) -> tuple[tuple[str | int, ...], ...]:
        """Where the YAML format (:meth:`Scenario.to_dict`) keeps what the name sets, one key path
        per value: ``("chambers", 2, "K_f")``, ``("beam", "youngs_modulus")``,
        ``("blocks", "spring", "k")``."""
        if self.kind == "beam":
            return (BEAM_KEYS[self.field],)
        if self.kind == "chamber":
            return tuple(("chambers", i, self.field) for i in self.chambers)
        return (("blocks", str(self.block), self.field),)


def resolve_name(name: str, scenario: "Scenario") -> Target:
    """The target of a parameter name for ``scenario``.

    Raises
    ------
    PhsBlocksError
        For an unknown name (with a did-you-mean hint) or a chamber that does not exist.
    """
    target = find_name(name, scenario)
    if target is None:
        raise PhsBlocksError(unknown_name(name, scenario), name)
    return target


def find_name(name: str, scenario: "Scenario") -> Target | None:
    """The target of a parameter name for ``scenario``, or None for a name the rule does not know
    (a sweep then reads it as a key path).

    Raises
    ------
    PhsBlocksError
        For a name of the rule that sets nothing here: a chamber that does not exist, a beam name
        on the low-scale model, a parameter a block does not have.
    """
    n = len(scenario.chambers)
    if not isinstance(name, str):
        raise PhsBlocksError(f"parameter names are strings, got {name!r}")
    match = _KEY_PATH.match(name) or _SUFFIX.match(name)
    if match is not None:
        if match.re is _KEY_PATH:
            index, field = int(match.group(1)), match.group(2)
        else:
            field, index = match.group(1), int(match.group(2)) - 1
        if field in CHAMBER_FIELDS:
            if not 0 <= index < n:
                raise PhsBlocksError(f"the scenario has {n} chamber{'s' if n != 1 else ''} (chambers[0] .. "
                                     f"chambers[{n - 1}]), 1-based {field}_1 .. {field}_{n} (numbers run from 1 "
                                     f"to {n})", name)
            return Target(name, "chamber", field, (index,))
    if name in BEAM_NAMES:
        if scenario.beam is None:
            raise PhsBlocksError("the low-scale model has no beam", name)
        return Target(name, "beam", name)
    if name in CHAMBER_NAMES:
        return Target(name, "chamber", name, tuple(range(n)), shared=True)
    match = _BLOCK.match(name)
    if match is not None:
        block, field = match.groups()
        spec = next((b for b in scenario.blocks if b.name == block), None)
        if spec is not None:
            known = parameter_fields(spec.block_class())
            if field in known:
                return Target(name, "block", field, block=block)
            hint = difflib.get_close_matches(field, known, n=1, cutoff=0.6)
            extra = f"; did you mean '{block}.{hint[0]}'?" if hint else ""
            raise PhsBlocksError(f"block {block!r} has no parameter {field!r}{extra} "
                                 f"(its parameters: {', '.join(known) or 'none'})", name)
    return None


def all_names(scenario: "Scenario") -> list[str]:
    """Every name :func:`resolve_name` accepts for ``scenario`` (per chamber: the suffix form)."""
    names = list(BEAM_NAMES) if scenario.beam is not None else []
    names += list(CHAMBER_NAMES)
    names += [f"{k}_{i}" for i in range(1, len(scenario.chambers) + 1) for k in CHAMBER_NAMES]
    for spec in scenario.blocks:
        names += [f"{spec.name}.{k}" for k in parameter_fields(spec.block_class())]
    return names


def unknown_name(name: str, scenario: "Scenario", hint: str | None = None) -> str:
    """The message for an unknown parameter name, with a hint."""
    if hint is None:
        valid = all_names(scenario) + [f"chambers[{i}].{k}" for i in range(len(scenario.chambers))
                                       for k in CHAMBER_NAMES]
        lowered = {v.lower(): v for v in valid}
        hint = lowered.get(name.lower())
        if hint is None:
            close = difflib.get_close_matches(name, valid, n=1, cutoff=0.6)
            hint = close[0] if close else None
    extra = f"; did you mean {hint!r}?" if hint else ""
    blocks = ", ".join(f"{b.name}.NAME" for b in scenario.blocks)
    return (f"unknown parameter {name!r}{extra} (beam: {', '.join(BEAM_NAMES)}; chambers: NAME for every chamber, "
            f"NAME_i for chamber i (1-based) or chambers[i].NAME (0-based), NAME one of "
            f"{', '.join(CHAMBER_NAMES)}" + (f"; blocks: {blocks}" if blocks else "") + ")")


def apply_values(scenario: "Scenario", pairs: Sequence[tuple[Target, Any]]) -> "Scenario":
    """``scenario`` with every target set to its value, validated (shared chamber values first,
    then per-chamber ones).

    Raises
    ------
    PhsBlocksError
        For two names that set the same thing; :class:`ScenarioError` for a value the
        scenario's rules refuse (naming its key path).
    """
    seen: dict[tuple, str] = {}
    for target, _ in pairs:
        keys = [target.key] if target.kind != "chamber" else [("chamber", target.field, None, (i,))
                                                               for i in target.chambers]
        for key in keys:
            other = seen.get(key)
            if other is not None and not (target.shared != _is_shared(other, pairs)):
                raise PhsBlocksError(f"sets the same parameter as {other!r}", target.name)
            seen.setdefault(key, target.name)
    beam: dict[str, float] = {}
    chambers: dict[int, dict[str, Any]] = {}
    blocks: dict[str, dict[str, Any]] = {}
    for target, value in sorted(pairs, key=lambda p: not p[0].shared):
        if target.kind == "beam":
            beam[target.field] = _number(value, target.name)
        elif target.kind == "chamber":
            for i in target.chambers:
                chambers.setdefault(i, {})[target.field] = (str(value) if target.field in TEXT_FIELDS
                                                            else _number(value, target.name))
        else:
            blocks.setdefault(target.block, {})[target.field] = value
    changes: dict[str, Any] = {}
    if beam:
        changes["beam"] = replace(scenario.beam, **beam)
    if chambers:
        out = []
        for i, c in enumerate(scenario.chambers):
            try:
                out.append(replace(c, **chambers[i]) if i in chambers else c)
            except ParameterError as err:
                field = (err.path or "").rsplit(".", 1)[-1]
                raise ScenarioError(err.message, f"chambers[{i}].{field}") from None
        changes["chambers"] = tuple(out)
    if blocks:
        changes["blocks"] = tuple(b.with_values(**blocks[b.name]) if b.name in blocks else b for b in scenario.blocks)
    return scenario.replace(**changes) if changes else scenario


def _is_shared(name: str, pairs) -> bool:
    return next(t.shared for t, _ in pairs if t.name == name)


def _number(value: Any, name: str) -> float:
    """``value`` as a float: a number (Python or numpy), not a boolean, a string or an integer
    beyond the range of a double."""
    import numbers

    import numpy as np

    if isinstance(value, (bool, np.bool_)):
        raise PhsBlocksError(f"expected a number, got a boolean ({value})", name)
    if not isinstance(value, numbers.Real):
        raise PhsBlocksError(f"expected a number, got {type(value).__name__} ({value!r})"[:120], name)
    if isinstance(value, numbers.Integral) and abs(int(value)) > 1e308:
        raise PhsBlocksError(f"a {len(str(abs(int(value))))}-digit integer is beyond the range of a double", name)
    return float(value)
