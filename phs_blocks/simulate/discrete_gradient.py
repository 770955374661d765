"""The midpoint discrete-gradient method (``SolverSettings.method = "discrete_gradient"``).

One step from ``x0`` to ``x1`` over ``h`` solves

    E (x1 - x0) = h [(J - R(xm)) e_dg + P(xm) (C P(xm)^T e_dg + B u(t + h/2))],

``xm = (x0 + x1) / 2``, with the discrete gradient ``e_dg`` of Gonzalez: the midpoint efforts for
the quadratic and kinetic energies, and per nonlinear block its gradient at the midpoint plus
the correction along the step that makes ``e_dg . E (x1 - x0) = H(x1) - H(x0)`` exactly. Since
``J`` and ``C`` are skew at every state, the step's energy balance

    H(x1) - H(x0) = h y . u - h e_dg . R(xm) e_dg

holds up to the Newton residual, at any step size: the two quadratures are those two terms.
The method is second order, A-stable (not L-stable: a fast mode excited by an input jump is
resolved by short steps after the breakpoint, which the error estimate asks for).

Steps are controlled by step doubling: one step of ``h`` against two of ``h / 2`` (the two
halves are kept); their difference / 3 estimates the local error. Steps end on the output
instants, so every output is a step end and carries the exact balance. Newton: simplified, on
``E - (h/2) df/dx`` at the step's start, until the update reaches the rounding level.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable, Sequence

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg import lapack

from ..core.system import PortHamiltonianSystem
from . import compiled
from .radau import SolverError
from .signals import Signal

#: Newton stops when the update is this small relative to the state's natural magnitude.
NEWTON_TOL = 1e-12
NEWTON_MAXITER = 12
MIN_FACTOR, MAX_FACTOR, SAFETY = 0.2, 4.0, 0.9
#: Systems up to this many states use dense LU, larger ones SuperLU.
DENSE_LIMIT = 200


@dataclass(frozen=True)
class DGState:
    """The integrator's memory (picklable): the last step ``t_old -> t`` with its midpoint."""

    t: float
    y: np.ndarray
    h_abs: float
    t_old: float | None = None
    y_old: np.ndarray | None = None
    y_mid: np.ndarray | None = None


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else 0.0


class _Compiled:
    """The step on the compiled plan evaluator: discrete gradient, band LU and Newton in C
    (``_radau.DGCore``)."""

    engine = "compiled"

    def __init__(self, system: PortHamiltonianSystem, signals, t0, segment_end, natural: np.ndarray) -> None:
        self.problem = compiled.plan_problem(system.plan)
        self.problem.set_pieces(compiled.pieces(signals, t0, segment_end))
        self.problem.set_dg_weight(1.0 / natural**2)
        order = compiled.plan_arrays(system.plan)["order"]
        self.core = compiled._radau.DGCore(self.problem, order, natural)

    def set_inputs(self, signals, t0, segment_end) -> None:
        self.problem.set_pieces(compiled.pieces(signals, t0, segment_end))

    def f(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.problem.evaluate(t, x)[0]

    def jacobian(self, t: float, x: np.ndarray) -> bool:
        return self.core.jacobian(t, x)

    def factor(self, slot: int, h: float) -> bool:
        return self.core.factor(slot, h)

    def solve(self, slot: int, t: float, h: float, x0: np.ndarray, guess: np.ndarray):
        x1 = np.array(guess, float)
        ok, supplied, dissipated = self.core.solve(slot, t, h, x0, x1, NEWTON_TOL, NEWTON_MAXITER)
        return (x1, supplied, dissipated) if ok else None

    def stats(self) -> tuple[int, int, int]:
        return self.core.nfev, self.core.njev, self.core.nlu


class _Numpy:
    """The same on the numpy evaluator (blocks without compiled kernels, inputs without a
    compiled form): dense LU (SuperLU for large systems) and Newton in Python."""

    engine = "numpy"

    def __init__(self, system: PortHamiltonianSystem, signals, t0, segment_end, natural: np.ndarray) -> None:
        self.system = system
        self.signals = list(signals)
        self.segment_end = segment_end
        self.natural = natural
        self.weight = 1.0 / natural**2
        n = system.n_states
        self.dense = n <= DENSE_LIMIT
        self.E = system.E.toarray() if self.dense else sp.csc_matrix(system.E)
        self.J = None
        self.lu: list = [None, None]
        self.nfev = self.njev = self.nlu = 0

    def set_inputs(self, signals, t0, segment_end) -> None:
        self.signals, self.segment_end = list(signals), segment_end

    def _u(self, t: float) -> np.ndarray:
        left = t >= self.segment_end
        return np.array([s.at(t, left) for s in self.signals])

    def f(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.system.evaluate(x, self._u(t)).f

    def jacobian(self, t: float, x: np.ndarray) -> bool:
        self.njev += 1
        self.lu = [None, None]
        try:
            with np.errstate(all="ignore"):
                J = self.system.evaluate(x, self._u(t), jacobian=True).df
        except FloatingPointError:
            return False
        if sp.issparse(J):
            J = J.toarray() if self.dense else sp.csc_matrix(J)
        elif not self.dense:
            J = sp.csc_matrix(J)
        if not np.all(np.isfinite(J.data if sp.issparse(J) else J)):
            return False
        self.J = J
        return True

    def factor(self, slot: int, h: float) -> bool:
        if self.lu[slot] is not None and self.lu[slot][0] == h:
            return True
        self.nlu += 1
        A = self.E - (0.5 * h) * self.J
        if self.dense:
            lu, piv, info = lapack.dgetrf(A)
            if info != 0:
                return False
            self.lu[slot] = (h, lambda b: lapack.dgetrs(lu, piv, b)[0])
        else:
            try:
                self.lu[slot] = (h, spla.splu(sp.csc_matrix(A)).solve)
            except RuntimeError:
                return False
        return True

    def _rhs(self, t: float, x0: np.ndarray, x1: np.ndarray):
        from ..core.evaluate import discrete_gradient, evaluate

        self.nfev += 1
        plan = self.system.plan
        ev = evaluate(plan, 0.5 * (x0 + x1), self._u(t), efforts=discrete_gradient(plan, x0, x1, self.weight))
        return ev.f, ev.p_supplied, ev.p_dissipated

    def solve(self, slot: int, t: float, h: float, x0: np.ndarray, guess: np.ndarray):
        solve = self.lu[slot][1]
        x1 = np.array(guess, float)
        tm = t + 0.5 * h
        natural = self.natural + np.abs(x0)
        norm = norm_old = np.inf
        with np.errstate(all="ignore"):
            for _ in range(NEWTON_MAXITER):
                try:
                    f, _, _ = self._rhs(tm, x0, x1)
                except FloatingPointError:
                    return None
                dx = solve(self.E @ (x1 - x0) - h * f)
                norm = _rms(dx / natural)
                if not np.isfinite(norm):
                    return None
                x1 -= dx
                if norm <= NEWTON_TOL:
                    break
                if norm >= norm_old:
                    if norm <= 1e3 * NEWTON_TOL:  # stagnating at the rounding level
                        break
                    return None
                norm_old = norm
            else:
                if norm > 1e3 * NEWTON_TOL:
                    return None
            try:
                _, ps, pd = self._rhs(tm, x0, x1)
            except FloatingPointError:
                return None
        if not (np.isfinite(ps) and np.isfinite(pd)):
            return None
        return x1, h * ps, h * pd

    def stats(self) -> tuple[int, int, int]:
        return self.nfev, self.njev, self.nlu


class DiscreteGradientIntegrator:
    """The discrete-gradient integrator on the augmented state ``[xt, E_supplied, E_dissipated]``
    (the :class:`~phs_blocks.simulate.integrator.Integrator` protocol)."""

    def __init__(self, system: PortHamiltonianSystem, signals: Sequence[Signal], t0: float, segment_end: float,
                 y0: np.ndarray, settings, atol: np.ndarray, first_step: float | None = None,
                 engine: str = "compiled") -> None:
        self.system = system
        n = self.n = system.n_states
        self.rtol = float(settings.rtol)
        self.atol = np.asarray(atol, float)
        self.max_step = float(settings.max_step)
        # the natural magnitude of every state: the metric of the discrete gradient's
        # correction and the scale of the Newton tolerance
        natural = self.atol[:n] / self.rtol
        backend = _Compiled if engine == "compiled" else _Numpy
        self.impl = backend(system, signals, t0, segment_end, natural)
        self.engine = self.impl.engine
        self.nstep = self.nreject = 0
        y0 = np.array(y0, float)
        self._check_finite(float(t0), y0, "the initial state")
        h0 = first_step if first_step is not None and np.isfinite(first_step) else self._initial_step(t0, y0)
        self.state = DGState(t=float(t0), y=y0, h_abs=float(h0))

    # -- helpers ---------------------------------------------------------------------------
    def _check_finite(self, t: float, y: np.ndarray, what: str) -> None:
        if not np.all(np.isfinite(y)):
            raise SolverError(f"{what} at t = {t:.9g} s is not finite (NaN or inf): a parameter or an "
                              "input out of range?")

    def _initial_step(self, t0: float, y0: np.ndarray) -> float:
        """Hairer, Norsett & Wanner's starting step for a second-order method."""
        x = y0[: self.n]
        E = sp.csc_matrix(self.system.E)
        try:
            with np.errstate(all="ignore"):
                solve = spla.splu(E).solve
                xp = solve(self.impl.f(t0, x))
        except (FloatingPointError, RuntimeError):
            return 1e-6
        scale = self.atol[: self.n] + np.abs(x) * self.rtol
        d0, d1 = _rms(x / scale), _rms(xp / scale)
        if not np.isfinite(d1):
            return 1e-6
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        h0 = min(h0, self.max_step)
        try:
            with np.errstate(all="ignore"):
                d2 = _rms((solve(self.impl.f(t0 + h0, x + h0 * xp)) - xp) / scale) / h0
        except (FloatingPointError, RuntimeError):
            d2 = np.inf
        if max(d1, d2) <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        elif np.isfinite(d2):
            h1 = (0.01 / max(d1, d2)) ** (1 / 3)
        else:
            h1 = h0
        h = min(100 * h0, h1, self.max_step)
        return h if np.isfinite(h) and h > 0 else 1e-6

    # -- the integrator protocol -------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.state.t

    @property
    def y(self) -> np.ndarray:
        return self.state.y.copy()

    def step(self, t_bound: float) -> None:
        """One accepted step, ending at ``t_bound`` at the latest (raises SolverError)."""
        s = self.state
        n = self.n
        t, y = s.t, s.y
        x0 = y[:n]
        h_abs = min(s.h_abs, self.max_step)
        if not (np.isfinite(h_abs) and h_abs > 0):
            raise SolverError(f"the step size at t = {t:.9g} s is not finite ({h_abs!r})")
        impl = self.impl
        if not impl.jacobian(t, x0):
            raise SolverError(f"the Jacobian is not finite or not defined at t = {t:.9g} s: a parameter or an "
                              "input out of range?")
        velocity = None
        if s.y_old is not None and s.t > s.t_old:
            velocity = (y[:n] - s.y_old[:n]) / (s.t - s.t_old)
        min_step = 10 * abs(np.nextafter(t, np.inf) - t)
        while True:
            if h_abs < min_step:
                raise SolverError(f"step size underflow at t = {t:.9g} s (the model may be singular there)")
            t_new = min(t + h_abs, t_bound)
            h = t_new - t
            clipped = h < h_abs
            guess = x0 if velocity is None else x0 + h * velocity
            full = a = b = None
            if impl.factor(0, h) and impl.factor(1, 0.5 * h):
                full = impl.solve(0, t, h, x0, guess)
                if full is not None:
                    mid = 0.5 * (x0 + full[0])
                    a = impl.solve(1, t, 0.5 * h, x0, mid)
                    if a is not None:
                        b = impl.solve(1, t + 0.5 * h, 0.5 * h, a[0], full[0] + (a[0] - mid))
            if b is None:
                h_abs = 0.25 * h
                self.nreject += 1
                continue
            x1 = b[0]
            scale = self.atol[:n] + self.rtol * np.maximum(np.abs(x0), np.abs(x1))
            error_norm = _rms((x1 - full[0]) / (3.0 * scale))
            if not np.isfinite(error_norm):
                h_abs = 0.25 * h
                self.nreject += 1
                continue
            if error_norm > 1.0:
                h_abs = h * max(MIN_FACTOR, SAFETY * error_norm ** (-1 / 3))
                self.nreject += 1
                continue
            break
        factor = MAX_FACTOR if error_norm == 0 else min(MAX_FACTOR, SAFETY * error_norm ** (-1 / 3))
        h_next = h * factor
        if clipped:  # a step cut short (an output instant, a breakpoint) says little about the next
            h_next = max(h_next, s.h_abs)
        q = y[n:]
        y_mid = np.concatenate([a[0], q + [a[1], a[2]]])
        y_new = np.concatenate([x1, y_mid[n:] + [b[1], b[2]]])
        self._check_finite(t_new, y_new, "the state")
        self.nstep += 1
        self.state = DGState(t=t_new, y=y_new, h_abs=float(h_next), t_old=t, y_old=y, y_mid=y_mid)

    def run(self, t_stop: float, t_bound: float, times: np.ndarray, out: np.ndarray, k: int,
            tol: float = 0.0, progress: Callable[[float], None] | None = None) -> int:
        """Step until ``t >= t_stop``; steps end on every output instant of ``times[k:]``, whose
        states are written into ``out``."""
        while self.state.t < t_stop:
            t = self.state.t
            bound = t_bound
            j = k
            while j < times.size and times[j] <= t + tol:
                j += 1
            if j < times.size and times[j] < bound:
                bound = float(times[j])
            self.step(bound)
            t_new = self.state.t
            while k < times.size and times[k] <= t_new + tol:
                out[k] = self.dense(np.array([min(times[k], t_new)]))[:, 0]
                k += 1
            if progress is not None:
                progress(t_new)
        return k

    def dense(self, t) -> np.ndarray:
        """States inside the last step, piecewise linear through its midpoint, ``(N, len(t))``."""
        s = self.state
        t = np.atleast_1d(np.asarray(t, float))
        if s.y_old is None:
            return np.repeat(s.y[:, None], t.size, axis=1)
        tm = 0.5 * (s.t_old + s.t)
        out = np.empty((s.y.size, t.size))
        for i, ti in enumerate(t):
            if ti >= s.t:
                out[:, i] = s.y
            elif ti >= tm:
                w = (ti - tm) / (s.t - tm)
                out[:, i] = s.y_mid + w * (s.y - s.y_mid)
            else:
                w = (ti - s.t_old) / (tm - s.t_old)
                out[:, i] = s.y_old + w * (s.y_mid - s.y_old)
        return out

    def state_at(self, t: float) -> np.ndarray:
        return self.dense(np.array([t]))[:, 0]

    def set_inputs(self, signals: Sequence[Signal], segment_end: float) -> None:
        self.impl.set_inputs(signals, self.state.t, segment_end)

    def restart_at(self, t: float, y: np.ndarray) -> None:
        y = np.array(y, float)
        self._check_finite(float(t), y, "the restart state")
        h = min(self._initial_step(float(t), y), self.state.h_abs)
        self.state = DGState(t=float(t), y=y, h_abs=h)

    def get_state(self) -> DGState:
        s = self.state
        copy = lambda a: None if a is None else a.copy()  # noqa: E731
        return replace(s, y=s.y.copy(), y_old=copy(s.y_old), y_mid=copy(s.y_mid))

    def set_state(self, state: DGState) -> None:
        self.state = state

    def stats(self) -> dict[str, int]:
        nfev, njev, nlu = self.impl.stats()
        return dict(steps=self.nstep, rejected=self.nreject, f_evals=nfev, jacobians=njev, factorisations=nlu)


class DiscreteGradientMethod:
    """``SolverSettings.method = "discrete_gradient"``: compiled evaluation where it can be."""

    name = "discrete_gradient"

    def start(self, system, signals, t0, segment_end, y0, settings, atol, first_step=None):
        from .integrator import RadauMethod

        engine = RadauMethod().engine(system, signals, settings)
        return DiscreteGradientIntegrator(system, signals, t0, segment_end, y0, settings, atol, first_step,
                                          engine=engine)
