"""pandas and xarray views of results (``Result``, sweep tables, identification results).

Units travel as metadata: a DataFrame carries ``df.attrs["units"]``, ``{column: SI unit}`` with
the index's unit under its name (``"time": "s"``; ``"1"`` or ``""`` for dimensionless); an
xarray object carries ``attrs["units"]`` on every variable and coordinate (the CF convention
that xarray's plots label axes with). Column names stay plain strings, so ``df["tip_deflection"]``
works as it does on a :class:`~phs_blocks.Result`. pandas keeps ``attrs`` through most
operations but not all (a ``merge`` or ``concat`` of frames with different units drops them):
read the units from the frame you made.

Neither package is a dependency of phs_blocks: ``pip install pandas`` (or the ``dataframe``
extra) for ``to_pandas``, ``pip install xarray`` (which brings pandas) for ``to_xarray``.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from .core.errors import MissingDependencyError


def require(module: str, method: str) -> ModuleType:
    """Import ``module`` for ``method``, or raise :class:`MissingDependencyError` saying what to
    install.

    Parameters
    ----------
    module : str
        ``"pandas"`` or ``"xarray"``.
    method : str
        The method that needs it (``"Result.to_xarray"``), for the message.

    Returns
    -------
    module
        The imported module.

    Raises
    ------
    MissingDependencyError
        The module is not installed.
    """
    try:
        return importlib.import_module(module)
    except ImportError as err:
        missing = err.name or module
        what = module if missing.split(".")[0] == module else f"{module} (it could not import {missing})"
        extra = " (or pip install 'phs_blocks[dataframe]')" if module == "pandas" else ""
        raise MissingDependencyError(f"needs {what}: pip install {module}{extra}", path=method) from None
