"""Interconnection: graphs of blocks and their assembly into one port-Hamiltonian system."""

from .assemble import assemble
from .graph import Interconnection
from .hasel import Chamber, check_layout, curling_actuator, low_scale_actuator, mesh_nodes

__all__ = [
    "Interconnection",
    "assemble",
    "Chamber",
    "check_layout",
    "curling_actuator",
    "low_scale_actuator",
    "mesh_nodes",
]
