"""What the laws aim at: the family of equilibria with every driven input at one voltage (the
IDA-PBC feedforward along a tip reference), and the equilibrium of a rest shape (per-chamber
voltages by Newton over the equilibrium solver)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator

from ..core.errors import ControlError, EquilibriumError
from ..simulate.equilibrium import solve_equilibrium
from .plant import Plant


@dataclass(frozen=True)
class Family:
    """Equilibria with every driven input at one voltage ``u`` (no load): tip, angles, torques,
    solved up to ``EXTEND * u_max`` (room for the integrator on a weaker plant); the reachable
    tips are those of ``[u_min, u_max]``."""

    u: np.ndarray
    tip: np.ndarray
    theta: np.ndarray
    torque: np.ndarray
    u_min: float
    u_max: float

    @property
    def y_min(self) -> float:
        return float(np.interp(self.u_min, self.u, self.tip))

    @property
    def y_max(self) -> float:
        return float(np.interp(self.u_max, self.u, self.tip))

    def at(self, r: float) -> tuple[np.ndarray, np.ndarray]:
        """``(theta*, tau*)`` of the equilibrium with tip ``r`` (clipped to the family)."""
        if not hasattr(self, "_interp"):
            object.__setattr__(self, "_interp", PchipInterpolator(self.tip, np.hstack([self.theta, self.torque])))
        value = self._interp(min(max(r, self.tip[0]), self.tip[-1]))
        n = self.theta.shape[1]
        return value[:n], value[n:]

    def voltage(self, r: float) -> float:
        """The voltage holding tip ``r`` at equilibrium (clipped to the family)."""
        return float(np.interp(r, self.tip, self.u))


#: The family of equilibria reaches this multiple of ``u_max``.
EXTEND = 2.0


def equilibrium_family(plant: Plant, u_max: float, points: int, u_min: float = 0.0) -> Family:
    """Solve the family on ``u = EXTEND u_max sqrt(k/(points-1))`` (even steps in ``u^2``,
    nearly even in tip).

    Raises
    ------
    ControlError
        If the tip does not rise with the voltage along the family.
    """
    system = plant.system
    us = EXTEND * u_max * np.sqrt(np.linspace(0.0, 1.0, points))
    tips, thetas, torques = [], [], []
    for u in us:
        vec = np.zeros(len(system.input_names))
        vec[list(plant.driven)] = u
        eq = solve_equilibrium(system, vec)
        theta, l_p = plant.angles(eq.xt), eq.xt[plant.l_p]
        V = np.array([eq.e[system.index(f"chamber{i + 1}.electrics.Q")] for i in plant.chambers])
        tips.append(eq.xt[plant.tip])
        thetas.append(theta)
        torques.append(plant.model.kappa(theta, l_p) * V**2 / 2)
    tip = np.array(tips)
    if not np.all(np.diff(tip) > 0):
        raise ControlError("the tip deflection at equilibrium does not rise with the voltage: tip control by "
                           "this family is not possible", "controller")
    return Family(us, tip, np.array(thetas), np.array(torques), u_min, u_max)


@dataclass(frozen=True)
class ShapeTarget:
    """A rest shape to hold: the angles, the chamber torques and voltages of its equilibrium
    (no load), its tip, and whether the voltages are within the limits (else the nearest shape
    they give, and why)."""

    theta: np.ndarray
    torque: np.ndarray
    u: np.ndarray
    tip: float
    reachable: bool
    message: str = ""


def shape_target(plant: Plant, theta: tuple[float, ...], u_min: float, u_max: float,
                 iterations: int = 12) -> ShapeTarget:
    """The equilibrium with the chamber angles ``theta``: Newton on the per-chamber voltages,
    in ``w = u^2`` (the angles are nearly linear in it), with a finite-difference Jacobian of the
    equilibrium solver. Outside ``[u_min, u_max]`` the voltages are clipped and the shape they
    hold is returned with ``reachable=False``."""
    system = plant.system
    group = np.asarray(plant.model.group)
    target = np.asarray(theta, float)
    if target.size != group.size:
        raise ControlError(f"{target.size} angles for {group.size} controlled chambers", "controller.shape")
    if np.unique(group).size != group.size:
        raise ControlError("a shape needs one input per controlled chamber", "controller.shape")

    def solve(w):
        vec = np.zeros(len(system.input_names))
        vec[np.asarray(plant.driven)[group]] = np.sqrt(np.maximum(w, 0.0))
        return solve_equilibrium(system, vec)

    w = np.full(group.size, (0.5 * u_max) ** 2)
    message = ""
    try:
        for _ in range(iterations):
            eq = solve(w)
            residual = plant.angles(eq.xt) - target
            if np.max(np.abs(residual)) <= 1e-9 * max(np.max(np.abs(target)), 1e-6):
                break
            jac = np.empty((group.size, group.size))
            for j in range(group.size):
                dw = np.zeros(group.size)
                dw[j] = 1e-3 * max(w[j], (0.01 * u_max) ** 2)
                jac[:, j] = (plant.angles(solve(w + dw).xt) - plant.angles(eq.xt)) / dw[j]
            w = w - np.linalg.solve(jac, residual)
            w = np.clip(w, -(2 * u_max) ** 2, (2 * u_max) ** 2)
        else:
            message = "Newton on the voltages did not converge"
    except (EquilibriumError, np.linalg.LinAlgError) as err:
        message = f"no equilibrium: {err}"
    u = np.sign(w) * np.sqrt(np.abs(w))
    reachable = not message and bool(np.all((u >= u_min - 1e-9 * u_max) & (u <= u_max * (1 + 1e-9))))
    if not reachable:
        if not message:
            message = f"voltages {np.round(u, 1).tolist()} V"
        u = np.clip(u, u_min, u_max)
    eq = solve(u**2)
    th, l_p = plant.angles(eq.xt), eq.xt[plant.l_p]
    V = eq.e[plant.Q]
    return ShapeTarget(th, plant.model.kappa(th, l_p) * V**2 / 2, u, float(eq.xt[plant.tip]), reachable, message)

