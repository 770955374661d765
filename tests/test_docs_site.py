"""The documentation site's sources: every public name of ``phs_blocks`` has an entry in the
API reference (a mkdocstrings ``::: path`` that resolves to that very object), and every topic
page of docs/ is in the navigation. ``mkdocs build --strict`` itself runs in CI (.ci/run)."""

from __future__ import annotations

import importlib
import re

import pytest

import phs_blocks as pb
from conftest import ROOT

yaml = pytest.importorskip("yaml")


class _MkdocsLoader(yaml.SafeLoader):
    """YAML as mkdocs reads it: ``!ENV [NAME, default]`` is the variable's value or the default."""


_MkdocsLoader.add_constructor("!ENV", lambda loader, node: loader.construct_sequence(node)[-1])

REFERENCE = sorted((ROOT / "docs" / "reference").glob("*.md"))


def resolve(path: str):
    """The object a mkdocstrings identifier names (the longest importable module, then attributes)."""
    parts = path.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(path)


def identifiers() -> list[str]:
    return [m for page in REFERENCE for m in re.findall(r"^::: ([\w.]+)$", page.read_text(), re.M)]


def test_every_public_name_is_in_the_reference():
    documented = identifiers()
    assert documented
    objects = [resolve(i) for i in documented]  # each identifier names something real
    missing = []
    for name in pb.__all__:
        if name == "__version__":
            ok = "phs_blocks.__version__" in documented
        else:
            target = getattr(pb, name)
            ok = any(obj is target for obj in objects)
        if not ok:
            missing.append(name)
    assert missing == []


def test_every_topic_page_is_in_the_navigation():
    config = yaml.load((ROOT / "mkdocs.yml").read_text(), Loader=_MkdocsLoader)
    assert config["docs_dir"] == "docs" and config["strict"] is True

    def pages(node):
        if isinstance(node, str):
            yield node
        elif isinstance(node, dict):
            for v in node.values():
                yield from pages(v)
        elif isinstance(node, list):
            for v in node:
                yield from pages(v)

    nav = set(pages(config["nav"]))
    topics = {p.name for p in (ROOT / "docs").glob("*.md")}
    assert topics - nav == set()
    assert {f"reference/{p.name}" for p in REFERENCE} <= nav
    for page in nav:
        assert (ROOT / "docs" / page).exists(), page
    assert {"mkdocstrings", "mkdocs-jupyter"} <= {next(iter(p)) if isinstance(p, dict) else p
                                                   for p in config["plugins"]}
