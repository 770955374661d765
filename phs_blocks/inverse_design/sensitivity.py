"""Sensitivities of an equilibrium by implicit differentiation (the adjoint of its tangent).

At an equilibrium the unknowns ``z`` (every state but the velocities) satisfy ``F(z, p) = 0``:
the balance rows ``f(xt, u; p) = 0`` of the descriptor form and the path rows of the chambers'
top films. Those are not fixed by ``f = 0`` but by the loading path, ``dl_p = eta d(theta,
l_p) dtheta``; that relation is a scalar equation in each chamber's own angle, so along *any*
path ``l_p`` is the same function ``g(theta)`` of the angle it has reached: the equilibrium is a
function of the inputs, not of the path, and a change of the inputs moves ``l_p`` by
``eta d dtheta`` (neither zero, as if the film were held, nor free). Linearised,
``T dz = -dF/dp`` with ``T = [df_balance/dz; I - A S]``
(:class:`phs_blocks.simulate.equilibrium.EquilibriumEquations`), and for any function
``J(z, p)``

    dJ/dp = dJ/dp|_z - lambda^T dF/dp,      T^T lambda = (dJ/dz)^T,

one sparse LU of ``T`` serving every ``J`` and every ``p``. ``dF/dp`` is exact for the inputs
(they enter linearly, ``f = ... + G(x) u``: a column of ``G``) and, for parameters that change
block values (a stiffness, where a chamber sits), the central difference of the residual ``f``
at the fixed state, which costs two assemblies and no equilibrium solve
(:meth:`phs_blocks.inverse_design.problem.DesignProblem.parameter_derivatives`). Parameters that change
the top films' path relation (``eta``, ``L_v``, ``L_p``) are not differentiated this way.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

from ..core.errors import DesignError
from ..core.system import PortHamiltonianSystem
from ..simulate.equilibrium import EquilibriumEquations


class Linearisation:
    """The tangent of the equilibrium equations at ``(xt, u)``, factorised once.

    Parameters
    ----------
    equations : EquilibriumEquations
        Of the system the equilibrium belongs to.
    xt, u : ndarray
        The equilibrium (descriptor state, inputs in ``system.input_names`` order).
    """

    def __init__(self, equations: EquilibriumEquations, xt: np.ndarray, u: np.ndarray) -> None:
        self.equations = equations
        self.xt = np.asarray(xt, float)
        self.u = np.asarray(u, float)
        f, T = equations.tangent(self.xt, self.u)
        self.f = f
        self.matrix = T
        try:
            self._lu = spla.splu(T)
        except RuntimeError:
            raise DesignError("the equilibrium's tangent stiffness is singular (a buckling or snap-through "
                              "point): its sensitivities are not defined there", "equilibrium") from None

    @property
    def system(self) -> PortHamiltonianSystem:
        return self.equations.system

    @property
    def unknown(self) -> np.ndarray:
        return self.equations.unknown

    def residual_columns(self, df: np.ndarray) -> np.ndarray:
        """``dF/dp`` from ``df/dp`` over all rows of ``f`` ``(n, k)``: its balance rows, zeros on the
        path rows (in the tangent's row order)."""
        df = np.asarray(df, float).reshape(self.system.n_states, -1)
        return np.vstack([df[self.equations.balance], np.zeros((self.equations.path.size, df.shape[1]))])

    def input_columns(self) -> np.ndarray:
        """``df/du`` ``(n, m)``: the input matrix ``G(x)`` at the equilibrium (exact: ``f`` is linear
        in ``u``; at rest the momentum and descriptor forms share the state)."""
        return self.system.G(self.system.from_descriptor(self.xt))

    def adjoint(self, dJ_dz: np.ndarray) -> np.ndarray:
        """``lambda`` with ``T^T lambda = dJ/dz`` (one column per function ``J``)."""
        return self._lu.solve(np.asarray(dJ_dz, float), trans="T")

    def total(self, dJ_dz: np.ndarray, dJ_dp: np.ndarray, dF_dp: np.ndarray) -> np.ndarray:
        """``dJ/dp = dJ/dp|_z - lambda^T dF/dp`` for functions ``J`` (rows of ``dJ_dz (k, n_z)`` and
        ``dJ_dp (k, n_p)``) and parameters ``p`` (columns of ``dF_dp (n_z, n_p)``)."""
        dJ_dz = np.atleast_2d(dJ_dz)
        lam = self.adjoint(dJ_dz.T)
        return np.atleast_2d(dJ_dp) - lam.T @ dF_dp

    def state_derivative(self, dF_dp: np.ndarray) -> np.ndarray:
        """``dxt/dp`` ``(n, n_p)`` (zero on the velocities): the forward counterpart of :meth:`total`."""
        dz = -self._lu.solve(np.asarray(dF_dp, float))
        out = np.zeros((self.system.n_states, dz.shape[1]))
        out[self.unknown] = dz
        return out
