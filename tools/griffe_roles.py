"""A griffe extension for the documentation site: Sphinx roles in docstrings as Markdown code.

The docstrings are numpy style and some use Sphinx's cross-reference roles
(``:class:`~phs_blocks.simulate.Signal```, ``:attr:`names```, ``:func:`simulate```), which
mkdocstrings shows as written. This rewrites each role into inline code of the name it refers
to (the last component with ``~``, as Sphinx shows it), before the docstring is parsed.
mkdocs.yml loads it (``extensions: [tools/griffe_roles.py:SphinxRoles]``).
"""

from __future__ import annotations

import re
from typing import Any

import griffe

ROLE = re.compile(r":(?:py:)?(?:class|func|meth|attr|data|mod|exc|obj|const|term|ref):`(~?)([^`]+)`")


def plain(text: str) -> str:
    """``text`` with every Sphinx role replaced by inline code."""
    def code(match: re.Match) -> str:
        tilde, target = match.groups()
        return f"`{target.rsplit('.', 1)[-1] if tilde else target}`"

    return ROLE.sub(code, text)


class SphinxRoles(griffe.Extension):
    """Rewrite Sphinx roles in every docstring (see the module's docstring)."""

    def on_object(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = plain(obj.docstring.value)
