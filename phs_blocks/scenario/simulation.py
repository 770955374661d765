"""Running a scenario: its inputs over its time span (:func:`simulate`), under its controller
(:func:`simulate_closed_loop`), or its static rest state under constant inputs
(:func:`equilibrium`). Each returns a :class:`~phs_blocks.simulate.Result` with the scenario's
columns (docs/scenario-reference.md#results) and the strip's shape."""

from __future__ import annotations

import math
import numbers
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np

from ..blocks import GeometricallyExactBeam
from ..control import ControllerSpec, Family, Plant, ShapeReference, plant_of, run_closed_loop
from ..core.errors import ControlError, ScenarioError
from ..core.system import PortHamiltonianSystem
from ..simulate import Result, SolverSettings, Trajectory, simulate_system
from ..simulate.equilibrium import solve_equilibrium
from .build import build, input_signals
from .columns import chamber_points, probes, result_columns

if TYPE_CHECKING:
    from .spec import Scenario


def simulate(
    scenario: Scenario,
    progress: Callable[[float], None] | None = None,
    system: PortHamiltonianSystem | None = None,
    *,
    settings: SolverSettings | None = None,
    x0: np.ndarray | None = None,
) -> Result:
    """Run the scenario's inputs over its time span, under its ``controller`` if it has one
    (:func:`simulate_closed_loop`).

    Parameters
    ----------
    scenario : Scenario
    progress : callable, optional
        Called with the simulated time as the run goes.
    system : PortHamiltonianSystem, optional
        The scenario's assembled system, to reuse one.
    settings : SolverSettings, optional
        In place of the solver settings of the ``simulation`` section.
    x0 : ndarray, optional
        Initial state, momentum form (default: the rest state).
    """
    if scenario.controller is not None:
        return simulate_closed_loop(scenario, system=system, settings=settings, x0=x0, progress=progress)
    system = system or build(scenario)
    sim = scenario.simulation
    traj = simulate_system(system, input_signals(scenario, system), sim.t_end, sim.output_interval,
                           settings or sim.solver(), x0=x0, progress=progress)
    columns, units = result_columns(scenario, system, traj)
    info = dict(traj.stats, scenario=scenario.name, states=system.n_states)
    return Result(traj.time, columns, units, info, *shapes(scenario, system, traj.x))


def input_value(value: Any, name: str) -> float:
    """A constant input's value: a finite number (not a boolean, a string or an integer beyond
    the range of a double).

    Raises
    ------
    ScenarioError
        Naming the input.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ScenarioError(f"expected a number, got {type(value).__name__} ({value!r})"[:120], name)
    if isinstance(value, numbers.Integral) and abs(int(value)) > 1e308:
        raise ScenarioError(f"a {len(str(abs(int(value))))}-digit integer is beyond the range of a double", name)
    if not math.isfinite(float(value)):
        raise ScenarioError(f"expected a finite number, got {value!r}", name)
    return float(value)


def equilibrium(scenario: Scenario, inputs: Mapping[str, float] | None = None,
                system: PortHamiltonianSystem | None = None) -> Result:
    """The rest state under constant inputs, reached quasi-statically from rest, as a one-row
    :class:`~phs_blocks.simulate.Result` with the columns of :func:`simulate` (``time`` holds
    ``t_end``; the time integrals ``E_supplied`` and ``E_dissipated`` are NaN).

    ``inputs`` (name -> value) replaces the inputs' values at ``t_end`` (the default). Solved
    directly: Newton with continuation in the load
    (:func:`phs_blocks.simulate.equilibrium.solve_equilibrium`).

    Raises
    ------
    ScenarioError
        For an input the scenario does not have.
    EquilibriumError
        If no equilibrium is found.
    """
    system = system or build(scenario)
    t_end = scenario.simulation.t_end
    values = {name: float(s.at(t_end)) for name, s in zip(system.input_names, input_signals(scenario, system))}
    if inputs is not None and not isinstance(inputs, Mapping):
        raise ScenarioError(f"expected a mapping {{input name: value}}, got {type(inputs).__name__} "
                            f"({inputs!r})"[:120], "inputs")
    for name, value in (inputs or {}).items():
        if name not in values:
            raise ScenarioError(f"no such input (inputs: {', '.join(system.input_names)})", str(name))
        values[name] = input_value(value, name)
    u = np.array([values[name] for name in system.input_names])
    eq = solve_equilibrium(system, u)
    nan = np.array([np.nan])
    traj = Trajectory(np.array([t_end]), eq.xt[None], eq.e[None], np.array([eq.H]), nan, nan, u[None],
                      eq.y[None], dict(eq.stats))
    columns, units = result_columns(scenario, system, traj)
    info = dict(eq.stats, scenario=scenario.name, states=system.n_states, equilibrium=True)
    return Result(traj.time, columns, units, info, *shapes(scenario, system, eq.xt[None]))


def controller_plant(scenario: Scenario, system: PortHamiltonianSystem, inputs: tuple[str, ...] = ()) -> Plant:
    """The plant a controller driving ``inputs`` (default: every chamber's) sees in ``scenario``
    assembled as ``system``.

    Raises
    ------
    ControlError
        For the low-scale model (no tip) or an input that drives no chamber.
    """
    if scenario.beam is None:
        raise ControlError("tip control needs a beam (the low-scale model has no tip)", "controller")
    return plant_of(system, scenario.chambers, probes(scenario, system), inputs, chamber_points(scenario, system))


def simulate_closed_loop(
    scenario: Scenario,
    controller: ControllerSpec | None = None,
    *,
    t_end: float | None = None,
    system: PortHamiltonianSystem | None = None,
    family: Family | None = None,
    model: Scenario | None = None,
    delay: int = 0,
    settings: SolverSettings | None = None,
    x0: np.ndarray | None = None,
    progress: Callable[[float], None] | None = None,
) -> Result:
    """Run ``scenario`` under ``controller`` (default: the scenario's ``controller`` section).

    The driven inputs' signals in ``inputs`` are replaced by the controller; the others (a
    ``tip_force``) follow their signals. Columns: the scenario's, then ``reference``, the
    controller's records (``xi``, ``H_c``, ``reachable``...) and the closed-loop audit
    ``H_closed_loop``, ``closed_loop_residual`` (J) and ``E_electric`` (J, the amplifiers').

    Parameters
    ----------
    t_end : float, optional
        s (default: the scenario's).
    system : PortHamiltonianSystem, optional
        The scenario's assembled system, to reuse one.
    family : Family, optional
        The family of equilibria of the design model, to reuse one.
    model : Scenario, optional
        The scenario the controller is designed on (default ``scenario``; a different one, e.g.
        ``scenario.with_values(K_f=2.1)``, tests robustness to model error).
    delay : {0, 1}
        1 holds each command from the next sample on (as the FMU pair in libcosim does).
    settings, x0, progress
        As for :func:`simulate`.

    Returns
    -------
    Result
        ``info["unreachable"]`` lists ``(t, reference)`` where the reference first leaves
        ``[y(u_min), y(u_max)]``; a :class:`~phs_blocks.core.errors.ControlWarning` says so too.
    """
    spec = controller or scenario.controller
    if spec is None:
        raise ControlError("the scenario has no controller section", "controller")
    system = system or build(scenario)
    model = model or scenario
    model_system = system if model is scenario else build(model)
    run = run_closed_loop(spec, controller_plant(model, system, spec.inputs), input_signals(scenario, system),
                          scenario.simulation.t_end if t_end is None else t_end,
                          settings or scenario.simulation.solver(),
                          design=controller_plant(model, model_system, spec.inputs), family=family, delay=delay,
                          x0=x0, progress=progress)
    traj = run.trajectory
    columns, units = result_columns(scenario, system, traj)
    columns.update(run.columns)
    units.update(run.units)
    info = dict(run.info, scenario=scenario.name, states=system.n_states)
    beam, centreline = shapes(scenario, system, traj.x)
    if run.shape is not None and centreline is not None:
        columns["shape_error"] = shape_error(scenario, system, run.shape, traj.time, centreline)
        units["shape_error"] = "1"
    return Result(traj.time, columns, units, info, beam, centreline)


def shape_error(scenario: Scenario, system: PortHamiltonianSystem, shape: ShapeReference, time: np.ndarray,
                centreline: np.ndarray) -> np.ndarray:
    """The strip's distance from the shape reference at each sample: the root mean square, over
    the mesh nodes, of the distance between the node and where it is in the reference's
    equilibrium (the profiles' equilibria interpolated as the reference is), divided by the
    strip's length."""
    profiles = np.stack([shapes(scenario, system, target.state[None])[1][0] for target in shape.targets])
    out = np.empty(time.size)
    for k, t in enumerate(time):
        a, b, w = shape.weights(float(t))
        ref = (1 - w) * profiles[a] + w * profiles[b]
        out[k] = np.sqrt(np.mean(np.sum((centreline[k] - ref) ** 2, axis=-1)))
    assert scenario.beam is not None
    return out / scenario.beam.length


def shapes(scenario: Scenario, system: PortHamiltonianSystem, x: np.ndarray):
    """``(beam, centreline)`` of a :class:`~phs_blocks.simulate.Result`: the nodes and nodal
    ``(v, psi)`` (the linear beam's Hermite profile), and the centreline ``(x, y)`` of every node
    (m); ``(None, None)`` for the low-scale model."""
    if scenario.beam is None:
        return None, None
    block = scenario.beam.block(scenario.chambers)
    nodes = np.asarray(block.nodes)
    q = [system.index(f"beam.{k}[{i}]") for i in range(1, nodes.size) for k in ("v", "psi")]
    if isinstance(block, GeometricallyExactBeam):
        dofs = [system.index(f"beam.{k}[{i}]") for i in range(1, nodes.size) for k in ("u", "v", "psi")]
        return None, block.centreline(x[:, dofs])
    v = np.concatenate([np.zeros((x.shape[0], 1)), x[:, q[0::2]]], axis=1)
    return (nodes, x[:, q]), np.stack([np.broadcast_to(nodes, v.shape), v], axis=-1)
