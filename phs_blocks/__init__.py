"""phs_blocks: port-Hamiltonian models of soft actuators built from blocks with power ports."""

from .blocks import (
    ChamberElectrics,
    EulerBernoulliBeam,
    HydraulicCoupling,
    LumpedSheet,
    PointMass,
    RotaryInertia,
    SpringDamper,
    TorsionalSpringDamper,
)
from .core import (
    Block,
    BlockError,
    InterconnectionError,
    LayoutError,
    ParameterError,
    PhsBlocksError,
    Port,
    PortHamiltonianSystem,
    Reference,
    ShapeError,
    State,
)
from .interconnect import Chamber, Interconnection, curling_actuator, low_scale_actuator, mesh_nodes
from .scenario import Scenario, ScenarioError, load_scenario
from .simulate import Result

__version__ = "0.1.0"

__all__ = [
    "Block",
    "State",
    "Reference",
    "Port",
    "PortHamiltonianSystem",
    "PhsBlocksError",
    "InterconnectionError",
    "BlockError",
    "ParameterError",
    "ShapeError",
    "LayoutError",
    "EulerBernoulliBeam",
    "ChamberElectrics",
    "HydraulicCoupling",
    "LumpedSheet",
    "PointMass",
    "RotaryInertia",
    "SpringDamper",
    "TorsionalSpringDamper",
    "Interconnection",
    "Chamber",
    "curling_actuator",
    "low_scale_actuator",
    "mesh_nodes",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "Result",
]
