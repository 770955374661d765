"""What every integration shares: the settings, the integrator protocol and its error.

A *method* (``SolverSettings.method``: ``"radau"``, ``"discrete_gradient"`` or any object with
the :class:`Method` protocol) starts an :class:`Integrator` on the augmented descriptor system

    E xt' = f(xt, u(t)),   E_supplied' = y . u,   E_dissipated' = e . R e

for inputs that are smooth on ``(t0, segment_end]``. The integrator takes steps, interpolates
inside its last step, takes new inputs (:meth:`Integrator.set_inputs`) and restarts inside its
last step after they changed, and captures its whole memory for rollback. Like scipy's
``OdeSolver``, one small protocol; the built-in methods run in the C engine
(:mod:`phs_blocks.simulate.methods`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Protocol, Sequence

import numpy as np

from ..core.errors import SolverError

if TYPE_CHECKING:
    from ..core.system import PortHamiltonianSystem
    from .signals import Signal

#: A run may take at most this many integration steps (accepted and rejected).
MAX_STEPS = 1_000_000


def default_stages(rtol: float) -> int:
    """Radau IIA's stages when none are asked for: 5 (order 9) down to rtol 1e-5, 7 (order 13) below."""
    return 5 if rtol >= 1e-5 else 7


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
    stages : {3, 5, 7} or None
        Radau IIA stages (orders 5, 9, 13); None: :func:`default_stages` of ``rtol``.
    method : str or Method
        ``"radau"``, ``"discrete_gradient"`` (energy-exact, second order; docs/integrators.md),
        or any object following the integrator protocol (:class:`Method`).
    max_steps : int
        Steps (accepted and rejected) a run may take before it stops with :class:`SolverError`.
    """

    rtol: float = 1e-6
    atol_factor: float = 1.0
    max_step: float = np.inf
    stages: int | None = None
    method: Any = "radau"
    max_steps: int = MAX_STEPS

    @property
    def radau_stages(self) -> int:
        return default_stages(self.rtol) if self.stages is None else int(self.stages)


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

    def set_inputs(self, signals: Sequence["Signal"], segment_end: float) -> None:
        """Inputs from now on (smooth up to ``segment_end``); call :meth:`restart_at` next."""

    def restart_at(self, t: float, y: np.ndarray) -> None:
        """Continue from ``(t, y)`` (inside the last step) after the inputs changed."""

    def get_state(self) -> Any: ...

    def set_state(self, state: Any) -> None: ...

    def stats(self) -> dict[str, int]:
        """``steps, rejected, f_evals, jacobians, factorisations``."""


class Method(Protocol):
    """A factory of integrators (``SolverSettings.method``)."""

    def start(self, system: "PortHamiltonianSystem", signals: Sequence["Signal"], t0: float, segment_end: float,
              y0: np.ndarray, settings: SolverSettings, atol: np.ndarray,
              first_step: float | None = None) -> Integrator: ...


__all__ = ["SolverError", "SolverSettings", "Integrator", "Method", "MAX_STEPS", "default_stages"]
