"""The package's import graph: no cycle between its modules, and no inner layer importing an outer one.

Every import statement of every module counts, also those inside functions (a lazy import that
closes a loop is still a loop); only imports under ``if TYPE_CHECKING:`` do not, because they never
run (they name types for the checker). ``from .x import y`` is an edge to ``x`` and, where ``y`` is
a module, to ``x.y``. Layers, inner to outer::

    engine <- core, frames <- blocks <- interconnect <- simulate <- control <- scenario
           <- sweeps, identify, fmu, design, run_files, run_figures <- cli, completion
           <- the package's __init__, __main__

``core/errors.py``, the one home of the package's exceptions, imports nothing of the package:
every layer may raise them (the C engine's binding raises ``EngineError``), so edges to it are
outside the layering.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

PACKAGE = "phs_blocks"
SOURCE = ROOT / PACKAGE

#: Layer of each first-level name below ``phs_blocks`` (subpackage or module), inner to outer.
LAYERS: dict[str, int] = {
    "_version": 0,
    "engine": 0,
    "core": 1, "frames": 1,  # frames: the pandas/xarray helper every result type uses; imports only errors
    "blocks": 2,
    "interconnect": 3,
    "simulate": 4,
    "control": 5,
    "scenario": 6,
    "sweeps": 7, "identify": 7, "fmu": 7, "inverse_design": 7, "run_files": 7, "run_figures": 7,
    "cli": 8, "equilibrium_command": 8, "completion": 8,
    "": 9,  # phs_blocks/__init__.py: the public API
    "__main__": 9,  # python -m phs_blocks
}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(SOURCE.rglob("*.py"))}


def is_module(name: str, known: set[str]) -> bool:
    """A module of the package (Python source)."""
    return name in known


def _type_checking(node: ast.If) -> bool:
    test = node.test
    return getattr(test, "id", None) == "TYPE_CHECKING" or getattr(test, "attr", None) == "TYPE_CHECKING"


def imports(path: Path, name: str, known: set[str]) -> set[str]:
    """The package's modules that ``path`` (module ``name``) imports."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == PACKAGE)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] == PACKAGE:
                submodules = [f"{target}.{a.name}" for a in node.names if is_module(f"{target}.{a.name}", known)]
                out.update(submodules)
                if len(submodules) < len(node.names):  # names defined in the module (or package) itself
                    out.add(target)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(path.read_text(encoding="utf-8")))
    return {m for m in out if m in known and m != name}


#: The exceptions' one home: a leaf that every layer may import.
ERRORS = f"{PACKAGE}.core.errors"


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    found = modules()
    return {name: imports(path, name, set(found)) for name, path in found.items()}


def test_the_errors_module_imports_nothing_of_the_package(graph):
    assert graph[ERRORS] == set()


def layer(module: str) -> int:
    first = module.split(".")[1] if "." in module else ""
    assert first in LAYERS, f"{module}: give {first!r} a layer in tests/test_layers.py"
    return LAYERS[first]


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_walker_sees_local_imports_and_skips_type_checking_ones(tmp_path):
    source = tmp_path / PACKAGE / "x"
    source.mkdir(parents=True)
    (source / "__init__.py").write_text("")
    (source / "a.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .d import D\n"
                                 "def f():\n    from .b import g\n    from . import c\n")
    known = {f"{PACKAGE}.x", f"{PACKAGE}.x.a", f"{PACKAGE}.x.b", f"{PACKAGE}.x.c", f"{PACKAGE}.x.d"}
    assert imports(source / "a.py", f"{PACKAGE}.x.a", known) == {f"{PACKAGE}.x.b", f"{PACKAGE}.x.c"}
    (source / "e.py").write_text("from . import c, VALUE\n")  # a name of the package: its __init__ runs
    assert imports(source / "e.py", f"{PACKAGE}.x.e", known) == {f"{PACKAGE}.x", f"{PACKAGE}.x.c"}
    loop = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(loop) == [["a", "b", "c"]]


def test_no_import_cycle_between_modules(graph):
    assert cycles(graph) == []


def test_no_cycle_between_packages(graph):
    """Two subpackages never import each other, not even through different modules."""
    between: dict[str, set[str]] = {}
    for module, targets in graph.items():
        source = module.split(".")[1] if "." in module else ""
        for target in targets - {ERRORS}:
            dest = target.split(".")[1] if "." in target else ""
            if dest != source:
                between.setdefault(source, set()).add(dest)
    for source in between:
        between.setdefault(source, set())
    for targets in list(between.values()):
        for t in targets:
            between.setdefault(t, set())
    assert cycles(between) == []


def test_no_inner_layer_imports_an_outer_one(graph):
    wrong = sorted(f"{m} -> {t}" for m, targets in graph.items() for t in targets - {ERRORS} if layer(t) > layer(m))
    assert wrong == []
