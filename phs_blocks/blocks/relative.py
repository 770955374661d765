"""Chambers coupled to the rotation *across* their footprint (relative coupling).

A chamber's bending angle is then ``theta = psi_end - psi_start``, the rotation of the structure
between the two ends of the chamber, and its electrostatic and hydraulic torques act as a
couple: ``+tau`` at the end, ``-tau`` at the start. Six chambers curling a strip into a circle
each see a sixth of the turn (with the paper's absolute coupling each sees the rotation at its
coupling point, which grows along the strip).

The blocks are the absolute ones with the local variable ``theta`` replaced by
``(theta_start, theta_end)``: a linear map ``w_absolute = w_relative A``, so the energy, its
gradient ``A grad`` and Hessian ``A hess A^T`` and the port maps follow from the absolute hooks.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ..core.block import Port, Reference
from .chamber_electrics import ChamberElectrics
from ..core.plan import CompiledKernel
from .hydraulic_coupling import HydraulicCoupling

_ANGLES = (
    Reference("theta_start", "rad", "rotation of the structure at the chamber's start"),
    Reference("theta_end", "rad", "rotation of the structure at the chamber's end"),
)


def _map(n_relative: int, n_absolute: int, theta: int, start: int) -> np.ndarray:
    """``A (n_relative, n_absolute)``: the relative local variables to the absolute ones, where the
    absolute ``theta`` (column ``theta``) is ``theta_end - theta_start`` (rows ``start``,
    ``start + 1``) and the others keep their order."""
    A = np.zeros((n_relative, n_absolute))
    others = [j for j in range(n_absolute) if j != theta]
    rows = [i for i in range(n_relative) if i not in (start, start + 1)]
    A[rows, others] = 1.0
    A[start, theta], A[start + 1, theta] = -1.0, 1.0
    return A


# ChamberElectrics: (phi, Q, theta, l_p) -> (phi, Q, theta_start, theta_end, l_p)
_ELECTRIC = _map(5, 4, theta=2, start=2)
# HydraulicCoupling: (l_p, theta) -> (l_p, theta_start, theta_end)
_HYDRAULIC = _map(3, 2, theta=1, start=1)


@dataclass(frozen=True)
class RelativeChamberElectrics(ChamberElectrics):
    """:class:`ChamberElectrics` whose angle is the rotation across the chamber."""

    #: the same C formulas as the absolute coupling's (their values do not depend on the coupling)
    value_formulas = ChamberElectrics.value_formulas

    def references(self) -> tuple[Reference, ...]:
        return (*_ANGLES, Reference("l_p", "m", "deformed top-film length"))

    def stiffness(self) -> np.ndarray:
        return _ELECTRIC @ super().stiffness() @ _ELECTRIC.T

    @classmethod
    def compiled_kernel(cls):
        return CompiledKernel(energy="chamber_energy_relative", ports="chamber_ports_relative",
                      parameters=("L_v", "C_rest", "slope", "A_T", "alpha", "beta", "R"))

    @classmethod
    def energy_terms(cls, p: SimpleNamespace, w: np.ndarray, hessian: bool):
        h, grad, hess = ChamberElectrics.energy_terms(p, w @ _ELECTRIC, hessian)
        return h, grad @ _ELECTRIC.T, None if hess is None else _ELECTRIC @ hess @ _ELECTRIC.T

    @classmethod
    def port_terms(cls, p: SimpleNamespace, w: np.ndarray, derivatives: bool):
        g, dg = ChamberElectrics.port_terms(p, w @ _ELECTRIC, derivatives)["voltage"]
        return {"voltage": (g, None if dg is None else dg @ _ELECTRIC.T)}


@dataclass(frozen=True)
class RelativeHydraulicCoupling(HydraulicCoupling):
    """:class:`HydraulicCoupling` across the chamber: the volume coupling turns the top film
    with ``theta_end' - theta_start'`` and its torque acts on both ends, as a couple."""

    #: the same C formulas as the absolute coupling's (their values do not depend on the coupling)
    value_formulas = HydraulicCoupling.value_formulas

    def references(self) -> tuple[Reference, ...]:
        return _ANGLES

    def ports(self) -> tuple[Port, ...]:
        return (
            Port("rotation_start", ("torque", "N m"), ("angular velocity", "rad/s"), "flow", required=True,
                 description="rotation of the structure at the chamber's start"),
            Port("rotation_end", ("torque", "N m"), ("angular velocity", "rad/s"), "flow", required=True,
                 description="rotation of the structure at the chamber's end"),
        )

    def stiffness(self) -> np.ndarray:
        return _HYDRAULIC @ super().stiffness() @ _HYDRAULIC.T

    @classmethod
    def compiled_kernel(cls):
        return CompiledKernel(ports="hydraulic_ports_relative", parameters=("L_v", "eta"))

    @classmethod
    def port_terms(cls, p: SimpleNamespace, w: np.ndarray, derivatives: bool):
        g, dg = HydraulicCoupling.port_terms(p, w @ _HYDRAULIC, derivatives)["rotation"]
        dg = None if dg is None else dg @ _HYDRAULIC.T
        return {"rotation_start": (-g, None if dg is None else -dg), "rotation_end": (g, dg)}
