"""Signals of a scenario: the ``inputs`` section and any signal mapping (``{kind: pulse, ...}``,
tables inline or from a CSV file), validated with the key path and line of what is wrong."""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path
from typing import Any, Mapping

from ..core.errors import PhsBlocksError, ScenarioError
from ..core.paths import readable_file
from ..simulate.signals import SIGNAL_KINDS, Constant, Pulse, Ramp, Signal, Sine, Square, Step, Table
from .schema import Reader, check_magnitude, is_number, is_sequence, suggest

#: Names of inputs (and of blocks): identifiers.
NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def parse_signal(data: Mapping[str, Any], path: str = "", source: str | None = None) -> Signal:
    """Validate one signal mapping (``{"kind": "pulse", "amplitude": ...}``); a table ``file`` is
    relative to ``source``'s folder (default: the working folder)."""
    return read_signal(Reader(data, path, source), source)



# -- inputs --------------------------------------------------------------------------------
_SIGNAL_KEYS = {
    "constant": {"value"},
    "step": {"amplitude", "t_on", "initial"},
    "pulse": {"amplitude", "t_on", "t_off"},
    "ramp": {"slope", "t_on", "t_off"},
    "sine": {"amplitude", "frequency", "offset", "phase"},
    "square": {"amplitude", "period", "duty", "offset"},
    "table": {"file", "points"},
}


def parse_inputs(r: Reader, source: str | None) -> dict[str, Signal]:
    """The ``inputs`` section: ``{name: signal}``."""
    out = {}
    for name in r.data:
        if not isinstance(name, str) or not NAME.match(name):
            r.fail("input names must be identifiers (letters, digits, _; not starting with a digit)", name)
        out[name] = read_signal(r.mapping(name), source)
    return out


def read_signal(r: Reader, source: str | None) -> Signal:
    """The signal of the mapping ``r`` reads."""
    r.allow(set().union(*_SIGNAL_KEYS.values()) | {"kind"})
    kind = r.string("kind", required=True)
    if kind not in SIGNAL_KINDS:
        hint = suggest(kind, SIGNAL_KINDS)
        extra = f"; did you mean {hint!r}?" if hint else ""
        r.fail(f"unknown signal kind {kind!r}{extra} (kinds: {', '.join(SIGNAL_KINDS)})", "kind")
    keys = _SIGNAL_KEYS[kind]
    r.allow(keys | {"kind"})
    signal: Signal
    if kind == "constant":
        signal = Constant(r.number("value", required=True))
    elif kind == "step":
        signal = Step(r.number("amplitude", required=True), r.number("t_on", 0.0, nonnegative=True),
                      r.number("initial", 0.0))
    elif kind == "pulse":
        amplitude = r.number("amplitude", required=True)
        t_on = r.number("t_on", required=True, nonnegative=True)
        t_off = r.number("t_off", required=True)
        if not t_off > t_on:
            r.fail(f"t_off ({t_off:g} s) must come after t_on ({t_on:g} s)", "t_off")
        signal = Pulse(amplitude, t_on, t_off)
    elif kind == "ramp":
        slope = r.number("slope", required=True)
        t_on = r.number("t_on", 0.0, nonnegative=True)
        t_off = r.number("t_off", math.inf, allow_inf=True)
        if not t_off > t_on:
            r.fail(f"t_off ({t_off:g} s) must come after t_on ({t_on:g} s)", "t_off")
        signal = Ramp(slope, t_on, t_off)
    elif kind == "sine":
        signal = Sine(r.number("amplitude", required=True), r.number("frequency", required=True, positive=True),
                      r.number("offset", 0.0), r.number("phase", 0.0))
    elif kind == "square":
        duty = r.number("duty", 0.5, positive=True, below=1.0)
        signal = Square(r.number("amplitude", required=True), r.number("period", required=True, positive=True),
                        duty, r.number("offset", 0.0))
    else:
        signal = _table(r, source)
    r.finish()
    return signal


def _table(r: Reader, source: str | None) -> Table:
    if r.has("file") == r.has("points"):
        r.fail("a table needs either 'file' (CSV) or 'points' ([[t, value], ...])")
    if r.has("points"):
        points = []
        for i, item, line in r.items("points"):
            ok = is_sequence(item) and len(item) == 2 and all(is_number(v) and math.isfinite(v) for v in item)
            problem = None if ok else "expected a pair [t, value] of finite numbers"
            if ok:
                problem = check_magnitude(float(item[0])) or check_magnitude(float(item[1]))
            if problem:
                raise ScenarioError(problem, f"{r.path}.points[{i}]", f"{source}:{line}" if source and line else source)
            points.append((float(item[0]), float(item[1])))
    else:
        points = _table_file(r, source)
    if not points:
        r.fail("the table is empty", "points" if r.has("points") else "file")
    if any(b[0] <= a[0] for a, b in zip(points, points[1:])):
        r.fail("table times must be strictly increasing", "points" if r.has("points") else "file")
    return Table(tuple(points))


def _table_file(r: Reader, source: str | None) -> list[tuple[float, float]]:
    """Read ``time`` and a value column (``value``, the input's name, or the second column)."""
    name = r.string("file")
    base = Path(source).parent if source else Path.cwd()
    if not name.strip():
        r.fail("an empty string names no table file", "file")
    path = base / name
    signal_name = r.path.rsplit(".", 1)[-1]
    try:
        readable_file(path)
    except PhsBlocksError as err:
        r.fail(f"cannot read table file {str(path)!r}: {err.message}", "file")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = [row for row in csv.reader(f) if row and not row[0].lstrip().startswith("#")]
    except OSError as err:
        r.fail(f"cannot read table file {str(path)!r}: {err.strerror or err}", "file")
    except UnicodeDecodeError as err:
        r.fail(f"table file {str(path)!r} is not UTF-8 text (byte 0x{err.object[err.start]:02x} at offset "
               f"{err.start})", "file")
    except csv.Error as err:
        r.fail(f"table file {str(path)!r} is not a readable CSV: {err}", "file")
    if not rows:
        r.fail(f"table file {str(path)!r} is empty", "file")
    header = [h.strip() for h in rows[0]]
    try:
        [float(v) for v in header]
        numeric_header = True
    except ValueError:
        numeric_header = False
    if numeric_header:
        t_col, v_col, body, first_line = 0, 1, rows, 1
    else:
        if "time" not in header:
            r.fail(f"{path}: needs a 'time' column (columns: {', '.join(header)})", "file")
        t_col = header.index("time")
        candidates = [c for c in ("value", signal_name) if c in header]
        others = [i for i, h in enumerate(header) if i != t_col]
        if candidates:
            v_col = header.index(candidates[0])
        elif len(others) == 1:
            v_col = others[0]
        else:
            r.fail(f"{path}: which column holds the values? name it 'value' or {signal_name!r}", "file")
        body, first_line = rows[1:], 2
    points = []
    for k, row in enumerate(body):
        try:
            t, v = float(row[t_col]), float(row[v_col])
        except (ValueError, IndexError):
            r.fail(f"{path}:{first_line + k}: expected numbers in columns {t_col + 1} and {v_col + 1}", "file")
        if not (math.isfinite(t) and math.isfinite(v)):
            r.fail(f"{path}:{first_line + k}: values must be finite", "file")
        problem = check_magnitude(t) or check_magnitude(v)
        if problem:
            r.fail(f"{path}:{first_line + k}: {problem}", "file")
        points.append((t, v))
    return points
