"""The standalone FMU: the C engine and phs_blocks' FMI 2.0 / 3.0 wrappers compiled into the
FMU's binary (``engine/*.c``, ``engine/fmi/*.c``), the model a data file in ``resources/``, no
Python loaded, linked or needed on the host.

``resources/phs_model.bin`` is the engine's model file (the frozen plan, :mod:`phs_blocks.core.
engine_model`) with the FMU's entries added under ``fmu.``: the variables' names (text as int64
words of 8 bytes), the outputs as linear maps of the state, the efforts or the port outputs, the
parameters' start values and checks, every input's signal, the rest state, the tolerances'
scales and the settings (the format: docs/fmu.md). The model description has the same variables,
names, units, starts, descriptions, DefaultExperiment and provenance as the Python-hosted FMU's
(:mod:`.build`); ``sources/`` holds the C sources (FMI 2.0 ``SourceFiles``, FMI 3.0
``buildDescription.xml``) so that an importer can compile the FMU for its own platform.

A model qualifies when every block of it has its evaluation in the C engine (every shipped
block; a user block whose parts are constant matrices is data) and its inputs' signals are of the
scenario format (:func:`standalone_reason`).
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..core.engine_model import model_file, python_groups
from ..core.errors import PhsBlocksError
from ..core.paths import move_into_place
from ..engine.model_file import read, signal_entries, write
from ..simulate.run import TIME_TOL
from ..simulate.signals import Constant, engine_spec
from ..simulate.stepper import SNAP_TOL
from ..simulate.tolerances import tolerance_scales
from ..simulate.run import AUDIT_FACTOR
from .description import fmi_unit, finish_model_description, finish_model_description3
from .variables import Interface, check_value, variable_bounds

ENGINE = Path(__file__).resolve().parents[1] / "engine"
#: The C files of a standalone FMU: the engine, then the instance and the FMI wrapper.
ENGINE_SOURCES = tuple(sorted(p.name for p in ENGINE.glob("*.c")))
HEADERS = tuple(sorted(p.name for p in ENGINE.glob("*.h")))
FMI_SHARED = ("fmi/fmu_model.c",)
FMI_HEADERS = ("fmi/fmu_model.h", "fmi/fmi_common.h")
MODEL_FILE = "phs_model.bin"
#: fmu.version: the layout of the FMU's entries (fmu_model.c reads this one).
FORMAT = 2
#: Input changes smaller than this (relative) keep the held value (as the Python-hosted FMU).
INPUT_TOL = 1e-12
#: The energy audit is checked every this many communication steps.
AUDIT_EVERY = 256
#: The compiler flags of the binaries: only the fmi* functions exported, no FMA contraction.
FLAGS = ("-std=c99", "-O2", "-g0", "-ffp-contract=off", "-DPHS_API=")
OUTPUT_KINDS = {"state": 0, "effort": 1, "port": 2, "H": 3}
CHECKS = {None: 0, "nonnegative": 1, "positive": 2}
BOOLEAN = "use_scenario_inputs"
BOOLEAN_TEXT = ("inputs the master never sets follow the scenario's signals (false: they stay at their start "
                "value, 0)")


def c_sources(fmi_version: int) -> list[str]:
    """The C files of the binary, relative to ``engine/``."""
    return list(ENGINE_SOURCES) + list(FMI_SHARED) + [f"fmi/fmi{fmi_version}.c"]


def code_digest() -> str:
    """SHA-256 over the C sources a standalone FMU carries (both versions) and this module."""
    h = hashlib.sha256()
    for name in sorted(set(c_sources(2) + c_sources(3)) | set(HEADERS) | set(FMI_HEADERS)):
        h.update(name.encode() + b"\0" + (ENGINE / name).read_bytes() + b"\0")
    h.update(Path(__file__).read_bytes())
    return h.hexdigest()


def standalone_reason(subject: Any, system, interface: Interface) -> str | None:
    """Why ``subject`` (a scenario or an assembly) cannot be a standalone FMU, or None."""
    python = python_groups(system.plan)
    if python:
        return (f"block class(es) {', '.join(python)} have their evaluation in Python only (no C kernel): the "
                "FMU needs Python on the host")
    method = subject.simulation.method
    if method not in ("radau", "discrete_gradient"):
        return f"simulation.method {method!r} is not one of the engine's (radau, discrete_gradient)"
    if [v.name for v in interface.inputs] != list(system.input_names):
        return "the FMU's inputs are not the assembled system's"
    for v in interface.inputs:
        signal = subject.signals.get(v.name, Constant(0.0))
        spec, _ = engine_spec(signal, subject.simulation.t_end)
        if int(spec.kind) == 7:  # a callback: a signal class of one's own
            return f"the signal of input {v.name} ({type(signal).__name__}) is not of the scenario format"
    return None


def _text(strings: list[str]) -> np.ndarray:
    """NUL-separated UTF-8 text as little-endian int64 words (the model file holds numbers)."""
    data = b"".join(s.encode("utf-8") + b"\0" for s in strings)
    data += b"\0" * (-len(data) % 8)
    return np.frombuffer(data, dtype="<i8").copy()


def text_entry(blob: np.ndarray) -> list[str]:
    """The strings of a text entry (tests)."""
    return [s.decode("utf-8") for s in np.asarray(blob, "<i8").tobytes().rstrip(b"\0").split(b"\0")]


def _output_rows(system, interface: Interface) -> tuple[list[int], list[int], list[int], list[float], list[float]]:
    n = system.n_states
    B = system.plan.input_map.toarray()  # y = y_ports @ B
    kinds, ptr, index, coef, offset = [], [0], [], [], []
    for o in interface.outputs:
        off = 0.0
        if o.source == "x":
            kind, idx, cs = "state", [int(o.index)], [1.0]
        elif o.source == "linear":
            kind, idx, cs, off = "state", [int(i) for i in o.index], [float(c) for c in o.coefficients], o.offset
        elif o.source in ("E_supplied", "E_dissipated"):
            kind, idx, cs = "state", [n if o.source == "E_supplied" else n + 1], [1.0]
        elif o.source == "e":
            kind, idx, cs = "effort", [int(o.index)], [1.0]
        elif o.source == "y":
            column = B[:, int(o.index)]
            nz = np.flatnonzero(column)
            kind, idx, cs = "port", nz.tolist(), column[nz].tolist()
        elif o.source == "H":
            kind, idx, cs = "H", [], []
        else:
            raise PhsBlocksError(f"output {o.name}: source {o.source!r} has no standalone form")
        kinds.append(OUTPUT_KINDS[kind])
        index += idx
        coef += cs
        offset.append(float(off))
        ptr.append(len(index))
    return kinds, ptr, index, coef, offset


def _check(parameter) -> int:
    if check_value(parameter, -1.0) is None:  # accepts negatives: a block's (finite only)
        return CHECKS[None]
    return CHECKS["nonnegative"] if check_value(parameter, 0.0) is None else CHECKS["positive"]


#: Why a parameter is fixed when the model's values cannot be recomputed in C at all.
NOT_PARAMETRIC = "the model's values cannot be recomputed in C from its parameters ({})"
#: Why a parameter the engine does not know is fixed.
NO_FORMULA = "no C formula of the engine recomputes the model from it"


def parametric_model(subject: Any, system) -> tuple[dict[str, Any], str]:
    """The parametric model file's entries of ``subject`` (the plan, the blocks' parameters and
    the programs that assemble the values from them, :mod:`phs_blocks.core.values`), or the
    plain plan's and why it is not parametric."""
    from ..core.values import NotParametric
    from ..core.values import parametric_entries as block_entries
    from ..scenario.spec import Scenario
    from ..scenario.values import parametric_entries

    try:
        if isinstance(subject, Scenario):
            return dict(parametric_entries(subject, system)), ""
        return dict(block_entries(system)), ""
    except NotParametric as err:
        return dict(read(model_file(system.plan))), NOT_PARAMETRIC.format(err)


def parameter_table(entries: dict[str, Any], interface: Interface, not_parametric: str, rest_ok: bool
                    ) -> tuple[list[int], list[int], list[str]]:
    """Per FMU parameter: the engine's parameter index (-1: none), the input whose magnitude it
    is (``<input>_nominal``; -1: none) and why it is fixed (empty: settable before
    initialisation)."""
    from ..engine import Model, parametric

    info: list[parametric.ParameterInfo] = []
    if "values.param_count" in entries:  # the engine's own view: names, fixed and why
        info = parametric.parameters(Model(write(entries)))
    names = [q.name for q in info]
    where = {name: i for i, name in enumerate(names)}
    inputs = [v.name for v in interface.inputs]
    engine, source, why = [], [], []
    for p in interface.parameters:
        if p.target == "nominal":
            engine.append(-1)
            source.append(inputs.index(p.field))
            why.append("")
            continue
        i = where.get(p.name, -1)
        engine.append(i)
        source.append(-1)
        if not_parametric:
            why.append(not_parametric)
        elif i < 0:
            why.append(NO_FORMULA)
        elif info[i].fixed:
            why.append(info[i].why or "it changes the model's structure")
        elif not rest_ok:
            why.append("the rest state has nonzero momenta, which the standalone FMU does not recompute")
        else:
            why.append("")
    return engine, source, why


def fixed_parameters(subject: Any, system, interface: Interface) -> dict[str, str]:
    """The FMU parameters fixed at build in the standalone FMU, with why (the others are
    settable before initialisation)."""
    entries, not_parametric = parametric_model(subject, system)
    rest_ok = bool(np.array_equal(system.to_descriptor(system.x0), system.plan.x_rest))
    _, _, why = parameter_table(entries, interface, not_parametric, rest_ok)
    return {p.name: w for p, w in zip(interface.parameters, why) if w}


def model_data(subject: Any, system, interface: Interface, token: str) -> bytes:
    """``resources/phs_model.bin``: the engine's parametric model file with the FMU's entries."""
    sim = subject.simulation
    signals = [subject.signals.get(v.name, Constant(0.0)) for v in interface.inputs]
    settings = sim.solver()
    entries, not_parametric = parametric_model(subject, system)
    kinds, ptr, index, coef, offset = _output_rows(system, interface)
    x0 = system.to_descriptor(system.x0)
    # the rest state of a rebuilt model is its x_rest (C): the descriptor state of x0 when the
    # rest momenta are 0 (every shipped block's)
    rest_ok = bool(np.array_equal(x0, system.plan.x_rest))
    engine, source, why = parameter_table(entries, interface, not_parametric, rest_ok)
    entries.update({
        "fmu.version": FORMAT,
        "fmu.token": _text([token]),
        "fmu.n_inputs": len(interface.inputs),
        "fmu.n_outputs": len(interface.outputs),
        "fmu.n_parameters": len(interface.parameters),
        "fmu.names": _text([v.name for v in interface.variables]),
        "fmu.out.kind": np.array(kinds, np.int64),
        "fmu.out.ptr": np.array(ptr, np.int64),
        "fmu.out.index": np.array(index, np.int64),
        "fmu.out.coef": np.array(coef, float),
        "fmu.out.offset": np.array(offset, float),
        "fmu.par.start": np.array([float(p.start) for p in interface.parameters], float),
        "fmu.par.check": np.array([_check(p) for p in interface.parameters], np.int64),
        "fmu.input.start": np.array([float(v.start or 0.0) for v in interface.inputs], float),
        # the tolerances' input magnitudes (a voltage's is its <input>_nominal, fmu.par.input)
        "fmu.input.magnitude": np.array([float(s.magnitude(sim.t_end)) for s in signals], float),
        "fmu.par.engine": np.array(engine, np.int64),
        "fmu.par.input": np.array(source, np.int64),
        "fmu.par.fixed": np.array([1 if w else 0 for w in why], np.int64),
        "fmu.par.why": _text(why),
        "fmu.y0": np.concatenate([x0, [0.0, 0.0]]),
        # the in-process run's tolerances: atol = (atol_factor * rtol) * scales, in C as in numpy
        "fmu.atol.scales": tolerance_scales(system, signals, sim.t_end),
        "fmu.atol.factor": float(settings.atol_factor),
        "fmu.method": 0 if sim.method == "radau" else 1,
        "fmu.stages": int(sim.stages or 0),
        "fmu.rtol": float(sim.rtol),
        "fmu.max_step": float(settings.max_step),
        "fmu.max_steps": int(settings.max_steps or 0),
        "fmu.t_end": float(sim.t_end),
        "fmu.time_tol": TIME_TOL,
        "fmu.snap": SNAP_TOL,
        "fmu.input_tol": INPUT_TOL,
        "fmu.audit_every": AUDIT_EVERY,
        "fmu.audit_factor": AUDIT_FACTOR,
    })
    for i, s in enumerate(signals):
        spec, _ = engine_spec(s, sim.t_end)
        entries.update({f"fmu.{k}": v for k, v in signal_entries(i, spec).items()})
    return write(entries)


# -- the model description ---------------------------------------------------------------------
def _g(value: float) -> str:
    return f"{float(value):.16g}"


#: What a fixed parameter's description adds (the standalone FMU refuses another value).
FIXED_TEXT = "; fixed at build (another value is refused): {}"


def _described(v, fixed: dict[str, str]) -> str:
    why = fixed.get(v.name)
    return v.description + FIXED_TEXT.format(why) if why else v.description


def _variables2(interface: Interface, root: ET.Element, fixed: dict[str, str]) -> None:
    variables = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(interface.variables):
        attrs = {"name": v.name, "valueReference": str(vr), "description": _described(v, fixed),
                 "causality": v.causality}
        real = {}
        if v.causality == "output":
            attrs.update(variability="continuous", initial="calculated")
        elif v.causality == "parameter":
            attrs.update(variability="fixed", initial="exact")
            real["start"] = _g(v.start)
        else:
            attrs["variability"] = "continuous"
            real["start"] = _g(v.start or 0.0)
        sv = ET.SubElement(variables, "ScalarVariable", attrs)
        ET.SubElement(sv, "Real", real)
    sv = ET.SubElement(variables, "ScalarVariable", {
        "name": BOOLEAN, "valueReference": str(len(interface.variables)), "description": BOOLEAN_TEXT,
        "causality": "parameter", "variability": "fixed", "initial": "exact"})
    ET.SubElement(sv, "Boolean", {"start": "true"})


def _variables3(interface: Interface, root: ET.Element, fixed: dict[str, str]) -> ET.Element:
    used = {}
    for v in interface.variables:
        name, base = fmi_unit(v.unit)
        if name:
            used[name] = base
    units = ET.SubElement(root, "UnitDefinitions")
    for name, base in sorted(used.items()):
        ET.SubElement(ET.SubElement(units, "Unit", name=name), "BaseUnit", {k: str(e) for k, e in base.items()})
    _log_categories(root, 3)
    variables = ET.Element("ModelVariables")
    for vr, v in enumerate(interface.variables):
        attrs = {"name": v.name, "valueReference": str(vr), "description": _described(v, fixed),
                 "causality": v.causality}
        if v.causality == "output":
            attrs.update(variability="continuous", initial="calculated")
        elif v.causality == "parameter":
            attrs.update(variability="fixed", initial="exact", start=_g(v.start))
        else:
            attrs.update(variability="continuous", start=_g(v.start or 0.0))
        unit = fmi_unit(v.unit)[0]
        if unit:
            attrs["unit"] = unit
        ET.SubElement(variables, "Float64", attrs)
    n = len(interface.variables)
    ET.SubElement(variables, "Boolean", {"name": BOOLEAN, "valueReference": str(n), "description": BOOLEAN_TEXT,
                                         "causality": "parameter", "variability": "fixed", "initial": "exact",
                                         "start": "true"})
    ET.SubElement(variables, "Float64", {"name": "time", "valueReference": str(n + 1),
                                         "description": "simulation time", "causality": "independent",
                                         "variability": "continuous", "unit": "s"})
    return variables


def _log_categories(root: ET.Element, version: int) -> None:
    block = ET.SubElement(root, "LogCategories")
    for status in ("Warning", "Discard", "Error", "Fatal"):
        ET.SubElement(block, "Category", name=f"logStatus{status}",
                      description=f"Log messages with fmi{version}{status} status.")
    ET.SubElement(block, "Category", name="logAll", description="Log all messages.")


def model_description(subject: Any, interface: Interface, identifier: str, fmi_version: int,
                      annotations: dict[str, str], description: str, sources: list[str],
                      fixed: dict[str, str] | None = None) -> bytes:
    """The model description of the standalone FMU (content-derived GUID / token)."""
    sim = subject.simulation
    common = {"modelName": subject.name, "description": description, "author": "phs_blocks",
              "version": __version__, "generationTool": f"phs_blocks {__version__} (standalone C)",
              "variableNamingConvention": "structured"}
    experiment = {"startTime": "0.0", "stopTime": repr(float(sim.t_end)), "stepSize": repr(float(sim.output_interval)),
                  "tolerance": repr(float(sim.rtol))}
    if fmi_version == 2:
        root = ET.Element("fmiModelDescription", {"fmiVersion": "2.0", **common, "guid": "{}"})
        cs = ET.SubElement(root, "CoSimulation", {
            "modelIdentifier": identifier, "needsExecutionTool": "false",
            "canHandleVariableCommunicationStepSize": "true", "canInterpolateInputs": "false",
            "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
            "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true",
            "providesDirectionalDerivative": "false"})
        files = ET.SubElement(cs, "SourceFiles")
        for name in sources:
            ET.SubElement(files, "File", name=name)
        _log_categories(root, 2)
        ET.SubElement(root, "DefaultExperiment", experiment)
        _variables2(interface, root, fixed or {})
        xml = ET.tostring(root, encoding="UTF-8")
        return finish_model_description(xml, {v.name: v.unit for v in interface.variables}, annotations=annotations,
                                        bounds=variable_bounds(interface))
    root = ET.Element("fmiModelDescription", {"fmiVersion": "3.0", **common, "instantiationToken": "{}"})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": identifier, "needsExecutionTool": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canGetAndSetFMUState": "true", "canSerializeFMUState": "true", "providesDirectionalDerivatives": "false",
        "providesAdjointDerivatives": "false", "canHandleVariableCommunicationStepSize": "true",
        "maxOutputDerivativeOrder": "0", "providesIntermediateUpdate": "false", "hasEventMode": "false",
        "canReturnEarlyAfterIntermediateUpdate": "false"})
    variables = _variables3(interface, root, fixed or {})
    ET.SubElement(root, "DefaultExperiment", experiment)
    root.append(variables)
    return finish_model_description3(ET.tostring(root, encoding="UTF-8"), annotations=annotations,
                                     bounds=variable_bounds(interface))


def token_of(xml: bytes, fmi_version: int) -> str:
    root = ET.fromstring(xml)
    return root.get("guid" if fmi_version == 2 else "instantiationToken")


def build_description(identifier: str, sources: list[str]) -> bytes:
    """FMI 3.0 ``sources/buildDescription.xml``."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=identifier)
    files = ET.SubElement(config, "SourceFileSet", language="C99")
    for name in sources:
        ET.SubElement(files, "SourceFile", name=name)
    ET.SubElement(files, "PreprocessorDefinition", name="PHS_API", value="")
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="UTF-8").split(b"?>", 1)[-1].lstrip()


# -- binaries ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Toolchain:
    """A C compiler for one platform folder of ``binaries/``."""

    folder2: str
    folder3: str
    command: str
    suffix: str
    extra: tuple[str, ...]


def toolchains() -> list[Toolchain]:
    """The compilers here: this machine's (Linux x86-64) and mingw-w64 for win64, when found."""
    from .binary import compiler

    out = []
    cc = compiler()
    if cc and sys.platform.startswith("linux"):
        out.append(Toolchain("linux64", "x86_64-linux", cc, ".so", ("-fPIC", "-fvisibility=hidden")))
    mingw = shutil.which("x86_64-w64-mingw32-gcc")
    if mingw:
        out.append(Toolchain("win64", "x86_64-windows", mingw, ".dll", ("-static-libgcc",)))
    return out


def compile_binary(tool: Toolchain, fmi_version: int, target: Path) -> None:
    """Compile the engine and the FMI wrapper into ``target``, or copy the same compilation from
    the binary cache (:func:`binary_cache`).

    Raises
    ------
    PhsBlocksError
        If the compiler fails (with its message).
    """
    files = [str(ENGINE / name) for name in c_sources(fmi_version)]
    command = [tool.command, "-shared", *FLAGS, *tool.extra, "-o", str(target), *files, "-lm"]
    cache = binary_cache()
    kept = None if cache is None else cache / f"{_compilation_key(tool, fmi_version)}{tool.suffix}"
    if kept is not None and kept.is_file():
        shutil.copyfile(kept, target)
        return
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise PhsBlocksError(f"compiling the standalone FMU's binary failed: {done.stderr.strip()[-600:]}",
                             Path(tool.command).name)
    if kept is not None:
        try:  # written whole, then renamed: builds running at once never see half a binary
            kept.parent.mkdir(parents=True, exist_ok=True)
            partial = kept.with_name(f"{kept.name}.{os.getpid()}.partial")
            shutil.copyfile(target, partial)
            os.replace(partial, kept)
        except OSError:
            pass  # a cache that cannot be written only costs the next build its compilation


def binary_cache() -> Path | None:
    """Where compiled binaries are kept, so that the next FMU compiles nothing.

    A binary depends on the engine's sources, the FMI version, the compiler and its flags, never
    on the model (which is data in ``resources/``), so one compilation serves every FMU built
    with this phs_blocks. ``$PHS_BLOCKS_CACHE`` (a folder; ``off`` for none), else
    ``$XDG_CACHE_HOME/phs_blocks`` or ``~/.cache/phs_blocks``; its ``fmu-binaries/`` subfolder.
    """
    root = os.environ.get("PHS_BLOCKS_CACHE")
    if root is not None and root.strip().lower() in ("off", "0", "no", "none", ""):
        return None
    if root is None:
        root = os.path.join(os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
                            "phs_blocks")
    return Path(root) / "fmu-binaries"


@functools.lru_cache(maxsize=None)
def _compiler_identity(command: str) -> str:
    """The compiler's path and what ``--version`` says of it (another compiler, another binary)."""
    try:
        done = subprocess.run([command, "--version"], capture_output=True, text=True, check=False, timeout=60)
        version = done.stdout
    except (OSError, subprocess.SubprocessError):
        version = ""
    return f"{shutil.which(command) or command}\0{version}"


def _compilation_key(tool: Toolchain, fmi_version: int) -> str:
    h = hashlib.sha256()
    for part in (code_digest(), str(fmi_version), tool.folder2, _compiler_identity(tool.command), *FLAGS,
                 *tool.extra):
        h.update(part.encode() + b"\0")
    return f"{tool.folder2}-fmi{fmi_version}-{h.hexdigest()[:24]}"


def build_standalone(subject: Any, system, interface: Interface, output: Path, identifier: str, fmi_version: int,
                     annotations: dict[str, str], inputs_csv: str) -> list[str]:
    """Write the standalone FMU to ``output``; returns the platform folders it has binaries for.

    Raises
    ------
    PhsBlocksError
        Without a C compiler for this machine, or when compiling fails.
    """
    tools = toolchains()
    if not any(t.suffix == ".so" for t in tools):
        raise PhsBlocksError("a standalone FMU needs a C compiler (cc, gcc, clang or $CC) on Linux x86-64")
    sources = c_sources(fmi_version)
    listed = sources + list(HEADERS) + list(FMI_HEADERS)
    what = "HASEL actuator" if hasattr(subject, "chambers") else "interconnection"
    description = (f"Port-Hamiltonian {what}, scenario '{subject.name}'"
                   + (f": {subject.description.rstrip('.')}" if getattr(subject, "description", "") else "")
                   + ". Standalone: the C engine inside, no Python needed. Parameters are set before initialisation "
                   "(the model's values, rest state and tolerances are recomputed in C); fixed at build: the mesh "
                   "and what moves its nodes (chamber positions, L_e, L_v)")
    fixed = fixed_parameters(subject, system, interface)
    xml = model_description(subject, interface, identifier, fmi_version, annotations, description, sources, fixed)
    token = token_of(xml, fmi_version)
    data = model_data(subject, system, interface, token)
    files: dict[str, bytes] = {"modelDescription.xml": xml, f"resources/{MODEL_FILE}": data,
                               "documentation/inputs.csv": inputs_csv.encode()}
    for name in listed:
        files[f"sources/{name}"] = (ENGINE / name).read_bytes()
    if fmi_version == 3:
        files["sources/buildDescription.xml"] = build_description(identifier, sources)
    folders = []
    with tempfile.TemporaryDirectory(prefix="phs_fmu_c_") as tmp:
        for tool in tools:
            target = Path(tmp) / f"{identifier}{tool.suffix}"
            compile_binary(tool, fmi_version, target)
            folder = tool.folder2 if fmi_version == 2 else tool.folder3
            files[f"binaries/{folder}/{identifier}{tool.suffix}"] = target.read_bytes()
            folders.append(folder)
        staged = Path(tmp) / "out.fmu"
        with zipfile.ZipFile(staged, "w", zipfile.ZIP_DEFLATED) as z:
            for name, content in files.items():
                info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = (0o755 if name.startswith("binaries/") else 0o644) << 16
                z.writestr(info, content)
        move_into_place(staged, output)
    return folders


__all__ = ["build_standalone", "standalone_reason", "model_data", "code_digest", "MODEL_FILE"]
