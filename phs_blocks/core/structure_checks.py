"""Structure checks of an assembled system: J skew, R symmetric positive semidefinite."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .system import PortHamiltonianSystem


def structure_errors(system: PortHamiltonianSystem, x: np.ndarray) -> dict[str, float]:
    """``max|J + J^T|``, ``max|R - R^T|`` and the smallest eigenvalue of ``R`` at ``x``."""
    J = system.J(x)
    R = system.R(x)
    J = J.toarray() if sp.issparse(J) else np.asarray(J)
    R = R.toarray() if sp.issparse(R) else np.asarray(R)
    return {
        "skew": float(np.abs(J + J.T).max()),
        "symmetry": float(np.abs(R - R.T).max()),
        "min_eig_R": float(np.linalg.eigvalsh(0.5 * (R + R.T)).min()),
        "scale_J": float(np.abs(J).max()),
        "scale_R": float(np.abs(R).max()),
    }


def structure_report(system: PortHamiltonianSystem, scales: np.ndarray, seed: int = 0) -> str:
    """The checks at rest and at a random state within ``scales`` (descriptor form) of rest, as text."""
    rng = np.random.default_rng(seed)
    states = {"rest": system.x0, "random state": system.from_descriptor(system.x0 + scales * rng.uniform(-1, 1, scales.size))}
    lines = ["structure checks:"]
    ok = True
    for label, x in states.items():
        c = structure_errors(system, x)
        tol = 1e-12 * max(c["scale_R"], 1e-300)
        passed = c["skew"] == 0.0 and c["symmetry"] <= tol and c["min_eig_R"] >= -tol
        ok &= passed
        lines.append(
            f"  {label:<13} max|J + J^T| = {c['skew']:.1e}, max|R - R^T| = {c['symmetry']:.1e}, "
            f"min eig(R) = {c['min_eig_R']:.3e}  {'ok' if passed else 'FAILED'}"
        )
    lines.append(f"  J = -J^T and R = R^T >= 0: {'yes' if ok else 'NO'}")
    return "\n".join(lines)
