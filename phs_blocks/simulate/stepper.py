"""Communication-step integration for co-simulation: inputs held between steps, the integrator
kept across steps, and the whole state capturable for rollback.

The integrator may run ahead of the communication time (its steps are not cut at every
communication point); states at communication points come from its dense output. When the
inputs change, integration restarts from the interpolated state, reusing the Jacobian and the
step size as hints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..core.system import Evaluation, PortHamiltonianSystem
from .integrator import Integrator, resolve
from .radau import SolverError
from .run import SolverSettings
from .signals import Constant
from .tolerances import tolerances


@dataclass(frozen=True)
class StepperState:
    """Everything a :class:`Stepper` needs to continue: picklable, so it serialises."""

    t: float
    y: np.ndarray
    u: np.ndarray
    solver: object | None
    solver_u: np.ndarray | None


class Stepper:
    """Advance ``system`` through communication steps.

    Parameters
    ----------
    system : PortHamiltonianSystem
    settings : SolverSettings
    input_magnitudes : mapping, optional
        Typical largest magnitude of each input (for the absolute tolerances).
    x0 : ndarray, optional
        Initial momentum-form state (rest by default).
    t0 : float
        Initial time in s.
    """

    def __init__(
        self,
        system: PortHamiltonianSystem,
        settings: SolverSettings | None = None,
        input_magnitudes: Mapping[str, float] | None = None,
        x0: np.ndarray | None = None,
        t0: float = 0.0,
    ) -> None:
        self.system = system
        self.settings = settings = settings or SolverSettings()
        m = len(system.input_names)
        magnitudes = dict(input_magnitudes or {})
        signals = [Constant(magnitudes.get(name, 1.0)) for name in system.input_names]
        self.atol = tolerances(system, signals, 1.0, settings)
        self._method = resolve(settings.method)
        y0 = np.concatenate([system.to_descriptor(system.x0 if x0 is None else x0), [0.0, 0.0]])
        self._t = float(t0)
        self._y = y0
        self._u = np.zeros(m)
        self._solver: Integrator | None = None
        self._solver_u: np.ndarray | None = None
        self._out = np.zeros(1)
        self._y_out = np.zeros((1, y0.size))

    # -- inputs and time -----------------------------------------------------------------
    @property
    def t(self) -> float:
        return self._t

    @property
    def inputs(self) -> np.ndarray:
        return self._u.copy()

    def set_inputs(self, u: np.ndarray) -> None:
        """Inputs (ordered as ``system.input_names``) held from now until changed."""
        u = np.array(u, float).reshape(len(self.system.input_names))  # a copy
        if not np.all(np.isfinite(u)):
            raise ValueError("inputs must be finite")
        self._u = u

    def advance(self, t_new: float) -> None:
        """Integrate from :attr:`t` to ``t_new`` with the inputs held."""
        if not math.isfinite(t_new):
            raise SolverError(f"cannot integrate to t = {t_new!r} (not finite)")
        if t_new < self._t:
            raise ValueError(f"cannot step back from t = {self._t} to {t_new}")
        if t_new == self._t:
            return
        solver = self._solver
        if solver is None or self._solver_u.tolist() != self._u.tolist():  # (cheaper than array_equal)
            solver = self._restart()
        if solver.t < t_new:  # the integrator writes the state at t_new as it passes it
            self._out[0] = t_new
            try:
                solver.run(t_new, np.inf, self._out, self._y_out, 0)
            except FloatingPointError as err:
                raise SolverError(f"the step to t = {t_new:.9g} s failed: {err}") from None
            self._y = self._y_out[0].copy() if solver.t > t_new else solver.y
            if not np.all(np.isfinite(self._y)):
                raise SolverError(f"the state became non-finite (NaN or inf) by t = {t_new:.9g} s")
        elif hasattr(solver, "state_at"):  # it ran ahead in an earlier step
            self._y = solver.state_at(t_new)
        else:
            self._y = solver.dense(np.array([t_new]))[:, 0]
        self._t = float(t_new)

    def _signals(self, u: np.ndarray) -> list[Constant]:
        return [Constant(float(v)) for v in u]

    def _restart(self) -> Integrator:
        signals = self._signals(self._u)
        if self._solver is None:
            self._solver = self._method.start(self.system, signals, self._t, np.inf, self._y, self.settings,
                                              self.atol)
        else:
            self._solver.set_inputs(signals, np.inf)
            self._solver.restart_at(self._t, self._y)
        self._solver_u = self._u.copy()
        return self._solver

    # -- outputs ---------------------------------------------------------------------------
    @property
    def xt(self) -> np.ndarray:
        """Descriptor state at :attr:`t`."""
        return self._y[: self.system.n_states].copy()

    @property
    def state(self) -> np.ndarray:
        """The integrated state at :attr:`t` (descriptor state, then ``E_supplied``,
        ``E_dissipated``); a read-only view, for observers that only read it."""
        view = self._y.view()
        view.flags.writeable = False
        return view

    @property
    def E_supplied(self) -> float:
        return float(self._y[-2])

    @property
    def E_dissipated(self) -> float:
        return float(self._y[-1])

    def observe(self) -> tuple[np.ndarray, float, np.ndarray]:
        """Efforts, energy and conjugate outputs at :attr:`t` (compiled when the integrator is)."""
        xt = self._y[: self.system.n_states]
        observe = getattr(self._solver, "observe", None)
        return observe(xt) if observe is not None else self.system.observe(xt)

    def evaluation(self) -> Evaluation:
        """Efforts, rates, energy and conjugate outputs at :attr:`t` with the held inputs."""
        evaluation = getattr(self._solver, "evaluation", None)
        if evaluation is not None:
            return evaluation(self.xt, self._u)
        return self.system.evaluate(self.xt, self._u)

    # -- state -----------------------------------------------------------------------------
    def get_state(self) -> StepperState:
        solver = self._solver
        return StepperState(
            t=self._t,
            y=self._y.copy(),
            u=self._u.copy(),
            solver=solver.get_state() if solver is not None else None,
            solver_u=None if self._solver_u is None else self._solver_u.copy(),
        )

    def set_state(self, state: StepperState) -> None:
        self._t, self._y, self._u = state.t, state.y.copy(), state.u.copy()
        if state.solver is None:
            self._solver = self._solver_u = None
            return
        solver = self._method.start(self.system, self._signals(state.solver_u), state.solver.t, np.inf,
                                    state.solver.y, self.settings, self.atol, first_step=state.solver.h_abs)
        solver.set_state(state.solver)
        self._solver, self._solver_u = solver, state.solver_u.copy()

    @property
    def steps(self) -> int:
        """Integrator steps taken by the current integrator."""
        return 0 if self._solver is None else self._solver.stats()["steps"]
