"""Electrical part of one HASEL chamber: the variable capacitor and the drift circuit.

States: ``phi`` (flux of the drift inductor, Wb) and ``Q`` (charge of the chamber capacitor, C).
References: the chamber's bending angle ``theta`` (rad) and top-film length ``l_p`` (m), owned by
the mechanics. Energy ``phi^2/(2 L_ind) + Q^2/(2 C(theta, l_p))`` with ``C`` from (10). The
voltage source ``gamma(theta) u`` (11) drives the capacitor through ``R``; the drift branch
``r + L_ind`` is in parallel with the capacitor:

    [phi'; Q'] = [[-r, 1], [-1, -1/R]] [phi/L_ind; Q/C] + [0; gamma(theta)/R] u.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace
from typing import Mapping

import numpy as np

from ..core.block import Block, Port, Reference, State, check_parameters
from ..core.errors import ParameterError
from .chamber_geometry import passive_area, total_area
from ..core.plan import CompiledKernel
from ..core.values import BlockValues, scalar_remake

# Local variables: own states, then references.
PHI, Q, THETA, L_P = range(4)


_ELECTRICS = ["L_p", "L_v", "L_e", "X_h", "w", "h_f", "eps_r", "eps0", "R", "r", "L_ind", "alpha", "beta"]
_CHAMBER_COLUMNS = ("L_v", "C_rest", "slope", "A_T", "alpha", "beta", "R")


def _electrics(b) -> BlockValues:
    slots = ([("K", 0, 0), ("R", 0, 0), ("R", 1, 1)] + [("energy", 0, k) for k in range(7)] +
             [("ports", 0, k) for k in range(7)])
    return BlockValues(type(b).__name__, list(_ELECTRICS), np.array([getattr(b, k) for k in _ELECTRICS], float),
                       np.zeros(0), slots, scalar_remake(_ELECTRICS), magnitude_ports=("voltage",),
                       kernel_columns={"energy": _CHAMBER_COLUMNS, "ports": _CHAMBER_COLUMNS})


@dataclass(frozen=True)
class ChamberElectrics(Block):
    """Variable capacitor, source resistance and drift branch of one chamber (SI units).

    Parameters
    ----------
    L_p, L_v, L_e, X_h : float
        Top film, bottom film and electrode lengths and chamber height, m.
    w, h_f : float
        Chamber width and film thickness, m.
    eps_r : float
        Relative permittivity of the film.
    eps0 : float
        Vacuum permittivity, F/m.
    R, r : float
        Source and drift resistances, ohm.
    L_ind : float
        Drift inductance, H.
    alpha, beta : float
        Input gain ``gamma(theta) = alpha cos(beta theta)``.
    """

    L_p: float
    L_v: float
    L_e: float
    X_h: float
    w: float
    h_f: float
    eps_r: float
    eps0: float
    R: float
    r: float
    L_ind: float
    alpha: float
    beta: float

    nonlinear_energy = True

    #: the C formulas of this class's values (engine/blocks_linear.c)
    value_formulas = _electrics

    def __post_init__(self) -> None:
        check_parameters(self, positive=("L_p", "L_v", "L_e", "X_h", "w", "h_f", "eps_r", "eps0", "R", "L_ind"),
                         nonnegative=("r",))
        if not self.L_p > self.L_v:
            raise ParameterError(f"L_p ({self.L_p:g} m) must exceed L_v ({self.L_v:g} m): the passive compartment "
                                 "is a triangle on the bottom film", f"{type(self).__name__}.L_p")

    def states(self) -> tuple[State, ...]:
        return (
            State("phi", "Wb", description="flux of the drift inductor"),
            State("Q", "C", description="charge of the chamber capacitor"),
        )

    def references(self) -> tuple[Reference, ...]:
        return (
            Reference("theta", "rad", "bending angle of the chamber"),
            Reference("l_p", "m", "deformed top-film length"),
        )

    def ports(self) -> tuple[Port, ...]:
        return (
            Port("voltage", ("voltage", "V"), ("current", "A"), "effort", required=True,
                 description="amplifier voltage u_H"),
        )

    def stiffness(self) -> np.ndarray:
        return np.diag([1.0 / self.L_ind, 0.0, 0.0, 0.0])

    def structure(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array([[0.0, 1.0], [-1.0, 0.0]]), np.diag([self.r, 1.0 / self.R])

    @classmethod
    def stack(cls, blocks) -> SimpleNamespace:
        p = super().stack(blocks)
        eps = p.eps0 * p.eps_r * p.w
        thin, thick = 2 * p.h_f, 2 * p.h_f + p.X_h
        p.C_rest = eps * p.L_e / thin  # C(0, L_p): l_e = L_e
        p.slope = eps * (1 / thin - 1 / thick) / p.X_h  # dC/dA_s
        p.A_T = total_area(p.L_p, p.L_v)
        return p

    @classmethod
    def compiled_kernel(cls):
        return CompiledKernel(energy="chamber_energy", ports="chamber_ports",
                      parameters=("L_v", "C_rest", "slope", "A_T", "alpha", "beta", "R"))

    def capacitance(self, theta: float, l_p: float) -> float:
        """``C(theta, l_p)`` of (10), in F."""
        p = self.stack([self])
        return float(_capacitance(p, np.atleast_1d(theta), np.atleast_1d(l_p), order=0)[0][0])

    def natural_scales(self, input_magnitudes: Mapping[str, float]) -> np.ndarray:
        """Charge ``C0 alpha U`` and flux ``L_ind alpha U / (R + r)`` for a voltage amplitude ``U``."""
        U = max(input_magnitudes.get("voltage", 0.0), 1.0)
        C0 = self.capacitance(0.0, self.L_p)
        source = abs(self.alpha) * U
        return np.array([self.L_ind * source / (self.R + self.r), C0 * source])

    @classmethod
    def energy_terms(cls, p: SimpleNamespace, w: np.ndarray, hessian: bool):
        q = w[..., Q]
        C, A, slope = _capacitance(p, w[..., THETA], w[..., L_P], order=2 if hessian else 1)
        C_t, C_l = slope * A.t, slope * A.l
        grad = np.zeros(w.shape)
        grad[..., Q] = q / C
        grad[..., THETA] = -(q**2) * C_t / (2 * C**2)
        grad[..., L_P] = -(q**2) * C_l / (2 * C**2)
        hess = None
        if hessian:
            hess = np.zeros(w.shape + (4,))
            hess[..., Q, Q] = 1 / C
            hess[..., Q, THETA] = hess[..., THETA, Q] = -q * C_t / C**2
            hess[..., Q, L_P] = hess[..., L_P, Q] = -q * C_l / C**2
            C_tt, C_tl, C_ll = slope * A.tt, slope * A.tl, slope * A.ll
            k = q**2 / (2 * C**3)
            hess[..., THETA, THETA] = k * (2 * C_t**2 - C * C_tt)
            hess[..., THETA, L_P] = hess[..., L_P, THETA] = k * (2 * C_t * C_l - C * C_tl)
            hess[..., L_P, L_P] = k * (2 * C_l**2 - C * C_ll)
        return q**2 / (2 * C), grad, hess

    def port_vector(self, port: str) -> None:
        return None  # state-dependent: port_terms

    @classmethod
    def port_terms(cls, p: SimpleNamespace, w: np.ndarray, derivatives: bool):
        theta = w[..., THETA]
        g = np.zeros(w.shape[:-1] + (2,))
        g[..., 1] = p.alpha * np.cos(p.beta * theta) / p.R
        if not derivatives:
            return {"voltage": (g, None)}
        dg = np.zeros(w.shape[:-1] + (2, 4))
        dg[..., 1, THETA] = -p.alpha * p.beta * np.sin(p.beta * theta) / p.R
        return {"voltage": (g, dg)}


def _capacitance(p: SimpleNamespace, theta: np.ndarray, l_p: np.ndarray, order: int):
    """``C`` (10) of a batch of chambers, the area jet ``A_s`` and ``dC/dA_s``.

    With ``l_e = L_e - (A_T - A_s)/X_h`` (5), (10) is affine in ``A_s``:
    ``C = eps w L_e/(2 h_f) + (A_s - A_T) eps w (1/(2h_f) - 1/(2h_f + X_h)) / X_h``.
    """
    A = passive_area(theta, l_p, p.L_v, order)
    return p.C_rest + p.slope * (A.value - p.A_T), A, p.slope
