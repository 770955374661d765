"""Run an assembled system: piecewise Radau integration across input breakpoints, with the
energy audit integrated along the trajectory.

The integrated state is the descriptor state ``xt`` plus two quadratures,
``E_supplied' = y . u`` and ``E_dissipated' = e . R e``, under the same error control, so
``H(t) - H(0) - (E_supplied - E_dissipated)`` measures how well the run kept the energy balance.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import scipy.sparse as sp

from ..core.system import PortHamiltonianSystem
from .radau import Radau
from .signals import Signal

# Distinct instants closer than this (relative to t_end) are one instant.
TIME_TOL = 1e-12


@dataclass(frozen=True)
class SolverSettings:
    """Integrator settings.

    Parameters
    ----------
    rtol : float
        Relative tolerance.
    atol_factor : float
        Absolute tolerance of each state = ``atol_factor * rtol * natural scale``.
    max_step : float
        Largest step in s.
    stages : {3, 5, 7}
        Radau IIA stages (orders 5, 9, 13).
    """

    rtol: float = 1e-6
    atol_factor: float = 1.0
    max_step: float = np.inf
    stages: int = 7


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
    """``[0, t_end]`` split at every breakpoint of the inputs."""
    points = sorted({0.0, float(t_end)} | {b for s in signals for b in s.breakpoints(t_end)})
    merged = [points[0]]
    for p in points[1:]:
        if p - merged[-1] > TIME_TOL * t_end:
            merged.append(p)
    merged[-1] = float(t_end)
    return list(zip(merged, merged[1:]))


class AugmentedSystem:
    """The descriptor form plus the two energy quadratures, as the integrator sees it.

    One per input segment ``[a, b]``: inputs are evaluated on the open segment, their left
    limits at ``b``.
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


def tolerances(system: PortHamiltonianSystem, signals: Sequence[Signal], t_end: float,
               settings: SolverSettings) -> np.ndarray:
    """Absolute tolerances of the augmented state from the natural scale of every state."""
    magnitudes = {name: s.magnitude(t_end) for name, s in zip(system.input_names, signals)}
    scales = system.state_scales(magnitudes)
    _, energy = system.effort_and_energy(system.x0 + scales)
    energy_scale = max(abs(energy), np.finfo(float).tiny)
    return settings.atol_factor * settings.rtol * np.concatenate([scales, [energy_scale, energy_scale]])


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
    # The factorisations are small: BLAS threads only compete for the cores (up to 5x slower
    # on a busy machine), so the run uses one. (Imported here: FMU hosts need not have it.)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _simulate(system, signals, t_end, output_interval, settings or SolverSettings(), x0, progress)


def _simulate(system, signals, t_end, output_interval, settings, x0, progress) -> Trajectory:
    start = _time.perf_counter()
    n = system.n_states
    aug = AugmentedSystem(system, signals)
    atol = tolerances(system, signals, t_end, settings)
    times = output_times(t_end, output_interval)
    Y = np.empty((times.size, n + 2))
    y = np.concatenate([system.to_descriptor(system.x0 if x0 is None else x0), [0.0, 0.0]])
    Y[0] = y
    k = 1
    stats = dict(steps=0, rejected=0, f_evals=0, jacobians=0, factorisations=0, segments=0)
    for a, b in segments(signals, t_end):
        aug.segment_end = b
        solver = Radau(aug.fun, aug.jac, aug.mass, a, y, settings.rtol, atol,
                       stages=settings.stages, max_step=settings.max_step)
        while solver.state.t < b:
            solver.step(b)
            t_new = solver.state.t
            j = k
            while j < times.size and times[j] <= t_new + TIME_TOL * t_end:
                j += 1
            if j > k:
                Y[k:j] = solver.dense(np.minimum(times[k:j], t_new)).T
                k = j
            if progress is not None:
                progress(t_new)
        y = solver.state.y
        stats["segments"] += 1
        for key, attr in (("steps", "nstep"), ("rejected", "nreject"), ("f_evals", "nfev"),
                          ("jacobians", "njev"), ("factorisations", "nlu")):
            stats[key] += getattr(solver, attr)
    X = Y[:, :n]
    U = np.array([[s.at(t) for s in signals] for t in times]).reshape(times.size, len(signals))
    ev = system.evaluate(X, U)
    E, H, Yout = ev.e, ev.H, ev.y
    stats["wall_time"] = _time.perf_counter() - start
    traj = Trajectory(times, X, E, H, Y[:, n], Y[:, n + 1], U, Yout, stats)
    stats["max_energy_residual"] = float(np.max(np.abs(traj.energy_residual)))
    return traj
