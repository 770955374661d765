"""Euler-Bernoulli cantilever: Hermite cubic finite elements as a port-Hamiltonian block (19)-(22).

Clamped at ``zeta = 0``, free at ``zeta = L``. Two DOFs per node, deflection ``v`` and rotation
``psi = dv/dzeta``, ordered node by node, so the mass and stiffness matrices are banded.
States: momenta ``p = M q'`` of the free DOFs, then ``q``:

    [p'; q'] = [[-D, -I], [I, 0]] [M^-1 p; K q] + [B; 0] u_b,   D = a_M M + a_K K.

Ports at every free node: ``force[k]`` (force in, vertical velocity out), ``torque[k]``
(torque in, angular velocity out) and ``couple[k]``, a second torque port (where a chamber
coupled across its footprint ends, so that a chamber starting there can take ``torque[k]``);
``k`` is the node's position in ``nodes`` (1 .. N).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, Mapping

import numpy as np
import scipy.sparse as sp

from ..core.block import Block, Port, State, check_parameters
from ..core.errors import ParameterError
from ..core.values import BlockValues, csr_keys, positions, scalar_remake

#: Beam rotations of a typical run (rad), the base of all mechanical tolerances.
ANGLE_SCALE = 1e-2


def element_coefficients(h: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The geometry of Hermite cubic elements of lengths ``h``: ``(h, h^3, cK, cM)``, each
    (n_el, 1, 1) or (n_el, 4, 4), with ``K = EI / h^3 cK`` and ``M = rhoA h / 420 cM`` (the C
    engine recomputes the matrices from these numbers when a material value changes)."""
    h = np.asarray(h, float)[:, None, None]
    one = np.ones_like(h)
    cK = np.block(
        [
            [12 * one, 6 * h, -12 * one, 6 * h],
            [6 * h, 4 * h**2, -6 * h, 2 * h**2],
            [-12 * one, -6 * h, 12 * one, -6 * h],
            [6 * h, 2 * h**2, -6 * h, 4 * h**2],
        ]
    )
    cM = np.block(
        [
            [156 * one, 22 * h, 54 * one, -13 * h],
            [22 * h, 4 * h**2, 13 * h, -3 * h**2],
            [54 * one, 13 * h, 156 * one, -22 * h],
            [-13 * h, -3 * h**2, -22 * h, 4 * h**2],
        ]
    )
    return h, h**3, cK, cM


def element_matrices(h: np.ndarray, EI: float, rhoA: float) -> tuple[np.ndarray, np.ndarray]:
    """Hermite cubic element stiffness and consistent mass for lengths ``h``: (n_el, 4, 4) each."""
    h, h3, cK, cM = element_coefficients(h)
    return EI / h3 * cK, rhoA * h / 420 * cM


def assemble_cantilever(nodes: np.ndarray, EI: float, rhoA: float) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Global ``(K, M)`` of the free DOFs ``[v_1, psi_1, ..., v_N, psi_N]`` (node 0 clamped)."""
    nodes = np.asarray(nodes, float)
    n_el = nodes.size - 1
    Ke, Me = element_matrices(np.diff(nodes), EI, rhoA)
    dofs = 2 * np.arange(n_el)[:, None] + np.arange(4)[None, :] - 2  # free-DOF numbering
    rows = np.repeat(dofs, 4, axis=1)
    cols = np.tile(dofs, (1, 4))
    keep = (rows >= 0) & (cols >= 0)
    n = 2 * n_el

    def build(values: np.ndarray) -> sp.csr_matrix:
        v = values.reshape(n_el, 16)
        return sp.csr_matrix((v[keep], (rows[keep], cols[keep])), shape=(n, n))

    return build(Ke), build(Me)


def hermite_deflection(nodes: np.ndarray, q: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """Deflection ``v(zeta)`` from nodal values ``q`` (free DOFs, ``(..., 2N)``) by the Hermite shape functions."""
    nodes = np.asarray(nodes, float)
    zeta = np.asarray(zeta, float)
    full = np.concatenate([np.zeros(q.shape[:-1] + (2,)), q], axis=-1)
    v, psi = full[..., 0::2], full[..., 1::2]
    el = np.clip(np.searchsorted(nodes, zeta, side="right") - 1, 0, nodes.size - 2)
    h = nodes[el + 1] - nodes[el]
    s = (zeta - nodes[el]) / h
    N1 = 1 - 3 * s**2 + 2 * s**3
    N2 = h * (s - 2 * s**2 + s**3)
    N3 = 3 * s**2 - 2 * s**3
    N4 = h * (-(s**2) + s**3)
    return N1 * v[..., el] + N2 * psi[..., el] + N3 * v[..., el + 1] + N4 * psi[..., el + 1]


def check_nodes(beam: Any) -> tuple[float, ...]:
    """A clamped-free beam's ``nodes`` as floats: finite, from 0, strictly increasing.

    Raises
    ------
    ParameterError
        At ``<Class>.nodes``.
    """
    where = f"{type(beam).__name__}.nodes"
    try:
        nodes = np.asarray(beam.nodes, float)
    except (TypeError, ValueError):
        raise ParameterError(f"expected a sequence of positions in m, got {beam.nodes!r}", where) from None
    if nodes.ndim != 1 or nodes.size < 2:
        raise ParameterError("need at least two nodes", where)
    if not np.all(np.isfinite(nodes)):
        raise ParameterError("node positions must be finite", where)
    if nodes[0] != 0.0:
        raise ParameterError(f"the first node must be at 0 (the clamped end), got {nodes[0]:g} m", where)
    if np.any(np.diff(nodes) <= 0):
        k = int(np.flatnonzero(np.diff(nodes) <= 0)[0])
        raise ParameterError(f"nodes must be strictly increasing (node {k} at {nodes[k]:g} m, node {k + 1} at "
                             f"{nodes[k + 1]:g} m)", where)
    return tuple(float(z) for z in nodes)


def _euler_bernoulli(b) -> BlockValues:
    nodes = np.asarray(b.nodes, float)
    n_el = nodes.size - 1
    n = 2 * n_el
    h, h3, cK, cM = element_coefficients(np.diff(nodes))
    K, _ = b.matrices()
    rows, cols = csr_keys(K)
    dofs = 2 * np.arange(n_el)[:, None] + np.arange(4)[None, :] - 2
    er, ec = np.repeat(dofs, 4, axis=1), np.tile(dofs, (1, 4))
    pos = np.where((er >= 0) & (ec >= 0), positions(rows, cols, (n, n), np.maximum(er, 0), np.maximum(ec, 0)), -1)
    per_element = np.column_stack([h.reshape(n_el), h3.reshape(n_el), cK.reshape(n_el, 16), cM.reshape(n_el, 16),
                                   pos.reshape(n_el, 16)])
    diag = positions(rows, cols, (n, n), np.arange(n), np.arange(n))
    q = np.tile([ANGLE_SCALE * b.length, ANGLE_SCALE], b.n_free_nodes)
    geom = np.concatenate([[n_el, rows.size], per_element.ravel(), diag, q])
    slots = ([("K", n + r, n + c) for r, c in zip(rows, cols)] + [("M", r, c) for r, c in zip(rows, cols)] +
             [("R", r, c) for r, c in zip(rows, cols)])
    names = ["E", "I", "rho", "A", "a_M", "a_K"]
    return BlockValues("EulerBernoulliBeam", names, np.array([getattr(b, k) for k in names], float), geom, slots,
                       scalar_remake(names))


@dataclass(frozen=True)
class EulerBernoulliBeam(Block):
    """Clamped-free Euler-Bernoulli strip discretised on any sorted node list.

    Parameters
    ----------
    nodes : tuple of float
        Node positions in m, strictly increasing, from 0 to the beam length.
    E : float
        Young's modulus in Pa.
    I : float
        Second moment of area in m^4.
    rho : float
        Density in kg/m^3.
    A : float
        Cross-section area in m^2.
    a_M, a_K : float
        Rayleigh damping ``D = a_M M + a_K K`` (a_M in 1/s, a_K in s).
    """

    nodes: tuple[float, ...]
    E: float
    I: float
    rho: float
    A: float
    a_M: float = 0.0
    a_K: float = 0.0

    #: the C formulas of this class's values (engine/blocks_linear.c)
    value_formulas = _euler_bernoulli

    def __post_init__(self) -> None:
        object.__setattr__(self, "nodes", check_nodes(self))
        check_parameters(self, positive=("E", "I", "rho", "A"), nonnegative=("a_M", "a_K"))

    # -- geometry ---------------------------------------------------------------------------
    @property
    def length(self) -> float:
        return self.nodes[-1]

    @property
    def n_free_nodes(self) -> int:
        return len(self.nodes) - 1

    @property
    def n_dofs(self) -> int:
        return 2 * self.n_free_nodes

    def node_at(self, zeta: float, tol: float = 1e-9) -> int | None:
        """Index of the node at ``zeta`` (within ``tol`` times the length), or None."""
        k = int(np.argmin(np.abs(np.asarray(self.nodes) - zeta)))
        return k if abs(self.nodes[k] - zeta) <= tol * self.length else None

    def matrices(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """``(K, M)`` of the free DOFs."""
        return self._matrices

    @cached_property
    def _matrices(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        return assemble_cantilever(np.asarray(self.nodes), self.E * self.I, self.rho * self.A)

    # -- block interface -------------------------------------------------------------------
    def states(self) -> tuple[State, ...]:
        out = []
        for k in range(1, self.n_free_nodes + 1):
            out.append(State(f"p_v[{k}]", "kg m/s", kinetic=True, rate_of=f"v[{k}]",
                             description=f"linear momentum at node {k}"))
            out.append(State(f"p_psi[{k}]", "kg m^2/s", kinetic=True, rate_of=f"psi[{k}]",
                             description=f"angular momentum at node {k}"))
        for k in range(1, self.n_free_nodes + 1):
            z = self.nodes[k]
            out.append(State(f"v[{k}]", "m", description=f"deflection at zeta = {z:g} m"))
            out.append(State(f"psi[{k}]", "rad", description=f"rotation at zeta = {z:g} m"))
        return tuple(out)

    def ports(self) -> tuple[Port, ...]:
        out = []
        for k in range(1, self.n_free_nodes + 1):
            out.append(Port(f"force[{k}]", ("force", "N"), ("velocity", "m/s"), "effort",
                            description=f"vertical force at node {k}"))
            out.append(Port(f"torque[{k}]", ("torque", "N m"), ("angular velocity", "rad/s"), "effort",
                            description=f"torque at node {k}"))
            out.append(Port(f"couple[{k}]", ("torque", "N m"), ("angular velocity", "rad/s"), "effort",
                            description=f"a second torque at node {k} (where a chamber coupled across "
                                        "its footprint ends)"))
        return tuple(out)

    @property
    def tip_port(self) -> str:
        """The vertical-force port at the free end."""
        return f"force[{self.n_free_nodes}]"

    @property
    def tip_torque_port(self) -> str:
        """The torque port at the free end."""
        return f"torque[{self.n_free_nodes}]"

    def mass_matrix(self) -> sp.csr_matrix:
        return self.matrices()[1]

    def stiffness(self) -> sp.csr_matrix:
        return self._stiffness

    def structure(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        return self._structure

    # built once per beam (a frozen block): the checks at add and the assembly both read them
    @cached_property
    def _stiffness(self) -> sp.csr_matrix:
        K, _ = self.matrices()
        n = self.n_dofs
        return sp.block_diag([sp.csr_matrix((n, n)), K]).tocsr()

    @cached_property
    def _structure(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        K, M = self.matrices()
        n = self.n_dofs
        I = sp.identity(n)
        J = sp.bmat([[None, -I], [I, None]]).tocsr()
        R = sp.block_diag([self.a_M * M + self.a_K * K, sp.csr_matrix((n, n))]).tocsr()
        return J, R

    def port_vector(self, port: str) -> np.ndarray:
        kind, k = port.rstrip("]").split("[")
        g = np.zeros(2 * self.n_dofs)
        g[2 * (int(k) - 1) + (0 if kind == "force" else 1)] = 1.0  # torque and couple: the rotation
        return g

    def natural_scales(self, input_magnitudes: Mapping[str, float]) -> np.ndarray:
        """Rotations ``ANGLE_SCALE``, deflections ``ANGLE_SCALE * L``; velocities those times
        each DOF's frequency ``sqrt(K_ii / M_ii)`` (refined with the assembled stiffness)."""
        K, M = self.matrices()
        omega = np.sqrt(K.diagonal() / M.diagonal())
        q = np.tile([ANGLE_SCALE * self.length, ANGLE_SCALE], self.n_free_nodes)
        return np.concatenate([q * omega, q])
