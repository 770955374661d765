"""The ``controller`` section of a scenario, read into a :class:`~phs_blocks.control.ControllerSpec`
with the key path and line of what is wrong (the controller itself is :mod:`phs_blocks.control`)."""

from __future__ import annotations

from typing import Sequence

from ..control import DEFAULT_GAINS, KINDS, ControllerSpec
from ..control.spec import MAX_FAMILY_POINTS, MIN_FAMILY_POINTS
from ..core.errors import ControlError
from ..interconnect import Chamber
from ..simulate.signals import Constant
from .schema import Reader
from .signal_section import read_signal

_KEYS = {"kind", "reference", "gains", "limits", "period", "inputs", "family_points", "shape"}


def parse_controller(r: Reader, chambers: Sequence[Chamber], has_beam: bool, source: str | None) -> ControllerSpec:
    """The ``controller`` section ``r`` reads, for a scenario with these chambers.

    Raises
    ------
    ScenarioError
        With the key path (``controller.gains.k_D``) and line.
    """
    r.allow(_KEYS)
    if not has_beam:
        r.fail("tip control needs a beam (the low-scale model has no tip)")
    kind = r.string("kind", "ida_pbc")
    if kind not in KINDS:
        r.fail(f"unknown controller kind {kind!r} (kinds: {', '.join(KINDS)})", "kind")
    shape: tuple[float, ...] = ()
    if r.has("shape"):
        if r.has("reference"):
            r.fail("give a tip 'reference' or a 'shape', not both", "shape")
        if kind != "ida_pbc":
            r.fail("a shape is held by the ida_pbc controller only", "shape")
        shape = r.numbers("shape")
        if not shape:
            r.fail("expected one angle (rad) per controlled chamber", "shape")
        reference = Constant(0.0)
    else:
        reference = read_signal(r.mapping("reference", required=True), source)
    gains = []
    section = r.mapping("gains")
    if section is not None:
        known = DEFAULT_GAINS[kind]
        for key in section.data:
            if key not in known:
                section.fail(f"{kind} has no gain {key!r} (gains: {', '.join(known)})", key)
            gains.append((key, section.number(key, nonnegative=True)))
    limits = r.mapping("limits")
    u_min, u_max = 0.0, 1000.0
    if limits is not None:
        limits.allow({"u_min", "u_max"})
        u_min = limits.number("u_min", 0.0, nonnegative=True)
        u_max = limits.number("u_max", 1000.0, positive=True)
        if not u_max > u_min:
            limits.fail(f"u_max ({u_max:g} V) must exceed u_min ({u_min:g} V)", "u_max")
        limits.finish()
    period = r.number("period", 0.005, positive=True)
    inputs: tuple[str, ...] = ()
    if r.has("inputs"):
        value = r.raw("inputs")
        if not (isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value)):
            r.fail("expected a list of input names, e.g. [u_H]", "inputs")
        chamber_inputs = {c.input for c in chambers}
        for name in value:
            if name not in chamber_inputs:
                r.fail(f"input {name!r} drives no chamber (chamber inputs: {', '.join(sorted(chamber_inputs))})",
                       "inputs")
        inputs = tuple(value)
    if shape:
        controlled = [c for c in chambers if not inputs or c.input in inputs]
        if len(shape) != len(controlled):
            r.fail(f"{len(shape)} angles for {len(controlled)} controlled chambers", "shape")
        if len({c.input for c in controlled}) != len(controlled):
            r.fail("a shape needs one input per controlled chamber (chambers sharing a voltage hold only the "
                   "shapes of the tip family: give a tip 'reference')", "shape")
    points = r.raw("family_points", 17)
    if isinstance(points, bool) or not isinstance(points, int) or not MIN_FAMILY_POINTS <= points <= MAX_FAMILY_POINTS:
        shown = repr(points) if not isinstance(points, int) or abs(points) < 10**20 else \
            f"a {len(str(abs(points)))}-digit integer"
        r.fail(f"family_points must be a whole number from {MIN_FAMILY_POINTS} to {MAX_FAMILY_POINTS}, got {shown}",
               "family_points")
    r.finish()
    try:
        return ControllerSpec(kind=kind, reference=reference, gains=tuple(gains), period=period, u_min=u_min,
                              u_max=u_max, inputs=inputs, family_points=points, shape=shape)
    except ControlError as err:
        r.fail(err.message, "gains" if "gain" in err.message else None)
