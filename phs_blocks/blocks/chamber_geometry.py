"""Planar geometry of a HASEL chamber's passive (triangular) compartment, (3)-(4), with derivatives.

All functions are vectorised over chambers (arrays of equal shape) and return first and second
partial derivatives with respect to the bending angle ``theta`` (rad) and the top-film length
``l_p`` (m), written out by hand (no symbolic code at run time).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Jet(NamedTuple):
    """A scalar field of (theta, l_p) with its derivatives up to ``order`` (None above it)."""

    value: np.ndarray
    t: np.ndarray | None = None
    l: np.ndarray | None = None
    tt: np.ndarray | None = None
    tl: np.ndarray | None = None
    ll: np.ndarray | None = None


def triangle_angle(theta: np.ndarray, l_p: np.ndarray, L_v: np.ndarray, order: int = 2) -> Jet:
    """``delta = (pi + theta)/2 - asin((L_v / l_p) sin((pi - theta)/2))`` (4), in rad."""
    c, sn, s, g, dl = _angle(theta, l_p, L_v, order)
    return Jet((np.pi + theta) / 2 - np.arcsin(s), *dl)


def _angle(theta, l_p, L_v, order: int):
    """Pieces of (4): cos and sin of theta/2, ``s = L_v cos(theta/2) / l_p``, ``g = sqrt(1 - s^2)``
    and the derivatives of delta up to ``order`` (a tuple of 0, 2 or 5 arrays)."""
    half = 0.5 * theta
    c, sn = np.cos(half), np.sin(half)
    s = L_v * c / l_p  # sin((pi - theta)/2) = cos(theta/2)
    if s.max() >= 1:  # s > 0 for |theta| < pi
        raise FloatingPointError(
            "chamber geometry undefined: l_p <= L_v cos(theta/2) (the top film is shorter than the base)"
        )
    g = np.sqrt(1 - s * s)
    if order == 0:
        return c, sn, s, g, ()
    s_t = -0.5 * L_v * sn / l_p
    t, l = 0.5 - s_t / g, s / (l_p * g)
    if order == 1:
        return c, sn, s, g, (t, l)
    s_l = -s / l_p
    g3 = g**3
    tt = -(-0.25 * s / g + s * s_t**2 / g3)
    tl = -(-s_t / (l_p * g) + s * s_t * s_l / g3)
    ll = -(2 * s / (l_p**2 * g) + s * s_l**2 / g3)
    return c, sn, s, g, (t, l, tt, tl, ll)


def coupling(theta: np.ndarray, l_p: np.ndarray, L_v: np.ndarray, order: int = 2) -> Jet:
    """Volume-conservation coupling ``d = 2 A_s / l_p = L_v sin(delta) / 2``, in m.

    ``sin(delta)`` and ``cos(delta)`` follow from (4) without trigonometric calls:
    ``sin(delta) = cos(theta/2) g + sin(theta/2) s``, ``cos(delta) = cos(theta/2) s - sin(theta/2) g``.
    """
    c, sn, s, g, dl = _angle(theta, l_p, L_v, order)
    b = 0.5 * L_v
    sin = c * g + sn * s
    if order == 0:
        return Jet(b * sin)
    cos = c * s - sn * g
    t, l = dl[0], dl[1]
    bc = b * cos
    if order == 1:
        return Jet(b * sin, bc * t, bc * l)
    tt, tl, ll = dl[2:]
    bs = b * sin
    return Jet(b * sin, bc * t, bc * l, tt=bc * tt - bs * t * t, tl=bc * tl - bs * t * l, ll=bc * ll - bs * l * l)


def passive_area(theta: np.ndarray, l_p: np.ndarray, L_v: np.ndarray, order: int = 2) -> Jet:
    """Area of the passive compartment ``A_s = l_p d / 2 = L_v l_p sin(delta) / 4`` (3), in m^2."""
    d = coupling(theta, l_p, L_v, order)
    half = 0.5 * l_p
    if order == 0:
        return Jet(half * d.value)
    t, l = half * d.t, half * d.l + 0.5 * d.value
    if order == 1:
        return Jet(half * d.value, t, l)
    return Jet(half * d.value, t, l, tt=half * d.tt, tl=half * d.tl + 0.5 * d.t, ll=half * d.ll + d.l)


def total_area(L_p: np.ndarray, L_v: np.ndarray) -> np.ndarray:
    """``A_T = A_s(0, L_p)`` (2), in m^2."""
    L_p = np.asarray(L_p, float)
    return passive_area(np.zeros_like(L_p), L_p, np.asarray(L_v, float), order=0).value
