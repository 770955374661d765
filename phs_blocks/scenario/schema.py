"""Validation of scenario mappings: every error names its key path, the reason and the line.

A small reader walks the mapping; each accessor checks type and range and raises a
:class:`ScenarioError` whose path is the key path (``chambers[2].start``, 0-based indices) and,
when the data came from a file, ``file:line``. Unknown keys get a did-you-mean hint (a
case-insensitive match first), also when they hide a required key (``chamberz``).

Numbers are bounded: no magnitude above :data:`MAX_MAGNITUDE`, and no nonzero magnitude below
:data:`MIN_MAGNITUDE` where a value must be positive (beyond these, products of a few parameters
leave double precision). Numpy scalars and arrays are accepted like Python numbers and lists.
"""

from __future__ import annotations

import difflib
import math
import numbers
from typing import Any, Iterable, Mapping

import numpy as np

from ..core.errors import ScenarioError

#: Largest magnitude of any number in a scenario (SI units).
MAX_MAGNITUDE = 1e100
#: Smallest nonzero magnitude of a number that must be positive (SI units).
MIN_MAGNITUDE = 1e-100


def is_number(value: Any) -> bool:
    """A real number (Python or numpy), not a boolean."""
    if type(value) is float or type(value) is int:  # the common case, without the ABC's check
        return True
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def is_sequence(value: Any) -> bool:
    """A list, a tuple or a one-dimensional numpy array."""
    return isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.ndim == 1)


def suggest(key: str, allowed: Iterable[str]) -> str | None:
    """The allowed name ``key`` was probably meant to be: same letters in another case first,
    then the closest spelling (difflib), else None."""
    allowed = sorted(a for a in allowed if isinstance(a, str))
    same_case = [a for a in allowed if a.lower() == key.lower()]
    if same_case:
        return same_case[0]
    lowered = {a.lower(): a for a in allowed}
    hint = difflib.get_close_matches(key.lower(), list(lowered), n=1, cutoff=0.6)
    return lowered[hint[0]] if hint else None


def check_magnitude(value: float, positive: bool = False) -> str | None:
    """Why ``value`` is outside the supported range, or None."""
    if math.isfinite(value) and abs(value) > MAX_MAGNITUDE:
        return f"{value:g} is beyond the supported magnitude {MAX_MAGNITUDE:g}"
    if positive and 0 < abs(value) < MIN_MAGNITUDE:
        return f"{value:g} is below the smallest supported magnitude {MIN_MAGNITUDE:g} (SI units)"
    return None


class Reader:
    """Typed access to one mapping of a scenario, remembering where it sits."""

    def __init__(self, data: Any, path: str, source: str | None = None, line: int | None = None) -> None:
        self.path = path
        self.source = source
        self.line = line
        if not isinstance(data, Mapping):
            self.fail(f"expected a mapping, got {_kind(data)}")
        self.data = data
        self.used: set[str] = set()
        self.allowed: set[str] | None = None

    def allow(self, keys: Iterable[str]) -> "Reader":
        """Declare the keys this mapping may hold (for :meth:`finish` and typo hints)."""
        self.allowed = set(keys)
        return self

    # -- errors ----------------------------------------------------------------------------
    def where(self, key: str | None = None) -> str | None:
        if self.source is None:
            return None
        lines = getattr(self.data, "lines", {}) if hasattr(self, "data") else {}
        line = lines.get(key, self.line) if key is not None else self.line
        return f"{self.source}:{line}" if line else self.source

    def key_path(self, key: str | int | None) -> str:
        if key is None:
            return self.path
        if isinstance(key, int):
            return f"{self.path}[{key}]"
        return f"{self.path}.{key}" if self.path else key

    def fail(self, message: str, key: str | None = None):
        raise ScenarioError(message, self.key_path(key), self.where(key))

    def missing(self, key: str, what: str = "missing required key"):
        """Fail for a missing ``key``; an unknown key that looks like it is named instead."""
        typo = self.typo_of(key)
        if typo is not None:
            self.fail(f"unknown key; did you mean {key!r}? ({what} {key!r})", typo)
        self.fail(what, key)

    def typo_of(self, *keys: str) -> str | None:
        """A present key that is not allowed and looks like one of ``keys``."""
        if self.allowed is None:
            return None
        unknown = [k for k in self.data if isinstance(k, str) and k not in self.allowed]
        for key in keys:
            for k in unknown:
                if suggest(k, [key]) == key:
                    return k
        return None

    # -- access ----------------------------------------------------------------------------
    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = None) -> Any:
        self.used.add(key)
        return self.data.get(key, default)

    def require(self, key: str) -> Any:
        if key not in self.data:
            self.missing(key)
        return self.raw(key)

    def number(
        self,
        key: str,
        default: float | None = None,
        *,
        required: bool = False,
        positive: bool = False,
        nonnegative: bool = False,
        below: float | None = None,
        allow_inf: bool = False,
    ) -> float | None:
        if key not in self.data:
            if required:
                self.missing(key)
            return default
        value = self._float(self.raw(key), key, positive or nonnegative)
        if math.isnan(value) or (math.isinf(value) and not allow_inf):
            self.fail(f"expected a finite number, got {value}", key)
        if positive and not value > 0:
            self.fail(f"must be positive, got {value:g}", key)
        if nonnegative and not value >= 0:
            self.fail(f"must not be negative, got {value:g}", key)
        if below is not None and not value < below:
            self.fail(f"must be below {below:g}, got {value:g}", key)
        return value

    def _float(self, value: Any, key: str | int, positive: bool = False) -> float:
        """``value`` as a float within the supported magnitudes, or a failure at ``key``."""
        if not is_number(value):
            self.fail(f"expected a number, got {_kind(value)}", key)
        if isinstance(value, numbers.Integral) and abs(int(value)) > MAX_MAGNITUDE:
            digits = len(str(abs(int(value))))
            self.fail(f"a {digits}-digit integer is beyond the supported magnitude {MAX_MAGNITUDE:g}", key)
        value = float(value)
        problem = check_magnitude(value, positive)
        if problem:
            self.fail(problem, key)
        return value

    def string(self, key: str, default: str | None = None, *, required: bool = False) -> str | None:
        if key not in self.data:
            if required:
                self.missing(key)
            return default
        value = self.raw(key)
        if not isinstance(value, str):
            self.fail(f"expected a string, got {_kind(value)}", key)
        return value

    def mapping(self, key: str, *, required: bool = False) -> "Reader | None":
        if key not in self.data:
            if required:
                self.missing(key, "missing required section")
            return None
        value = self.raw(key)
        return Reader(value, self.key_path(key), self.source, self._line(key))

    def items(self, key: str, *, required: bool = False) -> list[tuple[int, Any, int | None]]:
        """``(index, item, line)`` of a list."""
        if key not in self.data:
            if required:
                self.missing(key)
            return []
        value = self.raw(key)
        if not is_sequence(value):
            self.fail(f"expected a list, got {_kind(value)}", key)
        lines = getattr(value, "lines", [None] * len(value))
        return [(i, item, lines[i]) for i, item in enumerate(value)]

    def numbers(self, key: str, *, required: bool = False) -> tuple[float, ...] | None:
        entries = self.items(key, required=required)
        if not entries and key not in self.data:
            return None
        out = []
        for i, item, line in entries:
            where = f"{self.source}:{line}" if self.source and line else self.source
            problem = None
            if not is_number(item) or not math.isfinite(item):
                problem = f"expected a finite number, got {_kind(item)}"
            elif isinstance(item, numbers.Integral) and abs(int(item)) > MAX_MAGNITUDE:
                problem = f"an integer beyond the supported magnitude {MAX_MAGNITUDE:g}"
            else:
                problem = check_magnitude(float(item))
            if problem:
                raise ScenarioError(problem, f"{self.key_path(key)}[{i}]", where)
            out.append(float(item))
        return tuple(out)

    def _line(self, key: str) -> int | None:
        return getattr(self.data, "lines", {}).get(key, self.line)

    def finish(self, allowed: Iterable[str] | None = None) -> None:
        """Refuse keys that are not in ``allowed`` (default: the declared or the read ones), with a hint."""
        if allowed is not None:
            allowed = set(allowed)
        else:
            allowed = self.allowed if self.allowed is not None else self.used
        for key in self.data:
            if key not in allowed:
                if not isinstance(key, str):
                    self.fail(f"keys must be strings, got {_kind(key)}")
                hint = suggest(key, allowed)
                extra = f"; did you mean {hint!r}?" if hint else ""
                self.fail(f"unknown key{extra} (allowed: {', '.join(sorted(allowed))})", key)


def _kind(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, (bool, np.bool_)):
        return f"a boolean ({value})"
    if isinstance(value, str):
        return f"a string ({value!r})"
    if is_number(value):
        return f"a number ({value})"
    if is_sequence(value):
        return "a list"
    if isinstance(value, Mapping):
        return "a mapping"
    return type(value).__name__
