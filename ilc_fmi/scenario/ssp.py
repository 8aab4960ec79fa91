"""SSP 1.0 archives: read, write and validate `SystemStructure.ssd` and `.ssv` parameter sets.

Only what the scenarios use is modelled: one system of FMU components with connectors,
connections between components, parameter bindings to external `.ssv` files, the default
experiment, and annotations. Every file is validated against the SSP 1.0 XSDs that fmpy ships.

What comes from an archive is never trusted as a path or a size:
- names (the system's, the components') are identifiers (IDENTIFIER), never parts of a path;
- an archive-relative path (a component's `source`, a parameter binding) resolves inside the
  archive's folder, or is refused (`member_path`);
- XML is parsed without DTDs (any DOCTYPE is refused, whatever the encoding), entities or network;
- zip files (the archive, the FMUs in it) unpack only inside their destination, without links,
  within a count of entries and a byte budget shared by everything one scenario unpacks.
"""

import io
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

import fmpy.ssp
from lxml import etree

from ..files.regular import read_regular_file

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    # libcosim reads its fixed step from this annotation (and needs the prefix spelled "osp").
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
OSP_ANNOTATION = "com.opensimulationplatform"
SCHEMA_DIR = Path(fmpy.ssp.__file__).parent / "schema"
SSD_NAME = "SystemStructure.ssd"
TYPES = ("Real", "Integer", "Boolean", "String")

# SI base-unit exponents of the units connectors carry (SSP wants each unit defined).
BASE_UNITS = {"rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "N.m": {"kg": 1, "m": 2, "s": -2}}

IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_-]{0,63}")
MAX_MEMBERS = 1000  # entries of one zip file
MAX_UNPACKED_BYTES = 1 << 30  # everything one scenario unpacks: the archive and its FMUs
MAX_XML_BYTES = 16 << 20  # one SSD, SSV or model description
# Numbers written as text (SSV values, `--set`): plain ASCII decimal literals, as C and XML Schema read them.
# Python's int() and float() also take `1_0` (ten) and digits of any script, which no other tool reads alike.
INTEGER_TEXT = re.compile(r"[+-]?[0-9]+", re.ASCII)
REAL_TEXT = re.compile(r"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|inf|infinity|nan)",
                       re.ASCII | re.IGNORECASE)  # non-finite values are read, to be refused by name


class ScenarioError(Exception):
    """A scenario file that cannot be used: the message names the file, the element and the problem."""


@dataclass
class Connector:
    name: str
    kind: str  # input | output | parameter | calculatedParameter
    type: str = "Real"
    unit: str | None = None


@dataclass
class Component:
    name: str
    source: str  # archive-relative path of the FMU
    connectors: list = field(default_factory=list)
    parameter_sets: list = field(default_factory=list)  # archive-relative .ssv paths


@dataclass(frozen=True)
class Connection:
    start_element: str
    start_connector: str
    end_element: str
    end_connector: str


@dataclass
class System:
    name: str
    description: str = ""
    components: list = field(default_factory=list)
    connections: list = field(default_factory=list)
    start_time: float = 0.0
    stop_time: float = 1.0
    step_size: float | None = None  # written for tools that read a fixed step (libcosim)
    annotations: list = field(default_factory=list)  # lxml elements, each an ssc:Annotation

    def component(self, name):
        return next(c for c in self.components if c.name == name)


@dataclass
class ParameterSet:
    name: str
    values: dict = field(default_factory=dict)  # variable name -> (type, value)


def _q(prefix, tag):
    return f"{{{NS[prefix]}}}{tag}"


def _format(type_, value):
    if type_ == "Real":
        return repr(float(value))
    if type_ == "Integer":
        return str(int(value))
    if type_ == "Boolean":
        return "true" if value else "false"
    return str(value)


def parse_value(type_, text, where):
    """The value of SSP/FMI type `type_` that `text` writes (numbers: plain ASCII decimal literals); or
    ScenarioError naming `where`."""
    try:
        plain = text.strip(" \t\r\n")
        if type_ == "Real":
            if not REAL_TEXT.fullmatch(plain):
                raise ValueError(text)
            return float(plain)
        if type_ == "Integer":
            if not INTEGER_TEXT.fullmatch(plain):
                raise ValueError(text)
            return int(plain)
        if type_ == "Boolean":
            if text not in ("true", "false", "1", "0"):
                raise ValueError(text)
            return text in ("true", "1")
        return text
    except (TypeError, ValueError):
        raise ScenarioError(f"{where}: {text!r} is not a valid {type_}") from None


# --- writing -----------------------------------------------------------------------------------


def ssd_tree(system):
    # libcosim reads XML as a property tree: namespaces must be declared on the root, not where used.
    prefixes = ("ssd", "ssc", "osp") if system.step_size else ("ssd", "ssc")
    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap={k: NS[k] for k in prefixes},
                         version="1.0", name=system.name)
    sys_el = etree.SubElement(root, _q("ssd", "System"), name=system.name)
    if system.description:
        sys_el.set("description", system.description)
    elements = etree.SubElement(sys_el, _q("ssd", "Elements"))
    for component in system.components:
        comp = etree.SubElement(elements, _q("ssd", "Component"), name=component.name,
                                type="application/x-fmu-sharedlibrary", source=component.source)
        connectors = etree.SubElement(comp, _q("ssd", "Connectors"))
        for c in component.connectors:
            conn = etree.SubElement(connectors, _q("ssd", "Connector"), name=c.name, kind=c.kind)
            type_el = etree.SubElement(conn, _q("ssc", c.type))
            if c.unit in BASE_UNITS and c.type == "Real":
                type_el.set("unit", c.unit)
        if component.parameter_sets:
            bindings = etree.SubElement(comp, _q("ssd", "ParameterBindings"))
            for source in component.parameter_sets:
                etree.SubElement(bindings, _q("ssd", "ParameterBinding"), source=source)
    connections = etree.SubElement(sys_el, _q("ssd", "Connections"))
    for c in system.connections:
        etree.SubElement(connections, _q("ssd", "Connection"), startElement=c.start_element,
                         startConnector=c.start_connector, endElement=c.end_element, endConnector=c.end_connector)
    units = sorted({c.unit for comp in system.components for c in comp.connectors if c.unit in BASE_UNITS})
    if units:
        units_el = etree.SubElement(root, _q("ssd", "Units"))
        for unit in units:
            unit_el = etree.SubElement(units_el, _q("ssc", "Unit"), name=unit)
            etree.SubElement(unit_el, _q("ssc", "BaseUnit"), {k: str(v) for k, v in BASE_UNITS[unit].items()})
    experiment = etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=repr(system.start_time),
                                  stopTime=repr(system.stop_time))
    if system.step_size:
        annotation = etree.SubElement(etree.SubElement(experiment, _q("ssd", "Annotations")),
                                      _q("ssc", "Annotation"), type=OSP_ANNOTATION)
        algorithm = etree.SubElement(annotation, _q("osp", "Algorithm"))
        etree.SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), baseStepSize=repr(system.step_size))
    if system.annotations:
        annotations = etree.SubElement(root, _q("ssd", "Annotations"))
        for annotation in system.annotations:
            annotations.append(annotation)
    return root


def ssv_tree(parameter_set):
    root = etree.Element(_q("ssv", "ParameterSet"), nsmap={"ssv": NS["ssv"]}, version="1.0",
                         name=parameter_set.name)
    parameters = etree.SubElement(root, _q("ssv", "Parameters"))
    for name, (type_, value) in parameter_set.values.items():
        parameter = etree.SubElement(parameters, _q("ssv", "Parameter"), name=name)
        etree.SubElement(parameter, _q("ssv", type_), value=_format(type_, value))
    return root


def to_bytes(tree):
    return etree.tostring(tree, xml_declaration=True, encoding="UTF-8", pretty_print=True)


# --- reading -----------------------------------------------------------------------------------

_PARSER = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, dtd_validation=False,
                          huge_tree=False, remove_comments=True)


def _schema(name):
    return etree.XMLSchema(etree.parse(str(SCHEMA_DIR / name)))


def check_identifier(name, what, where):
    """`name` as an identifier (letters, digits, _ and -, starting with a letter), or ScenarioError."""
    if not isinstance(name, str) or not IDENTIFIER.fullmatch(name):
        raise ScenarioError(f"{where}: {what} {name!r} is not a name (letters, digits, _ and -, "
                            "starting with a letter, at most 64)")
    return name


def _plain_relative(name):
    """Whether `name` is a relative POSIX path that cannot climb out: no root, drive, `..`, backslash or NUL."""
    pure = PurePosixPath(name or "")
    return bool(name) and not (pure.is_absolute() or ".." in pure.parts or any(c in name for c in "\\:\0"))


def member_path(root, source, where):
    """The file an archive-relative path names, which must stay inside `root`; or ScenarioError."""
    if not _plain_relative(source):
        raise ScenarioError(f"{where}: {source!r} is not a relative path inside the archive")
    pure = PurePosixPath(source)
    root = Path(root).resolve()
    path = (root / pure).resolve()
    if not path.is_relative_to(root):
        raise ScenarioError(f"{where}: {source!r} leads outside the archive")
    return path


def parse_xml_file(path):
    """Parse an XML file of at most MAX_XML_BYTES without DTDs or entities; raise ScenarioError naming it."""
    path = Path(path)
    try:
        data = read_regular_file(path, MAX_XML_BYTES)
    except OSError as err:
        raise ScenarioError(f"{path}: cannot read: {err.strerror}") from None
    try:
        tree = etree.parse(io.BytesIO(data), _PARSER)
    except etree.XMLSyntaxError as err:  # libxml's message may hold a newline
        raise ScenarioError(f"{path}: not well-formed XML: {' '.join(str(err).split())}") from None
    if tree.docinfo.doctype:
        raise ScenarioError(f"{path}: DTDs and entities are not allowed (has {tree.docinfo.doctype[:60]})")
    return tree.getroot()


def parse_xml(path, schema_name):
    """Parse and validate an SSP XML file; raise ScenarioError naming the file and line."""
    root = parse_xml_file(path)
    schema = _schema(schema_name)
    if not schema.validate(root):
        error = schema.error_log.last_error
        raise ScenarioError(f"{path}:{error.line}: violates the SSP 1.0 schema: {error.message}")
    return root


def read_ssd(path):
    root = parse_xml(path, "SystemStructureDescription.xsd")
    sys_el = root.find("ssd:System", NS)
    system = System(name=check_identifier(sys_el.get("name"), "system name", f"{path}:{sys_el.sourceline}"),
                    description=sys_el.get("description", ""))
    for comp in sys_el.iterfind("ssd:Elements/ssd:Component", NS):
        where = f"{path}:{comp.sourceline}"
        name = check_identifier(comp.get("name"), "component name", where)
        if comp.get("type", "application/x-fmu-sharedlibrary") != "application/x-fmu-sharedlibrary":
            raise ScenarioError(f"{where}: component {name!r} is not an FMU")
        if any(c.name == name for c in system.components):
            raise ScenarioError(f"{where}: a second component named {name!r}")
        component = Component(name=name, source=comp.get("source"))
        for conn in comp.iterfind("ssd:Connectors/ssd:Connector", NS):
            type_el = next((child for child in conn if etree.QName(child).localname in TYPES), None)
            type_ = etree.QName(type_el).localname if type_el is not None else "Real"
            unit = type_el.get("unit") if type_el is not None else None
            component.connectors.append(Connector(conn.get("name"), conn.get("kind"), type_, unit))
        for binding in comp.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            if binding.get("source") is None or binding.get("prefix"):
                raise ScenarioError(f"{path}:{binding.sourceline}: only parameter bindings to an external "
                                    ".ssv file without prefix are supported")
            component.parameter_sets.append(binding.get("source"))
        system.components.append(component)
    for conn in sys_el.iterfind("ssd:Connections/ssd:Connection", NS):
        if conn.get("startElement") is None or conn.get("endElement") is None:
            raise ScenarioError(f"{path}:{conn.sourceline}: connections must run between two components")
        system.connections.append(Connection(conn.get("startElement"), conn.get("startConnector"),
                                             conn.get("endElement"), conn.get("endConnector")))
    experiment = root.find("ssd:DefaultExperiment", NS)
    if experiment is not None:
        where = f"{path}:{experiment.sourceline}: DefaultExperiment"
        if experiment.get("stopTime") is None:
            raise ScenarioError(f"{where} needs a stopTime")
        system.start_time = parse_value("Real", experiment.get("startTime", "0.0"), f"{where} startTime")
        system.stop_time = parse_value("Real", experiment.get("stopTime"), f"{where} stopTime")
    system.annotations = list(root.iterfind("ssd:Annotations/ssc:Annotation", NS))
    return system


def read_ssv(path):
    root = parse_xml(path, "SystemStructureParameterValues.xsd")
    parameter_set = ParameterSet(name=root.get("name"))
    for parameter in root.iterfind("ssv:Parameters/ssv:Parameter", NS):
        value_el = parameter[0]
        type_ = etree.QName(value_el).localname
        if type_ not in TYPES:
            raise ScenarioError(f"{path}:{value_el.sourceline}: parameter type {type_} is not supported")
        where = f"{path}:{value_el.sourceline}: parameter {parameter.get('name')!r}"
        parameter_set.values[parameter.get("name")] = (type_, parse_value(type_, value_el.get("value"), where))
    return parameter_set


class Budget:
    """Bytes that may still be unpacked for one scenario (the archive and the FMUs in it)."""

    def __init__(self, limit=None):
        self.limit = MAX_UNPACKED_BYTES if limit is None else limit
        self.left = self.limit

    def take(self, size, path):
        if size > self.left:
            raise ScenarioError(f"{path}: unpacks to {size:,} bytes, more than the {self.limit:,} allowed "
                                f"({self.left:,} left for this scenario)")
        self.left -= size


ENCRYPTED = 0x1  # bit 0 of a zip entry's general purpose flags


def check_members(path, members):
    """Raise ScenarioError unless the zip entries `members` are plain files and folders inside the archive
    that can be read without a password: no more than MAX_MEMBERS, no path escapes, no links, no
    encrypted entries, and no two names for one file (`a.txt` and `./a.txt`, or names that differ
    only in case, which collide on a case-insensitive disk)."""
    if len(members) > MAX_MEMBERS:
        raise ScenarioError(f"{path}: {len(members)} entries, more than the {MAX_MEMBERS} allowed")
    seen = {}
    for member in members:
        name = member.filename
        if not _plain_relative(name):
            raise ScenarioError(f"{path}: entry {name!r} points outside the archive")
        if (member.external_attr >> 16) & 0o170000 == 0o120000:
            raise ScenarioError(f"{path}: entry {name!r} is a symbolic link")
        if member.flag_bits & ENCRYPTED:
            raise ScenarioError(f"{path}: entry {name!r} is encrypted")
        key = PurePosixPath(name).as_posix().casefold()
        if key in seen:
            again = "appears twice" if seen[key] == name else f"names the same file as {seen[key]!r}"
            raise ScenarioError(f"{path}: entry {name!r} {again}")
        seen[key] = name


def extract_zip(path, destination, budget, what="zip archive"):
    """Extract the zip file `path` into `destination`, refusing what `check_members` refuses and more
    bytes than `budget` has left."""
    path, destination = Path(path), Path(destination)
    try:
        archive = zipfile.ZipFile(path)
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such {what}") from None
    except (OSError, zipfile.BadZipFile, ValueError) as err:
        raise ScenarioError(f"{path}: not a readable {what}: {err}") from None
    with archive:
        members = archive.infolist()
        check_members(path, members)
        # zipfile stops reading an entry at its declared size, so the declared sizes bound what is written.
        budget.take(sum(m.file_size for m in members), path)
        try:
            archive.extractall(destination)
        except (OSError, zipfile.BadZipFile, ValueError, EOFError, NotImplementedError) as err:
            raise ScenarioError(f"{path}: cannot unpack: {err}") from None
        return [m.filename for m in members]


def unpack_archive(path, destination, budget=None):
    """Extract an .ssp archive into `destination` (see extract_zip); return the path of its SSD."""
    names = extract_zip(path, destination, budget or Budget(), what="SSP (zip) archive")
    if SSD_NAME not in names:
        raise ScenarioError(f"{path}: no {SSD_NAME} at the root of the archive")
    return Path(destination) / SSD_NAME
