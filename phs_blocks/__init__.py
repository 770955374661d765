"""phs_blocks: port-Hamiltonian models of soft actuators built from blocks with power ports."""

from .blocks import (
    ChamberElectrics,
    EulerBernoulliBeam,
    GeometricallyExactBeam,
    HydraulicCoupling,
    IdaPbcController,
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
from .simulate import Constant, Pulse, Ramp, Result, Signal, Sine, Square, Step, Table
from . import simulate as _simulation_package
from .run import simulate as _simulate


class _SimulatePackage(type(_simulation_package)):
    """``phs_blocks.simulate`` is the simulation subpackage and, called, :func:`phs_blocks.run.simulate`."""

    def __call__(self, model, inputs=None, t_end=None, **settings) -> Result:
        return _simulate(model, inputs, t_end, **settings)

    __call__.__doc__ = _simulate.__doc__


_simulation_package.__class__ = _SimulatePackage
from .sweeps import SweepResult, sweep
from .design import Design, DesignError, Target, design  # binds phs_blocks.design to the function


def build_fmu(model, output=None, **options):
    """Build the co-simulation FMU of a scenario or an interconnection
    (:func:`phs_blocks.fmu.build.build_fmu`; needs pythonfmu)."""
    from .fmu.build import build_fmu as build

    return build(model, output, **options)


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
