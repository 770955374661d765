"""Timing helper shared by the benchmark scripts: machines are noisy, so take the best run."""

from __future__ import annotations

import time
from typing import Callable


def best_of(repeat: int, run: Callable[[], object]) -> float:
    """The shortest wall time (s) of ``repeat`` calls of ``run``."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)
