"""Port-Hamiltonian blocks: the beam, the chamber's electrics and hydraulics, the lumped sheet,
and attachments to a node (point mass, rotary inertia, spring-dampers to the frame). (The IDA-PBC
controller's states are a block of :mod:`phs_blocks.control`.)"""

from .attachments import PointMass, RotaryInertia, SpringDamper, TorsionalSpringDamper
from .beam import EulerBernoulliBeam
from .chamber_electrics import ChamberElectrics
from .geometric_beam import GeometricallyExactBeam
from .hydraulic_coupling import HydraulicCoupling
from .lumped_sheet import LumpedSheet

__all__ = [
    "EulerBernoulliBeam",
    "GeometricallyExactBeam",
    "ChamberElectrics",
    "HydraulicCoupling",
    "LumpedSheet",
    "PointMass",
    "RotaryInertia",
    "SpringDamper",
    "TorsionalSpringDamper",
]
