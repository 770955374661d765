"""Inverse design: the inputs, placements and sizes of chambers whose equilibrium holds a target
shape (``pb.design``).

Modules by concern: :mod:`~phs_blocks.inverse_design.target` (the shape aimed at),
:mod:`~phs_blocks.inverse_design.variables` (what ``vary`` names), :mod:`~phs_blocks.inverse_design.layout`
(the mesh that follows moved chambers, the placement limits), :mod:`~phs_blocks.inverse_design.shape`
(positions of material points and their derivatives), :mod:`~phs_blocks.inverse_design.sensitivity`
(the adjoint of the equilibrium's tangent), :mod:`~phs_blocks.inverse_design.problem` (residuals and
their Jacobian), :mod:`~phs_blocks.inverse_design.optimize` (constrained Levenberg-Marquardt),
:mod:`~phs_blocks.inverse_design.search` (starts, re-meshing, inputs, Pareto),
:mod:`~phs_blocks.inverse_design.files` (design.yaml, .csv, .json, .png) and
:mod:`~phs_blocks.inverse_design.command` (``phs-blocks design``).

``pb.design`` is the function :func:`design`; this package has a name of its own, so that the
function and the package never shadow each other.
"""

from ..core.errors import DesignError
from .api import Design, design
from .problem import Objective
from .target import Target

__all__ = ["design", "Design", "DesignError", "Objective", "Target"]
