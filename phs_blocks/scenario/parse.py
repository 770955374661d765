"""From a scenario mapping (the YAML format, see docs/scenario-reference.md) to a validated
:class:`~.spec.Scenario`: every key checked, errors with the key path and ``file:line``.

The inputs and signals are read by :mod:`.signal_section`, the ``controller`` section by
:mod:`.controller_section`; this module reads the rest and checks the whole graph once.
"""

from __future__ import annotations

import re
from dataclasses import MISSING
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

from ..core.errors import InterconnectionError, LayoutError, ParameterError, PhsBlocksError, ScenarioError
from ..interconnect import Chamber, check_layout
from ..interconnect.assemble import check_block_hooks
from ..interconnect.hasel import COUPLINGS, POSITION_TOL
from ..simulate.signals import Signal, Sine, Square
from .build import interconnection
from .controller_section import parse_controller
from .schema import Reader, check_magnitude, is_number, is_sequence, suggest
from .sections import (
    CHAMBER_PARAMETERS,
    MAX_ELEMENTS,
    MAX_OUTPUTS,
    MAX_STEPS,
    NONNEGATIVE_PARAMETERS,
    THEORIES,
    TIP_FORCE,
    TIP_MOMENT,
    BeamSpec,
    SheetSpec,
    SimulationSpec,
)
from .signal_section import NAME, parse_inputs, parse_signal
from .user_blocks import RESERVED, BlockSpec, field_kind, load_class, make_block, parameter_fields

if TYPE_CHECKING:
    from .spec import Scenario

__all__ = ["parse_scenario", "parse_simulation", "parse_signal", "METHOD_NAMES"]

#: Values of ``simulation.method``.
METHOD_NAMES = ("radau", "discrete_gradient")

_TOP_KEYS = {"name", "description", "beam", "sheet", "chamber_defaults", "chambers", "blocks", "connections",
             "expose", "inputs", "simulation", "controller"}


def parse_scenario(cls: type[Scenario], data: Mapping[str, Any], source: str | None = None,
                   folder: str | None = None) -> Scenario:
    """Validate ``data`` into a scenario of class ``cls`` (:class:`~.spec.Scenario`, which calls
    this from :meth:`~.spec.Scenario.from_dict`).

    ``source`` is its file (lines, relative paths), ``folder`` where user block modules are
    looked up first (default: ``source``'s folder, else the working folder).

    Raises
    ------
    ScenarioError
        With the key path, the reason and ``file:line``.
    """
    # A mapping read from YAML knows its lines; a plain one only its file.
    top = Reader(data, "", source, 1 if hasattr(data, "lines") else None).allow(_TOP_KEYS)
    if folder is None:
        folder = str(Path(source).resolve().parent) if source else str(Path.cwd())
    name = top.string("name", Path(source).stem if source else "scenario")
    description = top.string("description", "")
    if top.has("beam") and top.has("sheet"):
        top.fail("give either 'beam' (large-scale model) or 'sheet' (low-scale model), not both", "sheet")
    if not top.has("beam") and not top.has("sheet"):
        typo = top.typo_of("beam", "sheet")
        if typo is not None:
            top.fail(f"unknown key; did you mean {suggest(typo, ['beam', 'sheet'])!r}? (the structure, "
                     "'beam' or 'sheet', is missing)", typo)
        top.fail("missing the structure: a 'beam' (large-scale model) or a 'sheet' (low-scale model)")
    inputs = parse_inputs(top.mapping("inputs", required=True), source)
    expose = _expose(top)
    chambers = _chambers(top, inputs, {n for _, n in expose})
    beam = sheet = None
    if top.has("beam"):
        beam = _beam(top.mapping("beam"), chambers, [line for _, _, line in top.items("chambers")])
    else:
        sheet = _sheet(top.mapping("sheet"), len(chambers))
        for tip in (TIP_FORCE, TIP_MOMENT):
            if tip in inputs:
                top.fail(f"the low-scale model has no tip; remove '{tip}'", "inputs")
    blocks = _blocks(top, folder)
    connections = _connections(top)
    used = {c.input for c in chambers} | ({TIP_FORCE, TIP_MOMENT} if beam is not None else set()) | {n for _, n in expose}
    for input_name in inputs:
        if input_name not in used:
            top.mapping("inputs").fail("input is not used by any chamber" + (" or exposed port" if expose else ""),
                                       input_name)
    simulation = _simulation(top.mapping("simulation", required=True))
    _check_run_size(top, inputs, simulation)
    controller = None
    if top.has("controller"):
        controller = parse_controller(top.mapping("controller"), chambers, beam is not None, source)
    top.finish()
    scenario = cls(
        name=name,
        description=description,
        beam=beam,
        sheet=sheet,
        chambers=chambers,
        inputs=tuple(inputs.items()),
        simulation=simulation,
        source=source,
        blocks=blocks,
        connections=connections,
        expose=expose,
        controller=controller,
    )
    if blocks or connections or expose:
        _check_graph(top, scenario)
    return scenario


# -- blocks, connections, expose -------------------------------------------------------------
def _blocks(top: Reader, folder: str) -> tuple[BlockSpec, ...]:
    section = top.mapping("blocks")
    if section is None:
        return ()
    out = []
    for name in section.data:
        if not isinstance(name, str) or not NAME.match(name):
            section.fail("block names must be identifiers (letters, digits, _; not starting with a digit)", name)
        if RESERVED.match(name):
            section.fail(f"{name!r} is a block of the actuator itself; choose another name", name)
        r = section.mapping(name)
        text = r.string("class", required=True)
        try:
            cls = load_class(text, folder)
        except PhsBlocksError as err:
            r.fail(err.message, "class")
        known = parameter_fields(cls)
        values = []
        for key in r.data:
            if key == "class":
                continue
            if key not in known:
                hint = suggest(str(key), known)
                extra = f"; did you mean {hint!r}?" if hint else ""
                r.fail(f"{cls.__name__} has no parameter {key!r}{extra} (parameters: {', '.join(known) or 'none'})",
                       key)
            values.append((key, _parameter(r, key, field_kind(cls, key))))
        missing = [k for k, default in known.items() if default is MISSING and k not in r.data]
        if missing:
            r.fail(f"missing parameter {missing[0]!r} of {cls.__name__} (parameters: {', '.join(known)})")
        spec = BlockSpec(name, text, tuple(values), folder)
        make_block(spec, r.where)
        out.append(spec)
    return tuple(out)


def _parameter(r: Reader, key: str, kind: str) -> Any:
    """A block parameter: numbers as floats (integers for ``int`` fields), strings, booleans,
    lists as tuples of numbers (or of lists of numbers)."""
    value = r.raw(key)
    if kind == "bool" or isinstance(value, bool):
        if not isinstance(value, bool):
            r.fail(f"expected true or false, got {value!r}", key)
        return value
    if kind == "int":
        if not (is_number(value) and float(value).is_integer()):
            r.fail(f"expected an integer, got {value!r}", key)
        return int(value)
    if isinstance(value, str):
        return value
    if is_number(value):
        return r.number(key)
    if is_sequence(value):
        if all(is_sequence(v) for v in value) and value:
            return tuple(Reader({i: v}, r.key_path(key), r.source, r.line).numbers(i) for i, v in enumerate(value))
        return r.numbers(key)
    r.fail("expected a number, a string or a list of numbers", key)


def _connections(top: Reader) -> tuple[tuple[str, str], ...]:
    out = []
    for i, item, line in top.items("connections"):
        if not (is_sequence(item) and len(item) == 2 and all(isinstance(v, str) for v in item)):
            raise ScenarioError('expected a pair of endpoints, e.g. ["spring.q", "beam.v[tip]"] (quoted: [ ] inside '
                                "a flow list is YAML syntax)", f"connections[{i}]",
                                f"{top.source}:{line}" if top.source and line else top.source)
        out.append((item[0], item[1]))
    return tuple(out)


def _expose(top: Reader) -> tuple[tuple[str, str], ...]:
    r = top.mapping("expose")
    if r is None:
        return ()
    out = []
    for port in r.data:
        if not isinstance(port, str):
            r.fail("keys are ports, e.g. spring.tip")
        name = r.string(port)
        if not NAME.match(name):
            r.fail("input names must be identifiers (letters, digits, _; not starting with a digit)", port)
        out.append((port, name))
    return tuple(out)


def _check_graph(top: Reader, scenario: Scenario) -> None:
    """Wire and assemble the graph once: connections, exposures and the blocks' hooks, with the
    key path and line of what fails."""
    def where(section: str, key) -> str | None:
        reader = top
        for part in section.split("."):
            if reader is None or not reader.has(part):
                return top.where(None)
            value = reader.raw(part)
            if not isinstance(value, Mapping):
                lines = getattr(value, "lines", None)
                if lines is not None and isinstance(key, int) and key < len(lines):
                    return f"{top.source}:{lines[key]}" if top.source else None
                return reader.where(part)
            reader = reader.mapping(part)
        return reader.where(key)

    model = interconnection(scenario, where)
    try:
        model.check()
        check_block_hooks(model, [b.name for b in scenario.blocks])
    except InterconnectionError as err:
        names = [b.name for b in scenario.blocks]
        node = (err.path or "").split(" ")[0]
        owner = next((n for n in names if node.split(".")[0] == n), None)
        if owner is not None:
            item = node.split(".", 1)[1] if "." in node else None
            message = f"{item}: {err.message}" if item else err.message
            raise ScenarioError(message, f"blocks.{owner}", where(f"blocks.{owner}", None)) from None
        raise ScenarioError(f"{err.path}: {err.message}" if err.path else err.message, "connections",
                            top.where("connections")) from None


def _chamber_values(r: Reader, base: dict[str, float]) -> dict[str, float]:
    values = dict(base)
    for key in CHAMBER_PARAMETERS:
        if r.has(key):
            zero_ok = key in NONNEGATIVE_PARAMETERS
            values[key] = r.number(key, nonnegative=zero_ok, positive=not zero_ok)
    return values


def _chambers(top: Reader, inputs: Mapping[str, Signal], exposed: set[str]) -> tuple[Chamber, ...]:
    defaults = top.mapping("chamber_defaults")
    base: dict[str, float] = {}
    if defaults is not None:
        defaults.allow(set(CHAMBER_PARAMETERS) | {"eta", "input", "coupling"})
        base = _chamber_values(defaults, {})
        for key in ("eta", "input"):
            if defaults.has(key):
                base[key] = defaults.number(key, positive=True) if key == "eta" else defaults.string(key)
        if defaults.has("coupling"):
            base["coupling"] = _coupling(defaults)
        defaults.finish()
    entries = top.items("chambers", required=True)
    if not entries and not top.has("beam"):
        top.fail("at least one chamber is needed (a bare strip under tip loads needs a 'beam')", "chambers")
    chambers = []
    voltages = [n for n in inputs if n not in (TIP_FORCE, TIP_MOMENT) and n not in exposed]
    for i, item, line in entries:
        r = Reader(item, f"chambers[{i}]", top.source, line).allow(
            set(CHAMBER_PARAMETERS) | {"start", "eta", "input", "coupling"})
        values = _chamber_values(r, base)
        coupling = _coupling(r) if r.has("coupling") else base.get("coupling", "absolute")
        start = r.number("start", required=True, nonnegative=True)
        eta = r.number("eta", base.get("eta", 1.0), positive=True)
        input_name = r.string("input", base.get("input"))
        if input_name is None:
            if len(voltages) == 1:
                input_name = voltages[0]
            else:
                r.missing("input", "missing required key (which input drives this chamber)")
        if input_name not in inputs:
            defined = ", ".join(voltages) or "none"
            r.fail(f"input {input_name!r} is not defined under 'inputs' (defined: {defined})", "input")
        if input_name in (TIP_FORCE, TIP_MOMENT):
            r.fail(f"'{input_name}' drives the beam's tip, not a chamber", "input")
        if coupling == "relative" and top.has("sheet"):
            r.fail("the low-scale model's chambers each have their own angle: the coupling must be absolute",
                   "coupling" if r.has("coupling") else None)
        r.finish()
        values = {k: v for k, v in values.items() if k in CHAMBER_PARAMETERS}
        values["coupling"] = coupling
        L_p, L_v = values.get("L_p", Chamber.L_p), values.get("L_v", Chamber.L_v)
        if L_p <= L_v:
            r.fail(f"L_p ({L_p:g} m) must exceed L_v ({L_v:g} m): the passive "
                   "compartment is a triangle on the bottom film", "L_p" if r.has("L_p") else None)
        try:
            chamber = Chamber(start=start, eta=eta, input=input_name, **values)
        except ParameterError as err:
            field = (err.path or "").rsplit(".", 1)[-1]
            r.fail(err.message, field if r.has(field) else None)
        chambers.append(chamber)
    return tuple(chambers)


_BEAM_KEYS = {"length", "width", "thickness", "area", "inertia", "density", "youngs_modulus", "rayleigh",
              "nodes", "max_element_length", "theory"}


def _coupling(r: Reader) -> str:
    value = r.string("coupling")
    if value not in COUPLINGS:
        r.fail(f"must be one of {', '.join(COUPLINGS)}, got {value!r}", "coupling")
    return value


def _beam(r: Reader, chambers: tuple[Chamber, ...], chamber_lines: list) -> BeamSpec:
    r.allow(_BEAM_KEYS)
    length = r.number("length", required=True, positive=True)
    width = r.number("width", positive=True)
    thickness = r.number("thickness", positive=True)
    area = r.number("area", positive=True)
    inertia = r.number("inertia", positive=True)
    if area is None or inertia is None:
        if width is None or thickness is None:
            missing = "area" if area is None else "inertia"
            typo = r.typo_of(missing, "width", "thickness")
            if typo is not None:
                r.fail(f"unknown key; did you mean {suggest(typo, [missing, 'width', 'thickness'])!r}? (give "
                       f"'{missing}' or both 'width' and 'thickness')", typo)
            r.fail(f"give '{missing}' or both 'width' and 'thickness'", missing)
    A = area if area is not None else width * thickness
    I = inertia if inertia is not None else width * thickness**3 / 12
    rho = r.number("density", required=True, positive=True)
    E = r.number("youngs_modulus", required=True, positive=True)
    theory = r.string("theory", "linear")
    if theory not in THEORIES:
        r.fail(f"must be one of {', '.join(THEORIES)}, got {theory!r}", "theory")
    a_M = a_K = 0.0
    rayleigh = r.mapping("rayleigh")
    if rayleigh is not None:
        rayleigh.allow({"a_M", "a_K"})
        a_M = rayleigh.number("a_M", 0.0, nonnegative=True)
        a_K = rayleigh.number("a_K", 0.0, nonnegative=True)
        rayleigh.finish()
    nodes = r.numbers("nodes")
    max_element = r.number("max_element_length", positive=True)
    if nodes is not None and max_element is not None:
        r.fail("give either 'nodes' or 'max_element_length', not both", "max_element_length")
    if nodes is None and max_element is None:
        typo = r.typo_of("nodes", "max_element_length")
        if typo is not None:
            r.fail(f"unknown key; did you mean {suggest(typo, ['nodes', 'max_element_length'])!r}? (the mesh, "
                   "'nodes' or 'max_element_length', is missing)", typo)
        r.fail("give the mesh: 'nodes' (m) or 'max_element_length' (m)")
    if nodes is not None and len(nodes) - 1 > MAX_ELEMENTS:
        r.fail(f"{len(nodes) - 1} elements; a beam may have at most {MAX_ELEMENTS}", "nodes")
    if max_element is not None and length / max_element > MAX_ELEMENTS:
        r.fail(f"a {length:g} m beam in elements of at most {max_element:g} m needs "
               f"{length / max_element:.3g} elements; a beam may have at most {MAX_ELEMENTS}", "max_element_length")
    try:
        check_layout(length, chambers)
    except LayoutError as err:
        raise ScenarioError(err.message, err.path, _chamber_line(r, err.path, chamber_lines)) from None
    if nodes is not None:
        tol = POSITION_TOL * length
        if len(nodes) < 2 or abs(nodes[0]) > tol or abs(nodes[-1] - length) > tol:
            r.fail(f"nodes must run from 0 to the beam length {length:g} m", "nodes")
        if any(b <= a for a, b in zip(nodes, nodes[1:])):
            r.fail("nodes must be strictly increasing", "nodes")
        nodes = (0.0, *nodes[1:-1], length)
        try:
            check_layout(length, chambers, nodes)
        except LayoutError as err:
            raise ScenarioError(err.message + " (beam.nodes)", err.path, _chamber_line(r, err.path, chamber_lines)) from None
    r.finish()
    for derived, value in (("area", A), ("inertia", I)):
        problem = check_magnitude(value, positive=True)
        if problem:
            r.fail(f"the {derived} from width and thickness: {problem}", "thickness")
    spec = BeamSpec(length=length, E=E, rho=rho, A=A, I=I, a_M=a_M, a_K=a_K, nodes=nodes,
                    max_element_length=max_element, width=width, thickness=thickness, theory=theory)
    if max_element is not None and len(spec.mesh(chambers)) - 1 > MAX_ELEMENTS:
        r.fail(f"the generated mesh has {len(spec.mesh(chambers)) - 1} elements; a beam may have at most "
               f"{MAX_ELEMENTS}", "max_element_length")
    return spec


def _chamber_line(r: Reader, path: str, lines: list) -> str | None:
    """``file:line`` of the chamber a layout error names (``chambers[i]...``)."""
    match = re.match(r"chambers\[(\d+)\]", path or "")
    if r.source is None or match is None or not lines or lines[int(match.group(1))] is None:
        return r.source
    return f"{r.source}:{lines[int(match.group(1))]}"


def _per_chamber(r: Reader, key: str, n: int, default: float | None) -> tuple[float, ...]:
    if not r.has(key):
        if default is None:
            r.missing(key)
        return (default,) * n
    value = r.raw(key)
    if is_sequence(value):
        values = r.numbers(key)
        if len(values) != n:
            r.fail(f"expected one value per chamber ({n}), got {len(values)}", key)
    else:
        values = (r.number(key),) * n
    if any(v < 0 for v in values) or (key == "inertia" and any(v <= 0 for v in values)):
        r.fail("must be positive" if key == "inertia" else "must not be negative", key)
    for v in values:
        problem = check_magnitude(v, positive=True)
        if problem:
            r.fail(problem, key)
    return values


def _sheet(r: Reader, n: int) -> SheetSpec:
    r.allow({"inertia", "damping"})
    sheet = SheetSpec(inertia=_per_chamber(r, "inertia", n, None), damping=_per_chamber(r, "damping", n, 0.0))
    r.finish()
    return sheet


def _simulation(r: Reader) -> SimulationSpec:
    r.allow({"t_end", "output_interval", "rtol", "stages", "max_step", "method"})
    t_end = r.number("t_end", required=True, positive=True)
    interval = r.number("output_interval", required=True, positive=True)
    if interval > t_end:
        r.fail(f"output_interval ({interval:g} s) exceeds t_end ({t_end:g} s)", "output_interval")
    rtol = r.number("rtol", 1e-6, positive=True, below=1.0)
    if rtol < 1e-13:
        r.fail("rtol below 1e-13 is beyond double precision", "rtol")
    stages = None
    if r.has("stages"):
        stages = r.raw("stages")
        if stages not in (3, 5, 7) or isinstance(stages, bool):
            r.fail(f"stages must be 3, 5 or 7 (Radau IIA orders 5, 9, 13), got {stages!r}", "stages")
    max_step = r.number("max_step", float("inf"), positive=True, allow_inf=True)
    method = r.string("method", "radau")
    if method not in METHOD_NAMES:
        hint = suggest(method, METHOD_NAMES)
        extra = f"; did you mean {hint!r}?" if hint else ""
        r.fail(f"unknown method {method!r}{extra} (methods: {', '.join(METHOD_NAMES)})", "method")
    outputs = t_end / interval + 1
    if outputs > MAX_OUTPUTS:
        r.fail(f"{outputs:.3g} output instants over t_end {t_end:g} s; a run may write at most {MAX_OUTPUTS} "
               "(raise output_interval)", "output_interval")
    if t_end / max_step > MAX_STEPS:
        r.fail(f"t_end / max_step = {t_end / max_step:.3g} steps; a run may take at most {MAX_STEPS} "
               "(raise max_step)", "max_step")
    r.finish()
    return SimulationSpec(t_end=t_end, output_interval=interval, rtol=rtol, stages=stages, max_step=max_step,
                          method=method)


def parse_simulation(data: Mapping[str, Any], path: str = "") -> SimulationSpec:
    """Validate simulation settings (the ``simulation`` section's keys) given as a mapping."""
    return _simulation(Reader(data, path))


def _check_run_size(top: Reader, inputs: Mapping[str, Signal], simulation: SimulationSpec) -> None:
    """Refuse inputs that need more integration steps than a run may take: every jump or kink
    starts a new segment (one step at least), a sine needs two steps per period at least."""
    t_end = simulation.t_end
    needed = t_end / simulation.max_step
    section = top.mapping("inputs")
    for name, signal in inputs.items():
        if isinstance(signal, Square):
            own, key, why = 2 * t_end / signal.period, "period", "edges"
        elif isinstance(signal, Sine):
            own, key, why = 2 * t_end * signal.frequency, "frequency", "steps (two per period)"
        else:
            own, key, why = len(signal.breakpoints(t_end)), None, "breakpoints"
        if own > MAX_STEPS:
            section.mapping(name).fail(f"{own:.3g} {why} over t_end {t_end:g} s; a run may take at most "
                                       f"{MAX_STEPS} steps", key)
        needed += own
    if needed > MAX_STEPS:
        top.mapping("simulation").fail(f"the inputs and max_step need at least {needed:.3g} steps over t_end; "
                                       f"a run may take at most {MAX_STEPS}", "t_end")
