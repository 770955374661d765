"""The law a controller FMU carries (``resources/law.json``), from a scenario's ``controller``
section, and the law it runs from that data: the PI law's gains, limits and period, or the
IDA-PBC law with its plant model and family of equilibria (:mod:`phs_blocks.control.law_data`).
The laws themselves are those of :mod:`phs_blocks.control`, which the FMU carries a copy of."""

from __future__ import annotations

from typing import Any, Mapping

from ..control import ControllerSpec, IdaPbcLaw, equilibrium_family, law_data, law_from_data, shape_reference
from ..control.pi import PI_GAINS
from ..core.errors import ControlError
from ..scenario.simulation import controller_plant
from ..scenario.spec import Scenario
from ..scenario.yaml_io import controller_to_dict
from ..scenario.signal_section import parse_signal
from ..simulate.signals import Constant

#: The file in the FMU's resources.
LAW_FILE = "law.json"

#: Variable name -> unit of the PI controller FMU.
PI_UNITS = {"reference": "m", "measurement": "m", "u": "V", "error": "m", "integral": "V",
            "Kp": "V/m", "Ki": "V/(m s)", "Kt": "1/s", "u_min": "V", "u_max": "V"}

#: The IDA-PBC controller FMU's measurements of each controlled chamber, and their units.
MEASURED = (("theta", "rad"), ("l_p", "m"), ("i_L", "A"), ("V", "V"))
#: A shape controller's too: the position of each controlled chamber's measured node.
MEASURED_SHAPE = (("x", "m"), ("y", "m"))


def measured(law: Mapping[str, Any]) -> tuple[tuple[str, str], ...]:
    """The per-chamber measurements of the IDA-PBC controller FMU of ``law`` (``law.json``)."""
    return MEASURED + (MEASURED_SHAPE if "shape" in law else ())


def ida_pbc_units(law: dict[str, Any]) -> dict[str, str]:
    """Variable name -> unit of the IDA-PBC controller FMU of ``law`` (``law.json``)."""
    out = {"tip_deflection": "m", "reference": "m", "xi": "m"}
    for kind, unit in measured(law):
        out.update({f"{kind}_{n}": unit for n in law["numbers"]})
    out.update({name: "V" for name in law["inputs"]})
    return out


#: The PI law when the scenario has no ``controller`` section: the default gains, 0-1000 V, 20 ms.
PI_DEFAULTS = ControllerSpec(kind="pi", period=0.02)


def controller_spec(scenario: Scenario | None, kind: str | None = None) -> ControllerSpec:
    """The controller a controller FMU of ``scenario`` runs: its ``controller`` section; for
    ``kind="pi"`` without one, :data:`PI_DEFAULTS` (the PI law needs no plant model).

    Raises
    ------
    ControlError
        For a kind the section does not have, or ``ida_pbc`` without a section.
    """
    spec = scenario.controller if scenario is not None else None
    if spec is None:
        if kind == "pi":
            return PI_DEFAULTS
        raise ControlError("the scenario has no controller section (docs/control.md); give one, or build the PI "
                           "controller with its default gains (--controller pi)", "controller")
    if kind is not None and spec.kind != kind:
        raise ControlError(f"the scenario's controller is {spec.kind!r}, not {kind!r}", "controller.kind")
    return spec


def controller_data(scenario: Scenario | None, kind: str | None = None) -> dict[str, Any]:
    """What a controller FMU carries as ``law.json``: for ``pi``, the section (gains, limits,
    period); for ``ida_pbc``, the law on the scenario's plant (:func:`phs_blocks.control.law_data`).

    Raises
    ------
    ControlError
        As :func:`controller_spec`.
    """
    spec = controller_spec(scenario, kind)
    section = dict(controller_to_dict(spec), gains=spec.gain_values, family_points=spec.family_points)
    if spec.kind == "pi":
        return {"controller": section}
    assert scenario is not None
    system = scenario.build()
    plant = controller_plant(scenario, system, spec.inputs)
    if spec.profiles:
        return law_data(spec, section, plant, None, shape_reference(plant, spec.profiles, spec.u_min, spec.u_max))
    family = equilibrium_family(plant, spec.u_max, spec.family_points, spec.u_min)
    return law_data(spec, section, plant, family)


def ida_pbc_law(data: Mapping[str, Any]) -> IdaPbcLaw:
    """A fresh IDA-PBC law from :func:`controller_data`'s mapping."""
    c = data["controller"]
    reference = parse_signal(c["reference"], "controller.reference") if "reference" in c else Constant(0.0)
    return law_from_data(data, reference)


def pi_gains(data: Mapping[str, Any]) -> dict[str, float]:
    """``Kp``, ``Ki``, ``Kt``, ``u_min``, ``u_max`` (the PI FMU's parameters' start values) and
    ``period`` from :func:`controller_data`'s mapping."""
    c = data["controller"]
    gains = {**PI_GAINS, **c["gains"]}
    return {"Kp": float(gains["Kp"]), "Ki": float(gains["Ki"]), "Kt": float(gains["Kt"]),
            "u_min": float(c["limits"]["u_min"]), "u_max": float(c["limits"]["u_max"]), "period": float(c["period"])}
