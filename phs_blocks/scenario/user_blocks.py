"""Blocks a scenario adds to its assembled graph: ``blocks:``, ``connections:`` and ``expose:``.

A block is named by its class: a built-in one by its name (``PointMass``, ``SpringDamper``,
``TorsionalSpringDamper``, ...; :data:`BUILT_IN`), a user's as ``"module:Class"`` or
``"path/to/file.py:Class"``. A module is looked up first in the scenario's folder (the working
folder for a mapping without a file), then on the Python path; a module loaded from the folder
is registered in ``sys.modules`` under its own name, so blocks made from it pickle like any
other. Two different files cannot both be the module ``my_blocks`` of one process: that is an
error naming both.

Endpoints of connections are the graph's nodes (``beam.torque[3]``, ``spring.q``,
``chamber2.hydraulics.theta``); ``[tip]`` stands for the beam's free end (``beam.v[tip]``).
"""

from __future__ import annotations

import difflib
import importlib
import importlib.util
import inspect
import os
import re
import sys
import traceback
from dataclasses import MISSING, dataclass, fields, is_dataclass
from pathlib import Path
from typing import Any, Callable

from .. import blocks as _blocks
from ..control import IdaPbcController
from ..core.block import Block
from ..core.errors import InterconnectionError, ParameterError, PhsBlocksError, ScenarioError

#: Built-in block classes a scenario names without a module.
BUILT_IN: dict[str, type[Block]] = {**{name: getattr(_blocks, name) for name in _blocks.__all__},
                                    "IdaPbcController": IdaPbcController}

#: Block names the HASEL graph uses itself.
RESERVED = re.compile(r"^(beam|sheet|chamber\d+)$")


@dataclass(frozen=True)
class BlockSpec:
    """One block of a scenario's ``blocks:`` section (picklable data; the class is imported when
    the block is made).

    Parameters
    ----------
    name : str
        The block's name in the graph.
    cls : str
        As written: ``"PointMass"``, ``"my_blocks:Spring"`` or ``"lib/my_blocks.py:Spring"``.
    parameters : tuple of (name, value)
        The dataclass fields given (numbers, strings, tuples).
    folder : str or None
        Absolute folder a module is looked up in first (the scenario's).
    """

    name: str
    cls: str
    parameters: tuple[tuple[str, Any], ...] = ()
    folder: str | None = None

    @property
    def values(self) -> dict[str, Any]:
        return dict(self.parameters)

    def block_class(self) -> type[Block]:
        """The class (imported on first use).

        Raises
        ------
        PhsBlocksError
            Naming the module or class that cannot be found or imported.
        """
        return load_class(self.cls, self.folder)

    def block(self) -> Block:
        """The block made from the parameters (its own checks apply)."""
        return self.block_class()(**self.values)

    def module_file(self) -> Path | None:
        """The file (a ``.py`` file or a package folder) of a user block's top-level module, to
        ship with the scenario (an FMU); None for a built-in block."""
        if ":" not in self.cls:
            return None
        module = sys.modules.get(_module_name(self.cls, self.folder)) or importlib.import_module(
            _module_name(self.cls, self.folder))
        top = sys.modules[module.__name__.split(".")[0]]
        path = Path(top.__file__)
        return path.parent if path.name == "__init__.py" else path

    def with_values(self, **changes: Any) -> "BlockSpec":
        """A copy with some parameters changed."""
        values = self.values
        values.update(changes)
        return BlockSpec(self.name, self.cls, tuple(values.items()), self.folder)

    def to_dict(self, relative_to: str | Path | None = None) -> dict[str, Any]:
        """The block's mapping; with ``relative_to``, a module that lives in the scenario's folder
        is named by its file relative to that folder."""
        cls = self.cls
        if relative_to is not None and ":" in cls and self.folder is not None:
            module, name = cls.rsplit(":", 1)
            local = Path(self.folder) / (module if _is_path(module) else f"{module}.py")
            if (_is_path(module) or "." not in module) and local.is_file():
                cls = f"{os.path.relpath(local.resolve(), Path(relative_to).resolve())}:{name}"
        return {"class": cls, **{k: (list(v) if isinstance(v, tuple) else v) for k, v in self.parameters}}


def _is_path(module: str) -> bool:
    return module.endswith(".py") or "/" in module or "\\" in module


def _module_name(text: str, folder: str | None) -> str:
    module = text.rsplit(":", 1)[0]
    return Path(module).stem if _is_path(module) else module


def load_class(text: str, folder: str | None) -> type[Block]:
    """The block class named ``text`` (see the module docstring)."""
    if ":" not in text:
        if text in BUILT_IN:
            return BUILT_IN[text]
        hint = difflib.get_close_matches(text, BUILT_IN, n=1, cutoff=0.6)
        extra = f"; did you mean {hint[0]!r}?" if hint else ""
        raise PhsBlocksError(f"unknown built-in block {text!r}{extra} (built-in: {', '.join(BUILT_IN)}; a block "
                             "of your own is 'module:Class')")
    module_text, class_name = text.rsplit(":", 1)
    if not module_text or not class_name.isidentifier():
        raise PhsBlocksError(f"expected 'module:Class' or 'file.py:Class', got {text!r}")
    module = _import(module_text, folder)
    cls = getattr(module, class_name, None)
    if cls is None:
        found = [n for n, v in vars(module).items() if inspect.isclass(v) and issubclass(v, Block) and v is not Block]
        hint = difflib.get_close_matches(class_name, found, n=1, cutoff=0.6)
        extra = f"; did you mean {hint[0]!r}?" if hint else ""
        raise PhsBlocksError(f"module {module.__name__!r} ({module.__file__}) has no {class_name!r}{extra} "
                             f"(its blocks: {', '.join(found) or 'none'})")
    if not (inspect.isclass(cls) and issubclass(cls, Block)):
        raise PhsBlocksError(f"{text!r} is not a block class (a subclass of phs_blocks.Block)")
    return cls


def _import(module_text: str, folder: str | None):
    base = Path(folder) if folder else Path.cwd()
    if _is_path(module_text):
        path = (base / module_text).resolve()
        if path.is_dir():
            path = path / "__init__.py"
        if not path.is_file():
            raise PhsBlocksError(f"no file {str(path)!r}")
        return _load(path.parent.name if path.name == "__init__.py" else path.stem, path)
    top = module_text.split(".")[0]
    for candidate in (base / f"{top}.py", base / top / "__init__.py"):
        if candidate.is_file():
            _load(top, candidate.resolve())
            break
    try:
        return importlib.import_module(module_text)
    except ModuleNotFoundError as err:
        if err.name is not None and module_text.startswith(err.name):
            raise PhsBlocksError(f"cannot find module {err.name!r} (looked in {base} and on the Python path)") from None
        raise PhsBlocksError(f"importing {module_text!r} failed: {_brief(err)}") from err
    except Exception as err:  # the user's module raised while being imported
        raise PhsBlocksError(f"importing {module_text!r} failed: {_brief(err)}") from err
    except SystemExit as err:
        raise PhsBlocksError(f"importing {module_text!r} failed: the module called sys.exit({err.code!r}) while "
                             "being imported") from None


def _load(name: str, path: Path):
    """Import the file ``path`` as the module ``name`` (a package for an ``__init__.py``)."""
    existing = sys.modules.get(name)
    if existing is not None:
        other = getattr(existing, "__file__", None)
        if other is not None and Path(other).resolve() == path:
            return existing
        if re.match(r"^phs_user_[0-9a-f]{10}_", name):  # a module an FMU carries: named by its content
            return existing
        raise PhsBlocksError(f"a different module {name!r} is already imported (from {other}); this scenario's "
                             f"is {path}: rename one of them")
    package = path.name == "__init__.py"
    spec = importlib.util.spec_from_file_location(
        name, path, submodule_search_locations=[str(path.parent)] if package else None)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException as err:
        del sys.modules[name]
        if isinstance(err, SystemExit):  # sys.exit() on import would end the run with its code, or 0
            raise PhsBlocksError(f"importing {name!r} from {path} failed: the module called sys.exit({err.code!r}) "
                                 "while being imported") from None
        if isinstance(err, Exception):
            raise PhsBlocksError(f"importing {name!r} from {path} failed: {_brief(err)}") from err
        raise
    return module


def _brief(err: BaseException) -> str:
    """``Type: message (file:line)`` of the innermost frame of an exception."""
    where = ""
    if isinstance(err, SyntaxError) and err.filename:
        where = f" ({err.filename}:{err.lineno})"
    else:
        frames = traceback.extract_tb(err.__traceback__)
        if frames:
            where = f" ({frames[-1].filename}:{frames[-1].lineno})"
    message = err.msg if isinstance(err, SyntaxError) else str(err)
    return f"{type(err).__name__}: {message}{where}"


def parameter_fields(cls: type[Block]) -> dict[str, Any]:
    """``{field: default or MISSING}`` of the parameters a block class takes."""
    if not is_dataclass(cls):
        return {}
    out = {}
    for f in fields(cls):
        if not f.init:
            continue
        default = f.default if f.default is not MISSING else (
            f.default_factory() if f.default_factory is not MISSING else MISSING)
        out[f.name] = default
    return out


def field_kind(cls: type[Block], name: str) -> str:
    """The annotation of a field as text (``"float"``, ``"int"``, ``"tuple[float, ...]"``)."""
    for f in fields(cls):
        if f.name == name:
            return f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    return ""


def make_block(spec: BlockSpec, where: Callable[[str | None], str | None] = lambda key: None) -> Block:
    """The block of ``spec``; any error becomes a :class:`ScenarioError` at ``blocks.<name>``
    (``blocks.<name>.<parameter>`` when the block names its parameter)."""
    path = f"blocks.{spec.name}"
    try:
        cls = spec.block_class()
    except PhsBlocksError as err:
        raise ScenarioError(err.message, f"{path}.class", where("class")) from None
    try:
        return cls(**spec.values)
    except ParameterError as err:
        field = (err.path or "").rsplit(".", 1)[-1]
        key = field if field in spec.values else None
        raise ScenarioError(f"{cls.__name__}: {err.message}", f"{path}.{key}" if key else path, where(key)) from None
    except PhsBlocksError as err:
        raise ScenarioError(f"{cls.__name__}: {err}", path, where(None)) from None
    except Exception as err:  # the user's __post_init__ refused the values
        raise ScenarioError(f"{cls.__name__}({', '.join(spec.values)}) failed: {_brief(err)}", path,
                            where(None)) from err


def resolve(endpoint: str, aliases: dict[str, str]) -> str:
    """An endpoint with ``[tip]`` replaced by the beam's free-end index."""
    for alias, value in aliases.items():
        endpoint = endpoint.replace(alias, value)
    return endpoint


def attach(model, blocks: tuple[BlockSpec, ...], connections: tuple[tuple[str, str], ...],
           expose: tuple[tuple[str, str], ...], aliases: dict[str, str],
           where: Callable[[str, str | None], str | None] = lambda path, key: None) -> None:
    """Add the blocks to ``model``, make the connections and expose the ports.

    ``where(section_path, key)`` gives the ``file:line`` of an entry for errors.

    Raises
    ------
    ScenarioError
        At ``blocks.<name>``, ``connections[i]`` or ``expose.<port>``.
    """
    for spec in blocks:
        block = make_block(spec, lambda key: where(f"blocks.{spec.name}", key))
        try:
            model.add(spec.name, block)
        except InterconnectionError as err:
            raise ScenarioError(err.message, f"blocks.{spec.name}", where(f"blocks.{spec.name}", None)) from None
    for i, (a, b) in enumerate(connections):
        try:
            model.connect(resolve(a, aliases), resolve(b, aliases))
        except InterconnectionError as err:
            raise ScenarioError(f"{err.path}: {err.message}" if err.path else err.message, f"connections[{i}]",
                                where("connections", i)) from None
    for port, name in expose:
        try:
            model.expose(resolve(port, aliases), name)
        except InterconnectionError as err:
            raise ScenarioError(err.message, f"expose.{port}", where("expose", port)) from None
