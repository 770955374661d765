"""The IDA-PBC law as data: what the IDA-PBC controller FMU carries (``resources/law.json``) to
run the same law as the in-process loop where no scenario (and no phs_blocks but the FMU's copy)
is at hand: the controller section (every gain), the controlled chambers, their grouping on the
driven inputs and the family of equilibria, or for a shape controller the solved profiles (the
shape reference) and where the measured nodes sit on the strip. :func:`law_from_data` rebuilds
the law.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any, Mapping

import numpy as np

from ..core.errors import ControlError
from ..interconnect import Chamber
from ..simulate.signals import Signal
from .ida_pbc import IdaPbcLaw
from .plant import ChamberModel, Plant
from .spec import ControllerSpec
from .targets import Family, ShapeReference, ShapeTarget

#: The arrays of a :class:`ShapeTarget` that the law uses, as law.json carries them.
SHAPE_FIELDS = ("theta", "torque", "u", "needed", "wanted", "d_theta", "d_torque", "displacement", "normal",
                "d_normal")


def law_data(spec: ControllerSpec, section: Mapping[str, Any], plant: Plant, family: Family | None,
             shape: ShapeReference | None = None) -> dict[str, Any]:
    """The IDA-PBC law of ``spec`` on ``plant`` as JSON-serialisable data.

    Parameters
    ----------
    spec : ControllerSpec
    section : mapping
        ``spec`` as the mapping of a scenario's ``controller`` section (its reference as a signal
        mapping), written into the data as it is.
    plant : Plant
    family : Family or None
        The family of equilibria the law aims along (a tip reference).
    shape : ShapeReference, optional
        The solved shape reference (a shape controller: ``spec.profiles``).

    Raises
    ------
    ControlError
        For another kind than ``ida_pbc``, or a reference without what it needs.
    """
    if spec.kind != "ida_pbc":
        raise ControlError("law_data needs an ida_pbc controller", "controller")
    inputs = [plant.system.input_names[i] for i in plant.driven]
    out: dict[str, Any] = {
        "controller": dict(section, gains=spec.gain_values, family_points=spec.family_points),
        "inputs": inputs, "numbers": [i + 1 for i in plant.chambers],
        "chambers": [asdict(c) for c in plant.model.chambers], "group": list(plant.model.group)}
    if spec.profiles:
        if shape is None or not plant.points:
            raise ControlError("a shape controller's law needs its solved profiles and the measured nodes",
                               "controller.shape")
        out["shape"] = {"times": shape.times.tolist(), "point_s": [p[3] for p in plant.points],
                        "targets": [dict({k: np.asarray(getattr(t, k)).tolist() for k in SHAPE_FIELDS},
                                         tip=t.tip, reachable=t.reachable, message=t.message,
                                         saturated=list(t.saturated), unheld=list(t.unheld))
                                    for t in shape.targets]}
        return out
    if family is None:
        raise ControlError("a tip controller's law needs its family of equilibria", "controller")
    out["family"] = {"u": family.u.tolist(), "tip": family.tip.tolist(), "theta": family.theta.tolist(),
                     "torque": family.torque.tolist(), "u_min": family.u_min, "u_max": family.u_max}
    return out


def law_from_data(data: Mapping[str, Any], reference: Signal) -> IdaPbcLaw:
    """A fresh :class:`~.ida_pbc.IdaPbcLaw` from :func:`law_data`'s mapping and the reference
    (the signal its ``controller.reference`` mapping describes)."""
    c = data["controller"]
    shape = data.get("shape")
    profiles: tuple[tuple[float, tuple[float, ...]], ...] = ()
    if shape is not None:
        profiles = tuple((float(t), tuple(float(a) for a in target["wanted"]))
                         for t, target in zip(shape["times"], shape["targets"]))
    spec = ControllerSpec(kind=c["kind"], reference=reference,
                          gains=tuple((k, float(v)) for k, v in c["gains"].items()), period=float(c["period"]),
                          u_min=float(c["limits"]["u_min"]), u_max=float(c["limits"]["u_max"]),
                          inputs=tuple(c.get("inputs", ())), family_points=int(c["family_points"]),
                          shape_profiles=profiles)
    model = ChamberModel(tuple(Chamber(**ch) for ch in data["chambers"]), tuple(int(g) for g in data["group"]),
                         len(data["inputs"]))
    if shape is not None:
        targets = tuple(ShapeTarget(**{k: np.array(t[k], float) for k in SHAPE_FIELDS}, tip=float(t["tip"]),
                                    reachable=bool(t["reachable"]), message=str(t["message"]),
                                    saturated=tuple(t["saturated"]), unheld=tuple(t["unheld"]))
                        for t in shape["targets"])
        return IdaPbcLaw(spec, model, None, shape=ShapeReference(np.array(shape["times"], float), targets))
    f = data["family"]
    family = Family(np.array(f["u"]), np.array(f["tip"]), np.array(f["theta"]), np.array(f["torque"]),
                    float(f["u_min"]), float(f["u_max"]))
    return IdaPbcLaw(spec, model, family)
