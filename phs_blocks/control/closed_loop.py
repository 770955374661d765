"""A plant under a sampled control law, with the closed loop's energy audit (plant + controller).

:func:`run_closed_loop` designs the law of a :class:`~.spec.ControllerSpec` on a model of the
plant (its family of equilibria, or the equilibrium of a rest shape), runs the plant under it
(:func:`~.sampled.simulate_sampled`) and adds what the law recorded and the audit:
``H_closed_loop = H + H_c``, ``closed_loop_residual`` (J) and ``E_electric`` (J, the amplifiers').
A reference the actuator cannot hold at equilibrium is reported (``info["unreachable"]`` and a
:class:`~phs_blocks.core.errors.ControlWarning`), not chased.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from ..core.errors import ControlWarning
from ..simulate import SolverSettings
from ..simulate.signals import Signal
from .ida_pbc import IdaPbcLaw
from .pi import PiLaw
from .plant import Plant
from .sampled import SampledTrajectory, simulate_sampled
from .spec import ControllerSpec
from .targets import Family, ShapeReference, equilibrium_family, shape_reference

LAWS = {"ida_pbc": IdaPbcLaw, "pi": PiLaw}

#: Units of the law's records (the others: J for energies, 1 for flags).
RECORD_UNITS = {"reference": "m", "reference_filtered": "m", "reference_shifted": "m", "xi": "m", "integral": "V",
                "tip_velocity_filtered": "m/s"}


@dataclass(frozen=True)
class ClosedLoopRun:
    """A closed-loop run: the plant's trajectory at the samples, the columns the loop adds (the
    law's records, then the audit), their units, and what the run reports (``info``)."""

    trajectory: SampledTrajectory
    family: Family | None
    shape: ShapeReference | None
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)


def run_closed_loop(
    spec: ControllerSpec,
    plant: Plant,
    signals: Sequence[Signal],
    t_end: float,
    settings: SolverSettings,
    *,
    design: Plant | None = None,
    family: Family | None = None,
    delay: int = 0,
    x0: np.ndarray | None = None,
    progress: Callable[[float], None] | None = None,
) -> ClosedLoopRun:
    """Run ``plant`` under the law of ``spec`` over ``[0, t_end]``.

    Parameters
    ----------
    spec : ControllerSpec
    plant : Plant
        The plant that runs (its ``system``).
    signals : sequence of Signal
        One per input of the plant's system; those the law drives are ignored.
    t_end : float
        s.
    settings : SolverSettings
        The plant's integration.
    design : Plant, optional
        The model the law is designed on (default ``plant``; another one tests robustness to a
        model error).
    family : Family, optional
        The family of equilibria, if already solved on ``design``.
    delay : {0, 1}
        1 holds each command from the next sample on (as an FMU pair in libcosim does).
    x0 : ndarray, optional
        The plant's initial state, momentum form (default: rest).
    progress : callable, optional
        Called with the simulated time after every sample.

    Raises
    ------
    ControlError
        If the law cannot be designed (a family that does not rise, a bad shape).
    """
    design = design or plant
    shape = None
    if spec.profiles:
        shape = shape_reference(design, spec.profiles, spec.u_min, spec.u_max)
        law = IdaPbcLaw(spec, plant.model, family, plant, shape=shape)
    else:
        if family is None:
            family = equilibrium_family(design, spec.u_max, spec.family_points, spec.u_min)
        law = LAWS[spec.kind](spec, plant.model, family, plant)
    system = plant.system
    magnitudes = {name: spec.u_max for name in (system.input_names[i] for i in plant.driven)}
    for name, s in zip(system.input_names, signals):
        magnitudes.setdefault(name, s.magnitude(t_end))
    traj = simulate_sampled(system, law, signals, t_end, spec.period, settings, magnitudes, x0=x0, delay=delay,
                            progress=progress)
    rec = traj.records
    columns = dict(rec)
    units = {key: RECORD_UNITS.get(key, "J" if key.startswith(("H", "E")) else "1") for key in rec}
    H_cl = traj.H + rec["H_c"]
    residual = H_cl - H_cl[0] - (traj.E_supplied + rec["E_c_supplied"] - traj.E_dissipated - rec["E_c_dissipated"])
    load = np.zeros(traj.time.size)
    if plant.tip_force is not None:
        y = traj.x[:, plant.tip]
        load[1:] = np.cumsum(traj.u[:-1, plant.tip_force] * np.diff(y))
    columns.update(H_closed_loop=H_cl, closed_loop_residual=residual, E_electric=traj.E_supplied - load)
    units.update(H_closed_loop="J", closed_loop_residual="J", E_electric="J")
    unreachable = _unreachable(traj.time, rec["reference"], rec["reachable"])
    info = dict(traj.stats, controller=spec.kind,
                y_max=family.y_max if family else None, y_min=family.y_min if family else None,
                unreachable=unreachable,
                max_closed_loop_residual=float(np.max(np.abs(residual))),
                max_energy_residual=float(np.max(np.abs(traj.energy_residual))))
    if shape is not None:
        info.update(shape_report(shape, [system.input_names[i] for i in plant.driven],
                                 [i + 1 for i in plant.chambers]))
        for (t, _), report in zip(spec.profiles, info["shape_profiles"]):
            if not report["reachable"]:
                warnings.warn(f"the shape profile at t = {t:g} s is not reachable ({report['why']}); the controller "
                              f"holds the nearest one it can, angles {np.round(report['angles'], 6).tolist()} rad at "
                              f"{np.round(report['voltages'], 1).tolist()} V", ControlWarning, stacklevel=3)
    elif unreachable and family is not None:
        t0, r0 = unreachable[0]
        warnings.warn(
            f"reference {r0 * 1e3:.4g} mm from t = {t0:g} s is outside what the actuator holds at equilibrium "
            f"(tip {family.y_min * 1e3:.4g} to {family.y_max * 1e3:.4g} mm for {spec.u_min:g} to {spec.u_max:g} V): "
            "the controller saturates there", ControlWarning, stacklevel=3)
    return ClosedLoopRun(traj, family, shape, columns, units, info)


def shape_report(shape: ShapeReference, inputs: Sequence[str], chambers: Sequence[int]) -> dict[str, Any]:
    """What a run holding ``shape`` reports in its ``info``: per profile (``shape_profiles``) the
    angles asked for and held (rad), the voltages held and needed (V), whether it is reachable,
    the inputs that saturate and the chambers (their numbers) that miss their angle, and why;
    the first profile's ``shape``, ``shape_voltages``, ``shape_tip`` as before."""
    profiles = []
    for t, target in zip(shape.times, shape.targets):
        saturated = [inputs[j] for j in target.saturated]
        unheld = [int(chambers[i]) for i in target.unheld]
        why = []
        if saturated:
            many = len(saturated) > 1
            why.append(f"input{'s' if many else ''} {', '.join(saturated)} need{'' if many else 's'} "
                       f"{', '.join(f'{target.needed[j]:.1f}' for j in target.saturated)} V, outside the limits")
        if unheld:
            why.append("chamber" + ("s " if len(unheld) > 1 else " ") + ", ".join(map(str, unheld))
                       + " cannot reach " + ("their" if len(unheld) > 1 else "its") + " angle")
        if not why and target.message:
            why.append(target.message)
        profiles.append({"t": float(t), "reachable": target.reachable, "wanted": target.wanted.tolist(),
                         "angles": target.theta.tolist(), "voltages": target.u.tolist(),
                         "needed": target.needed.tolist(), "saturated": saturated, "unheld_chambers": unheld,
                         "tip": target.tip, "why": "; ".join(why)})
    first = shape.targets[0]
    return {"shape": first.theta.tolist(), "shape_voltages": first.u.tolist(), "shape_tip": first.tip,
            "shape_profiles": profiles}


def _unreachable(time: np.ndarray, reference: np.ndarray, reachable: np.ndarray) -> list[tuple[float, float]]:
    """``(t, r)`` at the start of every stretch where the reference is unreachable."""
    bad = reachable < 0.5
    starts = np.nonzero(bad & ~np.concatenate([[False], bad[:-1]]))[0]
    return [(float(time[k]), float(reference[k])) for k in starts]
