"""Build `ilc_controller_native.fmu`: the learning controller in C, an FMI 2.0 Co-Simulation FMU that needs
nothing but itself on the host (no Python).

Its sources are the FMI 2.0 plumbing, instance and model interface shared with the plant (fmu_src/common), the
controller model (fmu_src/controller) and the files generated from its variable table (native_sources);
binaries for linux64 and, with zig installed, win64 and darwin64 (universal). Cached by a digest of
everything it is made from and reproducible: the same inputs give the same bytes, the GUID included.
"""

import hashlib
from pathlib import Path

import casadi

from ... import locations
from ...arm import DEFAULT_ARM, load_arm
from ...files.zip_archive import write_zip
from ...task.reference_file import read_reference
from .. import build_cache, toolchain
from ..plant.build import EDITIONS, buildable_platforms, compile_binaries, fmu_guid
from . import documentation, native_documentation, native_linearised, native_sources
from .native_sources import MODEL_IDENTIFIER

FMU_NAME = f"{MODEL_IDENTIFIER}.fmu"
EDITION = EDITIONS["2.0"]  # the FMI version, its plumbing, headers and platforms
HERE = Path(__file__).resolve().parent
# fmu_src/ paths of the hand-written sources and headers, and the C files compiled.
HAND_WRITTEN = (
    "common/fmi2Functions.c", "common/instance.c", "common/instance.h", "common/model.h", "common/internal_names.h",
    "controller/config.h", "controller/model.c", "controller/law.c", "controller/law.h",
    "controller/files.c", "controller/files.h", "controller/npy.c", "controller/npy.h",
    "controller/reference_csv.c", "controller/reference_csv.h", "controller/q_filter.c", "controller/q_filter.h",
    "controller/resample.c", "controller/resample.h", "controller/norm_optimal.c", "controller/norm_optimal.h",
    *(f"include/{name}" for name in EDITION.headers),
)
SOURCE_FILES = ("fmi2Functions.c", "instance.c", "model.c", "law.c", "files.c", "npy.c", "reference_csv.c",
                "q_filter.c", "resample.c", "variables.c", f"{native_sources.RNEA_BASENAME}.c",
                "norm_optimal.c", f"{native_linearised.JACOBIANS_BASENAME}.c")
GENERATORS = ("native_build.py", "native_sources.py", "variables.py", "native_documentation.py",
              "documentation.py", "run_trials.py", "native_linearised.py")


def _progress(message: str) -> None:
    print(f"controller (native): {message}", flush=True)


def _inputs_digest(arm, reference_csv: Path, built) -> str:
    digest = hashlib.sha256()
    digest.update(f"arm {arm.digest}\0".encode())
    paths = [locations.FMU_SRC / name for name in HAND_WRITTEN] + [HERE / name for name in GENERATORS]
    shared = ("c_variables.py", "codegen.py", "model_description.py", "html_contents.py", "toolchain.py")
    paths += [HERE.parent / name for name in shared]
    paths += [HERE.parent / "plant" / name for name in ("variables.py", "build.py")]
    paths += [HERE.parent.parent / "laws" / name for name in ("law.py", "norm_optimal.py")]
    paths += [HERE.parent.parent / "arm" / name
              for name in ("dynamics.py", "jacobians.py", "kinematics.py", "parameters.py", "description.py")]
    for path in paths:
        digest.update(f"{path.parent.name}/{path.name}\0".encode() + path.read_bytes() + b"\0")
    digest.update(reference_csv.read_bytes())
    targets = sorted({t for p in built for t in EDITION.platforms[p]})
    digest.update("\0".join([casadi.__version__, *built, *(toolchain.compiler_identity(t) for t in targets)]).encode())
    return digest.hexdigest()


def generate_files(arm, reference_csv: Path, platforms) -> dict[str, bytes]:
    """Every file of the arm's FMU but its binaries, keyed by archive path."""
    reference = read_reference(reference_csv, arm.n)
    dt, duration = reference.dt, float(reference.time[-1])
    sources = {Path(name).name: (locations.FMU_SRC / name).read_bytes() for name in HAND_WRITTEN}
    sources.update({name: text.encode() for name, text in native_sources.rnea_code(arm).items()})
    sources.update({name: text.encode() for name, text in native_linearised.jacobians_code(arm).items()})
    sources["variables.c"] = native_sources.variables_c(arm, reference).encode()
    placeholder = native_sources.model_description_xml(arm, "{}", SOURCE_FILES, reference)
    reference_bytes = reference_csv.read_bytes()
    guid = fmu_guid(dict(sources, **{"modelDescription.xml": placeholder, "resources/reference.csv": reference_bytes}),
                    MODEL_IDENTIFIER)
    sources["variables.h"] = native_sources.variables_h(arm, guid).encode()
    files = {f"sources/{name}": data for name, data in sources.items()}
    description = native_sources.model_description_xml(arm, guid, SOURCE_FILES, reference)
    files["modelDescription.xml"] = description
    files["resources/reference.csv"] = reference_bytes
    files["documentation/index.html"] = native_documentation.index_html(description, dt, duration, platforms,
                                                                        documentation.arm_facts(arm))
    files["documentation/run_trials.py"] = native_documentation.RUN_TRIALS.read_bytes()
    return files


def build_native_controller_fmu(build_dir, reference_csv, force=False, progress=None, cache_dir=None,
                                arm=DEFAULT_ARM) -> Path:
    """Write build_dir/ilc_controller_native.fmu for `arm` (a name, path or Arm: its variable table and its
    nominal rnea compiled) with reference_csv bundled as resources/reference.csv.

    Returns at once when it was built from the same inputs before (`force` rebuilds anyway); libraries
    are kept in `cache_dir` (default: toolchain.default_cache_dir()). `progress` hears each step.
    """
    progress = progress or _progress
    arm = load_arm(arm)
    build_dir, reference_csv = Path(build_dir), Path(reference_csv)
    built, left_out = buildable_platforms(EDITION)
    fmu = build_dir / FMU_NAME
    stamp = build_dir / f"{FMU_NAME}.stamp"
    digest = _inputs_digest(arm, reference_csv, built)
    if not force and build_cache.up_to_date(fmu, stamp, digest):
        progress(f"{FMU_NAME} up to date")
        return fmu
    if left_out:
        progress(f"zig not installed (pip install ziglang): leaving out {', '.join(left_out)}")
    progress("generating the sources and the model description")
    files = generate_files(arm, reference_csv, built)
    files.update(compile_binaries(EDITION, files, built, SOURCE_FILES, MODEL_IDENTIFIER, cache_dir, progress))
    build_dir.mkdir(parents=True, exist_ok=True)
    write_zip(fmu, files)
    build_cache.record(fmu, stamp, digest)
    progress(f"wrote {fmu} ({fmu.stat().st_size // 1024} KiB; binaries for {', '.join(built)})")
    return fmu

