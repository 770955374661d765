"""Complete a pythonfmu model description into one that validators accept.

pythonfmu writes variables and the Outputs list; FMI 2.0 also wants every output in
``ModelStructure/InitialUnknowns``, units declared in ``UnitDefinitions``, and it helps tools to
know that outputs have no direct feedthrough (``dependencies=""``: they are computed in
``fmi2DoStep`` from the state, never from inputs set afterwards). :func:`finish_model_description`
adds those, the units of each variable, provenance under ``VendorAnnotations`` and a GUID that
depends on the content only.
"""

from __future__ import annotations

import uuid
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from xml.dom import minidom

#: phs_blocks unit string -> (FMI unit name, SI base-unit exponents). ``"1"`` means no unit.
UNITS: dict[str, tuple[str, dict[str, int]]] = {
    "m": ("m", {"m": 1}),
    "m2": ("m2", {"m": 2}),
    "m4": ("m4", {"m": 4}),
    "rad": ("rad", {"rad": 1}),
    "s": ("s", {"s": 1}),
    "1/s": ("1/s", {"s": -1}),
    "m/s": ("m/s", {"m": 1, "s": -1}),
    "kg/m3": ("kg/m3", {"kg": 1, "m": -3}),
    "N": ("N", {"kg": 1, "m": 1, "s": -2}),
    "N/m": ("N/m", {"kg": 1, "s": -2}),
    "N m/rad": ("N.m/rad", {"kg": 1, "m": 2, "s": -2, "rad": -1}),
    "N m": ("N.m", {"kg": 1, "m": 2, "s": -2}),
    "rad/s": ("rad/s", {"rad": 1, "s": -1}),
    "Pa": ("Pa", {"kg": 1, "m": -1, "s": -2}),
    "J": ("J", {"kg": 1, "m": 2, "s": -2}),
    "W": ("W", {"kg": 1, "m": 2, "s": -3}),
    "C": ("C", {"s": 1, "A": 1}),
    "A": ("A", {"A": 1}),
    "V": ("V", {"kg": 1, "m": 2, "s": -3, "A": -1}),
    "ohm": ("Ohm", {"kg": 1, "m": 2, "s": -3, "A": -2}),
    "H": ("H", {"kg": 1, "m": 2, "s": -2, "A": -2}),
    "F/m": ("F/m", {"kg": -1, "m": -3, "s": 4, "A": 2}),
    "V/m": ("V/m", {"kg": 1, "m": 1, "s": -3, "A": -1}),
    "V/(m s)": ("V/(m.s)", {"kg": 1, "m": 1, "s": -4, "A": -1}),
    "1": ("", {}),
}



def fmi_unit(unit: str) -> tuple[str, dict[str, int]]:
    """(FMI unit name, SI base-unit exponents) of a phs_blocks unit string: from :data:`UNITS`,
    else derived (a user block's ``"kg m/s"`` -> ``"kg.m/s"``, kg 1, m 1, s -1).

    Raises
    ------
    ValueError
        For a unit that is not (unprefixed) SI.
    """
    if unit in UNITS:
        return UNITS[unit]
    from ..core.units import dimension

    try:
        exponents = dimension(unit)
    except KeyError:
        raise ValueError(f"unit {unit!r} is not an SI unit phs_blocks knows") from None
    base = {k: e for k, e in zip(("kg", "m", "s", "A", "K", "mol", "cd"), exponents) if e}
    return " ".join(unit.split()).replace(" ", "."), base


_ORDER = ("ModelExchange", "CoSimulation", "UnitDefinitions", "TypeDefinitions", "LogCategories",
          "DefaultExperiment", "VendorAnnotations", "ModelVariables", "ModelStructure")


def finish_model_description(
    xml: bytes,
    units: Mapping[str, str],
    *,
    tool: str = "phs_blocks",
    annotations: Mapping[str, str] | None = None,
    attributes: Mapping[str, str] | None = None,
    bounds: Mapping[str, Mapping[str, str]] | None = None,
) -> bytes:
    """Add units, InitialUnknowns, no-feedthrough output dependencies and provenance.

    Parameters
    ----------
    xml : bytes
        A model description as pythonfmu writes it.
    units : mapping
        Variable name -> phs_blocks unit string (:func:`fmi_unit`).
    tool : str
        Name of the ``VendorAnnotations/Tool`` element.
    annotations : mapping, optional
        Attributes of ``<Tool><Provenance .../></Tool>``.
    attributes : mapping, optional
        Attributes to set on ``fmiModelDescription`` (``description``, ``version``, ...).
    bounds : mapping, optional
        Variable name -> attributes of its type element (``min``, ``max``, ``nominal``).

    Returns
    -------
    bytes
        The new model description (UTF-8), with a GUID derived from its content.

    Raises
    ------
    ValueError
        For a unit that is not SI, or an output whose initial is ``exact``.
    """
    root = _parse(xml, attributes)
    variables = root.find("ModelVariables")
    used: dict[str, dict[str, int]] = {}
    outputs: list[int] = []
    for index, sv in enumerate(variables.findall("ScalarVariable"), start=1):
        name = sv.get("name")
        unit = units.get(name, "1")
        try:
            fmi_name, base = fmi_unit(unit)
        except ValueError as err:
            raise ValueError(f"{name}: {err}") from None
        if fmi_name:
            sv[0].set("unit", fmi_name)
            used[fmi_name] = base
        for key, value in (bounds or {}).get(name, {}).items():
            sv[0].set(key, value)
        if sv.get("causality") == "output":
            if sv.get("initial") not in (None, "calculated", "approx"):
                raise ValueError(f"output {name} must have initial 'calculated' or 'approx'")
            sv.set("initial", sv.get("initial") or "calculated")
            outputs.append(index)
        elif sv.get("causality") == "parameter" and sv.get("variability") is None:
            sv.set("variability", "fixed")

    for tag in ("UnitDefinitions", "VendorAnnotations", "ModelStructure"):
        old = root.find(tag)
        if old is not None:
            root.remove(old)
    unit_definitions = ET.Element("UnitDefinitions")
    for fmi_name, base in sorted(used.items()):
        unit = ET.SubElement(unit_definitions, "Unit", name=fmi_name)
        ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in base.items()})
    vendor = ET.Element("VendorAnnotations")
    ET.SubElement(ET.SubElement(vendor, "Tool", name=tool), "Provenance", dict(annotations or {}))
    structure = ET.Element("ModelStructure")
    if outputs:
        block = ET.SubElement(structure, "Outputs")
        for index in outputs:
            ET.SubElement(block, "Unknown", index=str(index), dependencies="")
        block = ET.SubElement(structure, "InitialUnknowns")
        for index in outputs:
            ET.SubElement(block, "Unknown", index=str(index))
    children = [c for c in root if c.tag != "ModelVariables"]
    for c in list(root):
        root.remove(c)
    for element in sorted([*children, unit_definitions, vendor, variables, structure],
                          key=lambda e: _ORDER.index(e.tag)):
        root.append(element)
    if used == {}:
        root.remove(unit_definitions)
    root.set("guid", f"{{{uuid.uuid5(uuid.NAMESPACE_URL, ET.tostring(_without_guid(root)).decode())}}}")
    return minidom.parseString(ET.tostring(root, encoding="UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")


def _parse(xml: bytes, attributes: Mapping[str, str] | None) -> ET.Element:
    """The description without pythonfmu's indentation (the result is indented anew), with
    ``attributes`` set on its root."""
    root = ET.fromstring(xml)
    for element in root.iter():
        if element.text is not None and not element.text.strip():
            element.text = None
        element.tail = None
    for key, value in (attributes or {}).items():
        root.set(key, value)
    return root


def _without_guid(root: ET.Element) -> ET.Element:
    copy = ET.fromstring(ET.tostring(root))
    for key in ("guid", "generationDateAndTime"):
        copy.attrib.pop(key, None)
    return copy


def finish_model_description3(
    xml: bytes,
    *,
    tool: str = "phs_blocks",
    annotations: Mapping[str, str] | None = None,
    attributes: Mapping[str, str] | None = None,
    bounds: Mapping[str, Mapping[str, str]] | None = None,
) -> bytes:
    """The FMI 3.0 counterpart of :func:`finish_model_description` for pythonfmu3's
    description (which declares the units itself): attributes, ``min``/``nominal``, outputs
    without direct feedthrough (``dependencies=""``) also as ``InitialUnknown``, provenance
    under ``Annotations/Annotation[@type=tool]`` and an ``instantiationToken`` from the content.
    """
    root = _parse(xml, attributes)
    variables = root.find("ModelVariables")
    outputs = []
    for element in variables:
        for key, value in (bounds or {}).get(element.get("name"), {}).items():
            element.set(key, value)
        if element.get("causality") == "output":
            outputs.append(element.get("valueReference"))
    for tag in ("Annotations", "ModelStructure"):
        old = root.find(tag)
        if old is not None:
            root.remove(old)
    structure = ET.SubElement(root, "ModelStructure")
    for vr in outputs:
        ET.SubElement(structure, "Output", valueReference=vr, dependencies="")
    for vr in outputs:
        ET.SubElement(structure, "InitialUnknown", valueReference=vr, dependencies="")
    block = ET.SubElement(root, "Annotations")
    ET.SubElement(ET.SubElement(block, "Annotation", type=tool), "Provenance", dict(annotations or {}))
    copy = ET.fromstring(ET.tostring(root))
    for key in ("instantiationToken", "generationDateAndTime"):
        copy.attrib.pop(key, None)
    root.set("instantiationToken", f"{{{uuid.uuid5(uuid.NAMESPACE_URL, ET.tostring(copy).decode())}}}")
    return minidom.parseString(ET.tostring(root, encoding="UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")
