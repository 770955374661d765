"""A bandwidth-reducing ordering of an assembled system's states, for the band LU of the Newton
matrices (the engine factorises ``(mu/h) E - J`` in band form after this permutation)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, reverse_cuthill_mckee, shortest_path

#: Relabellings tried by :func:`band_order` (reverse Cuthill-McKee depends on where it starts).
ORDER_TRIALS = 16


def band_order(n: int, *coordinates: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """A bandwidth-reducing ordering: Cuthill-McKee of the symmetrised pattern started from a
    pseudo-peripheral state (an end of the strip: started in the middle, every level of the
    search holds both halves and the band doubles), against reverse Cuthill-McKee of several
    deterministic relabellings; the least band-LU work ``n kl (kl + ku)`` wins. The search costs
    a few milliseconds; it is remembered per pattern, so re-assembling a model with new
    parameter values (identification, sweeps) does not repeat it."""
    rows = np.concatenate([np.asarray(r, dtype=np.intp) for r, _ in coordinates])
    cols = np.concatenate([np.asarray(c, dtype=np.intp) for _, c in coordinates])
    return np.array(_band_order(n, rows.tobytes(), cols.tobytes()))


@lru_cache(maxsize=64)
def _band_order(n: int, rows_bytes: bytes, cols_bytes: bytes) -> tuple[int, ...]:
    rows, cols = np.frombuffer(rows_bytes, dtype=np.intp), np.frombuffer(cols_bytes, dtype=np.intp)
    graph = sp.csr_matrix((np.ones(2 * rows.size), (np.r_[rows, cols], np.r_[cols, rows])), shape=(n, n))
    graph.sum_duplicates()

    def cost(order: np.ndarray) -> int:
        position = np.empty(n, dtype=np.intp)
        position[order] = np.arange(n)
        d = position[rows] - position[cols]
        kl, ku = max(int(d.max(initial=0)), 0), max(int(-d.min(initial=0)), 0)
        return kl * (kl + ku + 1)

    candidates = [_cuthill_mckee(graph, start) for start in _peripheral_states(graph)]
    rng = np.random.default_rng(0)
    for trial in range(ORDER_TRIALS):
        label = np.arange(n) if trial == 0 else rng.permutation(n)
        relabelled = graph[label][:, label].tocsr()
        candidates.append(label[np.asarray(reverse_cuthill_mckee(relabelled, symmetric_mode=True), dtype=np.intp)])
    best = min(candidates, key=cost)
    return tuple(int(i) for i in best)


def _peripheral_states(graph: sp.csr_matrix) -> list[int]:
    """Both ends of a pseudo-diameter of every connected part (George and Liu's search: from a
    state of least degree, walk to a least-degree state of the last breadth-first level until the
    eccentricity stops growing); the parts' ends in the order of their lowest state."""
    degree = np.diff(graph.indptr)
    _, part = connected_components(graph, directed=False)
    ends = []
    for p in np.unique(part):
        members = np.flatnonzero(part == p)
        start = int(members[np.argmin(degree[members])])
        eccentricity = -1
        for _ in range(8):
            distance = shortest_path(graph, unweighted=True, indices=start, directed=False)
            far = distance[members].max()
            if far <= eccentricity:
                break
            eccentricity = far
            last = members[distance[members] == far]
            previous, start = start, int(last[np.argmin(degree[last])])
        ends.extend([previous, start])
    return ends


def _cuthill_mckee(graph: sp.csr_matrix, start: int) -> np.ndarray:
    """Cuthill-McKee from ``start`` (neighbours by increasing degree); each further connected part
    from its least-degree state."""
    n = graph.shape[0]
    indptr, indices = graph.indptr, graph.indices
    degree = np.diff(indptr)
    seen = np.zeros(n, dtype=bool)
    order: list[int] = []
    for root in [start] + list(np.argsort(degree, kind="stable")):
        if seen[root]:
            continue
        seen[root] = True
        queue = [int(root)]
        head = 0
        while head < len(queue):
            node = queue[head]
            head += 1
            neighbours = indices[indptr[node]:indptr[node + 1]]
            fresh = neighbours[~seen[neighbours]]
            if fresh.size:
                fresh = np.unique(fresh)
                fresh = fresh[np.argsort(degree[fresh], kind="stable")]
                seen[fresh] = True
                queue.extend(fresh.tolist())
        order.extend(queue)
    return np.array(order, dtype=np.intp)
