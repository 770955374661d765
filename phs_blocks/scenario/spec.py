"""A scenario: a validated, immutable description of one experiment (picklable data).

:class:`Scenario` holds the structure (a beam or the low-scale sheet), the chambers, blocks of the
user's added to the graph, the named input signals, the simulation settings and an optional
controller. What is done with one is functions in other modules; its methods are one-line
conveniences over them:

* reading: :func:`load_scenario` (a file or a shipped name), :meth:`Scenario.from_dict`
  (:func:`.parse.parse_scenario`); writing: :meth:`Scenario.to_dict` (:mod:`.yaml_io`);
* changed copies, validated as a file is: :meth:`Scenario.replace`, :meth:`Scenario.with_values`
  (:mod:`.names`, the one parameter-naming rule);
* the model: :meth:`Scenario.interconnection`, :meth:`Scenario.build` (:mod:`.build`);
* running: :meth:`Scenario.simulate`, :meth:`Scenario.equilibrium` (:mod:`.simulation`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ..control import ControllerSpec
from ..core.errors import PhsBlocksError
from ..core.system import PortHamiltonianSystem
from ..interconnect import Chamber, Interconnection
from ..simulate import Result, SolverSettings
from ..simulate.signals import Signal
from . import build as _build
from . import cache as _cache
from . import simulation as _simulation
from .changes import replaced
from .key_paths import with_values
from .parse import parse_scenario
from .sections import BeamSpec, SheetSpec, SimulationSpec
from .shipped import resolve_scenario
from .user_blocks import BlockSpec
from .yaml_io import load_yaml_text, read_text, scenario_to_dict


@dataclasses.dataclass(frozen=True)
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
    controller: ControllerSpec | None = None

    # -- reading and writing ---------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str | None = None) -> Scenario:
        """Validate a mapping (the YAML format) into a scenario; errors name the key path.

        ``source`` is the file the mapping came from (for line numbers and relative paths).

        Raises
        ------
        ScenarioError
            With the key path, the reason and ``file:line``.
        """
        return parse_scenario(cls, data, source)

    def to_dict(self, relative_to: str | Path | None = None) -> dict[str, Any]:
        """The scenario as a mapping in the YAML format (:func:`.yaml_io.scenario_to_dict`)."""
        return scenario_to_dict(self, relative_to)

    def digest(self) -> str:
        """SHA-256 of the scenario's content (provenance for exports)."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True, default=float).encode()).hexdigest()

    # -- changed copies --------------------------------------------------------------------
    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed, validated by the rules of the scenario format
        (:func:`.changes.replaced`).

        A field is given as the object the scenario holds (``simulation=SimulationSpec(...)``,
        ``chambers=(Chamber(...), ...)``) or as its section of the YAML format: a mapping for
        ``simulation``, ``beam``, ``sheet`` or ``controller`` changes the keys it gives
        (``simulation={"t_end": 0.5}``); ``chambers`` takes a list of mappings, ``inputs``
        ``{name: signal or its mapping}``.

        Raises
        ------
        ScenarioError
            Naming the field for an unknown field or a value of the wrong kind
            (``simulation=5``), or the key path of what the change broke (``chambers[2].K_f``),
            as for a file.
        """
        return replaced(self, changes)

    def with_values(self, values: Mapping[str, float] | None = None, **named: float) -> Scenario:
        """A copy with physical parameters changed by name, validated
        (:func:`.key_paths.with_values`, the naming rule of :mod:`.names`: ``E``, ``K_f``, ``K_f_3``, ``chambers[2].K_f``, ``spring.k``).

        Examples
        --------
        >>> sc.with_values(K_f=2.5, a_K=0.02)
        >>> sc.with_values({"K_f_3": 2.0, "spring.k": 0.4})
        """
        return with_values(self, {**(values or {}), **named})

    def validate(self) -> None:
        """Check the scenario by the rules of the scenario format (raises
        :class:`~phs_blocks.core.errors.ScenarioError`)."""
        parse_scenario(type(self), self.to_dict(), None, folder=self.folder)

    # -- what it holds -----------------------------------------------------------------------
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

    @property
    def model(self) -> str:
        """``"large-scale"`` (beam) or ``"low-scale"`` (lumped sheet)."""
        return "large-scale" if self.beam is not None else "low-scale"

    @property
    def signals(self) -> dict[str, Signal]:
        """``{input name: signal}``."""
        return dict(self.inputs)

    @property
    def exposed_inputs(self) -> list[str]:
        """Inputs the ``expose`` section adds (in order, without repeats)."""
        return list(dict.fromkeys(name for _, name in self.expose))

    # -- conveniences ----------------------------------------------------------------------
    def interconnection(self, where: Callable[..., str | None] | None = None) -> Interconnection:
        """The interconnection graph (:func:`.build.interconnection`)."""
        return _build.interconnection(self, where)

    def build(self, *, reuse: bool = True) -> PortHamiltonianSystem:
        """The assembled port-Hamiltonian system (:func:`.build.build`; ``reuse=False``
        assembles it even when an earlier scenario of the same model was)."""
        return _build.build(self, reuse=reuse)

    def input_signals(self, system: PortHamiltonianSystem) -> list[Signal]:
        """Signals in the order of ``system.input_names`` (:func:`.build.input_signals`)."""
        return _build.input_signals(self, system)

    def simulate(self, progress: Callable[[float], None] | None = None, system: PortHamiltonianSystem | None = None,
                 *, settings: SolverSettings | None = None, x0: np.ndarray | None = None) -> Result:
        """Run the scenario, under its controller if it has one (:func:`.simulation.simulate`)."""
        return _simulation.simulate(self, progress, system, settings=settings, x0=x0)

    def equilibrium(self, inputs: Mapping[str, float] | None = None, system: PortHamiltonianSystem | None = None
                    ) -> Result:
        """The rest state under constant inputs (:func:`.simulation.equilibrium`)."""
        return _simulation.equilibrium(self, inputs, system)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario: a YAML file, or the name of a shipped scenario
    (``"paper-6-chambers-pulse"``, as on the command line).

    Raises
    ------
    ScenarioError
        With the key path, the reason and ``file:line``.
    PhsBlocksError
        For a file that does not exist and no shipped scenario of that name, a path that is no
        readable regular file (a folder, a FIFO), and an argument that is no path (``None``,
        ``""``, a number).
    """
    if path is None:
        raise PhsBlocksError("expected a scenario file or a shipped scenario's name, got None", "path")
    path = resolve_scenario(path)  # refuses None, an empty string and what is no path
    text = read_text(path)
    key = (str(path), text)
    kept = _cache.loaded(key)
    if kept is not None:
        return kept
    scenario = Scenario.from_dict(load_yaml_text(text, str(path)), source=str(path))
    if not scenario.blocks:  # a user's block module may change between loads: read it again
        _cache.keep_loaded(key, scenario)
    return scenario
