"""phs_blocks: port-Hamiltonian models of soft actuators built from blocks with power ports.

The public API: blocks, interconnections, scenarios, ``simulate``, ``sweep`` and ``build_fmu``
(README.md; docs/ by topic).
"""

from ._version import __version__
from .blocks import (
    ChamberElectrics,
    EulerBernoulliBeam,
    GeometricallyExactBeam,
    HydraulicCoupling,
    LumpedSheet,
    PointMass,
    RotaryInertia,
    SpringDamper,
    TorsionalSpringDamper,
)
from .control import IdaPbcController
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
from .core.errors import ScenarioError
from .fmu import build_fmu
from .interconnect import Chamber, Interconnection, curling_actuator, low_scale_actuator, mesh_nodes
from .scenario import Scenario, load_scenario
from .simulate import Constant, Pulse, Ramp, Result, Signal, Sine, Square, Step, Table
from .sweeps import SweepResult, sweep
from .inverse_design import Design, DesignError, Target, design

# ``pb.simulate`` is the function that runs any model; the simulation subpackage stays
# ``phs_blocks.simulate`` for imports (``from phs_blocks.simulate import state_scales``).
from .scenario.simulate_model import simulate  # noqa: E402  (after the subpackage is imported)

__all__ = [
    "__version__",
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
    "GeometricallyExactBeam",
    "ChamberElectrics",
    "HydraulicCoupling",
    "IdaPbcController",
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
    "simulate",
    "Signal",
    "Constant",
    "Step",
    "Pulse",
    "Ramp",
    "Sine",
    "Square",
    "Table",
    "sweep",
    "SweepResult",
    "design",
    "Design",
    "DesignError",
    "Target",
    "build_fmu",
]
