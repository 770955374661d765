"""Parameter sweeps and Monte Carlo studies of a scenario on a Dask cluster.

>>> result = sweep(scenario, {"K_f": "2:4:5", "inputs.u_H.amplitude": [500, 1000]})
>>> result.table["peak_tip_deflection"]

Nothing here imports dask until a sweep runs (dask.distributed is the ``sweep`` extra).
``phs-blocks sweep`` (:mod:`.command`) is the command-line shell over :func:`sweep`.
"""

from ..core.errors import SweepError
from .metrics import METRICS
from .study import SweepPlan, SweepResult, execute, plan, sweep
from .table import SweepTable

__all__ = ["sweep", "plan", "execute", "SweepResult", "SweepPlan", "SweepTable", "SweepError", "METRICS"]
