"""Scenarios: a validated, immutable description of one experiment, and what it runs.

A :class:`Scenario` is pure data (picklable): the structure (a beam or the low-scale sheet),
the chambers, blocks of the user's added to the graph, the named input signals and the
simulation settings. ``build()`` assembles the port-Hamiltonian system, ``simulate()`` runs it,
``to_dict()`` gives a mapping that :meth:`Scenario.from_dict` reads back to the same scenario.
``replace`` and ``with_values`` give changed copies, validated as a file is.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ..blocks import EulerBernoulliBeam, GeometricallyExactBeam
from ..core.system import PortHamiltonianSystem
from ..interconnect import Chamber, Interconnection, curling_actuator, low_scale_actuator, mesh_nodes
from ..simulate import Result, SolverSettings, simulate_system
from ..simulate.signals import SIGNAL_KINDS, Signal
from .blocks import BlockSpec, attach

TIP_FORCE = "tip_force"
TIP_MOMENT = "tip_moment"

#: ``beam.theory``: the linear Euler-Bernoulli strip of the paper, or the geometrically exact one.
THEORIES = {"linear": EulerBernoulliBeam, "geometrically_exact": GeometricallyExactBeam}

#: Limits on what one run may need, checked when a scenario is read (beyond them a run would
#: exhaust memory or never end): output instants (rows of results.csv), beam elements, and
#: integration steps (t_end / max_step, one per input edge or breakpoint, two per sine period).
MAX_OUTPUTS = 1_000_000
MAX_ELEMENTS = 2_000
MAX_STEPS = 1_000_000

#: Beam parameters (model.md names, fields of :class:`BeamSpec`), their units and meaning.
BEAM_PARAMETERS: dict[str, tuple[str, str]] = {
    "E": ("Pa", "Young's modulus of the strip"),
    "rho": ("kg/m3", "density of the strip"),
    "A": ("m2", "cross-section area of the strip"),
    "I": ("m4", "second moment of area of the strip"),
    "a_M": ("1/s", "Rayleigh damping, mass-proportional part (D = a_M M + a_K K)"),
    "a_K": ("s", "Rayleigh damping, stiffness-proportional part (D = a_M M + a_K K)"),
}

#: Physical parameters that may be zero; every other one must be positive.
NONNEGATIVE_PARAMETERS = frozenset({"beta", "a_M", "a_K"})

#: Chamber parameters (model.md names), their units and meaning.
CHAMBER_PARAMETERS: dict[str, tuple[str, str]] = {
    "L_p": ("m", "top film length"),
    "L_v": ("m", "bottom film length"),
    "L_e": ("m", "electrode length"),
    "X_h": ("m", "chamber height"),
    "w": ("m", "chamber width"),
    "h_f": ("m", "film thickness"),
    "eps_r": ("1", "relative permittivity"),
    "eps0": ("F/m", "vacuum permittivity"),
    "R": ("ohm", "source resistance"),
    "r": ("ohm", "drift resistance"),
    "L_ind": ("H", "drift inductance"),
    "K_l": ("N/m", "top-film stiffness"),
    "K_f": ("N m/rad", "fluid torsional stiffness"),
    "alpha": ("1", "input gain amplitude"),
    "beta": ("1", "input gain angular factor"),
}


@dataclass(frozen=True)
class BeamSpec:
    """The strip (SI units). ``nodes`` or ``max_element_length`` fixes the mesh; ``theory`` is
    ``"linear"`` (Euler-Bernoulli) or ``"geometrically_exact"`` (large rotations)."""

    length: float
    E: float
    rho: float
    A: float
    I: float
    a_M: float = 0.0
    a_K: float = 0.0
    nodes: tuple[float, ...] | None = None
    max_element_length: float | None = None
    width: float | None = None
    thickness: float | None = None
    theory: str = "linear"

    def mesh(self, chambers: tuple[Chamber, ...]) -> tuple[float, ...]:
        if self.nodes is not None:
            return self.nodes
        return mesh_nodes(self.length, chambers, self.max_element_length)

    def block(self, chambers: tuple[Chamber, ...]) -> EulerBernoulliBeam | GeometricallyExactBeam:
        return THEORIES[self.theory](
            nodes=self.mesh(chambers), E=self.E, I=self.I, rho=self.rho, A=self.A, a_M=self.a_M, a_K=self.a_K
        )


@dataclass(frozen=True)
class SheetSpec:
    """The low-scale model's lumped sheet: inertia (kg m^2) and damping (N m s/rad) per chamber."""

    inertia: tuple[float, ...]
    damping: tuple[float, ...]


@dataclass(frozen=True)
class SimulationSpec:
    """Time span (s), output interval (s) and solver settings of a run."""

    t_end: float
    output_interval: float
    rtol: float = 1e-6
    stages: int | None = None
    max_step: float = float("inf")
    method: str = "radau"

    def solver(self) -> SolverSettings:
        stages = self.stages or (5 if self.rtol >= 1e-5 else 7)
        return SolverSettings(rtol=self.rtol, stages=stages, max_step=self.max_step, method=self.method)


@dataclass(frozen=True)
class Scenario:
    """A validated experiment. Build with :func:`load_scenario` or :meth:`from_dict`."""

    name: str
    chambers: tuple[Chamber, ...]
    inputs: tuple[tuple[str, Signal], ...]
    simulation: SimulationSpec
    beam: BeamSpec | None = None
    sheet: SheetSpec | None = None
    description: str = ""
    source: str | None = None
    blocks: tuple[BlockSpec, ...] = ()
    connections: tuple[tuple[str, str], ...] = ()
    expose: tuple[tuple[str, str], ...] = ()
    controller: Any = None  # a ControllerSpec (phs_blocks.scenario.controller) or None

    # -- construction ----------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str | None = None) -> "Scenario":
        """Validate a mapping (the YAML format) into a scenario; errors name the key path.

        ``source`` is the file the mapping came from (for line numbers and relative paths).
        """
        from .parse import parse_scenario

        return parse_scenario(data, source)

    def to_dict(self, relative_to: str | Path | None = None) -> dict[str, Any]:
        """The scenario as a mapping in the YAML format (tables inline).

        ``relative_to``: the folder the mapping will be written to; a user block module found
        in the scenario's folder is then named by its file relative to it
        (``"../my_blocks.py:Spring"``), so the written file finds it.
        """
        out: dict[str, Any] = {"name": self.name}
        if self.description:
            out["description"] = self.description
        if self.beam is not None:
            b = self.beam
            beam: dict[str, Any] = {"length": b.length}
            if b.width is not None and b.thickness is not None:
                beam.update(width=b.width, thickness=b.thickness)
                if not np.isclose(b.A, b.width * b.thickness, rtol=1e-15):
                    beam["area"] = b.A
                if not np.isclose(b.I, b.width * b.thickness**3 / 12, rtol=1e-15):
                    beam["inertia"] = b.I
            else:
                beam.update(area=b.A, inertia=b.I)
            beam.update(density=b.rho, youngs_modulus=b.E, rayleigh={"a_M": b.a_M, "a_K": b.a_K})
            if b.theory != "linear":
                beam["theory"] = b.theory
            if b.nodes is not None:
                beam["nodes"] = list(b.nodes)
            else:
                beam["max_element_length"] = b.max_element_length
            out["beam"] = beam
        if self.sheet is not None:
            out["sheet"] = {"inertia": list(self.sheet.inertia), "damping": list(self.sheet.damping)}
        out["chambers"] = [
            {f.name: getattr(c, f.name) for f in fields(Chamber) if f.name != "coupling" or c.coupling != "absolute"}
            for c in self.chambers
        ]
        if self.blocks:
            out["blocks"] = {b.name: b.to_dict(relative_to) for b in self.blocks}
        if self.connections:
            out["connections"] = [list(pair) for pair in self.connections]
        if self.expose:
            out["expose"] = dict(self.expose)
        out["inputs"] = {name: signal_to_dict(s) for name, s in self.inputs}
        sim = {"t_end": self.simulation.t_end, "output_interval": self.simulation.output_interval,
               "rtol": self.simulation.rtol}
        if self.simulation.stages:
            sim["stages"] = self.simulation.stages
        if np.isfinite(self.simulation.max_step):
            sim["max_step"] = self.simulation.max_step
        if self.simulation.method != "radau":
            sim["method"] = self.simulation.method
        out["simulation"] = sim
        if self.controller is not None:
            out["controller"] = self.controller.to_dict()
        return out

    def digest(self) -> str:
        """SHA-256 of the scenario's content (provenance for exports)."""
        blob = json.dumps(self.to_dict(), sort_keys=True, default=float).encode()
        return hashlib.sha256(blob).hexdigest()

    def replace(self, **changes: Any) -> "Scenario":
        """A copy with some fields changed (``simulation=...``, ``chambers=...``), validated by
        the rules of the scenario format.

        Raises
        ------
        ScenarioError
            Naming the key path of what the change broke (``chambers[2].K_f``), as for a file.
        """
        new = replace(self, **changes)
        new.validate()
        return new

    def with_values(self, values: Mapping[str, float] | None = None, **named: float) -> "Scenario":
        """A copy with physical parameters changed by name, validated.

        Names: beam parameters (``E``, ``rho``, ``A``, ``I``, ``a_M``, ``a_K``); a chamber
        parameter alone sets every chamber (``K_f``), with a 1-based suffix one chamber
        (``K_f_3``, like the ``theta_3`` column) or as a key path, 0-based
        (``chambers[2].K_f``, the same chamber); a user block's as ``block.parameter``
        (``spring.k``).

        Examples
        --------
        >>> sc.with_values(K_f=2.5, a_K=0.02)
        >>> sc.with_values({"K_f_3": 2.0, "spring.k": 0.4})
        """
        from .names import apply_values, resolve_name

        changes = {**(values or {}), **named}
        return apply_values(self, [(resolve_name(name, self), value) for name, value in changes.items()])

    def validate(self) -> None:
        """Check the scenario by the rules of the scenario format (raises :class:`ScenarioError`)."""
        from .parse import parse_scenario

        parse_scenario(self.to_dict(), None, folder=self.folder)

    @property
    def folder(self) -> str | None:
        """The folder user block modules are looked up in first (the scenario file's)."""
        if self.blocks:
            return self.blocks[0].folder
        return str(Path(self.source).resolve().parent) if self.source else None

    def user_modules(self) -> dict[str, Path]:
        """``{module name: file or package folder}`` of the user's block classes (what an FMU of
        this scenario must carry)."""
        out: dict[str, Path] = {}
        for b in self.blocks:
            path = b.module_file()
            if path is not None:
                out[path.stem if path.is_file() else path.name] = path
        return out

    # -- model -----------------------------------------------------------------------------
    @property
    def model(self) -> str:
        """``"large-scale"`` (beam) or ``"low-scale"`` (lumped sheet)."""
        return "large-scale" if self.beam is not None else "low-scale"

    @property
    def signals(self) -> dict[str, Signal]:
        return dict(self.inputs)

    def interconnection(self, where=None) -> Interconnection:
        """The interconnection graph (printable, checkable) of this scenario: the actuator, then
        the ``blocks``, ``connections`` and ``expose`` of the scenario."""
        if self.beam is not None:
            beam = self.beam.block(self.chambers)
            model = curling_actuator(beam, self.chambers, tip_force=TIP_FORCE, name=self.name)
            if TIP_MOMENT in self.signals:
                model.expose(f"beam.{beam.tip_torque_port}", TIP_MOMENT)
            aliases = {"[tip]": f"[{beam.n_free_nodes}]"}
        else:
            model = low_scale_actuator(self.chambers, self.sheet.inertia, self.sheet.damping, name=self.name)
            aliases = {}
        if self.blocks or self.connections or self.expose:
            attach(model, self.blocks, self.connections, self.expose, aliases, *([where] if where else []))
        return model

    @property
    def exposed_inputs(self) -> list[str]:
        """Inputs the ``expose`` section adds (in order, without repeats)."""
        return list(dict.fromkeys(name for _, name in self.expose))

    def build(self) -> PortHamiltonianSystem:
        """Assemble the whole port-Hamiltonian system."""
        return self.interconnection().assemble()

    def input_signals(self, system: PortHamiltonianSystem) -> list[Signal]:
        """Signals in the order of ``system.input_names`` (an undefined ``tip_force`` or exposed
        input is zero)."""
        from ..simulate.signals import Constant

        signals = self.signals
        return [signals.get(name, Constant(0.0)) for name in system.input_names]

    def simulate(
        self,
        progress: Callable[[float], None] | None = None,
        system: PortHamiltonianSystem | None = None,
        *,
        settings: SolverSettings | None = None,
        x0: np.ndarray | None = None,
    ) -> Result:
        """Run the scenario's inputs over its time span; columns as docs/scenario-reference.md lists. With a
        ``controller`` section (and neither ``settings`` nor ``x0``), the closed loop
        (:func:`phs_blocks.scenario.controller.simulate_closed_loop`).

        ``system`` may be passed to reuse an assembled system of this scenario; ``settings``
        replace the solver settings of ``simulation``; ``x0`` is the initial state (momentum
        form, default the rest state).
        """
        from .columns import result_columns

        if self.controller is not None and settings is None and x0 is None:
            from .controller import simulate_closed_loop

            return simulate_closed_loop(self, system=system)
        system = system or self.build()
        sim = self.simulation
        traj = simulate_system(
            system, self.input_signals(system), sim.t_end, sim.output_interval, settings or sim.solver(),
            x0=x0, progress=progress
        )
        columns, units = result_columns(self, system, traj)
        info = dict(traj.stats, scenario=self.name, states=system.n_states)
        return Result(traj.time, columns, units, info, *self._shapes(system, traj.x))

    def _shapes(self, system: PortHamiltonianSystem, x: np.ndarray):
        """``(beam, centreline)`` of a :class:`Result`: the nodes and nodal ``(v, psi)`` (the
        linear beam's Hermite profile), and the centreline ``(x, y)`` of every node (m)."""
        if self.beam is None:
            return None, None
        block = self.beam.block(self.chambers)
        nodes = np.asarray(block.nodes)
        q = [system.index(f"beam.{k}[{i}]") for i in range(1, nodes.size) for k in ("v", "psi")]
        if isinstance(block, GeometricallyExactBeam):
            dofs = [system.index(f"beam.{k}[{i}]") for i in range(1, nodes.size) for k in ("u", "v", "psi")]
            return None, block.centreline(x[:, dofs])
        v = np.concatenate([np.zeros((x.shape[0], 1)), x[:, q[0::2]]], axis=1)
        return (nodes, x[:, q]), np.stack([np.broadcast_to(nodes, v.shape), v], axis=-1)

    def equilibrium(self, inputs: Mapping[str, float] | None = None, system: PortHamiltonianSystem | None = None
                    ) -> Result:
        """The rest state under constant inputs, reached quasi-statically from rest, as a one-row
        :class:`Result` with the columns of :meth:`simulate` (``time`` holds ``t_end``; the time
        integrals ``E_supplied`` and ``E_dissipated`` are NaN).

        ``inputs`` (name -> value) replaces the inputs' values at ``t_end`` (the default).
        Solved directly: Newton with continuation in the load
        (:func:`phs_blocks.simulate.equilibrium.solve_equilibrium`).
        """
        from ..simulate.equilibrium import solve_equilibrium
        from ..simulate.run import Trajectory
        from .columns import result_columns
        from ..core.errors import ScenarioError

        system = system or self.build()
        t_end = self.simulation.t_end
        values = {name: float(s.at(t_end)) for name, s in zip(system.input_names, self.input_signals(system))}
        for name, value in (inputs or {}).items():
            if name not in values:
                raise ScenarioError(f"no such input (inputs: {', '.join(system.input_names)})", name)
            values[name] = float(value)
        u = np.array([values[name] for name in system.input_names])
        eq = solve_equilibrium(system, u)
        nan = np.array([np.nan])
        traj = Trajectory(np.array([t_end]), eq.xt[None], eq.e[None], np.array([eq.H]), nan, nan, u[None],
                          eq.y[None], dict(eq.stats))
        columns, units = result_columns(self, system, traj)
        info = dict(eq.stats, scenario=self.name, states=system.n_states, equilibrium=True)
        return Result(traj.time, columns, units, info, *self._shapes(system, eq.xt[None]))


def signal_to_dict(signal: Signal) -> dict[str, Any]:
    """A signal as its scenario mapping ``{kind: ..., ...}``."""
    kind = next(k for k, cls in SIGNAL_KINDS.items() if type(signal) is cls)
    data = asdict(signal)
    if kind == "table":
        data = {"points": [list(p) for p in signal.points]}
    return {"kind": kind, **{k: (float(v) if isinstance(v, (int, float)) else v) for k, v in data.items()}}


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file.

    Raises
    ------
    ScenarioError
        With the key path, the reason and ``file:line``.
    """
    from .yaml_io import load_yaml

    path = Path(path)
    return Scenario.from_dict(load_yaml(path), source=str(path))
