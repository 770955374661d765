"""Run an assembled system: piecewise integration across input breakpoints, with the energy
audit integrated along the trajectory.

The integrated state is the descriptor state ``xt`` plus two quadratures,
``E_supplied' = y . u`` and ``E_dissipated' = e . R e`` (their tolerance from the energy the
inputs put in, :func:`input_energy`), so ``H(t) - H(0) - (E_supplied - E_dissipated)`` measures
how well the run kept the energy balance; the run judges it (``relative_energy_residual``,
``energy_audit_ok`` in its statistics) and ends with :class:`SolverError` on a non-finite state.
The integrator is any :class:`~phs_blocks.simulate.base.Method` (Radau IIA by default).
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from ..core.engine_model import engine_model, python_groups, say_python_blocks
from ..core.system import PortHamiltonianSystem
from ..engine import RunFailure
from ..engine import run as engine_run
from ..engine.binding import sample, segment_points
from .base import SolverError, SolverSettings
from .methods import builtin, engine_settings, resolve
from .signals import Signal, engine_spec
from .tolerances import tolerances

# Distinct instants closer than this (relative to t_end) are one instant.
TIME_TOL = 1e-12


@dataclass
class Trajectory:
    """Raw output of :func:`simulate_system` at the output instants.

    ``x`` are descriptor states (velocities in place of momenta), ``e`` the efforts.
    """

    time: np.ndarray
    x: np.ndarray
    e: np.ndarray
    H: np.ndarray
    E_supplied: np.ndarray
    E_dissipated: np.ndarray
    u: np.ndarray
    y: np.ndarray
    stats: dict = field(default_factory=dict)

    @property
    def energy_residual(self) -> np.ndarray:
        """``H(t) - H(0) - (E_supplied - E_dissipated)`` in J."""
        return self.H - self.H[0] - (self.E_supplied - self.E_dissipated)


def output_times(t_end: float, interval: float) -> np.ndarray:
    """``0, interval, 2 interval, ...`` up to ``t_end``, with ``t_end`` always last."""
    n = int(np.floor(t_end / interval * (1 + 1e-12)))
    times = interval * np.arange(n + 1)
    if t_end - times[-1] > TIME_TOL * t_end:
        times = np.append(times, t_end)
    else:
        times[-1] = t_end
    return times


def segments(signals: Sequence[Signal], t_end: float) -> list[tuple[float, float]]:
    """``[0, t_end]`` split at every breakpoint of the inputs (instants closer than
    ``TIME_TOL * t_end`` merged), as the engine splits a run."""
    specs = [engine_spec(s, t_end) for s in signals]
    points = segment_points([spec for spec, _ in specs], float(t_end), TIME_TOL)
    return list(zip(points[:-1].tolist(), points[1:].tolist()))


def simulate_system(
    system: PortHamiltonianSystem,
    signals: Sequence[Signal],
    t_end: float,
    output_interval: float,
    settings: SolverSettings | None = None,
    x0: np.ndarray | None = None,
    progress: Callable[[float], None] | None = None,
) -> Trajectory:
    """Integrate ``system`` from ``x0`` (momentum form; rest by default) over ``[0, t_end]``.

    Parameters
    ----------
    signals : sequence of Signal
        One per system input, in the order of ``system.input_names``.
    progress : callable, optional
        Called with the simulated time after every step.
    """
    if len(signals) != len(system.input_names):
        raise ValueError(f"need {len(system.input_names)} signals, got {len(signals)}")
    return _simulate(system, list(signals), float(t_end), output_interval, settings or SolverSettings(), x0, progress)


def _simulate(system, signals, t_end, output_interval, settings, x0, progress) -> Trajectory:
    start = _time.perf_counter()
    n = system.n_states
    method = resolve(settings.method)
    atol = tolerances(system, signals, t_end, settings)
    times = output_times(t_end, output_interval)
    y = np.concatenate([system.to_descriptor(system.x0 if x0 is None else x0), [0.0, 0.0]])
    if not np.all(np.isfinite(y)):
        raise SolverError("the initial state is not finite (NaN or inf)")
    if not np.all(np.isfinite(atol)):
        raise SolverError("the absolute tolerances are not finite: a parameter or an input at an extreme "
                          "magnitude?")
    name = builtin(method)
    if name is not None:
        say_python_blocks(system.plan, stacklevel=4)
        specs = [engine_spec(s, t_end) for s in signals]
        try:
            out = engine_run(engine_model(system.plan), engine_settings(settings, name), atol,
                             [spec for spec, _ in specs], t_end, TIME_TOL, y, times, progress)
        except RunFailure as err:
            raise SolverError(str(err)) from None
        Y, stats = out.Y, dict(out.stats)
    else:
        Y, stats = _own_method(method, system, signals, t_end, times, y, settings, atol, progress)
    stats["engine"] = "compiled"
    python = python_groups(system.plan)
    if python:
        stats["python_blocks"] = python
    X = Y[:, :n]
    specs = [engine_spec(s, t_end) for s in signals]  # (spec, what it points into)
    U = np.column_stack([sample(spec, times) for spec, _ in specs]) if specs else np.zeros((times.size, 0))
    with np.errstate(all="ignore"):
        try:
            E, H, Yout = system.observe(X)
        except FloatingPointError:
            raise SolverError("a state of the run is outside the model's domain") from None
    if not (np.all(np.isfinite(Y)) and np.all(np.isfinite(E)) and np.all(np.isfinite(H))):
        raise SolverError("a state, an effort or the energy of the run is not finite (NaN or inf): a parameter "
                          "or an input at an extreme magnitude?")
    stats["wall_time"] = _time.perf_counter() - start
    traj = Trajectory(times, X, E, H, Y[:, n], Y[:, n + 1], U, Yout, stats)
    residual = float(np.max(np.abs(traj.energy_residual)))
    stats["max_energy_residual"] = residual
    stats["rtol"] = float(settings.rtol)
    stats["method"] = getattr(method, "name", type(method).__name__)
    stats["relative_energy_residual"] = relative_residual(residual, traj.E_supplied, H)
    stats["energy_audit_ok"] = bool(stats["relative_energy_residual"] <= AUDIT_FACTOR * settings.rtol)
    return traj


def _own_method(method, system, signals, t_end, times, y, settings, atol, progress):
    """A method of your own (the integrator protocol): the engine's piecewise run, in Python."""
    Y = np.empty((times.size, system.n_states + 2))
    Y[0] = y
    k = 1
    stats = dict(steps=0, rejected=0, f_evals=0, jacobians=0, factorisations=0, segments=0)
    try:
        for a, b in segments(signals, t_end):
            solver = method.start(system, signals, a, b, y, settings, atol)
            k = solver.run(b, b, times, Y, k, TIME_TOL * t_end, progress)
            y = solver.y
            if not np.all(np.isfinite(y)):
                raise SolverError(f"the state became non-finite (NaN or inf) by t = {solver.t:.9g} s")
            stats["segments"] += 1
            for key, value in solver.stats().items():
                stats[key] += value
    except FloatingPointError as err:  # an evaluation outside the model's domain at a start
        raise SolverError(f"the run cannot go on: {err}") from None
    return Y, stats


#: A run's audit is trusted when its relative residual is at most this multiple of rtol.
AUDIT_FACTOR = 100.0


def relative_residual(residual: float, E_supplied: np.ndarray, H: np.ndarray) -> float:
    """The energy-balance residual over the run's energy scale ``max(|E_supplied|, |H|)`` (0 for a
    run in which no energy moves)."""
    scale = max(float(np.max(np.abs(E_supplied), initial=0.0)), float(np.max(np.abs(H), initial=0.0)))
    if scale > 0:
        return residual / scale
    return 0.0 if residual == 0 else float("inf")
