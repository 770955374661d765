"""The ``controller`` section of a scenario, read into a :class:`~phs_blocks.control.ControllerSpec`
with the key path and line of what is wrong (the controller itself is :mod:`phs_blocks.control`)."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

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
    profiles: tuple[tuple[float, tuple[float, ...]], ...] = ()
    if r.has("shape"):
        if r.has("reference"):
            r.fail("give a tip 'reference' or a 'shape', not both", "shape")
        if kind != "ida_pbc":
            r.fail("a shape is held by the ida_pbc controller only", "shape")
        entries = r.items("shape")
        if entries and all(isinstance(item, Mapping) for _, item, _ in entries):
            profiles = _profiles(r, entries)
        else:
            shape = r.numbers("shape") or ()
            if not shape:
                r.fail("expected one angle (rad) per controlled chamber, or a list of {t, angles} profiles", "shape")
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
    controlled = [c for c in chambers if not inputs or c.input in inputs]
    if shape and len(shape) != len(controlled):
        r.fail(f"{len(shape)} angles for {len(controlled)} controlled chambers", "shape")
    for k, (_, angles) in enumerate(profiles):
        if len(angles) != len(controlled):
            r.fail(f"{len(angles)} angles for {len(controlled)} controlled chambers", f"shape[{k}].angles")
    points = r.raw("family_points", 17)
    if isinstance(points, bool) or not isinstance(points, int) or not MIN_FAMILY_POINTS <= points <= MAX_FAMILY_POINTS:
        shown = repr(points) if not isinstance(points, int) or abs(points) < 10**20 else \
            f"a {len(str(abs(points)))}-digit integer"
        r.fail(f"family_points must be a whole number from {MIN_FAMILY_POINTS} to {MAX_FAMILY_POINTS}, got {shown}",
               "family_points")
    r.finish()
    try:
        return ControllerSpec(kind=kind, reference=reference, gains=tuple(gains), period=period, u_min=u_min,
                              u_max=u_max, inputs=inputs, family_points=points, shape=shape,
                              shape_profiles=profiles)
    except ControlError as err:
        r.fail(err.message, "gains" if "gain" in err.message else None)


def _profiles(r: Reader, entries: list[tuple[int, Any, int | None]]) -> tuple[tuple[float, tuple[float, ...]], ...]:
    """``shape: [{t: 0, angles: [...]}, {t: 1.0, angles: [...]}]``: the profiles of a morph."""
    out: list[tuple[float, tuple[float, ...]]] = []
    for k, item, line in entries:
        entry = Reader(item, r.key_path(f"shape[{k}]"), r.source, line).allow({"t", "angles"})
        t = entry.number("t", required=True, nonnegative=True)
        angles = entry.numbers("angles", required=True) or ()
        entry.finish()
        if not angles:
            entry.fail("expected one angle (rad) per controlled chamber", "angles")
        if out and t is not None and t < out[-1][0]:
            entry.fail(f"the profiles' times must not decrease ({t:g} s after {out[-1][0]:g} s)", "t")
        out.append((float(t or 0.0), angles))
    return tuple(out)
