"""Where runs go: a Dask cluster, local or remote (dask.distributed, the ``sweep`` extra).

:func:`connect` gives a :class:`Cluster` for one of three things: nothing (a LocalCluster of
single-threaded worker processes on this machine, closed afterwards), a scheduler address
(``tcp://host:8786``, started with ``dask scheduler`` and fed by ``dask worker`` processes), or
a ``distributed.Client`` the caller made (left open). Before anything is submitted the workers
are checked: each must import the same phs_blocks version as this process.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from typing import Any

from .._version import __version__
from ..core.errors import SweepError

INSTALL_HINT = "pip install 'phs_blocks[sweep]'"
#: Seconds to wait for a scheduler to answer, and for its first worker to join.
CONNECT_TIMEOUT = 20.0


@dataclass
class Cluster:
    """A connected Dask client and what its workers run."""

    client: Any
    own: bool = False
    local: Any = None
    workers: dict[str, dict[str, str | None]] = field(default_factory=dict)

    @property
    def address(self) -> str:
        return self.client.scheduler.address

    @property
    def threads(self) -> int:
        """Tasks the cluster runs at once."""
        return max(1, sum(self.client.nthreads().values()))

    def describe(self) -> dict[str, Any]:
        """Provenance: the scheduler, and each worker's package versions."""
        return {"scheduler": self.address, "local": self.own, "threads": self.threads, "workers": self.workers}

    def close(self) -> None:
        if self.own:
            self.client.close()
            if self.local is not None:
                self.local.close()

    def __enter__(self) -> Cluster:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _distributed():
    try:
        import distributed
    except ImportError:
        raise SweepError(f"running on a cluster needs dask.distributed: {INSTALL_HINT}") from None
    return distributed


def connect(client: Any = None, workers: int | None = None) -> Cluster:
    """A :class:`Cluster` for ``client``: None (a LocalCluster of ``workers`` processes, default
    the number of cores), a scheduler address, or a ``distributed.Client``.

    Raises
    ------
    SweepError
        When dask.distributed is missing, the scheduler cannot be reached or has no workers,
        or a worker lacks phs_blocks or runs another version of it.
    """
    distributed = _distributed()
    if client is not None and workers is not None:
        raise SweepError("give either a scheduler (or client) or a number of local workers, not both", "workers")
    if client is None:
        n = (os.cpu_count() or 1) if workers is None else workers
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise SweepError(f"must be a whole number >= 1, got {workers!r}", "workers")
        # silence_logs: Dask's own warnings (an unresponsive event loop on a busy machine, a
        # connection closed while the cluster shuts down, with its traceback) are not the user's
        # business; a variant's failure is reported in its row, errors are still logged.
        local = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                         dashboard_address=":0", silence_logs=logging.ERROR)
        cluster = Cluster(distributed.Client(local), own=True, local=local)
    elif isinstance(client, str):
        try:
            made = distributed.Client(client, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as err:
            raise SweepError(f"cannot reach a Dask scheduler there ({err}); start one with `dask scheduler`",
                             client) from None
        cluster = Cluster(made, own=True)
    elif isinstance(client, distributed.Client):
        cluster = Cluster(client)
    else:
        raise SweepError(f"expected a scheduler address (tcp://host:8786) or a distributed.Client, got {client!r}",
                         "client")
    try:
        _check_workers(cluster)
    except BaseException:
        cluster.close()
        raise
    return cluster


def _check_workers(cluster: Cluster) -> None:
    client = cluster.client
    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT)
    except TimeoutError:
        raise SweepError(f"no worker joined the scheduler within {CONNECT_TIMEOUT:g} s; start some with "
                         f"`dask worker {cluster.address}`", cluster.address) from None
    versions = client.get_versions(packages=["phs_blocks", "numpy", "scipy"])["workers"]
    for address, info in versions.items():
        packages = info["packages"]
        cluster.workers[address] = {k: packages.get(k) for k in ("python", "phs_blocks", "numpy", "scipy")}
        found = packages.get("phs_blocks")
        if found is None:
            raise SweepError(f"worker {address} cannot import phs_blocks: install it there ({INSTALL_HINT}, "
                             "see docs/sweep.md)", cluster.address)
        if found != __version__:
            raise SweepError(f"worker {address} runs phs_blocks {found}, this machine {__version__}: every "
                             "worker needs the same version", cluster.address)
