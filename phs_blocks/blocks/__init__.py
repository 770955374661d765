"""Port-Hamiltonian blocks: the beam, the chamber's electrics and hydraulics, the lumped sheet,
attachments to a node (point mass, rotary inertia, spring-dampers to the frame), and the
IDA-PBC controller's states."""

from .attachments import PointMass, RotaryInertia, SpringDamper, TorsionalSpringDamper
from .beam import EulerBernoulliBeam
from .chamber_electrics import ChamberElectrics
from .controller import IdaPbcController
from .geometric_beam import GeometricallyExactBeam
from .hydraulic_coupling import HydraulicCoupling
from .lumped_sheet import LumpedSheet

__all__ = [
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
]
