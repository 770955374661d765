"""A sweep's table: one row per variant, the varied values, the metrics and the error."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator, Sequence

import numpy as np

from ..simulate.result import write_atomic

if TYPE_CHECKING:
    import pandas
    import xarray

ERROR = "error"


class SweepTable:
    """Rows of a sweep, in variant order.

    ``table[name]`` is a column (a float array, NaN where a variant has no value; a list of
    strings for text columns such as ``error``), ``table[i]`` row ``i`` as a dict, ``len(table)``
    the number of variants. ``error`` is empty for a variant that ran, else why it did not.
    """

    def __init__(self, columns: Sequence[str], rows: Sequence[dict[str, Any]],
                 units: dict[str, str] | None = None) -> None:
        self._columns = tuple(columns)
        self.units = {c: (units or {}).get(c, "") for c in self._columns}
        self._rows = tuple({c: row.get(c, "" if c == ERROR else math.nan) for c in self._columns} for row in rows)

    @property
    def columns(self) -> list[str]:
        """The column names: the varied names, the metrics, ``error``."""
        return list(self._columns)

    def __len__(self) -> int:
        return len(self._rows)

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return (dict(row) for row in self._rows)

    def __getitem__(self, item: str | int):
        if isinstance(item, (int, np.integer)):
            return dict(self._rows[item])
        if item not in self._columns:
            raise KeyError(f"no column {item!r}; columns: {', '.join(self._columns)}")
        values = [row[item] for row in self._rows]
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            return np.array(values, dtype=float)
        return values

    def __contains__(self, name: str) -> bool:
        return name in self._columns

    @property
    def ok(self) -> np.ndarray:
        """True for the variants that ran."""
        return np.array([not row[ERROR] for row in self._rows], dtype=bool)

    def to_csv_text(self) -> str:
        """The table as CSV: floats in their shortest round-trip form, NaN as an empty cell."""
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(self._columns)
        for row in self._rows:
            writer.writerow([_cell(row[c]) for c in self._columns])
        return buffer.getvalue()

    def to_csv(self, path: str | Path) -> None:
        """Write the table to ``path`` (atomically)."""
        write_atomic(path, self.to_csv_text())

    def to_pandas(self) -> "pandas.DataFrame":
        """The table as a pandas DataFrame, one row per variant.

        Returns
        -------
        pandas.DataFrame
            Indexed by ``variant`` (0, 1, ...: the order of the table and of ``sweep.json``),
            one column per name of :attr:`columns`: floats (NaN where a variant has no value),
            text columns (``error``, a chamber's ``input``) as strings. ``df.attrs["units"]`` is
            :attr:`units` (``""`` where none is known, ``"1"`` dimensionless).

        Raises
        ------
        MissingDependencyError
            pandas is not installed.
        """
        from ..frames import require

        pd = require("pandas", "SweepTable.to_pandas")
        data = {c: self[c] for c in self._columns}
        df = pd.DataFrame(data, columns=list(self._columns), index=pd.RangeIndex(len(self), name="variant"))
        df.attrs["units"] = dict(self.units)
        return df

    def to_xarray(self) -> "xarray.Dataset":
        """The table as an xarray Dataset over the ``variant`` dimension.

        Returns
        -------
        xarray.Dataset
            Every column a variable along ``variant`` with ``attrs["units"]``; the varied names
            are variables too (``ds.set_coords([...])`` and ``set_index`` turn a grid sweep into
            an N-dimensional array: see docs/sweep.md).

        Raises
        ------
        MissingDependencyError
            xarray is not installed.
        """
        from ..frames import require

        xr = require("xarray", "SweepTable.to_xarray")
        data = {c: ("variant", np.asarray(self[c]), {"units": self.units[c]}) for c in self._columns}
        return xr.Dataset(data, coords={"variant": np.arange(len(self))})

    def __repr__(self) -> str:
        return f"SweepTable({len(self)} variants; columns {', '.join(self._columns)})"


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value + 0.0)
    return str(value)
