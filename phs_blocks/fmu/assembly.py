"""An FMU of an interconnection built in Python (``pb.build_fmu(model, path, inputs=...,
outputs=...)``): what the FMU carries in place of a scenario.

An :class:`Assembly` is the interconnection (pickled into ``resources/assembly.pkl``: its
blocks, their parameter values, the connections and exposed inputs), the inputs the FMU takes
with the signal each follows while the master does not set it, the outputs it gives and the
default experiment. Inside the FMU the pickle's classes are looked up in the FMU's own copy of
phs_blocks and of the user's modules (:class:`_Unpickler`), never in the host's.
"""

from __future__ import annotations

import copy
import hashlib
import io
import pickle
import sys
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

from ..core.errors import PhsBlocksError
from ..core.system import PortHamiltonianSystem
from ..interconnect import Interconnection
from ..scenario.parse import parse_simulation
from ..scenario.schema import suggest
from ..scenario.sections import SimulationSpec
from ..scenario.simulate_model import to_signal
from ..scenario.spec import load_scenario
from ..simulate.signals import Constant, Signal
from .variables import ENERGY_TEXT, Interface, Output, Variable, block_parameters, nominal_parameter, state_output

#: The interconnection inside the FMU's resources folder.
ASSEMBLY_FILE = "assembly.pkl"
SCENARIO_FILE = "scenario.yaml"
#: Outputs of the energy audit.
ENERGY_OUTPUTS = ("H", "E_supplied", "E_dissipated")
_FORMAT = 1


@dataclass(frozen=True)
class Assembly:
    """An interconnection as an FMU runs it (duck-typed like a scenario by :mod:`.model`).

    Attributes
    ----------
    name : str
    model : Interconnection
        Not compared: two assemblies are equal when their other fields and ``values`` are.
    inputs : tuple of (name, Signal)
        The FMU's inputs, in the assembled system's order, and their signals.
    outputs : tuple of str
        State names (momentum form), ``y_<input>``, ``H``, ``E_supplied``, ``E_dissipated``.
    simulation : SimulationSpec
        The default experiment (``t_end``, output interval, ``rtol``).
    values : tuple of (name, value)
        Block parameters changed from the model's (``spring.k``).
    """

    name: str
    model: Interconnection = field(compare=False, repr=False)
    inputs: tuple[tuple[str, Signal], ...]
    outputs: tuple[str, ...]
    simulation: SimulationSpec
    description: str = ""
    values: tuple[tuple[str, float], ...] = ()

    @property
    def signals(self) -> dict[str, Signal]:
        return dict(self.inputs)

    def build(self) -> PortHamiltonianSystem:
        return self.model.assemble()

    def digest(self) -> str:
        """SHA-256 of the pickled assembly (provenance, the FMU's identifier)."""
        return hashlib.sha256(pickle.dumps(self, protocol=4)).hexdigest()

    def with_parameters(self, interface, values: Mapping[str, float]) -> "Assembly":
        """The assembly with the block parameters in ``values`` (``block.field`` -> value)
        applied; values equal to their start are not applied.

        Raises
        ------
        PhsBlocksError
            Naming ``block.field`` when the block refuses a value.
        """
        changes: dict[str, dict[str, float]] = {}
        for p in interface.parameters:
            if p.target == "block" and p.name in values and values[p.name] != p.start:
                changes.setdefault(p.block, {})[p.field] = float(values[p.name])
        if not changes:
            return self
        model = copy.deepcopy(self.model)
        blocks = dict(model.blocks())
        for name, fields_ in changes.items():
            try:
                block = replace(blocks[name], **fields_)
            except PhsBlocksError as err:
                raise PhsBlocksError(err.message, f"{name}.{(err.path or '').rsplit('.', 1)[-1]}") from None
            except Exception as err:  # the user's __post_init__ refused the values
                raise PhsBlocksError(f"{type(blocks[name]).__name__} refused {fields_}: {type(err).__name__}: {err}",
                                     name) from None
            model.replace(name, block)
        done = dict(self.values)
        done.update({f"{b}.{k}": v for b, f in changes.items() for k, v in f.items()})
        return replace(self, model=model, values=tuple(sorted(done.items())))


def make_assembly(model: Interconnection, inputs: Sequence[str] | Mapping[str, Any] | None = None,
                  outputs: Sequence[str] | None = None, t_end: float = 1.0, **settings: Any) -> Assembly:
    """The assembly of ``model`` for an FMU (``model`` itself is not changed).

    Parameters
    ----------
    model : Interconnection
    inputs : sequence of names, or mapping name -> signal, optional
        The exposed inputs that become FMU inputs (default: all). With a mapping, the signal
        (as for :func:`phs_blocks.simulate`) is what the input follows while the master does
        not set it (``use_scenario_inputs``; else 0). Exposed inputs left out are held at 0.
    outputs : sequence of str, optional
        State names (``beam.v[12]``, ``spring.delta``; momenta as momenta), ``y_<input>``, ``H``,
        ``E_supplied``, ``E_dissipated`` (default: all of them).
    t_end : float
        Stop time of the default experiment (s).
    **settings
        The other ``simulation`` keys (``output_interval``, default ``t_end / 1000``, ``rtol``, ...).

    Raises
    ------
    PhsBlocksError
        For an unknown input or output (with a hint) or invalid settings.
    """
    if not isinstance(model, Interconnection):
        raise PhsBlocksError(f"expected a Scenario or an Interconnection, got {type(model).__name__}", "model")
    model = copy.deepcopy(model)
    exposed = model.input_names
    if inputs is None:
        chosen = {name: Constant(0.0) for name in exposed}
    elif isinstance(inputs, Mapping):
        chosen = {name: to_signal(value, f"inputs.{name}") for name, value in inputs.items()}
    elif isinstance(inputs, str):
        raise PhsBlocksError("give a list of input names (or a mapping name -> signal), not a string", "inputs")
    else:
        chosen = {name: Constant(0.0) for name in inputs}
    for name in chosen:
        if name not in exposed:
            hint = suggest(str(name), exposed)
            extra = f"; did you mean {hint!r}?" if hint else ""
            raise PhsBlocksError(f"the model has no input {name!r}{extra} (inputs: {', '.join(exposed) or 'none'})",
                                 f"inputs.{name}")
    for name in exposed:
        if name not in chosen:  # held at 0: the port is left open
            model.graph.remove_node(f"input:{name}")
            model._inputs.remove(name)
    system = model.assemble()
    valid = list(system.state_names) + [f"y_{n}" for n in system.input_names] + list(ENERGY_OUTPUTS)
    if outputs is None:
        outputs = valid
    elif isinstance(outputs, str):
        raise PhsBlocksError("give a list of output names, not a string", "outputs")
    for name in outputs:
        if name not in valid:
            hint = suggest(str(name), valid)
            extra = f"; did you mean {hint!r}?" if hint else ""
            raise PhsBlocksError(f"no output {name!r}{extra} (outputs: state names, y_<input>, H, E_supplied, "
                                 "E_dissipated)", f"outputs.{name}")
    if len(set(outputs)) != len(outputs):
        raise PhsBlocksError("an output is named twice", "outputs")
    data = {"t_end": t_end, **settings}
    if "output_interval" not in data and isinstance(t_end, (int, float)) and t_end > 0:
        data["output_interval"] = float(t_end) / 1000
    simulation = parse_simulation(data)
    return Assembly(model.name, model, tuple((n, chosen[n]) for n in system.input_names), tuple(outputs),
                    simulation)


def assembly_interface(assembly: Assembly, system: PortHamiltonianSystem):
    """The FMU variables of an assembly: its inputs, the outputs chosen, every real-valued field
    of every block as parameter ``block.field``, and ``<input>_nominal`` per input."""
    graph = assembly.model.graph
    inputs = []
    for name, unit in zip(system.input_names, system.input_units):
        ports = [n for n in graph.neighbors(f"input:{name}")]
        inputs.append(Variable(name, "input", unit, f"{graph.nodes[f'input:{name}']['quantity']} into "
                               f"{', '.join(ports)} (conjugate output: y_{name})", 0.0))
    outputs = []
    for name in assembly.outputs:
        if name in ENERGY_OUTPUTS:
            outputs.append(Output(name, "output", "J", ENERGY_TEXT[name], source=name))
        elif name.startswith("y_") and name[2:] in system.input_names:
            j = system.input_names.index(name[2:])
            outputs.append(Output(name, "output", system.output_units[j], f"output conjugate to {name[2:]}: "
                                  f"y*{name[2:]} is the power supplied through it", source="y", index=j))
        else:
            outputs.append(state_output(system, system.index(name)))
    parameters = []
    for block_name, block in assembly.model.blocks():
        values = {f.name: getattr(block, f.name) for f in fields(block) if f.init}
        parameters += block_parameters(block_name, type(block), values)
    t_end = assembly.simulation.t_end
    for name, unit in zip(system.input_names, system.input_units):
        parameters.append(nominal_parameter(name, unit, float(assembly.signals[name].magnitude(t_end))))
    return Interface(tuple(inputs), tuple(outputs), tuple(parameters))


# -- the file in the FMU ---------------------------------------------------------------------
class _Recorder(pickle.Unpickler):
    """Unpickles while noting every module a class is looked up in."""

    def __init__(self, data: bytes) -> None:
        super().__init__(io.BytesIO(data))
        self.modules: set[str] = set()

    def find_class(self, module: str, name: str) -> Any:
        self.modules.add(module)
        return super().find_class(module, name)


class _Unpickler(pickle.Unpickler):
    """Unpickles with ``phs_blocks`` read as this package (the FMU's copy) and each user module
    as its private name in the FMU."""

    def __init__(self, data: bytes, modules: Mapping[str, str]) -> None:
        super().__init__(io.BytesIO(data))
        self.renamed = {"phs_blocks": __name__.split(".")[0], **modules}

    def find_class(self, module: str, name: str) -> Any:
        top, dot, rest = module.partition(".")
        if top in self.renamed:
            module = self.renamed[top] + dot + rest
        return super().find_class(module, name)


def pickled_modules(assembly: Assembly) -> tuple[bytes, set[str]]:
    """The pickled assembly and every module its classes come from.

    Raises
    ------
    PhsBlocksError
        If the assembly cannot be pickled, or a class comes from ``__main__`` (a script).
    """
    try:
        data = pickle.dumps(assembly, protocol=4)
    except Exception as err:  # noqa: BLE001
        raise PhsBlocksError(f"the interconnection cannot be written into the FMU (pickled): "
                             f"{type(err).__name__}: {err}", "model") from None
    recorder = _Recorder(data)
    recorder.load()
    if "__main__" in recorder.modules:
        raise PhsBlocksError("a block class is defined in the script you run (__main__): an FMU can carry only "
                             "blocks from a module of their own; move the class into my_blocks.py and import it",
                             "model")
    return data, recorder.modules


def write_assembly(path: Path, data: bytes, modules: Mapping[str, str]) -> None:
    """``resources/assembly.pkl``: the format, the private names of the user modules, the pickle."""
    path.write_bytes(pickle.dumps((_FORMAT, dict(modules), data), protocol=4))


def read_assembly(path: Path) -> Assembly:
    """The assembly an FMU carries (its classes from this package and the FMU's user modules)."""
    version, modules, data = pickle.loads(path.read_bytes())
    if version != _FORMAT:
        raise PhsBlocksError(f"{path} is in format {version}, this code reads {_FORMAT}")
    return _Unpickler(data, modules).load()


def load_model(resources: Path):
    """What an FMU runs: the assembly in ``resources/assembly.pkl`` or the scenario in
    ``resources/scenario.yaml``."""
    if (resources / ASSEMBLY_FILE).is_file():
        return read_assembly(resources / ASSEMBLY_FILE)
    return load_scenario(resources / SCENARIO_FILE)


def user_top_modules(modules: set[str]) -> set[str]:
    """The top-level modules among ``modules`` that are neither phs_blocks, the standard library
    nor an installed distribution: the user's, which the FMU must carry."""
    import importlib.metadata

    distributions = importlib.metadata.packages_distributions()
    tops = {m.split(".")[0] for m in modules}
    return {t for t in tops if t != "phs_blocks" and t not in sys.stdlib_module_names and t not in distributions
            and t not in ("builtins", "copyreg")}
