"""phs_blocks: port-Hamiltonian models of soft actuators built from blocks with power ports."""

from .blocks import ChamberElectrics, EulerBernoulliBeam, HydraulicCoupling, LumpedSheet
from .core import (
    Block,
    InterconnectionError,
    LayoutError,
    PhsBlocksError,
    Port,
    PortHamiltonianSystem,
    Reference,
    State,
)
from .interconnect import Chamber, Interconnection, curling_actuator, low_scale_actuator, mesh_nodes
from .scenario import Scenario, ScenarioError, load_scenario
from .simulate import Result
from .sweeps import SweepResult, sweep

__version__ = "0.1.0"

__all__ = [
    "Block",
    "State",
    "Reference",
    "Port",
    "PortHamiltonianSystem",
    "PhsBlocksError",
    "InterconnectionError",
    "LayoutError",
    "EulerBernoulliBeam",
    "ChamberElectrics",
    "HydraulicCoupling",
    "LumpedSheet",
    "Interconnection",
    "Chamber",
    "curling_actuator",
    "low_scale_actuator",
    "mesh_nodes",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "Result",
    "sweep",
    "SweepResult",
]
