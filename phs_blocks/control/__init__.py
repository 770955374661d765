"""Tip and shape control of a curling actuator: the controller as data (:mod:`.spec`), the plant
the laws see (:mod:`.plant`), what they aim at (:mod:`.targets`), the IDA-PBC law and its
port-Hamiltonian states (:mod:`.ida_pbc`, :mod:`.ida_pbc_block`), the PI law (:mod:`.pi`), the
sampled closed loop and its energy audit (:mod:`.sampled`, :mod:`.closed_loop`) and the law as
data for the controller FMUs (:mod:`.law_data`). docs/control.md derives the laws.

Nothing here reads scenario files: the scenario package parses a ``controller:`` section into a
:class:`ControllerSpec` and runs a scenario's loop with :func:`run_closed_loop`.
"""

from .closed_loop import ClosedLoopRun, run_closed_loop
from .ida_pbc import IdaPbcLaw
from .ida_pbc_block import ControllerStep, IdaPbcController, ShapeIntegrator
from .law_data import law_data, law_from_data
from .pi import PI_GAINS, PiLaw, pi_step
from .plant import ChamberModel, Plant, plant_of
from .sampled import SampledLaw, SampledTrajectory, simulate_sampled
from .spec import DEFAULT_GAINS, KINDS, ControllerSpec
from .targets import EXTEND, Family, ShapeReference, ShapeTarget, equilibrium_family, shape_reference, shape_target

__all__ = [
    "ControllerSpec",
    "KINDS",
    "DEFAULT_GAINS",
    "Plant",
    "ChamberModel",
    "plant_of",
    "Family",
    "ShapeTarget",
    "EXTEND",
    "equilibrium_family",
    "shape_target",
    "ShapeReference",
    "shape_reference",
    "ShapeIntegrator",
    "IdaPbcLaw",
    "IdaPbcController",
    "ControllerStep",
    "PiLaw",
    "PI_GAINS",
    "pi_step",
    "SampledLaw",
    "SampledTrajectory",
    "simulate_sampled",
    "ClosedLoopRun",
    "run_closed_loop",
    "law_data",
    "law_from_data",
]
