"""Closed-loop tip control of a scenario's actuator: the ``controller`` section
(:class:`ControllerSpec`), the sampled closed loop (:func:`simulate_closed_loop`), and the law as
data for the controller FMU (:func:`law_data`, :func:`law_from_data`). The laws themselves, the
IDA-PBC shape controller and the PI law of the shipped controller FMU, are in
:mod:`phs_blocks.scenario.control_law`; docs/control.md derives them.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..blocks.controller import IdaPbcController
from ..core.errors import ControlWarning, ParameterError
from ..core.system import PortHamiltonianSystem
from ..simulate.closed_loop import simulate_sampled
from ..simulate.result import Result
from ..simulate.signals import Constant, Signal
from .columns import result_columns
from .control_law import (LAWS, ChamberModel, ControlError, Family, IdaPbcLaw, PiLaw, Plant,  # noqa: F401
                          ShapeTarget, equilibrium_family, plant_of, shape_target)

KINDS = ("ida_pbc", "pi")
#: Default gains of each controller kind (SI units: N m/rad, N m s/rad, 1/s, 1/s; V/m, V/(m s), 1/s).
DEFAULT_GAINS: dict[str, dict[str, float]] = {
    "ida_pbc": {"k_P": 0.5, "k_D": 0.02, "velocity_filter": 50.0, "k_v": 0.04, "tip_filter": 30.0,
                "k_I": 5.0, "model_lag": 0.05, "reference_filter": 15.0, "gain_lag": 0.1},
    "pi": {"Kp": 1.0e5, "Ki": 6.0e5, "Kt": 6.0},  # fmus/tip_controller.py
}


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
    shape : tuple of float
        A rest shape to hold instead of a tip reference: one angle per controlled chamber, rad
        (``ida_pbc`` with one input per chamber; ``reference`` is then unused).
    """

    kind: str = "ida_pbc"
    reference: Signal = Constant(0.0)
    gains: tuple[tuple[str, float], ...] = ()
    period: float = 0.005
    u_min: float = 0.0
    u_max: float = 1000.0
    inputs: tuple[str, ...] = ()
    family_points: int = 17
    shape: tuple[float, ...] = ()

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
        if self.shape and (self.kind != "ida_pbc" or not all(np.isfinite(self.shape))):
            raise ControlError("a shape is a list of finite angles (rad) for the ida_pbc controller", "controller.shape")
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
        if self.shape:
            out["shape"] = list(self.shape)
            del out["reference"]
        return out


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
    model_system = system if model is scenario else model.build()
    shape = None
    if spec.shape:
        shape = shape_target(plant_of(model, model_system, spec.inputs), spec.shape, spec.u_min, spec.u_max)
        law = IdaPbcLaw(spec, plant.model, family, plant, shape=shape)
    else:
        if family is None:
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
                y_max=family.y_max if family else None, y_min=family.y_min if family else None,
                unreachable=unreachable,
                max_closed_loop_residual=float(np.max(np.abs(residual))),
                max_energy_residual=float(np.max(np.abs(traj.energy_residual))))
    if shape is not None:
        info.update(shape=shape.theta.tolist(), shape_voltages=shape.u.tolist(), shape_tip=shape.tip)
        if not shape.reachable:
            warnings.warn(f"the shape {[round(float(a), 6) for a in spec.shape]} rad needs voltages outside [{spec.u_min:g}, {spec.u_max:g}] V "
                          f"({shape.message}); the controller holds the nearest shape it can, "
                          f"{np.round(shape.theta, 6).tolist()} rad", ControlWarning, stacklevel=2)
    elif unreachable:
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
_KEYS = {"kind", "reference", "gains", "limits", "period", "inputs", "family_points", "shape"}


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
    shape: tuple[float, ...] = ()
    if r.has("shape"):
        if r.has("reference"):
            r.fail("give a tip 'reference' or a 'shape', not both", "shape")
        if kind != "ida_pbc":
            r.fail("a shape is held by the ida_pbc controller only", "shape")
        shape = r.numbers("shape")
        if not shape:
            r.fail("expected one angle (rad) per controlled chamber", "shape")
        reference = Constant(0.0)
    else:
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
    if shape:
        controlled = [c for c in chambers if not inputs or c.input in inputs]
        if len(shape) != len(controlled):
            r.fail(f"{len(shape)} angles for {len(controlled)} controlled chambers", "shape")
        if len({c.input for c in controlled}) != len(controlled):
            r.fail("a shape needs one input per controlled chamber (chambers sharing a voltage hold only the "
                   "shapes of the tip family: give a tip 'reference')", "shape")
    points = r.raw("family_points", 17)
    if isinstance(points, bool) or not isinstance(points, int) or points < 3:
        r.fail(f"family_points must be an integer of at least 3, got {points!r}", "family_points")
    r.finish()
    try:
        return ControllerSpec(kind=kind, reference=reference, gains=tuple(gains), period=period, u_min=u_min,
                              u_max=u_max, inputs=inputs, family_points=points, shape=shape)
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
    if spec.shape:
        raise ControlError("the controller FMU follows a tip reference; shape control runs in process", "controller")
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
