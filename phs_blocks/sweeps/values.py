"""The values a sweep gives each parameter, and how they combine into variants.

Grammar (a string, as after ``--vary KEY=``; Python callers may also pass a list or array):

* ``a,b,c``: those values;
* ``start:stop:num``: ``num`` evenly spaced values from ``start`` to ``stop`` (both included);
* ``log:start:stop:num``: ``num`` log-spaced values (``start``, ``stop`` positive);
* ``normal(mean,sd)``, ``uniform(lo,hi)``: a distribution, sampled ``samples`` times with a seed.

Lists and ranges combine as a full factorial (the first name varies slowest) or, on request,
zipped (equal lengths). Distributions are drawn together, ``samples`` draws; with lists or
ranges beside them every grid point gets the same draws (so points compare without sampling
noise between them).
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..core.errors import SweepError

#: Most variants one sweep may have (values of a range or list, samples, and their product):
#: beyond it a sweep would not end in a working day (docs/scenario-reference.md, "Limits").
MAX_VARIANTS = 100_000

_DISTRIBUTION = re.compile(r"^\s*(?P<kind>[A-Za-z_]+)\s*\((?P<args>.*)\)\s*$")

#: Distributions by name: their two parameters and a check of them.
DISTRIBUTIONS = {
    "normal": ("mean,sd", lambda a, b: b > 0, "sd must be positive"),
    "uniform": ("lo,hi", lambda a, b: b > a, "hi must exceed lo"),
}


@dataclass(frozen=True)
class Values:
    """Given values of one parameter (a list or a range)."""

    key: str
    spec: Any
    values: tuple


@dataclass(frozen=True)
class Distribution:
    """A distribution of one parameter: ``kind(a, b)``."""

    key: str
    spec: str
    kind: str
    a: float
    b: float

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        if self.kind == "normal":
            return rng.normal(self.a, self.b, n)
        return rng.uniform(self.a, self.b, n)


Axis = Values | Distribution


def parse_values(key: str, spec: Any, text: bool = False) -> Axis:
    """Read the values of ``key`` from ``spec`` (a string in the grammar, a list, or a number).

    ``text``: the parameter takes strings (a list of words is then accepted as it is).

    Raises
    ------
    SweepError
        Naming ``key``, for anything that is not a valid list, range or distribution.
    """
    if isinstance(spec, str):
        return _parse_text(key, spec, text)
    if isinstance(spec, (int, float, np.number)) and not isinstance(spec, bool):
        spec = [spec]
    if isinstance(spec, np.ndarray):
        spec = spec.ravel().tolist()
    if not isinstance(spec, (list, tuple)) or not spec:
        raise SweepError(f"expected a non-empty list of values or a string such as '2:4:5', got {spec!r}"[:200], key)
    if len(spec) > MAX_VARIANTS:
        raise SweepError(f"{len(spec)} values is more than a sweep may have ({MAX_VARIANTS})", key)
    return Values(key, list(spec), tuple(_value(key, v, text) for v in spec))


def _parse_text(key: str, spec: str, text: bool) -> Axis:
    stripped = spec.strip()
    if not stripped:
        raise SweepError("no values given (forms: a,b,c  start:stop:num  log:start:stop:num  normal(mean,sd)  "
                         "uniform(lo,hi))", key)
    match = _DISTRIBUTION.match(stripped)
    if match is not None and not text:
        kind = match.group("kind")
        if kind not in DISTRIBUTIONS:
            raise SweepError(f"unknown distribution {kind!r} (distributions: normal(mean,sd), uniform(lo,hi))", key)
        names, valid, why = DISTRIBUTIONS[kind]
        args = [a.strip() for a in match.group("args").split(",")]
        if len(args) != 2:
            raise SweepError(f"{kind} takes two numbers, {kind}({names}); got {stripped!r}", key)
        a, b = (_number(key, x, stripped) for x in args)
        if not valid(a, b):
            raise SweepError(f"{stripped}: {why}", key)
        return Distribution(key, stripped, kind, a, b)
    if ":" in stripped and not text:
        return Values(key, stripped, _range(key, stripped))
    if stripped.count(",") >= MAX_VARIANTS:
        raise SweepError(f"more values than a sweep may have ({MAX_VARIANTS})", key)
    items = [s.strip() for s in stripped.split(",")]
    if any(not s for s in items):
        raise SweepError(f"empty value in the list {stripped!r}", key)
    return Values(key, stripped, tuple(_value(key, s, text) for s in items))


def _range(key: str, spec: str) -> tuple[float, ...]:
    parts = spec.split(":")
    log = parts[0].strip() == "log"
    if log:
        parts = parts[1:]
    form = "log:start:stop:num" if log else "start:stop:num"
    if len(parts) != 3:
        raise SweepError(f"a range is {form}, got {spec!r}", key)
    start, stop = (_number(key, p, spec) for p in parts[:2])
    try:
        num = int(parts[2])
    except ValueError:
        num = 0
    if num < 1 or str(num) != parts[2].strip():
        raise SweepError(f"{spec!r}: num (the count of values in {form}) must be a whole number >= 1", key)
    if num > MAX_VARIANTS:
        raise SweepError(f"{spec!r}: {num} values is more than a sweep may have ({MAX_VARIANTS})", key)
    if log:
        if not (start > 0 and stop > 0):
            raise SweepError(f"{spec!r}: a log range needs positive start and stop", key)
        return tuple(float(v) for v in np.geomspace(start, stop, num))
    return tuple(float(v) for v in np.linspace(start, stop, num))


def _number(key: str, text: str, spec: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise SweepError(f"expected a number, got {text.strip()!r} in {spec!r}", key) from None
    if not math.isfinite(value):
        raise SweepError(f"expected a finite number, got {text.strip()!r} in {spec!r}", key)
    return value


def _value(key: str, value: Any, text: bool) -> Any:
    if text:
        if not isinstance(value, str):
            raise SweepError(f"expected words (this parameter is a name), got {value!r}", key)
        return value
    if isinstance(value, str):
        return _number(key, value, value)
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) or not math.isfinite(value):
        raise SweepError(f"expected finite numbers, got {value!r}", key)
    return float(value)


def combine(axes: Sequence[Axis], samples: int | None, seed: int | None, zipped: bool
            ) -> tuple[list[tuple], int | None, int | None]:
    """The variants (value tuples in the order of ``axes``), the seed and the number of draws
    (both None without distributions).

    Without ``seed`` a fresh one is drawn (and returned, so the sweep can be repeated).
    """
    given = [i for i, a in enumerate(axes) if isinstance(a, Values)]
    random = [i for i, a in enumerate(axes) if isinstance(a, Distribution)]
    if samples is not None and (isinstance(samples, bool) or not isinstance(samples, (int, np.integer))
                                or samples < 1):
        raise SweepError(f"must be a whole number >= 1, got {samples!r}", "samples")
    if samples is not None and samples > MAX_VARIANTS:
        raise SweepError(f"{samples} samples is more than a sweep may have ({MAX_VARIANTS})", "samples")
    count = math.prod(len(axes[i].values) for i in given) if not zipped else 1
    if count * (samples or 1) > MAX_VARIANTS:
        listing = " x ".join(f"{len(axes[i].values)} ({axes[i].key})" for i in given)
        extra = f" x {samples} samples" if random and samples else ""
        raise SweepError(f"{listing}{extra} = {count * (samples or 1)} variants, more than a sweep may have "
                         f"({MAX_VARIANTS}); vary fewer values or zip them", "vary")
    if not random and samples is not None:
        raise SweepError("samples are drawn from distributions: give one, e.g. K_f=normal(3,0.3)", "samples")
    if zipped and given:
        lengths = {axes[i].key: len(axes[i].values) for i in given}
        if len(set(lengths.values())) > 1:
            listing = ", ".join(f"{k} ({n})" for k, n in lengths.items())
            raise SweepError(f"zipped values need equal lengths: {listing}", "zip")
        if random:
            n = next(iter(lengths.values()))
            if samples is not None and samples != n:
                raise SweepError(f"zipped with {n} values per name, samples must be {n}, got {samples}", "samples")
            samples = n
    if random and samples is None:
        key = axes[random[0]].key
        raise SweepError(f"{axes[random[0]].spec} is a distribution: give the number of samples "
                         "(samples=N, --samples N)", key)
    draws: dict[int, np.ndarray] = {}
    if random:
        if seed is None:
            seed = int(np.random.SeedSequence().entropy)
        rng = np.random.default_rng(seed)
        draws = {i: axes[i].draw(rng, samples) for i in random}
    if zipped:
        n = len(axes[given[0]].values) if given else samples
        columns = [axes[i].values if i in given else draws[i].tolist() for i in range(len(axes))]
        return ([tuple(float(c[k]) if i in draws else c[k] for i, c in enumerate(columns)) for k in range(n)],
                seed if random else None, samples if random else None)
    grid = itertools.product(*(axes[i].values for i in given), range(samples) if random else [None])
    out = []
    for point in grid:
        row: list[Any] = [None] * len(axes)
        for i, value in zip(given, point[:-1]):
            row[i] = value
        for i in random:
            row[i] = float(draws[i][point[-1]])
        out.append(tuple(row))
    return (out, seed, samples) if random else (out, None, None)
