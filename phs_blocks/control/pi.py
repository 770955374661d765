"""The PI tip law with back-calculation anti-windup, its output limited to the amplifier's range:
the one implementation, run in process (:class:`PiLaw`, one voltage for every driven input) and
by the PI controller FMU (``phs-blocks fmu build --controller pi``, :mod:`phs_blocks.fmu.controller_slave`).

Every period ``h``, from the reference and the measured tip (both held at the sample):

    e = reference - measurement
    v = Kp e + I                       (unlimited command)
    u = min(max(v, u_min), u_max)      (the amplifier's range)
    I <- I + h (Ki e + Kt (u - v))     (Kt (u - v) bleeds the integral while u is limited)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .plant import Plant
    from .spec import ControllerSpec
    from .targets import Family

#: Default gains: proportional (V/m), integral (V/(m s)) and anti-windup (1/s).
PI_GAINS = {"Kp": 1.0e5, "Ki": 6.0e5, "Kt": 6.0}


def pi_step(error: float, integral: float, h: float, Kp: float, Ki: float, Kt: float, u_min: float,
            u_max: float) -> tuple[float, float]:
    """One period of the law: the voltage to hold (V) and the next integral (V).

    Parameters
    ----------
    error : float
        ``reference - measurement``, m.
    integral : float
        The integral part of the command, V.
    h : float
        The period, s.
    Kp, Ki, Kt : float
        Gains, V/m, V/(m s), 1/s (``Kt = 0``: no anti-windup).
    u_min, u_max : float
        The amplifier's range, V.
    """
    command = Kp * error + integral
    u = min(max(command, u_min), u_max)
    return u, integral + h * (Ki * error + Kt * (u - command))


class PiLaw:
    """The PI law on a plant's tip, sampled every ``spec.period``: one voltage for every driven
    input. A fresh object per run."""

    def __init__(self, spec: ControllerSpec, model: object, family: Family, plant: Plant) -> None:
        self.spec, self.plant, self.family = spec, plant, family
        self.driven = plant.driven
        g = spec.gain_values
        self.Kp, self.Ki, self.Kt = g["Kp"], g["Ki"], g["Kt"]
        self.integral = 0.0

    def update(self, t: float, xt: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
        """The voltages to hold from ``t`` and the values to record."""
        r = float(self.spec.reference.at(t))
        integral = self.integral
        u, self.integral = pi_step(r - float(xt[self.plant.tip]), integral, self.spec.period, self.Kp, self.Ki,
                                   self.Kt, self.spec.u_min, self.spec.u_max)
        fam = self.family
        rec = {"reference": r, "integral": integral, "H_c": 0.0, "E_c_supplied": 0.0, "E_c_dissipated": 0.0,
               "reachable": float(fam.y_min - 1e-12 <= r <= fam.y_max + 1e-12)}
        return np.full(len(self.driven), u), rec
