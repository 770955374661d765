"""The shape a design aims at: points along the strip, or the pose of its free end.

A target is a list of rows ``(s, x, y)`` with an optional ``angle``: the material point at arc
length ``s`` along the undeformed strip (m, from the clamp) should sit at ``(x, y)`` (m, clamp at
the origin, strip along +x) at equilibrium and, where ``angle`` is given, turn to that angle
(rad, the strip's rotation there, counter-clockwise; unwrapped: 2 pi is one full turn). A tip
pose ``(x, y, angle)`` is the one row at the free end.

The file form is a CSV with a header: columns ``s, x, y`` and optionally ``angle``; or, for a
tip pose, ``x, y, angle`` (and no ``s``) in one row. Lines starting with ``#`` are comments.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import DesignError, PhsBlocksError
from ..core.paths import readable_file

#: Columns of a target file.
POINT_COLUMNS = ("s", "x", "y")
OPTIONAL_COLUMNS = ("angle",)
TIP_COLUMNS = ("x", "y", "angle")

#: At most this many target rows (a shape, not a data set).
MAX_ROWS = 10_000


@dataclass(frozen=True, eq=False)
class Target:
    """Target rows: arc length ``s`` (m; NaN = the free end, whatever the strip's length),
    wanted position ``x``, ``y`` (m) and ``angle`` (rad; NaN where only the position counts).

    Build with :meth:`from_csv`, :meth:`points` or :meth:`tip_pose`.
    """

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    angle: np.ndarray
    source: str = "target"

    @classmethod
    def points(cls, s, x, y, angle=None, source: str = "target") -> "Target":
        """Rows from arrays (m, rad); ``angle`` optional (NaN entries: position only).

        Raises
        ------
        DesignError
            Arrays of different lengths, no rows, or numbers that are not finite.
        """
        arrays = [np.atleast_1d(np.asarray(a, float)) for a in (s, x, y)]
        angles = np.full(arrays[0].shape, np.nan) if angle is None else np.atleast_1d(np.asarray(angle, float))
        if any(a.ndim != 1 for a in (*arrays, angles)) or len({a.size for a in (*arrays, angles)}) != 1:
            raise DesignError("s, x, y (and angle) must be one-dimensional and of one length", source)
        if arrays[0].size == 0:
            raise DesignError("the target has no rows", source)
        if arrays[0].size > MAX_ROWS:
            raise DesignError(f"{arrays[0].size} rows; a target has at most {MAX_ROWS}", source)
        for name, a in zip(POINT_COLUMNS[1:], arrays[1:]):
            if not np.all(np.isfinite(a)):
                raise DesignError(f"{name} must be finite (row {int(np.flatnonzero(~np.isfinite(a))[0]) + 1})",
                                  source)
        if np.any(np.isinf(arrays[0])) or np.any(np.isinf(angles)):
            raise DesignError("s and angle must be finite", source)
        return cls(arrays[0], arrays[1], arrays[2], angles, source)

    @classmethod
    def tip_pose(cls, x: float, y: float, angle: float | None = None, source: str = "tip pose") -> "Target":
        """The free end at ``(x, y)`` (m), turned to ``angle`` (rad, unwrapped) if given."""
        return cls.points([np.nan], [x], [y], None if angle is None else [angle], source)

    @classmethod
    def from_csv(cls, path: str | Path) -> "Target":
        """Read a target file (columns ``s, x, y[, angle]``, or ``x, y, angle`` for a tip pose).

        Raises
        ------
        DesignError
            Naming the file (and ``file:line``): missing or unreadable, no header, a column
            missing or unknown, a value that is not a number.
        """
        try:
            path = readable_file(path, "--target")
        except PhsBlocksError as err:
            raise DesignError(err.message, err.path) from None
        try:
            text = path.read_text(encoding="utf-8-sig")
        except FileNotFoundError:
            raise DesignError("file not found", str(path)) from None
        except IsADirectoryError:
            raise DesignError("is a folder, not a target file", str(path)) from None
        except (OSError, UnicodeDecodeError) as err:
            raise DesignError(f"cannot read it: {getattr(err, 'strerror', None) or err}", str(path)) from None
        lines = [(k + 1, line) for k, line in enumerate(text.splitlines())
                 if line.strip() and not line.lstrip().startswith("#")]
        if not lines:
            raise DesignError("empty: expected a header with the columns s, x, y (or x, y, angle for a tip pose)",
                              str(path))
        header_line, header = lines[0][0], next(csv.reader(io.StringIO(lines[0][1])))
        names = [h.strip() for h in header]
        where = f"{path}:{header_line}"
        unknown = [n for n in names if n not in (*POINT_COLUMNS, *OPTIONAL_COLUMNS)]
        if unknown or len(set(names)) != len(names):
            what = f"unknown column {unknown[0]!r}" if unknown else "a column is named twice"
            raise DesignError(f"{what}; expected the columns s, x, y (optional angle), or x, y, angle for a "
                              f"tip pose; got {', '.join(names)}", where)
        tip = "s" not in names
        needed = TIP_COLUMNS if tip else POINT_COLUMNS
        missing = [n for n in needed if n not in names]
        if missing:
            hint = " (without s, the file is a tip pose: x, y, angle)" if tip else ""
            raise DesignError(f"missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)}{hint}; got "
                              f"{', '.join(names)}", where)
        rows = []
        for number, line in lines[1:]:
            cells = next(csv.reader(io.StringIO(line)))
            if len(cells) != len(names):
                raise DesignError(f"{len(cells)} values for the {len(names)} columns {', '.join(names)}",
                                  f"{path}:{number}")
            values = []
            for name, cell in zip(names, cells):
                try:
                    value = float(cell)
                except ValueError:
                    raise DesignError(f"column {name}: {cell.strip()!r} is not a number", f"{path}:{number}") from None
                if not np.isfinite(value):
                    raise DesignError(f"column {name}: must be finite, got {cell.strip()}", f"{path}:{number}")
                values.append(value)
            rows.append(values)
        if not rows:
            raise DesignError("no rows after the header", str(path))
        if tip and len(rows) != 1:
            raise DesignError(f"a tip pose (columns x, y, angle) is one row, got {len(rows)}; for points along the "
                              "strip give an s column", str(path))
        table = {name: np.array([r[k] for r in rows]) for k, name in enumerate(names)}
        s = np.array([np.nan]) if tip else table["s"]
        return cls.points(s, table["x"], table["y"], table.get("angle"), source=str(path))

    # -- use ------------------------------------------------------------------------------------
    @property
    def rows(self) -> int:
        return int(self.s.size)

    @property
    def is_tip_pose(self) -> bool:
        return self.rows == 1 and bool(np.isnan(self.s[0]))

    def arc_lengths(self, length: float) -> np.ndarray:
        """``s`` with the free end filled in (m), checked to lie on a strip of ``length``.

        Raises
        ------
        DesignError
            For a row off the strip (``s < 0`` or ``s > length``).
        """
        s = np.where(np.isnan(self.s), length, self.s)
        bad = np.flatnonzero((s < -1e-12 * length) | (s > length * (1 + 1e-12)))
        if bad.size:
            k = int(bad[0])
            raise DesignError(f"row {k + 1}: s = {s[k]:g} m is off the strip (0 to its length {length:g} m)",
                              self.source)
        return np.clip(s, 0.0, length)

    def to_dict(self) -> dict:
        """Plain lists (JSON): ``s`` (None = the free end), ``x``, ``y``, ``angle`` (None = not given)."""
        def plain(a):
            return [None if np.isnan(v) else float(v) for v in a]

        return {"source": self.source, "s": plain(self.s), "x": self.x.tolist(), "y": self.y.tolist(),
                "angle": plain(self.angle)}
