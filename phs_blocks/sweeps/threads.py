"""Many runs in one call on this machine: threads of this process, one per core.

A run spends nearly all its time in the C engine, and ctypes releases the GIL for every call
into it, so threads run variants side by side with no worker processes to start, no pickling
and no scheduler: the systems of the variants are recomputed in C on the structure this process
assembled once (:mod:`phs_blocks.scenario.cache`). A run is a pure function of its scenario,
so the rows equal serial runs' to the bit, whatever thread ran them. Dask (a scheduler's
address or a ``distributed.Client``) is the way to a cluster of machines.
"""

from __future__ import annotations

import os
import platform
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from typing import Any, Callable, Iterable, Iterator, Sequence

import numpy as np
import scipy

from .._version import __version__
from ..core.errors import SweepError

#: Variants queued per thread at a time (the rest wait in the caller's list, not in futures).
QUEUED_PER_THREAD = 4


class ThreadRunner:
    """Runs a function over many items in ``workers`` threads (default: one per core)."""

    def __init__(self, workers: int | None = None) -> None:
        n = (os.cpu_count() or 1) if workers is None else workers
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise SweepError(f"must be a whole number >= 1, got {workers!r}", "workers")
        self.threads = n
        self._pool: ThreadPoolExecutor | None = ThreadPoolExecutor(max_workers=n, thread_name_prefix="phs-sweep")

    def describe(self) -> dict[str, Any]:
        """Provenance: threads of this process and its package versions."""
        versions = {"python": platform.python_version(), "phs_blocks": __version__, "numpy": np.__version__,
                    "scipy": scipy.__version__}
        return {"scheduler": "threads", "local": True, "threads": self.threads,
                "workers": {f"thread-{k}": versions for k in range(self.threads)}}

    def imap(self, function: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        """``(index, function(items[index]))`` as they finish, a bounded number queued at a time.
        An exception of ``function`` is raised here (wrap it to keep it per item)."""
        assert self._pool is not None, "closed"
        pool = self._pool
        todo: Iterable[int] = iter(range(len(items)))
        running: dict[Future, int] = {}
        limit = QUEUED_PER_THREAD * self.threads

        def fill() -> None:
            for i in todo:
                running[pool.submit(function, items[i])] = i
                if len(running) >= limit:
                    return

        try:
            fill()
            while running:
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in done:
                    yield running.pop(future), future.result()
                fill()
        finally:
            for future in running:
                future.cancel()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> ThreadRunner:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
