"""Command-line values read the same way by every command."""

from __future__ import annotations

import math

from .errors import PhsBlocksError


def parse_assignments(text: str | None, option: str = "--set") -> dict[str, float]:
    """``"u_H=5000,tip_force=0"`` -> ``{"u_H": 5000.0, "tip_force": 0.0}``.

    Raises
    ------
    PhsBlocksError
        Naming ``option`` and the item: not ``NAME=NUMBER``, a number that is not finite, or a
        name given twice (``u_H=5,u_H=6``: which one was meant?).
    """
    out: dict[str, float] = {}
    for item in filter(None, (part.strip() for part in (text or "").split(","))):
        name, sep, value = item.partition("=")
        name = name.strip()
        try:
            number: float | None = float(value)
        except ValueError:
            number = None
        if not sep or not name or number is None or not math.isfinite(number):
            raise PhsBlocksError(f"expected NAME=VALUE with a finite number, got {item!r}", option)
        if name in out:
            raise PhsBlocksError(f"{name} is given twice ({name}={out[name]:g} and {item}): give it once", option)
        out[name] = number
    return out
