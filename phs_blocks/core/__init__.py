"""Core: the block protocol, the assembled port-Hamiltonian system and structure checks.

Knows nothing about HASELs.
"""

from .block import Block, Port, Reference, State
from .errors import BlockError, InterconnectionError, LayoutError, ParameterError, PhsBlocksError, ShapeError
from .system import Evaluation, PortHamiltonianSystem

__all__ = [
    "Block",
    "Port",
    "Reference",
    "State",
    "PhsBlocksError",
    "InterconnectionError",
    "BlockError",
    "ParameterError",
    "ShapeError",
    "LayoutError",
    "Evaluation",
    "PortHamiltonianSystem",
]
