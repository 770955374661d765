"""The user's block modules inside an FMU.

An FMU of a model with blocks from the user's own module (``my_blocks:TorsionalSpringDamper``)
carries that module's source under a private, content-addressed name,
``phs_user_<hash>_my_blocks`` (the hash is of the source and of the FMU's copy of phs_blocks it
imports; a package is carried whole, every ``.py`` file in it), next to the
FMU's copy of phs_blocks. In the carried copy every import of ``phs_blocks`` (``import
phs_blocks as pb``, ``from phs_blocks.core import Block``) is rewritten to the FMU's copy, and
every import of another carried module to its private name; the rewrite changes only the import
statements (found by the parser, so strings and comments are left alone). Nothing is installed
in the host's import system: the host's own phs_blocks, if any, is untouched, and two FMUs never
share a module unless its source and the phs_blocks copy it imports are the same.

At build time each carried file's imports are checked: the standard library, phs_blocks, the
carried modules themselves and installed distributions are fine (a distribution other than
those phs_blocks needs is added to the FMU's ``requirements.txt``); another module with Python
source on the path (a ``helpers.py`` next to ``my_blocks.py``) is carried too; anything else is
an error naming the file, line and import.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.metadata
import importlib.util
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from ..core.errors import PhsBlocksError

#: Prefix of the private names of carried user modules.
PREFIX = "phs_user_"
#: A private name: the prefix, 10 hex digits of the content hash, the module's own name.
PRIVATE = re.compile(r"^phs_user_[0-9a-f]{10}_")
#: Distributions a carried module may import that every phs_blocks FMU already requires.
_ALWAYS = {"numpy", "scipy", "networkx", "yaml"}


@dataclass(frozen=True)
class UserModule:
    """One top-level user module the FMU carries.

    Attributes
    ----------
    name : str
        Its import name in the user's process (``my_blocks``).
    private : str
        Its import name inside the FMU (``phs_user_<hash>_my_blocks``).
    path : Path
        The ``.py`` file, or the package folder.
    files : tuple of Path
        The source files carried, relative to ``path``'s parent.
    """

    name: str
    private: str
    path: Path
    files: tuple[Path, ...]

    @property
    def is_package(self) -> bool:
        return self.path.is_dir()


@dataclass(frozen=True)
class UserCode:
    """All user modules an FMU carries and the distributions they add to its requirements."""

    modules: tuple[UserModule, ...] = ()
    requirements: tuple[str, ...] = ()

    @property
    def names(self) -> dict[str, str]:
        """``{user name: private name}``."""
        return {m.name: m.private for m in self.modules}

    def private(self, module: str) -> str:
        """The private name of a (dotted) user module name (``my_pkg.blocks``)."""
        top, dot, rest = module.partition(".")
        return self.names[top] + dot + rest

    def digest(self) -> str:
        """SHA-256 over every carried file (names and contents)."""
        h = hashlib.sha256()
        for m in self.modules:
            for f in m.files:
                h.update(f.as_posix().encode() + b"\0" + (m.path.parent / f).read_bytes() + b"\0")
        return h.hexdigest()

    def write(self, folder: Path, package: str) -> list[Path]:
        """Write the carried copies (imports rewritten) into ``folder``; returns the top-level
        files and folders written."""
        mapping = {"phs_blocks": package, **self.names}
        out = []
        for m in self.modules:
            for f in m.files:
                target = folder / m.private / Path(*f.parts[1:]) if m.is_package else folder / f"{m.private}.py"
                target.parent.mkdir(parents=True, exist_ok=True)
                source = (m.path.parent / f).read_text(encoding="utf-8")
                target.write_text(rewrite_imports(source, mapping, str(m.path.parent / f)), encoding="utf-8")
            out.append(folder / (m.private if m.is_package else f"{m.private}.py"))
        return out


def module_path(name: str) -> Path:
    """The file (or package folder) of the imported top-level module ``name``.

    Raises
    ------
    PhsBlocksError
        If the module is not imported, has no Python source (built in, compiled, a namespace
        package) or is part of an installed distribution the FMU cannot carry as source.
    """
    module = sys.modules.get(name)
    if module is None:
        spec = importlib.util.find_spec(name)
        if spec is None:
            raise PhsBlocksError(f"cannot find module {name!r} on the Python path")
        origin = spec.origin
    else:
        origin = getattr(module, "__file__", None)
    if not origin or origin in ("built-in", "frozen"):
        raise PhsBlocksError(f"module {name!r} has no source file (built in, or a namespace package without "
                             "__init__.py): the FMU can carry only Python source")
    path = Path(origin).resolve()
    if path.suffix != ".py":
        raise PhsBlocksError(f"module {name!r} is {path.name}, a compiled module: the FMU can carry only "
                             "Python source (.py)")
    return path.parent if path.name == "__init__.py" else path


def collect(names: dict[str, Path], package: str = "phs_blocks") -> UserCode:
    """The user modules to carry: ``names`` (``{top-level name: file or package folder}``) and
    the modules with source they import, checked (see the module docstring).

    ``package`` is the name of the FMU's copy of phs_blocks the copies will import: it is part
    of their private names (``phs_user_<hash of package and source>_<name>``), so that a copy
    is never shared by FMUs carrying different phs_blocks code.

    Raises
    ------
    PhsBlocksError
        Naming the file, line and import that an FMU cannot carry.
    """
    distributions = importlib.metadata.packages_distributions()
    queue = dict(names)
    found: dict[str, tuple[Path, tuple[Path, ...]]] = {}
    extra: set[str] = set()
    while queue:
        name, path = queue.popitem()
        if name in found:
            continue
        if name == "phs_blocks" or PRIVATE.match(name):
            raise PhsBlocksError(f"a block module may not be called {name!r}")
        files = _sources(path)
        found[name] = (path, files)
        for f in files:
            for top, line in _imports(path.parent / f):
                if top in found or top in queue or top == "phs_blocks" or top in sys.stdlib_module_names \
                        or top == "__future__":
                    continue
                if top in distributions:
                    if top not in _ALWAYS:
                        extra.update(distributions[top])
                    continue
                try:
                    queue[top] = module_path(top)
                except PhsBlocksError as err:
                    raise PhsBlocksError(f"module {name!r} imports {top!r}, which an FMU cannot carry: {err.message}",
                                         f"{path.parent / f}:{line}") from None
    modules = []
    for name in sorted(found):
        path, files = found[name]
        h = hashlib.sha256(package.encode() + b"\0")
        for f in files:
            h.update(f.as_posix().encode() + b"\0" + (path.parent / f).read_bytes() + b"\0")
        modules.append(UserModule(name, f"{PREFIX}{h.hexdigest()[:10]}_{name}", path, files))
    return UserCode(tuple(modules), tuple(sorted(extra, key=str.lower)))


def _sources(path: Path) -> tuple[Path, ...]:
    """The ``.py`` files of a module (relative to its parent folder)."""
    if path.is_file():
        return (Path(path.name),)
    return tuple(sorted(p.relative_to(path.parent) for p in path.rglob("*.py") if "__pycache__" not in p.parts))


def _imports(path: Path) -> list[tuple[str, int]]:
    """``(top-level module, line)`` of the absolute imports in ``path`` (not those under ``if
    TYPE_CHECKING`` nor those in a ``try`` that catches ImportError)."""
    try:
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    except SyntaxError as err:
        raise PhsBlocksError(err.msg, f"{path}:{err.lineno}") from None
    out: list[tuple[str, int]] = []

    def guarded(node: ast.Try) -> bool:
        names = set()
        for h in node.handlers:
            for t in (h.type.elts if isinstance(h.type, ast.Tuple) else [h.type]):
                names.add(getattr(t, "id", None))
        return bool(names & {"ImportError", "ModuleNotFoundError", "Exception", None})

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and getattr(node.test, "id", getattr(node.test, "attr", None)) == "TYPE_CHECKING":
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Try) and guarded(node):
            for child in node.handlers + node.orelse + node.finalbody:
                visit(child)
            return
        if isinstance(node, ast.Import):
            out.extend((a.name.split(".")[0], node.lineno) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            out.append((node.module.split(".")[0], node.lineno))
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return out


def rewrite_imports(source: str, mapping: dict[str, str], filename: str = "<module>") -> str:
    """``source`` with the absolute imports of the top-level modules in ``mapping`` (old ->
    new name) renamed; only the import statements change.

    ``import phs_blocks as pb`` -> ``import new as pb``; ``import phs_blocks`` -> ``import new as
    phs_blocks``; ``import phs_blocks.core`` -> ``import new.core, new as phs_blocks`` (the name
    the code uses stays bound); ``from phs_blocks.core import X`` -> ``from new.core import X``.
    """
    tree = ast.parse(source, filename=filename)
    edits: list[tuple[int, int, int, int, str]] = []

    def renamed(name: str) -> str | None:
        top, dot, rest = name.partition(".")
        return mapping[top] + dot + rest if top in mapping else None

    for node in ast.walk(tree):
        if isinstance(node, ast.Import) and any(renamed(a.name) for a in node.names):
            aliases, bind = [], []
            for a in node.names:
                new = renamed(a.name)
                if new is None:
                    aliases.append(a)
                elif a.asname or "." not in a.name:
                    aliases.append(ast.alias(new, a.asname or a.name))
                else:  # `import pkg.sub` binds `pkg`
                    aliases.append(ast.alias(new))
                    bind.append(ast.alias(mapping[a.name.split(".")[0]], a.name.split(".")[0]))
            text = ast.unparse(ast.Import(aliases + bind))
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module and renamed(node.module):
            text = ast.unparse(ast.ImportFrom(renamed(node.module), node.names, 0))
        else:
            continue
        edits.append((node.lineno, node.col_offset, node.end_lineno, node.end_col_offset, text))
    lines = source.encode("utf-8").splitlines(keepends=True)
    for lineno, col, end_lineno, end_col, text in sorted(edits, reverse=True):
        first, last = lines[lineno - 1], lines[end_lineno - 1]
        lines[lineno - 1:end_lineno] = [first[:col] + text.encode("utf-8") + last[end_col:]]
    return b"".join(lines).decode("utf-8")
