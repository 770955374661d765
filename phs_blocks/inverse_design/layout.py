"""Where the chambers sit: the mesh that follows them smoothly, and the limits on placements.

The scenario's mesh rule (``beam.max_element_length``) puts nodes at the clamp, the free end and
every chamber's start, coupling point and end, and divides each interval between two of these
*breakpoints* evenly into ``ceil(length / max_element_length)`` elements. When a chamber moves
the counts jump and the state changes size, so the shape is not a smooth function of the
placements. A :class:`Topology` freezes the order of the breakpoints and the count of each
interval: its nodes then move affinely with the placements, the state keeps its meaning, and
the equilibrium is smooth in them. The design searches within one topology, re-meshes by the
rule at the solution and searches again until the rule gives back the same topology (the mesh
of ``design.yaml`` is then exactly the one designed on).

Limits, linear in the variables: each moved chamber stays on the strip, at least ``min_gap``
from the clamp, the free end and its neighbours, and the chambers keep their order along the
strip (they cannot pass through each other).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.errors import DesignError

#: Positions closer than this (times the strip's length) are one breakpoint, as in mesh_nodes.
POSITION_TOL = 1e-9


def chamber_spans(data: dict) -> np.ndarray:
    """``(k, 3)``: start, coupling point and end (m) of every chamber of a scenario mapping."""
    return np.array([[c["start"], c["start"] + c["L_e"] + c["L_v"] / 2, c["start"] + c["L_e"] + c["L_v"]]
                     for c in data["chambers"]], float).reshape(-1, 3)


@dataclass(frozen=True)
class Topology:
    """The order of the mesh's breakpoints and the element count of each interval.

    Attributes
    ----------
    labels : tuple of tuple
        Per breakpoint, the points it stands for: ``(-1, 0)`` the clamp, ``(-1, 1)`` the free
        end, ``(i, j)`` chamber ``i``'s start (``j = 0``), coupling point (1) or end (2).
    counts : tuple of int
        Elements in each interval between consecutive breakpoints.
    """

    labels: tuple[tuple[tuple[int, int], ...], ...]
    counts: tuple[int, ...]

    @classmethod
    def of(cls, data: dict, max_element_length: float) -> "Topology":
        """The topology the mesh rule gives for the scenario mapping ``data``."""
        length = float(data["beam"]["length"])
        tol = POSITION_TOL * length
        points = [(0.0, (-1, 0)), (length, (-1, 1))]
        points += [(float(z), (i, j)) for i, span in enumerate(chamber_spans(data)) for j, z in enumerate(span)]
        points.sort(key=lambda p: p[0])
        labels: list[list[tuple[int, int]]] = []
        positions: list[float] = []
        for z, label in points:
            if positions and z - positions[-1] <= tol:
                labels[-1].append(label)
            else:
                positions.append(z)
                labels.append([label])
        counts = tuple(max(1, math.ceil((b - a) / max_element_length * (1 - 1e-12)))
                       for a, b in zip(positions, positions[1:]))
        return cls(tuple(tuple(sorted(group)) for group in labels), counts)

    def breakpoints(self, data: dict) -> np.ndarray:
        """Breakpoint positions (m) for the chamber data of ``data`` (each from its first label)."""
        spans = chamber_spans(data)
        length = float(data["beam"]["length"])
        out = []
        for group in self.labels:
            i, j = group[0]
            out.append((0.0, length)[j] if i < 0 else spans[i, j])
        return np.array(out)

    def nodes(self, data: dict) -> tuple[float, ...]:
        """The mesh (m) of this topology at the placements of ``data``.

        Raises
        ------
        DesignError
            When the placements break the topology (an interval of zero or negative length).
        """
        b = self.breakpoints(data)
        if np.any(np.diff(b) <= 0):
            raise DesignError("the chambers' placements change the order of the mesh's breakpoints", "chambers")
        nodes = [0.0]
        for a, c, k in zip(b, b[1:], self.counts):
            nodes += list(np.linspace(a, c, k + 1)[1:])
        nodes[-1] = float(b[-1])
        return tuple(float(z) for z in nodes)


@dataclass(frozen=True)
class Limits:
    """Linear limits ``A p <= b`` on the layout variables (besides their bounds).

    Built by :func:`layout_limits`; ``A`` may have no rows.
    """

    A: np.ndarray
    b: np.ndarray
    reasons: tuple[str, ...]

    def violation(self, p: np.ndarray) -> np.ndarray:
        return self.A @ p - self.b if self.A.size else np.zeros(0)


def layout_limits(span_of, p0: np.ndarray, moved: np.ndarray, length: float, min_gap: float,
                  order: np.ndarray) -> Limits:
    """The limits on chambers that move.

    Parameters
    ----------
    span_of : callable
        ``p -> (k, 3)`` spans (start, coupling point, end) of every chamber; affine in ``p``.
    p0 : ndarray
        A point (the spans' affine coefficients are taken about it).
    moved : ndarray of bool
        ``(k,)``: which chambers the variables move.
    length : float
        The strip's length (m).
    min_gap : float
        Least distance (m) of a moved chamber from the clamp, the free end and its neighbours.
    order : ndarray of int
        The chambers in order along the strip (kept by the limits).
    """
    base = span_of(p0)
    n = p0.size
    grad = np.stack([span_of(p0 + np.eye(n)[j]) - base for j in range(n)], axis=-1) if n else np.zeros(base.shape + (0,))
    rows, rhs, reasons = [], [], []

    def add(coefficients, constant, reason):
        # coefficients . p + constant <= 0, written as A p <= b
        rows.append(coefficients)
        rhs.append(-constant + coefficients @ p0)
        reasons.append(reason)

    first, last = int(order[0]), int(order[-1])
    if moved[first]:  # start >= min_gap
        add(-grad[first, 0], -(base[first, 0] - min_gap), f"chambers[{first}] keeps {min_gap:g} m from the clamp")
    if moved[last]:  # end <= length - min_gap
        add(grad[last, 2], base[last, 2] - (length - min_gap),
            f"chambers[{last}] keeps {min_gap:g} m from the free end")
    for a, c in zip(order, order[1:]):
        if moved[a] or moved[c]:  # start_c - end_a >= min_gap
            add(grad[a, 2] - grad[c, 0], base[a, 2] - base[c, 0] + min_gap,
                f"chambers[{a}] and chambers[{c}] keep {min_gap:g} m apart")
    if not rows:
        return Limits(np.zeros((0, n)), np.zeros(0), ())
    return Limits(np.array(rows), np.array(rhs), tuple(reasons))


def project(p: np.ndarray, lo: np.ndarray, hi: np.ndarray, limits: Limits, scale: np.ndarray) -> np.ndarray:
    """The point nearest ``p`` (in the metric of ``scale``) within the bounds and the limits.

    Raises
    ------
    DesignError
        When no point satisfies them (the chambers do not fit with those gaps and bounds).
    """
    p = np.clip(p, lo, hi)
    if not limits.A.size or np.all(limits.violation(p) <= 1e-12 * np.max(np.abs(limits.b), initial=1.0)):
        return p
    from scipy.optimize import minimize

    y0 = p / scale
    res = minimize(lambda y: 0.5 * np.sum((y - y0) ** 2), y0, jac=lambda y: y - y0, method="SLSQP",
                   bounds=list(zip(lo / scale, hi / scale)),
                   constraints=[{"type": "ineq", "fun": lambda y: limits.b - limits.A @ (y * scale),
                                 "jac": lambda y: -limits.A * scale}], options={"ftol": 1e-14, "maxiter": 200})
    q = np.clip(res.x * scale, lo, hi)
    bad = limits.violation(q) > 1e-9 * max(np.max(np.abs(limits.b)), 1e-3)
    if bad.any():
        raise DesignError(f"the chambers cannot be placed within the bounds: {limits.reasons[int(np.flatnonzero(bad)[0])]}",
                          "vary")
    return q
