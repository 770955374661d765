"""Closed-loop tip control of a scenario's actuator: the IDA-PBC shape controller and, for
comparison, the PI law of the shipped controller FMU, both sampled with a zero-order hold.

The IDA-PBC law (docs/control.md derives it) at each sample, per controlled chamber ``i``:

    r_v   = clip(r + xi, y(0), y(u_max))                 reference shifted by the integrator
    tau_i = tau*_i(r_v) - k_P (theta_i - theta*_i(r_v)) - k_c delta_i
    V_i   = sqrt(2 max(tau_i, 0) / kappa_i(theta_i, l_p_i))          quasi-static inversion
    u_i   = (V_i + R_i i_L_i) / gamma(theta_i)                       drift compensation

``(theta*, tau*)(r)`` is the family of equilibria of the actuator with every driven input at one
voltage (no load), solved once per run; ``kappa = dC/dtheta + eta d dC/dl_p`` turns the
capacitor voltage into chamber torque (``tau = kappa V^2/2``). Chambers sharing an input get the
mean of their voltages; each input is limited to ``[u_min, u_max]``, and the integrator stops
while the limit (or the family's end) holds it against the error (conditional integration).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, Mapping

import numpy as np

from ..blocks import ChamberElectrics
from ..blocks.chamber_geometry import coupling, passive_area
from ..blocks.controller import IdaPbcController
from ..core.errors import ParameterError, PhsBlocksError
from ..core.system import PortHamiltonianSystem
from ..simulate.closed_loop import SampledTrajectory, simulate_sampled
from ..simulate.result import Result
from ..simulate.signals import Constant, Signal
from .columns import probes, result_columns

KINDS = ("ida_pbc", "pi")
#: Default gains of each controller kind (SI units: N m/rad, N m s/rad, 1/s, 1/s; V/m, V/(m s), 1/s).
DEFAULT_GAINS: dict[str, dict[str, float]] = {
    "ida_pbc": {"k_P": 0.5, "k_D": 0.02, "velocity_filter": 50.0, "k_v": 0.04, "tip_filter": 30.0,
                "k_I": 5.0, "model_lag": 0.05, "reference_filter": 15.0, "gain_lag": 0.1},
    "pi": {"Kp": 1.0e5, "Ki": 6.0e5, "Kt": 6.0},  # fmus/tip_controller.py
}


class ControlError(PhsBlocksError):
    """The closed loop cannot be set up (no controllable chamber, a family that does not rise)."""


class ControlWarning(UserWarning):
    """The closed loop ran, but the reference left what the actuator can hold at equilibrium."""


@dataclass(frozen=True)
class ControllerSpec:
    """A scenario's ``controller`` section.

    Parameters
    ----------
    kind : {"ida_pbc", "pi"}
    reference : Signal
        Tip deflection to follow, m.
    gains : tuple of (name, value)
        Gains of the kind (missing ones take :data:`DEFAULT_GAINS`).
    period : float
        Sampling period, s.
    u_min, u_max : float
        Amplifier limits, V.
    inputs : tuple of str
        Inputs the controller drives (empty: every chamber's).
    family_points : int
        Equilibria solved for the feedforward family.
    """

    kind: str = "ida_pbc"
    reference: Signal = Constant(0.0)
    gains: tuple[tuple[str, float], ...] = ()
    period: float = 0.005
    u_min: float = 0.0
    u_max: float = 1000.0
    inputs: tuple[str, ...] = ()
    family_points: int = 17

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ControlError(f"kind must be one of {', '.join(KINDS)}, got {self.kind!r}", "controller.kind")
        unknown = [k for k, _ in self.gains if k not in DEFAULT_GAINS[self.kind]]
        if unknown:
            raise ControlError(f"{self.kind} has no gain {unknown[0]!r} (gains: {', '.join(DEFAULT_GAINS[self.kind])})",
                               f"controller.gains.{unknown[0]}")
        if not (np.isfinite(self.period) and self.period > 0):
            raise ControlError(f"the period must be positive, got {self.period!r}", "controller.period")
        if not (0.0 <= self.u_min < self.u_max < np.inf):
            raise ControlError(f"need 0 <= u_min < u_max, got [{self.u_min:g}, {self.u_max:g}] V (HASELs are "
                               "driven by one polarity)", "controller.u_max")
        if self.family_points < 3:
            raise ControlError("family_points must be at least 3", "controller.family_points")
        if self.kind == "ida_pbc":
            try:
                self.block(1)
            except ParameterError as err:
                gain = (err.path or "").rsplit(".", 1)[-1]
                raise ControlError(f"gain {gain}: {err.message}", f"controller.gains.{gain}") from None

    @property
    def gain_values(self) -> dict[str, float]:
        return {**DEFAULT_GAINS[self.kind], **dict(self.gains)}

    def block(self, n_angles: int) -> IdaPbcController:
        """The controller's port-Hamiltonian states (``ida_pbc`` only)."""
        g = self.gain_values
        return IdaPbcController(n_angles=n_angles, k_P=g["k_P"], k_D=g["k_D"], k_I=g["k_I"],
                                velocity_filter=g["velocity_filter"], k_v=g["k_v"], tip_filter=g["tip_filter"])

    def to_dict(self) -> dict[str, Any]:
        from .spec import signal_to_dict

        out: dict[str, Any] = {"kind": self.kind, "reference": signal_to_dict(self.reference),
                               "gains": dict(self.gains), "period": self.period,
                               "limits": {"u_min": self.u_min, "u_max": self.u_max}}
        if self.inputs:
            out["inputs"] = list(self.inputs)
        if self.family_points != 17:
            out["family_points"] = self.family_points
        return out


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


# -- the laws ---------------------------------------------------------------------------------
class IdaPbcLaw:
    """The IDA-PBC law of the module docstring, with the controller block's states. A fresh
    object per run; :meth:`command` is the law on measurements (as the controller FMU gets
    them), :meth:`update` the same on a plant state."""

    def __init__(self, spec: ControllerSpec, model: ChamberModel, family: Family, plant: Plant | None = None) -> None:
        self.spec, self.model, self.family, self.plant = spec, model, family, plant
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
        r = float(spec.reference.at(t))
        fam = self.family
        r_f = self.filtered(min(max(r, fam.y_min), fam.y_max), y)  # the target: the reachable part of r
        v_f = block.tip_velocity(self.x)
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
        held = (e > 0 and (np.all(u >= spec.u_max) or shifted >= fam.tip[-1])) or \
               (e < 0 and (np.all(u <= spec.u_min) or shifted <= fam.tip[0]))
        self.flow = 0.0 if held else block.k_I * e
        rec = {"reference": r, "reference_filtered": r_f, "reference_shifted": r_v, "xi": xi,
               "tip_velocity_filtered": v_f, "H_c": block.energy(self.x),
               "E_c_supplied": self.supplied, "E_c_dissipated": self.dissipated,
               "reachable": float(fam.y_min - 1e-12 <= r <= fam.y_max + 1e-12), "integrator_held": float(held)}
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


# -- running it ------------------------------------------------------------------------------
def simulate_closed_loop(scenario, controller: ControllerSpec | None = None, *, t_end: float | None = None,
                         system: PortHamiltonianSystem | None = None, family: Family | None = None,
                         model=None, delay: int = 0) -> Result:
    """Run ``scenario`` under ``controller`` (default: the scenario's ``controller`` section).

    The driven inputs' signals in ``inputs`` are replaced by the controller; the others (a
    ``tip_force``) follow their signals. Columns: the scenario's, then ``reference``, the
    controller's records (``xi``, ``H_c``, ``reachable``...) and the closed-loop audit
    ``H_closed_loop``, ``closed_loop_residual`` (J) and ``E_electric`` (J, the amplifiers').
    ``delay=1`` holds each command from the next sample on (as the FMU pair in libcosim does).
    ``model`` is the scenario the controller is designed on (default ``scenario``: a different
    one, e.g. ``scenario.with_values(K_f=2.1)``, tests robustness to model error).
    ``info["unreachable"]`` lists ``(t, reference)`` where the reference first leaves
    ``[y(u_min..), y(u_max)]``; a :class:`ControlWarning` says so too.
    """
    spec = controller or getattr(scenario, "controller", None)
    if spec is None:
        raise ControlError("the scenario has no controller section", "controller")
    system = system or scenario.build()
    model = model or scenario
    plant = plant_of(model, system, spec.inputs)
    if family is None:
        model_system = system if model is scenario else model.build()
        family = equilibrium_family(model, plant_of(model, model_system, spec.inputs), spec.u_max,
                                    spec.family_points, spec.u_min)
    law = LAWS[spec.kind](spec, plant.model, family, plant)
    t_end = scenario.simulation.t_end if t_end is None else t_end
    magnitudes = {name: spec.u_max for name in (system.input_names[i] for i in plant.driven)}
    for name, s in zip(system.input_names, scenario.input_signals(system)):
        magnitudes.setdefault(name, s.magnitude(t_end))
    traj = simulate_sampled(system, law, scenario.input_signals(system), t_end, spec.period,
                            scenario.simulation.solver(), magnitudes, delay=delay)
    columns, units = result_columns(scenario, system, traj)
    rec = traj.records
    for key, values in rec.items():
        columns[key] = values
        units[key] = {"reference": "m", "reference_filtered": "m", "reference_shifted": "m", "xi": "m", "integral": "V",
                                   "tip_velocity_filtered": "m/s"}.get(
            key, "J" if key.startswith(("H", "E")) else "1")
    H_cl = traj.H + rec["H_c"]
    residual = H_cl - H_cl[0] - (traj.E_supplied + rec["E_c_supplied"] - traj.E_dissipated - rec["E_c_dissipated"])
    load = np.zeros(traj.time.size)
    if plant.tip_force is not None:
        y = traj.x[:, plant.tip]
        load[1:] = np.cumsum(traj.u[:-1, plant.tip_force] * np.diff(y))
    columns.update(H_closed_loop=H_cl, closed_loop_residual=residual, E_electric=traj.E_supplied - load)
    units.update(H_closed_loop="J", closed_loop_residual="J", E_electric="J")
    unreachable = _unreachable(traj.time, rec["reference"], rec["reachable"])
    info = dict(traj.stats, scenario=scenario.name, states=system.n_states, controller=spec.kind,
                y_max=family.y_max, y_min=family.y_min, unreachable=unreachable,
                max_closed_loop_residual=float(np.max(np.abs(residual))),
                max_energy_residual=float(np.max(np.abs(traj.energy_residual))))
    if unreachable:
        t0, r0 = unreachable[0]
        warnings.warn(
            f"reference {r0 * 1e3:.4g} mm from t = {t0:g} s is outside what the actuator holds at equilibrium "
            f"(tip {family.y_min * 1e3:.4g} to {family.y_max * 1e3:.4g} mm for {spec.u_min:g} to {spec.u_max:g} V): "
            "the controller saturates there", ControlWarning, stacklevel=2)
    return Result(traj.time, columns, units, info, *scenario._shapes(system, traj.x))


def _unreachable(time: np.ndarray, reference: np.ndarray, reachable: np.ndarray) -> list[tuple[float, float]]:
    """``(t, r)`` at the start of every stretch where the reference is unreachable."""
    bad = reachable < 0.5
    starts = np.nonzero(bad & ~np.concatenate([[False], bad[:-1]]))[0]
    return [(float(time[k]), float(reference[k])) for k in starts]


# -- the scenario file's section ------------------------------------------------------------
_KEYS = {"kind", "reference", "gains", "limits", "period", "inputs", "family_points"}


def parse_controller(r, chambers, has_beam: bool, source: str | None) -> ControllerSpec:
    """The ``controller`` section (a :class:`~phs_blocks.scenario.schema.Reader`), errors with
    the key path and line."""
    from .parse import _signal

    r.allow(_KEYS)
    if not has_beam:
        r.fail("tip control needs a beam (the low-scale model has no tip)")
    kind = r.string("kind", "ida_pbc")
    if kind not in KINDS:
        r.fail(f"unknown controller kind {kind!r} (kinds: {', '.join(KINDS)})", "kind")
    reference = _signal(r.mapping("reference", required=True), source)
    gains = []
    section = r.mapping("gains")
    if section is not None:
        known = DEFAULT_GAINS[kind]
        for key in section.data:
            if key not in known:
                section.fail(f"{kind} has no gain {key!r} (gains: {', '.join(known)})", key)
            gains.append((key, section.number(key, nonnegative=True)))
    limits = r.mapping("limits")
    u_min, u_max = 0.0, 1000.0
    if limits is not None:
        limits.allow({"u_min", "u_max"})
        u_min = limits.number("u_min", 0.0, nonnegative=True)
        u_max = limits.number("u_max", 1000.0, positive=True)
        if not u_max > u_min:
            limits.fail(f"u_max ({u_max:g} V) must exceed u_min ({u_min:g} V)", "u_max")
        limits.finish()
    period = r.number("period", 0.005, positive=True)
    inputs: tuple[str, ...] = ()
    if r.has("inputs"):
        value = r.raw("inputs")
        if not (isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value)):
            r.fail("expected a list of input names, e.g. [u_H]", "inputs")
        chamber_inputs = {c.input for c in chambers}
        for name in value:
            if name not in chamber_inputs:
                r.fail(f"input {name!r} drives no chamber (chamber inputs: {', '.join(sorted(chamber_inputs))})",
                       "inputs")
        inputs = tuple(value)
    points = r.raw("family_points", 17)
    if isinstance(points, bool) or not isinstance(points, int) or points < 3:
        r.fail(f"family_points must be an integer of at least 3, got {points!r}", "family_points")
    r.finish()
    try:
        return ControllerSpec(kind=kind, reference=reference, gains=tuple(gains), period=period, u_min=u_min,
                              u_max=u_max, inputs=inputs, family_points=points)
    except ControlError as err:
        r.fail(err.message, "gains" if "gain" in err.message else None)


# -- the law as data (what the controller FMU carries) -----------------------------------------------
def law_data(scenario, controller: ControllerSpec | None = None) -> dict[str, Any]:
    """Everything the IDA-PBC law needs, JSON-serialisable: the controller section (all gains),
    the controlled chambers, their grouping on the driven inputs, and the equilibrium family.
    :func:`law_from_data` rebuilds the law from it (without the scenario)."""
    from dataclasses import asdict

    spec = controller or scenario.controller
    if spec is None or spec.kind != "ida_pbc":
        raise ControlError("law_data needs an ida_pbc controller", "controller")
    system = scenario.build()
    plant = plant_of(scenario, system, spec.inputs)
    family = equilibrium_family(scenario, plant, spec.u_max, spec.family_points, spec.u_min)
    section = dict(spec.to_dict(), gains=spec.gain_values, family_points=spec.family_points)
    inputs = [system.input_names[i] for i in plant.driven]
    return {"controller": section, "inputs": inputs, "numbers": [i + 1 for i in plant.chambers],
            "chambers": [asdict(c) for c in plant.model.chambers], "group": list(plant.model.group),
            "family": {"u": family.u.tolist(), "tip": family.tip.tolist(), "theta": family.theta.tolist(),
                       "torque": family.torque.tolist(), "u_min": family.u_min, "u_max": family.u_max}}


def law_from_data(data: Mapping[str, Any]) -> IdaPbcLaw:
    """A fresh :class:`IdaPbcLaw` from :func:`law_data`'s mapping."""
    from ..interconnect import Chamber
    from .parse import parse_signal

    c = data["controller"]
    spec = ControllerSpec(kind=c["kind"], reference=parse_signal(c["reference"], "controller.reference"),
                          gains=tuple((k, float(v)) for k, v in c["gains"].items()), period=float(c["period"]),
                          u_min=float(c["limits"]["u_min"]), u_max=float(c["limits"]["u_max"]),
                          inputs=tuple(c.get("inputs", ())), family_points=int(c["family_points"]))
    model = ChamberModel(tuple(Chamber(**ch) for ch in data["chambers"]), tuple(int(g) for g in data["group"]),
                         len(data["inputs"]))
    f = data["family"]
    family = Family(np.array(f["u"]), np.array(f["tip"]), np.array(f["theta"]), np.array(f["torque"]),
                    float(f["u_min"]), float(f["u_max"]))
    return IdaPbcLaw(spec, model, family)
