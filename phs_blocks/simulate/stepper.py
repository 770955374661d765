"""Communication-step integration for co-simulation: inputs held between steps, the integrator
kept across steps, and the whole state capturable for rollback.

The integrator may run ahead of the communication time (its steps are not cut at every
communication point); states at communication points come from its dense output. When the
inputs change, integration restarts from the interpolated state, reusing the Jacobian and the
step size as hints. The stepping is the C engine's (``engine/stepper.c``), for both built-in
methods.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..core.engine_model import engine_model, say_python_blocks
from ..core.system import Evaluation, PortHamiltonianSystem
from ..engine import IntegratorFailure
from ..engine import Stepper as EngineStepper
from .base import SolverError, SolverSettings
from .methods import builtin, engine_settings, resolve
from .signals import Constant
from .tolerances import tolerances


@dataclass(frozen=True)
class StepperState:
    """Everything a :class:`Stepper` needs to continue (the engine's bytes; picklable, so it
    serialises). ``t``, ``y`` and ``u`` are read off for convenience."""

    data: bytes
    t: float
    y: np.ndarray
    u: np.ndarray


class Stepper:
    """Advance ``system`` through communication steps.

    Parameters
    ----------
    system : PortHamiltonianSystem
    settings : SolverSettings
        A built-in method (``"radau"`` or ``"discrete_gradient"``).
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
        method = builtin(resolve(settings.method))
        if method is None:
            raise ValueError("the co-simulation stepper runs the built-in methods ('radau', 'discrete_gradient'); "
                             "a method of your own runs in simulate_system")
        magnitudes = dict(input_magnitudes or {})
        signals = [Constant(magnitudes.get(name, 1.0)) for name in system.input_names]
        self.atol = tolerances(system, signals, 1.0, settings)
        say_python_blocks(system.plan)
        y0 = np.concatenate([system.to_descriptor(system.x0 if x0 is None else x0), [0.0, 0.0]])
        self._core = EngineStepper(engine_model(system.plan), engine_settings(settings, method), self.atol,
                                   float(t0), y0)
        self._n = system.n_states
        self._y = y0
        self._t = float(t0)
        self._u = np.zeros(len(system.input_names))
        self._B = system.plan.input_map.toarray()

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
        self._core.set_inputs(u)
        self._u = u

    def advance(self, t_new: float) -> None:
        """Integrate from :attr:`t` to ``t_new`` with the inputs held."""
        if not math.isfinite(t_new):
            raise SolverError(f"cannot integrate to t = {t_new!r} (not finite)")
        if t_new < self._t:
            raise ValueError(f"cannot step back from t = {self._t} to {t_new}")
        if t_new == self._t:
            return
        try:
            self._core.advance(float(t_new))
        except IntegratorFailure as err:
            raise SolverError(f"the step to t = {t_new:.9g} s failed: {err}") from None
        except FloatingPointError as err:
            raise SolverError(f"the step to t = {t_new:.9g} s failed: {err}") from None
        self._y = self._core.y
        self._t = float(t_new)

    # -- outputs ---------------------------------------------------------------------------
    @property
    def xt(self) -> np.ndarray:
        """Descriptor state at :attr:`t`."""
        return self._y[: self._n].copy()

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
        """Efforts, energy and conjugate outputs at :attr:`t`."""
        e, H, yp = self._core.observe()
        return e, H, yp @ self._B

    def evaluation(self) -> Evaluation:
        """Efforts, rates, energy and conjugate outputs at :attr:`t` with the held inputs."""
        ev = self._core.evaluator
        f, H, ps, pd = ev.point(self._y[: self._n], self._u)
        e, yp, _, _ = ev.results()
        return Evaluation(e=e, f=f, H=H, y=yp @ self._B, p_supplied=ps, p_dissipated=pd)

    # -- state -----------------------------------------------------------------------------
    def get_state(self) -> StepperState:
        return StepperState(self._core.get_state(), self._t, self._y.copy(), self._u.copy())

    def set_state(self, state: StepperState) -> None:
        self._core.set_state(state.data)
        self._y = self._core.y
        self._t = float(state.t)
        self._u = self._core.inputs

    @property
    def steps(self) -> int:
        """Integrator steps taken by the current integrator."""
        return self._core.stats()["steps"]
