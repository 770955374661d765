"""A geometrically exact planar beam (co-rotational Euler-Bernoulli) as a port-Hamiltonian block.

Clamped at ``zeta = 0``, free at ``zeta = L``; arbitrarily large rotations. Each node carries the
displacements ``u`` (along the undeformed axis) and ``v`` (vertical) of the centreline and the
rotation ``psi`` of the cross-section, so the free end sits at ``(L + u_N, v_N)`` with angle
``psi_N``. Each element of length ``h`` between nodes ``a`` and ``b`` moves as a rigid chord of
length ``l`` and angle ``beta`` plus a small deformation in the chord's frame:

    l = |r_b - r_a|,   theta_a = psi_a - beta,   theta_b = psi_b - beta,   (beta the chord's angle)
    energy = EA/(2h) (l - h)^2 + (2 EI / h) (theta_a^2 + theta_a theta_b + theta_b^2),

the Hermite cubic element in the co-rotated frame (the axial bar is a penalty for the strip's
inextensibility: see ``axial_penalty``). The energy depends only on the chord's
length and the rotations relative to it, so it is exact under rigid motions of any size, and for
small motion it *is* the linear Hermite element (plus a stiff axial bar): the strip reduces to
:class:`~phs_blocks.blocks.EulerBernoulliBeam` on the same mesh. The elements' energies are
nonlinear parts, evaluated in one batched kernel. The kinetic energy has a constant mass: the
chord-interpolated translations (``rho A h/6 [[2, 1], [1, 2]]``) and the rotary inertia
``rho I`` (the Hermite mass of the linear beam is not invariant under large rotations; the two
differ at O(h^2)).

Damping is Rayleigh's ``D = a_M M + a_K K`` with ``a_K`` acting on the rates of the chord-frame
bending deformations (Kelvin-Voigt): ``R = a_M M + a_K sum_e B_e^T K_e B_e``, ``B_e`` the
derivative of ``(theta_a, theta_b)``; a rigid rotation is not damped, and for small motion ``R``
is exactly the linear beam's ``a_M M + a_K K`` (whose ``K`` has no axial part); the axial
penalty bar is damped critically (see :class:`CorotationalDamper`). That part of ``R`` depends
on the state. Each element also has a mode of its own, its end rotations ringing against its
chord on the rotary inertia, at ``sqrt(12 E / rho) / h`` (12.7 kHz for 5 mm elements): a mode of
the discretisation, not of the strip. The bending damping is at least the one that gives it a
damping ratio of 0.1 (``a_K >= 0.2 / omega``, see :meth:`GeometricallyExactBeam.bending_damping`);
a smaller ``a_K`` (the default 0) is raised to that, with a :class:`DampingWarning`, instead of
leaving an integrator to follow a mesh-dependent kilohertz ringing for the whole run.

Ports at every free node ``k``: ``force[k]`` (a dead vertical force, the vertical velocity
out), ``force_x[k]`` (horizontal), ``torque[k]`` and ``couple[k]`` (two torque ports, angular
velocity out); the names of :class:`~phs_blocks.blocks.EulerBernoulliBeam` where the two share a
meaning.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import cached_property
from types import SimpleNamespace
from typing import Mapping

import numpy as np
import scipy.sparse as sp

from ..core.block import Block, Port, State, check_parameters
from ..core.errors import DampingWarning
from .beam import ANGLE_SCALE, check_nodes
from ..core.plan import CompiledKernel
from ..core.values import BlockValues, csr_keys, positions, scalar_remake

# Local variables of an element: (u_a, v_a, psi_a, u_b, v_b, psi_b); the root element (node a
# clamped) has (u_b, v_b, psi_b). z = (dx, dy, psi_a, psi_b), dx = h + u_b - u_a, dy = v_b - v_a.
_T6 = np.array([[-1.0, 0, 0, 1, 0, 0], [0, -1, 0, 0, 1, 0], [0, 0, 1, 0, 0, 0], [0, 0, 0, 0, 0, 1]])
_T3 = _T6[:, 3:]


def _unpack(w):
    if w.shape[-1] == 6:
        return tuple(w[..., i] for i in range(6))
    zero = np.zeros(w.shape[:-1])
    return zero, zero, zero, w[..., 0], w[..., 1], w[..., 2]


def chord_jets(p, w, second: bool):
    """``(l, theta_a, theta_b)``, their gradients ``g (..., 3, n_local)`` over the local
    variables and (with ``second``) Hessians ``H (..., 3, n_local, n_local)``."""
    h = p.h
    ua, va, pa, ub, vb, pb = _unpack(w)
    dx, dy = h + ub - ua, vb - va
    l2 = dx * dx + dy * dy
    l = np.sqrt(l2)
    # the rotations relative to the chord: only the chord's small angle phi to the mean director
    # is taken modulo 2 pi, so psi_b - psi_a = theta_b - theta_a counts whole turns
    pm = 0.5 * (pa + pb)
    phi = np.arctan2(-np.sin(pm) * dx + np.cos(pm) * dy, np.cos(pm) * dx + np.sin(pm) * dy)
    ta, tb = 0.5 * (pa - pb) - phi, 0.5 * (pb - pa) - phi
    bx, by = -dy / l2, dx / l2  # d beta / d(dx, dy)
    zero, one = np.zeros_like(l), np.ones_like(l)
    gz = np.stack([np.stack([dx / l, dy / l, zero, zero], -1),
                   np.stack([-bx, -by, one, zero], -1),
                   np.stack([-bx, -by, zero, one], -1)], axis=-2)  # (..., 3, 4)
    T = _T6 if w.shape[-1] == 6 else _T3
    g = gz @ T
    if not second:
        return l, ta, tb, g, None
    l3, l4 = l2 * l, l2 * l2
    Hl = np.stack([np.stack([dy * dy / l3, -dx * dy / l3], -1), np.stack([-dx * dy / l3, dx * dx / l3], -1)], -2)
    Hb = np.stack([np.stack([2 * dx * dy / l4, (dy * dy - dx * dx) / l4], -1),
                   np.stack([(dy * dy - dx * dx) / l4, -2 * dx * dy / l4], -1)], -2)
    Hz = np.zeros(l.shape + (3, 4, 4))
    Hz[..., 0, :2, :2] = Hl
    Hz[..., 1, :2, :2] = -Hb
    Hz[..., 2, :2, :2] = -Hb
    return l, ta, tb, g, T.T @ Hz @ T


def _local_stiffness(p):
    """``diag(EA/h, 2 EI/h [[2, 1], [1, 2]])`` over ``(l, theta_a, theta_b)``, (..., 3, 3)."""
    ka, kb = p.EA / p.h, 2 * p.EI / p.h
    K = np.zeros(np.shape(ka) + (3, 3))
    K[..., 0, 0] = ka
    K[..., 1, 1] = K[..., 2, 2] = 2 * kb
    K[..., 1, 2] = K[..., 2, 1] = kb
    return K


def _span(low: float, high: float, spec: str) -> str:
    return f"{low:{spec}}" if f"{low:{spec}}" == f"{high:{spec}}" else f"{low:{spec}} to {high:{spec}}"


#: The damping ratio an element's rotation mode gets at least (GeometricallyExactBeam.bending_damping).
ROTATION_DAMPING_RATIO = 0.1


@dataclass(frozen=True)
class CorotationalElement(Block):
    """The strain energy of one element in its chord's frame (an energy part)."""

    h: float
    EA: float
    EI: float

    nonlinear_energy = True

    def states(self) -> tuple[State, ...]:
        return ()

    @classmethod
    def energy_terms(cls, p: SimpleNamespace, w: np.ndarray, hessian: bool):
        l, ta, tb, g, H = chord_jets(p, w, hessian)
        K = _local_stiffness(p)
        d = np.stack([l - p.h, ta, tb], axis=-1)  # the local deformations, zero at rest
        Kd = np.einsum("...ij,...j->...i", K, d)
        energy = 0.5 * np.einsum("...i,...i->...", d, Kd)
        grad = np.einsum("...i,...il->...l", Kd, g)
        hess = None
        if hessian:
            hess = np.einsum("...ik,...ij,...jl->...kl", g, K, g) + np.einsum("...i,...ikl->...kl", Kd, H)
        return energy, grad, hess

    @classmethod
    def compiled_kernel(cls):
        return CompiledKernel(energy="corotational_energy", parameters=("h", "EA", "EI"))


@dataclass(frozen=True)
class CorotationalDamper(Block):
    """Kelvin-Voigt damping of one element's chord-frame deformation rates (a dissipation part):
    ``R = B^T diag(c_axial, a_K K_bending) B``, ``B`` the gradient of ``(l, theta_a, theta_b)``.

    The axial bar is a stiff penalty for the strip's inextensibility (the linear beam has no
    axial motion at all). It is damped critically element by element, ``c_axial = 2 sqrt(EA rho
    A)``, which stops the ringing of its element-scale modes (some 5e3 rad/s for 5 mm elements of
    the paper's strip, which an error-controlled integrator would otherwise resolve; the chain's
    lowest axial modes, at ``pi / (2 L) sqrt(EA / (rho A))``, keep a damping ratio of about
    ``pi h / (2 L)``: 174 rad/s and 0.065 on 24 elements), rather than with ``a_K EA/h``: a damper of about 1e3 N s/m that couples to the transverse
    motion as soon as a chord turns and makes the Newton iterations of implicit steps contract
    slowly. The axial rates of a real motion are tiny, so it dissipates next to nothing."""

    h: float
    EA: float
    EI: float
    a_K: float
    c_axial: float

    def states(self) -> tuple[State, ...]:
        return ()

    @classmethod
    def dissipation_terms(cls, p: SimpleNamespace, w: np.ndarray, derivatives: bool):
        l, ta, tb, g, H = chord_jets(p, w, derivatives)
        K = p.a_K[..., None, None] * _local_stiffness(p)
        K[..., 0, 0] = p.c_axial  # the axial bar critically damped (see the class docstring)
        KB = np.einsum("...ij,...jl->...il", K, g)
        R = np.einsum("...ik,...il->...kl", g, KB)
        if not derivatives:
            return R, None
        # dR_kl/dw_m = H_ikm (K B)_il + (K B)_ik H_ilm
        dR = np.einsum("...ikm,...il->...klm", H, KB) + np.einsum("...ik,...ilm->...klm", KB, H)
        return R, dR

    @classmethod
    def compiled_kernel(cls):
        return CompiledKernel(dissipation="corotational_damping", parameters=("h", "EA", "EI", "a_K", "c_axial"))


def _geometric(b) -> BlockValues:
    nodes = np.asarray(b.nodes, float)
    h = np.diff(nodes)
    n_el = h.size
    n = 3 * n_el
    rows, cols = csr_keys(b._mass)
    contributions = []
    for e in range(n_el):
        for dof in range(3):
            idx = [3 * (e - 1) + dof, 3 * e + dof]
            for i in range(2):
                for j in range(2):
                    if idx[i] >= 0 and idx[j] >= 0:
                        p = int(positions(rows, cols, (n, n), [idx[i]], [idx[j]])[0])
                        contributions.append((p, 0 if dof < 2 else 1, e, 0 if i == j else 1))
    h2 = [he ** 2 for he in np.diff(np.asarray(b.nodes))]
    diag = positions(rows, cols, (n, n), np.arange(n), np.arange(n))
    L = b.length
    q = np.tile([ANGLE_SCALE * L, ANGLE_SCALE * L, ANGLE_SCALE], b.n_free_nodes)
    geom = np.concatenate([[n_el, rows.size], np.column_stack([h, h2]).ravel(), [len(contributions)],
                           np.array(contributions, float).ravel(), diag, q])
    slots = ([("M", r, c) for r, c in zip(rows, cols)] + [("R", r, c) for r, c in zip(rows, cols)] +
             [("energy", e, k) for e in range(n_el) for k in range(3)] +
             [("dissipation", e, k) for e in range(n_el) for k in range(5)])
    names = ["E", "I", "rho", "A", "a_M", "a_K", "axial_penalty"]
    return BlockValues("GeometricallyExactBeam", names, np.array([getattr(b, k) for k in names], float), geom,
                       slots, scalar_remake(names),
                       kernel_columns={"energy": ("h", "EA", "EI"), "dissipation": ("h", "EA", "EI", "a_K", "c_axial")})


@dataclass(frozen=True)
class GeometricallyExactBeam(Block):
    """Clamped-free planar co-rotational strip on any sorted node list (SI units).

    Parameters
    ----------
    nodes : tuple of float
        Node positions in m along the undeformed strip, strictly increasing, from 0 to its length.
    E, I, rho, A : float
        Young's modulus (Pa), second moment of area (m^4), density (kg/m^3), cross-section (m^2).
    a_M, a_K : float
        Rayleigh damping (1/s, s), in the deformation-rate form (see the module docstring). An
        element's bending damping is at least ``0.2 / rotation_frequency(h)`` (2.5e-6 s for 5 mm
        elements), which ends the ringing of its rotation mode: see :meth:`bending_damping`.
    axial_penalty : float
        The strip is inextensible; an element's axial bar has the stiffness
        ``min(EA, axial_penalty EI / h^2)``: the physical ``EA`` of a thin strip (about 4e6
        ``EI / L^2`` here) would make the Newton iterations of implicit steps contract slowly as
        chords turn, while this bound keeps the extension at O(h^2), the discretisation's order.
    """

    nodes: tuple[float, ...]
    E: float
    I: float
    rho: float
    A: float
    a_M: float = 0.0
    a_K: float = 0.0
    axial_penalty: float = 100.0

    #: the C formulas of this class's values (engine/blocks_linear.c)
    value_formulas = _geometric

    def __post_init__(self) -> None:
        object.__setattr__(self, "nodes", check_nodes(self))
        check_parameters(self, positive=("E", "I", "rho", "A", "axial_penalty"), nonnegative=("a_M", "a_K"))
        h = np.diff(np.asarray(self.nodes))
        floor = 2 * ROTATION_DAMPING_RATIO / self.rotation_frequency(h)
        if np.any(self.a_K < floor):
            omega_1 = (1.8751 / self.length) ** 2 * np.sqrt(self.E * self.I / (self.rho * self.A))  # first mode
            khz = self.rotation_frequency(np.array([h.max(), h.min()])) / (2e3 * np.pi)
            warnings.warn(
                f"GeometricallyExactBeam: a_K = {self.a_K:.3g} s would leave its elements' rotation modes "
                f"undamped (each element's end rotations ringing against its chord on the rotary inertia, "
                f"{_span(float(khz[0]), float(khz[1]), '.3g')} kHz on this mesh: modes of the discretisation, not of the strip, which an "
                "integrator would have to follow step by step for the whole run). The bending damping is raised "
                f"to {_span(floor.min(), floor.max(), '.2g')} s where a_K is smaller: a damping ratio of "
                f"{ROTATION_DAMPING_RATIO:g} for those modes, {floor.max() * omega_1 / 2:.0e} for the first bending "
                "mode. The strip's bending modes stay nearly undamped, and a step load rings them for the whole "
                "run; give a_K (the paper's 2.28e-2 s) for a damped strip.",
                DampingWarning, stacklevel=3)

    # -- geometry ---------------------------------------------------------------------------
    def rotation_frequency(self, he):
        """The angular frequency (rad/s) of an element's rotation mode: its end rotations
        against its chord, the rotary inertia ``rho I h / 6 [[2, 1], [1, 2]]`` on the bending
        stiffness ``2 E I / h [[2, 1], [1, 2]]`` (the chord hardly moves: its inertia ``rho A h^3``
        is ``A h^2 / I`` times the rotary one, 7500 for the paper's strip on 5 mm elements), so
        ``sqrt(12 E / rho) / h`` whatever ``I``. It grows without bound as the mesh is refined: a
        mode of the discretisation, not of the strip."""
        return np.sqrt(12.0 * self.E / self.rho) / np.asarray(he, dtype=float)

    def bending_damping(self, he: float) -> float:
        """The Kelvin-Voigt coefficient (s) on an element's chord-frame bending rates: ``a_K``,
        but at least ``2 zeta / rotation_frequency(he)`` with ``zeta = ROTATION_DAMPING_RATIO``
        (0.1), so that the element's rotation mode stops ringing within a few periods. The floor
        gives the strip's own bending modes a damping ratio of ``zeta omega / omega_rot`` (5e-6
        for the first mode of the paper's strip on its mesh, at most 0.003 for the highest
        bending mode that mesh has), and it vanishes as the mesh is refined. A larger ``zeta``
        would damp those highest bending modes visibly within a run (critical damping moves the
        tip of an undamped strip under a tip-moment step by 2.7e-3 L within 0.5 s on the paper's
        mesh, this floor by 8e-4 L), a smaller one would let the rotation modes ring longer."""
        return float(max(self.a_K, 2 * ROTATION_DAMPING_RATIO / self.rotation_frequency(he)))

    @property
    def length(self) -> float:
        return self.nodes[-1]

    @property
    def n_free_nodes(self) -> int:
        return len(self.nodes) - 1

    @property
    def n_dofs(self) -> int:
        return 3 * self.n_free_nodes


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
    def _mass(self) -> sp.csr_matrix:
        """The constant mass over ``[u_1, v_1, psi_1, ..., psi_N]``: chord-interpolated
        translations and the rotary inertia."""
        h = np.diff(np.asarray(self.nodes))
        n = self.n_dofs
        rows, cols, vals = [], [], []
        link = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6
        for e, he in enumerate(h):
            for dof, density in enumerate((self.rho * self.A, self.rho * self.A, self.rho * self.I)):
                idx = [3 * (e - 1) + dof, 3 * e + dof]
                for i in range(2):
                    for j in range(2):
                        if idx[i] >= 0 and idx[j] >= 0:
                            rows.append(idx[i])
                            cols.append(idx[j])
                            vals.append(density * he * link[i, j])
        return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))

    def axial_stiffness(self, he: float) -> float:
        """``EA`` of an element's axial bar, N (see ``axial_penalty``)."""
        return float(min(self.E * self.A, self.axial_penalty * self.E * self.I / he ** 2))

    def _element(self, he: float) -> CorotationalElement:
        return CorotationalElement(h=float(he), EA=self.axial_stiffness(he), EI=self.E * self.I)

    def linear_stiffness(self) -> sp.csr_matrix:
        """The stiffness about the straight state (the linear Hermite beam plus axial bars)."""
        n = self.n_dofs
        rows, cols, vals = [], [], []
        for e, he in enumerate(np.diff(np.asarray(self.nodes))):
            local = self._element_locals(e, 0)
            part = self._element(he)
            H = CorotationalElement.energy_terms(CorotationalElement.stack([part]),
                                                 np.zeros((1, len(local))), True)[2][0]
            for i, gi in enumerate(local):
                for j, gj in enumerate(local):
                    rows.append(gi)
                    cols.append(gj)
                    vals.append(H[i, j])
        return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))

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
            out.append(Port(f"couple[{k}]", ("torque", "N m"), ("angular velocity", "rad/s"), "effort",
                            description=f"a second torque at node {k} (where a chamber coupled across "
                                        "its footprint ends)"))
        return tuple(out)

    def mass_matrix(self) -> sp.csr_matrix:
        return self._mass

    def structure(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        n = self.n_dofs
        I = sp.identity(n)
        J = sp.bmat([[None, -I], [I, None]]).tocsr()
        R = sp.block_diag([self.a_M * self._mass, sp.csr_matrix((n, n))]).tocsr()
        return J, R

    def port_vector(self, port: str) -> np.ndarray:
        kind, k = port.rstrip("]").split("[")
        g = np.zeros(2 * self.n_dofs)
        g[3 * (int(k) - 1) + {"force_x": 0, "force": 1, "torque": 2, "couple": 2}[kind]] = 1.0
        return g

    def _element_locals(self, e: int, offset: int) -> list[int]:
        """Own-state indices of element ``e``'s variables (``offset``: 0 momenta, n_dofs positions)."""
        b = [offset + 3 * e + i for i in range(3)]
        return b if e == 0 else [offset + 3 * (e - 1) + i for i in range(3)] + b

    def energy_parts(self):
        n = self.n_dofs
        return [(self._element(he), self._element_locals(e, n)) for e, he in enumerate(np.diff(np.asarray(self.nodes)))]

    def dissipation_parts(self):
        n = self.n_dofs
        parts = []
        for e, he in enumerate(np.diff(np.asarray(self.nodes))):
            EA = self.axial_stiffness(he)
            damper = CorotationalDamper(h=float(he), EA=EA, EI=self.E * self.I, a_K=self.bending_damping(he),
                                        c_axial=float(2 * np.sqrt(EA * self.rho * self.A)))
            parts.append((damper, self._element_locals(e, 0), self._element_locals(e, n)))
        return parts

    def natural_scales(self, input_magnitudes: Mapping[str, float]) -> np.ndarray:
        """Rotations ``ANGLE_SCALE``, displacements ``ANGLE_SCALE * L``; velocities those times
        each DOF's frequency ``sqrt(K_ii / M_ii)`` of the stiffness about the straight state."""
        omega = np.sqrt(self.linear_stiffness().diagonal() / self._mass.diagonal())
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
