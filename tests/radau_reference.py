"""The Radau IIA constants derived from the collocation conditions, in numpy: the tests' check of
the engine's constants (``phs_blocks/engine/tableau.c``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.polynomial.legendre as legendre


@dataclass(frozen=True)
class RadauTableau:
    s: int
    c: np.ndarray
    gamma: float
    mu: np.ndarray
    T: np.ndarray
    TI: np.ndarray
    error: np.ndarray
    dense: np.ndarray
    A: np.ndarray


def radau_tableau(s: int) -> RadauTableau:
    """Derive the ``s``-stage Radau IIA constants (``s`` odd)."""
    if s % 2 == 0 or s < 3:
        raise ValueError("Radau IIA with an odd number of stages >= 3")
    # Nodes: zeros of P_s - P_(s-1) (shifted Legendre polynomials on [0, 1]), the right Radau
    # points; A_ij = int_0^c_i l_j in the Legendre basis (a monomial Vandermonde matrix loses
    # four digits at s = 7, which became an error floor of 2e-13).
    radau = np.zeros(s + 1)
    radau[s], radau[s - 1] = 1.0, -1.0
    c = np.sort(np.real(legendre.legroots(radau)) + 1) / 2
    c[-1] = 1.0
    x = 2 * c - 1
    V = legendre.legvander(x, s - 1)
    integrals = np.column_stack([0.5 * legendre.legval(x, legendre.legint(np.eye(s)[k], lbnd=-1))
                                 for k in range(s)])
    A = integrals @ np.linalg.inv(V)
    powers = np.arange(1, s + 1)
    V = np.vander(c, s, increasing=True)  # c_i^(k-1), for the embedded and dense formulas
    w, vec = np.linalg.eig(np.linalg.inv(A))
    real = int(np.argmin(np.abs(w.imag)))
    columns = [vec[:, real].real]
    mu = []
    for i in sorted((i for i in range(s) if w[i].imag > 1e-12), key=lambda i: w[i].real):
        columns += [vec[:, i].real, vec[:, i].imag]
        mu.append(np.conj(w[i]))
    T = np.column_stack(columns)
    gamma = float(w[real].real)
    # Embedded method of order s with weight 1/gamma on f(t0, y0).
    rhs = 1.0 / powers
    rhs[0] -= 1.0 / gamma
    b_hat = np.linalg.solve(V.T, rhs)
    error = np.linalg.solve(A.T, b_hat - A[-1]) * gamma
    dense = np.linalg.inv(c[:, None] ** powers).T  # Z_i = sum_k Q_k c_i^k
    return RadauTableau(s, c, gamma, np.array(mu), T, np.linalg.inv(T), error, dense, A)
