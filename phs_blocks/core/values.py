"""The plan's values from the blocks' parameters, in C: parametric models, rebuilds and variants.

Assembly (Python) is the source of truth for the *structure* of a model: the state layout, the
patterns, the groups, the Jacobian program. Its *values* follow from the blocks' numeric
parameters by formulas that the C engine has too (``engine/blocks_linear.c``, one function per
shipped block class, written operation for operation as the Python blocks compute). A
*parametric* model file carries, besides the plan:

* every block instance: its class, its parameters, the geometry that cannot change without a new
  structure (a beam's element lengths and the unit element matrices, where each element's entries
  land in the beam's own matrices; a sheet's or a controller's number of angles), where its
  outputs go, the inputs driving its ports;
* the programs that assemble the plan's values from the blocks' outputs: K, R and the mass as
  ordered sums (the order of :func:`~phs_blocks.core.plan.summed_csr`, which assembly uses), the
  rest state and the kernels' parameter rows as scatters, and the derived arrays (J - R with J
  constant, E, ``de_const = K + I_kin``, ``df_const = (J - R)(K + I_kin)`` as product triplets in
  scipy's order, ``jrh_coef``);
* the natural scales of states whose block has no C formulas, and the rate pairs;
* named parameters: every block parameter by ``block.field`` (``beam.E``,
  ``chamber3.hydraulics.K_f``, ``sheet.K_f[2]``) and any aliases the caller adds (a scenario's
  ``E``, ``K_f``, ``K_f_3``, ``spring.k``: :mod:`phs_blocks.scenario.values`), each with its start
  value, flags and targets. Fields that change the structure are listed as fixed, with the reason.

Blocks of classes without C formulas (a user's block, a subclass) contribute constants: their
parameters are fixed at build. ``ValuesTemplate(system).variant({...})`` gives a new system whose
plan has the recomputed values and whose engine model shares the template's structure.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, is_dataclass, replace
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import scipy.sparse as sp

from .block import Block
from .block import entries as block_entries
from .system import PortHamiltonianSystem

FIXED, POSITIVE, NONNEGATIVE, BLOCK = 1, 2, 4, 8
#: the priority of a block's own parameter name (over a scenario's per-chamber 1 and shared 0)
BLOCK_PRIORITY = 2


# -- the shipped classes: their parameters, geometry and outputs in the order of blocks_linear.c ------
@dataclass
class BlockValues:
    """What the C engine needs of one block instance, and how to remake the block.

    ``slots`` lists the instance's outputs in the C order: ``("K", r, c)``, ``("M", r, c)``,
    ``("R", r, c)`` (entries of the block's stiffness, mass and dissipation matrices, in the
    matrices' own indices), ``("x", i)`` (the rest value of own state i), ``("energy", part,
    column)``, ``("ports", part, column)``, ``("dissipation", part, column)`` (the kernels'
    parameter rows).
    """

    class_name: str
    names: list[str]
    par: np.ndarray
    geom: np.ndarray
    slots: list[tuple]
    remake: Callable[[Block, np.ndarray], Block]
    magnitude_ports: tuple[str, ...] = ()
    kernel_columns: dict[str, tuple[str, ...]] = field(default_factory=dict)
    fixed: dict[str, tuple[float, str]] = field(default_factory=dict)


def scalar_remake(names: Sequence[str]):
    def remake(block: Block, par: np.ndarray) -> Block:
        changes = {k: float(v) for k, v in zip(names, par) if float(v) != float(getattr(block, k))}
        return replace(block, **changes) if changes else block
    return remake


def csr_keys(matrix: sp.spmatrix) -> tuple[np.ndarray, np.ndarray]:
    coo = sp.csr_matrix(matrix).tocoo()
    return coo.row.astype(np.int64), coo.col.astype(np.int64)


def positions(rows: np.ndarray, cols: np.ndarray, shape, r, c) -> np.ndarray:
    """Positions of (r, c) among the sorted stored entries (rows, cols); -1 where absent."""
    keys = rows * shape[1] + cols
    want = np.asarray(r, np.int64) * shape[1] + np.asarray(c, np.int64)
    pos = np.searchsorted(keys, want)
    ok = pos < keys.size
    ok[ok] &= keys[pos[ok]] == want[ok]
    return np.where(ok, pos, -1)


def describe(block: Block) -> BlockValues | None:
    """The C description of a block whose class declares one itself (``value_formulas``: the
    shipped classes), else None: a subclass that does not declare it again is not assumed to
    follow its parent's formulas."""
    make = type(block).__dict__.get("value_formulas")
    return None if make is None else make(block)


def block_outputs(spec: BlockValues) -> np.ndarray:
    """The block's outputs by the C formulas."""
    from ..engine import parametric

    return parametric.block_values(parametric.block_class(spec.class_name), spec.par, spec.geom, len(spec.slots))


# -- named parameters ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class NamedParameter:
    """A parameter of a parametric model: ``targets`` are block parameter names (``beam.E``)."""

    name: str
    targets: tuple[str, ...]
    start: float
    flags: int = 0
    priority: int = 0
    why: str = ""


class NotParametric(Exception):
    """The system cannot be written as a parametric model (the message says why)."""


def _chars(texts: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    data = [t.encode("ascii", "replace") for t in texts]
    at = np.concatenate([[0], np.cumsum([len(d) for d in data])]).astype(np.int64)
    chars = np.frombuffer(b"".join(data), dtype=np.uint8).astype(np.int64) if data else np.zeros(0, np.int64)
    if chars.size and (chars.min() < 1 or chars.max() > 126):
        raise NotParametric("names must be printable ASCII")
    return chars, at


def _take(data: np.ndarray, pos: np.ndarray, default: float) -> np.ndarray:
    """data[pos], default where pos < 0."""
    data = np.asarray(data, float)
    out = np.full(np.shape(pos), default)
    ok = np.asarray(pos) >= 0
    out[ok] = data[np.asarray(pos)[ok]]
    return out


def _sequential_sum(groups: np.ndarray, values: np.ndarray, count: int) -> np.ndarray:
    """out[g] = ((0 + v_a) + v_b) + ... over the values of group g in the order given."""
    out = np.zeros(count)
    for g, v in zip(groups, values):
        out[g] += v
    return out


@dataclass
class _Built:
    entries: dict
    specs: list  # per layout entry: BlockValues or None
    instances: list  # layout indices of the parametric blocks, in instance order
    par_at: np.ndarray
    names: list[NamedParameter]


def _parametric(system: PortHamiltonianSystem, names: Sequence[NamedParameter] = (),
                fixed: Mapping[str, str] | None = None) -> _Built:
    from ..engine.model_file import read
    from .engine_model import model_file

    layout = getattr(system, "layout", ())
    if not layout:
        raise NotParametric("the system has no block layout (assembled by an older phs_blocks?)")
    plan = system.plan
    base = read(model_file(plan))
    n = plan.n
    kinetic = np.asarray(plan.kinetic, np.int64)
    kin_pos = {int(g): i for i, g in enumerate(kinetic)}
    is_kinetic = np.zeros(n, bool)
    is_kinetic[kinetic] = True
    fixed = dict(fixed or {})

    pool: list[float] = []
    consts: list[float] = []
    contrib = {k: ([], [], []) for k in ("K", "R", "M")}  # global rows, cols, sources (<0: constant -k-1)
    dropped, x_src, x_dst = [], [], []
    group_src = {}
    for kind, count in (("energy", plan.energy_groups), ("ports", plan.port_groups),
                        ("dissipation", plan.dissipation_groups)):
        group_src[kind] = [np.full(int(np.asarray(base[f"{kind}.{g}.par"]).size), -1, np.int64)
                           for g in range(len(count))]
    scale_const = np.ones(n)
    scale_kind = np.zeros(n, np.int64)
    inst = dict(cls=[], par=[], par_at=[0], geom=[], geom_at=[0], out_at=[0], state_at=[], mag=[], mag_at=[0],
                names=[])
    specs, instances = [], []
    block_names: list[NamedParameter] = []
    from ..engine import parametric

    source_of = list(system.scale_sources)

    for li, L in enumerate(layout):
        block, idx = L.block, np.asarray(L.local_index, np.int64)
        own = idx[:L.n_own]
        states, refs = block.states(), block.references()
        kin_local = np.array([s.kinetic for s in states] + [r.kinetic for r in refs], dtype=bool)
        local = {}
        local["K"] = (block_entries(block.stiffness(), (idx.size, idx.size)), idx, idx)
        _, R = block.structure()
        if R is not None:
            size = R.shape[0] if sp.issparse(R) else np.shape(R)[0]
            at = own if size == L.n_own else idx
            local["R"] = (block_entries(R, (at.size, at.size)), at, at)
        if kin_local.any():
            M = block.mass_matrix()
            if M is not None:
                k_at = np.array([kin_pos[int(g)] for g in idx[kin_local]], np.int64)
                local["M"] = (block_entries(M, (k_at.size, k_at.size)), k_at, k_at)
        source = source_of[li]
        spec = describe(block)
        specs.append(spec)
        if spec is None:
            for kind, ((r, c, v), gr, gc) in local.items():
                for rr, cc, vv in zip(r, c, v):
                    consts.append(float(vv))
                    contrib[kind][0].append(gr[rr])
                    contrib[kind][1].append(gc[cc])
                    contrib[kind][2].append(-len(consts))
            # natural scales: constants when they do not depend on the inputs' magnitudes
            if L.n_own:
                at = slice(own[0], own[0] + L.n_own)
                low = np.asarray(block.natural_scales({p: 0.0 for p in source.port_inputs}), float)
                high = np.asarray(block.natural_scales({p: 1e3 for p in source.port_inputs}), float)
                if np.array_equal(low, high):
                    scale_const[at] = low
                else:
                    scale_kind[at] = 2
            why = f"{type(block).__name__} has no C formulas: its values are those of the build"
            for f in fields(block) if is_dataclass(block) else ():
                value = getattr(block, f.name)
                if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
                    continue
                block_names.append(NamedParameter(f"{L.name}.{f.name}", (), float(value), FIXED | BLOCK,
                                                  BLOCK_PRIORITY, why))
            continue
        # a block of a shipped class: its outputs by the C formulas, checked against Python's
        out = block_outputs(spec)
        off = len(pool)
        pool.extend(out.tolist())
        where = {}
        for k, s in enumerate(spec.slots):
            where[s] = k
        used = np.zeros(len(spec.slots), bool)
        for kind, ((r, c, v), gr, gc) in local.items():
            for rr, cc, vv in zip(r, c, v):
                k = where.get((kind, int(rr), int(cc)))
                if k is None or out[k] != vv:
                    raise NotParametric(f"internal: the C formulas of {spec.class_name} give {kind}[{rr}, {cc}] = "
                                        f"{'none' if k is None else repr(out[k])}, Python {vv!r} ({L.name})")
                used[k] = True
                contrib[kind][0].append(gr[rr])
                contrib[kind][1].append(gc[cc])
                contrib[kind][2].append(off + k)
        columns_of = spec.kernel_columns
        for k, s in enumerate(spec.slots):
            kind = s[0]
            if kind in ("K", "R", "M"):
                if not used[k]:
                    if out[k] != 0.0:
                        raise NotParametric(f"internal: the C formulas of {spec.class_name} give {kind}[{s[1]}, "
                                            f"{s[2]}] = {out[k]!r}, which Python does not have ({L.name})")
                    dropped.append(off + k)
            elif kind == "x":
                g = int(own[s[1]])
                if out[k] != plan.x_rest[g]:
                    raise NotParametric(f"internal: the rest value of {system.state_names[g]}: C {out[k]!r}, Python "
                                        f"{plan.x_rest[g]!r}")
                x_src.append(off + k)
                x_dst.append(g)
            else:
                part, col = s[1], s[2]
                group, row = (L.ports if kind == "ports" else
                              (L.energy if kind == "energy" else L.dissipation)[part])
                groups = {"energy": plan.energy_groups, "ports": plan.port_groups,
                          "dissipation": plan.dissipation_groups}[kind]
                g = groups[group]
                from .engine_model import _builtin

                kid, columns = _builtin(g.block_class, kind)
                if kid == 0 or tuple(columns) != tuple(columns_of[kind]):
                    raise NotParametric(f"internal: {g.block_class.__name__}'s {kind} kernel reads {columns}, the C "
                                        f"formulas write {columns_of[kind]}")
                npar = len(columns)
                pos = row * npar + col
                have = float(np.asarray(base[f"{kind}.{group}.par"]).ravel()[pos])
                if out[k] != have:
                    raise NotParametric(f"internal: {L.name}'s {kind} parameter {columns[col]}: C {out[k]!r}, "
                                        f"Python {have!r}")
                group_src[kind][group][pos] = off + k
        # the instance
        inst["cls"].append(parametric.block_class(spec.class_name))
        inst["par"].extend(spec.par.tolist())
        inst["par_at"].append(len(inst["par"]))
        inst["geom"].extend(np.asarray(spec.geom, float).tolist())
        inst["geom_at"].append(len(inst["geom"]))
        inst["out_at"].append(len(pool))
        inst["state_at"].append(int(own[0]) if own.size else 0)
        for port in spec.magnitude_ports:
            name = source.port_inputs.get(port)
            inst["mag"].append(system.input_names.index(name) if name is not None else -1)
        inst["mag_at"].append(len(inst["mag"]))
        inst["names"].append(L.name)
        if own.size:
            scale_kind[own[0]:own[0] + L.n_own] = 1
        for k, pname in enumerate(spec.names):
            full = f"{L.name}.{pname}"
            flags, why = BLOCK, ""
            if full in fixed:
                flags, why = FIXED | BLOCK, fixed[full]
            block_names.append(NamedParameter(full, (full,), float(spec.par[k]), flags, BLOCK_PRIORITY, why))
        for fname, (value, why) in spec.fixed.items():
            block_names.append(NamedParameter(f"{L.name}.{fname}", (), value, FIXED | BLOCK, BLOCK_PRIORITY, why))
        instances.append(li)

    n_out = len(pool)
    resistive = getattr(system, "resistive_ports", None)
    if resistive is not None and np.size(resistive[0]):
        for rr, cc, vv in zip(*resistive):
            consts.append(float(vv))
            contrib["R"][0].append(int(rr))
            contrib["R"][1].append(int(cc))
            contrib["R"][2].append(-len(consts))
    pool_all = np.array(pool + consts, float)

    out: dict[str, Any] = {"values.version": 1, "values.n_inst": len(instances)}
    for key in ("cls", "par_at", "geom_at", "out_at", "state_at", "mag", "mag_at"):
        out[f"values.inst_{'class' if key == 'cls' else key}"] = np.array(inst[key], np.int64)
    out["values.inst_par"] = np.array(inst["par"], float)
    out["values.inst_geom"] = np.array(inst["geom"], float)
    out["values.inst_names"], out["values.inst_name_at"] = _chars(inst["names"])
    out["values.pool_const"] = np.array(consts, float)

    # the sum programs, checked against the plan's matrices
    for kind, matrix in (("K", plan.K), ("R", plan.R), ("M", plan.mass)):
        name = "mass" if kind == "M" else kind
        r = np.array(contrib[kind][0], np.int64)
        c = np.array(contrib[kind][1], np.int64)
        src = np.array(contrib[kind][2], np.int64)
        src = np.where(src < 0, n_out - src - 1, src)
        key = r * matrix.shape[1] + c
        order = np.argsort(key, kind="stable")
        key, src = key[order], src[order]
        rows, cols = csr_keys(matrix)
        mkeys = rows * matrix.shape[1] + cols
        unique, first = np.unique(key, return_index=True)
        if not np.array_equal(unique, mkeys):
            raise NotParametric(f"internal: the blocks' contributions to {name} do not give its pattern")
        at = np.concatenate([first, [key.size]]).astype(np.int64)
        group = np.repeat(np.arange(unique.size), np.diff(at))
        summed = _sequential_sum(group, pool_all[src], unique.size)
        data = np.asarray(base[f"{name}.data"])
        if not np.array_equal(summed, data):
            raise NotParametric(f"internal: the program of {name} does not give the plan's values")
        out[f"values.{name}.at"] = at
        out[f"values.{name}.src"] = src
    out["values.x_src"] = np.array(x_src, np.int64)
    out["values.x_dst"] = np.array(x_dst, np.int64)
    for kind, lists in group_src.items():
        for g, src in enumerate(lists):
            out[f"values.{kind}.{g}.src"] = src
    out["values.dropped"] = np.array(dropped, np.int64)

    # J - R with J constant
    JR, J, R = sp.csr_matrix(plan.JR), sp.csr_matrix(plan.J), sp.csr_matrix(plan.R)
    jr_rows, jr_cols = csr_keys(JR)
    j_rows, j_cols = csr_keys(J)
    r_rows, r_cols = csr_keys(R)
    j_at = positions(j_rows, j_cols, J.shape, jr_rows, jr_cols)
    jv = _take(J.data, j_at, 0.0)
    r_at = positions(r_rows, r_cols, R.shape, jr_rows, jr_cols)
    check = jv - _take(R.data, r_at, 0.0)
    if not np.array_equal(check, np.asarray(base["JR.data"])):
        raise NotParametric("internal: J - R from J and R is not the plan's")
    miss = positions(jr_rows, jr_cols, JR.shape, r_rows, r_cols) < 0
    miss_j = positions(j_rows, j_cols, J.shape, r_rows[miss], r_cols[miss])
    out["values.JR_j"] = jv
    out["values.JR_r"] = r_at
    out["values.JR_miss_r"] = np.flatnonzero(miss).astype(np.int64)
    out["values.JR_miss_j"] = _take(J.data, miss_j, 0.0)
    # E = blockdiag(M, I)
    E_rows, E_cols = np.asarray(base["E_rows"]), np.asarray(base["E_cols"])
    m_rows, m_cols = csr_keys(plan.mass)
    both = is_kinetic[E_rows] & is_kinetic[E_cols]
    kp = np.full(n, -1, np.int64)
    kp[kinetic] = np.arange(kinetic.size)
    e_src = np.where(both, positions(m_rows, m_cols, plan.mass.shape, kp[E_rows], kp[E_cols]), -1)
    if np.any(both & (e_src < 0)) or np.any(~both & (E_rows != E_cols)):
        raise NotParametric("internal: E is not blockdiag(M, I)")
    mass_data = np.asarray(base["mass.data"])
    if not np.array_equal(_take(mass_data, e_src, 1.0), np.asarray(base["E_vals"])):
        raise NotParametric("internal: E's values are not the mass' and ones")
    in_E = np.zeros(m_rows.size, bool)
    in_E[e_src[e_src >= 0]] = True
    out["values.E_src"] = e_src
    out["values.E_miss"] = np.flatnonzero(~in_E).astype(np.int64)
    # de_const = K + I_kin, df_const = (J - R)(K + I_kin), jrh_coef
    prog = plan.jacobian
    k_rows, k_cols = csr_keys(plan.K)
    de_k = positions(k_rows, k_cols, plan.K.shape, prog.de.rows, prog.de.cols)
    de_i = ((prog.de.rows == prog.de.cols) & is_kinetic[prog.de.rows]).astype(np.int64)
    K_data = np.asarray(base["K.data"])
    de = _take(K_data, de_k, 0.0) + np.where(de_i == 1, 1.0, 0.0)
    if not np.array_equal(de, np.asarray(base["de_const"])):
        raise NotParametric("internal: de_const is not K + I_kin")
    t = prog.df_product
    if t is None:
        raise NotParametric("the plan has no program of df_const (built by an older phs_blocks?)")
    df = np.zeros(prog.df.nnz)
    np.add.at(df, t.c, np.asarray(base["JR.data"])[t.a] * de[t.b])
    if not np.array_equal(df, np.asarray(base["df_const"])):
        raise NotParametric("internal: df_const is not the product (J - R)(K + I_kin)")
    out["values.de_k"], out["values.de_i"] = de_k, de_i
    out["values.df_a"], out["values.df_b"], out["values.df_c"] = t.a, t.b, t.c
    jrh = prog.jr_hessian
    if jrh.a.size != jrh.c.size or not np.array_equal(np.asarray(base["JR.data"])[jrh.a], jrh.coef):
        raise NotParametric("internal: jrh_coef is not J - R's")
    out["values.jrh_src"] = np.asarray(jrh.a, np.int64)
    # scales and rate pairs
    out["values.scale_const"] = scale_const
    out["values.scale_kind"] = scale_kind
    pairs = np.asarray(system.rate_pairs, np.int64).reshape(-1, 2)
    kin_i, disp = pairs[:, 0], pairs[:, 1]
    out["values.rate_kin"], out["values.rate_disp"] = kin_i, disp
    out["values.rate_k"] = positions(k_rows, k_cols, plan.K.shape, disp, disp)
    out["values.rate_m"] = positions(m_rows, m_cols, plan.mass.shape, kp[kin_i], kp[kin_i])

    # named parameters
    slot_of = {}
    par_at = np.array(inst["par_at"], np.int64)
    for i, li in enumerate(instances):
        for k, pname in enumerate(specs[li].names):
            slot_of[f"{layout[li].name}.{pname}"] = int(par_at[i] + k)
    table = list(block_names)
    seen = {p.name for p in table}
    for p in names:
        if p.name in seen:
            continue
        seen.add(p.name)
        unknown = [t for t in p.targets if t not in slot_of]
        if unknown:
            raise NotParametric(f"parameter {p.name} sets {', '.join(unknown)}, which no block of C formulas has")
        table.append(p)
    targets = [[slot_of[t] for t in p.targets] for p in table]
    out["values.param_count"] = len(table)
    out["values.param_names"], out["values.param_name_at"] = _chars([p.name for p in table])
    out["values.param_why"], out["values.param_why_at"] = _chars([p.why for p in table])
    out["values.param_start"] = np.array([p.start for p in table], float)
    out["values.param_flags"] = np.array([p.flags for p in table], np.int64)
    out["values.param_priority"] = np.array([p.priority for p in table], np.int64)
    out["values.param_target"] = np.array([s for ts in targets for s in ts], np.int64)
    out["values.param_target_at"] = np.concatenate([[0], np.cumsum([len(ts) for ts in targets])]).astype(np.int64)
    return _Built({**base, **out}, specs, instances, par_at, table)


def parametric_entries(system: PortHamiltonianSystem, names: Sequence[NamedParameter] = (),
                       fixed: Mapping[str, str] | None = None) -> dict[str, Any]:
    """The named arrays of the system's parametric model file: the plan's (``entries``) and the
    ``values.*`` ones. ``names``: aliases (a scenario's); ``fixed``: block parameter names
    (``chamber1.electrics.L_e``) the structure fixes, with the reason.

    Raises
    ------
    NotParametric
    """
    return _parametric(system, names, fixed).entries


def parametric_model_file(system: PortHamiltonianSystem, names: Sequence[NamedParameter] = (),
                          fixed: Mapping[str, str] | None = None) -> bytes:
    """The parametric model file (what a standalone FMU reads)."""
    from ..engine.model_file import write

    return write(parametric_entries(system, names, fixed))


# -- templates and variants ----------------------------------------------------------------------------
class ValuesTemplate:
    """A system's parametric engine model: variants that change values only, sharing the structure.

    Parameters
    ----------
    system : PortHamiltonianSystem
    names, fixed :
        As for :func:`parametric_entries`.
    """

    def __init__(self, system: PortHamiltonianSystem, names: Sequence[NamedParameter] = (),
                 fixed: Mapping[str, str] | None = None) -> None:
        from ..engine import Model, parametric
        from ..engine.model_file import write
        from .engine_model import python_kernels

        built = _parametric(system, names, fixed)
        self.system = system
        self.blob = write(built.entries)
        self.model = Model(self.blob, python_kernels(system.plan))
        self._built = built
        self.parameters = {p.name: p for p in parametric.parameters(self.model)}
        # per group and row: (layout index, part index)
        self._members = {}
        for kind, groups in (("energy", system.plan.energy_groups), ("ports", system.plan.port_groups),
                             ("dissipation", system.plan.dissipation_groups)):
            rows = [[None] * g.local_index.shape[0] if kind != "dissipation" else [None] * g.acted.shape[0]
                    for g in groups]
            for li, L in enumerate(system.layout):
                places = [L.ports] if kind == "ports" and L.ports is not None else \
                    (list(L.energy) if kind == "energy" else list(L.dissipation) if kind == "dissipation" else [])
                for part, (g, row) in enumerate(places):
                    rows[g][row] = (li, part)
            self._members[kind] = rows

    @property
    def names(self) -> list[str]:
        return list(self.parameters)

    def settable(self) -> list[str]:
        """The parameters that are not fixed."""
        return [name for name, p in self.parameters.items() if not p.fixed]

    def variant_model(self, values: Mapping[str, float]):
        """The engine model of the template with ``values`` (parameter name -> value)."""
        from ..engine import parametric

        return parametric.variant(self.model, dict(values))

    def variant(self, values: Mapping[str, float]) -> PortHamiltonianSystem:
        """A new system: the template's structure with ``values`` (block parameter names such as
        ``beam.E``, or the aliases given at construction); the values recomputed in C.

        Raises
        ------
        phs_blocks.engine.parametric.ParameterRefused
            A fixed parameter changed, or a value a block refuses.
        """
        return self.system_of(self.variant_model(values))

    def system_of(self, model) -> PortHamiltonianSystem:
        """The system of a variant engine model of this template."""
        from ..engine import parametric

        system, plan, built = self.system, self.system.plan, self._built
        slots = parametric.values(model, "slots")
        blocks = [L.block for L in system.layout]
        changed = set()
        for i, li in enumerate(built.instances):
            spec = built.specs[li]
            par = slots[built.par_at[i]:built.par_at[i + 1]]
            if not np.array_equal(par, spec.par):
                blocks[li] = spec.remake(blocks[li], par)
                changed.add(li)

        def csr(name, matrix):
            return sp.csr_matrix((parametric.values(model, name), matrix.indices, matrix.indptr), shape=matrix.shape)

        parts: dict = {}

        def part_of(kind, li, part):
            b = blocks[li]
            if kind == "ports":
                return b
            key = (kind, li)
            if key not in parts:
                parts[key] = b.energy_parts() if kind == "energy" else b.dissipation_parts()
            return b if parts[key] is None else parts[key][part][0]

        def params(kind, g, group, cls):
            rows = self._members[kind][g]
            if not any(r is not None and r[0] in changed for r in rows):
                return group.params
            return cls.stack([part_of(kind, li, part) for li, part in rows])

        prog = plan.jacobian
        jacobian = replace(prog, de_constant=parametric.values(model, "de_const"),
                           df_constant=parametric.values(model, "df_const"),
                           jr_hessian=replace(prog.jr_hessian, coef=parametric.values(model, "jrh_coef")))
        new_plan = replace(
            plan, x_rest=parametric.values(model, "x_rest"), mass=csr("mass.data", plan.mass),
            E=sp.csr_matrix((parametric.values(model, "E_vals"), plan.E.indices, plan.E.indptr), shape=plan.E.shape),
            K=csr("K.data", plan.K), R=csr("R.data", plan.R), JR=csr("JR.data", plan.JR), jacobian=jacobian,
            energy_groups=tuple(replace(g, params=params("energy", i, g, g.block_class))
                                for i, g in enumerate(plan.energy_groups)),
            port_groups=tuple(replace(g, params=params("ports", i, g, g.block_class))
                              for i, g in enumerate(plan.port_groups)),
            dissipation_groups=tuple(replace(g, params=params("dissipation", i, g, g.block_class))
                                     for i, g in enumerate(plan.dissipation_groups)),
            cache={})
        new_plan.cache["engine_model"] = model
        layout = [replace(L, block=blocks[li]) if li in changed else L for li, L in enumerate(system.layout)]
        sources = [replace(s, block=blocks[li]) if li in changed else s for li, s in enumerate(system.scale_sources)]
        return PortHamiltonianSystem(
            plan=new_plan, state_names=system.state_names, state_units=system.state_units,
            state_descriptions=system.state_descriptions, input_names=system.input_names,
            input_units=system.input_units, output_units=system.output_units, scale_sources=sources,
            rate_pairs=system.rate_pairs, blocks=system.blocks, layout=layout,
            resistive_ports=getattr(system, "resistive_ports", None))

    def tolerances(self, model, magnitudes: Sequence[float], rtol: float, atol_factor: float) -> np.ndarray:
        """A run's absolute tolerances (n + 2), computed in C on ``model`` (this template's or a
        variant's) for the inputs' magnitudes."""
        from ..engine import parametric

        return parametric.tolerances(model, magnitudes, rtol, atol_factor)


def template(system: PortHamiltonianSystem) -> ValuesTemplate:
    """The system's :class:`ValuesTemplate` with its block parameter names (cached on the plan)."""
    cached = system.plan.cache.get("values_template")
    if cached is None or cached.system is not system:
        cached = system.plan.cache["values_template"] = ValuesTemplate(system)
    return cached


def with_values(system: PortHamiltonianSystem, values: Mapping[str, float]) -> PortHamiltonianSystem:
    """``system`` with block parameters changed (``{"beam.E": 3e7, "chamber2.hydraulics.K_f": 2.0}``),
    the plan's values recomputed in C on the same structure."""
    return template(system).variant(values)
