"""Group 5: the plant's binaries per platform: build time cold and cached, FMU sizes, and one co-simulation
trajectory of the win64 DLL under Wine against the linux64 binary.

Build times are per library (toolchain.library) for each target: "first" with zig's own cache empty too
(zig then builds the target's C runtime once; what a new machine pays), "cold" with only our library cache
empty, "cached" with the library taken from the cache. The Wine run is tests/hosts/cs_host.c, built natively
and for Windows, on the computed-torque profile of a 1 - cos swing (tests/fmi_hosts.py).
"""

import importlib.util
import os
import shutil
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description

from ilc_fmi.arm import load_arm
from ilc_fmi.fmu import toolchain
from ilc_fmi.fmu.plant.build import EDITIONS, buildable_platforms, generate_sources

from .common import ROOT


def _fmi_hosts():
    spec = importlib.util.spec_from_file_location("fmi_hosts", ROOT / "tests" / "fmi_hosts.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


IIWA = load_arm("iiwa14")


def _build_once(target, sources, edition, cache_dir, env=None) -> float:
    """Seconds to get the plant's library for the target from cache_dir, building it if it is not there."""
    saved = dict(os.environ)
    os.environ.update(env or {})
    start = time.perf_counter()
    try:
        toolchain.library(target, sources, edition.source_files(IIWA), cache_dir, IIWA.name)
    finally:
        os.environ.clear()
        os.environ.update(saved)
    return time.perf_counter() - start


def _build_times(first: bool, echo) -> None:
    edition = EDITIONS["2.0"]
    built, left_out = buildable_platforms(edition)
    targets = sorted({t for p in built for t in edition.platforms[p]})
    echo("| target | first (zig cache empty) | cold (library cache empty) | cached |")
    echo("|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="ilc-fmi-bench-") as tmp:
        sources = Path(tmp) / "sources"
        sources.mkdir()
        for name, data in generate_sources(IIWA, edition, built).items():
            if name.startswith("sources/"):
                (sources / name[len("sources/"):]).write_bytes(data)
        for target in targets:
            fresh = None
            if first and toolchain.TARGETS[target].zig:
                zig_cache = {"ZIG_GLOBAL_CACHE_DIR": str(Path(tmp) / f"zig-{target}")}
                fresh = _build_once(target, sources, edition, Path(tmp) / f"first-{target}", zig_cache)
            cold = _build_once(target, sources, edition, Path(tmp) / f"cold-{target}")
            cached = _build_once(target, sources, edition, Path(tmp) / f"cold-{target}")
            first_text = f"{fresh:.1f} s" if fresh is not None else "(native compiler)" if first else "skipped"
            echo(f"| {target} | {first_text} | {cold:.1f} s | {cached * 1000:.0f} ms |")
    if left_out:
        echo(f"(left out, zig not installed: {', '.join(left_out)})")


def _sizes(fmus, echo) -> None:
    echo("| FMU | size | binaries |")
    echo("|---|---|---|")
    for fmu in fmus:
        with zipfile.ZipFile(fmu) as archive:
            binaries = ", ".join(f"{Path(i.filename).parent.name} {i.file_size / 1024:.0f} KiB"
                                 for i in archive.infolist() if i.filename.startswith("binaries/"))
        echo(f"| {Path(fmu).name} | {Path(fmu).stat().st_size / 1024:.0f} KiB | {binaries} |")


def _wine(plant_fmu, echo) -> None:
    hosts = _fmi_hosts()
    wine, why = hosts.wine()
    if wine is None or not toolchain.zig_available():
        echo(f"Wine run skipped: {why or 'zig not installed'}")
        return
    with tempfile.TemporaryDirectory(prefix="ilc-fmi-bench-") as tmp:
        tmp = Path(tmp)
        unzipped = Path(extract(str(plant_fmu), str(tmp / "fmu")))
        if not (unzipped / "binaries" / "win64").is_dir():
            echo("Wine run skipped: the FMU has no win64 binary")
            return
        guid = read_model_description(str(unzipped)).guid
        native = hosts.build_host(tmp, windows=False)
        windows = hosts.build_host(tmp, windows=True)
        shutil.copy(unzipped / "binaries" / "win64" / "iiwa14.dll", tmp / "iiwa14.dll")
        echo("| trajectory | linux64 loop | Wine loop | Wine process | max abs q difference |")
        echo("|---|---|---|---|---|")
        for seconds in (2.0, 3.0):  # open loop: after about 3 s the arm leaves the swing and falls
            np.savetxt(tmp / "tau.txt", hosts.swing_torques(seconds), fmt="%.17g")
            q_linux, t_linux = hosts.run_host([str(native)], unzipped / "binaries" / "linux64" / "iiwa14.so", guid,
                                              tmp / "tau.txt", tmp / "linux.csv", tmp)
            start = time.perf_counter()
            q_wine, t_wine = hosts.run_host([*wine, windows.name], Path("iiwa14.dll"), guid, "tau.txt",
                                            Path("wine.csv"), tmp)
            process = time.perf_counter() - start
            steps = len(q_linux)
            echo(f"| {seconds} s, {steps} steps | {t_linux:.3f} s | {t_wine:.3f} s ({t_wine / t_linux:.2f}x) | "
                 f"{process:.2f} s | {np.abs(q_wine - q_linux).max():.1e} rad |")


def run(result, first=True, echo=print):
    echo("## 5. Platforms: cross builds, sizes, win64 under Wine")
    _build_times(first, echo)
    echo("")
    _sizes([result["plant"], result["plant_fmi3"], result["controller_native"]], echo)
    echo("")
    _wine(result["plant"], echo)
    echo("")
