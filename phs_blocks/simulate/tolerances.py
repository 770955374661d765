"""Absolute tolerances from the natural scale of every state (the tolerance heuristic).

Each block reports the magnitude its states reach in a typical run
(:meth:`~phs_blocks.core.block.Block.natural_scales`, given the largest magnitude of the inputs
driving its ports); a velocity's scale is its displacement's scale times the local frequency
``sqrt(K_qq / M_pp)`` of the assembled model.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from ..core.system import PortHamiltonianSystem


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
