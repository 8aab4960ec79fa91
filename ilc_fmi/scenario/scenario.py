"""A scenario archive loaded and checked: the system, its FMUs, their parameters and the trial settings.

The archive must hold exactly two components, `plant` and `controller`; every connection must
join an output of one to an input of the other, on variables that exist in the FMUs with
matching types, and every input must have exactly one source; every bound parameter must exist
in its FMU and fit its type and range. Settings SSP has no element for (number of trials, seed,
stop criterion) sit in an annotation of type `org.ilc-fmi.trials`.

What an archive can reach: it is unpacked into `<workdir>/archive`, each FMU into
`<workdir>/fmu/<role>` (the role is ours, never a name from the archive), and every path it
names resolves inside `<workdir>/archive` (see `ssp`). Its identity is its content: `digest`
hashes every member, and `members` holds each member's hash, so a resumed run can say what changed.
"""

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from fmpy import read_model_description
from lxml import etree

from ..arm import ArmError, load_arm
from ..arm.catalog import arm_from_bytes
from ..arm.description import MAX_ARM_BYTES, MAX_JOINTS
from ..files.regular import read_regular_file
from ..files.zip_archive import content_digest, member_digests
from .ssp import (
    NS,
    Budget,
    ScenarioError,
    extract_zip,
    member_path,
    parse_value,
    parse_xml_file,
    read_ssd,
    read_ssv,
    unpack_archive,
)

TRIALS_ANNOTATION = "org.ilc-fmi.trials"
ILC_NS = "https://ilc-fmi.org/ssp/trials"
ROLES = ("plant", "controller")
MAX_SEED = 2**31 - 1  # the plant's seed is an FMI 2.0 Integer (32-bit)
MAX_TRIALS = 100_000
C_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,127}")  # an FMU's modelIdentifier names its binary
START_MODES = ("given", "settled")
# ilc-fmi's own bounds on parameter values, checked with the FMU's declared range; each has its reason.
# Any number: no quantity of an arm in SI units comes near 1e12, and beyond it the squares and products
# of the dynamics lose every digit or overflow (a gain of 8.8e276 would run, to give nothing but inf).
MAX_MAGNITUDE = 1e12
MAX_GAIN = 1e4
LIMITS = {
    # eq. 6 learns tau_ilc += gamma tau_fb: where the loop tracks (T = 1) each update leaves 1 - gamma of the
    # error, so it converges only below 2. Larger gains stay allowed, to study divergence, up to 1e4, which
    # runs the arm away in the first update once the learned torque's bound is lifted; beyond, it only overflows.
    "gamma": (0.0, MAX_GAIN),
    # a joint learns with gamma * gamma_weight[i]: the same bound for the weight
    **{f"gamma_weight[{i}]": (0.0, MAX_GAIN) for i in range(1, MAX_JOINTS + 1)},
    # the update learns from samples after the one it corrects (a delay); the law refuses a lead
    "learning_shift": (0, None),
}


@dataclass
class TrialSettings:
    count: int = 4
    seed: int = 1
    stop_max_error_deg: float = 0.0  # stop once every joint's max error is below; 0 = never
    step_size: float = 0.0  # communication step; 0 = the controller FMU's default experiment step
    floor: bool = False  # also run the perfect-feedforward floor
    paper_table_iii: bool = False  # the scenario is the paper's experiment: print Table III beside the paper's
    start: str = "given"  # "given": the plant's q0, qd0; "settled": at rest where the controller holds q_d(0)

    def check(self, where):
        """Raise ScenarioError (prefixed by `where`) unless every setting has its type and range."""
        number = (int, float)
        kinds = {"count": (int, "an integer"), "seed": (int, "an integer"), "stop_max_error_deg": (number, "a number"),
                 "step_size": (number, "a number"), "floor": (bool, "true or false"),
                 "paper_table_iii": (bool, "true or false"), "start": (str, "a string")}
        for name, (kind, what) in kinds.items():
            value = getattr(self, name)
            if isinstance(value, bool) != (kind is bool) or not isinstance(value, kind):
                raise ScenarioError(f"{where}: {name} = {value!r} is not {what}")
        if not 1 <= self.count <= MAX_TRIALS:
            raise ScenarioError(f"{where}: count = {self.count} must be from 1 to {MAX_TRIALS}")
        if not 0 <= self.seed <= MAX_SEED:
            raise ScenarioError(f"{where}: seed = {self.seed} must be from 0 to {MAX_SEED} (a 32-bit FMI Integer)")
        for name in ("stop_max_error_deg", "step_size"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ScenarioError(f"{where}: {name} = {value!r} must be a finite number >= 0")
        if self.start not in START_MODES:
            raise ScenarioError(f"{where}: start = {self.start!r} must be one of {', '.join(START_MODES)}")
        return self


@dataclass
class Unit:
    """One component: its FMU unpacked, its model description and its bound parameter values."""

    name: str  # the role, plant or controller
    fmu: Path
    member: str  # the FMU as `archive.ssp:resources/x.fmu`, for messages
    unzipdir: Path
    model_description: object
    parameters: dict = field(default_factory=dict)  # name -> value
    variables: dict = field(default_factory=dict)  # name -> ScalarVariable


@dataclass
class Scenario:
    name: str  # the system's name, for display; the archive's file is its identity
    archive: Path
    root: Path  # the unpacked archive
    system: object
    units: dict  # role -> Unit
    trials: TrialSettings
    digest: str  # sha256 over every member's name and content
    members: dict  # member name -> sha256 of its content
    arm: object = None  # the arm (ilc_fmi.arm.Arm) the plant FMU was made from


def trials_annotation(settings):
    annotation = etree.Element(f"{{{NS['ssc']}}}Annotation", type=TRIALS_ANNOTATION)
    etree.SubElement(annotation, f"{{{ILC_NS}}}Trials", nsmap={"ilc": ILC_NS}, count=str(settings.count),
                     seed=str(settings.seed), stopMaxErrorDeg=repr(settings.stop_max_error_deg),
                     stepSize=repr(settings.step_size), floor="true" if settings.floor else "false",
                     paperTableIII="true" if settings.paper_table_iii else "false", start=settings.start)
    return annotation


def _read_trials(system, ssd_path):
    settings = TrialSettings()
    for annotation in system.annotations:
        if annotation.get("type") != TRIALS_ANNOTATION:
            continue
        element = annotation.find(f"{{{ILC_NS}}}Trials")
        where = f"{ssd_path}:{annotation.sourceline}: annotation {TRIALS_ANNOTATION}"
        if element is None:
            raise ScenarioError(f"{where}: has no ilc:Trials element")
        settings = TrialSettings(
            count=_number(element, "Integer", "count", settings.count, where),
            seed=_number(element, "Integer", "seed", settings.seed, where),
            stop_max_error_deg=_number(element, "Real", "stopMaxErrorDeg", settings.stop_max_error_deg, where),
            step_size=_number(element, "Real", "stepSize", settings.step_size, where),
            floor=element.get("floor", "false") == "true",
            paper_table_iii=element.get("paperTableIII", "false") == "true",
            start=element.get("start", "given"),
        )
        settings.check(where)
    return settings


def _number(element, type_, attribute, default, where):
    return parse_value(type_, element.get(attribute, repr(default)), f"{where}: {attribute}")


def parameter_range(variable):
    """(low, high) of a parameter: its FMU's declared range within ilc-fmi's own LIMITS; None where unbounded
    (besides MAX_MAGNITUDE, which bounds every number)."""
    declared = [None if x is None else float(x) for x in (variable.min, variable.max)]
    own = LIMITS.get(variable.name, (None, None))
    low = max((x for x in (declared[0], own[0]) if x is not None), default=None)
    high = min((x for x in (declared[1], own[1]) if x is not None), default=None)
    return low, high


def check_value(variables, fmu_name, name, type_, value, where):
    """Raise ScenarioError unless `value` (of SSP/FMI type `type_`) may be set on the parameter `name`:
    it exists, is a parameter, has that type, and lies in its declared range."""
    variable = variables.get(name)
    if variable is None:
        raise ScenarioError(f"{where}: {fmu_name} has no variable {name!r}")
    if variable.causality not in ("parameter", "input") or variable.variability == "constant":
        raise ScenarioError(f"{where}: {name!r} of {fmu_name} is not a parameter (causality {variable.causality})")
    if variable.type != type_:
        raise ScenarioError(f"{where}: is {type_} but the FMU has it as {variable.type}")
    if variable.type == "Real" and not math.isfinite(value):
        raise ScenarioError(f"{where}: {name!r} = {value} is not finite")
    if variable.type == "Integer" and not -(2**31) <= value < 2**31:
        raise ScenarioError(f"{where}: {name!r} = {value} does not fit a 32-bit FMI Integer")
    if variable.type in ("Real", "Integer"):
        low, high = parameter_range(variable)
        low = -MAX_MAGNITUDE if low is None else max(low, -MAX_MAGNITUDE)
        high = MAX_MAGNITUDE if high is None else min(high, MAX_MAGNITUDE)
        if value < low:
            raise ScenarioError(f"{where}: {name!r} = {value} is below its minimum {low:g}")
        if value > high:
            raise ScenarioError(f"{where}: {name!r} = {value} is above its maximum {high:g}")


def load_scenario(archive, workdir):
    """Unpack `archive` into `workdir` and check it; raise ScenarioError on any problem.

    Messages about files inside the archive name them as `archive:member`.
    """
    archive = Path(archive)
    try:
        return _load(archive, workdir)
    except ScenarioError as err:
        message = str(err)
        for folder in {Path(workdir), Path(workdir).resolve()}:
            message = message.replace(f"{folder / 'archive'}/", f"{archive}:").replace(f"{folder}/", f"{archive}:")
        raise ScenarioError(message) from None


def _load(archive, workdir):
    budget = Budget()
    ssd_path = unpack_archive(archive, Path(workdir) / "archive", budget)
    system = read_ssd(ssd_path)
    root = ssd_path.parent
    names = [c.name for c in system.components]
    if sorted(names) != sorted(ROLES):
        raise ScenarioError(f"{ssd_path}: the system's components must be {' and '.join(ROLES)}, has {names}")

    units = {}
    for component in system.components:
        unzipdir = Path(workdir) / "fmu" / component.name
        units[component.name] = _load_unit(component, root, unzipdir, budget, ssd_path, archive)
    _check_connections(system, units, ssd_path)

    trials = _read_trials(system, ssd_path)
    bound_seed = units["plant"].parameters.get("seed", trials.seed)
    if bound_seed != trials.seed:
        raise ScenarioError(f"{ssd_path}: annotation {TRIALS_ANNOTATION} has seed {trials.seed} but the plant's "
                            f"parameter set binds seed = {bound_seed}; they must agree")
    digest, members = _content_digest(root)
    return Scenario(name=system.name, archive=archive, root=root, system=system, units=units, trials=trials,
                    digest=digest, members=members, arm=_plant_arm(units["plant"]))


def _plant_arm(plant):
    """The arm of the plant FMU: its resources/arm.toml, else (a plant FMU made before arms were files) the
    shipped arm its model is named after."""
    path = plant.unzipdir / "resources" / "arm.toml"
    try:
        if path.is_file():
            return arm_from_bytes(read_regular_file(path, MAX_ARM_BYTES), f"{plant.member}:resources/arm.toml")
        name = plant.model_description.modelName
        if not re.fullmatch(r"[a-z0-9_]+", name):
            raise ArmError(f"the plant FMU holds no resources/arm.toml and its model {name!r} names no arm")
        return load_arm(name)
    except (ArmError, OSError) as err:
        raise ScenarioError(f"{plant.member}: no usable arm: {err}") from None


def _load_unit(component, root, unzipdir, budget, ssd_path, archive):
    where = f"{ssd_path}: component {component.name!r}"
    fmu = member_path(root, component.source, f"{where}: source")
    if not fmu.is_file():
        raise ScenarioError(f"{where}: FMU {component.source} is missing")
    extract_zip(fmu, unzipdir, budget, what="FMU")
    try:
        parse_xml_file(unzipdir / "modelDescription.xml")  # refuses DTDs before fmpy reads it
        md = read_model_description(str(unzipdir), validate=True)
    except ScenarioError as err:
        raise ScenarioError(f"{fmu}: not a valid FMU: {str(err).replace(f'{unzipdir}/', '')}") from None
    except Exception as err:  # fmpy raises plain Exceptions for invalid FMUs
        raise ScenarioError(f"{fmu}: not a valid FMU: {str(err).splitlines()[0]}") from None
    if md.coSimulation is None:
        raise ScenarioError(f"{fmu}: does not support FMI 2.0 co-simulation")
    if not C_IDENTIFIER.fullmatch(md.coSimulation.modelIdentifier or ""):
        raise ScenarioError(f"{fmu}: modelIdentifier {md.coSimulation.modelIdentifier!r} is not a C identifier")
    unit = Unit(component.name, fmu, f"{archive}:{component.source}", unzipdir, md,
                variables={v.name: v for v in md.modelVariables})
    for connector in component.connectors:
        variable = unit.variables.get(connector.name)
        at = f"{ssd_path}: connector {component.name}.{connector.name}"
        if variable is None:
            raise ScenarioError(f"{at}: {component.source} has no such variable")
        if connector.kind in ("input", "output") and variable.causality != connector.kind:
            raise ScenarioError(f"{at}: is declared {connector.kind} but the FMU has it as {variable.causality}")
        if variable.type != connector.type:
            raise ScenarioError(f"{at}: is declared {connector.type} but the FMU has it as {variable.type}")
    for source in component.parameter_sets:
        ssv_path = member_path(root, source, f"{where}: parameter binding")
        if not ssv_path.is_file():
            raise ScenarioError(f"{where}: parameter set {source} is missing")
        for name, (type_, value) in read_ssv(ssv_path).values.items():
            check_value(unit.variables, fmu.name, name, type_, value, f"{ssv_path}: parameter {name!r}")
            unit.parameters[name] = value
    return unit


def _check_connections(system, units, ssd_path):
    sources = {}  # (component, input) -> the connection that feeds it
    for c in system.connections:
        where = f"{ssd_path}: connection {c.start_element}.{c.start_connector} -> {c.end_element}.{c.end_connector}"
        for element in (c.start_element, c.end_element):
            if element not in units:
                raise ScenarioError(f"{where}: no component {element!r}")
        if c.start_element == c.end_element:
            raise ScenarioError(f"{where}: joins {c.start_element!r} to itself")
        start = units[c.start_element].variables.get(c.start_connector)
        end = units[c.end_element].variables.get(c.end_connector)
        if start is None or end is None:
            missing = c.start_connector if start is None else c.end_connector
            raise ScenarioError(f"{where}: variable {missing!r} does not exist")
        if start.causality != "output" or end.causality != "input":
            raise ScenarioError(f"{where}: must run from an output to an input "
                                f"(is {start.causality} -> {end.causality})")
        if start.type != end.type:
            raise ScenarioError(f"{where}: joins a {start.type} to a {end.type}")
        target = (c.end_element, c.end_connector)
        if target in sources:
            first = sources[target]
            again = "appears twice" if first == c else f"is a second source of it (the first: {first.start_element}." \
                f"{first.start_connector})"
            raise ScenarioError(f"{where}: {again}; an input takes exactly one connection")
        sources[target] = c
    for role in ROLES:
        unconnected = [v.name for v in units[role].model_description.modelVariables
                       if v.causality == "input" and (role, v.name) not in sources]
        if unconnected:
            raise ScenarioError(f"{ssd_path}: inputs of {role!r} are not connected: {', '.join(unconnected[:3])}")


def _content_digest(root):
    """The content digest of the unpacked archive (as `zip_archive.content_digest`) and each file's sha256."""
    files = {path.relative_to(root).as_posix(): path.read_bytes()
             for path in sorted(root.rglob("*")) if path.is_file()}
    members = member_digests(files)
    return content_digest(members), members
