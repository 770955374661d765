"""The outer search: starts, re-meshing, the number of inputs, derivative-free variables, and
the Pareto front. Each local search is :func:`phs_blocks.inverse_design.optimize.minimise` on one
smooth :class:`~phs_blocks.inverse_design.problem.DesignProblem`.

* **Re-meshing.** With placements free, a local search runs on one mesh topology; at its
  solution the mesh rule is applied again, and while it gives another topology the search goes
  on from there on the new one (at most :data:`REMESH_ROUNDS` times).
* **Multistart.** Placements make the problem non-convex (a chamber can serve the shape from
  more than one place): the search starts from the scenario's layout, from evenly spread
  chambers and from random layouts (``starts`` in all), and keeps the best.
* **Number of inputs** (``n_inputs``): every chamber first gets its own input; the designed
  voltages are then grouped into ``k`` inputs by the optimal one-dimensional clustering of their
  values, and the design is repeated for each ``k``; the fewest inputs that reach the tolerance
  win (else the lowest error).
* **Derivative-free variables** (``eta``, ``L_v``, ``L_p``): Nelder-Mead within their bounds
  over the local design of the others.
* **Pareto front** of shape error against peak voltage: the design repeated with the chamber
  voltages capped at a falling series of levels, each from the one before.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace
from typing import Callable, Sequence

import numpy as np

from ..core.errors import DesignError
from ..simulate.equilibrium import EquilibriumError
from .layout import Limits, Topology, chamber_spans, layout_limits, project
from .optimize import History, minimise
from .problem import Counter, DesignProblem, Objective, Point
from .target import Target
from .variables import Variable, put_value

#: Rounds of re-meshing at most (a placement near a count's edge may flip it back and forth).
REMESH_ROUNDS = 4

#: Points of the Pareto front (caps on the peak voltage) by default.
PARETO_POINTS = 8


@dataclass
class Setup:
    """What every stage of one design shares."""

    source: str | None
    target: Target
    objective: Objective
    min_gap: float
    max_element_length: float | None
    max_iterations: int
    counter: Counter = field(default_factory=Counter)
    history: History = field(default_factory=History)
    progress: Callable[[str], None] | None = None

    def say(self, text: str) -> None:
        if self.progress is not None:
            self.progress(text)


@dataclass
class Stage:
    """One smooth problem's variables, bounds and scenario mapping."""

    data: dict
    variables: tuple[Variable, ...]
    lo: np.ndarray
    hi: np.ndarray

    def values(self) -> np.ndarray:
        """The mapping's current values of the variables, clipped into the bounds."""
        out = []
        for v in self.variables:
            node = self.data
            for part in v.paths[0]:
                node = node[part]
            out.append(float(node))
        return np.clip(np.array(out, float), self.lo, self.hi)

    def with_values(self, p: np.ndarray) -> dict:
        data = copy.deepcopy(self.data)
        for v, x in zip(self.variables, p):
            put_value(data, v, x)
        return data

    @property
    def voltage_inputs(self) -> tuple[str, ...]:
        """The inputs driving chambers (voltages)."""
        return tuple(dict.fromkeys(c["input"] for c in self.data["chambers"]))

    @property
    def layout(self) -> bool:
        return any(v.kind == "layout" for v in self.variables)


@dataclass
class Outcome:
    """A local design: its point, its problem and the stage it solved."""

    point: Point
    problem: DesignProblem
    stage: Stage
    label: str = ""

    @property
    def objective(self) -> float:
        return self.point.objective


def limits_of(setup: Setup, stage: Stage, p: np.ndarray) -> Limits:
    """The layout limits of a stage about ``p``."""
    moved = np.zeros(len(stage.data["chambers"]), bool)
    for v in stage.variables:
        if v.kind == "layout":
            moved[list(v.chambers)] = True
    spans = chamber_spans(stage.with_values(p))
    order = np.argsort(spans[:, 0], kind="stable")
    return layout_limits(lambda q: chamber_spans(stage.with_values(q)), p, moved,
                         float(stage.data["beam"]["length"]), setup.min_gap, order)


def local(setup: Setup, stage: Stage, p0: np.ndarray, label: str, start: Point | None = None) -> Outcome:
    """A local design from ``p0``, re-meshing until the mesh rule agrees with the mesh searched on."""
    scale = np.where(stage.hi > stage.lo, stage.hi - stage.lo, 1.0)
    limits = limits_of(setup, stage, p0)
    p = project(np.asarray(p0, float), stage.lo, stage.hi, limits, scale)
    outcome = None
    for _ in range(REMESH_ROUNDS if stage.layout else 1):
        topology = Topology.of(stage.with_values(p), setup.max_element_length) if stage.layout else None
        problem = DesignProblem(stage.data, setup.source, stage.variables, topology, setup.target,
                                setup.objective, stage.voltage_inputs, setup.counter)
        point = minimise(problem, p, stage.lo, stage.hi, limits, history=setup.history, stage=label,
                         start=start, max_iterations=setup.max_iterations)
        outcome = Outcome(point, problem, stage, label)
        if topology is None or Topology.of(stage.with_values(point.p), setup.max_element_length) == topology:
            break
        p, start = point.p, point  # the next mesh's first equilibrium continues from this one
    return outcome


def starting_layouts(setup: Setup, stage: Stage, starts: int, seed: int) -> list[np.ndarray]:
    """The scenario's values, evenly spread chambers, then random layouts (``starts`` in all)."""
    p0 = stage.values()
    out = [p0]
    movable = [j for j, v in enumerate(stage.variables) if v.kind == "layout" and v.field == "start"]
    if not movable or starts <= 1:
        return out
    rng = np.random.default_rng(seed)
    spans = chamber_spans(stage.with_values(p0))
    lengths = spans[:, 2] - spans[:, 0]
    order = np.argsort(spans[:, 0], kind="stable")
    length = float(stage.data["beam"]["length"])
    free = max(length - lengths.sum(), 0.0)
    chamber_of = {stage.variables[j].chambers[0]: j for j in movable}
    for k in range(1, starts):
        gaps = np.full(order.size + 1, free / (order.size + 1)) if k == 1 else rng.dirichlet(np.ones(order.size + 1)) * free
        position, p = 0.0, p0.copy()
        for slot, i in enumerate(order):
            position += gaps[slot]
            if i in chamber_of:
                p[chamber_of[i]] = position
            position += lengths[i]
        out.append(p)
    return out


#: A start this close to the target (relative to the tolerance) ends the multistart.
GOOD_ENOUGH = 1e-2


def multistart(setup: Setup, stage: Stage, starts: int, seed: int, tolerance: float) -> Outcome:
    """The best of the local designs from :func:`starting_layouts`; the starts stop once one
    reaches ``GOOD_ENOUGH * tolerance``."""
    best = None
    for k, p0 in enumerate(starting_layouts(setup, stage, starts, seed)):
        label = "start" if k == 0 else f"start {k + 1}"
        try:
            outcome = local(setup, stage, p0, label)
        except DesignError:
            if k == 0:
                raise
            continue  # a random layout with no equilibrium: the other starts remain
        setup.say(f"{label}: rms {outcome.point.rms:.3g} L")
        if best is None or outcome.objective < best.objective:
            best = outcome
        if best.point.rms <= GOOD_ENOUGH * tolerance:
            break
    return best


# -- the number of inputs --------------------------------------------------------------------------
def clusters(values: np.ndarray, k: int) -> np.ndarray:
    """Group labels ``0..k-1`` of ``values`` minimising the within-group sum of squares (the
    optimal one-dimensional k-means, by dynamic programming over the sorted values); groups
    numbered in the order of their first member."""
    values = np.asarray(values, float)
    n = values.size
    order = np.argsort(values, kind="stable")
    v = values[order]
    prefix, prefix2 = np.concatenate([[0], np.cumsum(v)]), np.concatenate([[0], np.cumsum(v * v)])

    def cost(i, j):  # the sorted values i..j-1 in one group
        s, s2, m = prefix[j] - prefix[i], prefix2[j] - prefix2[i], j - i
        return s2 - s * s / m

    best = np.full((k + 1, n + 1), np.inf)
    cut = np.zeros((k + 1, n + 1), int)
    best[0, 0] = 0.0
    for g in range(1, k + 1):
        for j in range(g, n + 1):
            for i in range(g - 1, j):
                c = best[g - 1, i] + cost(i, j)
                if c < best[g, j]:
                    best[g, j], cut[g, j] = c, i
    labels_sorted = np.zeros(n, int)
    j = n
    for g in range(k, 0, -1):
        i = cut[g, j]
        labels_sorted[i:j] = g - 1
        j = i
    labels = np.empty(n, int)
    labels[order] = labels_sorted
    first = {}
    for lab in labels:
        first.setdefault(lab, len(first))
    return np.array([first[lab] for lab in labels])


def group_names(k: int, taken: Sequence[str]) -> list[str]:
    """``u_A, u_B, ...``, skipping names other inputs already use."""
    out, letter = [], 0
    while len(out) < k:
        name = "u_" + "".join(chr(ord("A") + d) for d in _digits(letter))
        letter += 1
        if name not in taken:
            out.append(name)
    return out


def _digits(n: int) -> list[int]:
    out = [n % 26]
    while n >= 26:
        n = n // 26 - 1
        out.insert(0, n % 26)
    return out


@dataclass(frozen=True)
class InputTemplate:
    """How a grouped input's level is written: a signal mapping, the number it sets and its
    affine map to the level, and the level's bounds (V)."""

    signal: dict
    field: str
    offset: float
    slope: float
    lo: float
    hi: float


def grouped_stage(base: Stage, p: np.ndarray, labels: np.ndarray, levels: np.ndarray, template: InputTemplate,
                  taken: Sequence[str]) -> tuple[Stage, np.ndarray]:
    """The stage with the chambers driven by ``max(labels) + 1`` inputs, and its start values:
    each group at the mean level of its chambers, ``base``'s other variables at ``p``."""
    k = int(labels.max()) + 1
    names = group_names(k, taken)
    data = copy.deepcopy(base.data)
    old = {c["input"] for c in data["chambers"]}
    for c, g in zip(data["chambers"], labels):
        c["input"] = names[g]
    for name in old:
        data["inputs"].pop(name, None)
    bounds = sorted(((template.lo - template.offset) / template.slope, (template.hi - template.offset) / template.slope))
    variables, p0 = [], []
    for g, name in enumerate(names):
        value = (float(np.mean(levels[labels == g])) - template.offset) / template.slope
        signal = copy.deepcopy(template.signal)
        signal[template.field] = value
        data["inputs"][name] = signal
        variables.append(Variable(f"inputs.{name}.{template.field}", (("inputs", name, template.field),), bounds[0],
                                  bounds[1], "input", input=name, offset=template.offset, slope=template.slope))
        p0.append(float(np.clip(value, *bounds)))
    keep = [j for j, v in enumerate(base.variables) if v.kind != "input"]
    stage = Stage(data, tuple(variables) + tuple(base.variables[j] for j in keep),
                  np.concatenate([np.full(k, bounds[0]), base.lo[keep]]),
                  np.concatenate([np.full(k, bounds[1]), base.hi[keep]]))
    return stage, np.concatenate([p0, np.asarray(p, float)[keep]])


def chamber_levels(outcome: Outcome) -> np.ndarray:
    """The level of each chamber's input at a design's equilibrium (V)."""
    point = outcome.point
    index = {n: k for k, n in enumerate(point.system.input_names)}
    return np.array([point.eq.u[index[c.input]] for c in point.scenario.chambers])


# -- derivative-free variables ----------------------------------------------------------------------
def derivative_free(setup: Setup, stage: Stage, outer: Sequence[Variable], inner: Callable[[Stage], Outcome],
                    ) -> Outcome:
    """Nelder-Mead over the ``outer`` variables (put into ``stage``'s mapping), each value the
    local design of the others."""
    from scipy.optimize import minimize

    lo = np.array([v.lo for v in outer])
    hi = np.array([v.hi for v in outer])
    span = np.where(hi > lo, hi - lo, 1.0)
    q0 = np.clip(np.array([_get(stage.data, v.paths[0]) for v in outer], float), lo, hi)
    best: dict = {}

    def at(y: np.ndarray) -> float:
        q = np.clip(lo + y * span, lo, hi)
        data = copy.deepcopy(stage.data)
        for v, x in zip(outer, q):
            put_value(data, v, x)
        try:
            outcome = inner(replace(stage, data=data))
        except (DesignError, EquilibriumError):
            return 1e6
        if "outcome" not in best or outcome.objective < best["outcome"].objective:
            best["outcome"] = outcome
            setup.say(f"derivative-free: rms {outcome.point.rms:.3g} L at "
                      + ", ".join(f"{v.key} = {x:.4g}" for v, x in zip(outer, q)))
        return outcome.objective

    y0 = (q0 - lo) / span
    simplex = [y0] + [np.clip(y0 + 0.2 * np.eye(len(outer))[j] * (1 if y0[j] < 0.8 else -1), 0, 1)
                      for j in range(len(outer))]
    minimize(at, y0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * len(outer),
             options={"initial_simplex": np.array(simplex), "maxfev": 12 * (len(outer) + 1), "xatol": 1e-4,
                      "fatol": 1e-14})
    if "outcome" not in best:
        raise DesignError("no value of the derivative-free variables gives an equilibrium", outer[0].key)
    return best["outcome"]


def _get(data, path):
    for part in path:
        data = data[part]
    return data


# -- Pareto ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ParetoPoint:
    """One design of the front: its voltage cap and peak voltage (V), error (m / L) and values."""

    cap: float
    peak_voltage: float
    rms: float
    values: dict

    def to_dict(self) -> dict:
        return {"cap": self.cap, "peak_voltage": self.peak_voltage, "rms": self.rms, **self.values}


def pareto_front(setup: Setup, best: Outcome, points: int) -> list[tuple[float, Outcome]]:
    """Designs with the chamber voltages capped at ``peak * (1 - k / points)``, k = 0 .. points-1,
    each continued from the one before (the first is ``best`` itself)."""
    out = [(best.point.peak_voltage, best)]
    previous = best
    for k in range(1, points):
        cap = best.point.peak_voltage * (1 - k / points)
        stage = capped(best.stage, cap)
        p0 = np.clip(previous.point.p, stage.lo, stage.hi)
        try:
            outcome = local(setup, stage, p0, f"pareto {k + 1}", start=previous.point)
        except DesignError:
            continue
        setup.say(f"pareto: peak {outcome.point.peak_voltage:.4g} V, rms {outcome.point.rms:.3g} L")
        out.append((cap, outcome))
        previous = outcome
    return out


def capped(stage: Stage, cap: float) -> Stage:
    """``stage`` with every chamber-input level within ``[-cap, cap]``."""
    lo, hi = stage.lo.copy(), stage.hi.copy()
    for j, v in enumerate(stage.variables):
        if v.kind == "input" and v.input in stage.voltage_inputs:
            a, b = sorted(((-cap - v.offset) / v.slope, (cap - v.offset) / v.slope))
            lo[j], hi[j] = max(lo[j], a), min(hi[j], b)
            if lo[j] > hi[j]:
                lo[j] = hi[j] = min(max(0.0, stage.lo[j]), stage.hi[j])
    return Stage(stage.data, stage.variables, lo, hi)


def non_dominated(front: list[ParetoPoint]) -> list[ParetoPoint]:
    """The points no other beats in both peak voltage and error, by rising peak voltage."""
    ordered = sorted(front, key=lambda q: (q.peak_voltage, q.rms))
    out: list[ParetoPoint] = []
    for q in ordered:
        if not out or q.rms < out[-1].rms:
            out.append(q)
    return out
