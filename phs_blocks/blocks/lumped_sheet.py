"""The low-scale model's mechanics (6)-(8): a lumped strain-limiting sheet with ``l`` angles.

States: angular momenta ``p_theta = M_H theta'`` and angles ``theta``. Energy
``p_theta^T M_H^-1 p_theta / 2 + theta^T K_f theta / 2``; damping ``b``:

    [p_theta'; theta'] = [[-b, -I], [I, 0]] [M_H^-1 p_theta; K_f theta] + [I; 0] torque.

Ports ``torque[i]`` (torque in, angular velocity out) at every angle, i = 1 .. l.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Mapping

import numpy as np

from ..core.block import Block, Port, State
from ..core.errors import ParameterError
from .beam import ANGLE_SCALE
from ..core.values import BlockValues


def _matrix(value, n: int, name: str) -> tuple[tuple[float, ...], ...]:
    where = f"LumpedSheet.{name}"
    try:
        a = np.asarray(value, float)
    except (TypeError, ValueError):
        raise ParameterError(f"expected a scalar, {n} values or a {n}x{n} matrix, got {value!r}", where) from None
    if a.ndim == 0:
        a = a * np.eye(n)
    elif a.ndim == 1:
        a = np.diag(a)
    if a.shape != (n, n):
        raise ParameterError(f"expected a scalar, {n} values or a {n}x{n} matrix", where)
    if not np.all(np.isfinite(a)):
        raise ParameterError("must be finite", where)
    if not np.allclose(a, a.T):
        raise ParameterError("must be symmetric", where)
    return tuple(tuple(row) for row in a)


def _sheet(b) -> BlockValues:
    n = b.n_angles
    names = ([f"K_f[{i + 1}]" for i in range(n)] + [f"M_H[{i + 1},{j + 1}]" for i in range(n) for j in range(n)] +
             [f"b[{i + 1},{j + 1}]" for i in range(n) for j in range(n)])
    par = np.concatenate([np.asarray(b.K_f, float), np.asarray(b.M_H, float).ravel(), np.asarray(b.b, float).ravel()])
    slots = ([("K", n + i, n + i) for i in range(n)] + [("M", i, j) for i in range(n) for j in range(n)] +
             [("R", i, j) for i in range(n) for j in range(n)])

    def remake(block, p):
        if np.array_equal(p, par):
            return block
        return replace(block, K_f=tuple(float(v) for v in p[:n]), M_H=p[n:n + n * n].reshape(n, n),
                       b=p[n + n * n:].reshape(n, n))
    return BlockValues("LumpedSheet", names, par, np.array([n], float), slots, remake)


@dataclass(frozen=True)
class LumpedSheet(Block):
    """Lumped sheet of the low-scale curling HASEL model.

    Parameters
    ----------
    K_f : sequence of float
        Torsional stiffness of each angle, N m/rad (its length fixes ``l``).
    M_H : float, sequence or matrix
        Mass (inertia) matrix, kg m^2: a scalar or diagonal for independent angles.
    b : float, sequence or matrix
        Damping matrix, N m s/rad, symmetric positive semidefinite.
    """

    K_f: tuple[float, ...]
    M_H: tuple[tuple[float, ...], ...]
    b: tuple[tuple[float, ...], ...]

    #: the C formulas of this class's values (engine/blocks_linear.c)
    value_formulas = _sheet

    def __post_init__(self) -> None:
        try:
            K_f = tuple(float(k) for k in np.atleast_1d(np.asarray(self.K_f, float)))
        except (TypeError, ValueError):
            raise ParameterError(f"expected stiffnesses in N m/rad, got {self.K_f!r}", "LumpedSheet.K_f") from None
        if not all(np.isfinite(K_f)) or min(K_f, default=0.0) < 0 or not K_f:
            raise ParameterError(f"expected one finite non-negative stiffness per angle, got {self.K_f!r}",
                                 "LumpedSheet.K_f")
        n = len(K_f)
        object.__setattr__(self, "K_f", K_f)
        object.__setattr__(self, "M_H", _matrix(self.M_H, n, "M_H"))
        object.__setattr__(self, "b", _matrix(self.b, n, "b"))
        if np.linalg.eigvalsh(np.array(self.M_H)).min() <= 0:
            raise ParameterError("must be positive definite", "LumpedSheet.M_H")
        if np.linalg.eigvalsh(np.array(self.b)).min() < -1e-12 * np.abs(self.b).max(initial=0.0):
            raise ParameterError("must be positive semidefinite", "LumpedSheet.b")

    @property
    def n_angles(self) -> int:
        return len(self.K_f)

    def states(self) -> tuple[State, ...]:
        n = range(1, self.n_angles + 1)
        return tuple(
            [State(f"p_theta[{i}]", "kg m^2/s", kinetic=True, rate_of=f"theta[{i}]",
                    description=f"angular momentum {i}") for i in n]
            + [State(f"theta[{i}]", "rad", description=f"bending angle {i}") for i in n]
        )

    def ports(self) -> tuple[Port, ...]:
        return tuple(
            Port(f"torque[{i}]", ("torque", "N m"), ("angular velocity", "rad/s"), "effort",
                 description=f"torque on angle {i}")
            for i in range(1, self.n_angles + 1)
        )

    def mass_matrix(self) -> np.ndarray:
        return np.array(self.M_H)

    def stiffness(self) -> np.ndarray:
        n = self.n_angles
        out = np.zeros((2 * n, 2 * n))
        out[n:, n:] = np.diag(self.K_f)
        return out

    def structure(self) -> tuple[np.ndarray, np.ndarray]:
        n = self.n_angles
        I = np.eye(n)
        J = np.block([[np.zeros((n, n)), -I], [I, np.zeros((n, n))]])
        R = np.zeros((2 * n, 2 * n))
        R[:n, :n] = np.array(self.b)
        return J, R

    def port_vector(self, port: str) -> np.ndarray:
        i = int(port.rstrip("]").split("[")[1])
        g = np.zeros(2 * self.n_angles)
        g[i - 1] = 1.0
        return g

    def natural_scales(self, input_magnitudes: Mapping[str, float]) -> np.ndarray:
        """Angles ``ANGLE_SCALE``; angular velocities that times the slowest natural frequency."""
        M = np.array(self.M_H)
        K = np.diag(self.K_f)
        omega = np.sqrt(max(np.linalg.eigvals(np.linalg.solve(M, K)).real.min(), 1e-12))
        n = self.n_angles
        return np.concatenate([np.full(n, ANGLE_SCALE * omega), np.full(n, ANGLE_SCALE)])

