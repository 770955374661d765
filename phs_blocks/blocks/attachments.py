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

import numpy as np

from ..core.block import Block, Reference, check_parameters


@dataclass(frozen=True)
class PointMass(Block):
    """A mass ``m`` (kg) moving with a node: adds ``m`` to the mass of its momentum ``p``."""

    m: float

    def __post_init__(self) -> None:
        check_parameters(self, nonnegative=("m",))

    def states(self):
        return ()

    def references(self):
        return (Reference("p", "kg m/s", "momentum of the node the mass moves with", kinetic=True),)

    def mass_matrix(self) -> np.ndarray:
        return np.array([[self.m]])


@dataclass(frozen=True)
class RotaryInertia(Block):
    """A moment of inertia ``J`` (kg m^2) turning with a node: adds ``J`` to the mass of its
    angular momentum ``p``."""

    J: float

    def __post_init__(self) -> None:
        check_parameters(self, nonnegative=("J",))

    def states(self):
        return ()

    def references(self):
        return (Reference("p", "kg m^2/s", "angular momentum of the node", kinetic=True),)

    def mass_matrix(self) -> np.ndarray:
        return np.array([[self.J]])


@dataclass(frozen=True)
class SpringDamper(Block):
    """A translational spring ``k`` (N/m) and damper ``c`` (N s/m) from a node to the frame.

    References ``q`` (the node's displacement, m) and ``p`` (its momentum, kg m/s): energy
    ``k q^2 / 2``, force ``-c v``.
    """

    k: float
    c: float = 0.0

    def __post_init__(self) -> None:
        check_parameters(self, nonnegative=("k", "c"))

    def states(self):
        return ()

    def references(self):
        return (Reference("q", "m", "displacement of the node"),
                Reference("p", "kg m/s", "momentum of the node (the damper's velocity)", kinetic=True))

    def stiffness(self) -> np.ndarray:
        return np.diag([self.k, 0.0])

    def structure(self):
        return None, np.diag([0.0, self.c])


@dataclass(frozen=True)
class TorsionalSpringDamper(Block):
    """A torsional spring ``k`` (N m/rad) and damper ``c`` (N m s/rad) from a node to the frame.

    References ``q`` (the node's rotation, rad) and ``p`` (its angular momentum, kg m^2/s):
    energy ``k q^2 / 2``, torque ``-c omega``.
    """

    k: float
    c: float = 0.0

    def __post_init__(self) -> None:
        check_parameters(self, nonnegative=("k", "c"))

    def states(self):
        return ()

    def references(self):
        return (Reference("q", "rad", "rotation of the node"),
                Reference("p", "kg m^2/s", "angular momentum of the node (the damper's angular velocity)",
                          kinetic=True))

    def stiffness(self) -> np.ndarray:
        return np.diag([self.k, 0.0])

    def structure(self):
        return None, np.diag([0.0, self.c])
