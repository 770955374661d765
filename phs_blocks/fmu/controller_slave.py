"""The controller FMUs' slaves (pythonfmu): the PI tip controller and the IDA-PBC tip controller,
each running the law of :mod:`phs_blocks.control` (the FMU carries a copy of phs_blocks) with the
data of ``resources/law.json`` (:mod:`.controller_law`). ``phs-blocks fmu build --controller``
builds them (:mod:`.controller_build`).

PI (``reference``, ``measurement`` in; ``u``, ``error``, ``integral`` out; ``Kp``, ``Ki``, ``Kt``,
``u_min``, ``u_max`` parameters): at each ``fmi2DoStep(t, h)`` the voltage to hold over the next
communication step, :func:`phs_blocks.control.pi.pi_step` with period ``h``.

IDA-PBC (``tip_deflection`` and, per controlled chamber ``i``, ``theta_i``, ``l_p_i``, ``i_L_i``,
``V_i`` in, and for a shape controller ``x_i``, ``y_i``, the position of its measured node; the
driven voltages, ``reference`` and ``xi`` out): at each ``fmi2DoStep(t, h)`` the law's command on
the measurements at ``t``; ``h`` must be the controller's period.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from ..control.pi import pi_step
import numpy as np

from .controller_law import LAW_FILE, MEASURED, ida_pbc_law, measured, pi_gains

def _law(resources: str) -> dict[str, Any]:
    return json.loads((Path(resources) / LAW_FILE).read_text())


class PiControllerSlave(Fmi2Slave):
    """PI tip-position controller with back-calculation anti-windup and a limited output."""

    author = "phs_blocks"
    description = "PI tip-position controller with back-calculation anti-windup, output limited to [u_min, u_max]"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        start = pi_gains(_law(self.resources))
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=start["period"])
        self.reference = 0.0
        self.measurement = 0.0
        self.Kp, self.Ki, self.Kt = start["Kp"], start["Ki"], start["Kt"]
        self.u_min, self.u_max = start["u_min"], start["u_max"]
        self.u = 0.0
        self.error = 0.0
        self.integral = 0.0
        inputs = {"reference": "tip position to follow", "measurement": "measured tip position"}
        for name, text in inputs.items():
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                        description=text))
        parameters = {"Kp": "proportional gain", "Ki": "integral gain",
                      "Kt": "anti-windup (back-calculation) gain; 0 turns anti-windup off",
                      "u_min": "lowest voltage the amplifier gives", "u_max": "highest voltage the amplifier gives"}
        for name, text in parameters.items():
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                        initial=Fmi2Initial.exact, description=text))
        outputs = {"u": "voltage command, within [u_min, u_max]", "error": "reference - measurement",
                   "integral": "integral part of the command"}
        for name, text in outputs.items():
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.calculated, description=text))

    def exit_initialization_mode(self) -> None:
        if not self.u_min <= self.u_max:
            self.log(f"u_min = {self.u_min:g} V exceeds u_max = {self.u_max:g} V", Fmi2Status.error)
        self.u = min(max(self.u, self.u_min), self.u_max)

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            if not self.u_min <= self.u_max:
                self.log(f"u_min = {self.u_min:g} V exceeds u_max = {self.u_max:g} V", Fmi2Status.error)
                return False
            self.error = self.reference - self.measurement
            self.u, self.integral = pi_step(self.error, self.integral, step_size, self.Kp, self.Ki, self.Kt,
                                            self.u_min, self.u_max)
            return True
        except Exception as err:  # noqa: BLE001  (an exception would be fatal for the host)
            self.log(f"step at t = {current_time:g} s failed: {type(err).__name__}: {err}", Fmi2Status.error)
            return False


class IdaPbcControllerSlave(Fmi2Slave):
    """IDA-PBC tip controller: energy shaping, damping injection, integral action, limited voltages."""

    author = "phs_blocks"
    description = "IDA-PBC tip or shape controller with integral action; voltages limited to [u_min, u_max]"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.law_data = _law(self.resources)
        period = float(self.law_data["controller"]["period"])
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=period)
        self.law = None
        self.tip_deflection = 0.0
        self.reference = 0.0
        self.xi = 0.0
        self.register_variable(Real("tip_deflection", causality=Fmi2Causality.input,
                                    variability=Fmi2Variability.continuous, description="measured tip deflection"))
        self.numbers = list(self.law_data["numbers"])
        shape = self.law_data.get("shape")
        self.point_s = np.array(shape["point_s"], float) if shape is not None else None
        for kind, _ in measured(self.law_data):
            for n in self.numbers:
                name = f"{kind}_{n}"
                setattr(self, name, 0.0)
                self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                            description=f"measured {kind} of chamber {n}"))
        for name in self.law_data["inputs"]:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.calculated,
                                        description="voltage command, within [u_min, u_max]"))
        for name, text in (("reference", "tip reference at the last step"), ("xi", "integrator state")):
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.calculated, description=text))

    def exit_initialization_mode(self) -> None:
        try:
            self.law = ida_pbc_law(self.law_data)
        except Exception as err:  # noqa: BLE001  (an exception would be fatal for the host)
            self.log(f"cannot build the law: {type(err).__name__}: {err}", Fmi2Status.error)

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            if self.law is None:
                self.log("the law could not be built (see the initialization log)", Fmi2Status.error)
                return False
            if abs(step_size - self.law.spec.period) > 1e-9 * self.law.spec.period:
                self.log(f"step {step_size:g} s differs from the controller's period {self.law.spec.period:g} s",
                         Fmi2Status.error)
                return False
            values = [[getattr(self, f"{kind}_{n}") for n in self.numbers] for kind, _ in MEASURED]
            displacement = None
            if self.point_s is not None:
                displacement = np.stack([np.array([getattr(self, f"x_{n}") for n in self.numbers]) - self.point_s,
                                         np.array([getattr(self, f"y_{n}") for n in self.numbers])], axis=-1)
            u, rec = self.law.command(current_time, *values, self.tip_deflection, displacement=displacement)
            for name, value in zip(self.law_data["inputs"], u):
                setattr(self, name, float(value))
            self.reference, self.xi = rec["reference"], rec["xi"]
            return True
        except Exception as err:  # noqa: BLE001
            self.log(f"step at t = {current_time:g} s failed: {type(err).__name__}: {err}", Fmi2Status.error)
            return False
