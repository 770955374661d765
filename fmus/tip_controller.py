"""Tip-position controller as an FMI 2.0 co-simulation FMU (pythonfmu): a PI controller with
back-calculation anti-windup whose output is limited to the amplifier's voltage range.

At each ``fmi2DoStep(t, h)`` it reads ``reference`` and ``measurement`` (held at ``t``) and sets
the voltage ``u`` to hold over the next communication step:

    e = reference - measurement
    v = Kp e + I                       (unlimited command)
    u = min(max(v, u_min), u_max)      (the amplifier's range)
    I <- I + h (Ki e + Kt (u - v))     (Kt (u - v) bleeds the integral while u is limited)

Only pythonfmu (shipped inside the FMU) is needed to run it. Build it with
``python fmus/build_fmus.py``.
"""

from __future__ import annotations

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

#: Variable name -> unit (the build adds them to the model description).
UNITS = {"reference": "m", "measurement": "m", "u": "V", "error": "m", "integral": "V",
         "Kp": "V/m", "Ki": "V/(m s)", "Kt": "1/s", "u_min": "V", "u_max": "V"}


class TipController(Fmi2Slave):
    """PI tip-position controller with anti-windup and a limited output."""

    author = "phs_blocks"
    description = "PI tip-position controller with back-calculation anti-windup, output limited to [u_min, u_max]"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.02)
        self.reference = 0.0
        self.measurement = 0.0
        self.Kp = 1.0e5
        self.Ki = 6.0e5
        self.Kt = 6.0
        self.u_min = 0.0
        self.u_max = 1000.0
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

    def exit_initialization_mode(self):
        if not self.u_min <= self.u_max:
            self.log(f"u_min = {self.u_min:g} V exceeds u_max = {self.u_max:g} V", Fmi2Status.error)
        self.u = min(max(self.u, self.u_min), self.u_max)

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            if not self.u_min <= self.u_max:
                self.log(f"u_min = {self.u_min:g} V exceeds u_max = {self.u_max:g} V", Fmi2Status.error)
                return False
            self.error = self.reference - self.measurement
            command = self.Kp * self.error + self.integral
            self.u = min(max(command, self.u_min), self.u_max)
            self.integral += step_size * (self.Ki * self.error + self.Kt * (self.u - command))
            return True
        except Exception as err:  # noqa: BLE001  (an exception would be fatal for the host)
            self.log(f"step at t = {current_time:g} s failed: {type(err).__name__}: {err}", Fmi2Status.error)
            return False
