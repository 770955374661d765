"""The IDA-PBC law and the PI law on a scenario's actuator: what the law knows of the plant
(the chamber model, the measurement indices), the family of equilibria it aims along, and the
laws themselves, one fresh object per run (:mod:`phs_blocks.scenario.controller` runs them).

The IDA-PBC law (docs/control.md derives it) at each sample, per controlled chamber ``i``:

    r_v   = clip(r_f + xi - k_v v_f)                      target shifted by integrator and tip damping
    tau_i = tau*_i(r_v) - k_P (theta_i - theta*_i(r_v)) - k_c delta_i
    V_i   = sqrt(2 max(tau_i, 0) / kappa_i(theta_i, l_p_i))          quasi-static inversion
    u_i   = (V_i + R_i i_L_i) / (c_i gamma(theta_i))                 drift compensation

``(theta*, tau*)(r)`` is the family of equilibria of the actuator with every driven input at one
voltage (no load); ``kappa = dC/dtheta + eta d dC/dl_p`` turns the capacitor voltage into chamber
torque (``tau = kappa V^2/2``); ``c_i`` is the measured source gain relative to the model's.
Chambers sharing an input get the mean of their voltages; each input is limited to
``[u_min, u_max]``, and the integrator stops while the limit (or the family's end) holds it
against the error (conditional integration).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np

from ..blocks import ChamberElectrics
from ..blocks.chamber_geometry import coupling, passive_area
from ..core.errors import ControlError
from ..core.system import PortHamiltonianSystem
from .columns import probes

if TYPE_CHECKING:
    from .controller import ControllerSpec


# -- the plant as the controller sees it --------------------------------------------------------
@dataclass(frozen=True)
class ChamberModel:
    """What the law knows of the controlled chambers: their electrics, ``eta``, and which
    driven input each one has (``group``)."""

    chambers: tuple                     # the controlled chambers (Chamber)
    group: tuple[int, ...]              # controlled chamber -> position among the driven inputs
    n_inputs: int

    @property
    def params(self) -> SimpleNamespace:
        if "_params" not in self.__dict__:
            object.__setattr__(self, "_params", ChamberElectrics.stack([c.electrics() for c in self.chambers]))
        return self.__dict__["_params"]

    @property
    def eta(self) -> np.ndarray:
        return np.array([c.eta for c in self.chambers])

    def capacitance(self, theta: np.ndarray, l_p: np.ndarray) -> np.ndarray:
        """``C(theta, l_p)`` (10), F."""
        p = self.params
        return p.C_rest + p.slope * (passive_area(theta, l_p, p.L_v, order=0).value - p.A_T)

    def kappa(self, theta: np.ndarray, l_p: np.ndarray) -> np.ndarray:
        """``dC/dtheta + eta d dC/dl_p``, F/rad: chamber torque per ``V^2/2``."""
        p = self.params
        A = passive_area(theta, l_p, p.L_v, order=1)
        d = coupling(theta, l_p, p.L_v, order=0).value
        return p.slope * (A.t + self.eta * d * A.l)


@dataclass(frozen=True)
class Plant:
    """Indices of the controlled actuator's measurements, and its chamber model."""

    system: PortHamiltonianSystem
    driven: tuple[int, ...]             # system input indices
    chambers: tuple[int, ...]           # controlled chambers (0-based)
    model: ChamberModel
    theta: list                         # ("x", i) or ("x-x", (i, j)) per controlled chamber
    l_p: np.ndarray
    phi: np.ndarray
    Q: np.ndarray
    tip: int
    tip_velocity: int
    tip_force: int | None

    def angles(self, xt: np.ndarray) -> np.ndarray:
        return np.array([xt[i] if kind == "x" else xt[i[0]] - xt[i[1]] for kind, i in self.theta])

    def measure(self, xt: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
        """``(theta, l_p, i_L, V, tip)`` at the descriptor state ``xt``: what the actuator FMU
        outputs as ``theta_i``, ``l_p_i``, ``i_L_i``, ``V_i`` and ``tip_deflection``."""
        theta, l_p = self.angles(xt), xt[self.l_p]
        m = self.model
        return theta, l_p, xt[self.phi] / m.params.L_ind, xt[self.Q] / m.capacitance(theta, l_p), float(xt[self.tip])


def plant_of(scenario, system: PortHamiltonianSystem, inputs: tuple[str, ...]) -> Plant:
    if scenario.beam is None:
        raise ControlError("tip control needs a beam (the low-scale model has no tip)", "controller")
    chamber_inputs = [c.input for c in scenario.chambers]
    names = tuple(dict.fromkeys(inputs or chamber_inputs))
    for name in names:
        if name not in chamber_inputs:
            known = ", ".join(dict.fromkeys(chamber_inputs))
            raise ControlError(f"input {name!r} drives no chamber (chamber inputs: {known})", "controller.inputs")
    chambers = tuple(i for i, c in enumerate(scenario.chambers) if c.input in names)
    pr = probes(scenario, system)
    model = ChamberModel(tuple(scenario.chambers[i] for i in chambers),
                         tuple(names.index(scenario.chambers[i].input) for i in chambers), len(names))
    return Plant(
        system=system,
        driven=tuple(system.input_names.index(n) for n in names),
        chambers=chambers,
        model=model,
        theta=[pr[f"theta_{i + 1}"][:2] for i in chambers],
        l_p=np.array([system.index(f"chamber{i + 1}.hydraulics.l_p") for i in chambers]),
        phi=np.array([system.index(f"chamber{i + 1}.electrics.phi") for i in chambers]),
        Q=np.array([system.index(f"chamber{i + 1}.electrics.Q") for i in chambers]),
        tip=pr["tip_deflection"][1],
        tip_velocity=pr["tip_velocity"][1],
        tip_force=system.input_names.index("tip_force") if "tip_force" in system.input_names else None,
    )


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
        from scipy.interpolate import PchipInterpolator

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


def equilibrium_family(scenario, plant: Plant, u_max: float, points: int, u_min: float = 0.0) -> Family:
    """Solve the family on ``u = EXTEND u_max sqrt(k/(points-1))`` (even steps in ``u^2``,
    nearly even in tip)."""
    from ..simulate.equilibrium import solve_equilibrium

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
    from ..simulate.equilibrium import EquilibriumError, solve_equilibrium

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


# -- the laws ---------------------------------------------------------------------------------
class IdaPbcLaw:
    """The IDA-PBC law of the module docstring, with the controller block's states. A fresh
    object per run; :meth:`command` is the law on measurements (as the controller FMU gets
    them), :meth:`update` the same on a plant state."""

    def __init__(self, spec: ControllerSpec, model: ChamberModel, family: Family | None, plant: Plant | None = None,
                 shape: ShapeTarget | None = None) -> None:
        self.spec, self.model, self.family, self.plant, self.shape = spec, model, family, plant, shape
        self.driven = plant.driven if plant is not None else ()
        n = len(model.chambers)
        self.block = spec.block(n)
        self.k_P = self.block.k_P
        self.group = np.asarray(model.group, int)
        self.counts = np.bincount(self.group, minlength=model.n_inputs)
        self.x = np.zeros(n + 2)
        self.theta_prev: np.ndarray | None = None
        self.y_prev: float | None = None
        self.flow = 0.0
        self.supplied = self.dissipated = 0.0
        self.u_held: np.ndarray | None = None
        g = spec.gain_values
        self.gain_lag = g["gain_lag"]
        self.gain_ratio = np.ones(n)
        self.lag = g["model_lag"]
        self.r_m: float | None = None
        self.w_r = g["reference_filter"]
        self.r_f: np.ndarray | None = None
        if self.w_r > 0:  # critically damped second-order reference filter, exact under the hold
            from scipy.linalg import expm

            A = np.array([[0.0, 1.0, 0.0], [-self.w_r**2, -2 * self.w_r, self.w_r**2], [0.0, 0.0, 0.0]])
            self.Phi = expm(A * spec.period)

    def filtered(self, r: float, y: float) -> float:
        """The reference through the filter (``w_r = 0``: unfiltered), which starts at rest at
        the tip's first measurement ``y``."""
        if self.w_r <= 0:
            return r
        if self.r_f is None:
            self.r_f = np.array([y, 0.0])
        out = float(self.r_f[0])
        self.r_f = (self.Phi @ np.array([self.r_f[0], self.r_f[1], r]))[:2]
        return out

    def update(self, t: float, xt: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
        return self.command(t, *self.plant.measure(xt))

    def command(self, t: float, theta: np.ndarray, l_p: np.ndarray, i_L: np.ndarray, V_meas: np.ndarray,
                y: float) -> tuple[np.ndarray, dict[str, float]]:
        """The voltages to hold from ``t`` (one per driven input) and the values to record."""
        m, block, h, spec = self.model, self.block, self.spec.period, self.spec
        theta, l_p, i_L, V_meas = (np.asarray(a, float) for a in (theta, l_p, i_L, V_meas))
        if self.theta_prev is not None:
            step = block.step(self.x, theta - self.theta_prev, y - self.y_prev, self.flow, h)
            self.x, self.supplied, self.dissipated = step.x, self.supplied + step.supplied, \
                self.dissipated + step.dissipated
        self.theta_prev, self.y_prev = theta, y
        xi = self.x[-1]
        v_f = block.tip_velocity(self.x)
        fam = self.family
        if self.shape is not None:  # hold a rest shape: the target moves to it through the filter
            r = self.shape.tip
            r_f = self.filtered(1.0, 0.0)
            theta_d, tau_d = r_f * self.shape.theta, r_f * self.shape.torque
            shifted = r_v = r_f * r
        else:
            r = float(spec.reference.at(t))
            r_f = self.filtered(min(max(r, fam.y_min), fam.y_max), y)  # the target: the reachable part of r
            shifted = r_f + xi - block.k_v * v_f
            r_v = min(max(shifted, fam.tip[0]), fam.tip[-1])
            theta_d, tau_d = fam.at(r_v)
        tau = tau_d - self.k_P * (theta - theta_d) + block.damping_torque(self.x)
        pr = m.params
        V = np.sqrt(2 * np.maximum(tau, 0.0) / m.kappa(theta, l_p))
        gamma = pr.alpha * np.cos(pr.beta * theta)
        if self.gain_lag > 0 and self.u_held is not None:
            # the source gain the plant showed over the last period (V = gamma u - R i_L), relative
            # to the model's, low-pass filtered: it corrects a wrong alpha
            u_prev = self.u_held[self.group]
            ok = u_prev > 0.05 * spec.u_max
            seen = np.where(ok, (V_meas + pr.R * i_L) / np.maximum(u_prev, 1e-300) / gamma, self.gain_ratio)
            self.gain_ratio = self.gain_ratio + (seen - self.gain_ratio) * (1 - np.exp(-h / self.gain_lag))
            gamma = gamma * self.gain_ratio
        per_chamber = (V + pr.R * i_L) / gamma
        u = np.bincount(self.group, per_chamber, minlength=m.n_inputs) / self.counts
        u = np.clip(u, spec.u_min, spec.u_max)
        self.u_held = u
        if self.r_m is None:
            self.r_m = y
        e = self.r_m - y
        self.r_m += (r_f - self.r_m) * (1 - np.exp(-h / self.lag)) if self.lag > 0 else r_f - self.r_m
        if self.shape is not None:  # the tip integrator has no target: held
            held, reachable = True, self.shape.reachable
        else:
            held = (e > 0 and (np.all(u >= spec.u_max) or shifted >= fam.tip[-1])) or \
                   (e < 0 and (np.all(u <= spec.u_min) or shifted <= fam.tip[0]))
            reachable = fam.y_min - 1e-12 <= r <= fam.y_max + 1e-12
        self.flow = 0.0 if held else block.k_I * e
        rec = {"reference": r, "reference_filtered": r_f, "reference_shifted": r_v, "xi": xi,
               "tip_velocity_filtered": v_f, "H_c": block.energy(self.x),
               "E_c_supplied": self.supplied, "E_c_dissipated": self.dissipated,
               "reachable": float(reachable), "integrator_held": float(held)}
        return u, rec


class PiLaw:
    """The PI law with back-calculation anti-windup of ``fmus/tip_controller.py``, one voltage
    for every driven input."""

    def __init__(self, spec: ControllerSpec, model: ChamberModel, family: Family, plant: Plant) -> None:
        self.spec, self.plant, self.family = spec, plant, family
        self.driven = plant.driven
        g = spec.gain_values
        self.Kp, self.Ki, self.Kt = g["Kp"], g["Ki"], g["Kt"]
        self.integral = 0.0

    def update(self, t: float, xt: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
        r = float(self.spec.reference.at(t))
        e = r - float(xt[self.plant.tip])
        command = self.Kp * e + self.integral
        u = min(max(command, self.spec.u_min), self.spec.u_max)
        integral = self.integral
        self.integral += self.spec.period * (self.Ki * e + self.Kt * (u - command))
        fam = self.family
        rec = {"reference": r, "integral": integral, "H_c": 0.0, "E_c_supplied": 0.0, "E_c_dissipated": 0.0,
               "reachable": float(fam.y_min - 1e-12 <= r <= fam.y_max + 1e-12)}
        return np.full(len(self.driven), u), rec


LAWS = {"ida_pbc": IdaPbcLaw, "pi": PiLaw}
