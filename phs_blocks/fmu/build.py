"""Build the FMI 2.0 (3.0) co-simulation FMU of a scenario or an interconnection with pythonfmu(3).

The FMU's ``resources/`` holds the scenario (``scenario.yaml``; for an interconnection built in
Python, ``assembly.pkl``, :mod:`.assembly`), a copy of this package under a name of its own
(``phs_blocks_<code hash>``, so that an FMU never runs another version of the code, nor the
host's phs_blocks), the source of the user's block modules under private names
(:mod:`.user_code`), the generated slave module (named after the model identifier
``phs_<scenario>_<hash>``, unique per scenario, code and user code, so FMUs of different
scenarios load side by side in one process) and ``requirements.txt``: what the host's Python
needs.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.metadata
import platform
import re
import shutil
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from .._version import __version__
from ..core.errors import PhsBlocksError
from ..core.paths import move_into_place, writable_file
from ..interconnect import Interconnection
from ..scenario import Scenario, dump_yaml
from .assembly import ASSEMBLY_FILE, Assembly, make_assembly, pickled_modules, user_top_modules, write_assembly
from .description import finish_model_description, finish_model_description3
from .binary import BINARIES, BRIDGE, SOURCES, compile_binary, compiler, libpython_hint, platform_folder
from .interface import fmu_interface, input_table
from .variables import Interface, variable_bounds
from .standalone import build_standalone, code_digest as standalone_digest, standalone_reason, toolchains
from .user_code import UserCode, collect, module_path

#: The package's import name (the FMU carries a renamed copy).
PACKAGE = "phs_blocks"
#: The module pythonfmu (or phs_blocks' binary) imports; the FMU ships what it needs.
ENTRY = "fmu.slave"
ENTRY3 = "fmu.slave3"
#: Compiled extension modules: shipped with every package the FMU uses.
EXTENSIONS = ("*.so", "*.pyd", "*.dylib", "*.dll")
SCENARIO_FILE = "scenario.yaml"
REQUIREMENTS_FILE = "requirements.txt"
INPUTS_FILE = "inputs.csv"


@dataclass(frozen=True)
class FmuNames:
    """Names inside one FMU: the model identifier (also the slave module's and class's name)
    and the import name of the package copy."""

    identifier: str
    package: str


def compiled_engine(files: list[Path]) -> str:
    """What the model description declares of the C engine the FMU carries: its library and the
    platform it was built for (it loads in any CPython 3 there, through ctypes)."""
    libraries = sorted(f.as_posix() for f in files if f.suffix in (".so", ".pyd", ".dylib", ".dll"))
    if not libraries:
        raise PhsBlocksError("the C engine's library is not built: reinstall phs_blocks with a C compiler at hand")
    return f"{', '.join(libraries)} (plain C, any CPython 3) for {sys.platform} {platform.machine()}"


def package_files(root: Path, entry: str = ENTRY) -> list[Path]:
    """The package's files an FMU needs (relative to ``root``), sorted.

    The modules ``entry`` imports, transitively (any import statement, also inside functions,
    except under ``if TYPE_CHECKING``), the ``__init__.py`` of every package on the way, and
    every compiled extension module (``*.so``, ``*.pyd``) of those packages, so that a compiled
    part of the package ships without being named here.
    """
    wanted, queue, files = set(), [entry], set()
    while queue:
        module = queue.pop()
        if module in wanted:
            continue
        wanted.add(module)
        parts = module.split(".") if module else []
        for k in range(len(parts)):  # importing a.b.c runs a/__init__ and a/b/__init__
            queue.append(".".join(parts[:k]))
        path = _module_file(root, module)
        if path is None:
            continue
        files.add(path)
        if path.suffix == ".py":
            is_package = path.name == "__init__.py"
            queue.extend(m for m in _imports(root / path, module, is_package) if _module_file(root, m))
    packages = {p.parent for p in files}
    for folder in packages:
        for pattern in EXTENSIONS:
            files.update(p.relative_to(root) for p in (root / folder).glob(pattern))
    return sorted(files)


def _module_file(root: Path, module: str) -> Path | None:
    """The file of package-relative module ``module`` ('' is the package), or None."""
    folder = root.joinpath(*module.split(".")) if module else root
    if (folder / "__init__.py").is_file():
        return (folder / "__init__.py").relative_to(root)
    if folder.with_suffix(".py").is_file() and module:
        return folder.with_suffix(".py").relative_to(root)
    if module:
        for pattern in EXTENSIONS:
            for candidate in folder.parent.glob(folder.name + "." + pattern):
                return candidate.relative_to(root)
    return None


def _imports(path: Path, module: str, is_package: bool) -> set[str]:
    """Package-relative names of the modules ``path`` may import (and of names imported
    ``from`` a package, which may be submodules)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module if is_package else module.rpartition(".")[0]
    out: set[str] = set()

    def own(name: str) -> str | None:
        if name == PACKAGE:
            return ""
        return name[len(PACKAGE) + 1:] if name.startswith(PACKAGE + ".") else None

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and getattr(node.test, "id", getattr(node.test, "attr", None)) == "TYPE_CHECKING":
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            out.update(m for m in (own(a.name) for a in node.names) if m is not None)
        elif isinstance(node, ast.ImportFrom):
            target: str | None
            if node.level:
                base = package.split(".") if package else []
                base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = own(node.module or "")
            if target is not None:
                out.add(target)
                out.update(f"{target}.{a.name}".lstrip(".") for a in node.names)
        for inner in ast.iter_child_nodes(node):
            visit(inner)

    visit(tree)
    return out


def code_digest(root: Path, files: list[Path]) -> str:
    """SHA-256 over the package's source files (names and contents)."""
    h = hashlib.sha256()
    for f in files:  # native and bridge sources: they make the FMU's binary
        h.update(f.as_posix().encode() + b"\0" + (root / f).read_bytes() + b"\0")
    return h.hexdigest()


def fmu_names(scenario: Scenario | Assembly, code: str, user_code: str = "") -> FmuNames:
    """Model identifier ``phs_<scenario name>_<hash of scenario, code and user code>`` and
    package name."""
    slug = re.sub(r"[^0-9a-zA-Z]+", "_", scenario.name).strip("_").lower()[:40] or "scenario"
    tag = hashlib.sha256(f"{scenario.digest()}:{code}{':' + user_code if user_code else ''}".encode()).hexdigest()[:10]
    return FmuNames(identifier=f"phs_{slug}_{tag}", package=package_name(code))


def package_name(code: str) -> str:
    """The import name of the FMU's copy of phs_blocks, ``phs_blocks_<code hash>``."""
    return f"{PACKAGE}_{code[:10]}"


def requirements(root: Path, files: list[Path]) -> list[str]:
    """Distributions the package imports at module level (what a host's Python must have).

    Version ranges come from this package's metadata (or its ``pyproject.toml`` in a checkout).
    """
    modules: set[str] = set()
    for f in (f for f in files if f.suffix == ".py"):
        tree = ast.parse((root / f).read_text(encoding="utf-8"))
        for node in tree.body:  # unconditional, module-level imports only
            if isinstance(node, ast.Import):
                modules.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules.add(node.module.split(".")[0])
    modules -= set(sys.stdlib_module_names) | {"__future__", PACKAGE, "pythonfmu"}
    distributions = importlib.metadata.packages_distributions()
    specs = _declared_dependencies(root)
    out = []
    for module in sorted(modules):
        for dist in distributions.get(module, [module]):
            out.append(specs.get(_canonical(dist), dist))
    return sorted(set(out), key=str.lower)


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _declared_dependencies(root: Path) -> dict[str, str]:
    try:
        declared = importlib.metadata.requires(PACKAGE) or []
    except importlib.metadata.PackageNotFoundError:
        declared = []
    if not declared:
        pyproject = root.parent / "pyproject.toml"
        if pyproject.is_file():
            import tomllib

            declared = tomllib.loads(pyproject.read_text(encoding="utf-8")).get("project", {}).get(
                "dependencies", [])
    out = {}
    for spec in declared:
        if ";" in spec:  # extras and markers: not a runtime requirement of the FMU
            continue
        match = re.match(r"[A-Za-z0-9_.\-]+", spec)
        if match is None:
            continue
        name = match.group(0)
        out[_canonical(name)] = spec.replace(" ", "")
    return out


def slave_module_source(scenario: Scenario | Assembly, names: FmuNames, fmi_version: int = 2) -> str:
    """The slave module pythonfmu loads: one class, named after the model identifier."""
    module, base = ("slave", "ScenarioSlave") if fmi_version == 2 else ("slave3", "ScenarioSlave3")
    return f'''"""FMU slave of scenario {scenario.name!r}, generated by ``phs-blocks fmu build`` (phs_blocks {__version__}).

pythonfmu imports this module (named in slavemodule.txt) and instantiates the class deriving
from Fmi{fmi_version}Slave most deeply: the one below. The model is the copy of phs_blocks in the package
{names.package!r} next to this file; the scenario is {SCENARIO_FILE}.
"""

{"from pythonfmu3 import Fmi3Slave" if fmi_version == 3 else ""}
from {names.package}.fmu.{module} import {base}


class {names.identifier}({base}{", Fmi3Slave" if fmi_version == 3 else ""}):  # pythonfmu3 looks for Fmi3Slave here
    """Scenario {scenario.name!r}, sha256 {scenario.digest()}."""

    def __init__(self, **kwargs):
        # pythonfmu's loader (0.7) drops a reference to this module's namespace that it does
        # not own each time it creates an instance (Py_DECREF of PyModule_GetDict's borrowed
        # reference); hold one more per instance, or the namespace is freed under the host.
        _namespace_references.append(globals())
        super().__init__(**kwargs)


_namespace_references = [globals()]
'''


#: What a build makes: a standalone FMU whenever the model qualifies, else the Python-hosted one.
KINDS = ("auto", "standalone", "python")


#: Why a scenario with a ``controller`` section has no FMU of its own: an FMU is the actuator,
#: the controller is an FMU of its own (docs/fmu.md, "A scenario with a controller").
CONTROLLER_REFUSAL = (
    "the FMU of a scenario is its actuator alone and would drop this controller: build the pair and connect "
    "them in the co-simulation, the actuator with `phs-blocks fmu build {name} --actuator` "
    "(pb.build_fmu(scenario, ..., actuator=True)) and the controller with `phs-blocks fmu build "
    "{name} --controller` (pb.build_controller_fmu(scenario, ...))")


def build_fmu(model: Scenario | Interconnection, output: str | Path | None = None, *,
              inputs: Sequence[str] | Mapping[str, Any] | None = None, outputs: Sequence[str] | None = None,
              binary: str = "auto", fmi_version: int = 2, kind: str = "auto", actuator: bool = False,
              **settings: Any) -> Path:
    """Build the co-simulation FMU of a scenario or of an interconnection.

    Parameters
    ----------
    model : Scenario or Interconnection
        A scenario (its inputs, outputs and parameters: docs/fmu.md), or an interconnection
        built in Python. Blocks from the user's own modules are carried inside the FMU (their
        source, imports of phs_blocks pointed at the FMU's copy), so the FMU runs where neither
        phs_blocks nor those modules are installed.
    output : path, optional
        The ``.fmu`` file to write (default: ``<name>.fmu`` in the working folder). Nothing is
        written if the build fails.
    inputs : sequence of names, or mapping name -> signal, optional
        Interconnection only: the exposed inputs that become FMU inputs (default: all; the others
        are held at 0); a mapping gives the signal an input follows while the master does not
        set it.
    outputs : sequence of str, optional
        Interconnection only: state names (momentum form), ``y_<input>``, ``H``,
        ``E_supplied``, ``E_dissipated`` (default: all).
    binary : {"auto", "phs_blocks", "pythonfmu"}
        The FMU's binary for this platform: phs_blocks' own (compiled now; "auto" takes it
        when a C compiler is found) or pythonfmu's prebuilt one, which crashes some hosts when
        it is unloaded (see docs/fmu.md). Other platforms' binaries are pythonfmu's.
    fmi_version : {2, 3}
        FMI 2.0 or FMI 3.0.
    kind : {"auto", "standalone", "python"}
        "auto": a standalone FMU (the C engine in its binary, no Python on the host:
        :mod:`.standalone`) whenever every block of the model has its evaluation in C, else the
        Python-hosted one (pythonfmu / pythonfmu3 and the host's Python), said in one line on
        stderr; "standalone" insists (PhsBlocksError with the reason), "python" forces the
        Python-hosted one. ``binary`` is the Python-hosted FMU's.
    actuator : bool
        A scenario with a ``controller`` section: build its actuator, the plant of the pair
        whose controller ``build_controller_fmu`` builds, with the outputs that controller
        measures (a shape controller's ``x_<i>``, ``y_<i>``). Without it such a scenario is
        refused, since one FMU would drop its controller.
    **settings
        Interconnection only: the default experiment, ``t_end`` (s, default 1) and the other
        ``simulation`` keys (``output_interval``, default ``t_end / 1000``, ``rtol``, ...).

    Returns
    -------
    Path
        The FMU written.

    Raises
    ------
    PhsBlocksError
        If pythonfmu is missing, ``output`` cannot be written, ``binary="phs_blocks"`` cannot
        be compiled, a user block's module cannot be carried (naming the module, file and
        import), or an input, output or setting is unknown.
    """
    if fmi_version not in (2, 3):
        raise PhsBlocksError(f"fmi_version must be 2 or 3, not {fmi_version!r}")
    if kind not in KINDS:
        raise PhsBlocksError(f"kind must be one of {', '.join(KINDS)}, not {kind!r}")
    subject: Scenario | Assembly
    assembly: Assembly | None
    if isinstance(model, Scenario):
        if inputs is not None or outputs is not None or settings:
            given = [k for k, v in (("inputs", inputs), ("outputs", outputs)) if v is not None] + list(settings)
            raise PhsBlocksError(f"{', '.join(given)}: only for an Interconnection (a scenario's FMU has the "
                                 "scenario's inputs, outputs and experiment)")
        if actuator and model.controller is None:
            raise PhsBlocksError("actuator=True: the scenario has no controller section (build it without)",
                                 "actuator")
        if model.controller is not None and not actuator:
            from ..scenario import shipped_scenarios

            shipped = model.source is None or model.name in shipped_scenarios() and \
                Path(model.source).name == f"{model.name}.yaml" and Path(model.source).parent.name == "scenarios"
            raise PhsBlocksError(CONTROLLER_REFUSAL.format(name=model.name if shipped else model.source),
                                 "controller")
        subject, assembly = model, None
    else:
        subject = assembly = make_assembly(model, inputs, outputs, **settings)
    output = _output_path(subject, output)  # before anything is built
    if kind != "python":
        built = _standalone(subject, output, fmi_version, kind)
        if built is not None:
            return built
    tool = "pythonfmu" if fmi_version == 2 else "pythonfmu3"
    try:
        builder = importlib.import_module(tool)
    except ImportError:
        raise PhsBlocksError(f"building FMI {fmi_version}.0 FMUs needs {tool}: pip install "
                             f"'phs_blocks[{'fmu' if fmi_version == 2 else 'fmu3'}]'") from None
    FmuBuilder, pythonfmu_version = builder.FmuBuilder, builder.__version__
    if binary not in BINARIES:
        raise PhsBlocksError(f"binary must be one of {', '.join(BINARIES)}, not {binary!r}")
    root = Path(__file__).resolve().parents[1]
    files = package_files(root, ENTRY if fmi_version == 2 else ENTRY3)
    if assembly is not None:
        data, modules = pickled_modules(assembly)
        carried = {type(b).__module__.split(".")[0] for _, b in assembly.model.blocks()} | user_top_modules(modules)
        carried.discard(PACKAGE)
        own = {m[len(PACKAGE) + 1:] for m in modules if m.startswith(PACKAGE + ".")}
        missing = [m for m in own if _module_file(root, m) not in files]  # the pickle's classes' modules
        files = sorted(set(files).union(*(package_files(root, m) for m in missing)))
        top_modules = {name: module_path(name) for name in sorted(carried)}
    else:
        assert isinstance(subject, Scenario)
        top_modules = scenario_modules(subject)
    code = code_digest(root, files + [p.relative_to(root) for p in SOURCES])
    user = collect(top_modules, package_name(code))
    names = fmu_names(subject, code, user.digest())
    output = _output_path(subject, output)
    interface = fmu_interface(subject, subject.build())
    with tempfile.TemporaryDirectory(prefix="phs_fmu_") as tmp:
        stage = Path(tmp) / "stage"
        package = stage / names.package
        for f in files:
            (package / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(root / f, package / f)
        carried_files = user.write(stage, names.package)
        if assembly is not None:
            model_file = stage / ASSEMBLY_FILE
            write_assembly(model_file, data, user.names)
        else:
            assert isinstance(subject, Scenario)
            model_file = stage / SCENARIO_FILE
            model_file.write_text(dump_yaml(fmu_scenario_dict(subject, user, names.package)), encoding="utf-8")
        reqs = sorted(set(requirements(root, files)) | set(user.requirements), key=str.lower)
        (stage / REQUIREMENTS_FILE).write_text(
            f"# Python packages the host's interpreter needs for this FMU (phs_blocks {__version__} is inside it)\n"
            + "".join(f"{r}\n" for r in reqs), encoding="utf-8")
        script = stage / f"{names.identifier}.py"
        script.write_text(slave_module_source(subject, names, fmi_version), encoding="utf-8")
        built = Path(tmp) / "out" / f"{names.identifier}.fmu"
        state = ({"canGetAndSetFMUstate": True, "canSerializeFMUstate": True} if fmi_version == 2
                 else {"canGetAndSetFMUState": True, "canSerializeFMUState": True})
        try:
            built = Path(FmuBuilder.build_FMU(
                script, dest=built if fmi_version == 2 else built.parent,
                project_files=[package, model_file, stage / REQUIREMENTS_FILE, *carried_files], **state))
        except Exception as err:  # pythonfmu instantiates the model from what the FMU carries
            if not user.modules:
                raise
            raise PhsBlocksError(f"the model does not load from what the FMU carries (a block module may use "
                                 f"what it imports, not files next to it): {type(err).__name__}: "
                                 f"{' '.join(str(err).split())}", "fmu build") from None
        finally:
            forget_imports(names, stage, user)
        native = native_binary(Path(tmp), binary, fmi_version)
        annotations = {
            "scenario": subject.name,
            "scenario_sha256": subject.digest(),
            "phs_blocks_version": __version__,
            "code_sha256": code,
            "pythonfmu_version": pythonfmu_version,
            "binary": native.description if native else f"{tool} {pythonfmu_version}",
            "requirements": " ".join(reqs),
            "compiled_engine": compiled_engine(files),
        }
        if user.modules:
            annotations["user_modules"] = " ".join(f"{m.name}={m.private}" for m in user.modules)
            annotations["user_code_sha256"] = user.digest()
        attributes = {"generationTool": f"phs_blocks {__version__} ({tool} {pythonfmu_version})",
                      "modelName": subject.name}  # pythonfmu's is the identifier
        finished = Path(tmp) / "finished.fmu"
        extra = {f"documentation/{INPUTS_FILE}": inputs_csv(subject, interface).encode()}
        finish_fmu(built, finished, names.identifier, {v.name: v.unit for v in interface.variables},
                   annotations, attributes, native=native, extra=extra, bounds=variable_bounds(interface),
                   fmi_version=fmi_version)
        move_into_place(finished, output)
    return output


def _standalone(subject, output: str | Path | None, fmi_version: int, kind: str) -> Path | None:
    """The standalone FMU of ``subject`` at ``output``, or None (said on stderr) when it does not
    qualify and ``kind`` is "auto".

    Raises
    ------
    PhsBlocksError
        With ``kind="standalone"``, naming why the model does not qualify.
    """
    system = subject.build()
    interface = fmu_interface(subject, system)
    reason = standalone_reason(subject, system, interface)
    if reason is None and not any(t.suffix == ".so" for t in toolchains()):
        reason = "no C compiler (cc, gcc, clang or $CC) on Linux x86-64 to build it"
    if reason is not None:
        if kind == "standalone":
            raise PhsBlocksError(f"cannot build a standalone FMU: {reason}", "fmu build")
        print(f"phs-blocks fmu build: a Python-hosted FMU (the host needs Python): {reason}", file=sys.stderr)
        return None
    code = standalone_digest()
    names = fmu_names(subject, code)
    output = _output_path(subject, output)
    annotations = {"scenario": subject.name, "scenario_sha256": subject.digest(),
                   "phs_blocks_version": __version__, "code_sha256": code,
                   "binary": "standalone: phs_blocks' C engine and FMI wrapper (engine/*.c, engine/fmi/*.c), "
                             "no Python", "requirements": ""}
    build_standalone(subject, system, interface, output, names.identifier, fmi_version, annotations,
                     inputs_csv(subject, interface))
    return output


def scenario_modules(scenario: Scenario) -> dict[str, Path]:
    """``{top-level module: file or package folder}`` of the scenario's user block classes.

    Raises
    ------
    PhsBlocksError
        At ``blocks.<name>.class`` when a module cannot be imported or carried.
    """
    out: dict[str, Path] = {}
    for spec in scenario.blocks:
        if ":" not in spec.cls:
            continue
        try:
            cls = spec.block_class()
            top = cls.__module__.split(".")[0]
            if top == "__main__":
                raise PhsBlocksError("the class is defined in the script you run (__main__): an FMU can carry "
                                     "only blocks from a module of their own")
            if top != PACKAGE:
                out[top] = module_path(top)
        except PhsBlocksError as err:
            raise PhsBlocksError(f"{spec.cls}: {err}", f"blocks.{spec.name}.class") from None
    return out


def fmu_scenario_dict(scenario: Scenario, user: UserCode, package: str) -> dict:
    """The scenario as the FMU carries it: block classes given as ``module:Class`` named by the
    FMU's private modules (the user's copies; ``package`` for a class of phs_blocks)."""
    data = scenario.to_dict()
    for spec in scenario.blocks:
        if ":" in spec.cls:
            cls = spec.block_class()
            top, dot, rest = cls.__module__.partition(".")
            module = package + dot + rest if top == PACKAGE else user.private(cls.__module__)
            data["blocks"][spec.name]["class"] = f"{module}:{cls.__qualname__}"
    return data


def _output_path(scenario: Scenario | Assembly, output: str | Path | None) -> Path:
    """The FMU file to write, checked before anything is built (:func:`writable_file`)."""
    return writable_file(output if output is not None else Path.cwd() / f"{scenario.name}.fmu", "output", ".fmu")


@dataclass(frozen=True)
class NativeBinary:
    """phs_blocks' binary compiled for this platform: the file, its ``binaries/`` folder and
    what built it."""

    path: Path
    folder: str
    description: str


def native_binary(folder: Path, binary: str = "auto", fmi_version: int = 2) -> NativeBinary | None:
    """Compile phs_blocks' FMI 2.0 (3.0) binary into ``folder``, or None for pythonfmu's (pythonfmu3's).

    Raises
    ------
    PhsBlocksError
        If ``binary`` is "phs_blocks" and it cannot be built on this machine.
    """
    if binary == "pythonfmu":
        return None
    platform = platform_folder(fmi_version)
    if platform is None or compiler() is None:
        if binary == "phs_blocks":
            raise PhsBlocksError("phs_blocks' FMU binary needs Linux x86-64 and a C compiler "
                                 f"(this is {sys.platform}, compiler: {compiler() or 'none'})")
        print("phs-blocks fmu build: no C compiler found: the FMU gets pythonfmu's binary, which can crash "
              "some hosts at exit (docs/fmu.md)", file=sys.stderr)
        return None
    target = folder / f"phs_fmi{fmi_version}.so"
    name = compile_binary(target, fmi_version)
    return NativeBinary(target, platform, f"phs_blocks fmi{fmi_version}_python.c ({name})")


def inputs_csv(scenario: Scenario | Assembly, interface: Interface) -> str:
    """``documentation/inputs.csv``: the scenario's inputs from 0 to ``t_end`` (each jump as two
    rows at its time, left and right value; other signals at every output interval), in the
    format fmpy reads (``fmpy simulate --input-file``)."""
    names = [v.name for v in interface.inputs]
    sim = scenario.simulation
    table = input_table(scenario, names, sim.t_end, sim.output_interval)
    lines = [",".join(["time", *names])]
    lines += [",".join(repr(float(v)) for v in row) for row in table.tolist()]
    return "\n".join(lines) + "\n"


def finish_fmu(built: Path, target: Path, identifier: str, units: dict[str, str], annotations: dict[str, str],
               attributes: dict[str, str], *, native: NativeBinary | None = None,
               extra: dict[str, bytes] | None = None, bounds: dict[str, dict[str, str]] | None = None,
               fmi_version: int = 2) -> Path:
    """Copy pythonfmu's FMU ``built`` to ``target``: the model description completed
    (:func:`finish_model_description`), this platform's binary replaced by ``native`` (with the
    bridge and ``resources/libpython.txt`` it needs) and the files ``extra`` (name -> bytes) added."""
    added = dict(extra or {})
    if native:
        added[f"binaries/{native.folder}/{identifier}.so"] = native.path.read_bytes()
        added["resources/phs_fmi_bridge.py"] = BRIDGE.read_bytes()
        added["resources/libpython.txt"] = libpython_hint().encode()
    with zipfile.ZipFile(built) as zin, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if item.filename in added or (native and item.filename.startswith("sources/")):
                continue  # pythonfmu3's sources are of its binary, not of the one shipped
            data = zin.read(item)
            if item.filename == "modelDescription.xml" and fmi_version == 2:
                data = finish_model_description(data, units, annotations=annotations, attributes=attributes,
                                                bounds=bounds)
            elif item.filename == "modelDescription.xml":
                data = finish_model_description3(data, annotations=annotations, attributes=attributes,
                                                 bounds=bounds)
            zout.writestr(item, data)
        for name, data in added.items():
            info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
            zout.writestr(info, data)
    return target


def forget_imports(names: FmuNames, stage: Path, user: UserCode | None = None) -> None:
    """Undo what building did to this interpreter: pythonfmu imports the slave module (and so
    the package copy and the carried user modules) to write the model description."""
    private = [names.package] + [m.private for m in (user.modules if user else ())]
    for key in [k for k in sys.modules if k == names.identifier
                or any(k == p or k.startswith(p + ".") for p in private)]:
        del sys.modules[key]
    while str(stage) in sys.path:
        sys.path.remove(str(stage))
