"""Levenberg-Marquardt within bounds and linear limits, on a problem whose every evaluation is
an equilibrium.

Each iteration minimises the Gauss-Newton model ``|r + J d|^2 + mu |d|^2`` (variables scaled to
their bounds' span) over the steps ``d`` that keep the bounds and the limits ``A p <= b``, then
solves the equilibrium there, continued from the current one; the step is taken when the
objective falls, and ``mu`` follows the ratio of the actual to the predicted decrease
(Nielsen's rule). A trial with no equilibrium on its loading path counts as a failed step.

Chamber voltages of one polarity are searched in ``w = u^2``: the electrostatic torque goes with
``V^2``, so the shape is nearly linear in ``w``, while in ``u`` it is even and ``u = 0`` is a
stationary point where a step that overshoots to zero would stay (``w`` is kept above
``(FLOOR u_max)^2``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..core.errors import DesignError
from ..simulate.equilibrium import EquilibriumError
from .layout import Limits
from .problem import DesignProblem, Point

#: The least chamber voltage searched in ``w = u^2``, relative to its upper bound.
FLOOR = 1e-6


@dataclass(frozen=True)
class Record:
    """One evaluation of the objective (a row of the history)."""

    stage: str
    evaluation: int
    objective: float
    rms: float
    peak_voltage: float
    energy: float
    accepted: bool
    solves: int
    seconds: float


class History(list):
    """The records of a design, in the order evaluated."""

    def __init__(self) -> None:
        super().__init__()
        self.started = time.perf_counter()

    def add(self, stage: str, point: Point | None, accepted: bool, solves: int) -> None:
        nan = float("nan")
        self.append(Record(stage, len(self) + 1, nan if point is None else point.objective,
                           nan if point is None else point.rms, nan if point is None else point.peak_voltage,
                           nan if point is None else point.energy, accepted, solves,
                           time.perf_counter() - self.started))


def minimise(problem: DesignProblem, p0: np.ndarray, lo: np.ndarray, hi: np.ndarray, limits: Limits, *,
             history: History, stage: str, start: Point | None = None, max_iterations: int = 40,
             goal: float = 1e-14, progress: Callable[[Point], None] | None = None) -> Point:
    """The local minimum of ``problem``'s objective from ``p0`` within ``[lo, hi]`` and ``limits``.

    ``start`` is an evaluated point to continue the first equilibrium from. Stops when the
    objective is below ``goal``, when a step no longer lowers it measurably, or after
    ``max_iterations`` evaluations.

    Raises
    ------
    DesignError
        When the start itself has no equilibrium.
    """
    squared = squared_voltages(problem, lo, hi)
    lo = np.where(squared, np.maximum(lo, FLOOR * hi), lo)
    p0 = np.clip(p0, lo, hi)
    coordinates = Coordinates(squared)
    lo_c, hi_c = coordinates.of(lo), coordinates.of(hi)
    span = hi_c - lo_c
    free = span > 0
    scale = np.where(free, span, 1.0)
    try:
        point = problem.evaluate(p0, start)
    except EquilibriumError as err:
        raise DesignError(f"no equilibrium at the start of the design: {err}", "vary") from None
    history.add(stage, point, True, problem.counter.solves)
    mu, nu, shorter = None, 2.0, None
    for _ in range(max_iterations):
        if point.objective <= goal or not free.any():
            break
        J = (problem.jacobian(point) * coordinates.derivative(point.p))[:, free] * scale[free]
        r = point.residual
        g = J.T @ r
        if mu is None:
            mu = 1e-3 * max(np.max(np.sum(J * J, axis=0)), 1e-30)
        c = coordinates.of(point.p)
        step = _step(J, r, mu, c, lo_c, hi_c, limits, free, scale)
        while shorter is not None and np.linalg.norm(step[free] / scale[free]) > shorter and mu < 1e20:
            mu *= 4  # after a failed step the next one must be shorter (a bound may have clipped both alike)
            step = _step(J, r, mu, c, lo_c, hi_c, limits, free, scale)
        shorter = None
        predicted = float(r @ r - np.sum((r + J @ (step[free] / scale[free])) ** 2))
        if predicted <= 1e-12 * point.objective or np.max(np.abs(step[free] / scale[free])) < 1e-12:
            if np.max(np.abs(g)) < 1e-10 * max(point.objective, 1e-300) ** 0.5 or mu < 1e-8:
                break
            mu, nu = mu * nu, nu * 2  # the model predicts nothing: shorten, or stop once mu is large
            if mu > 1e12:
                break
            continue
        try:
            trial = problem.evaluate(np.clip(coordinates.back(c + step), lo, hi), point)
        except (EquilibriumError, DesignError):
            trial = None
        accepted = trial is not None and trial.objective < point.objective
        history.add(stage, trial, accepted, problem.counter.solves)
        if not accepted:
            mu, nu = mu * nu, nu * 2
            shorter = 0.5 * np.linalg.norm(step[free] / scale[free])
            continue
        rho = (point.objective - trial.objective) / predicted
        gain = point.objective - trial.objective
        point = trial
        if progress is not None:
            progress(point)
        mu, nu = mu * max(1 / 3, 1 - (2 * rho - 1) ** 3), 2.0
        if gain <= 1e-10 * point.objective and rho > 0.5:
            break
    return point


def squared_voltages(problem: DesignProblem, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Which variables are chamber voltages of one polarity (searched in ``w = u^2``)."""
    return np.array([v.kind == "input" and v.input in problem.voltage_inputs and v.offset == 0 and v.slope > 0
                     and a >= 0 and b > 0 for v, a, b in zip(problem.variables, lo, hi)], bool)


class Coordinates:
    """The optimiser's coordinates: ``p`` itself, or ``p^2`` where ``squared``."""

    def __init__(self, squared: np.ndarray) -> None:
        self.squared = squared

    def of(self, p: np.ndarray) -> np.ndarray:
        return np.where(self.squared, np.square(p), p)

    def back(self, c: np.ndarray) -> np.ndarray:
        return np.where(self.squared, np.sqrt(np.maximum(c, 0.0)), c)

    def derivative(self, p: np.ndarray) -> np.ndarray:
        """``dp/dc`` (one per variable)."""
        return np.where(self.squared, 0.5 / np.where(self.squared, p, 1.0), 1.0)


def _step(J, r, mu, p, lo, hi, limits: Limits, free, scale) -> np.ndarray:
    """The constrained Levenberg-Marquardt step (in SI units; zero on fixed variables)."""
    n = int(free.sum())
    lower = (lo[free] - p[free]) / scale[free]
    upper = (hi[free] - p[free]) / scale[free]
    A = np.vstack([J, np.sqrt(mu) * np.eye(n)])
    b = np.concatenate([-r, np.zeros(n)])
    out = np.zeros_like(p)
    if not limits.A.size:
        from scipy.optimize import lsq_linear

        d = lsq_linear(A, b, bounds=(np.minimum(lower, 0), np.maximum(upper, 0)), method="bvls").x
    else:
        from scipy.optimize import minimize

        C = limits.A[:, free] * scale[free]
        slack = limits.b - limits.A @ p
        H, c = A.T @ A, A.T @ b
        res = minimize(lambda d: 0.5 * d @ H @ d - c @ d, np.zeros(n), jac=lambda d: H @ d - c, method="SLSQP",
                       bounds=list(zip(np.minimum(lower, 0), np.maximum(upper, 0))),
                       constraints=[{"type": "ineq", "fun": lambda d: slack - C @ d, "jac": lambda d: -C}],
                       options={"ftol": 1e-15, "maxiter": 300})
        d = res.x
    out[free] = np.clip(d, lower, upper) * scale[free]
    return out
