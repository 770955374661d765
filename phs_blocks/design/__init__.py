"""Inverse design: the inputs, placements and sizes of chambers whose equilibrium holds a target
shape (``pb.design``).

Modules by concern: :mod:`~phs_blocks.design.target` (the shape aimed at),
:mod:`~phs_blocks.design.variables` (what ``vary`` names), :mod:`~phs_blocks.design.layout`
(the mesh that follows moved chambers, the placement limits), :mod:`~phs_blocks.design.shape`
(positions of material points and their derivatives), :mod:`~phs_blocks.design.sensitivity`
(the adjoint of the equilibrium's tangent), :mod:`~phs_blocks.design.problem` (residuals and
their Jacobian), :mod:`~phs_blocks.design.optimize` (constrained Levenberg-Marquardt),
:mod:`~phs_blocks.design.search` (starts, re-meshing, inputs, Pareto),
:mod:`~phs_blocks.design.files` (design.yaml, .csv, .json, .png) and
:mod:`~phs_blocks.design.command` (``phs-blocks design``).

``phs_blocks.design`` as an attribute of the package is the function :func:`design` (so that
``pb.design(...)`` designs); import this package's modules by their full names
(``from phs_blocks.design.target import Target``).
"""

from ..core.errors import DesignError
from .api import Design, design
from .problem import Objective
from .target import Target

__all__ = ["design", "Design", "DesignError", "Objective", "Target"]
