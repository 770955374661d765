"""Communication-step integration for co-simulation: inputs held between steps, the integrator
kept across steps, and the whole state capturable for rollback.

The integrator may run ahead of the communication time (its steps are not cut at every
communication point); states at communication points come from its dense output. When the
inputs change, integration restarts from the interpolated state, reusing the Jacobian and the
step size as hints. Inputs may instead follow signals (:meth:`Stepper.follow`): their
breakpoints end the integrator's steps and start a fresh integrator, as a whole run does, so a
co-simulation whose inputs all follow the scenario's signals takes the in-process run's steps.
The stepping is the C engine's (``engine/stepper.c``), for both built-in methods.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ..core.engine_model import engine_model, say_python_blocks
from ..core.system import Evaluation, PortHamiltonianSystem
from ..engine import IntegratorFailure
from ..engine import Stepper as EngineStepper
from .base import SolverError, SolverSettings
from .methods import builtin, engine_settings, resolve
from .signals import Constant, Signal, engine_spec
from .tolerances import tolerances

#: A breakpoint of a followed signal within this (relative to max(1, |t|)) of a communication
#: point belongs to the step that starts there: a master adding up 600 steps of 0.01 s reaches
#: 6.0 as 5.9999999999999165.
SNAP_TOL = 1e-9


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
        Typical largest magnitude of each input (for the absolute tolerances; an input not
        given counts 1).
    atol : ndarray, optional
        The absolute tolerances of the augmented state, in place of those from
        ``input_magnitudes`` (a co-simulation that must take an in-process run's steps passes
        that run's).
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
        atol: np.ndarray | None = None,
    ) -> None:
        self.system = system
        self.settings = settings = settings or SolverSettings()
        method = builtin(resolve(settings.method))
        if method is None:
            raise ValueError("the co-simulation stepper runs the built-in methods ('radau', 'discrete_gradient'); "
                             "a method of your own runs in simulate_system")
        if atol is None:
            magnitudes = dict(input_magnitudes or {})
            signals = [Constant(magnitudes.get(name, 1.0)) for name in system.input_names]
            atol = tolerances(system, signals, 1.0, settings)
        self.atol = np.array(atol, float).reshape(system.n_states + 2)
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
        self._core.set_inputs(u)  # ValueError for a held input that is not finite
        self._u = self._core.inputs  # followed inputs keep their signal's value

    def follow(self, signals: Sequence[Signal], follow: Sequence[bool], horizon: float,
               time_tol: float = 1e-12, snap: float = SNAP_TOL) -> None:
        """Inputs ``follow[i]`` follow ``signals[i]`` from now on (one signal per input; the
        others are held). Their breakpoints in ``(0, horizon)`` (merged within ``time_tol *
        horizon``, as a run merges them) and ``horizon`` end the integrator's steps and start a
        fresh integrator; a breakpoint within ``snap * max(1, |t|)`` of a communication point
        belongs to the step that starts there."""
        if len(signals) != len(self.system.input_names) or len(follow) != len(signals):
            raise ValueError(f"need {len(self.system.input_names)} signals and flags")
        if tuple(signals) != getattr(self, "_signals", None):
            specs = [engine_spec(s, horizon) for s in signals]
            self._core.set_signals([spec for spec, _ in specs], tuple(keep for _, keep in specs))
            self._signals = tuple(signals)
        self._core.follow(follow, horizon, time_tol, snap)
        self._u = self._core.inputs

    def advance(self, t_new: float) -> None:
        """Integrate from :attr:`t` to ``t_new`` with the held inputs (and the followed
        signals)."""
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
        self._u = self._core.inputs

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
