"""The strip's shape at equilibrium as a function of the state: positions and rotations of
material points, and their derivatives with respect to the state.

Between nodes the centreline is the cubic Hermite curve through the two nodes' positions with
the nodes' rotations as tangents, ``r(xi) = H1 r_a + H2 h t_a + H3 r_b + H4 h t_b``: exact at the
nodes, within the elements' own O(h^2) elsewhere, and for the linear beam (``x = s``,
``t = (1, psi)``) exactly its Hermite deflection. The rotation is interpolated linearly between
the nodes' (unwrapped) rotations.
"""

from __future__ import annotations

import numpy as np

from ..blocks import GeometricallyExactBeam
from ..core.system import PortHamiltonianSystem


class StripShape:
    """Where the material points ``s`` (m along the undeformed strip) of a beam scenario's
    system are, for any descriptor state.

    Parameters
    ----------
    nodes : array
        The mesh (m), clamp first.
    system : PortHamiltonianSystem
        The assembled scenario (its beam block is called ``beam``).
    exact : bool
        True for the geometrically exact strip (nodes carry ``u, v, psi``), False for the
        linear Euler-Bernoulli strip (``v, psi``; the centreline stays at ``x = s``).
    """

    def __init__(self, nodes: np.ndarray, system: PortHamiltonianSystem, exact: bool) -> None:
        self.nodes = np.asarray(nodes, float)
        self.exact = exact
        n = self.nodes.size - 1
        names = ("u", "v", "psi") if exact else ("v", "psi")
        self.dofs = {k: np.array([system.index(f"beam.{k}[{i}]") for i in range(1, n + 1)]) for k in names}
        self.n_states = system.n_states

    @classmethod
    def of(cls, scenario, system: PortHamiltonianSystem) -> "StripShape":
        """The shape of a beam scenario's assembled ``system``."""
        block = scenario.beam.block(scenario.chambers)
        return cls(np.asarray(block.nodes), system, isinstance(block, GeometricallyExactBeam))

    def _nodal(self, xt: np.ndarray):
        """Nodal positions ``(N+1, 2)`` and rotations ``(N+1,)``, the clamp first."""
        zero = np.zeros(1)
        v = np.concatenate([zero, xt[self.dofs["v"]]])
        psi = np.concatenate([zero, xt[self.dofs["psi"]]])
        x = self.nodes + (np.concatenate([zero, xt[self.dofs["u"]]]) if self.exact else 0.0)
        return np.stack([x, v], axis=-1), psi

    def centreline(self, xt: np.ndarray) -> np.ndarray:
        """Node positions ``(N+1, 2)`` (m)."""
        return self._nodal(np.asarray(xt, float))[0]

    def _where(self, s: np.ndarray):
        z = self.nodes
        el = np.clip(np.searchsorted(z, s, side="right") - 1, 0, z.size - 2)
        h = z[el + 1] - z[el]
        xi = (s - z[el]) / h
        basis = np.stack([1 - 3 * xi**2 + 2 * xi**3, xi - 2 * xi**2 + xi**3, 3 * xi**2 - 2 * xi**3,
                          -(xi**2) + xi**3], axis=-1)
        return el, h, xi, basis

    def _tangents(self, psi: np.ndarray):
        if self.exact:
            return np.stack([np.cos(psi), np.sin(psi)], -1), np.stack([-np.sin(psi), np.cos(psi)], -1)
        return np.stack([np.ones_like(psi), psi], -1), np.stack([np.zeros_like(psi), np.ones_like(psi)], -1)

    def at(self, xt: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions ``(k, 2)`` (m) and rotations ``(k,)`` (rad) of the material points ``s``."""
        xt = np.asarray(xt, float)
        s = np.atleast_1d(np.asarray(s, float))
        r, psi = self._nodal(xt)
        t, _ = self._tangents(psi)
        el, h, xi, H = self._where(s)
        a, b = el, el + 1
        P = (H[:, :1] * r[a] + (H[:, 1] * h)[:, None] * t[a] + H[:, 2:3] * r[b] + (H[:, 3] * h)[:, None] * t[b])
        return P, (1 - xi) * psi[a] + xi * psi[b]

    def derivative(self, xt: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``d position / d xt`` ``(k, 2, n)`` and ``d rotation / d xt`` ``(k, n)`` at the points ``s``."""
        xt = np.asarray(xt, float)
        s = np.atleast_1d(np.asarray(s, float))
        _, psi = self._nodal(xt)
        _, dt = self._tangents(psi)
        el, h, xi, H = self._where(s)
        k = s.size
        dP = np.zeros((k, 2, self.n_states))
        dpsi = np.zeros((k, self.n_states))
        rows = np.arange(k)
        for node, w_pos, w_tan, w_rot in ((el, H[:, 0], H[:, 1] * h, 1 - xi), (el + 1, H[:, 2], H[:, 3] * h, xi)):
            free = node >= 1  # the clamp's node carries no state
            i, nd = rows[free], node[free] - 1
            if self.exact:
                dP[i, 0, self.dofs["u"][nd]] += w_pos[free]
            dP[i, 1, self.dofs["v"][nd]] += w_pos[free]
            col = self.dofs["psi"][nd]
            dP[i, :, col] += w_tan[free][:, None] * dt[node[free]]
            dpsi[i, col] += w_rot[free]
        return dP, dpsi

    def carry(self, xt: np.ndarray, other: "StripShape") -> np.ndarray:
        """The state of ``other``'s mesh (same state layout) whose nodes take this shape's nodal
        values interpolated by cubic splines in ``s`` (twice differentiable, so the result is
        smooth in where ``other``'s nodes are); every other state as in ``xt``."""
        return self.carry_onto(xt, other, np.array(xt, float))

    def carry_onto(self, xt: np.ndarray, other: "StripShape", out: np.ndarray) -> np.ndarray:
        """:meth:`carry` into ``out`` (a state of ``other``'s system, any node count): its beam
        values set, the rest left as they are."""
        from scipy.interpolate import CubicSpline

        xt = np.asarray(xt, float)
        for name, dofs in self.dofs.items():
            spline = CubicSpline(self.nodes, np.concatenate([[0.0], xt[dofs]]))
            out[other.dofs[name]] = spline(other.nodes[1:])
        return out
