"""The IDA-PBC tip controller (docs/control.md) as an FMI 2.0 co-simulation FMU (pythonfmu).

At each ``fmi2DoStep(t, h)`` it reads the actuator's outputs at ``t`` (``tip_deflection`` and,
per controlled chamber ``i``, ``theta_i``, ``l_p_i``, ``i_L_i``, ``V_i``) and sets the voltage
of every driven input (``u_H`` for the paper's actuator) to hold over the next communication
step; ``h`` must be the controller's period. The law, its gains, the reference signal and the
equilibrium family travel in ``resources/law.json``, written from a scenario's ``controller``
section by ``python fmus/build_fmus.py --ida-pbc SCENARIO``
(:func:`phs_blocks.scenario.controller.law_data`). The FMU carries the parts of phs_blocks the
law uses under a private name (``law.json``'s ``package``); the host's Python needs only what
``resources/requirements.txt`` lists (numpy, scipy, ...), not phs_blocks.
"""

from __future__ import annotations

import importlib
import json
from pathlib import Path

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

LAW_FILE = "law.json"
#: The module of phs_blocks that builds the law (relative to the package; the FMU's copy).
LAW_MODULE = "scenario.controller"
MEASURED = (("theta", "rad"), ("l_p", "m"), ("i_L", "A"), ("V", "V"))


def units(law: dict) -> dict[str, str]:
    """Variable name -> unit for the FMU of ``law`` (the build adds them to the description)."""
    out = {"tip_deflection": "m", "reference": "m", "xi": "m"}
    for kind, unit in MEASURED:
        out.update({f"{kind}_{n}": unit for n in law["numbers"]})
    out.update({name: "V" for name in law["inputs"]})
    return out


class IdaPbcTipController(Fmi2Slave):
    """IDA-PBC tip controller: energy shaping, damping injection, integral action, limited voltages."""

    author = "phs_blocks"
    description = "IDA-PBC tip controller with integral action; voltages limited to [u_min, u_max]"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.law_data = json.loads((Path(self.resources) / LAW_FILE).read_text())
        period = float(self.law_data["controller"]["period"])
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=period)
        self.law = None
        self.tip_deflection = 0.0
        self.reference = 0.0
        self.xi = 0.0
        self.register_variable(Real("tip_deflection", causality=Fmi2Causality.input,
                                    variability=Fmi2Variability.continuous, description="measured tip deflection"))
        self.numbers = list(self.law_data["numbers"])
        for kind, _ in MEASURED:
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

    def exit_initialization_mode(self):
        try:
            package = self.law_data.get("package", "phs_blocks")  # the FMU's own copy
            self.law = importlib.import_module(f"{package}.{LAW_MODULE}").law_from_data(self.law_data)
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
            measured = [[getattr(self, f"{kind}_{n}") for n in self.numbers] for kind, _ in MEASURED]
            u, rec = self.law.command(current_time, *measured, self.tip_deflection)
            for name, value in zip(self.law_data["inputs"], u):
                setattr(self, name, float(value))
            self.reference, self.xi = rec["reference"], rec["xi"]
            return True
        except Exception as err:  # noqa: BLE001
            self.log(f"step at t = {current_time:g} s failed: {type(err).__name__}: {err}", Fmi2Status.error)
            return False
