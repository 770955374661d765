"""A geometrically exact planar beam (Simo-Reissner) as a port-Hamiltonian block.

Clamped at ``zeta = 0``, free at ``zeta = L``; arbitrarily large rotations. Each node carries the
displacements ``u`` (along the undeformed axis) and ``v`` (vertical) of the centreline and the
rotation ``psi`` of the cross-section, so the free end sits at ``(L + u_N, v_N)`` with angle
``psi_N``. On an element of length ``h`` between nodes ``a`` and ``b`` (linear interpolation,
one-point quadrature, which keeps the element free of shear locking) the strains are

    kappa = (psi_b - psi_a) / h,         psi_m = (psi_a + psi_b) / 2,
    [1 + eps; gamma] = R(psi_m)^T [h + u_b - u_a; v_b - v_a] / h,

exact and invariant under rigid rotations, and the stored energy is
``h/2 (EI kappa^2 + EA eps^2 + GA gamma^2)``. Bending is quadratic in the rotations (a
constant stiffness matrix); extension and shear, very stiff for a slender strip, are nonlinear
energy parts, one per element, evaluated in one batched kernel. The kinetic energy has the
constant consistent mass ``rho A`` (translations) and ``rho I`` (rotations): so the block fits
the descriptor form with a constant mass matrix, and rotations do not make it state-dependent.

Damping is Rayleigh's ``D = a_M M + a_K K`` in the objective form of strain-rate (Kelvin-Voigt)
damping: the power ``a_K h (EI kappa'^2 + EA eps'^2 + GA gamma'^2)`` per element is dissipated,
so a rigid rotation is not damped; for small motion it is exactly ``a_K K``. The strain-rate
parts of extension and shear depend on the rotation (state-dependent ``R``).

Ports at every free node ``k``: ``force[k]`` (a dead vertical force, the vertical velocity
out), ``force_x[k]`` (horizontal) and ``torque[k]`` (angular velocity out); the names of
:class:`~phs_blocks.blocks.EulerBernoulliBeam` where the two share a meaning.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from types import SimpleNamespace
from typing import Mapping

import numpy as np
import scipy.sparse as sp

from ..core.block import Block, Port, Reference, State
from .beam import ANGLE_SCALE
from .compiled import kernel

#: Local variables of an element: (u_a, v_a, psi_a, u_b, v_b, psi_b); the root element (node a
#: clamped) has (u_b, v_b, psi_b).
# d(dx, dy, psi_m)/d(local variables): dx = h + u_b - u_a, dy = v_b - v_a, psi_m = (psi_a + psi_b)/2
_T6 = np.array([[-1.0, 0, 0, 1, 0, 0], [0, -1, 0, 0, 1, 0], [0, 0, 0.5, 0, 0, 0.5]])
_T3 = _T6[:, 3:]


def element_strains(h, w):
    """``(eps, gamma)`` of elements with local variables ``w (..., 6 or 3)``."""
    ua, va, pa, ub, vb, pb = _unpack(w)
    dx, dy, pm = h + ub - ua, vb - va, 0.5 * (pa + pb)
    c, s = np.cos(pm), np.sin(pm)
    return (c * dx + s * dy) / h - 1.0, (-s * dx + c * dy) / h


def _unpack(w):
    if w.shape[-1] == 6:
        return tuple(w[..., i] for i in range(6))
    zero = np.zeros(w.shape[:-1])
    return zero, zero, zero, w[..., 0], w[..., 1], w[..., 2]


def _strain_jets(p, w, second: bool):
    """Strains, their gradients and (with ``second``) Hessians over the local variables."""
    h = p.h
    ua, va, pa, ub, vb, pb = _unpack(w)
    dx, dy, pm = h + ub - ua, vb - va, 0.5 * (pa + pb)
    c, s = np.cos(pm), np.sin(pm)
    eps = (c * dx + s * dy) / h - 1.0
    gam = (-s * dx + c * dy) / h
    T = _T6 if w.shape[-1] == 6 else _T3
    g_eps = np.stack([c / h, s / h, gam], axis=-1) @ T  # (..., n_local)
    g_gam = np.stack([-s / h, c / h, -(1.0 + eps)], axis=-1) @ T
    if not second:
        return eps, gam, g_eps, g_gam, None, None
    zero = np.zeros_like(c)
    H_eps = np.stack([np.stack([zero, zero, -s / h], -1), np.stack([zero, zero, c / h], -1),
                      np.stack([-s / h, c / h, -(1.0 + eps)], -1)], axis=-2)
    H_gam = np.stack([np.stack([zero, zero, -c / h], -1), np.stack([zero, zero, -s / h], -1),
                      np.stack([-c / h, -s / h, -gam], -1)], axis=-2)
    return eps, gam, g_eps, g_gam, T.T @ H_eps @ T, T.T @ H_gam @ T


@dataclass(frozen=True)
class ReissnerElementStrain(Block):
    """Extension and shear energy ``h/2 (EA eps^2 + GA gamma^2)`` of one element (an energy part)."""

    h: float
    EA: float
    GA: float

    nonlinear_energy = True

    def states(self) -> tuple[State, ...]:
        return ()

    @classmethod
    def energy_terms(cls, p: SimpleNamespace, w: np.ndarray, hessian: bool):
        eps, gam, g_eps, g_gam, H_eps, H_gam = _strain_jets(p, w, hessian)
        EA, GA, h = (p.EA * p.h)[..., None], (p.GA * p.h)[..., None], p.h
        energy = 0.5 * h * (p.EA * eps ** 2 + p.GA * gam ** 2)
        grad = EA * eps[..., None] * g_eps + GA * gam[..., None] * g_gam
        hess = None
        if hessian:
            outer = lambda g: g[..., :, None] * g[..., None, :]  # noqa: E731
            hess = (EA[..., None] * (outer(g_eps) + eps[..., None, None] * H_eps)
                    + GA[..., None] * (outer(g_gam) + gam[..., None, None] * H_gam))
        return energy, grad, hess

    @classmethod
    def compiled_kernel(cls):
        return kernel(energy="reissner_energy", parameters=("h", "EA", "GA"))


@dataclass(frozen=True)
class ReissnerElementDamper(Block):
    """Strain-rate damping ``a_K h (EA eps'^2 + GA gamma'^2)`` of one element (a dissipation part):
    ``R = a_K h (EA b_eps b_eps^T + GA b_gamma b_gamma^T)`` with ``b`` the strain gradients."""

    h: float
    EA: float
    GA: float
    a_K: float

    def states(self) -> tuple[State, ...]:
        return ()

    @classmethod
    def dissipation_terms(cls, p: SimpleNamespace, w: np.ndarray, derivatives: bool):
        eps, gam, g_eps, g_gam, H_eps, H_gam = _strain_jets(p, w, derivatives)
        ce, cg = (p.a_K * p.h * p.EA)[..., None, None], (p.a_K * p.h * p.GA)[..., None, None]
        outer = lambda a, b: a[..., :, None] * b[..., None, :]  # noqa: E731
        R = ce * outer(g_eps, g_eps) + cg * outer(g_gam, g_gam)
        if not derivatives:
            return R, None
        # dR_ij/dw_l = c (H_il g_j + g_i H_jl)
        dR = (ce[..., None] * (H_eps[..., :, None, :] * g_eps[..., None, :, None]
                               + g_eps[..., :, None, None] * H_eps[..., None, :, :])
              + cg[..., None] * (H_gam[..., :, None, :] * g_gam[..., None, :, None]
                                 + g_gam[..., :, None, None] * H_gam[..., None, :, :]))
        return R, dR

    @classmethod
    def compiled_kernel(cls):
        return kernel(dissipation="reissner_damping", parameters=("h", "EA", "GA", "a_K"))


@dataclass(frozen=True)
class GeometricallyExactBeam(Block):
    """Clamped-free planar Simo-Reissner strip on any sorted node list (SI units).

    Parameters
    ----------
    nodes : tuple of float
        Node positions in m along the undeformed strip, strictly increasing, from 0 to its length.
    E, I, rho, A : float
        Young's modulus (Pa), second moment of area (m^4), density (kg/m^3), cross-section (m^2).
    a_M, a_K : float
        Rayleigh damping (1/s, s), in the strain-rate form (see the module docstring).
    poisson : float
        Poisson's ratio for the shear modulus ``G = E / (2 (1 + poisson))``.
    shear_factor : float
        Shear correction factor of the section (5/6 for a rectangle): ``GA = shear_factor G A``.
    """

    nodes: tuple[float, ...]
    E: float
    I: float
    rho: float
    A: float
    a_M: float = 0.0
    a_K: float = 0.0
    poisson: float = 0.3
    shear_factor: float = 5.0 / 6.0

    def __post_init__(self) -> None:
        nodes = np.asarray(self.nodes, float)
        if nodes.ndim != 1 or nodes.size < 2:
            raise ValueError("nodes: need at least two nodes")
        if nodes[0] != 0.0:
            raise ValueError("nodes: the first node must be at 0 (the clamped end)")
        if np.any(np.diff(nodes) <= 0):
            raise ValueError("nodes: must be strictly increasing")
        for name in ("E", "I", "rho", "A", "shear_factor"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be positive")
        if self.a_M < 0 or self.a_K < 0:
            raise ValueError("a_M, a_K: must be non-negative")
        if not -1.0 < self.poisson < 0.5 + 1e-12:
            raise ValueError("poisson: must lie in (-1, 0.5]")
        object.__setattr__(self, "nodes", tuple(float(z) for z in nodes))

    # -- geometry ---------------------------------------------------------------------------
    @property
    def length(self) -> float:
        return self.nodes[-1]

    @property
    def n_free_nodes(self) -> int:
        return len(self.nodes) - 1

    @property
    def n_dofs(self) -> int:
        return 3 * self.n_free_nodes

    @property
    def EA(self) -> float:
        return self.E * self.A

    @property
    def GA(self) -> float:
        return self.shear_factor * self.E / (2 * (1 + self.poisson)) * self.A

    def node_at(self, zeta: float, tol: float = 1e-9) -> int | None:
        """Index of the node at ``zeta`` (within ``tol`` times the length), or None."""
        k = int(np.argmin(np.abs(np.asarray(self.nodes) - zeta)))
        return k if abs(self.nodes[k] - zeta) <= tol * self.length else None

    @property
    def tip_port(self) -> str:
        """The vertical-force port at the free end."""
        return f"force[{self.n_free_nodes}]"

    @property
    def tip_torque_port(self) -> str:
        return f"torque[{self.n_free_nodes}]"

    @cached_property
    def _matrices(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Bending stiffness and the consistent mass over ``[u_1, v_1, psi_1, ..., psi_N]``."""
        h = np.diff(np.asarray(self.nodes))
        n = self.n_dofs
        rows, cols, k_vals, m_vals = [], [], [], []
        link = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6
        for e, he in enumerate(h):
            for dof, (stiff, mass) in enumerate(((0.0, self.rho * self.A), (0.0, self.rho * self.A),
                                                 (self.E * self.I, self.rho * self.I))):
                idx = [3 * (e - 1) + dof, 3 * e + dof]
                for i in range(2):
                    for j in range(2):
                        if idx[i] < 0 or idx[j] < 0:
                            continue
                        rows.append(idx[i])
                        cols.append(idx[j])
                        k_vals.append(stiff / he * (1.0 if i == j else -1.0))
                        m_vals.append(mass * he * link[i, j])
        K = sp.csr_matrix((k_vals, (rows, cols)), shape=(n, n))
        M = sp.csr_matrix((m_vals, (rows, cols)), shape=(n, n))
        return K, M

    def linear_stiffness(self) -> sp.csr_matrix:
        """The stiffness about the straight state (Timoshenko, one-point quadrature), for scales."""
        K_bend, _ = self._matrices
        n = self.n_dofs
        rows, cols, vals = [], [], []
        for e, he in enumerate(np.diff(np.asarray(self.nodes))):
            local = self._element_locals(e, 0)
            p = SimpleNamespace(h=np.array([he]), EA=np.array([self.EA]), GA=np.array([self.GA]))
            H = ReissnerElementStrain.energy_terms(p, np.zeros((1, len(local))), True)[2][0]
            for i, gi in enumerate(local):
                for j, gj in enumerate(local):
                    rows.append(gi)
                    cols.append(gj)
                    vals.append(H[i, j])
        return K_bend + sp.csr_matrix((vals, (rows, cols)), shape=(n, n))

    # -- block interface -------------------------------------------------------------------
    def states(self) -> tuple[State, ...]:
        out = []
        for k in range(1, self.n_free_nodes + 1):
            out.append(State(f"p_u[{k}]", "kg m/s", kinetic=True, rate_of=f"u[{k}]",
                             description=f"axial momentum at node {k}"))
            out.append(State(f"p_v[{k}]", "kg m/s", kinetic=True, rate_of=f"v[{k}]",
                             description=f"vertical momentum at node {k}"))
            out.append(State(f"p_psi[{k}]", "kg m^2/s", kinetic=True, rate_of=f"psi[{k}]",
                             description=f"angular momentum at node {k}"))
        for k in range(1, self.n_free_nodes + 1):
            z = self.nodes[k]
            out.append(State(f"u[{k}]", "m", description=f"axial displacement at zeta = {z:g} m"))
            out.append(State(f"v[{k}]", "m", description=f"vertical displacement at zeta = {z:g} m"))
            out.append(State(f"psi[{k}]", "rad", description=f"rotation at zeta = {z:g} m"))
        return tuple(out)

    def ports(self) -> tuple[Port, ...]:
        out = []
        for k in range(1, self.n_free_nodes + 1):
            out.append(Port(f"force[{k}]", ("force", "N"), ("velocity", "m/s"), "effort",
                            description=f"vertical (dead) force at node {k}"))
            out.append(Port(f"force_x[{k}]", ("force", "N"), ("velocity", "m/s"), "effort",
                            description=f"horizontal (dead) force at node {k}"))
            out.append(Port(f"torque[{k}]", ("torque", "N m"), ("angular velocity", "rad/s"), "effort",
                            description=f"torque at node {k}"))
        return tuple(out)

    def mass_matrix(self) -> sp.csr_matrix:
        return self._matrices[1]

    def stiffness(self) -> sp.csr_matrix:
        n = self.n_dofs
        return sp.block_diag([sp.csr_matrix((n, n)), self._matrices[0]]).tocsr()

    def structure(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        K, M = self._matrices
        n = self.n_dofs
        I = sp.identity(n)
        J = sp.bmat([[None, -I], [I, None]]).tocsr()
        R = sp.block_diag([self.a_M * M + self.a_K * K, sp.csr_matrix((n, n))]).tocsr()
        return J, R

    def port_vector(self, port: str) -> np.ndarray:
        kind, k = port.rstrip("]").split("[")
        g = np.zeros(2 * self.n_dofs)
        g[3 * (int(k) - 1) + {"force_x": 0, "force": 1, "torque": 2}[kind]] = 1.0
        return g

    def _element_locals(self, e: int, offset: int) -> list[int]:
        """Own-state indices of element ``e``'s variables (``offset``: 0 momenta, n_dofs positions)."""
        b = [offset + 3 * e + i for i in range(3)]
        return b if e == 0 else [offset + 3 * (e - 1) + i for i in range(3)] + b

    def energy_parts(self):
        n = self.n_dofs
        h = np.diff(np.asarray(self.nodes))
        return [(ReissnerElementStrain(h=float(he), EA=self.EA, GA=self.GA), self._element_locals(e, n))
                for e, he in enumerate(h)]

    def dissipation_parts(self):
        if self.a_K == 0:
            return []
        n = self.n_dofs
        h = np.diff(np.asarray(self.nodes))
        return [(ReissnerElementDamper(h=float(he), EA=self.EA, GA=self.GA, a_K=self.a_K),
                 self._element_locals(e, 0), self._element_locals(e, n))
                for e, he in enumerate(h)]

    def natural_scales(self, input_magnitudes: Mapping[str, float]) -> np.ndarray:
        """Rotations ``ANGLE_SCALE``, displacements ``ANGLE_SCALE * L``; velocities those times
        each DOF's frequency ``sqrt(K_ii / M_ii)`` of the stiffness about the straight state."""
        K = self.linear_stiffness()
        _, M = self._matrices
        omega = np.sqrt(K.diagonal() / M.diagonal())
        q = np.tile([ANGLE_SCALE * self.length, ANGLE_SCALE * self.length, ANGLE_SCALE], self.n_free_nodes)
        return np.concatenate([q * omega, q])

    def centreline(self, q: np.ndarray) -> np.ndarray:
        """Node positions ``(x, y)`` from nodal values ``q = [u_1, v_1, psi_1, ...]`` ``(..., 3N)``:
        ``(..., N + 1, 2)``, the clamp first."""
        q = np.asarray(q, float)
        zeta = np.asarray(self.nodes)
        x = np.concatenate([np.zeros(q.shape[:-1] + (1,)), zeta[1:] + q[..., 0::3]], axis=-1)
        y = np.concatenate([np.zeros(q.shape[:-1] + (1,)), q[..., 1::3]], axis=-1)
        return np.stack([x, y], axis=-1)
