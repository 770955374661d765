"""Sampled-data closed loop: a control law reads the plant's state every period and holds the
inputs it drives until the next sample (zero-order hold), as a digital controller (and an FMU
controller in a co-simulation) does.

The plant is integrated by a :class:`~phs_blocks.simulate.Stepper` (the same engine and
error control as a simulation); the inputs the law does not drive follow their signals, with the
integration split at their breakpoints. The plant's energy audit (``H``, ``E_supplied``,
``E_dissipated``) is integrated along, so the closed loop's audit is the plant's plus the law's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping, Protocol, Sequence

import numpy as np
from threadpoolctl import threadpool_limits

from ..core.errors import ControlError
from ..core.system import PortHamiltonianSystem
from ..simulate import SolverSettings, Stepper, Trajectory
from ..simulate.run import TIME_TOL
from ..simulate.signals import Signal


class SampledLaw(Protocol):
    """What :func:`simulate_sampled` needs of a control law (a fresh object per run)."""

    #: Indices (in ``system.input_names``) of the inputs the law drives.
    driven: Sequence[int]

    def update(self, t: float, xt: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
        """The driven inputs to hold from ``t`` for one period, and values to record at ``t``."""


@dataclass
class SampledTrajectory(Trajectory):
    """The closed loop at the sampling instants (row ``k``: the plant at ``t_k`` and the inputs
    held over ``[t_k, t_k+1)``); ``records`` are the law's values at each instant (reference,
    controller states, ...)."""

    records: dict[str, np.ndarray] = field(default_factory=dict)


def simulate_sampled(
    system: PortHamiltonianSystem,
    law: SampledLaw,
    signals: Sequence[Signal],
    t_end: float,
    period: float,
    settings: SolverSettings | None = None,
    input_magnitudes: Mapping[str, float] | None = None,
    x0: np.ndarray | None = None,
    delay: int = 0,
    progress: Callable[[float], None] | None = None,
) -> SampledTrajectory:
    """Run ``system`` under ``law`` sampled every ``period`` s over ``[0, t_end]``.

    Parameters
    ----------
    signals : sequence of Signal
        One per system input (those the law drives are ignored).
    input_magnitudes : mapping, optional
        Typical largest value of each input (absolute tolerances).
    delay : {0, 1}
        Periods between a sample and the hold of what the law computed from it: 0 (the law's
        output is held from its own sample on) or 1 (from the next sample on, the driven inputs
        at 0 over the first period: what a Jacobi co-simulation of plant and controller FMUs,
        as libcosim runs them, does).
    x0 : ndarray, optional
        Initial state (momentum form; default the rest state).
    progress : callable, optional
        Called with the simulated time after every sample.
    """
    if not (np.isfinite(period) and period > 0 and np.isfinite(t_end) and t_end >= period):
        raise ControlError(f"need 0 < period ({period:g} s) <= t_end ({t_end:g} s)", "controller.period")
    n_steps = int(np.floor(t_end / period * (1 + 1e-12)))
    times = period * np.arange(n_steps + 1)
    driven = np.asarray(law.driven, int)
    free = [i for i in range(len(system.input_names)) if i not in set(driven.tolist())]
    breaks = sorted({b for i in free for b in signals[i].breakpoints(t_end)})
    stepper = Stepper(system, settings, input_magnitudes, x0=x0)
    n = system.n_states
    X = np.empty((times.size, n))
    U = np.zeros((times.size, len(system.input_names)))
    audit = np.zeros((times.size, 2))
    records: dict[str, list[float]] = {}
    u = np.zeros(len(system.input_names))
    if delay not in (0, 1):
        raise ControlError(f"delay must be 0 or 1 period, got {delay!r}", "delay")
    pending = np.zeros(driven.size)
    with threadpool_limits(limits=1, user_api="blas"):
        for k, t in enumerate(times):
            xt = stepper.xt
            X[k] = xt
            audit[k] = stepper.E_supplied, stepper.E_dissipated
            u_driven, rec = law.update(float(t), xt)
            if delay:
                u_driven, pending = pending, np.asarray(u_driven, float)
            u[driven] = u_driven
            for key, value in rec.items():
                records.setdefault(key, []).append(float(value))
            if k == n_steps:
                for i in free:
                    u[i] = signals[i].at(float(t))
                U[k] = u
                break
            t_next = times[k + 1]
            cuts = [t] + [b for b in breaks if t + TIME_TOL * t_end < b < t_next - TIME_TOL * t_end] + [t_next]
            for a, b in zip(cuts, cuts[1:]):
                for i in free:
                    u[i] = signals[i].at(0.5 * (a + b))
                if a == t:
                    U[k] = u
                stepper.set_inputs(u)
                stepper.advance(float(b))
            if progress is not None:
                progress(float(t_next))
    ev = system.evaluate(X, U)
    stats = dict(steps=stepper.steps, samples=int(times.size), period=float(period))
    return SampledTrajectory(times, X, ev.e, ev.H, audit[:, 0], audit[:, 1], U, ev.y, stats,
                             records={key: np.asarray(v) for key, v in records.items()})
