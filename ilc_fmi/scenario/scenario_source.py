"""Scenario sources (TOML text in `scenarios/`) packed into self-contained SSP 1.0 archives.

A source names its arm and FMU parameters directly, per component, with a few conveniences:

    arm = "iiwa14"                                  -> the arm (a shipped name, ./arms/NAME.toml, or a path
                                                       relative to the source; default: the paper's iiwa14)
    [plant] / [controller]   NAME = scalar         -> parameter NAME
                             NAME = [n values]     -> NAME[1] .. NAME[n], n the arm's number of joints
    [plant]      inertial_set = "ifl_camp"          -> the set's masses, centres of mass, inertias
                 initial_offset_deg = [n]           -> q0 = q_d(0) + offset (default: no offset)
                 initial_velocity_offset_deg_s = [n] -> qd0 = qd_d(0) + offset (default: no offset)
    [controller] nominal_set = "drake"              -> the nominal model's inertial parameters
                 implementation = "native"          -> pack ilc_controller_native.fmu (C, no Python)
                                                       instead of the Python-backed ilc_controller.fmu
    [trials]     count, seed, stop_max_error_deg, floor,
                 start = "settled"                  -> every trial starts at rest where the controller
                                                       holds q_d(0) (ilc_fmi.scenario.initial_state); the
                                                       archive's q0 is trial 0's settled start
    [reference]  start_posture_deg, semi_axis_x, .. -> the scenario's own ellipse lap instead of the arm's
                                                       default reference (ilc_fmi.scenario.source_reference)

The archive holds SystemStructure.ssd, both FMUs (the plant as resources/<arm>.fmu, with its arm file
inside), one .ssv file per component and the reference.
Every connection runs between two components, so that other SSP tools (libcosim) load it too.
"""

import io
import zipfile
from dataclasses import fields
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from fmpy import read_model_description

from ..arm import DEFAULT_ARM, ArmError, load_arm
from ..arm.parameters import link_values
from ..files.regular import read_regular_file
from ..files.toml_file import read_toml
from ..files.zip_archive import content_digest, member_digests, write_zip
from ..laws import norm_optimal
from ..task.reference_file import read_reference
from .initial_state import at_rest, scenario_settled_start
from .scenario import TrialSettings, check_value, trials_annotation
from .ssp import (
    MAX_UNPACKED_BYTES,
    Component,
    Connection,
    Connector,
    ParameterSet,
    ScenarioError,
    System,
    check_identifier,
    check_members,
    ssd_tree,
    ssv_tree,
    to_bytes,
)

# The controller FMU of each implementation, as packed in the archive.
CONTROLLER_FMUS = {"python": "resources/ilc_controller.fmu", "native": "resources/ilc_controller_native.fmu"}
REFERENCE = "resources/reference.csv"
PACKED_MARK = b"ilc-fmi scenario archive, content sha256 "  # the archive's zip comment, then the digest
PYTHON_TYPES = {"Real": (int, float), "Integer": (int,), "Boolean": (bool,), "String": (str,)}


def plant_member(arm):
    """The plant FMU's name in the archive: resources/iiwa14.fmu for the paper's arm."""
    return f"resources/{arm.name}.fmu"


def links(arm):
    """The connections: q, qd from the plant to the controller, tau back, for each of the arm's joints."""
    joints = range(1, arm.n + 1)
    return ([("plant", f"{s}[{i}]", "controller", f"{s}[{i}]") for s in ("q", "qd") for i in joints]
            + [("controller", f"tau[{i}]", "plant", f"tau[{i}]") for i in joints])


SECTIONS = {"name": str, "description": str, "arm": str, "reference": dict, "trials": dict, "plant": dict,
            "controller": dict}
MAX_SOURCE_BYTES = 1 << 20


def read_source(path):
    """The TOML source as a dict, its top-level keys checked (names and types)."""
    path = Path(path)
    spec = read_toml(path, MAX_SOURCE_BYTES, ScenarioError)
    unknown = set(spec) - set(SECTIONS)
    if unknown:
        raise ScenarioError(f"{path}: unknown section(s) {sorted(unknown)}")
    for key, kind in SECTIONS.items():
        if key in spec and not isinstance(spec[key], kind):
            what = "a table ([" + key + "])" if kind is dict else "a string"
            raise ScenarioError(f"{path}: {key} must be {what}, has {spec[key]!r}")
    return spec


def _trial_settings(table, where):
    names = {f.name for f in fields(TrialSettings)}
    unknown = set(table) - names
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s) {sorted(unknown)}; known: {', '.join(sorted(names))}")
    return TrialSettings(**table).check(where)


def source_arm(source, spec=None):
    """The arm a scenario source names (`arm = ...`, default the paper's), read and checked."""
    source = Path(source)
    spec = read_source(source) if spec is None else spec
    name = spec.get("arm", DEFAULT_ARM)
    path = Path(name)
    try:
        if path.suffix == ".toml" and not path.is_absolute():
            return load_arm(source.parent / path)
        return load_arm(name)
    except ArmError as err:
        raise ScenarioError(f"{source}: arm: {err}") from None


def _inertial_values(arm, inertial_set, prefix, where):
    try:
        values = link_values(arm, inertial_set)
    except ValueError as err:
        raise ScenarioError(f"{where}: {err}") from None
    return {prefix + name: value for name, value in values.items()}


def _expand(arm, table, where, prefix_for_sets):
    """FMU parameter values from a [plant] or [controller] table; a named value wins over a set's,
    wherever it stands in the table."""
    values = {}
    sets_first = sorted(table.items(), key=lambda item: item[0] not in ("inertial_set", "nominal_set"))
    for key, value in sets_first:
        if key in ("inertial_set", "nominal_set"):
            if not isinstance(value, str):
                raise ScenarioError(f"{where}.{key}: names an inertial set, has {value!r}")
            values.update(_inertial_values(arm, value, prefix_for_sets, f"{where}.{key}"))
        elif key == "seed":
            raise ScenarioError(f"{where}.seed: the seed is a trial setting: set it in [trials]")
        elif isinstance(value, list):
            if len(value) != arm.n:
                raise ScenarioError(f"{where}.{key}: a list needs {arm.n} values (one per joint of {arm.name}), "
                                    f"has {len(value)}")
            for i, v in enumerate(value):
                values[f"{key}[{i + 1}]"] = v
        elif isinstance(value, dict):
            raise ScenarioError(f"{where}.{key}: nested tables are not parameters")
        else:
            values[key] = value
    return values


def _initial_state(table, reference, n):
    """q0, qd0 at the reference's start, plus the scenario's offsets (degrees, degrees per second)."""
    values = {}
    for key, stem, start in (("initial_offset_deg", "q0", reference.q_d[0]),
                             ("initial_velocity_offset_deg_s", "qd0", reference.qd_d[0])):
        offset = table.pop(key, [0.0] * n)
        if not (isinstance(offset, list) and len(offset) == n
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in offset)):
            raise ScenarioError(f"{key}: needs a list of {n} finite numbers, has {offset!r}")
        offset = np.radians(offset)
        values.update({f"{stem}[{i + 1}]": float(start[i] + offset[i]) for i in range(n)})
    return values


def _settled_initial_state(arm, plant_values, plant_md, controller_values, controller_md, reference, where):
    """Trial 0's settled start (tau_ilc = 0) as q0, qd0, so that other SSP tools start trial 0 there too."""
    def unit(values, md):
        variables = {v.name: v for v in md.modelVariables}
        unknown = [k for k in values if k not in variables]
        if unknown:
            raise ScenarioError(f"{where}: {unknown[0]!r} is not a parameter of {md.modelName}")
        return SimpleNamespace(parameters=values, variables=variables)

    scenario = SimpleNamespace(arm=arm, units={"plant": unit(plant_values, plant_md),
                                               "controller": unit(controller_values, controller_md)})
    return at_rest(scenario_settled_start(scenario, reference, np.zeros(arm.n)))


def _fits(type_, value):
    """Whether a TOML value can stand for an FMI value of `type_` (TOML's true is no number)."""
    if isinstance(value, bool):
        return type_ == "Boolean"
    return isinstance(value, PYTHON_TYPES[type_])


def _parameter_set(name, values, model_description, where):
    variables = {v.name: v for v in model_description.modelVariables}
    typed = {}
    for key, value in values.items():
        variable = variables.get(key)
        if variable is None or variable.causality != "parameter":
            raise ScenarioError(f"{where}: {key!r} is not a parameter of {model_description.modelName}")
        if not _fits(variable.type, value):
            raise ScenarioError(f"{where}: {key!r} needs a {variable.type} value, has {value!r}")
        value = float(value) if variable.type == "Real" else value
        check_value(variables, model_description.modelName, key, variable.type, value, where)
        typed[key] = (variable.type, value)
    return ParameterSet(name, typed)


def unit_of(variable):
    """The unit of an FMU variable from fmpy's model description (its own, else its declared type's); None if none."""
    if variable.type != "Real":
        return None
    return variable.unit or (variable.declaredType.unit if variable.declaredType else None)


def _connectors(model_description):
    return [Connector(v.name, v.causality, v.type, unit_of(v))
            for v in model_description.modelVariables if v.causality in ("input", "output")]


def _implementation(controller_table, where):
    """Which controller FMU the scenario runs: [controller] implementation, "python" by default."""
    implementation = controller_table.pop("implementation", "python")
    if implementation not in CONTROLLER_FMUS:
        raise ScenarioError(f"{where}.implementation: is {implementation!r}; one of "
                            f"{', '.join(repr(k) for k in CONTROLLER_FMUS)}")
    return implementation


def build_scenario(source, plant_fmu, controller_fmu, reference_csv, archive, native_controller_fmu=None):
    """Pack the scenario `source` (TOML) with the FMUs and the reference into `archive` (.ssp).

    `controller_fmu` is the Python-backed controller, `native_controller_fmu` the C one; the source's
    [controller] implementation chooses which goes into the archive."""
    source = Path(source)
    spec = read_source(source)
    arm = source_arm(source, spec)
    controller_table = dict(spec.get("controller", {}))
    implementation = _implementation(controller_table, f"{source}: [controller]")
    if implementation == "native":
        if native_controller_fmu is None:
            raise ScenarioError(f"{source}: [controller].implementation = 'native' needs ilc_controller_native.fmu, "
                                "which was not built")
        controller_fmu = native_controller_fmu
    name = check_identifier(spec.get("name", source.stem), "name", str(source))
    reference = read_reference(reference_csv, arm.n)
    trials = _trial_settings(spec.get("trials", {}), f"{source}: [trials]")
    if not 0.0 <= trials.step_size <= reference.time[-1]:
        raise ScenarioError(f"{source}: [trials].step_size = {trials.step_size!r} s must be positive and at most the "
                            f"reference's duration {reference.time[-1]!r} s (0 or none: the reference's sample period)")
    trials.step_size = trials.step_size or reference.dt  # the controller resamples the reference onto another
    plant_md = read_model_description(str(plant_fmu))
    controller_md = read_model_description(str(controller_fmu))

    if plant_md.modelName != arm.name or reference.q_d.shape[1] != arm.n:
        raise ScenarioError(f"{source}: arm {arm.name} ({arm.n} joints) but the plant FMU is {plant_md.modelName} "
                            f"and the reference has {reference.q_d.shape[1]} joints")
    plant_table = dict(spec.get("plant", {}))
    try:
        initial_state = _initial_state(plant_table, reference, arm.n)
    except ScenarioError as err:
        raise ScenarioError(f"{source}: [plant].{err}") from None
    # The seed goes into the plant's parameter set too, so that other SSP tools run the same disturbance.
    plant_values = dict(initial_state, seed=trials.seed, **_expand(arm, plant_table, f"{source}: [plant]", ""))
    controller_values = _expand(arm, controller_table, f"{source}: [controller]", "nominal.")
    # The norm-optimal law's model of the loop follows the scenario's start and velocity unless the table says.
    controller_values = dict(norm_optimal.scenario_view(trials.start, plant_values), **controller_values)
    if trials.start == "settled":
        plant_values.update(_settled_initial_state(arm, plant_values, plant_md, controller_values, controller_md,
                                                   reference, f"{source}: [plant]"))
    plant_set = _parameter_set("plant", plant_values, plant_md, f"{source}: [plant]")
    controller_set = _parameter_set("controller", controller_values, controller_md, f"{source}: [controller]")

    system = System(
        name=name,
        description=" ".join(spec.get("description", "").split()),
        components=[
            Component("plant", plant_member(arm), _connectors(plant_md), ["resources/plant.ssv"]),
            Component("controller", CONTROLLER_FMUS[implementation], _connectors(controller_md),
                      ["resources/controller.ssv"]),
        ],
        connections=[Connection(*link) for link in links(arm)],
        start_time=0.0,
        stop_time=float(reference.time[-1]),
        step_size=trials.step_size,
        annotations=[trials_annotation(trials)],
    )
    files = {
        "SystemStructure.ssd": to_bytes(ssd_tree(system)),
        "resources/plant.ssv": to_bytes(ssv_tree(plant_set)),
        "resources/controller.ssv": to_bytes(ssv_tree(controller_set)),
        plant_member(arm): Path(plant_fmu).read_bytes(),
        CONTROLLER_FMUS[implementation]: Path(controller_fmu).read_bytes(),
        REFERENCE: Path(reference_csv).read_bytes(),
    }
    write_zip(archive, files, comment=PACKED_MARK + content_digest(member_digests(files)).encode())
    return Path(archive)


def unchanged_since_packed(archive):
    """Whether `archive` is an archive this module packed, unchanged since (its comment holds the
    digest of its content); False for an edited archive, a foreign one, or one that can't be read (a FIFO or
    a device with the archive's name is never opened for reading, so it cannot block the build)."""
    try:
        with zipfile.ZipFile(io.BytesIO(read_regular_file(archive, MAX_UNPACKED_BYTES))) as z:
            check_members(archive, z.infolist())
            members = [m for m in z.infolist() if not m.is_dir()]
            if sum(m.file_size for m in members) > MAX_UNPACKED_BYTES:
                return False
            files = {m.filename: z.read(m) for m in members}
            comment = z.comment
    except (ScenarioError, OSError, zipfile.BadZipFile, ValueError, EOFError, NotImplementedError):
        return False
    return comment == PACKED_MARK + content_digest(member_digests(files)).encode()
