"""The FMI 3.0 co-simulation slave of a scenario (pythonfmu3's ``Fmi3Slave``): :class:`ScenarioSlave3`.

What it does is :class:`~.model.ScenarioModel`'s, with FMI 3.0's names: ``Float64`` variables
with their units registered, ``get_float64``/``set_float64``, and ``do_step`` answering with an
``Fmi3StepResult`` (``discard`` where the FMI 2.0 slave returns False). pythonfmu3 passes only
the start time to ``setup_experiment``: the scenario's ``rtol`` is the tolerance.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

from pythonfmu3 import Boolean, Fmi3Causality, Fmi3Initial, Fmi3Slave, Fmi3Status, Fmi3StepResult, Fmi3Variability
from pythonfmu3 import Float64, Unit
from pythonfmu3.default_experiment import DefaultExperiment

from .description import fmi_unit
from .model import FMI3_CALLS, SCENARIO_FILE, ScenarioModel, Snapshot

__all__ = ["SCENARIO_FILE", "ScenarioSlave3", "Snapshot"]


class ScenarioSlave3(ScenarioModel, Fmi3Slave):
    """FMI 3.0 slave of the scenario in ``resources/scenario.yaml``."""

    _fmi = SimpleNamespace(Causality=Fmi3Causality, Variability=Fmi3Variability, Initial=Fmi3Initial,
                           Status=Fmi3Status, Real=Float64, Boolean=Boolean, DefaultExperiment=DefaultExperiment,
                           calls=FMI3_CALLS)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        used = {fmi_unit(v.unit)[0]: fmi_unit(v.unit)[1] for v in self.interface.variables if fmi_unit(v.unit)[0]}
        used.setdefault(*fmi_unit("s"))  # the independent variable's
        self.register_units([Unit(name, **base) for name, base in sorted(used.items())])
        self._time_vr = len(self.vars)  # FMI 3.0 wants the independent variable
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, unit="s",
                                       description="simulation time", getter=self._time), nested=False)

    def _time(self) -> float:
        return self._start_time if self._stepper is None else self._stepper.t

    def _real_kwargs(self, v) -> dict[str, Any]:
        name = fmi_unit(v.unit)[0]
        return {"unit": name} if name else {}

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        super().setup_experiment(start_time, stop_time, tolerance)

    def get_float64(self, vrs: list[int]) -> list[float]:
        if self._time_vr in vrs:
            return [self._time() if vr == self._time_vr else self.get_real([vr])[0] for vr in vrs]
        return self.get_real(vrs)

    def set_float64(self, vrs: list[int], values: list[float]) -> None:
        self.set_real(vrs, values)

    def do_step(self, current_time: float, step_size: float) -> Fmi3StepResult:
        done = super().do_step(current_time, step_size)
        return Fmi3StepResult(status=Fmi3Status.ok if done else Fmi3Status.discard)
