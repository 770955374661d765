"""The FMI 2.0 co-simulation slave of a scenario (pythonfmu's ``Fmi2Slave``): :class:`ScenarioSlave`.

What it does is :class:`~.model.ScenarioModel`'s; this module only binds it to pythonfmu.
"""

from __future__ import annotations

from types import SimpleNamespace

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from .model import FMI2_CALLS, SCENARIO_FILE, ScenarioModel, Snapshot

__all__ = ["SCENARIO_FILE", "ScenarioSlave", "Snapshot"]


class ScenarioSlave(ScenarioModel, Fmi2Slave):
    """FMI 2.0 slave of the scenario in ``resources/scenario.yaml``."""

    _fmi = SimpleNamespace(Causality=Fmi2Causality, Variability=Fmi2Variability, Initial=Fmi2Initial,
                           Status=Fmi2Status, Real=Real, Boolean=Boolean, DefaultExperiment=DefaultExperiment,
                           calls=FMI2_CALLS)
