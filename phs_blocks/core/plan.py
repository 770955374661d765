"""The evaluation plan: an assembled port-Hamiltonian system as frozen data.

Assembly (:func:`phs_blocks.interconnect.assemble`) ends in one :class:`EvaluationPlan`: the
constant sparse parts (stiffness ``K``, mass ``M``, ``J``, ``R``, the constant port maps, the
connection ``C`` and the input map ``B``), the state layout, one group per nonlinear block class
(indices and parameter arrays) and the *Jacobian program*: the sparsity patterns of every
intermediate of

    de = K + I_kin + d2H_nl,      dy = P^T de + e^T dP,      df = (J - R) de + P C dy + dP s

with, for every product of two state-dependent factors, the list of triplets ``(a, b, c)`` that
says ``out[c] += left[a] * right[b]``. The Jacobian is written once, here; the C engine
(:mod:`phs_blocks.engine`) executes it.

State-dependent dissipation (:class:`DissipationGroup`, a beam's strain-rate damping) adds
``-R(w) e`` on the kinetic rows it damps, ``-R`` and ``-(dR/dw) e`` to ``df``.

``P`` is the port matrix (states x ports in use): constant columns of linear ports plus the
state-dependent entries ``g`` of modulated ports (``dP`` their derivatives); ``s = C y_p + B u``
is what the ports receive.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
import scipy.sparse as sp

from .block import Block

#: Systems up to this many states are evaluated with dense arrays on the numpy path.
DENSE_LIMIT = 100


@dataclass(frozen=True)
class Pattern:
    """Coordinates of the stored values of a sparse ``shape`` matrix, sorted row by row."""

    shape: tuple[int, int]
    rows: np.ndarray
    cols: np.ndarray

    @classmethod
    def of(cls, shape: tuple[int, int], *coordinates: tuple[np.ndarray, np.ndarray]) -> "Pattern":
        """The union of several coordinate lists (duplicates merged)."""
        r = np.concatenate([np.asarray(c[0], np.int64).ravel() for c in coordinates] or [np.zeros(0, np.int64)])
        c = np.concatenate([np.asarray(c[1], np.int64).ravel() for c in coordinates] or [np.zeros(0, np.int64)])
        keys = np.unique(r * shape[1] + c)
        return cls((int(shape[0]), int(shape[1])), keys // shape[1], keys % shape[1])

    @property
    def nnz(self) -> int:
        return int(self.rows.size)

    @property
    def indptr(self) -> np.ndarray:
        return np.searchsorted(self.rows, np.arange(self.shape[0] + 1)).astype(np.int64)

    def find(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Positions of entries ``(rows, cols)`` (all must be stored)."""
        keys = self.rows * self.shape[1] + self.cols
        want = np.asarray(rows, np.int64) * self.shape[1] + np.asarray(cols, np.int64)
        pos = np.searchsorted(keys, want)
        if want.size and (pos.max(initial=0) >= keys.size or np.any(keys[np.minimum(pos, keys.size - 1)] != want)):
            raise ValueError("entry outside the pattern")
        return pos

    def values_of(self, matrix: sp.spmatrix) -> np.ndarray:
        """A sparse matrix's values on this pattern (its entries must lie inside it)."""
        coo = sp.coo_matrix(matrix)
        out = np.zeros(self.nnz)
        if coo.nnz:
            np.add.at(out, self.find(coo.row, coo.col), coo.data)
        return out

    def to_matrix(self, values: np.ndarray, dense: bool):
        """Values on this pattern as a dense array or a CSR matrix."""
        if dense:
            out = np.zeros(self.shape)
            np.add.at(out, (self.rows, self.cols), values)
            return out
        return sp.csr_matrix((values, (self.rows, self.cols)), shape=self.shape)


def summed_csr(rows: np.ndarray, cols: np.ndarray, values: np.ndarray, shape: tuple[int, int]) -> sp.csr_matrix:
    """The CSR matrix of triplets, duplicates summed left to right in the order given,
    ``((0 + v_0) + v_1) + ...``: one defined order of the sums (scipy's does not fix it for
    three or more terms), which the C engine's value programs follow when it recomputes an
    assembled matrix from its blocks' parameters (engine/values.c)."""
    rows = np.asarray(rows, np.int64).ravel()
    cols = np.asarray(cols, np.int64).ravel()
    values = np.asarray(values, float).ravel()
    key = rows * shape[1] + cols
    order = np.argsort(key, kind="stable")
    key, values = key[order], values[order]
    first = np.ones(key.size, dtype=bool)
    first[1:] = key[1:] != key[:-1]
    group = np.cumsum(first) - 1
    start = np.flatnonzero(first)
    rank = np.arange(key.size) - start[group]
    data = np.zeros(start.size)
    for k in range(int(rank.max(initial=-1)) + 1):
        at = rank == k
        data[group[at]] += values[at]
    unique = key[first]
    indptr = np.searchsorted(unique // shape[1], np.arange(shape[0] + 1)).astype(np.int64)
    return sp.csr_matrix((data, (unique % shape[1]).astype(np.int64), indptr), shape=shape)


@dataclass(frozen=True)
class Triplets:
    """``out[c] += coef * left[a] * right[b]`` (``left`` or ``right`` absent for constant factors)."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    coef: np.ndarray | None = None

    @property
    def size(self) -> int:
        return int(self.c.size)


def product(left: Pattern, right: Pattern) -> tuple[Pattern, np.ndarray, np.ndarray, np.ndarray]:
    """Pattern of ``left @ right`` and the triplets ``(a, b, c)`` of the product."""
    start = np.searchsorted(right.rows, np.arange(right.shape[0] + 1))
    count = start[left.cols + 1] - start[left.cols]
    a = np.repeat(np.arange(left.nnz), count)
    first = np.repeat(start[left.cols], count)
    offset = np.arange(a.size) - np.repeat(np.cumsum(count) - count, count)
    b = first + offset
    out = Pattern.of((left.shape[0], right.shape[1]), (left.rows[a], right.cols[b]))
    return out, a, b, out.find(left.rows[a], right.cols[b])


def transpose(p: Pattern) -> tuple[Pattern, np.ndarray]:
    """Pattern of the transpose and, per transposed entry, the position of the original."""
    t = Pattern.of((p.shape[1], p.shape[0]), (p.cols, p.rows))
    return t, p.find(t.cols, t.rows)


@dataclass(frozen=True)
class CompiledKernel:
    """The C engine's kernels of a block class's nonlinear hooks.

    ``energy``, ``ports`` and ``dissipation`` name builtin kernels of the engine
    (``phs_blocks/engine/kernels.c``: ``"chamber_energy"``, ``"corotational_damping"``, ...);
    ``parameters`` are the names, in order, of the parameter columns they read from the block
    class's :meth:`~phs_blocks.core.block.Block.stack`. A hook without a kernel is called back
    in Python.
    """

    energy: str | None = None
    ports: str | None = None
    parameters: tuple[str, ...] = ()
    dissipation: str | None = None


@dataclass(frozen=True)
class EnergyGroup:
    """All blocks of one class with a nonlinear energy: one batched kernel call.

    ``hessian_at`` (n_blocks, n_local, n_local): positions of the Hessian entries in ``de``.
    """

    block_class: type[Block]
    params: SimpleNamespace
    local_index: np.ndarray
    hessian_at: np.ndarray
    unique: bool


@dataclass(frozen=True)
class DynamicPort:
    """One state-dependent port of a port group, for the blocks that use it.

    ``used``: which blocks of the group have the port connected; ``column``: its port column;
    ``g_at`` (n_used, n_own) positions in ``P``; ``dy_at`` (n_used, n_local) in ``dy``;
    ``ds_at`` (n_used, n_own, n_local) in ``df`` (the ``dP s`` term).
    """

    name: str
    slot: int
    used: np.ndarray
    column: np.ndarray
    own: np.ndarray
    g_at: np.ndarray
    dy_at: np.ndarray
    ds_at: np.ndarray
    all_used: bool


@dataclass(frozen=True)
class PortGroup:
    """State-dependent ports of all blocks of one class. ``ports`` lists the class's dynamic
    ports in the order of its kernel (``slot``), each with the blocks that use it."""

    block_class: type[Block]
    params: SimpleNamespace
    local_index: np.ndarray
    own_index: np.ndarray
    port_names: tuple[str, ...]
    ports: tuple[DynamicPort, ...]


@dataclass(frozen=True)
class DissipationGroup:
    """State-dependent dissipation parts of one class: ``f[acted] -= R(w) e[acted]``.

    ``acted`` (n_parts, n_acted): global indices of the kinetic states the parts damp;
    ``local_index`` (n_parts, n_local): the variables ``w`` that ``R`` depends on;
    ``R_at`` (n_parts, n_acted, n_acted) and ``dR_at`` (n_parts, n_acted, n_local): positions in ``df``.
    """

    block_class: type[Block]
    params: SimpleNamespace
    acted: np.ndarray
    local_index: np.ndarray
    R_at: np.ndarray
    dR_at: np.ndarray


@dataclass(frozen=True)
class JacobianProgram:
    """Patterns and triplets of ``de``, ``dy``, ``C dy`` and ``df`` (see the module docstring)."""

    de: Pattern
    de_constant: np.ndarray  # K + I_kin on de
    dy: Pattern
    p_de: Triplets  # dy += P^T de: a in P, b in de
    cdy: Pattern
    c_dy: Triplets  # cdy += C dy: coef, b in dy
    df: Pattern
    df_constant: np.ndarray  # (J - R)(K + I_kin) on df
    jr_hessian: Triplets  # df += (J - R) d2H: coef, b in de
    p_cdy: Triplets  # df += P (C dy): a in P, b in cdy
    de_T_at: np.ndarray  # for each entry of de, its column (for de^T v)
    # df_constant = (J - R)(K + I_kin) as products ``df[c] += JR[a] de_constant[b]`` (a in JR's
    # values, in the order scipy's product sums them): how the C engine recomputes it
    df_product: Triplets | None = None


@dataclass(frozen=True)
class EvaluationPlan:
    """An assembled system as data; evaluation is functions over it.

    Attributes
    ----------
    n : int
        Number of states (descriptor form: velocities in place of momenta).
    x_rest : (n,) rest state; ``kinetic`` : indices of the velocity states.
    mass : (n_kin, n_kin) CSR mass matrix; ``E`` : (n, n) CSR descriptor matrix ``blockdiag(M, I)``.
    K, J, R, JR : (n, n) CSR stiffness (over displacements), interconnection, dissipation, ``J - R``.
    ports : Pattern (n, n_ports) of the port matrix ``P``; ``ports_constant`` its constant values.
    connection : (n_ports, n_ports) CSR, skew; ``input_map`` : (n_ports, m) CSR.
    energy_groups, port_groups : the nonlinear kernels.
    jacobian : the Jacobian program.
    """

    n: int
    x_rest: np.ndarray
    kinetic: np.ndarray
    mass: sp.csr_matrix
    E: sp.csr_matrix
    K: sp.csr_matrix
    J: sp.csr_matrix
    R: sp.csr_matrix
    JR: sp.csr_matrix
    ports: Pattern
    ports_constant: np.ndarray
    connection: sp.csr_matrix
    input_map: sp.csr_matrix
    energy_groups: tuple[EnergyGroup, ...]
    port_groups: tuple[PortGroup, ...]
    jacobian: JacobianProgram
    dense: bool
    dissipation_groups: tuple[DissipationGroup, ...] = ()
    cache: dict = field(default_factory=dict, compare=False, repr=False)

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["cache"] = {}  # hot-path forms and compiled objects are rebuilt where unpickled
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)

    @property
    def n_inputs(self) -> int:
        return self.input_map.shape[1]

    @property
    def n_ports(self) -> int:
        return self.connection.shape[0]


def _coords(matrix: sp.spmatrix) -> tuple[np.ndarray, np.ndarray]:
    coo = sp.coo_matrix(matrix)
    return coo.row.astype(np.int64), coo.col.astype(np.int64)


def build_plan(
    *,
    x_rest: np.ndarray,
    kinetic: np.ndarray,
    mass: sp.spmatrix,
    stiffness: sp.spmatrix,
    J: sp.spmatrix,
    R: sp.spmatrix,
    port_matrix: sp.spmatrix,
    connection: sp.spmatrix,
    input_map: sp.spmatrix,
    energy_members: list[tuple[type[Block], list[Block], np.ndarray]],
    port_members: list[tuple[type[Block], list[Block], np.ndarray, int, dict[str, np.ndarray]]],
    dissipation_members: list[tuple[type[Block], list[Block], np.ndarray, np.ndarray]] = (),
) -> EvaluationPlan:
    """Compile the assembled matrices and nonlinear blocks into an :class:`EvaluationPlan`.

    ``energy_members``: per block class ``(class, blocks, local_index (n_blocks, n_local))``;
    ``port_members``: per class ``(class, blocks, local_index, n_own, {port: column per block, -1 unused})``;
    ``dissipation_members``: per class ``(class, parts, acted (n_parts, n_acted), local_index)``.
    """
    n = int(np.size(x_rest))
    kinetic = np.asarray(kinetic, np.int64)
    K = sp.csr_matrix(stiffness)
    J = sp.csr_matrix(J)
    R = sp.csr_matrix(R)
    JR = (J - R).tocsr()
    mass = sp.csr_matrix(mass)
    E = sp.identity(n, format="lil")
    if kinetic.size:
        E[np.ix_(kinetic, kinetic)] = mass.toarray()
    E = E.tocsr()
    C = sp.csr_matrix(connection)
    n_ports = C.shape[0]

    # Port matrix pattern: constant entries plus every dynamic entry.
    port_groups_raw = []
    dyn_rows, dyn_cols = [], []
    for cls, blocks, idx, n_own, columns in port_members:
        own = idx[:, :n_own]
        names = tuple(columns)
        for name in names:
            col = columns[name]
            used = np.flatnonzero(col >= 0)
            dyn_rows.append(own[used].ravel())
            dyn_cols.append(np.repeat(col[used], n_own))
        port_groups_raw.append((cls, blocks, idx, own, names, columns))
    P = Pattern.of((n, n_ports), _coords(port_matrix), *zip(dyn_rows, dyn_cols)) if dyn_rows else \
        Pattern.of((n, n_ports), _coords(port_matrix))
    P_constant = P.values_of(port_matrix)

    # de = K + I_kin + Hessians.
    kin_diag = (kinetic, kinetic)
    hess_coords = []
    for cls, blocks, idx in energy_members:
        m = idx.shape[1]
        hess_coords.append((np.repeat(idx, m, axis=1).ravel(), np.tile(idx, (1, m)).ravel()))
    DE = Pattern.of((n, n), _coords(K), kin_diag, *hess_coords)
    de_constant = DE.values_of(K + sp.csr_matrix((np.ones(kinetic.size), kin_diag), shape=(n, n)))

    # dy = P^T de + e^T dP: rows are port columns.
    PT, PT_from = transpose(P)
    DY_prod, a, b, _ = product(PT, DE)
    dy_extra = []
    for cls, blocks, idx, own, names, columns in port_groups_raw:
        for name in names:
            col = columns[name]
            used = np.flatnonzero(col >= 0)
            dy_extra.append((np.repeat(col[used], idx.shape[1]), idx[used].ravel()))
    DY = Pattern.of((n_ports, n), (DY_prod.rows, DY_prod.cols), *dy_extra)
    p_de = Triplets(a=PT_from[a], b=b, c=DY.find(PT.rows[a], DE.cols[b]))

    # C dy (C constant).
    Cp = Pattern.of(C.shape, _coords(C))
    CDY, a, b, c = product(Cp, DY)
    c_dy = Triplets(a=np.zeros(0, np.int64), b=b, c=c, coef=Cp.values_of(C)[a])

    # df = (J - R) de + P C dy + dP s.
    JRp = Pattern.of(JR.shape, _coords(JR))
    JR_values = JRp.values_of(JR)
    JRDE, a_jd, b_jd, _ = product(JRp, DE)
    PCDY, a_pc, b_pc, _ = product(P, CDY)
    ds_extra = []
    for cls, blocks, idx, own, names, columns in port_groups_raw:
        for name in names:
            used = np.flatnonzero(columns[name] >= 0)
            m = idx.shape[1]
            ds_extra.append((np.repeat(own[used], m, axis=1).ravel(), np.tile(idx[used], (1, own.shape[1])).ravel()))
    for cls, parts, acted, idx in dissipation_members:
        na, nl = acted.shape[1], idx.shape[1]
        ds_extra.append((np.repeat(acted, na, axis=1).ravel(), np.tile(acted, (1, na)).ravel()))
        ds_extra.append((np.repeat(acted, nl, axis=1).ravel(), np.tile(idx, (1, na)).ravel()))
    DF = Pattern.of((n, n), (JRDE.rows, JRDE.cols), (PCDY.rows, PCDY.cols), *ds_extra)
    df_constant = DF.values_of(JR @ (K + sp.csr_matrix((np.ones(kinetic.size), kin_diag), shape=(n, n))))
    hess_positions = np.unique(np.concatenate([DE.find(r, c) for r, c in hess_coords])) if hess_coords else \
        np.zeros(0, np.int64)
    touched = np.isin(b_jd, hess_positions)
    a_h, b_h = a_jd[touched], b_jd[touched]
    jr_hessian = Triplets(a=a_h, b=b_h, c=DF.find(JRp.rows[a_h], DE.cols[b_h]), coef=JR_values[a_h])
    df_product = Triplets(a=a_jd, b=b_jd, c=DF.find(JRp.rows[a_jd], DE.cols[b_jd]))
    p_cdy = Triplets(a=a_pc, b=b_pc, c=DF.find(P.rows[a_pc], CDY.cols[b_pc]))
    program = JacobianProgram(de=DE, de_constant=de_constant, dy=DY, p_de=p_de, cdy=CDY, c_dy=c_dy, df=DF,
                              df_constant=df_constant, jr_hessian=jr_hessian, p_cdy=p_cdy, de_T_at=DE.cols,
                              df_product=df_product)

    energy_groups = []
    for cls, blocks, idx in energy_members:
        m = idx.shape[1]
        at = DE.find(np.repeat(idx, m, axis=1).ravel(), np.tile(idx, (1, m)).ravel()).reshape(idx.shape[0], m, m)
        energy_groups.append(EnergyGroup(cls, cls.stack(blocks), idx, at, np.unique(idx).size == idx.size))
    port_groups = []
    for cls, blocks, idx, own, names, columns in port_groups_raw:
        ports = []
        m, n_own = idx.shape[1], own.shape[1]
        for slot, name in enumerate(names):
            col = columns[name]
            used = np.flatnonzero(col >= 0)
            if not used.size:
                continue
            o, li, cu = own[used], idx[used], col[used]
            g_at = P.find(o.ravel(), np.repeat(cu, n_own)).reshape(used.size, n_own)
            dy_at = DY.find(np.repeat(cu, m), li.ravel()).reshape(used.size, m)
            ds_at = DF.find(np.repeat(o, m, axis=1).ravel(),
                            np.tile(li, (1, n_own)).ravel()).reshape(used.size, n_own, m)
            ports.append(DynamicPort(name, slot, used, cu, o, g_at, dy_at, ds_at, used.size == col.size))
        port_groups.append(PortGroup(cls, cls.stack(blocks), idx, own, names, tuple(ports)))

    dissipation_groups = []
    for cls, parts, acted, idx in dissipation_members:
        nb, na, nl = acted.shape[0], acted.shape[1], idx.shape[1]
        R_at = DF.find(np.repeat(acted, na, axis=1).ravel(), np.tile(acted, (1, na)).ravel()).reshape(nb, na, na)
        dR_at = DF.find(np.repeat(acted, nl, axis=1).ravel(), np.tile(idx, (1, na)).ravel()).reshape(nb, na, nl)
        dissipation_groups.append(DissipationGroup(cls, cls.stack(parts), acted, idx, R_at, dR_at))

    return EvaluationPlan(
        n=n, x_rest=np.asarray(x_rest, float), kinetic=kinetic, mass=mass, E=E, K=K, J=J, R=R, JR=JR,
        ports=P, ports_constant=P_constant, connection=C, input_map=sp.csr_matrix(input_map),
        energy_groups=tuple(energy_groups), port_groups=tuple(port_groups), jacobian=program,
        dense=n <= DENSE_LIMIT, dissipation_groups=tuple(dissipation_groups),
    )
