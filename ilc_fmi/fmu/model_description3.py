"""modelDescription.xml and sources/buildDescription.xml of the FMI 3.0 edition, from the same variable table
as the FMI 2.0 edition: every vector x[1]..x[n] is one Float64 array `x` (value reference of x[1]), Integer
becomes Int32, and the time is the independent variable at value reference 0."""

from lxml import etree

from .model_description import (
    LOG_CATEGORIES,
    VERSION,
    _number,
    append_log_categories,
    append_unit_definitions,
    description,
)
from .plant.variables import STEP_SIZE, STOP_TIME, TYPES, UNITS, array_variables, model_identifier, model_variables

_ELEMENT = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
TIME_VR = 0


def _start(arm, a) -> str | None:
    """The start attribute: one value, or the array's values separated by spaces."""
    if a.first.start is None:
        return None
    scalars = [v for v in model_variables(arm) if a.first.vr <= v.vr < a.first.vr + a.count and v.type == a.first.type]
    return " ".join(_number(v.start) for v in scalars)


def _variable(arm, a, vr_of: dict[str, int]) -> etree._Element:
    v = a.first
    attributes = {"name": a.name, "valueReference": str(v.vr),
                  "description": v.description.rsplit(", joint", 1)[0].rsplit(", link", 1)[0],
                  "causality": v.causality, "variability": v.variability}
    if v.initial and v.causality != "input":
        attributes["initial"] = v.initial
    if v.declared_type:
        attributes["declaredType"] = v.declared_type
    if v.unit:
        attributes["unit"] = v.unit
    start = _start(arm, a)
    if start is not None:
        attributes["start"] = start
    if v.min is not None:
        attributes["min"] = _number(v.min)
    if v.max is not None:
        attributes["max"] = _number(v.max)
    if v.derivative_of:
        attributes["derivative"] = str(vr_of[v.derivative_of])
    element = etree.Element(_ELEMENT[v.type], attributes)
    if a.count > 1:
        etree.SubElement(element, "Dimension", start=str(a.count))
    return element


def _structure(vr_of: dict[str, int]) -> etree._Element:
    structure = etree.Element("ModelStructure")
    for name in ("q", "qd"):  # the outputs are the states: no direct dependence on any known
        etree.SubElement(structure, "Output", valueReference=str(vr_of[name]), dependencies="")
    # der(q) = qd; der(qd) depends on the states, the inputs and time (the platform motion): all knowns.
    etree.SubElement(structure, "ContinuousStateDerivative", valueReference=str(vr_of["der(q)"]),
                     dependencies=str(vr_of["qd"]), dependenciesKind="constant")
    etree.SubElement(structure, "ContinuousStateDerivative", valueReference=str(vr_of["der(qd)"]))
    # In Co-Simulation the initial q is the encoder's reading of q0 (Model Exchange: q0 itself).
    initial = {"q": ("q0", "encoder_resolution"), "qd": ("qd0",), "der(q)": ("qd0",), "der(qd)": None}
    for name, depends_on in initial.items():
        attributes = {"valueReference": str(vr_of[name])}
        if depends_on:
            knowns = sorted(vr_of[known] for known in depends_on)
            attributes.update(dependencies=" ".join(map(str, knowns)),
                              dependenciesKind=" ".join(["dependent"] * len(knowns)))
        etree.SubElement(structure, "InitialUnknown", attributes)
    return structure


def model_description3_xml(arm, token: str, source_files) -> bytes:
    """The complete FMI 3.0 modelDescription.xml of the arm's plant for the given instantiation token
    (source_files: unused here, FMI 3.0 lists them in sources/buildDescription.xml)."""
    del source_files
    arrays = array_variables(arm)
    vr_of = {a.name: a.first.vr for a in arrays}
    vr_of.update({f"{a.name}[1]": a.first.vr for a in arrays})
    root = etree.Element("fmiModelDescription", {
        "fmiVersion": "3.0",
        "modelName": model_identifier(arm),
        "instantiationToken": token,
        "description": description(arm),
        "version": VERSION,
        "license": "MIT",
        "generationTool": f"ilc-fmi {VERSION}",
        "variableNamingConvention": "structured",
    })
    common = {"modelIdentifier": model_identifier(arm, "3.0"), "canGetAndSetFMUState": "true",
              "canSerializeFMUState": "true"}
    etree.SubElement(root, "ModelExchange", dict(common, needsCompletedIntegratorStep="false"))
    etree.SubElement(root, "CoSimulation", dict(common, canHandleVariableCommunicationStepSize="true"))

    append_unit_definitions(root, UNITS)
    types = etree.SubElement(root, "TypeDefinitions")
    for name, (quantity, unit, display_unit) in TYPES.items():
        attributes = {"name": name, "quantity": quantity, "unit": unit}
        if display_unit:
            attributes["displayUnit"] = display_unit
        etree.SubElement(types, "Float64Type", attributes)
    append_log_categories(root, LOG_CATEGORIES)
    etree.SubElement(root, "DefaultExperiment", startTime="0", stopTime=repr(STOP_TIME), stepSize=repr(STEP_SIZE))

    variables = etree.SubElement(root, "ModelVariables")
    etree.SubElement(variables, "Float64", name="time", valueReference=str(TIME_VR), causality="independent",
                     variability="continuous", description="Simulation time")
    for a in arrays:
        variables.append(_variable(arm, a, vr_of))
    root.append(_structure(vr_of))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def build_description_xml(arm, source_files) -> bytes:
    """sources/buildDescription.xml: how to compile the sources (FMI 3.0, section 2.5.1)."""
    root = etree.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = etree.SubElement(root, "BuildConfiguration", modelIdentifier=model_identifier(arm, "3.0"))
    files = etree.SubElement(configuration, "SourceFileSet", language="C99")
    for name in source_files:
        etree.SubElement(files, "SourceFile", name=name)
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
