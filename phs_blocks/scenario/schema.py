"""Validation of scenario mappings: every error names its key path, the reason and the line.

A small reader walks the mapping; each accessor checks type and range and raises a
:class:`ScenarioError` whose path is the key path (``chambers[2].start``, 0-based indices) and,
when the data came from a file, ``file:line``. Unknown keys get a did-you-mean hint.
"""

from __future__ import annotations

import difflib
import math
from typing import Any, Iterable, Mapping

from ..core.errors import PhsBlocksError


class ScenarioError(PhsBlocksError):
    """An invalid scenario: a key path, what is wrong with it and, if known, the file and line."""

    def __init__(self, message: str, path: str | None = None, location: str | None = None) -> None:
        super().__init__(message, path)
        self.location = location

    def __str__(self) -> str:
        where = f"{self.location}: " if self.location else ""
        return f"{where}{self.path}: {self.message}" if self.path else f"{where}{self.message}"

    def __reduce__(self):
        return (type(self), (self.message, self.path, self.location))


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

    # -- access ----------------------------------------------------------------------------
    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = None) -> Any:
        self.used.add(key)
        return self.data.get(key, default)

    def require(self, key: str) -> Any:
        if key not in self.data:
            self.fail("missing required key", key)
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
                self.fail("missing required key", key)
            return default
        value = self.raw(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(f"expected a number, got {_kind(value)}", key)
        value = float(value)
        if math.isnan(value) or (math.isinf(value) and not allow_inf):
            self.fail(f"expected a finite number, got {value}", key)
        if positive and not value > 0:
            self.fail(f"must be positive, got {value:g}", key)
        if nonnegative and not value >= 0:
            self.fail(f"must not be negative, got {value:g}", key)
        if below is not None and not value < below:
            self.fail(f"must be below {below:g}, got {value:g}", key)
        return value

    def string(self, key: str, default: str | None = None, *, required: bool = False) -> str | None:
        if key not in self.data:
            if required:
                self.fail("missing required key", key)
            return default
        value = self.raw(key)
        if not isinstance(value, str):
            self.fail(f"expected a string, got {_kind(value)}", key)
        return value

    def mapping(self, key: str, *, required: bool = False) -> "Reader | None":
        if key not in self.data:
            if required:
                self.fail("missing required section", key)
            return None
        value = self.raw(key)
        return Reader(value, self.key_path(key), self.source, self._line(key))

    def items(self, key: str, *, required: bool = False) -> list[tuple[int, Any, int | None]]:
        """``(index, item, line)`` of a list."""
        if key not in self.data:
            if required:
                self.fail("missing required key", key)
            return []
        value = self.raw(key)
        if not isinstance(value, list):
            self.fail(f"expected a list, got {_kind(value)}", key)
        lines = getattr(value, "lines", [None] * len(value))
        return [(i, item, lines[i]) for i, item in enumerate(value)]

    def numbers(self, key: str, *, required: bool = False) -> tuple[float, ...] | None:
        entries = self.items(key, required=required)
        if not entries and key not in self.data:
            return None
        out = []
        for i, item, line in entries:
            if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(item):
                raise ScenarioError(
                    f"expected a finite number, got {_kind(item)}", f"{self.key_path(key)}[{i}]",
                    f"{self.source}:{line}" if self.source and line else self.source,
                )
            out.append(float(item))
        return tuple(out)

    def _line(self, key: str) -> int | None:
        return getattr(self.data, "lines", {}).get(key, self.line)

    def finish(self, allowed: Iterable[str] | None = None) -> None:
        """Refuse keys that were not read (or are not in ``allowed``), with a hint."""
        allowed = set(allowed) if allowed is not None else self.used
        for key in self.data:
            if key not in allowed:
                if not isinstance(key, str):
                    self.fail(f"keys must be strings, got {_kind(key)}")
                hint = difflib.get_close_matches(key, sorted(allowed), n=1, cutoff=0.6)
                extra = f"; did you mean {hint[0]!r}?" if hint else ""
                self.fail(f"unknown key{extra} (allowed: {', '.join(sorted(allowed))})", key)


def _kind(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"a boolean ({value})"
    if isinstance(value, str):
        return f"a string ({value!r})"
    if isinstance(value, (int, float)):
        return f"a number ({value})"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, Mapping):
        return "a mapping"
    return type(value).__name__
