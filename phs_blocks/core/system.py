"""The assembled port-Hamiltonian system and its sparse descriptor form.

An assembled system is a compiled plan: constant sparse matrices plus a few batched nonlinear
kernels, reused at every evaluation. Two coordinate systems are offered:

* the **momentum form** ``x = [p; ...]`` of (1), used by the public API
  (:meth:`PortHamiltonianSystem.H`, ``grad_H``, ``J``, ``R``, ``G``, ``rhs``, ``jacobian``):
  ``x' = (J(x) - R) grad_H(x) + G(x) u``;
* the **descriptor form** ``xt = [v; ...]`` with velocities ``v = M^-1 p`` in place of the
  momenta, ``E xt' = (J - R) e(xt) + G u``, ``E = blockdiag(M, I)``. Everything in it is sparse
  (the momentum form's ``M^-1`` is dense), so the simulator works there
  (:meth:`PortHamiltonianSystem.evaluate`).

Both share ``J``, ``R``, ``G`` and the effort ``e = grad_H``; ``rhs(x) = f(xt(x))``.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace
from typing import Mapping, Sequence

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .block import Block

#: Systems up to this many states are evaluated with dense arrays.
DENSE_LIMIT = 100


@dataclass(frozen=True)
class EnergyGroup:
    """All blocks of one class with a nonlinear energy: one batched kernel call."""

    block_class: type[Block]
    params: SimpleNamespace
    local_index: np.ndarray  # (n_blocks, n_local) global state indices


@dataclass(frozen=True)
class PortGroup:
    """State-dependent ports of all blocks of one class."""

    block_class: type[Block]
    params: SimpleNamespace
    local_index: np.ndarray  # (n_blocks, n_local)
    own_index: np.ndarray  # (n_blocks, n_own)
    columns: dict[str, np.ndarray]  # port name -> (n_blocks,) port column, -1 where unused


@dataclass(frozen=True)
class ScaleSource:
    """What a block needs to report its natural scales."""

    block: Block
    states: slice
    port_inputs: dict[str, str]  # local port name -> system input name


@dataclass
class Evaluation:
    """Everything the simulator needs at one descriptor state.

    Attributes
    ----------
    e : effort (gradient of H), ``f`` : ``(J - R) e + G u``, ``H`` : energy,
    y : outputs conjugate to the inputs, ``p_supplied = y . u``, ``p_dissipated = e . R e``.
    With ``jacobian=True`` also ``df`` (sparse d f / d xt), ``dp_supplied`` and ``dp_dissipated``
    (dense gradients with respect to ``xt``).
    """

    e: np.ndarray
    f: np.ndarray
    H: float
    y: np.ndarray
    p_supplied: float
    p_dissipated: float
    df: sp.csr_matrix | None = None
    dp_supplied: np.ndarray | None = None
    dp_dissipated: np.ndarray | None = None


class PortHamiltonianSystem:
    """An assembled port-Hamiltonian system ``x' = (J(x) - R) grad_H(x) + G(x) u``.

    Built by :meth:`phs_blocks.Interconnection.assemble`; not meant to be constructed by hand.

    Attributes
    ----------
    n_states : int
    x0 : ndarray
        The rest state (momentum form).
    state_names, state_units, state_descriptions : list of str
        Global names ``"block.state"``.
    input_names, input_units : list of str
        Inputs ``u`` in the column order of ``G``.
    """

    def __init__(
        self,
        *,
        state_names: Sequence[str],
        state_units: Sequence[str],
        state_descriptions: Sequence[str],
        x_rest: np.ndarray,
        kinetic: np.ndarray,
        mass: sp.csr_matrix,
        stiffness: sp.csr_matrix,
        J: sp.csr_matrix,
        R: sp.csr_matrix,
        port_matrix: sp.csr_matrix,
        connection: sp.csr_matrix,
        input_map: sp.csr_matrix,
        input_names: Sequence[str],
        input_units: Sequence[str],
        energy_groups: Sequence[EnergyGroup],
        port_groups: Sequence[PortGroup],
        scale_sources: Sequence[ScaleSource],
        rate_pairs: np.ndarray,
        blocks: Mapping[str, slice],
    ) -> None:
        self.state_names = list(state_names)
        self.state_units = list(state_units)
        self.state_descriptions = list(state_descriptions)
        self.n_states = len(self.state_names)
        self.input_names = list(input_names)
        self.input_units = list(input_units)
        self.blocks = dict(blocks)
        self._index = {name: i for i, name in enumerate(self.state_names)}
        self._x_rest = np.asarray(x_rest, float)
        self._kinetic = np.asarray(kinetic, int)
        self._mass = mass.tocsc()
        self._stiffness = stiffness.tocsr()
        self._J = J.tocsr()
        self._R = R.tocsr()
        self._JR = (self._J - self._R).tocsr()
        self._ports = port_matrix.tocsr()  # constant port maps (n x n_ports)
        self._ports_T = self._ports.T.tocsr()
        self._connection = connection.tocsr()  # skew (n_ports x n_ports)
        self._input_map = input_map.tocsr()  # (n_ports x n_inputs)
        self._energy_groups = list(energy_groups)
        self._port_groups = list(port_groups)
        self._scale_sources = list(scale_sources)
        self._rate_pairs = np.asarray(rate_pairs, int).reshape(-1, 2)
        n = self.n_states
        diag = np.zeros(n)
        diag[self._kinetic] = 1.0
        self._kinetic_identity = sp.diags(diag).tocsr()
        E = sp.identity(n, format="lil")
        k = self._kinetic
        if k.size:
            E[np.ix_(k, k)] = self._mass.toarray()
        self.E = E.tocsr()
        self._mass_lu = None
        self._compile()

    def _compile(self) -> None:
        """Hot-path forms of the matrices and the state-dependent port plan."""
        #: Small systems evaluate faster with dense arrays; large ones stay sparse (linear cost).
        self.dense = self.n_states <= DENSE_LIMIT
        self._op_K = _Linear(self._stiffness, self.dense)
        # e -> [(J - R) e, R e, G_p^T e] in one product
        self._op_out = _Linear(sp.vstack([self._JR, self._R, self._ports_T]), self.dense)
        self._op_ports = _Linear(self._ports, self.dense)
        self._op_ports_T = _Linear(self._ports_T, self.dense)
        self._op_mass = _Linear(self._mass, self.dense)
        k = self._kinetic
        contiguous = k.size and np.array_equal(k, np.arange(k[0], k[0] + k.size))
        self._kinetic_index = slice(int(k[0]), int(k[0]) + k.size) if contiguous else k
        self._CT = self._connection.toarray().T
        if self.dense:
            self._de_dense = (self._stiffness + self._kinetic_identity).toarray()
            self._JR_dense = self._JR.toarray()
        self._B = self._input_map.toarray()
        self._unique = [
            np.unique(g.local_index).size == g.local_index.size for g in self._energy_groups
        ]
        self._dynamic = []
        for gi, group in enumerate(self._port_groups):
            for port, col in group.columns.items():
                used = np.flatnonzero(col >= 0)
                if used.size:
                    self._dynamic.append(
                        (gi, port, used, group.own_index[used], col[used], used.size == col.size)
                    )

    # -- pickling: the sparse LU factor is rebuilt lazily ----------------------------------
    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_mass_lu"] = None
        return state

    # -- coordinates -----------------------------------------------------------------------
    @property
    def x0(self) -> np.ndarray:
        """The rest state (momentum form; momenta are zero at rest)."""
        return self._x_rest.copy()

    def index(self, name: str) -> int:
        """Position of the state called ``name`` (``"beam.v[12]"``)."""
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f"no state named {name!r}") from None

    def _solve_mass(self, p: np.ndarray) -> np.ndarray:
        if self._mass_lu is None:
            self._mass_lu = spla.splu(self._mass)
        return self._mass_lu.solve(p)

    def to_descriptor(self, x: np.ndarray) -> np.ndarray:
        """Momentum-form state -> descriptor state (momenta replaced by velocities)."""
        xt = np.array(x, dtype=float)
        if self._kinetic.size:
            xt[self._kinetic] = self._solve_mass(xt[self._kinetic])
        return xt

    def from_descriptor(self, xt: np.ndarray) -> np.ndarray:
        """Descriptor state -> momentum-form state."""
        x = np.array(xt, dtype=float)
        if self._kinetic.size:
            x[..., self._kinetic] = xt[..., self._kinetic] @ self._mass.T
        return x

    # -- the public (momentum-form) API ---------------------------------------------------
    def H(self, x: np.ndarray) -> float:
        """Total Hamiltonian in J."""
        return self._effort(self.to_descriptor(x), hessian=False)[1]

    def grad_H(self, x: np.ndarray) -> np.ndarray:
        """Gradient of the Hamiltonian (the efforts)."""
        return self.effort(self.to_descriptor(x))

    def J(self, x: np.ndarray) -> sp.csr_matrix:
        """Skew-symmetric interconnection matrix at ``x`` (sparse)."""
        ports = self._port_matrix(self.to_descriptor(x))
        return (self._J + ports @ self._connection @ ports.T).tocsr()

    def R(self, x: np.ndarray | None = None) -> sp.csr_matrix:
        """Symmetric positive semidefinite dissipation matrix (constant, sparse)."""
        return self._R.copy()

    def G(self, x: np.ndarray) -> np.ndarray:
        """Input matrix ``(n, m)``, columns ordered as :attr:`input_names`."""
        return (self._port_matrix(self.to_descriptor(x)) @ self._input_map).toarray()

    def output(self, x: np.ndarray) -> np.ndarray:
        """Outputs ``y = G^T grad_H`` conjugate to the inputs."""
        return self.G(x).T @ self.grad_H(x)

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``(J - R) grad_H + G u`` in the momentum form."""
        return self.evaluate(self.to_descriptor(x), np.asarray(u, float)).f

    def jacobian(self, x: np.ndarray, u: np.ndarray) -> sp.csr_matrix:
        """Analytic ``d rhs / d x`` in the momentum form (sparse; dense in the momentum columns)."""
        df = sp.csc_matrix(self.evaluate(self.to_descriptor(x), np.asarray(u, float), jacobian=True).df)
        k = self._kinetic
        if not k.size:
            return df.tocsr()
        cols = df[:, k] @ sp.csc_matrix(self._solve_mass(np.eye(k.size)))
        out = df.tolil()
        out[:, k] = cols
        return out.tocsr()

    # -- the descriptor form ---------------------------------------------------------------
    def effort(self, xt: np.ndarray) -> np.ndarray:
        """Efforts ``e`` at a descriptor state."""
        return self._effort(xt, hessian=False)[0]

    def effort_and_energy(self, xt: np.ndarray) -> tuple[np.ndarray, float]:
        """Efforts and the Hamiltonian (J) at a descriptor state."""
        e, energy, _ = self._effort(xt, hessian=False)
        return e, energy

    def _effort(self, xt: np.ndarray, hessian: bool):
        """Efforts, energy and (optionally) the nonlinear Hessian blocks, for ``xt`` of shape
        ``(n,)`` or ``(k, n)``."""
        X = np.atleast_2d(xt)
        D = X - self._x_rest
        e = self._op_K(D)  # zero in the kinetic columns
        energy = 0.5 * np.einsum("ij,ij->i", D, e)
        if self._kinetic.size:
            k = self._kinetic_index
            V = X[:, k]
            e[:, k] = V
            energy += 0.5 * np.einsum("ij,ij->i", V, self._op_mass(V))
        hessians = []
        for group, unique in zip(self._energy_groups, self._unique):
            idx = group.local_index
            h, dh, d2h = group.block_class.energy_terms(group.params, X[:, idx], hessian)
            energy += h.sum(axis=-1)
            if unique:
                e[:, idx] += dh
            else:
                for row, d in zip(e, dh):
                    row += np.bincount(idx.ravel(), weights=d.ravel(), minlength=self.n_states)
            if hessian:
                hessians.append((idx, d2h[0]))
        if np.ndim(xt) == 1:
            return e[0], float(energy[0]), hessians
        return e, energy, hessians

    def _port_values(self, xt: np.ndarray, derivatives: bool = False) -> list[dict]:
        """State-dependent port maps of every port group: ``{port: (g, dg)}`` for ``xt (k, n)``."""
        X = np.atleast_2d(xt)
        return [
            group.block_class.port_terms(group.params, X[:, group.local_index], derivatives)
            for group in self._port_groups
        ]

    def _port_matrix(self, xt: np.ndarray, values: list[dict] | None = None) -> sp.csr_matrix:
        """All port maps (constant and state-dependent) as one sparse ``(n, n_ports)`` matrix."""
        values = self._port_values(xt) if values is None else values
        if not self._dynamic:
            return self._ports
        rows, cols, data = [], [], []
        for gi, port, used, own, col, _ in self._dynamic:
            rows.append(own.ravel())
            cols.append(np.repeat(col, own.shape[1]))
            g = values[gi][port][0]
            data.append((g[0] if g.ndim == 3 else g)[used].ravel())
        dynamic = sp.csr_matrix(
            (np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))), shape=self._ports.shape
        )
        return (self._ports + dynamic).tocsr()

    def observe(self, xt: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """Efforts ``e``, energy ``H`` and conjugate outputs ``y`` at one descriptor state.

        What an observer (an FMU's outputs) needs, without the rates: cheaper than
        :meth:`evaluate`. ``y = G(x)^T e`` does not depend on the inputs.
        """
        X = np.asarray(xt, float)[None]
        e, energy, _ = self._effort(X, hessian=False)
        y_ports = self._op_ports_T(e)
        values = self._port_values(X)
        for gi, port, used, own, col, all_used in self._dynamic:
            g = values[gi][port][0]
            y_ports[:, col] += ((g if all_used else g[:, used]) * e[:, own]).sum(axis=-1)
        return e[0], float(energy[0]), (y_ports @ self._B)[0]

    def evaluate(self, xt: np.ndarray, u: np.ndarray, jacobian: bool = False) -> Evaluation:
        """Evaluate the descriptor form ``E xt' = f(xt, u)``.

        Parameters
        ----------
        xt : ndarray (n,) or (k, n)
            Descriptor state(s) (velocities in place of momenta); ``k`` states are evaluated in
            one vectorised pass (the stages of an implicit step).
        u : ndarray (m,) or (k, m)
            Inputs, ordered as :attr:`input_names`.
        jacobian : bool
            Also return ``d f / d xt`` (dense for small systems, else sparse) and the gradients
            of the two powers. Only for a single state.
        """
        single = np.ndim(xt) == 1
        if jacobian and not single:
            raise ValueError("the Jacobian is evaluated at one state at a time")
        X = np.atleast_2d(xt)
        U = np.broadcast_to(np.asarray(u, float), (X.shape[0], self._B.shape[1]))
        e, energy, hessians = self._effort(X, hessian=jacobian)
        values = self._port_values(X, derivatives=jacobian)
        dynamic = []
        n = self.n_states
        out = self._op_out(e)
        f, Re, y_ports = out[:, :n], out[:, n:2 * n], out[:, 2 * n:]
        for gi, port, used, own, col, all_used in self._dynamic:
            g = values[gi][port][0]
            g = g if all_used else g[:, used]
            dynamic.append((g, own, col))
            y_ports[:, col] += (g * e[:, own]).sum(axis=-1)
        source = y_ports @ self._CT + U @ self._B.T
        f += self._op_ports(source)
        for g, own, col in dynamic:
            f[:, own] += g * source[:, col][..., None]
        y = y_ports @ self._B
        p_supplied = np.einsum("ij,ij->i", y, U)
        p_dissipated = np.einsum("ij,ij->i", e, Re)
        if single:
            ev = Evaluation(e=e[0], f=f[0], H=float(energy[0]), y=y[0], p_supplied=float(p_supplied[0]),
                            p_dissipated=float(p_dissipated[0]))
            if jacobian:
                first = [{port: (g[0], dg[0]) for port, (g, dg) in terms.items()} for terms in values]
                self._jacobian(ev, X[0], U[0], hessians, first, source[0], Re[0])
            return ev
        return Evaluation(e=e, f=f, H=energy, y=y, p_supplied=p_supplied, p_dissipated=p_dissipated)

    def _jacobian(self, out, xt, u, hessians, values, source, Re) -> None:
        """``d f / d xt`` and the power gradients at one state, from

        ``d e = K + I_kin + d2H_nl``, ``d y_p = G_p^T d e + e^T dg`` (modulation) and
        ``d f = (J - R) d e + G_p C d y_p + dg s`` with ``s = C y_p + B u``.
        """
        n = self.n_states
        rows, cols, data = [], [], []
        for idx, h in hessians:
            m = idx.shape[1]
            rows.append(np.repeat(idx, m, axis=1).ravel())
            cols.append(np.tile(idx, (1, m)).ravel())
            data.append(h.ravel())
        ex_r, ex_c, ex_d, mod_r, mod_c, mod_d = [], [], [], [], [], []
        for gi, port, used, own, col, _ in self._dynamic:
            dg = values[gi][port][1][used]
            loc = self._port_groups[gi].local_index[used]
            ex_r.append(np.repeat(col, loc.shape[1]))
            ex_c.append(loc.ravel())
            ex_d.append(np.einsum("io,iol->il", out.e[own], dg).ravel())
            mod_r.append(np.repeat(own, loc.shape[1], axis=1).ravel())
            mod_c.append(np.tile(loc, (1, own.shape[1])).ravel())
            mod_d.append((dg * source[col][:, None, None]).ravel())
        cat = np.concatenate
        ports = self._port_matrix(xt, values)
        if self.dense:
            de = self._de_dense.copy()
            if rows:
                np.add.at(de, (cat(rows), cat(cols)), cat(data))
            P = ports.toarray()
            dy = P.T @ de
            df = self._JR_dense @ de
            if ex_r:
                np.add.at(dy, (cat(ex_r), cat(ex_c)), cat(ex_d))
                np.add.at(df, (cat(mod_r), cat(mod_c)), cat(mod_d))
            df += P @ (self._CT.T @ dy)
        else:
            de = self._stiffness + self._kinetic_identity
            if rows:
                de = de + sp.csr_matrix((cat(data), (cat(rows), cat(cols))), shape=(n, n))
            de = de.tocsr()
            dy = ports.T @ de
            df = self._JR @ de
            if ex_r:
                dy = dy + sp.csr_matrix((cat(ex_d), (cat(ex_r), cat(ex_c))), shape=dy.shape)
                df = df + sp.csr_matrix((cat(mod_d), (cat(mod_r), cat(mod_c))), shape=(n, n))
            dy = dy.tocsr()
            df = (df + ports @ (self._connection @ dy)).tocsr()
        out.df = df
        out.dp_supplied = np.asarray(dy.T @ (self._B @ u)).ravel()
        out.dp_dissipated = np.asarray(2.0 * (de.T @ Re)).ravel()

    # -- tolerances ------------------------------------------------------------------------
    def state_scales(self, input_magnitudes: Mapping[str, float] | None = None) -> np.ndarray:
        """Natural magnitude of every descriptor state (velocities for momenta).

        ``input_magnitudes`` maps input names to the largest magnitude they reach in a run.
        """
        input_magnitudes = input_magnitudes or {}
        scales = np.ones(self.n_states)
        for source in self._scale_sources:
            magnitudes = {
                port: float(input_magnitudes[name])
                for port, name in source.port_inputs.items()
                if name in input_magnitudes
            }
            scales[source.states] = source.block.natural_scales(magnitudes)
        if self._rate_pairs.size:
            # velocity scale = displacement scale * local frequency of the assembled model
            kin, disp = self._rate_pairs.T
            where = {g: i for i, g in enumerate(self._kinetic)}
            m = self._mass.diagonal()[[where[i] for i in kin]]
            k = self._stiffness.diagonal()[disp]
            ok = (k > 0) & (m > 0)
            scales[kin[ok]] = scales[disp[ok]] * np.sqrt(k[ok] / m[ok])
        return scales

    def __repr__(self) -> str:
        return (
            f"<PortHamiltonianSystem: {self.n_states} states, {len(self.blocks)} blocks, "
            f"inputs {self.input_names}>"
        )


def describe_layout(system: PortHamiltonianSystem) -> str:
    """The state layout as text: index, name, unit, description."""
    width = max(len(n) for n in system.state_names)
    lines = [f"{'#':>4}  {'state':<{width}}  {'unit':<8}  description"]
    for i, (name, unit, text) in enumerate(
        zip(system.state_names, system.state_units, system.state_descriptions)
    ):
        lines.append(f"{i:>4}  {name:<{width}}  {unit:<8}  {text}")
    return "\n".join(lines)


class _Linear:
    """A constant matrix applied to a batch of row vectors: ``X (k, n) -> X @ A^T``."""

    def __init__(self, matrix: sp.spmatrix, dense: bool) -> None:
        self.dense = dense
        self.AT = matrix.toarray().T.copy() if dense else None
        self.A = None if dense else matrix.tocsr()

    def __call__(self, X: np.ndarray) -> np.ndarray:
        if self.dense:
            return X @ self.AT
        return np.asarray((self.A @ X.T).T)
