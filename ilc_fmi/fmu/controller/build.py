"""Build `ilc_controller.fmu`: bundle what the slave needs, pack it with pythonfmu, normalise the archive.

The FMU's resources hold the slave script, the numpy-only law, memory and reference modules (as
the package `ilc_controller_lib`), the nominal rnea as a serialized CasADi Function, the default
reference and `model.json` (the nominal parameters' names, units and start values, the torque
limits, the build's GUID). A host needs Python with numpy, scipy and casadi, not ilc_fmi.

Cached: the FMU is rebuilt only when something that goes into it changed (sources, reference,
rnea, parameter data, pythonfmu version) or the file on disk is not the one built.
Reproducible: the GUID is derived from those inputs, the model description has no generation
date, and the archive is rewritten with sorted entries and fixed timestamps, so the same inputs
give the same bytes. What stays outside our hands: the pythonfmu binaries and Python files
copied into the FMU are those of the installed pythonfmu, and the serialized rnea depends on
the CasADi version (both are part of the cache key).
"""

import hashlib
import json
import os
import subprocess
import sys
import tempfile
import uuid
import zipfile
from importlib.metadata import version
from pathlib import Path

import casadi as ca

from ...arm import DEFAULT_ARM, load_arm
from ...arm.dynamics import dynamics_functions
from ...arm.jacobians import rnea_jacobians
from ...files.zip_archive import write_zip
from ...laws import law, linear_model, norm_optimal, user_law
from ...task.reference_file import read_reference
from .. import build_cache
from . import documentation, memory, resample
from .variables import BASE_UNITS, model_variables, nominal_set, start_values

FMU_NAME = "ilc_controller.fmu"
HERE = Path(__file__).parent
SLAVE = HERE / "slave.py"
LIBRARY = "ilc_controller_lib"


class ControllerBuildError(RuntimeError):
    """Packing the controller FMU failed; the message says which step and why."""


def build_controller_fmu(build_dir: Path, reference_csv: Path, force: bool = False, progress=None,
                         arm=DEFAULT_ARM) -> Path:
    """Write build_dir/ilc_controller.fmu for `arm` (a name, path or Arm: its variable table and nominal
    rnea) with reference_csv as its bundled reference; return its path. `progress` (if given) hears whether
    it was packed or up to date."""
    progress = progress or (lambda message: None)
    arm = load_arm(arm)
    build_dir, reference_csv = Path(build_dir), Path(reference_csv)
    reference = read_reference(reference_csv, arm.n)
    files = _resources(arm, reference_csv)
    sources = [Path(__file__), Path(documentation.__file__), documentation.RUN_TRIALS,
               Path(__file__).parent.parent / "html_contents.py"]
    variables = _variables(arm, reference)
    key = _digest(files, extra=[f"pythonfmu {version('pythonfmu')}", json.dumps(variables)]
                  + [path.read_text() for path in sources])
    files["model.json"] = _model_json(arm, reference, key, variables)

    fmu = build_dir / FMU_NAME
    stamp = build_dir / (FMU_NAME + ".stamp")
    if not force and build_cache.up_to_date(fmu, stamp, key):
        progress(f"{FMU_NAME} up to date")
        return fmu

    progress(f"packing {FMU_NAME} (pythonfmu) ...")
    build_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="ilc_controller_") as tmp:
        write_zip(fmu, _normalised(_pythonfmu_build(Path(tmp), files)))
    build_cache.record(fmu, stamp, key)
    return fmu


def _resources(arm, reference_csv):
    """The files of the FMU's resources folder apart from model.json: relative path -> bytes."""
    package = HERE.parent.parent
    return {
        "ilc_controller.py": SLAVE.read_bytes(),
        # The bundle mirrors ilc_fmi's layout, so that the modules' relative imports hold in both.
        f"{LIBRARY}/__init__.py": b'"""The learning law, memory and reference reader of ilc_controller.fmu."""\n',
        f"{LIBRARY}/files/__init__.py": b"",
        f"{LIBRARY}/files/regular.py": (package / "files" / "regular.py").read_bytes(),
        f"{LIBRARY}/task/__init__.py": b"",
        f"{LIBRARY}/task/reference_file.py": (package / "task" / "reference_file.py").read_bytes(),
        f"{LIBRARY}/laws/__init__.py": b"",
        f"{LIBRARY}/laws/law.py": Path(law.__file__).read_bytes(),
        f"{LIBRARY}/laws/user_law.py": Path(user_law.__file__).read_bytes(),
        f"{LIBRARY}/laws/linear_model.py": Path(linear_model.__file__).read_bytes(),
        f"{LIBRARY}/laws/norm_optimal.py": Path(norm_optimal.__file__).read_bytes(),
        f"{LIBRARY}/fmu/__init__.py": b"",
        f"{LIBRARY}/fmu/controller/__init__.py": b"",
        f"{LIBRARY}/fmu/controller/memory.py": Path(memory.__file__).read_bytes(),
        f"{LIBRARY}/fmu/controller/resample.py": Path(resample.__file__).read_bytes(),
        "rnea.casadi": dynamics_functions(arm)["rnea"].serialize().encode(),
        "rnea_jacobians.casadi": rnea_jacobians(arm).serialize().encode(),
        "reference.csv": reference_csv.read_bytes(),
        "requirements.txt": f"numpy>=1.24\nscipy>=1.10\ncasadi>={ca.__version__}\n".encode(),
    }


def _variables(arm, reference):
    """The variable table (`variables.model_variables`) as the slave reads it from model.json, in the order
    of the value references."""
    fields = ("name", "type", "causality", "variability", "initial", "start", "unit", "min", "description")
    return [{f: getattr(v, f) for f in fields} for v in model_variables(arm, start_values(arm, reference))]


def _model_json(arm, reference, key, variables):
    units = sorted({v["unit"] for v in variables if v["unit"]})
    model = {
        "guid": str(uuid.uuid5(uuid.NAMESPACE_URL, f"ilc-fmi:ilc_controller:{key}")),
        "casadi_version": ca.__version__,
        "arm": arm.name,
        "arm_title": arm.title,
        "n_joints": arm.n,
        "nominal_set": nominal_set(arm),
        "reference_dt": reference.dt,
        "reference_duration": float(reference.time[-1]),
        "variables": variables,
        "base_units": {name: BASE_UNITS[name] for name in units},
    }
    return json.dumps(model, indent=1).encode()


def _digest(files, extra):
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode() + b"\0" + _sha256(files[name]).encode() + b"\0")
    for text in extra:
        h.update(text.encode() + b"\0")
    return h.hexdigest()


def _sha256(data):
    return hashlib.sha256(data).hexdigest()


def _pythonfmu_build(tmp, files):
    """Stage the files and run `pythonfmu build` in a child process, which imports the slave."""
    stage, out = tmp / "stage", tmp / "out"
    for name, data in files.items():
        path = stage / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    top_level = sorted({name.split("/")[0] for name in files} - {"ilc_controller.py"})
    project_files = [str(stage / name) for name in top_level]
    command = [
        sys.executable, "-m", "pythonfmu", "build", "-f", str(stage / "ilc_controller.py"), "-d", str(out),
        "--no-variable-step", *project_files,
    ]
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    result = subprocess.run(command, cwd=tmp, env=env, capture_output=True, text=True)
    packed = out / FMU_NAME
    if result.returncode != 0 or not packed.is_file():
        lines = (result.stderr or result.stdout).strip().splitlines() or ["no output"]
        raise ControllerBuildError(f"pythonfmu build of {FMU_NAME} failed: {lines[-1]}")
    return packed


def _normalised(packed):
    """The FMU's entries as pythonfmu packed them, plus the documentation page and its fmpy example."""
    with zipfile.ZipFile(packed) as z:
        entries = {info.filename: z.read(info) for info in z.infolist() if not info.is_dir()}
    model = json.loads(entries["resources/model.json"])
    entries["documentation/index.html"] = documentation.index_html(entries["modelDescription.xml"], model)
    entries["documentation/run_trials.py"] = documentation.RUN_TRIALS.read_bytes()
    return entries
