"""Scenarios: experiments as data (YAML in and out), validated, built into systems and run.

:class:`Scenario` is the data (:mod:`.spec`, its sections in :mod:`.sections`); :mod:`.parse`
validates a mapping into one, :mod:`.yaml_io` reads and writes YAML, :mod:`.names` is the one
rule for parameter names (scenarios, sweeps, identification, FMUs), :mod:`.build` makes the
graph and the system, :mod:`.simulation` runs a scenario (also under its controller) and solves
its equilibria, :mod:`.simulate_model` is ``pb.simulate`` for any model.
"""

from ..core.errors import ScenarioError
from .sections import BeamSpec, SheetSpec, SimulationSpec
from .shipped import DEFAULT_SCENARIO, resolve_scenario, shipped_scenario, shipped_scenarios
from .simulate_model import simulate
from .simulation import controller_plant, equilibrium, simulate_closed_loop
from .spec import Scenario, load_scenario
from .yaml_io import dump_yaml, load_yaml, scenario_to_dict, signal_to_dict

__all__ = [
    "Scenario",
    "ScenarioError",
    "BeamSpec",
    "SheetSpec",
    "SimulationSpec",
    "load_scenario",
    "load_yaml",
    "dump_yaml",
    "scenario_to_dict",
    "signal_to_dict",
    "simulate",
    "equilibrium",
    "simulate_closed_loop",
    "controller_plant",
    "DEFAULT_SCENARIO",
    "shipped_scenario",
    "shipped_scenarios",
    "resolve_scenario",
]
