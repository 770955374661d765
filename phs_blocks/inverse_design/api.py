"""``pb.design``: the voltages (and, where asked, placements, sizes, parameters and the number of
inputs) that hold a target shape at equilibrium."""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..core.errors import DesignError
from .optimize import Record
from .problem import DesignProblem, Objective, Point
from .search import (PARETO_POINTS, InputTemplate, Outcome, ParetoPoint, Setup, Stage, chamber_levels, clusters,
                     derivative_free, grouped_stage, local, multistart, non_dominated, pareto_front)
from .target import Target
from .variables import N_INPUTS, Variables, parse_vary


@dataclass(frozen=True, eq=False)
class Design:
    """A finished design.

    Attributes
    ----------
    scenario : Scenario
        The designed scenario; it runs as it is (its inputs hold the designed levels).
    rms : float
        Shape error of ``scenario``'s equilibrium (solved from rest), relative to the strip's
        length: the root mean square distance over the target rows divided by ``L``.
    target : Target
    s : ndarray
        The target rows' arc lengths (m; the free end filled in).
    achieved : ndarray
        ``(rows, 2)`` positions (m) of those material points at the equilibrium.
    achieved_angle : ndarray
        Their rotations (rad).
    centreline : ndarray
        ``(k, 2)`` the equilibrium's centreline at fine arc lengths ``arc`` (m), for plots.
    arc : ndarray
    values : dict
        The designed value of every variable by its name (SI), and ``n_inputs`` when designed.
    inputs : dict
        The level every input holds (V for voltages, N for a force).
    objective : float
        The objective at the design (rms^2 plus the penalties).
    peak_voltage, energy : float
        The largest chamber voltage (V) and the supplied energy over the hold time (J).
    chamber_angles : ndarray
        Each chamber's angle at the equilibrium (rad; across the chamber, end minus start, when
        it is coupled ``relative``, else the rotation at its coupling point).
    history : tuple of Record
        Every evaluation of the objective.
    pareto : tuple of ParetoPoint or None
        With ``pareto=True``: the non-dominated designs, by rising peak voltage.
    stats : dict
        ``solves`` (equilibrium solves), ``solve_seconds``, ``wall_time``, ``evaluations``,
        ``message``.
    """

    scenario: Any
    rms: float
    target: Target
    s: np.ndarray
    achieved: np.ndarray
    achieved_angle: np.ndarray
    centreline: np.ndarray
    arc: np.ndarray
    values: dict
    inputs: dict
    objective: float
    peak_voltage: float
    energy: float
    history: tuple[Record, ...]
    chamber_angles: np.ndarray = field(default_factory=lambda: np.zeros(0))
    pareto: tuple[ParetoPoint, ...] | None = None
    stats: dict = field(default_factory=dict)

    def hold(self, *, gains: Mapping[str, float] | None = None, u_max: float | None = None, period: float = 0.005,
             then: Sequence[tuple[float, "Design"]] = ()) -> Any:
        """The designed scenario under an IDA-PBC shape controller that holds the designed shape
        (its chamber angles as the ``shape`` reference; docs/control.md): the step from a target
        picture to a running closed loop (``.simulate()``, ``phs-blocks fmu build``).

        Parameters
        ----------
        gains : mapping, optional
            Controller gains (``k_P``, ``k_S``, ...; the others take their defaults).
        u_max : float, optional
            The amplifiers' limit, V (default: 1000 V, or 1.25 times the designed peak voltage
            if that is higher, leaving the integrators room against a load).
        period : float
            Sampling period, s.
        then : sequence of (float, Design)
            Morph on to other designs of the same layout: ``(t, design)``, ``t`` rising (s). The
            reference starts at this design's shape (time 0) and moves linearly from each
            shape to the next, reaching each design's at its ``t``; the last is held after it.

        Returns
        -------
        Scenario
            ``self.scenario`` with a ``controller`` section.

        Raises
        ------
        DesignError
            If a later design has another number of chambers.
        """
        from ..scenario.spec import Scenario

        n = len(self.chamber_angles)
        for t, other in then:
            if len(other.chamber_angles) != n:
                raise DesignError(f"a design to morph to has {len(other.chamber_angles)} chambers, this one {n}",
                                  "then")
        limit = float(u_max) if u_max is not None else max(1000.0, 1.25 * float(self.peak_voltage))
        section: dict[str, Any] = {"kind": "ida_pbc", "limits": {"u_min": 0.0, "u_max": limit}, "period": period}
        if gains:
            section["gains"] = {k: float(v) for k, v in gains.items()}
        angles = [float(a) for a in self.chamber_angles]
        if then:
            section["shape"] = [{"t": 0.0, "angles": angles}] + [
                {"t": float(t), "angles": [float(a) for a in other.chamber_angles]} for t, other in then]
        else:
            section["shape"] = angles
        data = self.scenario.to_dict()
        data["controller"] = section
        return Scenario.from_dict(data, source=self.scenario.source)


def design(scenario, target, vary: Mapping[str, Any], *, u_max: float | None = None, min_gap: float = 1e-3,
           objective: Mapping[str, float] | Objective | None = None, pareto: bool | int = False,
           starts: int | None = None, seed: int = 0, tolerance: float = 1e-3, max_iterations: int = 40,
           progress: Callable[[str], None] | None = None) -> Design:
    """Find the inputs (and, where varied, placements, sizes, parameters, the number of inputs)
    whose equilibrium reproduces a target shape.

    Parameters
    ----------
    scenario : Scenario or str
        A beam scenario (or its file / shipped name), either beam theory. Its inputs are held at
        their levels (each one's value of largest magnitude over the run, as ``sweep --static``).
    target : Target, str or Path
        The shape: a CSV with columns ``s, x, y`` (optional ``angle``), one of ``x, y, angle``
        (a tip pose), or a :class:`Target` (``Target.tip_pose(x, y, angle)``).
    vary : mapping
        Variable name -> ``(LO, HI)`` (SI). Names as for sweeps: ``inputs.u_A.value``,
        ``inputs.u_H.amplitude`` (levels), ``chambers[0].start`` or ``chambers[*].start``
        (placements; one variable per chamber), ``chambers[2].L_e`` (electrode length: size),
        ``K_f``, ``chambers[1].alpha``, ``E`` (parameters), ``eta``, ``L_v``, ``L_p`` (searched
        without derivatives) and ``n_inputs`` (whole numbers: how many independent voltages).
    u_max : float, optional
        Largest magnitude of every chamber voltage, V (beside the bounds in ``vary``).
    min_gap : float
        Least distance (m) a moved chamber keeps from its neighbours, the clamp and the free end.
    objective : mapping, optional
        Penalties: ``{"voltage": w_V, "energy": w_E, "hold_time": s, "energy_scale": J}``
        (:class:`~phs_blocks.inverse_design.problem.Objective`); ``energy_scale`` defaults to the
        supplied energy of the start design.
    pareto : bool or int
        Also trace the front of shape error against peak voltage (an int: its number of points).
    starts : int, optional
        Starting layouts when placements vary (default 3; 1 otherwise).
    seed : int
        Of the random starting layouts.
    tolerance : float
        The shape error (relative to the length) a design should reach; with ``n_inputs`` the
        fewest inputs that reach it win.
    max_iterations : int
        Evaluations per local search.
    progress : callable, optional
        Called with a line of text at each stage.

    Returns
    -------
    Design

    Raises
    ------
    DesignError
        Naming the key or file: a missing or malformed target, an unknown or undesignable
        variable, bounds with ``LO > HI``, limits no layout satisfies, no equilibrium at the start.
    """
    wall = time.perf_counter()
    scenario = _scenario(scenario)
    target = target if isinstance(target, Target) else Target.from_csv(target)
    variables = parse_vary(vary, scenario)
    objective = Objective.from_mapping(objective)
    length = scenario.beam.length
    target.arc_lengths(length)  # rows off the strip fail before anything runs
    for name, value in (("u_max", u_max), ("min_gap", min_gap), ("tolerance", tolerance)):
        if value is not None and not (isinstance(value, (int, float, np.integer, np.floating)) and np.isfinite(value)
                                      and value > 0):
            raise DesignError(f"must be a positive number, got {value!r}", name)
    for name, value in (("max_iterations", max_iterations), ("starts", starts),
                        ("pareto", None if isinstance(pareto, bool) else pareto)):
        if value is not None and (not isinstance(value, (int, np.integer)) or value < (2 if name == "pareto" else 1)):
            raise DesignError(f"must be a whole number >= {2 if name == 'pareto' else 1}, got {value!r}", name)
    data = scenario.to_dict()
    data.pop("controller", None)  # the design is of the rest shape the inputs hold, open loop
    moves = any(v.kind == "layout" for v in variables.items) or any(v.field in ("L_v",) for v in variables.of_kind("path"))
    if moves and scenario.beam.nodes is not None:
        raise DesignError("a fixed mesh cannot follow moved or resized chambers; give beam.max_element_length "
                          "instead of beam.nodes", "beam.nodes")
    smooth = variables.of_kind("input", "layout", "parameter")
    stage = Stage(data, smooth, np.array([v.lo for v in smooth]), np.array([v.hi for v in smooth]))
    stage = _voltage_limits(stage, u_max)
    setup = Setup(scenario.source, target, objective, float(min_gap), scenario.beam.max_element_length,
                  max_iterations, progress=progress)
    if objective.energy > 0 and objective.energy_scale is None:  # one scale for every stage of the design
        start = _starting_voltages(stage)
        probe = DesignProblem(start.with_values(start.values()), setup.source, (), None, target, Objective(),
                              start.voltage_inputs, setup.counter)
        energy = probe.evaluate(np.zeros(0)).energy
        setup.objective = replace(objective, energy_scale=energy if energy > 0 else 1.0)
    if starts is None:
        starts = 3 if stage.layout else 1

    def inner(stage: Stage) -> Outcome:
        if variables.n_inputs is not None:
            return _design_inputs(setup, stage, variables, u_max, starts, seed, tolerance)
        return multistart(setup, _starting_voltages(stage), starts, seed, tolerance)

    outer = variables.of_kind("path")
    best = derivative_free(setup, stage, outer, inner) if outer else inner(stage)
    front = None
    if pareto:
        points = PARETO_POINTS if pareto is True else int(pareto)
        front = tuple(non_dominated([_pareto_point(cap, o) for cap, o in pareto_front(setup, best, points)]))
    return _finish(setup, best, variables, front, wall, tolerance)


def _scenario(scenario):
    from ..scenario import Scenario, load_scenario

    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, (str, Path)):
        return load_scenario(scenario)
    raise DesignError(f"expected a Scenario or a scenario file, got {type(scenario).__name__}", "scenario")


def _voltage_limits(stage: Stage, u_max: float | None) -> Stage:
    """Intersect the chamber voltages' bounds with ``[-u_max, u_max]``."""
    if u_max is None:
        return stage
    lo, hi = stage.lo.copy(), stage.hi.copy()
    for j, v in enumerate(stage.variables):
        if v.kind == "input" and v.input in stage.voltage_inputs:
            a, b = sorted(((-u_max - v.offset) / v.slope, (u_max - v.offset) / v.slope))
            lo[j], hi[j] = max(lo[j], a), min(hi[j], b)
            if lo[j] > hi[j]:
                raise DesignError(f"the bounds {v.lo:g}:{v.hi:g} leave no level within u_max = {u_max:g} V", v.key)
    return Stage(stage.data, stage.variables, lo, hi)


def _starting_voltages(stage: Stage) -> Stage:
    """A chamber voltage that starts at zero starts inside its range instead: the shape is even in
    the voltage, so zero is a stationary point of the objective."""
    data = copy.deepcopy(stage.data)
    values = stage.values()
    for j, v in enumerate(stage.variables):
        if v.kind == "input" and v.input in stage.voltage_inputs and v.offset + v.slope * values[j] == 0:
            level_hi = v.offset + v.slope * stage.hi[j]
            level_lo = v.offset + v.slope * stage.lo[j]
            level = 0.5 * (level_hi if abs(level_hi) >= abs(level_lo) else level_lo)
            data["inputs"][v.input][v.field] = (level - v.offset) / v.slope
    return Stage(data, stage.variables, stage.lo, stage.hi)


def _design_inputs(setup: Setup, stage: Stage, variables: Variables, u_max, starts: int, seed: int,
                   tolerance: float) -> Outcome:
    """The number of independent voltage inputs: one per chamber first, then grouped."""
    template = _input_template(stage, u_max)
    n = len(stage.data["chambers"])
    taken = [name for name in stage.data["inputs"] if name not in stage.voltage_inputs]
    levels = _chamber_start_levels(stage, template)
    own, p0 = grouped_stage(stage, stage.values(), np.arange(n), levels, template, taken)
    setup.say(f"{n_label(n)}: one per chamber")
    first = multistart(setup, _starting_voltages(_with_start(own, p0)), starts, seed, tolerance)
    lo, hi = variables.n_inputs
    candidates = {n: first} if lo <= n <= hi else {}
    levels = chamber_levels(first)
    for k in range(lo, min(hi, n - 1) + 1):
        grouped, q0 = grouped_stage(first.stage, first.point.p, clusters(levels, k), levels, template, taken)
        outcome = local(setup, grouped, q0, n_label(k))
        setup.say(f"{n_label(k)}: rms {outcome.point.rms:.3g} L")
        candidates[k] = outcome
        if outcome.point.rms <= tolerance:
            break
    reaching = sorted(k for k, o in candidates.items() if o.point.rms <= tolerance)
    k = reaching[0] if reaching else min(candidates, key=lambda k: candidates[k].objective)
    return candidates[k]


def n_label(k: int) -> str:
    return f"{k} input" + ("s" if k != 1 else "")


def _with_start(stage: Stage, p0: np.ndarray) -> Stage:
    return Stage(stage.with_values(p0), stage.variables, stage.lo, stage.hi)


def _input_template(stage: Stage, u_max: float | None) -> InputTemplate:
    """How grouped inputs are written: like the first varied chamber voltage, else constants
    within ``[0, u_max]``."""
    chosen = [(j, v) for j, v in enumerate(stage.variables) if v.kind == "input" and v.input in stage.voltage_inputs]
    if chosen:
        levels = [v.offset + v.slope * b for j, v in chosen for b in (stage.lo[j], stage.hi[j])]
        j, v = chosen[0]
        return InputTemplate(copy.deepcopy(stage.data["inputs"][v.input]), v.field, v.offset, v.slope,
                             min(levels), max(levels))
    if u_max is None:
        raise DesignError("give u_max, or vary a voltage's level (inputs.u_H.amplitude=LO:HI), for the bounds of "
                          "the designed inputs", N_INPUTS)
    return InputTemplate({"kind": "constant", "value": 0.0}, "value", 0.0, 1.0, 0.0, float(u_max))


def _chamber_start_levels(stage: Stage, template: InputTemplate) -> np.ndarray:
    from ..scenario import Scenario

    sc = Scenario.from_dict(stage.data)
    t_end = sc.simulation.t_end
    signals = sc.signals
    levels = np.array([signals[c.input].peak(t_end) for c in sc.chambers], float)
    middle = 0.5 * (template.lo + template.hi) if template.lo + template.hi != 0 else 0.5 * template.hi
    return np.where(levels == 0, middle, np.clip(levels, template.lo, template.hi))


def _pareto_point(cap: float, outcome: Outcome) -> ParetoPoint:
    values = {v.key: float(x) for v, x in zip(outcome.stage.variables, outcome.point.p)}
    return ParetoPoint(float(cap), outcome.point.peak_voltage, outcome.point.rms, values)


def _finish(setup: Setup, best: Outcome, variables: Variables, front, wall: float, tolerance: float) -> Design:
    """The designed scenario on the scenario's own mesh rule, its equilibrium solved from rest."""
    from ..scenario import Scenario

    data = best.stage.with_values(best.point.p)
    scenario = Scenario.from_dict(data, source=setup.source)
    final = DesignProblem(data, setup.source, (), None, setup.target, setup.objective, best.stage.voltage_inputs,
                          setup.counter)
    final.energy_scale = best.problem.energy_scale
    point: Point = final.evaluate(np.zeros(0))
    shape = point.shape
    arc = np.linspace(0.0, scenario.beam.length, 241)
    P, psi = shape.at(point.eq.xt, final.s)
    values = {v.key: float(x) for v, x in zip(best.stage.variables, best.point.p)}
    for v in variables.of_kind("path"):
        node = data
        for part in v.paths[0]:
            node = node[part]
        values[v.key] = float(node)
    if variables.n_inputs is not None:
        values[N_INPUTS] = len(best.stage.voltage_inputs)
    inputs = {name: float(x) for name, x in zip(point.system.input_names, point.eq.u)}
    message = (f"the shape error is within the tolerance {tolerance:g} of the length" if point.rms <= tolerance else
               f"the shape error stays above the tolerance {tolerance:g} of the length: the target may be out of "
               "reach within the limits")
    stats = dict(solves=setup.counter.solves, solve_seconds=setup.counter.seconds, evaluations=len(setup.history),
                 wall_time=time.perf_counter() - wall, message=message)
    ends = np.array([(c.start, c.end) if c.coupling == "relative" else (c.coupling_point, c.coupling_point)
                     for c in scenario.chambers]).reshape(-1, 2)
    rotations = shape.at(point.eq.xt, ends.ravel())[1].reshape(-1, 2)  # nodes sit at these points
    angles = np.where([c.coupling == "relative" for c in scenario.chambers], rotations[:, 1] - rotations[:, 0],
                      rotations[:, 0])
    return Design(scenario, point.rms, setup.target, final.s, P, psi, shape.at(point.eq.xt, arc)[0], arc, values,
                  inputs, point.objective, point.peak_voltage, point.energy, tuple(setup.history), angles, front, stats)
