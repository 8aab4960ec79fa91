"""Build the plant FMU of an arm, `<arm>.fmu` (FMI 2.0) and `<arm>_fmi3.fmu` (FMI 3.0; the iiwa's:
iiwa14.fmu, iiwa14_fmi3.fmu): generate the sources, compile a binary per platform, pack the archive with
the arm file as resources/arm.toml; cached by content and reproducible."""

import dataclasses
import hashlib
import sys
import tempfile
import uuid
from dataclasses import dataclass
from pathlib import Path

import casadi
import numpy as np

from ... import locations
from ...arm import DEFAULT_ARM, load_arm
from ...files.zip_archive import write_zip
from .. import binary_floor, build_cache, toolchain
from ..c_variables import variables_c, variables_h
from ..codegen import basename, generate_dynamics_code
from ..model_description import model_description_xml
from ..model_description3 import build_description_xml, model_description3_xml
from .documentation import documentation_html
from .variables import model_identifier

PACKAGE_DIR = Path(__file__).resolve().parent
FMU_PACKAGE_DIR = PACKAGE_DIR.parent  # the generators every FMU shares
ARM_PACKAGE_DIR = FMU_PACKAGE_DIR.parent / "arm"
ARM_RESOURCE = "resources/arm.toml"  # the arm file the FMU was made from
FMU_SRC = locations.FMU_SRC
# The version-neutral instance, the model interface and the plant, shared by both editions (paths in fmu_src/).
MODEL_FILES = ("common/instance.c", "common/instance.h", "common/model.h", "common/internal_names.h",
               "plant/config.h", "plant/model.c", "plant/platform.c", "plant/platform.h")


@dataclass(frozen=True)
class Edition:
    fmi_version: str
    suffix: str  # of the FMU's file name after the arm's name
    plumbing: str  # the FMI functions, in fmu_src/
    headers: tuple[str, ...]  # the standard's headers, in fmu_src/include/
    platforms: dict[str, tuple[str, ...]]  # binaries/<platform> -> toolchain targets (two: a universal binary)

    def fmu_name(self, arm) -> str:
        return f"{arm.name}{self.suffix}"

    def source_files(self, arm) -> tuple[str, ...]:
        return (Path(self.plumbing).name, "instance.c", "model.c", "platform.c", "variables.c", f"{basename(arm)}.c")


EDITIONS = {
    "2.0": Edition("2.0", ".fmu", "common/fmi2Functions.c",
                   ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
                   {"linux64": ("linux-x86_64",), "win64": ("windows-x86_64",),
                    "darwin64": ("macos-x86_64", "macos-aarch64")}),
    "3.0": Edition("3.0", "_fmi3.fmu", "common/fmi3Functions.c",
                   ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
                   {"x86_64-linux": ("linux-x86_64",), "x86_64-windows": ("windows-x86_64",),
                    "x86_64-darwin": ("macos-x86_64",), "aarch64-darwin": ("macos-aarch64",)}),
}


class PlantBuildError(RuntimeError):
    """The plant FMU could not be built; the message says which step failed and why."""


def _progress(message: str) -> None:
    print(f"plant: {message}", flush=True)


def buildable_platforms(edition: Edition) -> tuple[list[str], list[str]]:
    """(platforms this machine can build, platforms it cannot) for the edition."""
    built, left_out = [], []
    for platform, targets in edition.platforms.items():
        (built if all(toolchain.available(t) for t in targets) else left_out).append(platform)
    if toolchain.NATIVE not in {t for p in built for t in edition.platforms[p]}:
        raise PlantBuildError("building the plant FMU needs Linux on x86-64 with a C compiler")
    return built, left_out


def _wrapper_paths(edition: Edition) -> list[Path]:
    return [FMU_SRC / name for name in (*MODEL_FILES, edition.plumbing)] + \
        [FMU_SRC / "include" / name for name in edition.headers]


def _input_files(edition: Edition) -> list[Path]:
    files = [p for d in (PACKAGE_DIR, FMU_PACKAGE_DIR, ARM_PACKAGE_DIR) for p in d.iterdir() if p.suffix == ".py"]
    files += _wrapper_paths(edition)
    return sorted(files)


def inputs_digest(arm, edition: Edition = EDITIONS["2.0"]) -> str:
    """Hash of everything the arm's FMU is made from: the arm file, the generators, the C wrapper, the FMI
    headers, CasADi's version, the compilers, their flags and the platforms built. Same digest, same FMU."""
    digest = hashlib.sha256()
    digest.update(f"arm {arm.digest}\0home {arm.home.tobytes().hex()} {arm.home_source}\0".encode())
    for path in _input_files(edition):
        if not path.is_file():
            raise PlantBuildError(f"missing build input {path.name} (looked in {path.parent})")
        digest.update(f"{path.parent.name}/{path.name}\0".encode())
        digest.update(path.read_bytes())
    built, _ = buildable_platforms(edition)
    targets = sorted({t for p in built for t in edition.platforms[p]})
    settings = [casadi.__version__, *built, *(toolchain.compiler_identity(t) for t in targets)]
    digest.update("\0".join(settings).encode())
    return digest.hexdigest()


def fmu_guid(files: dict[str, bytes], name: str) -> str:
    """The GUID of the C FMU `name` made of `files` (archive path -> bytes): it changes exactly when the
    model (sources or interface) changes."""
    digest = hashlib.sha256()
    for path in sorted(files):
        digest.update(path.encode() + b"\0" + files[path])
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"ilc-fmi:{name}:{digest.hexdigest()}")) + "}"


def generate_sources(arm, edition: Edition = EDITIONS["2.0"], platforms=None) -> dict[str, bytes]:
    """Every file of the arm's FMU but its binaries (sources/, modelDescription.xml, documentation/, the arm
    file), keyed by archive path. `platforms`: the binaries the FMU will hold, for its documentation."""
    description = model_description_xml if edition.fmi_version == "2.0" else model_description3_xml
    source_files = edition.source_files(arm)
    sources = {name: text.encode() for name, text in generate_dynamics_code(arm).items()}
    sources.update({path.name: path.read_bytes() for path in _wrapper_paths(edition)})
    sources["variables.c"] = variables_c(arm).encode()
    identifier = model_identifier(arm, edition.fmi_version)
    guid = fmu_guid(dict(sources, **{"modelDescription.xml": description(arm, "{}", source_files)}), identifier)
    sources["variables.h"] = variables_h(arm, guid, identifier).encode()
    if edition.fmi_version == "3.0":
        sources["buildDescription.xml"] = build_description_xml(arm, source_files)
    files = {f"sources/{name}": data for name, data in sources.items()}
    files["modelDescription.xml"] = description(arm, guid, source_files)
    built = list(edition.platforms) if platforms is None else platforms
    files["documentation/index.html"] = documentation_html(arm, edition.fmi_version, built).encode()
    files[ARM_RESOURCE] = arm.data
    return files


def compile_binaries(edition: Edition, files: dict[str, bytes], platforms, sources, name, cache_dir=None,
                     progress=_progress) -> dict[str, bytes]:
    """{archive path: bytes} of the binaries `name` for the given platforms, compiled from the FMU's
    `sources/` files (archive path -> bytes): the C files `sources`. Libraries are kept in `cache_dir`
    (default: toolchain.default_cache_dir())."""
    cache_dir = toolchain.default_cache_dir() if cache_dir is None else Path(cache_dir)
    binaries = {}
    with tempfile.TemporaryDirectory(prefix=f"{name}-sources-") as staged:
        sources_dir = Path(staged)
        for path, data in files.items():
            if path.startswith("sources/"):
                (sources_dir / path[len("sources/"):]).write_bytes(data)
        for platform in platforms:
            slices = []
            for target in edition.platforms[platform]:
                progress(f"compiling for {platform} ({target})")
                try:
                    slices.append(toolchain.library(target, sources_dir, sources, cache_dir, name))
                except toolchain.ToolchainError as error:
                    raise PlantBuildError(str(error)) from error
                if toolchain.uses_host_compiler(target):
                    floor = ".".join(map(str, binary_floor.glibc_floor(slices[-1])))
                    # a warning, printed even where progress is not (simulate --quiet)
                    print(f"ilc-fmi: warning: {name} for {platform}, built with the machine's C compiler, needs glibc "
                          f"{floor} or newer (with zig, pip install ziglang: glibc {toolchain.GLIBC_FLOOR})",
                          file=sys.stderr, flush=True)
            suffix = toolchain.TARGETS[edition.platforms[platform][0]].suffix
            data = slices[0] if len(slices) == 1 else toolchain.universal_binary(slices)
            binaries[f"binaries/{platform}/{name}{suffix}"] = data
    return binaries


def start_on_reference(arm, q_d0):
    """The arm with its home (the plant's default q0) the first sample q_d(0) of the reference a controller FMU
    is built with, so that the pair connected with every default starts on it, with no kick."""
    return dataclasses.replace(arm, home=np.array(q_d0, dtype=float),
                               home_source="q_d(0), the first sample of the reference built with it")


def build_plant_fmu(build_dir: Path, force: bool = False, fmi_version: str = "2.0", cache_dir=None,
                    progress=_progress, arm=DEFAULT_ARM) -> Path:
    """Build the plant FMU of `arm` (a name, a path or an Arm), `build_dir/<arm>.fmu` (FMI 2.0) or
    `build_dir/<arm>_fmi3.fmu` (FMI 3.0): Model Exchange and Co-Simulation, a binary for each platform this
    machine can build, the sources and the arm file.

    A second call with unchanged inputs returns the existing FMU at once; `force` rebuilds anyway.
    Libraries are kept in `cache_dir` (default: toolchain.default_cache_dir()) by the digest of their inputs.
    `progress` hears each step (default: printed as `plant: ...`).
    """
    arm = load_arm(arm)
    edition = EDITIONS[fmi_version]
    build_dir = Path(build_dir)
    build_dir.mkdir(parents=True, exist_ok=True)
    built, left_out = buildable_platforms(edition)
    fmu = build_dir / edition.fmu_name(arm)
    digest = inputs_digest(arm, edition)
    stamp = build_dir / f"{fmu.name}.stamp"
    if not force and build_cache.up_to_date(fmu, stamp, digest):
        progress(f"{fmu.name} up to date")
        return fmu
    if left_out:
        progress(f"zig not installed (pip install ziglang): leaving out {', '.join(left_out)}")

    progress(f"generating the forward dynamics and the FMI {fmi_version} model description")
    files = generate_sources(arm, edition, built)
    files.update(compile_binaries(edition, files, built, edition.source_files(arm),
                                  model_identifier(arm, fmi_version), cache_dir, progress))

    write_zip(fmu, files)
    build_cache.record(fmu, stamp, digest)
    progress(f"wrote {fmu} ({fmu.stat().st_size // 1024} KiB; binaries for {', '.join(built)})")
    return fmu
