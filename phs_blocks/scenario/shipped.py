"""The scenarios shipped inside the package, and a scenario argument as a path: a file if there
is one, else a shipped scenario's name (``paper-6-chambers-pulse``)."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from ..core.errors import PhsBlocksError
from ..core.paths import as_path
from .schema import suggest

#: The scenario that runs when none is named: the paper's actuator, a 1 kV pulse.
DEFAULT_SCENARIO = "paper-6-chambers-pulse"


def shipped_scenario(name: str = DEFAULT_SCENARIO) -> Path:
    """Path of a scenario shipped inside the package."""
    return Path(str(resources.files("phs_blocks") / "scenarios" / f"{name}.yaml"))


def shipped_scenarios() -> list[str]:
    """Names of the scenarios shipped inside the package."""
    folder = resources.files("phs_blocks") / "scenarios"
    return sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml"))


def resolve_scenario(text: str | os.PathLike | None) -> Path:
    """A scenario argument as a path: a file if there is one, else a shipped scenario's name
    (with or without ``.yaml``); None: the shipped paper scenario.

    Raises
    ------
    PhsBlocksError
        For an empty string or what is no path, and for neither a file nor a shipped name (with
        a did-you-mean hint).
    """
    if text is None:
        return shipped_scenario()
    path = as_path(text, "scenario")
    text = str(path)
    if path.exists() or path.is_symlink():
        return path
    name = path.name[: -len(".yaml")] if path.name.endswith(".yaml") else path.name
    if path.parent == Path(".") and name in shipped_scenarios():
        return shipped_scenario(name)
    hint = suggest(name, shipped_scenarios())
    extra = f"; did you mean the shipped {hint!r}?" if hint else " (`phs-blocks scenarios` lists the shipped ones)"
    raise PhsBlocksError(f"file not found, and no shipped scenario has that name{extra}", text)
