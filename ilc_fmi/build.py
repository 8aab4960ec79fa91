"""`ilc-fmi build`: per arm the reference, its FMUs, and the scenario archives, each remade only when its inputs
changed.

    arm file -> reference.csv -> <arm>.fmu, ilc_controller.fmu, ilc_controller_native.fmu
             -> scenarios/<name>.ssp

The paper's arm builds into the build folder itself (reference.csv, iiwa14.fmu, ...), any other arm into
arms/<name>/ inside it.
"""

import hashlib
import inspect
from pathlib import Path

from . import locations
from .arm import DEFAULT_ARM, load_arm
from .arm import kinematics as kinematics_module
from .fmu import build_cache
from .fmu.controller import build_controller_fmu, build_native_controller_fmu
from .fmu.plant import build_plant_fmu
from .fmu.plant.build import start_on_reference
from .scenario import initial_state, scenario_source, ssp
from .task import reference as reference_module
from .task.reference_file import read_reference, write_reference

BUILD_DIR = locations.default_build_dir()
SCENARIO_DIR = locations.SCENARIO_DIR


def _digest(*parts):
    h = hashlib.sha256()
    for part in parts:
        h.update(part if isinstance(part, bytes) else str(part).encode())
        h.update(b"\0")
    return h.hexdigest()


def _cached(target, stamp, key, make):
    """Run `make()` unless `target` was made from the same `key` and is unchanged; return whether it ran."""
    if build_cache.up_to_date(target, stamp, key):
        return False
    make()
    build_cache.record(target, stamp, key)
    return True


def arm_build_dir(build_dir, arm):
    """The folder of an arm's reference and FMUs: the build folder for the paper's arm, else arms/<name>/ in it."""
    return Path(build_dir) if arm.name == DEFAULT_ARM else Path(build_dir) / "arms" / arm.name


def build_reference(build_dir, echo=print, arm=DEFAULT_ARM):
    """The arm's reference.csv (reference.default_reference) in its build folder."""
    arm = load_arm(arm)
    folder = arm_build_dir(build_dir, arm)
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / "reference.csv"
    key = _digest(repr(reference_module.Ellipse()), repr(reference_module.JointMotion()),
                  inspect.getsource(reference_module), inspect.getsource(kinematics_module), arm.data)

    def make():
        what = ("inverse kinematics of the ellipse" if arm.name == reference_module.PAPER_ARM
                else f"joint motion of {arm.name}")
        echo(f"reference: {what} ...")
        write_reference(target, reference_module.default_reference(arm))

    if not _cached(target, folder / "reference.stamp", key, make):
        echo(f"reference: up to date ({target.name})")
    return target


def build_task_reference(source, build_dir, arm, echo=print):
    """The reference of a source with its own [reference] table (ilc_fmi.task) on `arm`, or None: the arm's
    default reference."""
    from .scenario import source_reference
    from .task import ellipse_task

    found = source_reference.read_task(scenario_source.read_source(source), arm, str(source))
    if found is None:
        return None
    view, task = found
    folder = arm_build_dir(build_dir, arm) / "references"
    folder.mkdir(parents=True, exist_ok=True)
    key = _digest(arm.data, repr(task), inspect.getsource(ellipse_task), inspect.getsource(source_reference),
                  inspect.getsource(reference_module), inspect.getsource(kinematics_module))
    name = hashlib.sha256(key.encode()).hexdigest()[:16]
    target = folder / f"{name}.csv"

    def make():
        echo(f"reference of {source.name}: inverse kinematics of its ellipse on the {arm.name} ...")
        write_reference(target, source_reference.solve_task(view, task, str(source)))

    _cached(target, folder / f"{name}.stamp", key, make)
    return target


def build_scenario(source, build_dir, plant_fmu, controller_fmu, native_controller_fmu, reference_csv, echo=print):
    source = Path(source)
    archive = locations.archive_path(source, build_dir)
    archive.parent.mkdir(parents=True, exist_ok=True)
    key = _digest(source.read_bytes(), plant_fmu.read_bytes(), controller_fmu.read_bytes(),
                  native_controller_fmu.read_bytes(),
                  reference_csv.read_bytes(), inspect.getsource(scenario_source), inspect.getsource(ssp),
                  inspect.getsource(initial_state))
    keys = build_dir / "scenario-keys"
    keys.mkdir(parents=True, exist_ok=True)

    def make():
        if archive.exists() and not scenario_source.unchanged_since_packed(archive):
            raise ssp.ScenarioError(
                f"{archive}: changed since it was packed from {source.name} (or was not packed by ilc-fmi); "
                f"to keep it, rename it and run that file; to pack {source.name} again, delete it")
        scenario_source.build_scenario(source, plant_fmu, controller_fmu, reference_csv, archive,
                                       native_controller_fmu=native_controller_fmu)

    made = _cached(archive, keys / f"{source.stem}.stamp", key, make)
    echo(f"scenario {source.stem}: {'packed' if made else 'up to date'} ({archive})")
    return archive


def build_arm(build_dir, arm, echo=print):
    """The reference and the FMUs of one arm: {"reference", "plant", "plant_fmi3", "controller",
    "controller_native"} -> path."""
    arm = load_arm(arm)
    folder = arm_build_dir(build_dir, arm)
    reference_csv = build_reference(build_dir, echo, arm)
    plant_progress = lambda message: echo(f"plant: {message}")  # noqa: E731
    # the pair connected with every default starts on the controller's bundled reference
    plant_arm = start_on_reference(arm, read_reference(reference_csv).q_d[0])
    plant_fmu = build_plant_fmu(folder, progress=plant_progress, arm=plant_arm)
    # for other tools; the scenarios use FMI 2.0
    plant_fmu3 = build_plant_fmu(folder, fmi_version="3.0", progress=plant_progress, arm=plant_arm)
    controller_progress = lambda line: echo(f"controller: {line}")  # noqa: E731
    controller_fmu = build_controller_fmu(folder, reference_csv, progress=controller_progress, arm=arm)
    native_controller_fmu = build_native_controller_fmu(folder, reference_csv, progress=controller_progress, arm=arm)
    return {"reference": reference_csv, "plant": plant_fmu, "plant_fmi3": plant_fmu3, "controller": controller_fmu,
            "controller_native": native_controller_fmu}


def build_all(build_dir=BUILD_DIR, sources=None, echo=print, failed=None):
    """Build what the scenarios need; `sources` defaults to every scenarios/*.toml. The paper's arm is always
    built; another arm when a scenario names it (`arm = ...`).

    A scenario source that cannot be packed raises ScenarioError, unless `failed` is a list: then
    the error is appended to it and the other sources are packed all the same.
    """
    build_dir = Path(build_dir)
    paper_arm = load_arm(DEFAULT_ARM)
    built = {paper_arm.digest: build_arm(build_dir, paper_arm, echo)}  # by the arm file's content
    sources = sorted(SCENARIO_DIR.glob("*.toml")) if sources is None else sources
    archives = []
    for source in sources:
        try:
            arm = scenario_source.source_arm(source)
            if arm.digest not in built:
                built[arm.digest] = build_arm(build_dir, arm, echo)
            fmus = built[arm.digest]
            own_reference = build_task_reference(Path(source), build_dir, arm, echo)
            archives.append(build_scenario(source, build_dir, fmus["plant"], fmus["controller"],
                                           fmus["controller_native"], own_reference or fmus["reference"], echo))
        except ssp.ScenarioError as err:
            if failed is None:
                raise
            failed.append(err)
    return dict(built[paper_arm.digest], scenarios=archives)


def format_table_ii(reference_csv):
    """Table II beside the reference: joint ranges, and the torque column beside both inertial sets."""
    import numpy as np

    from .arm.dynamics import dynamics_functions
    from .arm.parameters import parameter_vector

    arm = load_arm(reference_module.PAPER_ARM)
    reference = read_reference(reference_csv)
    rnea = dynamics_functions(arm)["rnea"].map(len(reference))
    torques = {name: np.array(rnea(reference.q_d.T, reference.qd_d.T, reference.qdd_d.T,
                                   parameter_vector(arm, name))).T
               for name in arm.inertial_sets}
    return (reference_module.format_table_ii(reference) + "\n"
            + reference_module.format_torque_column(torques))
