"""Curling HASEL actuators as interconnections: chambers placed anywhere along a structure.

:func:`curling_actuator` builds Definition 1 (the large-scale model): an Euler-Bernoulli beam
with chambers given by their start positions. Each chamber's ``theta`` *is* the beam's rotation
at its coupling point ``start + L_e + L_v/2`` (no duplicated state), its hydraulics exchange
power with the beam's torque port there, and its electrics read ``theta`` and ``l_p``.
:func:`low_scale_actuator` builds the low-scale model (6) from the same chamber blocks on a
:class:`~phs_blocks.blocks.LumpedSheet`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Sequence

import numpy as np

from ..blocks import ChamberElectrics, EulerBernoulliBeam, HydraulicCoupling, LumpedSheet
from ..blocks.relative import RelativeChamberElectrics, RelativeHydraulicCoupling
from ..core.block import check_parameters
from ..core.errors import LayoutError, ParameterError
from .graph import Interconnection

#: Relative tolerance (times the beam length) for positions: node matching, overlaps, bounds.
POSITION_TOL = 1e-9


#: How a chamber's angle is taken from the structure (see :class:`Chamber`).
COUPLINGS = ("absolute", "relative")

#: Chamber parameters that must be positive (``beta`` may be zero, ``start`` is any position).
CHAMBER_POSITIVE = ("eta", "L_p", "L_v", "L_e", "X_h", "w", "h_f", "eps_r", "eps0", "R", "r", "L_ind", "K_l",
                    "K_f", "alpha")


@dataclass(frozen=True)
class Chamber:
    """One HASEL chamber and where it sits; defaults are the paper's Table 1 (SI units).

    ``start`` (m) is where the chamber begins along the structure; it spans
    ``[start, start + L_e + L_v]`` and couples at ``start + L_e + L_v/2``. Every value is
    checked at construction (also by ``dataclasses.replace``): finite, positive except ``beta``
    (>= 0) and ``start``, and ``L_p > L_v``.

    ``coupling``: ``"absolute"`` (the paper's: the chamber's angle is the structure's rotation at
    the coupling point) or ``"relative"`` (the rotation across the chamber, end minus start, its
    torque a couple on both ends; the mesh then needs nodes at the chamber's start and end).
    """

    start: float = 0.0
    eta: float = 1.0
    input: str = "u_H"
    L_p: float = 0.015
    L_v: float = 0.01
    L_e: float = 0.01
    X_h: float = 0.002
    w: float = 0.075
    h_f: float = 18e-6
    eps_r: float = 2.2
    eps0: float = 8.854e-12
    R: float = 10.0
    r: float = 20.0
    L_ind: float = 140.0
    K_l: float = 400.0
    K_f: float = 3.0
    alpha: float = 30.5
    beta: float = 2.4
    coupling: str = "absolute"

    def __post_init__(self) -> None:
        check_parameters(self, positive=CHAMBER_POSITIVE, nonnegative=("beta",))
        if self.coupling not in COUPLINGS:
            raise ParameterError(f"coupling must be one of {', '.join(COUPLINGS)}, got {self.coupling!r}",
                                 "Chamber.coupling")
        if not isinstance(self.input, str) or not self.input:
            raise ParameterError(f"the input must be a non-empty name, got {self.input!r}", "Chamber.input")
        if not self.L_p > self.L_v:
            raise ParameterError(f"L_p ({self.L_p:g} m) must exceed L_v ({self.L_v:g} m): the passive compartment "
                                 "is a triangle on the bottom film", "Chamber.L_p")

    @property
    def coupling_point(self) -> float:
        """Centre of the passive compartment, m."""
        return self.start + self.L_e + self.L_v / 2

    @property
    def end(self) -> float:
        return self.start + self.L_e + self.L_v

    def electrics(self, relative: bool = False) -> ChamberElectrics:
        names = {f.name for f in fields(ChamberElectrics)}
        cls = RelativeChamberElectrics if relative else ChamberElectrics
        return cls(**{k: getattr(self, k) for k in names})

    def hydraulics(self, K_f: float | None = None, relative: bool = False) -> HydraulicCoupling:
        cls = RelativeHydraulicCoupling if relative else HydraulicCoupling
        return cls(L_p=self.L_p, L_v=self.L_v, K_l=self.K_l, K_f=self.K_f if K_f is None else K_f, eta=self.eta)


def chamber_sequence(chambers: Any, where: str) -> tuple[Chamber, ...]:
    """``chambers`` as a tuple, if it is a list or tuple of :class:`Chamber`.

    Raises
    ------
    ParameterError
        Naming ``where`` (and the index of an item that is no chamber).
    """
    if not isinstance(chambers, (list, tuple)):
        raise ParameterError(f"expected a list of Chamber objects, got {type(chambers).__name__} "
                             f"({chambers!r})"[:120], where)
    for i, c in enumerate(chambers):
        if not isinstance(c, Chamber):
            raise ParameterError(f"expected a Chamber, got {type(c).__name__} ({c!r})"[:120], f"{where}[{i}]")
    return tuple(chambers)


def check_layout(length: float, chambers: Sequence[Chamber], nodes: Sequence[float] | None = None) -> None:
    """Raise :class:`LayoutError` for chambers outside ``[0, length]``, overlapping, or (with
    ``nodes``) without a mesh node at their coupling point. Paths are ``chambers[i]`` (0-based)."""
    tol = POSITION_TOL * length
    for i, c in enumerate(chambers):
        if c.start < -tol or c.end > length + tol:
            raise LayoutError(
                f"chamber spans [{c.start:g}, {c.end:g}] m, outside the beam [0, {length:g}] m",
                f"chambers[{i}].start",
            )
    order = sorted(range(len(chambers)), key=lambda i: chambers[i].start)
    for a, b in zip(order, order[1:]):
        if chambers[b].start < chambers[a].end - tol:
            raise LayoutError(
                f"chamber [{chambers[b].start:g}, {chambers[b].end:g}] m overlaps chambers[{a}] "
                f"[{chambers[a].start:g}, {chambers[a].end:g}] m",
                f"chambers[{b}].start",
            )
    if nodes is not None:
        mesh = np.asarray(nodes, float)
        for i, c in enumerate(chambers):
            if c.coupling == "relative":
                for where, z in (("start", c.start), ("end", c.end)):
                    if np.min(np.abs(mesh - z)) > tol:
                        raise LayoutError(
                            f"no mesh node at the chamber's {where} {z:g} m (a relative coupling takes the "
                            "rotation across the chamber); add it to the nodes or generate the mesh with "
                            "max_element_length", f"chambers[{i}]")
            elif np.min(np.abs(mesh - c.coupling_point)) > tol:
                raise LayoutError(
                    f"no mesh node at the coupling point {c.coupling_point:g} m (start + L_e + L_v/2); "
                    "add it to the nodes or generate the mesh with max_element_length",
                    f"chambers[{i}]",
                )


def mesh_nodes(length: float, chambers: Sequence[Chamber], max_element_length: float) -> tuple[float, ...]:
    """Nodes at 0, ``length``, every chamber start, coupling point and end, no element longer
    than ``max_element_length`` (each interval divided evenly)."""
    for name, value in (("length", length), ("max_element_length", max_element_length)):
        if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value) and value > 0):
            raise ParameterError(f"must be a positive finite length in m, got {value!r}", f"mesh_nodes.{name}")
    tol = POSITION_TOL * length
    points = sorted({0.0, float(length)} | {p for c in chambers for p in (c.start, c.coupling_point, c.end)})
    points = [p for p in points if -tol <= p <= length + tol]
    breaks = [0.0]
    for p in points[1:]:
        if p - breaks[-1] > tol:
            breaks.append(min(p, length))
    breaks[-1] = float(length)
    nodes = [0.0]
    for a, b in zip(breaks, breaks[1:]):
        k = max(1, math.ceil((b - a) / max_element_length * (1 - 1e-12)))
        nodes += list(np.linspace(a, b, k + 1)[1:])
    return tuple(float(z) for z in nodes)


@dataclass(frozen=True)
class Site:
    """Where a chamber meets the structure: at one rotation (``angle``, its torque ``port``), or,
    coupled relatively, across two (``start_*`` and ``end_*``)."""

    port: str = ""
    angle: str = ""
    start_port: str | None = None
    start_angle: str | None = None

    @property
    def relative(self) -> bool:
        return self.start_port is not None


def _attach_chambers(model: Interconnection, chambers: Sequence[Chamber], sites: Sequence[Site],
                     sheet_carries_K_f: bool) -> None:
    """Add every chamber's blocks and wire chamber i to ``sites[i]``: hydraulics <-> the torque
    port(s), both blocks' angles == the structure's rotation(s), electrics read the hydraulics'
    ``l_p``, the voltage port is exposed as the chamber's input."""
    for i, (c, site) in enumerate(zip(chambers, sites), start=1):
        model.add(f"chamber{i}.hydraulics", c.hydraulics(K_f=0.0 if sheet_carries_K_f else None,
                                                          relative=site.relative))
    for i, (c, site) in enumerate(zip(chambers, sites), start=1):
        model.add(f"chamber{i}.electrics", c.electrics(relative=site.relative))
    for i, (c, site) in enumerate(zip(chambers, sites), start=1):
        hyd, el = f"chamber{i}.hydraulics", f"chamber{i}.electrics"
        if site.start_port is not None and site.start_angle is not None:  # relative
            model.connect(f"{hyd}.rotation_start", site.start_port)
            model.connect(f"{hyd}.rotation_end", site.port)
            for block in (hyd, el):
                model.connect(f"{block}.theta_start", site.start_angle)
                model.connect(f"{block}.theta_end", site.angle)
        else:
            model.connect(f"{hyd}.rotation", site.port)
            model.connect(f"{hyd}.theta", site.angle)
            model.connect(f"{el}.theta", site.angle)
        model.connect(f"{el}.l_p", f"{hyd}.l_p")
        model.expose(f"{el}.voltage", c.input)


def turns_across(beam, chamber: Chamber) -> bool:
    """Whether ``chamber`` is wired across two rotations of ``beam`` (relative coupling, not
    starting at the clamp, whose rotation is zero)."""
    return chamber.coupling == "relative" and beam.node_at(chamber.start, POSITION_TOL) != 0


def beam_sites(beam, chambers: Sequence[Chamber]) -> list[Site]:
    """Each chamber's :class:`Site` on a beam: its coupling node, or (relative coupling) the nodes
    at its ends; a chamber starting at the clamp turns with its end only. A relatively coupled
    chamber ends on the node's ``couple`` port, so that a chamber starting there takes ``torque``."""
    sites = []
    for c in chambers:
        if c.coupling == "relative":
            start, end = beam.node_at(c.start, POSITION_TOL), beam.node_at(c.end, POSITION_TOL)
            site = Site(port=f"beam.couple[{end}]", angle=f"beam.psi[{end}]")
            if turns_across(beam, c):
                site = Site(port=site.port, angle=site.angle, start_port=f"beam.torque[{start}]",
                            start_angle=f"beam.psi[{start}]")
            sites.append(site)
        else:
            k = beam.node_at(c.coupling_point, POSITION_TOL)
            sites.append(Site(port=f"beam.torque[{k}]", angle=f"beam.psi[{k}]"))
    return sites


def curling_actuator(
    beam: EulerBernoulliBeam,
    chambers: Sequence[Chamber],
    *,
    tip_force: str | None = "tip_force",
    name: str = "curling-hasel",
) -> Interconnection:
    """The large-scale curling HASEL actuator of Definition 1 as an interconnection graph.

    Parameters
    ----------
    beam : EulerBernoulliBeam
        Its nodes must include every chamber's coupling point.
    chambers : sequence of Chamber
        In any order along the beam, not overlapping; each names its voltage input.
    tip_force : str or None
        Name of the input driving the tip's vertical force (None: no tip input).
    """
    chambers = chamber_sequence(chambers, "curling_actuator.chambers")
    if not hasattr(beam, "nodes") or not hasattr(beam, "tip_port"):
        raise ParameterError(f"expected a beam block (EulerBernoulliBeam, GeometricallyExactBeam), got "
                             f"{type(beam).__name__}", "curling_actuator.beam")
    check_layout(beam.length, chambers, beam.nodes)
    model = Interconnection(name)
    model.add("beam", beam)
    _attach_chambers(model, chambers, beam_sites(beam, chambers), sheet_carries_K_f=False)
    if tip_force:
        model.expose(f"beam.{beam.tip_port}", tip_force)
    return model


def low_scale_actuator(
    chambers: Sequence[Chamber], M_H, b, *, name: str = "low-scale-hasel"
) -> Interconnection:
    """The low-scale model (6): the chambers' blocks on a lumped sheet with inertia ``M_H``
    (kg m^2) and damping ``b`` (N m s/rad); the sheet carries each chamber's ``K_f``."""
    chambers = chamber_sequence(chambers, "low_scale_actuator.chambers")
    for i, c in enumerate(chambers):
        if c.coupling != "absolute":
            raise LayoutError("the low-scale model's chambers each have their own angle: the coupling must be "
                              "absolute", f"chambers[{i}].coupling")
    model = Interconnection(name)
    model.add("sheet", LumpedSheet(K_f=tuple(c.K_f for c in chambers), M_H=M_H, b=b))
    sites = [Site(port=f"sheet.torque[{i}]", angle=f"sheet.theta[{i}]") for i in range(1, len(chambers) + 1)]
    _attach_chambers(model, chambers, sites, sheet_carries_K_f=True)
    return model
