"""The plant FMU's binaries for every platform: the win64 DLL run under Wine, the darwin64 binaries checked for
format and exports, cross builds reproducible, and a build without zig that says what it left out."""

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmi_hosts
import numpy as np
import pytest
from fmpy import extract, read_model_description

from ilc_fmi.fmu import binary_floor, toolchain
from ilc_fmi.fmu.plant import build_plant_fmu

FMI2_FUNCTIONS = 44
FMI3_FUNCTIONS = 75  # the FMI3_Export declarations of fmi3Functions.h


@pytest.fixture(scope="module")
def unzipped(plant_fmu, tmp_path_factory):
    return Path(extract(str(plant_fmu), str(tmp_path_factory.mktemp("platforms"))))


def _need(path, what):
    if not path.is_file():
        pytest.skip(f"the FMU has no {what} binary (zig not installed: pip install ziglang)")


def _tool(name):
    path = shutil.which(name)
    if path is None:
        pytest.skip(f"{name} not installed")
    return path


@pytest.mark.parametrize("edition, linux, windows", [("2.0", "linux64/iiwa14.so", "win64/iiwa14.dll"),
                                                      ("3.0", "x86_64-linux/iiwa14_fmi3.so",
                                                       "x86_64-windows/iiwa14_fmi3.dll")])
def test_windows_binary_runs_under_wine_and_equals_linux(unzipped, unzipped3, tmp_path, edition, linux, windows):
    folder = unzipped if edition == "2.0" else unzipped3
    dll = folder / "binaries" / windows
    _need(dll, windows.split("/")[0])
    wine, why = fmi_hosts.wine()
    if wine is None:
        pytest.skip(why)
    guid = read_model_description(str(folder)).guid
    torques = tmp_path / "tau.txt"
    np.savetxt(torques, fmi_hosts.swing_torques(2.0), fmt="%.17g")
    native = fmi_hosts.build_host(tmp_path, windows=False)
    host_exe = fmi_hosts.build_host(tmp_path, windows=True)
    shutil.copy(dll, tmp_path / dll.name)
    q_linux, _ = fmi_hosts.run_host([str(native)], folder / "binaries" / linux, guid, torques, tmp_path / "linux.csv",
                                    tmp_path)
    q_wine, _ = fmi_hosts.run_host([*wine, host_exe.name], Path(dll.name), guid, torques.name, Path("wine.csv"),
                                   tmp_path)
    assert q_wine.shape == q_linux.shape == (1972, 7)
    assert np.ptp(q_linux, axis=0).min() > 0.3  # every joint swings
    # The same C (-ffp-contract=off) on the same torques (17 digits): only Windows' and glibc's sin and cos may
    # differ, in the last bit, which 2 s of swinging carry to 7.2e-14 rad (seen); numpy takes no part.
    np.testing.assert_allclose(q_wine, q_linux, rtol=0, atol=1e-12)


def test_win64_binary_exports_the_fmi2_functions_and_needs_only_the_windows_runtime(unzipped):
    dll = unzipped / "binaries" / "win64" / "iiwa14.dll"
    _need(dll, "win64")
    listing = subprocess.run([_tool("objdump"), "-p", str(dll)], capture_output=True, text=True, check=True).stdout
    imports = {line.split(":", 1)[1].strip().lower() for line in listing.splitlines() if "DLL Name:" in line}
    assert imports and all(name == "kernel32.dll" or name.startswith("api-ms-win-crt-") for name in imports), imports
    table = listing.split("[Ordinal/Name Pointer] Table")[1].split("\n\n")[0]
    exported = [line.split()[-1] for line in table.strip().splitlines()]
    assert len(exported) == FMI2_FUNCTIONS and all(name.startswith("fmi2") for name in exported)


@pytest.fixture(scope="module")
def unzipped3(plant_fmu3, tmp_path_factory):
    return Path(extract(str(plant_fmu3), str(tmp_path_factory.mktemp("platforms3"))))


@pytest.mark.parametrize("edition, folder, arch", [("2.0", "darwin64", "x86_64"), ("2.0", "darwin64", "arm64"),
                                                   ("3.0", "x86_64-darwin", "x86_64"),
                                                   ("3.0", "aarch64-darwin", "arm64")])
def test_darwin_binaries_are_mach_o_and_export_exactly_the_fmi_functions(unzipped, unzipped3, edition, folder, arch):
    """FMI 2.0's darwin64 is a universal binary with both slices; FMI 3.0 has a thin binary per folder."""
    identifier = "iiwa14" if edition == "2.0" else "iiwa14_fmi3"  # the binary is named by the model identifier
    dylib = (unzipped if edition == "2.0" else unzipped3) / "binaries" / folder / f"{identifier}.dylib"
    _need(dylib, folder)
    prefix, count = ("_fmi2", FMI2_FUNCTIONS) if edition == "2.0" else ("_fmi3", FMI3_FUNCTIONS)
    nm, objdump = _tool("llvm-nm"), _tool("llvm-objdump")
    header = subprocess.run([objdump, "--macho", "--private-header", f"--arch={arch}", str(dylib)],
                            capture_output=True, text=True, check=True).stdout
    assert "MH_MAGIC_64" in header and "DYLIB" in header and ("X86_64" if arch == "x86_64" else "ARM64") in header
    symbols = subprocess.run([nm, "-g", "--defined-only", f"--arch={arch}", str(dylib)], capture_output=True,
                             text=True, check=True).stdout.split("\n")
    names = {line.split()[-1] for line in symbols if line.strip()}
    # the macOS linker defines these two in every dylib; everything else is ours
    names -= {"__mh_dylib_header", "___dso_handle"}
    assert len(names) == count and all(name.startswith(prefix) for name in names), sorted(names)
    used = subprocess.run([objdump, "--macho", "--dylibs-used", f"--arch={arch}", str(dylib)], capture_output=True,
                          text=True, check=True).stdout.splitlines()[1:]
    assert [line.split()[0] for line in used] == [f"@rpath/{identifier}.dylib", "/usr/lib/libSystem.B.dylib"]


def test_cross_builds_are_reproducible(plant_fmu, tmp_path):
    if not toolchain.zig_available():
        pytest.skip("zig not installed (pip install ziglang)")
    other = build_plant_fmu(tmp_path / "elsewhere", cache_dir=tmp_path / "empty-cache")  # every binary compiled anew
    with zipfile.ZipFile(plant_fmu) as a, zipfile.ZipFile(other) as b:
        names = [n for n in a.namelist() if n.startswith("binaries/")]
        assert len(names) == 3
        for name in names:
            assert a.read(name) == b.read(name), name


def test_without_zig_the_build_makes_linux64_and_says_what_it_left_out(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(toolchain, "zig_available", lambda: False)
    fmu = build_plant_fmu(tmp_path, cache_dir=tmp_path / "cache")
    out, err = capsys.readouterr()
    assert "leaving out win64, darwin64" in out
    with zipfile.ZipFile(fmu) as archive:
        assert [n for n in archive.namelist() if n.startswith("binaries/")] == ["binaries/linux64/iiwa14.so"]
        documentation = archive.read("documentation/index.html").decode()
        library = archive.read("binaries/linux64/iiwa14.so")
    assert documentation.count("not in this FMU: it was built without zig") == 2
    assert "built without zig against this machine" in documentation
    # the machine's compiler links against the machine's glibc; the build says which glibc the binary needs
    floor = ".".join(map(str, binary_floor.glibc_floor(library)))
    assert err == (f"ilc-fmi: warning: iiwa14 for linux64, built with the machine's C compiler, needs glibc {floor} "
                   "or newer (with zig, pip install ziglang: glibc 2.17)\n")
    objdump = shutil.which("objdump")
    if objdump:
        (tmp_path / "plant.so").write_bytes(library)
        listing = subprocess.run([objdump, "-T", str(tmp_path / "plant.so")], capture_output=True, text=True,
                                 check=True).stdout
        newest = max(tuple(map(int, v.split("."))) for v in re.findall(r"\(GLIBC_([\d.]+)\)", listing))
        assert floor == ".".join(map(str, newest))
