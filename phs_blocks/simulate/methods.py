"""The built-in integration methods, in the C engine: Radau IIA (``"radau"``) and the midpoint
discrete-gradient method (``"discrete_gradient"``), each behind the integrator protocol of
:mod:`phs_blocks.simulate.base`.

Both run on the system's plan in :mod:`phs_blocks.engine` (``radau.c``, ``dg.c``); what they do
with the energy audit and when to pick which: docs/integrators.md.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..core.engine_model import engine_model, say_python_blocks
from ..core.evaluate import Evaluation
from ..core.system import PortHamiltonianSystem
from ..engine import Integrator as EngineIntegratorCore
from ..engine import IntegratorFailure, Settings
from ..engine.binding import piece
from .base import Method, SolverError, SolverSettings
from .signals import Signal, engine_spec


def engine_settings(settings: SolverSettings, method: str) -> Settings:
    """The engine's settings of a run with the built-in ``method``."""
    return Settings(method=method, stages=settings.radau_stages, rtol=float(settings.rtol),
                    max_step=float(settings.max_step), max_steps=int(settings.max_steps or 0))


def pieces(signals: Sequence[Signal], a: float, b: float) -> np.ndarray:
    """The inputs on ``(a, b]`` as the engine's pieces ``(m, 6)``: on every segment between
    breakpoints a signal of the scenario format is ``c0 + c1 (t - t0) + amp sin(omega t + phase)``."""
    rows = []
    for s in signals:
        spec, _ = engine_spec(s, b)
        try:
            rows.append(piece(spec, a, b))
        except Exception:
            raise ValueError(f"input signal {type(s).__name__} has no closed form between its breakpoints: the "
                             "step-by-step integrators take the scenario format's signals (whole runs take any)"
                             ) from None
    return np.array(rows, float).reshape(len(signals), 6)


class EngineIntegrator:
    """An integrator of the C engine on a system's plan (the integrator protocol)."""

    engine = "compiled"

    def __init__(self, method: str, system: PortHamiltonianSystem, signals: Sequence[Signal], t0: float,
                 segment_end: float, y0: np.ndarray, settings: SolverSettings, atol: np.ndarray,
                 first_step: float | None = None) -> None:
        plan = system.plan
        say_python_blocks(plan, stacklevel=4)
        self.system = system
        self.input_map = plan.input_map.toarray()
        self.core = EngineIntegratorCore(engine_model(plan), engine_settings(settings, method), atol, t0, y0,
                                         pieces(signals, t0, segment_end), first_step)

    @property
    def t(self) -> float:
        return self.core.t

    @property
    def y(self) -> np.ndarray:
        return self.core.y

    def step(self, t_bound: float) -> None:
        try:
            self.core.step(t_bound)
        except IntegratorFailure as err:
            raise SolverError(str(err)) from None

    def run(self, t_stop: float, t_bound: float, times: np.ndarray, out: np.ndarray, k: int, tol: float = 0.0,
            progress=None) -> int:
        try:
            return self.core.run(t_stop, t_bound, times, out, k, tol, progress)
        except IntegratorFailure as err:
            raise SolverError(str(err)) from None

    def dense(self, t) -> np.ndarray:
        return self.core.dense(t)

    def state_at(self, t: float) -> np.ndarray:
        return self.core.state_at(t)

    def set_inputs(self, signals: Sequence[Signal], segment_end: float) -> None:
        self.core.set_pieces(pieces(signals, self.t, segment_end))

    def restart_at(self, t: float, y: np.ndarray) -> None:
        try:
            self.core.restart_at(t, y)
        except IntegratorFailure as err:
            raise SolverError(str(err)) from None

    def get_state(self):
        return self.core.get_state()

    def set_state(self, state) -> None:
        self.core.set_state(state)

    def stats(self) -> dict[str, int]:
        return self.core.stats()

    def observe(self, xt: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """Efforts, energy and conjugate outputs at a descriptor state."""
        return self.system.observe(xt)

    def evaluation(self, xt: np.ndarray, u: np.ndarray) -> Evaluation:
        return self.system.evaluate(xt, u)


class RadauMethod:
    """Radau IIA (``SolverSettings.method = "radau"``): 3, 5 or 7 stages (orders 5, 9, 13)."""

    name = "radau"

    def start(self, system, signals, t0, segment_end, y0, settings, atol, first_step=None) -> EngineIntegrator:
        return EngineIntegrator(self.name, system, signals, t0, segment_end, y0, settings, atol, first_step)


class DiscreteGradientMethod:
    """The midpoint discrete-gradient method (``"discrete_gradient"``): the energy balance holds
    to rounding at every step and every tolerance; second order."""

    name = "discrete_gradient"

    def start(self, system, signals, t0, segment_end, y0, settings, atol, first_step=None) -> EngineIntegrator:
        return EngineIntegrator(self.name, system, signals, t0, segment_end, y0, settings, atol, first_step)


METHODS: dict[str, Method] = {"radau": RadauMethod(), "discrete_gradient": DiscreteGradientMethod()}


def resolve(method: "str | Method") -> Method:
    """The method object for ``SolverSettings.method``."""
    if isinstance(method, str):
        try:
            return METHODS[method]
        except KeyError:
            raise ValueError(f"unknown method {method!r} (methods: {', '.join(METHODS)})") from None
    return method


def builtin(method: Method) -> str | None:
    """The engine's name of a built-in method (None for a method of your own)."""
    return method.name if isinstance(method, (RadauMethod, DiscreteGradientMethod)) else None
