"""Assembly: a pure function from an interconnection graph to a :class:`PortHamiltonianSystem`.

States are laid out block after block in the order the blocks were added. Linear parts
(stiffness, mass, ``J``, ``R``, constant port maps) are scattered once into global sparse
matrices; nonlinear energies and state-dependent port maps are grouped by block class into
batched kernels. Port connections give the skew matrix ``C`` with ``J = J_blocks + G_p C G_p^T``.
"""

from __future__ import annotations

from collections import defaultdict
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from ..core.block import entries
from ..core.errors import InterconnectionError
from ..core.plan import build_plan, summed_csr
from ..core.system import BlockLayout, PortHamiltonianSystem, ScaleSource
from ..core.block_checks import check_hooks

if TYPE_CHECKING:
    from .graph import Interconnection


def _scatter(rows: list, cols: list, vals: list, triplets, index_r: np.ndarray, index_c: np.ndarray) -> None:
    r, c, v = triplets
    rows.append(index_r[r])
    cols.append(index_c[c])
    vals.append(v)


def _max_abs(matrix: sp.spmatrix) -> float:
    return float(abs(matrix).max()) if matrix.nnz else 0.0


def _matrix(rows: list, cols: list, vals: list, shape: tuple[int, int]) -> sp.csr_matrix:
    """The blocks' contributions summed, in the order of the blocks (see ``summed_csr``)."""
    if not rows:
        return sp.csr_matrix(shape)
    return summed_csr(np.concatenate(rows), np.concatenate(cols), np.concatenate(vals), shape)


def assemble(model: "Interconnection") -> PortHamiltonianSystem:
    """Assemble the whole system ``(J, R, G, H, grad_H)`` of an interconnection graph."""
    model.check()
    graph = model.graph
    blocks = list(model.blocks())
    if not blocks:
        raise InterconnectionError("the interconnection has no blocks", model.name)

    # Global state layout.
    offsets, names, units, texts, rest, kinetic, rates = {}, [], [], [], [], [], []
    for name, block in blocks:
        offsets[name] = len(names)
        for s in block.states():
            if s.kinetic:
                kinetic.append(len(names))
                if s.rate_of:
                    rates.append((len(names), f"{name}.{s.rate_of}"))
            names.append(f"{name}.{s.name}")
            units.append(s.unit)
            texts.append(s.description)
            rest.append(s.rest)
    n = len(names)
    position = {state: i for i, state in enumerate(names)}
    for i, target in rates:
        if target not in position or position[target] in kinetic:
            raise InterconnectionError(f"rate_of names {target!r}, which is not a displacement state", names[i])
    rate_pairs = np.array([(i, position[t]) for i, t in rates], dtype=int).reshape(-1, 2)

    def local_index(name: str, block) -> np.ndarray:
        own = list(range(offsets[name], offsets[name] + len(block.states())))
        refs = [position[model.partner(f"{name}.{r.name}")] for r in block.references()]
        return np.array(own + refs, dtype=int)

    # Ports in use get a column of the port matrix.
    columns: dict[str, int] = {}
    for node, data in graph.nodes(data=True):
        if data["kind"] == "port" and model.partner(node) is not None:
            columns[node] = len(columns)
    n_ports = len(columns)

    kin_pos = {g: i for i, g in enumerate(kinetic)}
    k_rows, k_cols, k_vals = [], [], []
    m_rows, m_cols, m_vals = [], [], []
    j_rows, j_cols, j_vals = [], [], []
    r_rows, r_cols, r_vals = [], [], []
    p_rows, p_cols, p_vals = [], [], []
    constant_port: dict[str, np.ndarray] = {}
    energy_members, port_members, dissipation_members = defaultdict(list), defaultdict(list), defaultdict(list)
    scale_sources = []
    block_slices = {}
    layout = []

    for name, block in blocks:
        idx = local_index(name, block)
        states = block.states()
        n_own, n_local = len(states), idx.size
        own = idx[:n_own]
        block_slices[name] = slice(offsets[name], offsets[name] + n_own)
        # Shapes, symmetry and definiteness were checked when the block was added.
        K = entries(block.stiffness(), (n_local, n_local))
        _scatter(k_rows, k_cols, k_vals, K, idx, idx)
        for matrix, (rows, cols, vals) in zip(block.structure(), ((j_rows, j_cols, j_vals), (r_rows, r_cols, r_vals))):
            if matrix is not None:
                size = matrix.shape[0] if sp.issparse(matrix) else np.shape(matrix)[0]
                at = own if size == n_own else idx
                _scatter(rows, cols, vals, entries(matrix, (at.size, at.size)), at, at)
        kin_local = np.array([s.kinetic for s in states] + [r.kinetic for r in block.references()], dtype=bool)
        if kin_local.any():
            M = block.mass_matrix()
            if M is not None:
                k_at = np.array([kin_pos[g] for g in idx[kin_local]], dtype=int)
                _scatter(m_rows, m_cols, m_vals, entries(M, (k_at.size, k_at.size)), k_at, k_at)
        dynamic = False
        port_inputs = {}
        for port in block.ports():
            node = f"{name}.{port.name}"
            if node not in columns:
                continue
            exposed = model.input_of(node)
            if exposed is not None:
                port_inputs[port.name] = exposed
            g = block.port_vector(port.name)
            if g is None:
                dynamic = True
                continue
            g = np.asarray(g, float)
            constant_port[node] = np.zeros(n)
            constant_port[node][own] = g
            nz = np.flatnonzero(g)
            p_rows.append(own[nz])
            p_cols.append(np.full(nz.size, columns[node]))
            p_vals.append(g[nz])
        key = (type(block), n_own, n_local)
        in_energy, in_dissipation, in_ports = [], [], None
        parts = block.energy_parts()
        if parts is not None:
            for part, local in parts:
                local = np.asarray(local, dtype=int)
                members = energy_members[(type(part), 0, local.size)]
                in_energy.append(((type(part), 0, local.size), len(members)))
                members.append((name, part, idx[local]))
        elif block.nonlinear_energy:
            in_energy.append((key, len(energy_members[key])))
            energy_members[key].append((name, block, idx))
        for part, acted, local in block.dissipation_parts():
            acted, local = np.asarray(acted, dtype=int), np.asarray(local, dtype=int)
            if not all(states[a].kinetic for a in acted):
                raise InterconnectionError("a dissipation part must act on kinetic states", name)
            members = dissipation_members[(type(part), acted.size, local.size)]
            in_dissipation.append(((type(part), acted.size, local.size), len(members)))
            members.append((part, own[acted], idx[local]))
        if dynamic:
            in_ports = (key, len(port_members[key]))
            port_members[key].append((name, block, idx))
        scale_sources.append(ScaleSource(block, block_slices[name], port_inputs))
        layout.append((name, block, idx, in_energy, in_dissipation, in_ports))

    n_block_r = len(r_rows)  # the blocks' R; resistive ports add theirs after
    # Connections: the port taking an effort as input receives minus the other's output.
    conn_r, conn_c, conn_v = [], [], []
    for a, b in model.edges("power"):
        effort_in, flow_in = (a, b) if graph.nodes[a]["spec"].input == "effort" else (b, a)
        i, j = columns[effort_in], columns[flow_in]
        conn_r += [i, j]
        conn_c += [j, i]
        conn_v += [-1.0, 1.0]
        for resistive, other in ((a, b), (b, a)):
            c = graph.nodes[resistive]["spec"].resistance
            if c:
                if other not in constant_port:
                    raise InterconnectionError("a resistive port needs a partner with a constant map", other)
                g = sp.csr_matrix(constant_port[other])
                R_port = c * (g.T @ g)
                coo = R_port.tocoo()
                r_rows.append(coo.row)
                r_cols.append(coo.col)
                r_vals.append(coo.data)
    connection = sp.csr_matrix((conn_v, (conn_r, conn_c)), shape=(n_ports, n_ports))
    resistive = tuple(np.concatenate(part[n_block_r:]) if len(part) > n_block_r else np.zeros(0)
                      for part in (r_rows, r_cols, r_vals))

    inputs = model.input_names
    in_r, in_c = [], []
    for port, node in model.edges("input"):
        if port.startswith("input:"):
            port, node = node, port
        in_r.append(columns[port])
        in_c.append(inputs.index(graph.nodes[node]["name"]))
    input_map = sp.csr_matrix((np.ones(len(in_r)), (in_r, in_c)), shape=(n_ports, len(inputs)))
    input_units = [graph.nodes[f"input:{name}"]["unit"] for name in inputs]
    output_units = [graph.nodes[f"input:{name}"]["output_unit"] for name in inputs]

    energy_list = [(cls, [b for _, b, _ in members], np.array([i for _, _, i in members]))
                   for (cls, _, _), members in energy_members.items()]
    port_list = []
    for (cls, n_own, _), members in port_members.items():
        dynamic_ports = [p.name for p in members[0][1].ports() if members[0][1].port_vector(p.name) is None]
        cols = {
            port: np.array([columns.get(f"{name}.{port}", -1) for name, _, _ in members])
            for port in dynamic_ports
        }
        port_list.append((cls, [b for _, b, _ in members], np.array([i for _, _, i in members]), n_own, cols))

    _check_hooks(energy_members, port_members, np.array(rest, float), kinetic)

    R_total = _matrix(r_rows, r_cols, r_vals, (n, n))
    J_total = _matrix(j_rows, j_cols, j_vals, (n, n))
    if _max_abs(J_total + J_total.T) > 1e-12 * _max_abs(J_total):
        raise InterconnectionError("a block's J is not skew-symmetric", model.name)
    if _max_abs(R_total - R_total.T) > 1e-12 * _max_abs(R_total):
        raise InterconnectionError("a block's R is not symmetric", model.name)

    # where each block's parts sit in the plan's groups: (group index, row)
    groups = [{k: g for g, k in enumerate(members)} for members in (energy_members, dissipation_members, port_members)]
    layout = [BlockLayout(name, block, idx, len(block.states()),
                          tuple((groups[0][k], row) for k, row in in_energy),
                          tuple((groups[1][k], row) for k, row in in_dissipation),
                          None if in_ports is None else (groups[2][in_ports[0]], in_ports[1]))
              for name, block, idx, in_energy, in_dissipation, in_ports in layout]

    plan = build_plan(
        x_rest=np.array(rest, float),
        kinetic=np.array(kinetic, dtype=int),
        mass=_matrix(m_rows, m_cols, m_vals, (len(kinetic), len(kinetic))),
        stiffness=_matrix(k_rows, k_cols, k_vals, (n, n)),
        J=J_total,
        R=R_total,
        port_matrix=_matrix(p_rows, p_cols, p_vals, (n, n_ports)),
        connection=connection,
        input_map=input_map,
        energy_members=energy_list,
        port_members=port_list,
        dissipation_members=[(cls, [p for p, _, _ in m], np.array([a for _, a, _ in m]), np.array([i for _, _, i in m]))
                             for (cls, _, _), m in dissipation_members.items()],
    )
    return PortHamiltonianSystem(
        plan=plan,
        state_names=names,
        state_units=units,
        state_descriptions=texts,
        input_names=inputs,
        input_units=input_units,
        output_units=output_units,
        scale_sources=scale_sources,
        rate_pairs=rate_pairs,
        blocks=block_slices,
        layout=layout,
        resistive_ports=resistive,
    )


def _check_hooks(energy_members, port_members, x_rest: np.ndarray, kinetic: list[int]) -> None:
    """The nonlinear hooks of every block class, once at the rest state (shapes, finiteness)."""
    is_kinetic = np.zeros(x_rest.size, dtype=bool)
    is_kinetic[kinetic] = True
    for groups, energy in ((energy_members, True), (port_members, False)):
        for (cls, n_own, _), members in groups.items():
            idx = np.array([i for _, _, i in members])
            blocks = [b for _, b, _ in members]
            dynamic = [] if energy else [p.name for p in blocks[0].ports() if blocks[0].port_vector(p.name) is None]
            check_hooks(cls, cls.stack(blocks), [m for m, _, _ in members], x_rest[idx], n_own,
                        is_kinetic[idx[0]], energy=energy, dynamic_ports=dynamic)


def check_block_hooks(model: "Interconnection", names) -> None:
    """The nonlinear hooks of the blocks ``names`` once at the rest state, without assembling
    (their references must be bound; raises :class:`~phs_blocks.core.errors.BlockError`)."""
    groups: dict = defaultdict(list)
    for name in names:
        block = model.graph.nodes[name]["block"]
        dynamic = [p.name for p in block.ports() if block.port_vector(p.name) is None]
        if not (block.nonlinear_energy or dynamic):
            continue
        refs = block.references()
        w = [s.rest for s in block.states()] + [model.graph.nodes[model.partner(f"{name}.{r.name}")]["spec"].rest
                                                 for r in refs]
        kinetic = np.array([s.kinetic for s in block.states()] + [r.kinetic for r in refs], dtype=bool)
        groups[(type(block), len(block.states()), len(w))].append((name, block, w, kinetic, dynamic))
    for (cls, n_own, _), members in groups.items():
        params = cls.stack([b for _, b, _, _, _ in members])
        w = np.array([w for _, _, w, _, _ in members], float)
        check_hooks(cls, params, [m[0] for m in members], w, n_own, members[0][3],
                    energy=cls.nonlinear_energy, dynamic_ports=members[0][4])


def describe(model: "Interconnection") -> str:
    """The graph as text: blocks, power connections, shared states, inputs."""
    graph = model.graph
    blocks = list(model.blocks())
    n_states = sum(len(b.states()) for _, b in blocks)
    lines = [f"interconnection {model.name!r}: {len(blocks)} blocks, {n_states} states, "
             f"inputs: {', '.join(model.input_names) or 'none'}", "", "blocks:"]
    width = max((len(name) for name, _ in blocks), default=0)
    for name, block in blocks:
        ports = block.ports()
        used = sum(model.partner(f"{name}.{p.name}") is not None for p in ports)
        states = block.states()
        shown = ", ".join(s.name for s in states[:4]) + (", ..." if len(states) > 4 else "")
        lines.append(
            f"  {name:<{width}}  {type(block).__name__:<20} {len(states):>3} state{'s' if len(states) != 1 else ' '} ({shown}); "
            f"ports {used}/{len(ports)} in use"
        )
    lines += ["", "power connections (effort, flow):"]
    for a, b in model.edges("power"):
        p = graph.nodes[a]["spec"]
        lines.append(f"  {a} <-> {b}   ({p.effort[0]} {p.effort[1]}, {p.flow[0]} {p.flow[1]})")
    lines += ["", "shared states:"]
    for a, b in model.edges("identify"):
        ref, state = (a, b) if graph.nodes[a]["kind"] == "reference" else (b, a)
        lines.append(f"  {ref} == {state}   [{graph.nodes[state]['spec'].unit}]")
    lines += ["", "inputs:"]
    for name in model.input_names:
        node = f"input:{name}"
        ports = sorted(graph[node])
        lines.append(f"  {name} [{graph.nodes[node]['unit']}] -> {', '.join(ports)}")
    return "\n".join(lines)
