"""The IDA-PBC law as data: what the IDA-PBC controller FMU carries (``resources/law.json``) to
run the same law as the in-process loop where no scenario (and no phs_blocks but the FMU's copy)
is at hand: the controller section (every gain), the controlled chambers, their grouping on the
driven inputs and the family of equilibria. :func:`law_from_data` rebuilds the law.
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
from .targets import Family


def law_data(spec: ControllerSpec, section: Mapping[str, Any], plant: Plant, family: Family) -> dict[str, Any]:
    """The IDA-PBC law of ``spec`` on ``plant`` as JSON-serialisable data.

    Parameters
    ----------
    spec : ControllerSpec
    section : mapping
        ``spec`` as the mapping of a scenario's ``controller`` section (its reference as a signal
        mapping), written into the data as it is.
    plant : Plant
    family : Family
        The family of equilibria the law aims along.

    Raises
    ------
    ControlError
        For another kind than ``ida_pbc``, or a shape reference (shape control runs in process).
    """
    if spec.kind != "ida_pbc":
        raise ControlError("law_data needs an ida_pbc controller", "controller")
    if spec.shape:
        raise ControlError("the controller FMU follows a tip reference; shape control runs in process", "controller")
    inputs = [plant.system.input_names[i] for i in plant.driven]
    return {"controller": dict(section, gains=spec.gain_values, family_points=spec.family_points),
            "inputs": inputs, "numbers": [i + 1 for i in plant.chambers],
            "chambers": [asdict(c) for c in plant.model.chambers], "group": list(plant.model.group),
            "family": {"u": family.u.tolist(), "tip": family.tip.tolist(), "theta": family.theta.tolist(),
                       "torque": family.torque.tolist(), "u_min": family.u_min, "u_max": family.u_max}}


def law_from_data(data: Mapping[str, Any], reference: Signal) -> IdaPbcLaw:
    """A fresh :class:`~.ida_pbc.IdaPbcLaw` from :func:`law_data`'s mapping and the reference
    (the signal its ``controller.reference`` mapping describes)."""
    c = data["controller"]
    spec = ControllerSpec(kind=c["kind"], reference=reference,
                          gains=tuple((k, float(v)) for k, v in c["gains"].items()), period=float(c["period"]),
                          u_min=float(c["limits"]["u_min"]), u_max=float(c["limits"]["u_max"]),
                          inputs=tuple(c.get("inputs", ())), family_points=int(c["family_points"]))
    model = ChamberModel(tuple(Chamber(**ch) for ch in data["chambers"]), tuple(int(g) for g in data["group"]),
                         len(data["inputs"]))
    f = data["family"]
    family = Family(np.array(f["u"]), np.array(f["tip"]), np.array(f["theta"]), np.array(f["torque"]),
                    float(f["u_min"]), float(f["u_max"]))
    return IdaPbcLaw(spec, model, family)
