"""What an FMU of a scenario does, for FMI 2.0 (:mod:`.slave`, pythonfmu) and FMI 3.0
(:mod:`.slave3`, pythonfmu3) alike; this module imports neither.

One :class:`ScenarioModel` instance is one FMU instance. It keeps a
:class:`~phs_blocks.simulate.Stepper` across ``fmi2DoStep`` calls (the integrator runs on,
restarting only when an input changes), reads outputs from the state at each communication
point (outputs that need the efforts, ``V_i``, ``i_L_i``, ``H``, ``y_*``, are evaluated only
when asked for), and captures its whole state for ``fmi2GetFMUstate`` / serialisation.

The FMU's binary is phs_blocks' own (``native/fmi2_python.c`` and its bridge), or pythonfmu's
when no C compiler was at hand. pythonfmu's turns any Python exception into ``fmi2Fatal`` and
frees the instance's Python objects, after which the next call crashes the host, and it ignores
what a call other than ``do_step`` returns. So nothing here raises into the binary: every
problem is logged with status ``fmi2Error``; phs_blocks' binary returns that status from the
call that logged it (``fmi2SetReal`` of a refused value returns ``fmi2Error``), and under both
binaries the problem also makes ``fmi2DoStep`` return ``fmi2Discard``:

* an invalid parameter value is refused when it is set (the old value stays), logged, and makes
  ``fmi2DoStep`` return ``fmi2Discard`` until a valid value is set (before initialisation) or
  the instance is reset;
* a scenario the parameters make invalid fails initialisation (logged; steps are discarded);
* a non-finite input is refused when set (``fmi2Error``) and discards the steps while it is
  held (nothing is integrated; the step may be retried with a finite input);
* a failing integrator step discards the step and the instance until ``fmi2SetFMUstate`` or
  ``fmi2Reset``, as FMI 2.0 prescribes after ``fmi2Discard``.

An input that moved by less than :data:`INPUT_TOL` (relative) keeps its held value, so that a
master's rounding noise does not restart the integrator.

With the Boolean parameter ``use_scenario_inputs`` (default true) an input the master never
sets follows the scenario's own signal (jumps of piecewise-constant signals are applied inside
a communication step, at their time; other signals are held over each step from its start);
the first ``fmi2SetReal`` of an input hands it to the master for good (until ``fmi2Reset``).
"""

from __future__ import annotations

import importlib
import math
import pickle
import pkgutil
import traceback
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from .._version import __version__
from ..core.errors import PhsBlocksError
from ..scenario import Scenario
from ..core.engine_model import python_groups
from ..simulate import Stepper, StepperState
from ..simulate.signals import Constant
from ..simulate.tolerances import tolerance_scales
from .assembly import load_model
from .interface import PIECEWISE_CONSTANT, apply_parameters, fmu_interface
from .variables import STATE_SOURCES, Interface, check_value, input_magnitudes

#: The scenario file inside the FMU's resources folder.
SCENARIO_FILE = "scenario.yaml"
#: Up to this many variables, fmi2GetReal computes the state outputs it is asked for alone.
FEW_OUTPUTS = 4

#: Relative mismatch between the master's time and the FMU's accepted in ``fmi2DoStep``.
TIME_TOL = 1e-9

#: Input changes smaller than this (relative) keep the held value and the running integrator:
#: masters that interpolate a constant input table produce such rounding noise (fmpy gives
#: 999.9999999999999 for 1000), and each change would restart the integrator.
INPUT_TOL = 1e-12

#: The Boolean parameter that lets unset inputs follow the scenario's signals.
USE_SCENARIO_INPUTS = "use_scenario_inputs"

#: The energy audit is checked every this many communication steps (and warned about once).
AUDIT_EVERY = 256

def _import_package() -> None:
    """Import every module of this package now.

    A host may delete the folder an FMU was extracted to while another FMU built from the same
    code (same package name, so the same modules) still runs; a module first imported after that
    would not be found.
    """
    package = importlib.import_module(__name__.rsplit(".", 2)[0])
    for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
        try:
            importlib.import_module(info.name)
        except ImportError:  # in a checkout (not an FMU): parts the FMU does not ship may
            pass  # need packages the FMU's host lacks


_import_package()

@dataclass(frozen=True)
class Snapshot:
    """Everything an instance needs to continue: the FMU state of ``fmi2GetFMUstate``."""

    identifier: str
    phase: str
    values: np.ndarray
    issues: dict
    failure: str | None
    scenario: Scenario | None
    settings: tuple
    stepper: StepperState | None
    set_by_master: tuple = ()
    use_scenario_inputs: bool = True


#: The FMI calls messages name, per FMI version (FMI 3.0 reads and sets reals as Float64).
FMI2_CALLS = {"DoStep": "fmi2DoStep", "GetReal": "fmi2GetReal", "SetReal": "fmi2SetReal",
              "ExitInitializationMode": "fmi2ExitInitializationMode", "SetFMUstate": "fmi2SetFMUstate",
              "SetupExperiment": "fmi2SetupExperiment"}
FMI3_CALLS = {"DoStep": "fmi3DoStep", "GetReal": "fmi3GetFloat64", "SetReal": "fmi3SetFloat64",
              "ExitInitializationMode": "fmi3ExitInitializationMode", "SetFMUstate": "fmi3SetFMUState",
              "SetupExperiment": "fmi3EnterInitializationMode"}


class ScenarioModel:
    """FMU slave of the scenario in ``resources/scenario.yaml``, mixed with a pythonfmu(3) slave
    class by :mod:`.slave` / :mod:`.slave3`, which set :attr:`_fmi`; subclassed per FMU by the
    generated slave module, whose class name is the model identifier."""

    #: The FMI flavour's classes: Causality, Variability, Initial, Status, Real, Boolean,
    #: DefaultExperiment (pythonfmu's or pythonfmu3's).
    _fmi: Any = None

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._base = load_model(Path(self.resources))  # a scenario, or an interconnection (.assembly)
        self._base_system = self._base.build()
        self.interface: Interface = fmu_interface(self._base, self._base_system)
        sc = self._base
        self.author = "phs_blocks"
        self.version = __version__
        what = ("Port-Hamiltonian HASEL actuator, scenario" if isinstance(sc, Scenario)
                else "Port-Hamiltonian interconnection")
        self.description = f"{what} '{sc.name}'" + (
            f": {sc.description}" if getattr(sc, "description", "") else "")
        self.default_experiment = self._fmi.DefaultExperiment(start_time=0.0, stop_time=sc.simulation.t_end,
                                                    step_size=sc.simulation.output_interval,
                                                    tolerance=sc.simulation.rtol)
        variables = self._variables = self.interface.variables
        self._values = np.array([v.start if v.start is not None else 0.0 for v in variables], float)
        self._by_name = {v.name: vr for vr, v in enumerate(variables)}
        self._kind = [v.causality for v in variables]
        n_in = len(self.interface.inputs)
        self._n_inputs = n_in
        outputs = self.interface.outputs
        self._state_out = [(n_in + k, o) for k, o in enumerate(outputs) if o.source in STATE_SOURCES]
        self._effort_out = [(n_in + k, o) for k, o in enumerate(outputs) if o.source not in STATE_SOURCES]
        effort_vrs = {vr for vr, _ in self._effort_out}
        self._needs_effort = [vr in effort_vrs for vr in range(len(variables))]
        self._x_vrs = np.array([vr for vr, o in self._state_out if o.source == "x"], int)
        self._x_idx = np.array([o.index for _, o in self._state_out if o.source == "x"], int)
        linear = [(vr, o) for vr, o in self._state_out if o.source == "linear"]
        self._lin_vrs = np.array([vr for vr, _ in linear], int)
        self._lin_offset = np.array([o.offset for _, o in linear], float)
        self._lin_map = np.zeros((len(linear), self._base_system.n_states))
        for k, (_, o) in enumerate(linear):
            self._lin_map[k, list(o.index)] = o.coefficients
        n = self._base_system.n_states  # E_supplied and E_dissipated follow the state in the stepper's
        self._energy_vrs = [(vr, n if o.source == "E_supplied" else n + 1)
                            for vr, o in self._state_out if o.source not in ("x", "linear")]
        # vr -> (None, position in the stepper's state) or (offset, indices, coefficients)
        self._state_rules: dict[int, tuple] = {int(vr): (None, int(k)) for vr, k in zip(self._x_vrs, self._x_idx)}
        self._state_rules.update({vr: (None, k) for vr, k in self._energy_vrs})
        self._state_rules.update({vr: (float(o.offset), np.array(o.index, int), np.array(o.coefficients, float))
                                  for vr, o in linear})
        for vr, v in enumerate(variables):
            self.register_variable(self._variable(vr, v), nested=False)
        self._use_vr = len(variables)
        self._use_scenario_inputs = True
        fmi = self._fmi
        self.register_variable(fmi.Boolean(
            USE_SCENARIO_INPUTS, causality=fmi.Causality.parameter, variability=fmi.Variability.fixed,
            initial=fmi.Initial.exact, start=True, description="inputs the master never sets follow the scenario's signals "
            "(false: they stay at their start value, 0)", getter=lambda: self._use_scenario_inputs,
            setter=lambda value: self.set_boolean([self._use_vr], [value])), nested=False)
        self._signals = [sc.signals.get(v.name, Constant(0.0)) for v in self.interface.inputs]
        self._set_by_master = [False] * n_in
        self._phase = "instantiated"
        self._issues: dict[str, str] = {}
        self._failure: str | None = None
        self._engine_said = False
        self._jump_cache: tuple | None = None
        self._followers_cache: tuple | None = None
        self._start_time, self._stop_time, self._tolerance = 0.0, None, None
        self._scenario: Scenario | None = None
        self._settings: tuple = ()
        self._stepper: Stepper | None = None
        self._audit: list = [0, 0.0, 0.0, False]
        self._held = [0.0] * n_in
        self._outputs_stale = self._efforts_stale = True

    def _variable(self, vr: int, v) -> Any:
        fmi = self._fmi
        kwargs: dict[str, Any] = {"causality": getattr(fmi.Causality, v.causality), "description": v.description,
                                  **self._real_kwargs(v)}
        if v.causality == "output":
            kwargs.update(variability=fmi.Variability.continuous, initial=fmi.Initial.calculated)
        elif v.causality == "parameter":
            kwargs.update(variability=fmi.Variability.fixed, initial=fmi.Initial.exact)
        else:
            kwargs.update(variability=fmi.Variability.continuous)
        return fmi.Real(v.name, getter=lambda: self._values[vr], setter=lambda value: self.set_real([vr], [value]),
                        **kwargs)

    def _real_kwargs(self, v) -> dict[str, Any]:
        """Extra keywords of a Real variable (FMI 3.0: its unit)."""
        return {}

    # -- logging ---------------------------------------------------------------------------
    def _error(self, message: str) -> None:
        self.log(message, self._fmi.Status.error)

    def _call(self, name: str) -> str:
        """The FMI function ``name`` is in this FMU's FMI version (``fmi3DoStep``)."""
        calls = getattr(self._fmi, "calls", FMI2_CALLS)
        return calls.get(name, f"fmi2{name}")

    def _known(self, vr: int) -> str | None:
        """Why ``vr`` is not a value reference of this FMU's real variables, or None."""
        n = len(self._variables)
        if isinstance(vr, bool) or not 0 <= vr < n:
            return f"value reference {vr} is not a variable of this FMU (real variables: 0 .. {n - 1})"
        return None

    # -- FMI calls -------------------------------------------------------------------------
    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        self._start_time = float(start_time)
        self._stop_time = stop_time
        self._tolerance = tolerance

    def enter_initialization_mode(self) -> None:
        if self._phase == "instantiated":
            self._phase = "initialization"

    def exit_initialization_mode(self) -> None:
        try:
            self._initialize()
        except PhsBlocksError as err:
            self._fail(f"cannot initialise: {err}")
        except Exception as err:  # noqa: BLE001  (never into pythonfmu: it would be fatal)
            self._fail(f"cannot initialise: {type(err).__name__}: {err}\n{traceback.format_exc(limit=4)}")

    def _initialize(self) -> None:
        self._phase = "stepping"
        self._apply_scenario_inputs(self._start_time)
        if self._issues:
            self._fail("cannot initialise: " + "; ".join(self._issues.values()))
            return
        values = {v.name: self._values[vr] for vr, v in enumerate(self._variables)
                  if v.causality == "parameter"}
        scenario = apply_parameters(self._base, self.interface, values)
        rtol = self._base.simulation.rtol
        if self._tolerance is not None:
            if 1e-13 <= self._tolerance < 1:
                rtol = float(self._tolerance)
            else:
                self.log(f"tolerance {self._tolerance!r} from {self._call('SetupExperiment')} is outside [1e-13, 1): "
                         f"using the scenario's rtol {rtol:g}", self._fmi.Status.warning)
        settings = (rtol, tuple(sorted(input_magnitudes(self.interface, values).items())))
        self._stepper = self._new_stepper(scenario, settings)
        self._audit = [0, self._stepper.observe()[1], 0.0, False]  # steps, H(0), scale, said
        self._held = self._stepper.inputs.tolist()
        self._scenario, self._settings = scenario, settings
        self._apply_scenario_inputs(self._start_time)
        self._outputs_stale = self._efforts_stale = True

    def _new_stepper(self, scenario: Scenario, settings: tuple) -> Stepper:
        rtol, magnitudes = settings
        system = self._base_system if scenario == self._base else scenario.build()
        solver = replace(scenario.simulation, rtol=rtol).solver()
        python = python_groups(system.plan)
        if python and not self._engine_said:  # once per instance
            self._engine_said = True
            self.log(f"block class(es) {', '.join(python)} run through Python callbacks (slower than a compiled "
                     "kernel)", self._fmi.Status.ok)
        # the in-process run's tolerances: its signals' magnitudes, a voltage's from <input>_nominal
        t_end = scenario.simulation.t_end
        magnitudes = dict(magnitudes)
        signals = [Constant(magnitudes[name]) if name in magnitudes else signal
                   for name, signal in zip(system.input_names, self._signals)]
        atol = solver.atol_factor * solver.rtol * tolerance_scales(system, signals, t_end)
        stepper = Stepper(system, solver, atol=atol, t0=self._start_time)
        stepper.follow(self._signals, self._follow_mask(), self._horizon())
        return stepper

    def _horizon(self) -> float:
        """Where the followed signals' segments end: the experiment's stop time, else t_end."""
        stop = self._stop_time
        if stop is not None and math.isfinite(stop) and stop > self._start_time:
            return float(stop)
        return float(self._base.simulation.t_end)

    def _follow_mask(self) -> list[bool]:
        following = set(self._following())
        return [k in following for k in range(self._n_inputs)]

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            return self._step(current_time, step_size)
        except Exception as err:  # noqa: BLE001
            self._fail(f"step from t = {current_time:.9g} s over {step_size:.9g} s failed: "
                       f"{type(err).__name__}: {err}; restore a saved FMU state or reset to go on")
            return False

    def _step(self, current_time: float, step_size: float) -> bool:
        if self._issues or self._failure or self._phase != "stepping":
            self._error(self._not_ready())
            return False
        stepper = self._stepper
        t0 = stepper.t
        if abs(current_time - t0) > TIME_TOL * max(1.0, abs(t0)):
            self._error(f"{self._call('DoStep')} at t = {current_time:.12g} s, but the FMU is at t = {t0:.12g} s")
            return False
        if not math.isfinite(step_size):
            self._error(f"communication step size {step_size!r} is not finite: step discarded")
            return False
        if not step_size >= 0:
            self._error(f"communication step size {step_size!r} must not be negative")
            return False
        t_end = t0 + step_size
        following = self._following()
        values, n_in = self._values, self._n_inputs
        u = values[:n_in].tolist()  # plain floats: a few inputs, every step
        for k in following:  # the stepper evaluates these as the scenario's signals
            u[k] = self._held[k]
        if not all(map(math.isfinite, u)):
            bad = ", ".join(f"{v.name} = {x!r}" for v, x in zip(self.interface.inputs, u) if not math.isfinite(x))
            self._error(f"input {bad} is not finite: step from t = {current_time:.9g} s discarded")
            return False
        if u != self._held:
            self._hold(u)
        stepper.advance(t_end)
        if following:  # their values at the new time (at a jump's, when the time snapped to one)
            now = stepper.inputs
            for k in following:
                values[k] = now[k]
        self._outputs_stale = self._efforts_stale = True  # computed when read
        audit = self._audit
        audit[0] += 1
        if audit[0] % AUDIT_EVERY == 0 and not audit[3]:
            self._check_audit()
        return True

    def _check_audit(self) -> None:
        """Log a warning (once per instance) when the energy balance no longer closes to within
        AUDIT_FACTOR x rtol of max(|E_supplied|, H)."""
        from ..simulate.run import AUDIT_FACTOR

        audit, stepper = self._audit, self._stepper
        H = stepper.observe()[1]
        supplied = stepper.E_supplied
        audit[2] = max(audit[2], abs(supplied), abs(H))
        residual = abs(H - audit[1] - (supplied - stepper.E_dissipated))
        rtol = self._settings[0]
        if audit[2] > 0 and residual > AUDIT_FACTOR * rtol * audit[2]:
            audit[3] = True
            self.log(f"the energy balance is off by {residual / audit[2]:.2g} of max(|E_supplied|, H) at "
                     f"t = {stepper.t:.9g} s (more than {AUDIT_FACTOR:g} x rtol {rtol:g}): the tolerance is "
                     "likely too loose for this drive (lower it, or use simulation.method: discrete_gradient)",
                     self._fmi.Status.warning)

    def _hold(self, u: list[float]) -> None:
        if u == self._held:
            return
        if any(abs(a - b) > INPUT_TOL * max(abs(a), abs(b)) for a, b in zip(u, self._held)):
            self._stepper.set_inputs(u)
            self._held = u

    def _following(self) -> list[int]:
        """Inputs that follow the scenario's signals now."""
        return self._followers()[0]

    def _followers(self) -> tuple[list[int], tuple[int, ...]]:
        """The inputs that follow the scenario's signals, and those of them that jump (piecewise
        constant); kept until an input changes hands (:meth:`_hands_changed`)."""
        cached = self._followers_cache
        if cached is None:
            if not self._use_scenario_inputs or all(self._set_by_master):
                following = []
            else:
                following = [k for k, taken in enumerate(self._set_by_master) if not taken]
            followed = tuple(k for k in following if isinstance(self._signals[k], PIECEWISE_CONSTANT))
            cached = self._followers_cache = (following, followed)
        return cached

    def _hands_changed(self) -> None:
        self._followers_cache = None
        if self._stepper is not None:  # the stepper follows the signals of the inputs nobody set
            self._stepper.follow(self._signals, self._follow_mask(), self._horizon())
            self._held = self._stepper.inputs.tolist()

    def _apply_scenario_inputs(self, t: float, following: list[int] | None = None) -> None:
        signals, values = self._signals, self._values
        for k in self._following() if following is None else following:
            values[k] = signals[k].at(t)

    @property
    def last_successful_time(self) -> float | None:
        """Time the FMU has reached (``fmi2GetRealStatus(fmi2LastSuccessfulTime)``)."""
        return None if self._stepper is None else self._stepper.t

    def _not_ready(self) -> str | None:
        if self._issues:
            return "; ".join(self._issues.values())
        if self._failure:
            return self._failure
        if self._phase != "stepping":
            return (f"{self._call('DoStep')} called in phase '{self._phase}' (call "
                    f"{self._call('ExitInitializationMode')} first)")
        return None

    def _fail(self, message: str) -> None:
        self._failure = message
        self._error(message)

    def terminate(self) -> None:
        self._phase = "terminated"

    # -- values ------------------------------------------------------------------------------
    def get_real(self, vrs: list[int]) -> list[float]:
        unknown = next((why for why in map(self._known, vrs) if why), None)
        if unknown:
            self._error(f"{self._call('GetReal')}: {unknown}")
            return [float("nan")] * len(vrs)
        try:
            if self._outputs_stale:
                if len(vrs) <= FEW_OUTPUTS:
                    self._refresh_some(vrs)
                else:
                    self._refresh_states()
            if self._efforts_stale:
                needs = self._needs_effort
                if any(needs[vr] for vr in vrs):
                    self._refresh_efforts()
            return self._values[vrs].tolist()
        except Exception as err:  # noqa: BLE001
            self._error(f"{self._call('GetReal')} failed: {type(err).__name__}: {err}")
            return [float("nan")] * len(vrs)

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        for vr, value in zip(vrs, values):
            unknown = self._known(int(vr))
            if unknown:
                self._error(f"{self._call('SetReal')}: {unknown}")
                continue
            try:
                self._set(int(vr), float(value))
            except Exception as err:  # noqa: BLE001
                self._error(f"{self._call('SetReal')} of value reference {vr} failed: {type(err).__name__}: {err}")

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        out = []
        for vr in vrs:
            if vr != self._use_vr:
                self._error(f"value reference {vr} is not a Boolean variable")
            out.append(self._use_scenario_inputs if vr == self._use_vr else False)
        return out

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        for vr, value in zip(vrs, values):
            if vr != self._use_vr:
                self._error(f"value reference {vr} is not a Boolean variable")
            elif bool(value) != self._use_scenario_inputs:
                if self._phase not in ("instantiated", "initialization"):
                    self._issue(USE_SCENARIO_INPUTS, f"{USE_SCENARIO_INPUTS} is a fixed parameter: set it "
                                f"before {self._call('ExitInitializationMode')}")
                else:
                    self._use_scenario_inputs = bool(value)
                    self._hands_changed()

    def _set(self, vr: int, value: float) -> None:
        variable = self._variables[vr]
        kind = self._kind[vr]
        if kind == "input":
            if not self._set_by_master[vr]:
                self._set_by_master[vr] = True  # the master has taken this input over
                self._hands_changed()
            self._values[vr] = value
            if not math.isfinite(value):
                self._error(f"input {variable.name} = {value!r} is not finite: steps are discarded until "
                            "it is set to a finite value")
            return
        if kind == "output":
            self._issue(variable.name, f"{variable.name} is an output and cannot be set")
            return
        if value == self._values[vr] and variable.name not in self._issues:
            return
        if self._phase not in ("instantiated", "initialization"):
            self._issue(variable.name, f"{variable.name} is a fixed parameter: set it before "
                        f"{self._call('ExitInitializationMode')} (reset the instance to change it)")
            return
        problem = check_value(variable, value)
        if problem:
            self._issue(variable.name, f"{problem}; keeping {variable.name} = {self._values[vr]:g}")
            return
        self._issues.pop(variable.name, None)
        self._values[vr] = value

    def _issue(self, name: str, message: str) -> None:
        self._issues[name] = message
        self._error(message)

    # -- outputs -----------------------------------------------------------------------------
    def _refresh_states(self) -> None:
        """Outputs read from the state (at rest before initialisation)."""
        stepper = self._stepper
        if stepper is None:
            system = self._base_system
            y = np.concatenate([system.to_descriptor(system.x0), [0.0, 0.0]])
        else:
            y = stepper.state  # descriptor state, then E_supplied, E_dissipated
        values = self._values
        values[self._x_vrs] = y[self._x_idx]
        if self._lin_vrs.size:  # tip_x, angles across chambers
            values[self._lin_vrs] = self._lin_offset + self._lin_map @ y[: self._lin_map.shape[1]]
        for vr, k in self._energy_vrs:
            values[vr] = y[k]
        self._outputs_stale = False

    def _refresh_some(self, vrs: list[int]) -> None:
        """The state outputs among ``vrs`` alone (a master that records the tip each step)."""
        stepper = self._stepper
        if stepper is None:
            self._refresh_states()
            return
        y, values, rules = stepper.state, self._values, self._state_rules
        for vr in vrs:
            rule = rules.get(vr)
            if rule is None:
                continue
            if rule[0] is None:
                values[vr] = y[rule[1]]
            else:
                offset, index, coefficients = rule
                values[vr] = offset + float(np.dot(coefficients, y[index]))

    def _refresh_efforts(self) -> None:
        """Outputs that need the efforts (one evaluation of the system)."""
        if self._stepper is None:
            system = self._base_system
            e, H, y = system.observe(system.to_descriptor(system.x0))
        else:
            e, H, y = self._stepper.observe()
        for vr, o in self._effort_out:
            self._values[vr] = H if o.source == "H" else (e if o.source == "e" else y)[o.index]
        self._efforts_stale = False

    # -- FMU state ---------------------------------------------------------------------------
    def _get_fmu_state(self) -> Snapshot:
        return Snapshot(
            identifier=type(self).__name__,
            phase=self._phase,
            values=self._values.copy(),
            issues=dict(self._issues),
            failure=self._failure,
            scenario=self._scenario,
            settings=self._settings,
            stepper=None if self._stepper is None else self._stepper.get_state(),
            set_by_master=tuple(self._set_by_master),
            use_scenario_inputs=self._use_scenario_inputs,
        )

    def _set_fmu_state(self, state: Any) -> None:
        try:
            self._restore(state)
        except Exception as err:  # noqa: BLE001
            self._fail(f"{self._call('SetFMUstate')} failed: {type(err).__name__}: {err}")

    def _restore(self, state: Any) -> None:
        if not isinstance(state, Snapshot) or state.identifier != type(self).__name__:
            what = getattr(state, "message", None) or f"a state of another FMU ({type(state).__name__})"
            raise ValueError(f"not a state of this FMU: {what}")
        if state.stepper is not None:
            same = (self._stepper is not None and state.scenario == self._scenario
                    and state.settings == self._settings)
            if not same:
                self._stepper = self._new_stepper(state.scenario, state.settings)
            self._stepper.set_state(state.stepper)
            self._held = self._stepper.inputs.tolist()
        else:
            self._stepper = None
        self._phase, self._issues, self._failure = state.phase, dict(state.issues), state.failure
        self._scenario, self._settings = state.scenario, state.settings
        self._values = state.values.copy()
        self._set_by_master = list(state.set_by_master) or [False] * self._n_inputs
        self._use_scenario_inputs = state.use_scenario_inputs
        self._hands_changed()
        self._outputs_stale = self._efforts_stale = True

    @staticmethod
    def _fmu_state_to_bytes(state: Any) -> bytes:
        try:
            return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception as err:  # noqa: BLE001
            return pickle.dumps(_Unreadable(f"cannot serialise the FMU state: {err}"))

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> Any:
        try:
            return ScenarioModel.fmi_deserialize_any(data)
        except Exception as err:  # noqa: BLE001
            return _Unreadable(f"cannot read a serialised FMU state: {type(err).__name__}: {err}")

    @staticmethod
    def fmi_deserialize_any(data: bytes) -> Snapshot:
        """The :class:`Snapshot` serialised in ``data``.

        Raises
        ------
        ValueError
            If ``data`` is not a serialised state of a phs_blocks FMU.
        """
        try:
            state = pickle.loads(data)
        except Exception as err:  # noqa: BLE001
            raise ValueError(f"cannot read a serialised FMU state ({len(data)} bytes): "
                             f"{type(err).__name__}: {err}") from None
        if not isinstance(state, Snapshot):
            raise ValueError(f"the {len(data)} bytes hold no FMU state of phs_blocks ({type(state).__name__})")
        return state

    def fmi_deserialize(self, data: bytes) -> Snapshot:
        """phs_blocks' binary: ``fmi2DeSerializeFMUstate`` fails (fmi2Error) on bytes that are no
        state of this FMU, instead of failing at the next ``fmi2SetFMUstate``.

        Raises
        ------
        ValueError
            If ``data`` is not a state of this FMU.
        """
        state = self.fmi_deserialize_any(data)
        if state.identifier != type(self).__name__:
            raise ValueError(f"the serialised state is of another FMU ({state.identifier})")
        return state


@dataclass(frozen=True)
class _Unreadable:
    """Stands for a state that could not be (de)serialised; setting it is logged as an error."""

    message: str
