"""The numbers a sweep keeps of each run: functions of a :class:`Result` and its scenario.

A worker returns these summaries, not the run (a full result pickles to about 0.5 MB). Each
metric is a function ``(scenario, result) -> float`` in SI units; ``peak`` is the sample where
``|tip_deflection|`` is largest.

What a worker does with a variant is a *runner*: a picklable callable ``scenario -> (metrics,
result or None)``; :class:`RunMetrics` simulates and summarises, :class:`StaticMetrics` solves
the variant's equilibrium instead (the static mode: characteristic curves such as tip against
voltage). :func:`evaluate` wraps any runner so that its failure becomes the variant's error.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from ..core.errors import PhsBlocksError
from ..scenario import Scenario
from ..simulate import Result
from ..core.errors import SweepError

#: Band of the settling time, a fraction of the largest excursion of the tip from rest.
SETTLING_BAND = 0.02
#: A tip that leaves the band within this last fraction of the run has not settled.
SETTLING_TAIL = 0.1


def peak_index(result: Result) -> int:
    """Sample of the largest ``|tip_deflection|``."""
    return int(np.argmax(np.abs(result["tip_deflection"])))


def tip_position(scenario: Scenario, result: Result) -> tuple[np.ndarray, np.ndarray]:
    """``(tip_x, tip_y)`` over time, m: the result's columns, or for the linear beam (which has
    none) ``tip_x = L`` and ``tip_y = tip_deflection``."""
    if "tip_x" in result and "tip_y" in result:
        return result["tip_x"], result["tip_y"]
    tip = result["tip_deflection"]
    return np.full(tip.shape, scenario.beam.length), tip


def settling_time(time: np.ndarray, signal: np.ndarray, band: float = SETTLING_BAND,
                  tail: float = SETTLING_TAIL) -> float:
    """First output time after which ``signal`` stays within ``band`` times its largest
    excursion from ``signal[0]`` of its final value. NaN when it leaves that band within the
    last ``tail`` of the run (still moving at the end: not settled); 0 for a signal that never
    moves."""
    excursion = np.max(np.abs(signal - signal[0]))
    outside = np.flatnonzero(np.abs(signal - signal[-1]) > band * excursion)
    if excursion == 0 or outside.size == 0:
        return 0.0
    settled = float(time[outside[-1] + 1])
    return settled if settled <= time[0] + (1 - tail) * (time[-1] - time[0]) else float("nan")


def tip_work(scenario: Scenario, result: Result) -> float:
    """Work (J) the tip does on its load: ``-∫ tip_force d tip_y`` (the load ``tip_force`` acts on
    the tip, along the vertical), trapezoidal in the force over the output samples: exact for a
    load that is constant between samples."""
    force = result["tip_force"] if "tip_force" in result else np.zeros(result.time.shape)
    _, y = tip_position(scenario, result)
    return float(-np.sum(0.5 * (force[1:] + force[:-1]) * np.diff(y))) + 0.0  # no -0.0 for no load


def _relative_residual(scenario: Scenario, result: Result) -> float:
    supplied = float(np.max(np.abs(result["E_supplied"])))
    return float(np.max(np.abs(result.energy_residual))) / supplied if supplied > 0 else float("nan")


#: name -> (function, unit, description, needs a tip).
METRICS: dict[str, tuple[Callable[[Scenario, Result], float], str, str, bool]] = {
    "peak_tip_deflection": (lambda s, r: float(r["tip_deflection"][peak_index(r)]), "m",
                            "tip deflection of largest magnitude (signed)", True),
    "peak_time": (lambda s, r: float(r.time[peak_index(r)]), "s", "time of the peak", True),
    "final_tip_deflection": (lambda s, r: float(r["tip_deflection"][-1]), "m", "tip deflection at t_end", True),
    "tip_x_at_peak": (lambda s, r: float(tip_position(s, r)[0][peak_index(r)]), "m",
                      "horizontal tip position from the clamp at the peak (linear beam: L)", True),
    "tip_y_at_peak": (lambda s, r: float(tip_position(s, r)[1][peak_index(r)]), "m",
                      "vertical tip position at the peak (linear beam: the deflection)", True),
    "settling_time": (lambda s, r: settling_time(r.time, r["tip_deflection"]), "s",
                      "time after which the tip stays within 2 % of its largest excursion of its final "
                      "value (empty: still outside in the last 10 % of the run)", True),
    "E_supplied": (lambda s, r: float(r["E_supplied"][-1]), "J", "energy supplied through all inputs by t_end",
                   False),
    "E_dissipated": (lambda s, r: float(r["E_dissipated"][-1]), "J", "energy dissipated by t_end", False),
    "tip_work": (tip_work, "J", "work the tip does on its load, -integral of tip_force d tip_y", True),
    "energy_residual": (lambda s, r: float(np.max(np.abs(r.energy_residual))), "J",
                        "largest |H - H(0) - (E_supplied - E_dissipated)|", False),
    "energy_residual_relative": (_relative_residual, "1", "energy_residual / max |E_supplied|", False),
    "steps": (lambda s, r: float(r.info.get("steps", np.nan)), "1", "integrator steps", False),
}

def _column(name: str) -> Callable[[Scenario, Result], float]:
    return lambda s, r: float(r[name][0])


#: The static mode's metrics, of the one-row equilibrium: name -> (function, unit, description).
STATIC_METRICS: dict[str, tuple[Callable[[Scenario, Result], float], str, str]] = {
    "tip_deflection": (_column("tip_deflection"), "m", "static tip deflection"),
    "peak_tip_deflection": (_column("tip_deflection"), "m",
                            "the static tip deflection again, so that scripts read both modes alike"),
    "tip_rotation": (_column("tip_rotation"), "rad", "static rotation of the tip"),
    "tip_x": (_column("tip_x"), "m", "horizontal tip position from the clamp"),
    "tip_y": (_column("tip_y"), "m", "vertical tip position"),
    "H": (_column("H"), "J", "energy stored at rest"),
    "newton_iterations": (lambda s, r: float(r.info.get("newton_iterations", np.nan)), "1",
                          "Newton iterations of the load continuation"),
}

#: How a static sweep holds each input: at its value of largest magnitude over the run (a
#: pulse's or step's level), or at its value at t_end (as ``Scenario.equilibrium()``).
HOLDS = ("peak", "end")

#: Written by :func:`evaluate` itself: the variant's time on its worker (build, run, metrics).
WALL_TIME = ("wall_time", "s", "time on its worker: assembly, run and metrics")


def metric_names(scenario: Scenario, metrics: Sequence[str | Callable] | None, static: bool = False
                 ) -> tuple[str, ...]:
    """The table's metric columns for ``metrics`` (None: every built-in that applies)."""
    has_tip = scenario.beam is not None
    if static and not has_tip:
        raise SweepError("the static mode solves the beam's equilibrium: the low-scale model has no beam",
                         "static")
    builtin = STATIC_METRICS if static else METRICS
    if metrics is None:
        names = [name for name, entry in builtin.items() if static or has_tip or not entry[3]]
        return (*names, WALL_TIME[0])
    if isinstance(metrics, str):
        metrics = [m.strip() for m in metrics.split(",")]
    names = []
    for m in metrics:
        name = m if isinstance(m, str) else getattr(m, "__name__", "")
        if isinstance(m, str):
            if m not in builtin and m != WALL_TIME[0]:
                mode = "static metrics" if static else "metrics"
                raise SweepError(f"unknown metric {m!r} ({mode}: {', '.join([*builtin, WALL_TIME[0]])}; or pass "
                                 "a function (scenario, result) -> float)", "metrics")
            if not static and m in METRICS and METRICS[m][3] and not has_tip:
                raise SweepError(f"{m!r} needs a tip: the low-scale model has none", "metrics")
        elif not callable(m) or not name.isidentifier():
            raise SweepError(f"a metric is a built-in name or a named function (scenario, result) -> float, "
                             f"got {m!r}", "metrics")
        if name in names:
            raise SweepError(f"metric {name!r} is given twice", "metrics")
        names.append(name)
    return tuple(names)


@dataclass(frozen=True)
class Outcome:
    """What a worker sends back for one variant: its metrics, or the error that stopped it."""

    metrics: dict[str, float]
    error: str = ""
    result: Result | None = None


@dataclass(frozen=True)
class RunMetrics:
    """Simulate a variant and summarise the run (the sweep's dynamic mode).

    Parameters
    ----------
    metrics : tuple
        Built-in metric names (:data:`METRICS`, ``"wall_time"``) or functions
        ``(scenario, result) -> float``, named by their ``__name__``.
    keep_result : bool
        Also send the whole :class:`Result` back (to save the runs).
    """

    metrics: tuple[str | Callable[[Scenario, Result], float], ...]
    keep_result: bool = False

    def __call__(self, scenario: Scenario) -> tuple[dict[str, float], Result | None]:
        result = scenario.simulate()
        broken = [name for name in result.names if not np.all(np.isfinite(result[name]))]
        if broken:
            raise SweepError(f"the run gave non-finite values ({', '.join(broken[:4])})")
        out: dict[str, float] = {}
        for m in self.metrics:
            if m == WALL_TIME[0]:
                continue
            name, function = (m, METRICS[m][0]) if isinstance(m, str) else (m.__name__, m)
            out[name] = float(function(scenario, result))
        return out, result if self.keep_result else None


@dataclass(frozen=True)
class StaticMetrics:
    """Solve a variant's equilibrium and summarise it (the sweep's static mode).

    Parameters
    ----------
    metrics : tuple
        Names of :data:`STATIC_METRICS` (``"wall_time"``) or functions
        ``(scenario, result) -> float`` of the one-row equilibrium result.
    hold : {"peak", "end"}
        Each input held at its value of largest magnitude over ``[0, t_end]`` (a pulse's or
        step's level: the characteristic curve against ``inputs.u_H.amplitude``), or at its value
        at ``t_end`` (as :meth:`Scenario.equilibrium` by default).
    keep_result : bool
        Also send the one-row :class:`Result` back.
    """

    metrics: tuple[str | Callable[[Scenario, Result], float], ...]
    hold: str = "peak"
    keep_result: bool = False

    def __call__(self, scenario: Scenario) -> tuple[dict[str, float], Result | None]:
        system = scenario.build()
        inputs = None
        if self.hold == "peak":
            t_end = scenario.simulation.t_end
            inputs = {name: signal.peak(t_end) for name, signal in zip(system.input_names,
                                                                      scenario.input_signals(system))}
        result = scenario.equilibrium(inputs, system=system)
        out: dict[str, float] = {}
        for m in self.metrics:
            if m == WALL_TIME[0]:
                continue
            name, function = (m, STATIC_METRICS[m][0]) if isinstance(m, str) else (m.__name__, m)
            out[name] = float(function(scenario, result))
        return out, result if self.keep_result else None


def evaluate(runner: Callable[[Scenario], tuple[dict[str, float], Result | None]], scenario: Scenario) -> Outcome:
    """Run one variant on a worker; any error becomes the variant's error, never the sweep's."""
    start = time.perf_counter()
    try:
        with np.errstate(all="ignore"):
            values, result = runner(scenario)
    except Exception as err:  # noqa: BLE001 - a failed variant is recorded, whatever failed
        return Outcome({WALL_TIME[0]: time.perf_counter() - start}, describe_error(err))
    values[WALL_TIME[0]] = time.perf_counter() - start
    return Outcome(values, "", result)


def describe_error(err: BaseException) -> str:
    """One line: a package error as it reads, anything else with its type."""
    text = str(err).strip().splitlines()[0] if str(err).strip() else ""
    if isinstance(err, PhsBlocksError):
        return text
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def metric_units(names: Sequence[str], static: bool = False) -> dict[str, dict[str, Any]]:
    """``{name: {unit, description}}`` of the built-in metrics among ``names``."""
    out = {}
    builtin = {**METRICS, **STATIC_METRICS} if static else {**STATIC_METRICS, **METRICS}
    for name in names:
        if name in builtin:
            out[name] = {"unit": builtin[name][1], "description": builtin[name][2]}
        elif name == WALL_TIME[0]:
            out[name] = {"unit": WALL_TIME[1], "description": WALL_TIME[2]}
        else:
            out[name] = {"unit": "", "description": "user metric"}
    return out
