"""Simulation results: named columns over time, CSV output and a short summary."""

from __future__ import annotations

import json
import os
import secrets
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas
    import xarray


def write_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder, so a failure or an
    interrupt leaves either the old file or the new one, never a half-written one (nor the
    temporary). The file gets the usual permissions (0666 less the umask)."""
    path = Path(path)
    while True:
        tmp = path.parent / f".{path.name}.{secrets.token_hex(4)}.tmp"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            break
        except FileExistsError:
            continue
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


@dataclass
class Result:
    """Trajectories of a run, in SI units.

    ``result.time`` and ``result["tip_deflection"]`` (any name in :attr:`names`);
    ``info`` holds the run's statistics (``wall_time``, ``steps``, ``max_energy_residual``,
    ``relative_energy_residual``, ``energy_audit_ok``, ``rtol``, ``method``...);
    ``beam`` the mesh nodes (m) and the nodal ``(v, psi)`` of the free nodes over time
    ``(n_t, 2 N)``, for the linear beam's Hermite deflection profiles (None without a linear
    beam); ``centreline`` the positions ``(x, y)`` of every node, the clamp first, over time
    ``(n_t, N + 1, 2)`` in m (None without a beam).
    """

    time: np.ndarray
    columns: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    beam: tuple[np.ndarray, np.ndarray] | None = None
    centreline: np.ndarray | None = None

    @property
    def names(self) -> list[str]:
        """Column names, in CSV order (after ``time``)."""
        return list(self.columns)

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"no column {name!r}; columns: time, {', '.join(self.columns)}") from None

    def __contains__(self, name: str) -> bool:
        return name == "time" or name in self.columns

    @property
    def energy_residual(self) -> np.ndarray:
        """``H(t) - H(0) - (E_supplied - E_dissipated)`` in J."""
        return self["H"] - self["H"][0] - (self["E_supplied"] - self["E_dissipated"])

    @property
    def energy_scale(self) -> float:
        """The largest ``|E_supplied|`` of the run (J)."""
        return float(np.max(np.abs(self["E_supplied"])))

    @property
    def audit_scale(self) -> float:
        """``max(|E_supplied|, |H|)`` over the run (J): the scale its energy balance is judged by
        (the energy put in, or the energy held when it came from the initial state)."""
        return max(self.energy_scale, float(np.max(np.abs(self["H"]))))

    @property
    def relative_energy_residual(self) -> float:
        """The largest ``|H - H(0) - (E_supplied - E_dissipated)|`` over :attr:`audit_scale`."""
        residual = float(np.max(np.abs(self.energy_residual)))
        scale = self.audit_scale
        if scale > 0:
            return residual / scale
        return 0.0 if residual == 0 else float("inf")

    @property
    def energy_audit_ok(self) -> bool | None:
        """Whether the audit closes: :attr:`relative_energy_residual` at most ``AUDIT_FACTOR``
        (100) times the run's rtol (None when the result does not say its rtol)."""
        from .run import AUDIT_FACTOR

        rtol = self.info.get("rtol")
        if rtol is None or "H" not in self.columns:
            return None
        return bool(self.relative_energy_residual <= AUDIT_FACTOR * rtol)

    @property
    def column_units(self) -> dict[str, str]:
        """``{column: SI unit}`` for ``time`` and every column, in CSV order ("1": dimensionless)."""
        return {"time": "s", **{name: self.units.get(name, "") for name in self.columns}}

    def to_csv(self, path: str | Path) -> None:
        """Write ``time`` and every column to ``path`` (shortest round-trip decimal form).

        Missing parent folders are created. A value that does not exist (NaN, such as an
        equilibrium's time integrals) is an empty cell. Units: :attr:`column_units`
        (``write_units``).
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        names = ["time", *self.columns]
        data = np.column_stack([self.time, *self.columns.values()]) + 0.0  # no "-0"
        lines = [",".join(names)]
        lines += [",".join("" if v != v else repr(v) for v in row) for row in data.tolist()]  # NaN: empty
        write_atomic(path, "\n".join(lines) + "\n")

    def write_units(self, path: str | Path) -> None:
        """Write :attr:`column_units` as JSON (``results.units.json`` next to ``results.csv``)."""
        write_atomic(path, json.dumps(self.column_units, indent=1) + "\n")

    def to_pandas(self) -> "pandas.DataFrame":
        """The run as a pandas DataFrame: one row per output instant, one column per name.

        Returns
        -------
        pandas.DataFrame
            Indexed by ``time`` (s), the columns of :attr:`names` in CSV order (float64, the
            arrays' own values); ``df.attrs["units"]`` is :attr:`column_units` (the index's unit
            under ``"time"``) and ``df.attrs["info"]`` a copy of :attr:`info`.

        Raises
        ------
        MissingDependencyError
            pandas is not installed (``pip install pandas``).

        Examples
        --------
        >>> df = result.to_pandas()
        >>> df["tip_deflection"].max(), df.attrs["units"]["tip_deflection"]   # (..., 'm')
        """
        from ..frames import require

        pd = require("pandas", "Result.to_pandas")
        index = pd.Index(np.asarray(self.time, dtype=float), name="time")
        df = pd.DataFrame({name: np.asarray(values, dtype=float) for name, values in self.columns.items()},
                          index=index, columns=list(self.columns))
        df.attrs["units"] = self.column_units
        df.attrs["info"] = dict(self.info)
        return df

    def to_xarray(self) -> "xarray.Dataset":
        """The run as an xarray Dataset over the ``time`` dimension.

        Returns
        -------
        xarray.Dataset
            One variable per column (dimension ``time``, ``attrs["units"]`` its SI unit), the
            coordinate ``time`` (s); with a beam also ``centreline`` (dimensions ``time``,
            ``node``, ``axis``: the nodes' ``x`` and ``y`` in m, the clamp first). The run's
            :attr:`info` are the Dataset's attributes (numbers and strings only).

        Raises
        ------
        MissingDependencyError
            xarray is not installed (``pip install xarray``).
        """
        from ..frames import require

        xr = require("xarray", "Result.to_xarray")
        units = self.column_units
        data: dict[str, tuple] = {name: ("time", np.asarray(values, dtype=float), {"units": units[name]})
                for name, values in self.columns.items()}
        coords: dict = {"time": ("time", np.asarray(self.time, dtype=float), {"units": "s"})}
        if self.centreline is not None:
            data["centreline"] = (("time", "node", "axis"), np.asarray(self.centreline, dtype=float), {"units": "m"})
            coords["axis"] = ["x", "y"]
        attrs = {k: v for k, v in self.info.items() if isinstance(v, (int, float, str)) and not isinstance(v, bool)}
        return xr.Dataset(data, coords=coords, attrs=attrs)

    def summary(self) -> str:
        """Peak tip deflection, energy-balance residual and wall time, one per line."""
        lines = []
        if "tip_deflection" in self.columns:
            tip = self["tip_deflection"]
            i = int(np.argmax(np.abs(tip)))
            lines.append(f"peak tip deflection: {tip[i] * 1e3:.6g} mm at t = {self.time[i]:.6g} s")
        if "H" in self.columns:
            residual = float(np.max(np.abs(self.energy_residual)))
            rel = f" ({self.relative_energy_residual:.2e} of max(|E_supplied|, H))" if self.audit_scale > 0 else ""
            lines.append(f"energy-balance residual: {residual:.3e} J{rel}")
        if "wall_time" in self.info:
            lines.append(
                f"wall time: {self.info['wall_time']:.3f} s ({self.info.get('steps', '?')} steps, "
                f"{self.info.get('states', '?')} states)"
            )
        return "\n".join(lines)
