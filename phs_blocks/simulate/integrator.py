"""The integrator protocol: what :func:`simulate_system`, :class:`Stepper` and the FMU need.

A *method* (``SolverSettings.method``: ``"radau"`` or any object with the :class:`Method`
protocol) starts an :class:`Integrator` on the augmented descriptor system

    E xt' = f(xt, u(t)),   E_supplied' = y . u,   E_dissipated' = e . R e

for inputs that are smooth on ``(t0, segment_end]``. The integrator takes steps, interpolates
inside its last step, takes new inputs (:meth:`Integrator.set_inputs`) and restarts inside its
last step after they changed, and captures its whole memory for rollback. Like scipy's
``OdeSolver``, one small protocol, one module per method.

Radau IIA has two implementations: compiled (``_radau.pyx``) and numpy (:mod:`.radau`).
``SolverSettings.engine`` chooses: ``"auto"`` (compiled where every nonlinear block has a
compiled kernel and every input a compiled form; otherwise numpy, said once), ``"compiled"``
or ``"numpy"``.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING, Any, Callable, Protocol, Sequence

import numpy as np
import scipy.sparse as sp

from ..core.evaluate import Evaluation
from ..core.system import PortHamiltonianSystem
from . import compiled
from .radau import Radau
from .signals import Signal

if TYPE_CHECKING:
    from .run import SolverSettings


class EngineWarning(UserWarning):
    """A run falls back to the numpy path (the reason is in the message)."""


class Integrator(Protocol):
    """One integration of the augmented system (states then the two energy quadratures)."""

    @property
    def t(self) -> float: ...

    @property
    def y(self) -> np.ndarray: ...

    def step(self, t_bound: float) -> None:
        """One accepted step, ending at ``t_bound`` at the latest (raises SolverError)."""

    def run(self, t_stop: float, t_bound: float, times: np.ndarray, out: np.ndarray, k: int,
            tol: float = 0.0, progress: Callable[[float], None] | None = None) -> int:
        """Step until ``t >= t_stop``, writing the states at ``times[k:]`` passed into ``out``."""

    def dense(self, t) -> np.ndarray:
        """States at times inside the last step, ``(N, len(t))``."""

    def set_inputs(self, signals: Sequence[Signal], segment_end: float) -> None:
        """Inputs from now on (smooth up to ``segment_end``); call :meth:`restart_at` next."""

    def restart_at(self, t: float, y: np.ndarray) -> None:
        """Continue from ``(t, y)`` (inside the last step) after the inputs changed."""

    def get_state(self) -> Any: ...

    def set_state(self, state: Any) -> None: ...

    def stats(self) -> dict[str, int]:
        """``steps, rejected, f_evals, jacobians, factorisations``."""


class Method(Protocol):
    """A factory of integrators (``SolverSettings.method``)."""

    def start(self, system: PortHamiltonianSystem, signals: Sequence[Signal], t0: float, segment_end: float,
              y0: np.ndarray, settings: "SolverSettings", atol: np.ndarray,
              first_step: float | None = None) -> Integrator: ...


class AugmentedSystem:
    """The descriptor form plus the two energy quadratures for the numpy Radau.

    Inputs are evaluated on the open segment, their left limits at ``segment_end``.
    """

    def __init__(self, system: PortHamiltonianSystem, signals: Sequence[Signal]) -> None:
        self.system = system
        self.signals = list(signals)
        n = system.n_states
        self.n = n
        if system.dense:
            mass = np.eye(n + 2)
            mass[:n, :n] = system.E.toarray()
        else:
            mass = sp.block_diag([system.E, sp.identity(2)]).tocsc()
        self.mass = mass
        self.segment_end = np.inf

    def inputs(self, t: float) -> np.ndarray:
        left = t >= self.segment_end
        return np.array([s.at(t, left) for s in self.signals])

    def fun(self, t: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """Batched: times ``(k,)``, states ``(k, n + 2)``."""
        U = np.array([self.inputs(ti) for ti in t]).reshape(len(t), len(self.signals))
        ev = self.system.evaluate(Y[:, : self.n], U)
        out = np.empty(Y.shape)
        out[:, : self.n] = ev.f
        out[:, self.n] = ev.p_supplied
        out[:, self.n + 1] = ev.p_dissipated
        return out

    def jac(self, t: float, y: np.ndarray):
        ev = self.system.evaluate(y[: self.n], self.inputs(t), jacobian=True)
        n = self.n
        if self.system.dense:
            out = np.zeros((n + 2, n + 2))
            out[:n, :n] = ev.df
            out[n, :n] = ev.dp_supplied
            out[n + 1, :n] = ev.dp_dissipated
            return out
        rows = sp.csr_matrix(np.vstack([ev.dp_supplied, ev.dp_dissipated]))
        return sp.bmat([[ev.df, None], [rows, sp.csr_matrix((2, 2))]]).tocsc()


class NumpyRadauIntegrator:
    """The numpy Radau on an :class:`AugmentedSystem`."""

    engine = "numpy"

    def __init__(self, system, signals, t0, segment_end, y0, settings, atol, first_step=None) -> None:
        self.aug = AugmentedSystem(system, signals)
        self.aug.segment_end = segment_end
        self.radau = Radau(self.aug.fun, self.aug.jac, self.aug.mass, t0, y0, settings.rtol, atol,
                           stages=settings.stages, max_step=settings.max_step, first_step=first_step,
                           quadratures=2)

    @property
    def t(self) -> float:
        return self.radau.state.t

    @property
    def y(self) -> np.ndarray:
        return self.radau.state.y.copy()

    def step(self, t_bound: float) -> None:
        self.radau.step(t_bound)

    def run(self, t_stop, t_bound, times, out, k, tol=0.0, progress=None) -> int:
        while self.radau.state.t < t_stop:
            self.radau.step(t_bound)
            t_new = self.radau.state.t
            j = k
            while j < times.size and times[j] <= t_new + tol:
                j += 1
            if j > k:
                out[k:j] = self.radau.dense(np.minimum(times[k:j], t_new)).T
                k = j
            if progress is not None:
                progress(t_new)
        return k

    def dense(self, t) -> np.ndarray:
        return self.radau.dense(t)

    def set_inputs(self, signals, segment_end) -> None:
        self.aug.signals = list(signals)
        self.aug.segment_end = segment_end

    def restart_at(self, t, y) -> None:
        self.radau.restart_at(t, y)

    def get_state(self):
        return self.radau.get_state()

    def set_state(self, state) -> None:
        self.radau.set_state(state)

    def stats(self) -> dict[str, int]:
        r = self.radau
        return dict(steps=r.nstep, rejected=r.nreject, f_evals=r.nfev, jacobians=r.njev, factorisations=r.nlu)


class CompiledRadauIntegrator(compiled.CompiledRadau):
    """The compiled Radau on the compiled evaluation of the system's plan."""

    engine = "compiled"

    def __init__(self, system, signals, t0, segment_end, y0, settings, atol, first_step=None) -> None:
        problem = compiled.plan_problem(system.plan)
        problem.set_pieces(compiled.pieces(signals, t0, segment_end))
        self.input_map = system.plan.input_map.toarray()
        super().__init__(problem, t0, y0, settings.rtol, atol, stages=settings.stages, first_step=first_step,
                         max_step=settings.max_step, order=compiled.plan_arrays(system.plan)["order"])

    def set_inputs(self, signals, segment_end) -> None:
        self.problem.set_pieces(compiled.pieces(signals, self.t, segment_end))

    def observe(self, xt: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """Efforts, energy and conjugate outputs at a descriptor state (compiled)."""
        e, H, y_ports = self.problem.observe(xt)
        return e, H, y_ports @ self.input_map

    def evaluation(self, xt: np.ndarray, u: np.ndarray) -> Evaluation:
        """:meth:`PortHamiltonianSystem.evaluate` at a state with inputs ``u``, compiled (the
        same numbers as :meth:`observe`)."""
        self.problem.set_pieces(np.column_stack([u, np.zeros((len(u), 5))]))
        f, H, p_supplied, p_dissipated, e = self.problem.evaluate(self.t, xt)
        y = self.observe(xt)[2]
        return Evaluation(e=e, f=f, H=H, y=y, p_supplied=p_supplied, p_dissipated=p_dissipated)


class RadauMethod:
    """Radau IIA (``SolverSettings.method = "radau"``): compiled where it can be, numpy elsewhere."""

    name = "radau"

    def engine(self, system: PortHamiltonianSystem, signals: Sequence[Signal], settings: "SolverSettings") -> str:
        """``"compiled"`` or ``"numpy"`` for this run (warns once per reason when falling back)."""
        if settings.engine == "numpy":
            return "numpy"
        reason = compiled.why_not_compiled(system.plan, signals)
        if reason is None:
            return "compiled"
        if settings.engine == "compiled":
            raise ValueError(f"the compiled engine cannot run this system: {reason}")
        warnings.warn(f"phs_blocks runs on the numpy path: {reason}", EngineWarning, stacklevel=4)
        return "numpy"

    def start(self, system, signals, t0, segment_end, y0, settings, atol, first_step=None):
        cls = CompiledRadauIntegrator if self.engine(system, signals, settings) == "compiled" else NumpyRadauIntegrator
        return cls(system, signals, t0, segment_end, y0, settings, atol, first_step)


def _methods() -> dict[str, Method]:
    from .discrete_gradient import DiscreteGradientMethod

    return {"radau": RadauMethod(), "discrete_gradient": DiscreteGradientMethod()}


METHODS: dict[str, Method] = _methods()


def resolve(method: "str | Method") -> Method:
    """The method object for ``SolverSettings.method``."""
    if isinstance(method, str):
        try:
            return METHODS[method]
        except KeyError:
            raise ValueError(f"unknown method {method!r} (methods: {', '.join(METHODS)})") from None
    return method
