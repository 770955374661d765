"""``pb.simulate``: run any model (an interconnection, an assembled system or a scenario).

Inputs are given by name as the scenario format's signal mappings (``{"kind": "pulse",
"amplitude": 1000, "t_on": 0.5, "t_off": 2}``), :class:`~phs_blocks.simulate.Signal` objects or
plain numbers (constants); an input left out is zero. Settings are the ``simulation`` keys of a
scenario (``output_interval``, ``rtol``, ``stages``, ``max_step``, ...), validated the same way,
plus ``x0`` and ``progress``.

The result is a :class:`~phs_blocks.simulate.Result`. For an interconnection or a system its
columns are every state by its global name in the momentum form (``beam.v[12]``,
``beam.p_v[12]``, ``spring.delta``), the conjugate output ``y_<input>`` of every input, ``H``,
``E_supplied``, ``E_dissipated`` and the inputs; for a scenario, the scenario's columns
(``tip_deflection``, ``theta_<i>``, ...).
"""

from __future__ import annotations

import math
import numbers
from typing import Any, Mapping

import numpy as np

from ..core.errors import PhsBlocksError
from ..core.system import PortHamiltonianSystem
from ..interconnect import Interconnection
from ..simulate import Result, SolverSettings, simulate_system
from ..simulate.signals import Constant, Signal
from . import simulation
from .parse import parse_simulation
from .schema import suggest
from .sections import SimulationSpec
from .signal_section import parse_signal
from .spec import Scenario

#: Output instants of a run without ``output_interval``: ``t_end / DEFAULT_OUTPUTS`` apart.
DEFAULT_OUTPUTS = 1000

#: Settings that are not keys of a scenario's ``simulation`` section.
_RUN_SETTINGS = ("x0", "progress")


def simulate(
    model: Interconnection | PortHamiltonianSystem | Scenario,
    inputs: Mapping[str, Any] | None = None,
    t_end: float | None = None,
    **settings: Any,
) -> Result:
    """Simulate ``model`` under ``inputs`` over ``[0, t_end]`` with the energy audit.

    Parameters
    ----------
    model : Interconnection, PortHamiltonianSystem or Scenario
        An interconnection is assembled first. A scenario runs with its own inputs and
        settings, those given here replacing them.
    inputs : mapping, optional
        ``{input name: signal}``; a signal is a mapping of the scenario format, a
        :class:`~phs_blocks.simulate.Signal` or a number. Inputs left out are zero (for a
        scenario: its own signals).
    t_end : float
        End time in s (a scenario's own by default).
    **settings
        ``output_interval`` (s, default ``t_end / 1000``), ``rtol``, ``stages``, ``max_step``,
        ``method`` (``"radau"`` or ``"discrete_gradient"``) and the other keys of a scenario's
        ``simulation`` section; ``x0`` (initial state, momentum form, default the rest state);
        ``progress`` (called with the simulated time after every step).

    Returns
    -------
    Result
        Columns: every state by name, ``y_<input>`` for every input, ``H``, ``E_supplied``,
        ``E_dissipated``, the inputs (for a scenario: the scenario's columns).

    Raises
    ------
    PhsBlocksError
        For an unknown input or setting, a signal or a setting out of range (naming it).
    """
    if inputs is not None and not isinstance(inputs, Mapping):
        raise PhsBlocksError(f"expected a mapping {{input name: signal}}, got {type(inputs).__name__} "
                             f"({inputs!r})"[:120], "inputs")
    run = {k: settings.pop(k) for k in _RUN_SETTINGS if k in settings}
    if isinstance(model, Scenario):
        return _run_scenario(model, inputs or {}, t_end, settings, run)
    if isinstance(model, Interconnection):
        model = model.assemble()
    if not isinstance(model, PortHamiltonianSystem):
        raise PhsBlocksError(f"expected an Interconnection, an assembled system or a Scenario, got "
                             f"{type(model).__name__}", "model")
    system = model
    if t_end is None:
        raise PhsBlocksError("give the end time t_end (s)", "t_end")
    spec = _settings(settings, t_end, None)
    signals = _signals(inputs or {}, system.input_names, {})
    x0 = None if run.get("x0") is None else system.state_vector(run["x0"], "x0")
    solver = spec.solver()
    traj = simulate_system(system, [signals[n] for n in system.input_names], spec.t_end, spec.output_interval,
                           solver, x0=x0, progress=run.get("progress"))
    columns: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    x = system.from_descriptor(traj.x)
    for i, (name, unit) in enumerate(zip(system.state_names, system.state_units)):
        columns[name], units[name] = x[:, i], unit
    for j, (name, unit) in enumerate(zip(system.input_names, system.output_units)):
        columns[f"y_{name}"], units[f"y_{name}"] = traj.y[:, j], unit
    for name, values in (("H", traj.H), ("E_supplied", traj.E_supplied), ("E_dissipated", traj.E_dissipated)):
        columns[name], units[name] = values, "J"
    for j, (name, unit) in enumerate(zip(system.input_names, system.input_units)):
        if name in columns:
            raise PhsBlocksError(f"input {name!r} has the name of a result column; rename the input", name)
        columns[name], units[name] = traj.u[:, j], unit
    info = dict(traj.stats, states=system.n_states)
    return Result(traj.time, columns, units, info)


def _settings(settings: Mapping[str, Any], t_end: Any, base: Mapping[str, Any] | None) -> SimulationSpec:
    """The simulation spec from keyword settings over ``base`` (a scenario's section)."""
    data = dict(base or {})
    if t_end is not None:
        data["t_end"] = t_end
        if "output_interval" not in settings and base is None:
            if isinstance(t_end, numbers.Real) and math.isfinite(t_end) and float(t_end) > 0:
                data["output_interval"] = float(t_end) / DEFAULT_OUTPUTS
    data.update(settings)
    return parse_simulation(data)


def _signals(inputs: Mapping[str, Any], names: list[str], defaults: Mapping[str, Signal]) -> dict[str, Signal]:
    out = {name: defaults.get(name, Constant(0.0)) for name in names}
    for name, value in inputs.items():
        if name not in out:
            hint = suggest(str(name), names)
            extra = f"; did you mean {hint!r}?" if hint else ""
            raise PhsBlocksError(f"the model has no input {name!r}{extra} (inputs: {', '.join(names) or 'none'})",
                                 f"inputs.{name}")
        out[name] = to_signal(value, f"inputs.{name}")
    return out


def to_signal(value: Any, path: str) -> Signal:
    """``value`` as a signal: a :class:`~phs_blocks.simulate.Signal`, a signal mapping of the
    scenario format or a finite number (a constant); errors name ``path``."""
    if isinstance(value, Signal):
        return value
    if isinstance(value, Mapping):
        return parse_signal(value, path)
    if isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_)):
        if isinstance(value, numbers.Integral) and abs(int(value)) > 1e308:
            raise PhsBlocksError(f"a {len(str(abs(int(value))))}-digit integer is beyond the range of a double",
                                 path)
        if not math.isfinite(value):
            raise PhsBlocksError(f"expected a finite number, got {value}", path)
        return Constant(float(value))
    raise PhsBlocksError(f"expected a signal mapping ({{kind: ...}}), a Signal or a number, got "
                         f"{type(value).__name__}", path)


def _run_scenario(sc: Scenario, inputs: Mapping[str, Any], t_end: Any, settings: Mapping[str, Any],
                  run: Mapping[str, Any]) -> Result:
    system = sc.build()
    signals = _signals(inputs, system.input_names, sc.signals)
    spec = _settings(settings, t_end, sc.to_dict()["simulation"])
    used = tuple((name, s) for name, s in signals.items() if name in sc.signals or name in inputs)
    changed = sc.replace(inputs=used, simulation=spec)
    x0 = None if run.get("x0") is None else system.state_vector(run["x0"], "x0")
    solver: SolverSettings = spec.solver()
    return simulation.simulate(changed, run.get("progress"), system, settings=solver, x0=x0)
