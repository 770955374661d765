"""Absolute tolerances of a run (the tolerance heuristic): every state's from its natural scale,
the two energy integrals' from the energy the inputs put in.

Each block reports the magnitude its states reach in a typical run
(:meth:`~phs_blocks.core.block.Block.natural_scales`, given the largest magnitude of the inputs
driving its ports); a velocity's scale is its displacement's scale times the local frequency
``sqrt(K_qq / M_pp)`` of the assembled model.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np

from ..core.engine_model import engine_model
from ..core.system import PortHamiltonianSystem
from ..engine import parametric
from .signals import Signal

if TYPE_CHECKING:
    from .run import SolverSettings


def state_scales(system: PortHamiltonianSystem, input_magnitudes: Mapping[str, float] | None = None) -> np.ndarray:
    """Natural magnitude of every descriptor state (velocities for momenta).

    ``input_magnitudes`` maps input names to the largest magnitude they reach in a run.
    """
    input_magnitudes = input_magnitudes or {}
    scales = np.ones(system.n_states)
    for source in system.scale_sources:
        magnitudes = {
            port: float(input_magnitudes[name])
            for port, name in source.port_inputs.items()
            if name in input_magnitudes
        }
        scales[source.states] = source.block.natural_scales(magnitudes)
    plan = system.plan
    if system.rate_pairs.size:
        kin, disp = system.rate_pairs.T
        where = {g: i for i, g in enumerate(plan.kinetic)}
        m = plan.mass.diagonal()[[where[i] for i in kin]]
        k = plan.K.diagonal()[disp]
        ok = (k > 0) & (m > 0)
        scales[kin[ok]] = scales[disp[ok]] * np.sqrt(k[ok] / m[ok])
    return scales


def input_energy(system: PortHamiltonianSystem, signals: Sequence[Signal], t_end: float,
                 scales: np.ndarray | None = None) -> float:
    """The energy the inputs put into the system, from the linearisation at rest: for each input
    at its largest magnitude, the energy of the static response ``df/dx dx = -df/du u`` (a
    capacitor charged to the voltage, a beam deflected by the force). The scale of a run's energy
    audit, for mechanical and electrical inputs alike; 0 without inputs (or when it cannot be
    formed).

    The response is the least-squares one in the states' natural units, rows scaled to 1,
    regularised (Tikhonov, the normal equations ``(A^T A + delta I) dx = -A^T b`` with ``delta =
    1e-14 max diag A^T A``): directions without a restoring force at rest (a chamber's free film
    length) take no share. Computed by the C engine (``engine/tolerances.c``, the band LU in the
    model's ordering), so that a standalone FMU, which computes it there too, takes the same
    tolerances as the in-process run. The normal equations' condition is about 1e14: another
    factorisation (scipy's SuperLU, which this used before) gives the energy of a badly
    conditioned response, a tip force's, to ~1e-8 relative, the voltage's to rounding.

    ``scales``: the states' natural scales for the inputs' magnitudes (:func:`state_scales`),
    when the caller has them."""
    m = len(signals)
    if m == 0:
        return 0.0
    magnitudes = np.array([float(s.magnitude(t_end)) for s in signals])
    if not np.all(np.isfinite(magnitudes)) or not np.any(magnitudes > 0):
        return 0.0
    if scales is None:
        scales = state_scales(system, dict(zip(system.input_names, magnitudes)))
    try:
        with np.errstate(all="ignore"):
            return parametric.input_energy(engine_model(system.plan), magnitudes, scales)
    except (RuntimeError, FloatingPointError, ValueError):
        return 0.0


def tolerances(system: PortHamiltonianSystem, signals: Sequence[Signal], t_end: float,
               settings: SolverSettings) -> np.ndarray:
    """Absolute tolerances of the augmented state: each state's from its natural scale, the two
    energy integrals' from the energy the inputs put in (:func:`input_energy`; the energy at
    the natural scales only when there is none)."""
    return settings.atol_factor * settings.rtol * tolerance_scales(system, signals, t_end)


def tolerance_scales(system: PortHamiltonianSystem, signals: Sequence[Signal], t_end: float) -> np.ndarray:
    """The scales of the augmented state that :func:`tolerances` multiplies by ``atol_factor *
    rtol`` (a standalone FMU carries them and multiplies in C, to the same bits).

    They depend on the system and the inputs' magnitudes only, and are kept on the system's
    plan for those magnitudes (a sweep over an amplitude's shape, a signal's timing or the
    solver's settings computes them once)."""
    magnitudes = {name: s.magnitude(t_end) for name, s in zip(system.input_names, signals)}
    try:
        key = tuple(float(m) for m in magnitudes.values())
    except (TypeError, ValueError):
        key = None
    kept = system.plan.cache.setdefault("tolerance_scales", {})
    if key is not None and key in kept:
        return kept[key].copy()
    out = _tolerance_scales(system, signals, t_end, magnitudes)
    if key is not None:
        if len(kept) > 64:
            kept.clear()
        kept[key] = out.copy()
    return out


def _tolerance_scales(system: PortHamiltonianSystem, signals: Sequence[Signal], t_end: float,
                      magnitudes: Mapping[str, float]) -> np.ndarray:
    scales = state_scales(system, magnitudes)
    energy_scale = input_energy(system, signals, t_end, scales)
    if not energy_scale > 0:
        _, energy = system.effort_and_energy(system.x0 + scales)
        energy_scale = abs(energy) if np.isfinite(energy) else 1.0
    energy_scale = max(energy_scale, np.finfo(float).tiny)
    return np.concatenate([scales, [energy_scale, energy_scale]])
