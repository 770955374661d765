"""The interconnection graph: blocks, their ports and states, and how they are connected.

The graph is plain networkx data a user can print, draw and check before assembly. Node names
are ``"block"`` for blocks and ``"block.item"`` for their ports, states and references. Edges:

* ``has``: a block and its items;
* ``power``: two ports connected by power-conserving feedback (the port taking an effort as
  input receives minus the other's output);
* ``identify``: a reference bound to the state it shares;
* ``input``: a port exposed as an input of the assembled system (node ``"input:<name>"``).
"""

from __future__ import annotations

from typing import Iterator

import networkx as nx

from ..core.block import Block, Port, Reference, State
from ..core.errors import InterconnectionError
from ..core.system import PortHamiltonianSystem
from ..core.block_checks import check_block


class Interconnection:
    """A model under construction: add blocks, connect ports and states, expose inputs.

    Examples
    --------
    >>> model = Interconnection()
    >>> model.add("beam", beam)
    >>> model.add("spring", TorsionalSpringDamper(k=0.5, c=1e-4))
    >>> model.connect("spring.q", "beam.psi[3]")      # a reference shares a state
    >>> model.connect("spring.p", "beam.p_psi[3]")
    >>> model.expose("beam.force[12]", "tip_force")   # an open port becomes an input
    >>> system = model.assemble()
    """

    def __init__(self, name: str = "model") -> None:
        self.name = name
        self.graph = nx.Graph()
        self._inputs: list[str] = []

    # -- building ------------------------------------------------------------------------
    def add(self, name: str, block: Block) -> str:
        """Add ``block`` under ``name``; returns the name.

        The block is checked against the block protocol first
        (:func:`~phs_blocks.core.block_checks.check_block`; the package's own classes are
        checked by its test suite and their parameters at construction).

        Raises
        ------
        BlockError
            For a block that breaks the protocol (naming the block and the problem).
        InterconnectionError
            For a name that is taken or malformed.
        """
        if not isinstance(block, Block):
            raise InterconnectionError(f"{type(block).__name__} is not a Block", name)
        if not isinstance(name, str) or not name or any(c.isspace() for c in name) or name.startswith("input:"):
            raise InterconnectionError("block names must be non-empty, without spaces", repr(name))
        if name in self.graph:
            raise InterconnectionError("a block of this name is already in the graph", name)
        check_block(block, name, trust_shipped=True)
        self.graph.add_node(name, kind="block", block=block)
        items: list[tuple[str, State | Port | Reference]] = (
            [(s.name, s) for s in block.states()]
            + [(r.name, r) for r in block.references()]
            + [(p.name, p) for p in block.ports()]
        )
        seen: set[str] = set()
        for item, spec in items:
            if item in seen:
                raise InterconnectionError(f"the block declares {item!r} twice", name)
            seen.add(item)
            kind = {State: "state", Reference: "reference", Port: "port"}[type(spec)]
            node = f"{name}.{item}"
            self.graph.add_node(node, kind=kind, spec=spec, block=name, item=item)
            self.graph.add_edge(name, node, kind="has")
        return name

    def replace(self, name: str, block: Block) -> None:
        """Swap the block called ``name`` for one with the same interface (new parameters),
        keeping every connection; the next :meth:`assemble` uses it."""
        if name not in self.graph or self.graph.nodes[name]["kind"] != "block":
            raise InterconnectionError("no such block", name)
        old: Block = self.graph.nodes[name]["block"]

        def interface(b: Block):
            return ([(s.name, s.unit, s.kinetic) for s in b.states()], list(b.references()),
                    [(p.name, p.effort, p.flow, p.input) for p in b.ports()])

        if type(block) is not type(old) or interface(block) != interface(old):
            raise InterconnectionError("the new block must have the same class, states, references and ports", name)
        if block == old:
            return
        check_block(block, name, trust_shipped=True)
        self.graph.nodes[name]["block"] = block
        for s in block.states():
            self.graph.nodes[f"{name}.{s.name}"]["spec"] = s
        for p in block.ports():
            self.graph.nodes[f"{name}.{p.name}"]["spec"] = p

    def connect(self, a: str, b: str) -> None:
        """Connect two ports, or bind a reference to the state it shares (either order)."""
        ka, kb = self._kind(a), self._kind(b)
        if {ka, kb} == {"port"}:
            self._connect_ports(a, b)
        elif {ka, kb} == {"reference", "state"}:
            ref, state = (a, b) if ka == "reference" else (b, a)
            self._identify(ref, state)
        else:
            raise InterconnectionError(
                f"cannot connect a {ka} to a {kb}: connect two ports, or a reference to a state",
                f"{a} <-> {b}",
            )

    def expose(self, port: str, input_name: str) -> None:
        """Expose a port as the system input ``input_name`` (ports may share an input).

        A port that takes an effort as input (a force, a torque, a voltage) may also be
        connected to one other port: the input then adds to the effort the partner applies
        (a tip force on a node a spring-damper is attached to). Other ports must be open.
        """
        if self._kind(port) != "port":
            raise InterconnectionError("only ports can be exposed as inputs", port)
        spec: Port = self.graph.nodes[port]["spec"]
        if not isinstance(input_name, str) or not input_name or any(c.isspace() for c in input_name):
            raise InterconnectionError(f"input names must be non-empty, without spaces, got {input_name!r}", port)
        self._ensure_free(port, allow="power" if spec.input == "effort" else None)
        if spec.resistance:
            raise InterconnectionError("a resistive port must be connected to another port", port)
        node = f"input:{input_name}"
        if node in self.graph:
            unit = self.graph.nodes[node]["unit"]
            if unit != spec.input_quantity[1]:
                raise InterconnectionError(
                    f"input {input_name!r} is in {unit}, this port takes {spec.input_quantity[1]}", port
                )
        else:
            self.graph.add_node(node, kind="input", name=input_name, unit=spec.input_quantity[1],
                                quantity=spec.input_quantity[0], output_unit=spec.output_quantity[1],
                                output_quantity=spec.output_quantity[0])
            self._inputs.append(input_name)
        self.graph.add_edge(port, node, kind="input")

    # -- queries ---------------------------------------------------------------------------
    def blocks(self) -> Iterator[tuple[str, Block]]:
        """``(name, block)`` in the order they were added."""
        for node, data in self.graph.nodes(data=True):
            if data["kind"] == "block":
                yield node, data["block"]

    @property
    def input_names(self) -> list[str]:
        return list(self._inputs)

    def partner(self, node: str) -> str | None:
        """What a port, reference or state node is connected to (None if open): the other port
        or the shared state first, else the input node (``"input:<name>"``)."""
        found = None
        for other, edge in self.graph[node].items():
            if edge["kind"] in ("power", "identify"):
                return other
            if edge["kind"] == "input":
                found = other
        return found

    def input_of(self, port: str) -> str | None:
        """The name of the system input a port is exposed as, or None."""
        for other, edge in self.graph[port].items():
            if edge["kind"] == "input":
                return self.graph.nodes[other]["name"]
        return None

    def edges(self, kind: str) -> list[tuple[str, str]]:
        return [(a, b) for a, b, d in self.graph.edges(data=True) if d["kind"] == kind]

    def check(self) -> None:
        """Raise :class:`InterconnectionError` if the graph cannot be assembled."""
        problems = []
        for node, data in self.graph.nodes(data=True):
            if data["kind"] == "port" and data["spec"].required and self.partner(node) is None:
                problems.append((node, "required port is not connected (connect it or expose it as an input)"))
            if data["kind"] == "reference" and self.partner(node) is None:
                problems.append((node, "reference is not bound to a state"))
        if problems:
            node, reason = problems[0]
            more = f" (and {len(problems) - 1} more problems)" if len(problems) > 1 else ""
            raise InterconnectionError(reason + more, node)

    def assemble(self) -> PortHamiltonianSystem:
        """Check the graph and assemble the whole port-Hamiltonian system."""
        from .assemble import assemble

        return assemble(self)

    def describe(self) -> str:
        """Blocks, power connections, state identifications and inputs, as text."""
        from .assemble import describe

        return describe(self)

    def __str__(self) -> str:
        return self.describe()

    # -- internals -------------------------------------------------------------------------
    def _kind(self, node: str) -> str:
        if node not in self.graph:
            block = node.rsplit(".", 1)[0]
            hint = ""
            if block in self.graph and self.graph.nodes[block]["kind"] == "block":
                items = [self.graph.nodes[n]["item"] for n in self.graph[block]]
                hint = f"; {block} has: {', '.join(items[:12])}{', ...' if len(items) > 12 else ''}"
            raise InterconnectionError(f"no such port, state or reference{hint}", node)
        return self.graph.nodes[node]["kind"]

    def _ensure_free(self, node: str, allow: str | None = None) -> None:
        """Refuse a node that is already connected (``allow``: an edge kind it may already have)."""
        for other, edge in self.graph[node].items():
            if edge["kind"] in ("power", "identify", "input") and edge["kind"] != allow:
                raise InterconnectionError(f"already connected to {other}", node)

    def _connect_ports(self, a: str, b: str) -> None:
        pa: Port = self.graph.nodes[a]["spec"]
        pb: Port = self.graph.nodes[b]["spec"]
        where = f"{a} <-> {b}"
        if a == b:
            raise InterconnectionError("a port cannot be connected to itself", a)
        if pa.effort[1] != pb.effort[1] or pa.flow[1] != pb.flow[1]:
            raise InterconnectionError(
                f"units differ: ({pa.effort[1]}, {pa.flow[1]}) against ({pb.effort[1]}, {pb.flow[1]})", where
            )
        if pa.input == pb.input:
            raise InterconnectionError(f"both ports take the {pa.input} as input (causality conflict)", where)
        if pa.resistance and pb.resistance:
            raise InterconnectionError("two resistive ports form an algebraic loop", where)
        self._ensure_free(a, allow="input" if pa.input == "effort" else None)
        self._ensure_free(b, allow="input" if pb.input == "effort" else None)
        self.graph.add_edge(a, b, kind="power")

    def _identify(self, ref: str, state: str) -> None:
        r: Reference = self.graph.nodes[ref]["spec"]
        s: State = self.graph.nodes[state]["spec"]
        where = f"{ref} == {state}"
        if s.kinetic and not r.kinetic:
            raise InterconnectionError("momentum states cannot be shared; share a displacement (or declare "
                                       "the reference kinetic=True to add mass or damping to it)", where)
        if r.kinetic and not s.kinetic:
            raise InterconnectionError("a kinetic reference binds a momentum state", where)
        if r.unit != s.unit:
            raise InterconnectionError(f"units differ: {r.unit} against {s.unit}", where)
        if self.graph.nodes[ref]["block"] == self.graph.nodes[state]["block"]:
            raise InterconnectionError("a block cannot reference its own state", where)
        self._ensure_free(ref)
        self.graph.add_edge(ref, state, kind="identify")
