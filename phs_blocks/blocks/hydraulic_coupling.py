"""Hydraulic part of one HASEL chamber: top film, fluid stiffness and volume conservation.

State: the deformed top-film length ``l_p`` (m). Reference: the chamber's bending angle
``theta`` (rad), owned by the structure the chamber sits on. Energy
``K_l (l_p - L_p)^2 / 4 + K_f theta^2 / 2``. Volume conservation is a modulated transformer
between the structure's rotation and the film:

    l_p' = eta d(theta, l_p) omega,      torque on the structure = -eta d(theta, l_p) dH/dl_p,

with ``omega`` the angular velocity at the coupling point and ``d = 2 A_s / l_p``. In the
interconnected system this is the ``Sigma`` of (15).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace
from typing import Mapping

import numpy as np

from ..core.block import Block, Port, Reference, State, check_parameters
from ..core.errors import ParameterError
from .beam import ANGLE_SCALE
from .chamber_geometry import coupling
from ..core.plan import CompiledKernel
from ..core.values import BlockValues, scalar_remake

L_P, THETA = range(2)


_HYDRAULICS = ["L_p", "L_v", "K_l", "K_f", "eta"]


def _hydraulics(b) -> BlockValues:
    relative = type(b).__name__ == "RelativeHydraulicCoupling"
    K = [("K", 0, 0), ("K", 1, 1)] + ([("K", 1, 2), ("K", 2, 1), ("K", 2, 2)] if relative else [])
    slots = K + [("x", 0), ("ports", 0, 0), ("ports", 0, 1)]
    return BlockValues(type(b).__name__, list(_HYDRAULICS), np.array([getattr(b, k) for k in _HYDRAULICS], float),
                       np.zeros(0), slots, scalar_remake(_HYDRAULICS), kernel_columns={"ports": ("L_v", "eta")})


@dataclass(frozen=True)
class HydraulicCoupling(Block):
    """Top-film spring, fluid torsional stiffness and the volume-conservation transformer.

    Parameters
    ----------
    L_p : float
        Rest length of the top film, m.
    L_v : float
        Bottom film length (base of the passive compartment), m.
    K_l : float
        Top-film stiffness, N/m.
    K_f : float
        Fluid torsional stiffness, N m/rad (0 when the structure carries it, as in (6)).
    eta : float
        Correction factor of the coupling, dimensionless.
    """

    L_p: float
    L_v: float
    K_l: float
    K_f: float
    eta: float = 1.0

    #: the C formulas of this class's values (engine/blocks_linear.c)
    value_formulas = _hydraulics

    def __post_init__(self) -> None:
        check_parameters(self, positive=("L_p", "L_v", "K_l", "eta"), nonnegative=("K_f",))
        if not self.L_p > self.L_v:
            raise ParameterError(f"L_p ({self.L_p:g} m) must exceed L_v ({self.L_v:g} m): the passive compartment "
                                 "is a triangle on the bottom film", f"{type(self).__name__}.L_p")

    def states(self) -> tuple[State, ...]:
        return (State("l_p", "m", rest=self.L_p, description="deformed top-film length"),)

    def references(self) -> tuple[Reference, ...]:
        return (Reference("theta", "rad", "bending angle at the coupling point"),)

    def ports(self) -> tuple[Port, ...]:
        return (
            Port("rotation", ("torque", "N m"), ("angular velocity", "rad/s"), "flow", required=True,
                 description="rotation of the structure at the coupling point"),
        )

    def stiffness(self) -> np.ndarray:
        return np.diag([self.K_l / 2, self.K_f])

    def natural_scales(self, input_magnitudes: Mapping[str, float]) -> np.ndarray:
        """``l_p`` moves by about ``eta d theta``: ``ANGLE_SCALE * L_v / 2``."""
        return np.array([ANGLE_SCALE * self.L_v / 2])

    def eta_d(self, theta: float, l_p: float) -> float:
        """``eta d(theta, l_p)`` in m."""
        d = coupling(np.atleast_1d(theta), np.atleast_1d(l_p), np.atleast_1d(self.L_v), order=0)
        return float(self.eta * d.value[0])

    def port_vector(self, port: str) -> None:
        return None  # state-dependent: port_terms

    @classmethod
    def compiled_kernel(cls):
        return CompiledKernel(ports="hydraulic_ports", parameters=("L_v", "eta"))

    @classmethod
    def port_terms(cls, p: SimpleNamespace, w: np.ndarray, derivatives: bool):
        d = coupling(w[..., THETA], w[..., L_P], p.L_v, order=int(derivatives))
        g = (p.eta * d.value)[..., None]
        if not derivatives:
            return {"rotation": (g, None)}
        dg = np.stack([p.eta * d.l, p.eta * d.t], axis=-1)[..., None, :]
        return {"rotation": (g, dg)}
