"""Things attached to a node of a structure: a point mass, a rotary inertia, spring-dampers to the frame.

None of them has a state or a power port: each shares the node's states through references
(the displacement ``q`` for a spring's energy, the momentum ``p`` for a mass or a damper, see
:class:`~phs_blocks.core.block.Reference`), so any number of them can act on one node and its
force and torque ports stay free for loads and other blocks. On a beam node ``k``::

    model.add("tip", PointMass(m=1e-3))
    model.connect("tip.p", "beam.p_v[12]")           # the tip's vertical momentum
    model.add("spring", SpringDamper(k=5.0, c=1e-3))
    model.connect("spring.q", "beam.v[12]")          # its deflection
    model.connect("spring.p", "beam.p_v[12]")        # and momentum (the damper's velocity)
    model.expose("beam.force[12]", "tip_force")      # the tip force is still an input

Energies and dissipation (``v`` the node's velocity): a point mass adds ``m v^2 / 2`` to the
kinetic energy (the node's momentum becomes the momentum of beam and mass together), a spring
``k q^2 / 2``, a damper the force ``-c v`` (``R = c`` on the momentum).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..core.block import Block, Reference, check_parameters
from ..core.values import BlockValues, scalar_remake


def _inertia(b) -> BlockValues:
    name = type(b).mass_field
    return BlockValues(type(b).__name__, [name], np.array([getattr(b, name)], float), np.zeros(0), [("M", 0, 0)],
                       scalar_remake([name]))


def _spring(b) -> BlockValues:
    return BlockValues(type(b).__name__, ["k", "c"], np.array([b.k, b.c], float), np.zeros(0),
                       [("K", 0, 0), ("R", 1, 1)], scalar_remake(["k", "c"]))


@dataclass(frozen=True)
class _Inertia(Block):
    """Mass on one shared momentum ``p`` of unit :attr:`momentum_unit`."""

    momentum_unit: ClassVar[str]
    mass_field: ClassVar[str]

    def __post_init__(self) -> None:
        check_parameters(self, nonnegative=(self.mass_field,))

    def states(self):
        return ()

    def references(self):
        return (Reference("p", self.momentum_unit, "momentum of the node", kinetic=True),)

    def mass_matrix(self) -> np.ndarray:
        return np.array([[getattr(self, self.mass_field)]])


@dataclass(frozen=True)
class PointMass(_Inertia):
    """A mass ``m`` (kg) moving with a node: adds ``m`` to the mass of its momentum ``p`` (kg m/s)."""

    #: the C formulas of this class's values (engine/blocks_linear.c)
    value_formulas = _inertia

    m: float
    momentum_unit = "kg m/s"
    mass_field = "m"


@dataclass(frozen=True)
class RotaryInertia(_Inertia):
    """A moment of inertia ``J`` (kg m^2) turning with a node: adds ``J`` to the mass of its
    angular momentum ``p`` (kg m^2/s)."""

    #: the C formulas of this class's values (engine/blocks_linear.c)
    value_formulas = _inertia

    J: float
    momentum_unit = "kg m^2/s"
    mass_field = "J"


@dataclass(frozen=True)
class _ToFrame(Block):
    """A spring ``k`` and a damper ``c`` from a node to the frame: references ``q`` (the node's
    displacement) and ``p`` (its momentum); energy ``k q^2 / 2``, ``R = c`` on the momentum."""

    k: float
    c: float = 0.0
    units: ClassVar[tuple[str, str]]

    def __post_init__(self) -> None:
        check_parameters(self, nonnegative=("k", "c"))

    def states(self):
        return ()

    def references(self):
        q, p = self.units
        return (Reference("q", q, "displacement of the node"),
                Reference("p", p, "momentum of the node (the damper's velocity)", kinetic=True))

    def stiffness(self) -> np.ndarray:
        return np.diag([self.k, 0.0])

    def structure(self):
        return None, np.diag([0.0, self.c])


@dataclass(frozen=True)
class SpringDamper(_ToFrame):
    """A translational spring ``k`` (N/m) and damper ``c`` (N s/m) from a node to the frame.

    References ``q`` (the node's displacement, m) and ``p`` (its momentum, kg m/s): energy
    ``k q^2 / 2``, force ``-c v``.
    """

    #: the C formulas of this class's values (engine/blocks_linear.c)
    value_formulas = _spring

    units = ("m", "kg m/s")


@dataclass(frozen=True)
class TorsionalSpringDamper(_ToFrame):
    """A torsional spring ``k`` (N m/rad) and damper ``c`` (N m s/rad) from a node to the frame.

    References ``q`` (the node's rotation, rad) and ``p`` (its angular momentum, kg m^2/s):
    energy ``k q^2 / 2``, torque ``-c omega``.
    """

    #: the C formulas of this class's values (engine/blocks_linear.c)
    value_formulas = _spring

    units = ("rad", "kg m^2/s")
