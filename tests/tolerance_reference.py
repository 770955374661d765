"""The input energy of the tolerance heuristic as numpy and scipy compute it (what
phs_blocks.simulate.tolerances did before the engine computed it, engine/tolerances.c): the same
formulation, the normal equations solved by SuperLU (or, with ``solver="dense"``, LAPACK), so that
tests can say how close the engine's band LU comes to another factorisation."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from phs_blocks.simulate.tolerances import state_scales


def input_energies(system, signals, t_end: float, solver: str = "splu") -> np.ndarray:
    """Each input's energy (the terms whose absolute values input_energy sums)."""
    m = len(signals)
    x_rest = system.plan.x_rest
    magnitudes = np.array([float(s.magnitude(t_end)) for s in signals])
    scales = state_scales(system, dict(zip(system.input_names, magnitudes)))
    ev = system.evaluate(x_rest, np.zeros(m), jacobian=True)
    U = np.diag(magnitudes)
    b = (system.evaluate(np.tile(x_rest, (m, 1)), U).f - ev.f).T
    A = sp.csr_matrix(ev.df) @ sp.diags(scales)
    rows = np.asarray(abs(A).max(axis=1).todense()).ravel()
    rows[rows == 0] = 1.0
    A = sp.diags(1.0 / rows) @ A
    b = b / rows[:, None]
    normal = (A.T @ A).tocsc()
    delta = 1e-14 * max(float(normal.diagonal().max(initial=0.0)), np.finfo(float).tiny)
    matrix = (normal + delta * sp.identity(system.n_states)).tocsc()
    rhs = np.asarray(-(A.T @ b))
    if solver == "splu":
        dx = spla.splu(matrix).solve(rhs)
    else:
        dx = np.linalg.solve(matrix.toarray(), rhs)
    dx = dx * scales[:, None]
    reach = np.max(np.abs(dx) / scales[:, None], axis=0, initial=0.0)
    moved = reach > 0
    energies = np.zeros(m)
    if np.any(moved):
        eps = np.minimum(1.0, 1e-3 / reach[moved])
        H = system.evaluate(x_rest + (eps * dx[:, moved]).T, np.zeros((int(moved.sum()), m))).H
        energies[moved] = (H - ev.H) / eps**2
    return energies


def input_energy(system, signals, t_end: float, solver: str = "splu") -> float:
    if not signals:
        return 0.0
    return float(np.sum(np.abs(input_energies(system, signals, t_end, solver))))
