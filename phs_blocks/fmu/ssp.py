"""System Structure and Parameterization (SSP 1.0) packages of FMUs: :func:`write_ssp`.

An ``.ssp`` is a zip holding ``SystemStructure.ssd`` and the FMUs under ``resources/``. The SSD
lists each FMU as a component with the connectors that are connected or parameterised, the
connections, each component's parameter values (``ssd:ParameterBindings`` with inline
``ssv:ParameterSet``), and the default experiment. OSP libcosim's own annotations give the
fixed-step master's base step and each component's step (``osp:FixedStepAlgorithm``,
``osp:StepSizeHint``); other importers ignore them. Pure standard library: reading the FMUs'
model descriptions needs no FMI package.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OSP_ANNOTATION = "com.opensimulationplatform"


def _variables(fmu: Path) -> dict[str, tuple[str, str]]:
    """Name -> (causality, type element) of the FMU's variables (FMI 2.0 or 3.0)."""
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    out = {}
    for v in root.find("ModelVariables"):
        if v.tag == "ScalarVariable":  # FMI 2.0: the type is the child element
            out[v.get("name")] = (v.get("causality", "local"), v[0].tag)
        else:  # FMI 3.0: the element is the type (Float64, Boolean, ...)
            out[v.get("name")] = (v.get("causality", "local"), "Real" if v.tag.startswith("Float") else v.tag)
    return out


def write_ssp(
    path: str | Path,
    components: Mapping[str, str | Path],
    connections: Sequence[tuple[str, str, str, str]],
    *,
    parameters: Mapping[str, Mapping[str, float | bool]] | None = None,
    base_step: float,
    step_sizes: Mapping[str, float] | None = None,
    stop_time: float | None = None,
    name: str = "system",
) -> Path:
    """Write an SSP 1.0 package of FMUs.

    Parameters
    ----------
    path : path
        The ``.ssp`` file to write.
    components : mapping
        Component name -> FMU file (copied into the package as ``resources/<name>.fmu``).
    connections : sequence of (component, output, component, input)
    parameters : mapping, optional
        Component name -> {parameter or input: value} (its parameter binding).
    base_step : float
        Communication step of a fixed-step master, s (OSP annotation).
    step_sizes : mapping, optional
        Component name -> its own step, a multiple of ``base_step`` (OSP annotation).
    stop_time : float, optional
        The default experiment's stop time, s.
    name : str
        The system's name.

    Returns
    -------
    Path

    Raises
    ------
    ValueError
        If a connection or parameter names a component or variable that does not exist, or
        connects variables of the wrong causality.
    """
    path = Path(path)
    for prefix, uri in (("ssd", SSD), ("ssc", SSC), ("ssv", SSV), ("osp", OSP)):
        ET.register_namespace(prefix, uri)
    d = lambda tag: f"{{{SSD}}}{tag}"  # noqa: E731
    c = lambda tag: f"{{{SSC}}}{tag}"  # noqa: E731
    v = lambda tag: f"{{{SSV}}}{tag}"  # noqa: E731
    parameters = {k: dict(p) for k, p in (parameters or {}).items()}
    variables = {comp: _variables(Path(fmu)) for comp, fmu in components.items()}
    used: dict[str, dict[str, None]] = {comp: {} for comp in components}
    for start, output, end, input_ in connections:
        for comp, var, wanted in ((start, output, ("output",)), (end, input_, ("input", "parameter"))):
            if comp not in variables:
                raise ValueError(f"connection {start}.{output} -> {end}.{input_}: no component {comp!r}")
            causality = variables[comp].get(var, (None,))[0]
            if causality not in wanted:
                raise ValueError(f"connection {start}.{output} -> {end}.{input_}: {comp}.{var} is "
                                 f"{'missing' if causality is None else 'an ' + causality}")
            used[comp][var] = None
    for comp, values in parameters.items():
        if comp not in variables:
            raise ValueError(f"parameters of {comp!r}: no such component")
        for var in values:
            if variables[comp].get(var, (None,))[0] not in ("parameter", "input"):
                raise ValueError(f"parameter {comp}.{var}: the FMU has no such parameter or input")
            used[comp][var] = None

    root = ET.Element(d("SystemStructureDescription"), version="1.0", name=name)
    system = ET.SubElement(root, d("System"), name=name)
    elements = ET.SubElement(system, d("Elements"))
    for comp in components:
        element = ET.SubElement(elements, d("Component"), name=comp, type="application/x-fmu-sharedlibrary",
                                source=f"resources/{comp}.fmu")
        connectors = ET.SubElement(element, d("Connectors"))
        for var in used[comp]:
            causality, kind = variables[comp][var]
            connector = ET.SubElement(connectors, d("Connector"), name=var, kind=causality)
            ET.SubElement(connector, c(kind if kind in ("Real", "Integer", "Boolean", "String") else "Real"))
        if parameters.get(comp):
            binding = ET.SubElement(ET.SubElement(element, d("ParameterBindings")), d("ParameterBinding"))
            parameter_set = ET.SubElement(ET.SubElement(binding, d("ParameterValues")), v("ParameterSet"),
                                          version="1.0", name=f"{comp}_parameters")
            block = ET.SubElement(parameter_set, v("Parameters"))
            for var, value in parameters[comp].items():
                kind = variables[comp][var][1]
                item = ET.SubElement(block, v("Parameter"), name=var)
                if kind == "Boolean":
                    ET.SubElement(item, v("Boolean"), value="true" if value else "false")
                else:
                    ET.SubElement(item, v("Real"), value=repr(float(value)))
        if step_sizes and comp in step_sizes:
            annotation = ET.SubElement(ET.SubElement(element, d("Annotations")), c("Annotation"),
                                       type=OSP_ANNOTATION)
            ET.SubElement(annotation, f"{{{OSP}}}StepSizeHint", value=repr(float(step_sizes[comp])))
    block = ET.SubElement(system, d("Connections"))
    for start, output, end, input_ in connections:
        ET.SubElement(block, d("Connection"), startElement=start, startConnector=output, endElement=end,
                      endConnector=input_)
    experiment = ET.SubElement(root, d("DefaultExperiment"), startTime="0.0",
                               **({"stopTime": repr(float(stop_time))} if stop_time is not None else {}))
    annotation = ET.SubElement(ET.SubElement(experiment, d("Annotations")), c("Annotation"), type=OSP_ANNOTATION)
    algorithm = ET.SubElement(annotation, f"{{{OSP}}}Algorithm")
    ET.SubElement(algorithm, f"{{{OSP}}}FixedStepAlgorithm", baseStepSize=repr(float(base_step)))
    ET.indent(root)
    ssd = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    partial = path.with_name(path.name + ".partial")
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("SystemStructure.ssd", ssd)
            for comp, fmu in components.items():
                z.write(fmu, f"resources/{comp}.fmu")
        partial.replace(path)
    finally:
        partial.unlink(missing_ok=True)
    return path
