"""One smooth design problem: the objective's residuals as a function of the continuous
variables, each evaluation an equilibrium, and their Jacobian by the adjoint.

The objective is ``J = |r|^2`` with residuals

* shape: ``(P(s_k) - (x_k, y_k)) / (L sqrt(N))`` for the ``N`` target rows, and
  ``(psi(s_k) - angle_k) / sqrt(N)`` where an angle is given, so that the shape part of ``J`` is
  ``rms^2``, the mean squared distance relative to the strip's length ``L`` (an angle error
  counts as the distance ``L dpsi``);
* voltage penalty: ``sqrt(w_V / n) u_j / u_ref,j`` for the ``n`` chamber inputs the design sets
  (``u_ref`` the largest level the bounds allow): ``w_V`` times the mean squared relative voltage;
* energy penalty: ``sqrt(w_E E / E_ref)``, ``E = hold_time * sum_j y_j u_j`` the energy the
  inputs supply to hold the shape for ``hold_time`` (J; ``y`` the conjugate outputs at the
  equilibrium, whose drift branches draw power as long as the voltage is held).
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..core.errors import DesignError, PhsBlocksError
from ..simulate import state_scales
from ..simulate.equilibrium import Equilibrium, EquilibriumEquations, EquilibriumError, solve_equilibrium
from ..simulate.signals import Constant
from .layout import Topology
from .sensitivity import Linearisation
from .shape import StripShape
from .target import Target
from .variables import Variable, put_value

#: Relative step of the residual differences for parameters that change block values.
PARAMETER_STEP = 1e-6
#: The same for variables that move nodes. The carried state's differences are smooth but have
#: a larger third derivative: a central difference is good to about 1e-5, Richardson's
#: extrapolation of two (``DesignProblem.precise``, twice the assemblies) to about 1e-7.
LAYOUT_STEP = 1e-4


@dataclass(frozen=True)
class Objective:
    """Penalties beside the shape error (dimensionless weights).

    Attributes
    ----------
    voltage : float
        Weight of the mean squared voltage relative to its largest allowed value.
    energy : float
        Weight of the supplied energy relative to ``energy_scale``.
    hold_time : float
        How long the shape is held, s (the energy is the supplied power times it).
    energy_scale : float or None
        J; default: the energy of the start design (1 J if it is zero).
    """

    voltage: float = 0.0
    energy: float = 0.0
    hold_time: float = 1.0
    energy_scale: float | None = None

    @classmethod
    def from_mapping(cls, value: Any) -> "Objective":
        """From ``None``, an :class:`Objective` or a mapping of its fields.

        Raises
        ------
        DesignError
            An unknown key or a weight that is not a finite number >= 0.
        """
        if value is None:
            return cls()
        if isinstance(value, cls):
            return value
        if not hasattr(value, "items"):
            raise DesignError(f"expected a mapping such as {{'voltage': 1e-3}}, got {value!r}", "objective")
        known = ("voltage", "energy", "hold_time", "energy_scale")
        out = {}
        for key, v in value.items():
            if key not in known:
                raise DesignError(f"unknown key (keys: {', '.join(known)})", f"objective.{key}")
            try:
                number = float(v)
            except (TypeError, ValueError):
                raise DesignError(f"expected a number, got {v!r}", f"objective.{key}") from None
            positive = key in ("hold_time", "energy_scale")
            if not np.isfinite(number) or number < 0 or (positive and number == 0):
                raise DesignError(f"must be a finite number {'>' if positive else '>='} 0, got {v!r}",
                                  f"objective.{key}")
            out[key] = number
        return cls(**out)


@dataclass
class Counter:
    """Equilibrium solves made and the time they took (s)."""

    solves: int = 0
    seconds: float = 0.0


@dataclass(eq=False)
class Point:
    """One evaluated design: its variables, scenario, equilibrium and residuals."""

    p: np.ndarray
    scenario: Any
    system: Any
    equations: EquilibriumEquations
    shape: StripShape
    eq: Equilibrium
    residual: np.ndarray
    rms: float
    energy: float
    peak_voltage: float
    cache: dict = field(default_factory=dict)

    @property
    def objective(self) -> float:
        return float(self.residual @ self.residual)


def carried(point: Point, system, shape: StripShape) -> Equilibrium | None:
    """``point``'s equilibrium carried onto another mesh of the same scenario (a start for the
    continuation): the beam's nodal values by :meth:`StripShape.carry`, every other state by
    name; None when a state has no counterpart."""
    old = {name: k for k, name in enumerate(point.system.state_names)}
    if point.system.input_names != system.input_names:
        return None
    xt = np.zeros(system.n_states)
    beam = set(np.concatenate(list(shape.dofs.values())).tolist())
    for k, name in enumerate(system.state_names):
        if k in beam or name.startswith("beam.p_"):
            continue
        if name not in old:
            return None
        xt[k] = point.eq.xt[old[name]]
    xt = point.shape.carry_onto(point.eq.xt, shape, xt)
    return Equilibrium(xt=xt, u=point.eq.u, e=np.zeros(0), H=0.0, y=np.zeros(0))


class DesignProblem:
    """The residuals of one smooth design problem.

    Parameters
    ----------
    data : dict
        The scenario mapping everything not varied here is taken from.
    source : str or None
        The scenario's file (user block modules are found beside it).
    variables : sequence of Variable
        The continuous variables (``input``, ``layout``, ``parameter``).
    topology : Topology or None
        The mesh's topology, when layout variables move chambers (else the mapping's mesh).
    target : Target
    objective : Objective
    voltage_inputs : sequence of str
        The chamber inputs (peak voltage, penalties).
    counter : Counter
        Counts the equilibrium solves.
    """

    def __init__(self, data: dict, source: str | None, variables: Sequence[Variable], topology: Topology | None,
                 target: Target, objective: Objective, voltage_inputs: Sequence[str], counter: Counter) -> None:
        self.data = data
        self.source = source
        self.variables = tuple(variables)
        self.topology = topology
        self.target = target
        self.objective = objective
        self.voltage_inputs = tuple(voltage_inputs)
        self.counter = counter
        self.length = float(data["beam"]["length"])
        self.s = target.arc_lengths(self.length)
        self.angled = np.flatnonzero(~np.isnan(target.angle))
        self.penalised = [j for j, v in enumerate(self.variables) if v.kind == "input" and v.input in self.voltage_inputs]
        self.u_ref = np.array([max(abs(v.offset + v.slope * v.lo), abs(v.offset + v.slope * v.hi), 1e-300)
                               for v in self.variables])
        self.energy_scale = objective.energy_scale
        self.precise = False
        self.path_step = None  # the solver's max_path_step (None: its default)
        self._systems: dict[tuple, tuple] = {}

    # -- the scenario and its system at a point -------------------------------------------------
    def mapping(self, p: np.ndarray) -> dict:
        data = copy.deepcopy(self.data)
        for v, value in zip(self.variables, p):
            put_value(data, v, value)
        if self.topology is not None:
            data["beam"].pop("max_element_length", None)
            data["beam"]["nodes"] = list(self.topology.nodes(data))
        return data

    def scenario_at(self, p: np.ndarray):
        """The validated scenario at ``p`` (raises :class:`DesignError` naming what it breaks)."""
        from ..scenario import Scenario

        try:
            return Scenario.from_dict(self.mapping(p), source=self.source)
        except PhsBlocksError as err:
            if isinstance(err, DesignError):
                raise
            raise DesignError(f"the design leaves the scenario's limits: {err}", "vary") from None

    def _structural_key(self, p: np.ndarray) -> tuple:
        return tuple(float(x) for v, x in zip(self.variables, p) if v.kind != "input")

    def _system(self, p: np.ndarray, scenario):
        key = self._structural_key(p)
        if key not in self._systems:
            if len(self._systems) > 8:
                self._systems.clear()
            system = scenario.build()
            self._systems[key] = (system, EquilibriumEquations(system), StripShape.of(scenario, system))
        return self._systems[key]

    @staticmethod
    def held_inputs(scenario, system) -> np.ndarray:
        """Every input held at its value of largest magnitude over the run, in ``system`` order."""
        t_end = scenario.simulation.t_end
        signals = scenario.signals
        return np.array([signals.get(name, Constant(0.0)).peak(t_end) for name in system.input_names], float)

    # -- evaluation ---------------------------------------------------------------------------
    def evaluate(self, p: np.ndarray, warm: Point | None = None) -> Point:
        """The design at ``p``: its equilibrium (continued from ``warm``'s where the state layout
        is the same, else from rest) and residuals.

        Raises
        ------
        EquilibriumError
            When there is no equilibrium on the loading path.
        DesignError
            When ``p`` makes an invalid scenario.
        """
        p = np.asarray(p, float)
        scenario = self.scenario_at(p)
        system, equations, shape = self._system(p, scenario)
        u = self.held_inputs(scenario, system)
        start = None
        if warm is not None:
            start = warm.eq if warm.system.state_names == system.state_names else carried(warm, system, shape)
        eq = self._solve(system, u, start)
        return self._point(p, scenario, system, equations, shape, eq)

    def _solve(self, system, u: np.ndarray, start: Equilibrium | None) -> Equilibrium:
        t0 = time.perf_counter()
        settings = {} if self.path_step is None else {"max_path_step": self.path_step}
        try:
            with np.errstate(all="ignore"):
                try:
                    return solve_equilibrium(system, u, start=start, **settings)
                except EquilibriumError:
                    if start is None:
                        raise
                    return solve_equilibrium(system, u, **settings)  # from rest, where the other path failed
        finally:
            self.counter.solves += 1
            self.counter.seconds += time.perf_counter() - t0

    def _point(self, p, scenario, system, equations, shape, eq) -> Point:
        P, psi = shape.at(eq.xt, self.s)
        N = self.s.size
        dist = (P - np.stack([self.target.x, self.target.y], -1)) / self.length
        parts = [dist.ravel() / np.sqrt(N), (psi[self.angled] - self.target.angle[self.angled]) / np.sqrt(N)]
        rms = float(np.sqrt((np.sum(dist**2) + np.sum(parts[1] ** 2 * N)) / N))
        index = {name: k for k, name in enumerate(system.input_names)}
        volts = [abs(eq.u[index[n]]) for n in self.voltage_inputs if n in index]
        if self.objective.voltage > 0 and self.penalised:
            w = np.sqrt(self.objective.voltage / len(self.penalised))
            parts.append(np.array([w * eq.u[index[self.variables[j].input]] / self.u_ref[j] for j in self.penalised]))
        energy = self._energy(system, eq.xt, eq.u)
        if self.objective.energy > 0:
            if self.energy_scale is None:
                self.energy_scale = energy if energy > 0 else 1.0
            parts.append(np.array([np.sqrt(self.objective.energy * max(energy, 0.0) / self.energy_scale)]))
        return Point(p, scenario, system, equations, shape, eq, np.concatenate(parts), rms, energy,
                     float(max(volts, default=0.0)))

    def _energy(self, system, xt: np.ndarray, u: np.ndarray) -> float | np.ndarray:
        """``hold_time * sum_j y_j u_j`` over the chamber inputs at one state or a stack of them (J)."""
        mask = np.array([n in self.voltage_inputs for n in system.input_names])
        y = np.atleast_2d(system.observe(xt)[2])
        out = self.objective.hold_time * (y[:, mask] @ u[mask])
        return float(out[0]) if np.ndim(xt) == 1 else out

    # -- derivatives ---------------------------------------------------------------------------
    def jacobian(self, point: Point) -> np.ndarray:
        """``dr/dp`` ``(n_r, n_p)`` at ``point``: exact in the inputs, the adjoint of the
        equilibrium's tangent for the state, the residual differenced at a fixed state for
        parameters that change block values."""
        if "jacobian" in point.cache:
            return point.cache["jacobian"]
        lin = Linearisation(point.equations, point.eq.xt, point.eq.u)
        dF_dp, dr_dp = self.parameter_derivatives(point, lin)
        dr_dz = self.state_derivative_of_residuals(point)[:, lin.unknown]
        point.cache["jacobian"] = lin.total(dr_dz, dr_dp, dF_dp)
        return point.cache["jacobian"]

    def gradient(self, point: Point) -> np.ndarray:
        """``dJ/dp`` of the objective ``J = |r|^2`` by one adjoint solve:
        ``T^T lambda = dJ/dz``, ``dJ/dp = dJ/dp|_z - lambda^T dF/dp``."""
        lin = Linearisation(point.equations, point.eq.xt, point.eq.u)
        dF_dp, dr_dp = self.parameter_derivatives(point, lin)
        r = point.residual
        dJ_dz = 2 * r @ self.state_derivative_of_residuals(point)[:, lin.unknown]
        return lin.total(dJ_dz, 2 * r @ dr_dp, dF_dp)[0]

    def parameter_derivatives(self, point: Point, lin: Linearisation) -> tuple[np.ndarray, np.ndarray]:
        """``(dF/dp, dr/dp)`` for :meth:`Linearisation.total`: the equations' and the residuals'
        change with each variable at a fixed state.

        For a variable that moves nodes, "the fixed state" is the same strip shape carried onto
        the moved mesh (:meth:`StripShape.carry`): at fixed nodal values a moved node would
        stretch its elements' stiff axial bars, and the differences would cancel to a few
        digits; carried, they stay small. With ``x(p)`` that carrying, ``dF`` is
        ``d F(x(p), p)/dp`` (its path rows ``(I - A S) dx/dp``) and ``dr`` is
        ``d r(x(p), p)/dp``, which gives the same total derivative.
        """
        system, u = point.system, point.eq.u
        n_r, n_p = point.residual.size, len(self.variables)
        df = np.zeros((system.n_states, n_p))
        dr = np.zeros((n_r, n_p))
        carried = np.zeros((system.n_states, n_p))
        G = lin.input_columns() if any(v.kind == "input" for v in self.variables) else None
        index = {name: k for k, name in enumerate(system.input_names)}
        for j, v in enumerate(self.variables):
            if v.kind == "input":
                k = index[v.input]
                df[:, j] = v.slope * G[:, k]
                du = np.zeros_like(u)
                du[k] = v.slope
                dr[:, j] = self._explicit_input(point, du)
                continue
            if v.kind == "layout":
                step = LAYOUT_STEP * max(abs(point.p[j]), v.span, 1e-12 * self.length)
                columns = self._difference(point, j, step)
                if self.precise:  # Richardson's extrapolation of two central differences
                    columns = [(4 * a - b) / 3 for a, b in zip(columns, self._difference(point, j, 2 * step))]
            else:
                columns = self._difference(point, j, PARAMETER_STEP * max(abs(point.p[j]), v.span, 1e-300))
            df[:, j], carried[:, j], dr[:, j] = columns
        dF = lin.residual_columns(df)
        n_balance = lin.equations.balance.size
        dF[n_balance:] = (lin.matrix @ carried[lin.unknown])[n_balance:]
        return dF, dr

    def _difference(self, point: Point, j: int, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Central differences of ``f``, the carried state and the residuals in variable ``j``."""
        system, xt, u = point.system, point.eq.xt, point.eq.u
        v = self.variables[j]
        ends = []
        for sign in (1.0, -1.0):
            q = point.p.copy()
            q[j] += sign * step
            scenario = self.scenario_at(q)
            system_q = scenario.build()
            if system_q.state_names != system.state_names:
                raise DesignError("the variable changes the state layout; it cannot be differentiated", v.key)
            shape_q = StripShape.of(scenario, system_q)
            ends.append((system_q, shape_q, point.shape.carry(xt, shape_q) if v.kind == "layout" else xt))
        (sys_a, shape_a, x_a), (sys_b, shape_b, x_b) = ends
        df = (sys_a.evaluate(x_a, u).f - sys_b.evaluate(x_b, u).f) / (2 * step)
        dr = (self._shape_residual(shape_a, x_a) - self._shape_residual(shape_b, x_b)) / (2 * step)
        if self.objective.energy > 0:
            dE = (self._energy(sys_a, x_a, u) - self._energy(sys_b, x_b, u)) / (2 * step)
            dr[-1] = self._energy_residual_derivative(point, dE)
        return df, (x_a - x_b) / (2 * step), dr

    def _shape_residual(self, shape: StripShape, xt: np.ndarray) -> np.ndarray:
        """The residuals as :meth:`_point` orders them, with only the shape part (the rest zero)."""
        P, psi = shape.at(xt, self.s)
        N = self.s.size
        parts = [(P / self.length).ravel() / np.sqrt(N), psi[self.angled] / np.sqrt(N)]
        head = np.concatenate(parts)
        return np.concatenate([head, np.zeros(self._tail_size())])

    def _tail_size(self) -> int:
        return (len(self.penalised) if self.objective.voltage > 0 else 0) + (1 if self.objective.energy > 0 else 0)

    def _explicit_input(self, point: Point, du: np.ndarray) -> np.ndarray:
        """``dr/du . du`` at the fixed state (the penalties only)."""
        out = np.zeros(point.residual.size)
        head = point.residual.size - self._tail_size()
        k = head
        if self.objective.voltage > 0 and self.penalised:
            w = np.sqrt(self.objective.voltage / len(self.penalised))
            index = {name: i for i, name in enumerate(point.system.input_names)}
            for j in self.penalised:
                out[k] = w * du[index[self.variables[j].input]] / self.u_ref[j]
                k += 1
        if self.objective.energy > 0:
            dE = self._energy(point.system, point.eq.xt, point.eq.u + du) - point.energy  # linear in u
            out[k] = self._energy_residual_derivative(point, dE)
        return out

    def _energy_residual_derivative(self, point: Point, dE):
        r = point.residual[-1]
        if r <= 0:
            return np.zeros_like(np.asarray(dE, float))
        return self.objective.energy * np.asarray(dE) / (2 * r * self.energy_scale)

    def state_derivative_of_residuals(self, point: Point) -> np.ndarray:
        """``dr/dxt`` ``(n_r, n)`` at the fixed parameters."""
        dP, dpsi = point.shape.derivative(point.eq.xt, self.s)
        N = self.s.size
        rows = [dP.reshape(-1, point.system.n_states) / (self.length * np.sqrt(N)), dpsi[self.angled] / np.sqrt(N)]
        out = np.vstack(rows + [np.zeros((self._tail_size(), point.system.n_states))])
        if self.objective.energy > 0:
            out[-1] = self._energy_residual_derivative(point, self._energy_gradient(point))
        return out

    def _energy_gradient(self, point: Point) -> np.ndarray:
        """``dE/dxt`` by central differences of the (closed-form) outputs, all states in one pass."""
        system, xt, u = point.system, point.eq.xt, point.eq.u
        scales = state_scales(system, {name: max(abs(x), 1.0) for name, x in zip(system.input_names, u)})
        steps = 1e-6 * np.maximum(np.abs(xt), scales)
        unknown = point.equations.unknown
        stack = np.repeat(xt[None], 2 * unknown.size, axis=0)
        stack[np.arange(unknown.size), unknown] += steps[unknown]
        stack[unknown.size + np.arange(unknown.size), unknown] -= steps[unknown]
        E = self._energy(system, stack, u)
        grad = np.zeros(system.n_states)
        grad[unknown] = (E[: unknown.size] - E[unknown.size:]) / (2 * steps[unknown])
        return grad
