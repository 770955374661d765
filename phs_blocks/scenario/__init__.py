"""Scenarios: YAML experiments, validated, built into systems and simulated."""

from ..core.errors import ScenarioError
from .spec import BeamSpec, Scenario, SheetSpec, SimulationSpec, load_scenario
from .yaml_io import dump_yaml, load_yaml

__all__ = [
    "Scenario",
    "ScenarioError",
    "BeamSpec",
    "SheetSpec",
    "SimulationSpec",
    "load_scenario",
    "load_yaml",
    "dump_yaml",
]
