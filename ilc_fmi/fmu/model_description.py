"""modelDescription.xml of the plant FMU, generated from the variable table."""

from importlib.metadata import version

from lxml import etree

from .plant.variables import STEP_SIZE, STOP_TIME, TYPES, UNITS, Variable, model_identifier, model_variables

VERSION = version("ilc-fmi")


def description(arm) -> str:
    return (f"{arm.title} rigid-body dynamics with joint torque input, optional friction, armature, "
            "payload, torque saturation and a seeded mobile-platform disturbance")


def _number(value) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return repr(float(value))


def _structure(variables: tuple[Variable, ...], n: int) -> etree._Element:
    index = {v.name: i for i, v in enumerate(variables, start=1)}
    joints = range(1, n + 1)
    structure = etree.Element("ModelStructure")
    # The outputs are the states themselves: no direct dependence on any known (as the Reference FMUs put it).
    outputs = etree.SubElement(structure, "Outputs")
    for name in [f"q[{i}]" for i in joints] + [f"qd[{i}]" for i in joints]:
        etree.SubElement(outputs, "Unknown", index=str(index[name]), dependencies="")
    # der(q) = qd exactly; der(qd) depends on the states, the inputs and, through the platform motion, on
    # time, which FMI 2.0 can only express by leaving the dependencies out (= all knowns).
    derivatives = etree.SubElement(structure, "Derivatives")
    for i in joints:
        etree.SubElement(derivatives, "Unknown", index=str(index[f"der(q[{i}])"]),
                         dependencies=str(index[f"qd[{i}]"]), dependenciesKind="constant")
    for i in joints:
        etree.SubElement(derivatives, "Unknown", index=str(index[f"der(qd[{i}])"]))
    # In Co-Simulation the initial q is the encoder's reading of q0 (Model Exchange: q0 itself).
    initial = etree.SubElement(structure, "InitialUnknowns")
    unknowns = {}
    for i in joints:
        unknowns[f"q[{i}]"] = (f"q0[{i}]", "encoder_resolution")
        unknowns[f"qd[{i}]"] = (f"qd0[{i}]",)
        unknowns[f"der(q[{i}])"] = (f"qd0[{i}]",)
        unknowns[f"der(qd[{i}])"] = None
    for name in sorted(unknowns, key=index.get):
        attributes = {"index": str(index[name])}
        if unknowns[name]:
            knowns = sorted(index[known] for known in unknowns[name])
            attributes.update(dependencies=" ".join(map(str, knowns)),
                              dependenciesKind=" ".join(["dependent"] * len(knowns)))
        etree.SubElement(initial, "Unknown", attributes)
    return structure


def scalar_variable(v: Variable, names: dict[str, int]) -> etree._Element:
    """The <ScalarVariable> of v; `names` gives the index of each variable (for derivative=)."""
    attributes = {"name": v.name, "valueReference": str(v.vr), "description": v.description,
                  "causality": v.causality, "variability": v.variability}
    if v.initial and v.causality not in ("input", "independent"):
        attributes["initial"] = v.initial
    element = etree.Element("ScalarVariable", attributes)
    typed = {}
    if v.declared_type:
        typed["declaredType"] = v.declared_type
    if v.unit:
        typed["unit"] = v.unit
    if v.start is not None:
        typed["start"] = _number(v.start)
    if v.min is not None:
        typed["min"] = _number(v.min)
    if v.max is not None:
        typed["max"] = _number(v.max)
    if v.derivative_of:
        typed["derivative"] = str(names[v.derivative_of])
    etree.SubElement(element, v.type, typed)
    return element


LOG_CATEGORIES = {
    "logStatusError": "Calls that return an error",
    "logStatusDiscard": "Numerical failures: a state or derivative that is no longer finite",
    "logInfo": "Instantiation, initialization, reset",
}


def append_unit_definitions(root, units) -> None:
    """<UnitDefinitions> for `units` (name -> (SI base-unit exponents, display units as name -> factor)), the
    same element in FMI 2.0 and 3.0."""
    element = etree.SubElement(root, "UnitDefinitions")
    for name, (exponents, display) in units.items():
        unit = etree.SubElement(element, "Unit", name=name)
        etree.SubElement(unit, "BaseUnit", {k: str(e) for k, e in exponents.items()})
        for display_name, factor in display.items():
            etree.SubElement(unit, "DisplayUnit", name=display_name, factor=repr(factor))


def append_log_categories(root, categories) -> None:
    """<LogCategories> for `categories` (name -> description)."""
    element = etree.SubElement(root, "LogCategories")
    for name, text in categories.items():
        etree.SubElement(element, "Category", name=name, description=text)


def model_description_xml(arm, guid: str, source_files) -> bytes:
    """The complete FMI 2.0 modelDescription.xml of the arm's plant for the given GUID and C source files."""
    variables = model_variables(arm)
    root = etree.Element("fmiModelDescription", {
        "fmiVersion": "2.0",
        "modelName": model_identifier(arm),
        "guid": guid,
        "description": description(arm),
        "version": VERSION,
        "license": "MIT",
        "generationTool": f"ilc-fmi {VERSION}",
        "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0",
    })
    common = {"modelIdentifier": model_identifier(arm), "needsExecutionTool": "false",
              "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
              "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true",
              "providesDirectionalDerivative": "false"}
    me = etree.SubElement(root, "ModelExchange", dict(common, completedIntegratorStepNotNeeded="true"))
    cs = etree.SubElement(root, "CoSimulation", dict(
        common, canHandleVariableCommunicationStepSize="true", canInterpolateInputs="false",
        maxOutputDerivativeOrder="0", canRunAsynchronuously="false"))
    for interface in (me, cs):
        files = etree.SubElement(interface, "SourceFiles")
        for name in source_files:
            etree.SubElement(files, "File", name=name)

    append_unit_definitions(root, UNITS)
    types = etree.SubElement(root, "TypeDefinitions")
    for name, (quantity, unit, display_unit) in TYPES.items():
        simple = etree.SubElement(types, "SimpleType", name=name)
        attributes = {"quantity": quantity, "unit": unit}
        if display_unit:
            attributes["displayUnit"] = display_unit
        etree.SubElement(simple, "Real", attributes)

    append_log_categories(root, LOG_CATEGORIES)
    etree.SubElement(root, "DefaultExperiment", startTime="0", stopTime=repr(STOP_TIME), stepSize=repr(STEP_SIZE))

    model_variables_element = etree.SubElement(root, "ModelVariables")
    names = {v.name: i for i, v in enumerate(variables, start=1)}
    for v in variables:
        model_variables_element.append(scalar_variable(v, names))
    root.append(_structure(variables, arm.n))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
