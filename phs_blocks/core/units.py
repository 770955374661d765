"""SI units as dimensions, to check what blocks declare (a port's effort times flow is a power).

A unit is written as symbols with optional integer exponents, multiplied by spaces (or ``*``,
``.``, ``·``) and divided by ``/``: ``"N m/rad"``, ``"kg m^2/s"``, ``"kg/m3"``, ``"1/s"``.
Only unprefixed SI symbols are known (the package computes in SI units: ``mm`` is refused).
"""

from __future__ import annotations

import re
from functools import lru_cache

#: Exponents of (kg, m, s, A, K, mol, cd).
Dimension = tuple[int, int, int, int, int, int, int]

_BASE: dict[str, Dimension] = {
    "kg": (1, 0, 0, 0, 0, 0, 0),
    "m": (0, 1, 0, 0, 0, 0, 0),
    "s": (0, 0, 1, 0, 0, 0, 0),
    "A": (0, 0, 0, 1, 0, 0, 0),
    "K": (0, 0, 0, 0, 1, 0, 0),
    "mol": (0, 0, 0, 0, 0, 1, 0),
    "cd": (0, 0, 0, 0, 0, 0, 1),
}


def _of(text: str) -> Dimension:
    return _parse(text, _BASE)


def _parse(text: str, table: dict[str, Dimension]) -> Dimension:
    total = [0] * 7
    groups = text.replace("(", " ").replace(")", " ").split("/")
    for g, group in enumerate(groups):
        sign = 1 if g == 0 else -1
        for token in re.split(r"[\s*.·]+", group.strip()):
            if not token or token == "1":
                continue
            match = _TOKEN.match(token)
            if match is None or match.group(1) not in table:
                raise KeyError(token)
            power = int(match.group(2) or 1)
            for i, d in enumerate(table[match.group(1)]):
                total[i] += sign * power * d
    return tuple(total)  # type: ignore[return-value]


_TOKEN = re.compile(r"^([A-Za-zΩ]+)(?:\^|\*\*)?(-?\d+)?$")

_DERIVED = {
    "N": "kg m/s^2", "J": "kg m^2/s^2", "W": "kg m^2/s^3", "Pa": "kg/m s^2", "Hz": "1/s",
    "C": "A s", "V": "kg m^2/s^3 A", "ohm": "kg m^2/s^3 A^2", "Ω": "kg m^2/s^3 A^2",
    "S": "s^3 A^2/kg m^2", "F": "s^4 A^2/kg m^2", "H": "kg m^2/s^2 A^2", "Wb": "kg m^2/s^2 A",
    "T": "kg/s^2 A",
}
_UNITS: dict[str, Dimension] = dict(_BASE)
_UNITS.update({k: _of(v) for k, v in _DERIVED.items()})
_UNITS.update({"rad": (0,) * 7, "sr": (0,) * 7})  # type: ignore[dict-item]

WATT = _UNITS["W"]
JOULE = _UNITS["J"]
SECOND = _UNITS["s"]

#: The symbols :func:`dimension` knows.
KNOWN = tuple(sorted(_UNITS))


@lru_cache(maxsize=512)
def dimension(unit: str) -> Dimension:
    """The dimension of an SI unit string (``"1"`` or ``""``: dimensionless).

    Raises
    ------
    KeyError
        With the unknown symbol, for a unit that is not (unprefixed) SI.
    """
    return _parse(unit, _UNITS)


def multiply(*dims: Dimension, powers: tuple[int, ...] | None = None) -> Dimension:
    """The product of dimensions raised to ``powers`` (default all 1)."""
    powers = powers or (1,) * len(dims)
    return tuple(sum(p * d[i] for d, p in zip(dims, powers)) for i in range(7))  # type: ignore[return-value]
