"""Every binary the FMUs ship needs no more than docs/fmus.md ("Where the binaries run") says: the C FMUs glibc
2.17 on Linux, the Windows runtime only, macOS 11 on both Mach-O architectures; pythonfmu's binaries of the
Python-backed controller what its table rows name. Read from the files themselves, and checked against
binutils' and LLVM's own readers where those are installed."""

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

from ilc_fmi.fmu import binary_floor, toolchain

GLIBC_FLOOR = (2, 17)
MACOS_FLOOR = (11, 0, 0)
C_LINUX_LIBRARIES = {"libc.so.6", "libm.so.6"}
C_WINDOWS_DLLS = {"kernel32.dll"}  # and the Universal C Runtime, api-ms-win-crt-*.dll
# pythonfmu's prebuilt binaries in ilc_controller.fmu, as the docs state them
PYTHON_LINUX_FLOORS = {"GLIBC": (2, 32), "GLIBCXX": (3, 4, 30), "CXXABI": (1, 3, 9), "GCC": (3, 0)}
PYTHON_LINUX_LIBRARIES = {"libstdc++.so.6", "libgcc_s.so.1", "libc.so.6"}
PYTHON_WINDOWS_DLLS = {"python3.dll", "msvcp140.dll", "vcruntime140.dll", "vcruntime140_1.dll", "kernel32.dll"}
DOCS = Path(__file__).resolve().parent.parent / "docs" / "fmus.md"


def _universal_crt(name):
    return name.startswith("api-ms-win-crt-") and name.endswith(".dll")


@pytest.fixture(scope="module")
def shipped(plant_fmu, plant_fmu3, native_controller_fmu):
    """{"fmu:binaries/...": bytes} of every binary of the three C FMUs."""
    binaries = {}
    for fmu in (plant_fmu, plant_fmu3, native_controller_fmu):
        with zipfile.ZipFile(fmu) as archive:
            for name in archive.namelist():
                if name.startswith("binaries/"):
                    binaries[f"{fmu.name}:{name}"] = archive.read(name)
    return binaries


def _of_kind(shipped, suffix):
    found = {name: data for name, data in shipped.items() if name.endswith(suffix)}
    if not found:
        pytest.skip(f"no {suffix} binary in the FMUs (zig not installed: pip install ziglang)")
    return found


def test_every_linux_binary_needs_glibc_2_17_at_most(shipped, tmp_path):
    libraries = _of_kind(shipped, ".so")
    assert len(libraries) == 3 or toolchain.uses_host_compiler("linux-x86_64")
    if toolchain.uses_host_compiler("linux-x86_64"):
        pytest.skip("zig not installed: linux64 was built against this machine's glibc")
    objdump = shutil.which("objdump")
    for name, data in libraries.items():
        needed = binary_floor.glibc_versions(data)
        assert needed, f"{name} needs no glibc symbol version at all: not read"
        assert binary_floor.glibc_floor(data) <= GLIBC_FLOOR, f"{name} needs {sorted(needed)}"
        if objdump:  # binutils' reading of the same file names the same versions
            path = tmp_path / "lib.so"
            path.write_bytes(data)
            listing = subprocess.run([objdump, "-T", str(path)], capture_output=True, text=True, check=True).stdout
            theirs = {tuple(map(int, v.split("."))) for v in re.findall(r"\(GLIBC_([\d.]+)\)", listing)}
            assert theirs == needed, name


def test_every_macos_slice_needs_macos_11_at_most(shipped, tmp_path):
    libraries = _of_kind(shipped, ".dylib")
    slices = {(name, arch): minos for name, data in libraries.items()
              for arch, minos in binary_floor.macos_minimums(data).items()}
    # darwin64 of both FMI 2.0 FMUs is universal, FMI 3.0 has a thin library per architecture
    assert sorted(arch for _, arch in slices) == ["arm64"] * 3 + ["x86_64"] * 3
    assert all(minos == MACOS_FLOOR for minos in slices.values()), slices
    objdump = shutil.which("llvm-objdump")
    if objdump:  # LLVM's reading of the same load command
        for name, arch in slices:
            path = tmp_path / "lib.dylib"
            path.write_bytes(libraries[name])
            listing = subprocess.run([objdump, "--macho", "--private-headers", f"--arch={arch}", str(path)],
                                     capture_output=True, text=True, check=True).stdout
            assert re.findall(r"minos ([\d.]+)", listing) == ["11.0"], (name, arch)


def test_every_linux_binary_of_the_c_fmus_needs_libc_and_libm_only(shipped):
    for name, data in _of_kind(shipped, ".so").items():
        assert set(binary_floor.needed_libraries(data)) <= C_LINUX_LIBRARIES, name
        assert set(binary_floor.version_floors(data)) == {"GLIBC"}, name  # no C++ runtime, no libgcc_s


def _objdump_imports(objdump, path):
    listing = subprocess.run([objdump, "-p", str(path)], capture_output=True, text=True, check=True).stdout
    return [line.split(":", 1)[1].strip().lower() for line in listing.splitlines() if "DLL Name:" in line]


def test_every_windows_binary_of_the_c_fmus_imports_kernel32_and_the_universal_crt_only(shipped, tmp_path):
    libraries = _of_kind(shipped, ".dll")
    objdump = shutil.which("objdump")
    for name, data in libraries.items():
        imports = binary_floor.pe_imports(data)
        assert "kernel32.dll" in imports and any(_universal_crt(dll) for dll in imports), name
        assert [dll for dll in imports if dll not in C_WINDOWS_DLLS and not _universal_crt(dll)] == [], name
        if objdump:
            path = tmp_path / "lib.dll"
            path.write_bytes(data)
            assert _objdump_imports(objdump, path) == imports, name


@pytest.fixture(scope="module")
def python_backed(controller_fmu):
    """{platform: bytes} of ilc_controller.fmu's binaries (pythonfmu's)."""
    with zipfile.ZipFile(controller_fmu) as archive:
        return {name.split("/")[1]: archive.read(name) for name in archive.namelist()
                if name.startswith("binaries/") and not name.endswith("/")}


def test_the_python_backed_linux_binary_needs_what_the_docs_state(python_backed, tmp_path):
    data = python_backed["linux64"]
    floors = binary_floor.version_floors(data)
    assert set(floors) == set(PYTHON_LINUX_FLOORS)
    assert all(floors[interface] <= PYTHON_LINUX_FLOORS[interface] for interface in floors), floors
    assert set(binary_floor.needed_libraries(data)) <= PYTHON_LINUX_LIBRARIES
    readelf = shutil.which("readelf")
    if readelf:  # binutils' reading of the version needs and the dynamic section
        path = tmp_path / "lib.so"
        path.write_bytes(data)
        versions = subprocess.run([readelf, "-V", str(path)], capture_output=True, text=True, check=True).stdout
        needs = versions.split("'.gnu.version_r'")[1]
        assert set(re.findall(r"Name: (\S+)", needs)) == binary_floor.symbol_versions(data)
        dynamic = subprocess.run([readelf, "-d", str(path)], capture_output=True, text=True, check=True).stdout
        assert re.findall(r"\(NEEDED\).*\[(.+)\]", dynamic) == binary_floor.needed_libraries(data)


def test_the_python_backed_windows_binary_imports_what_the_docs_state(python_backed, tmp_path):
    imports = binary_floor.pe_imports(python_backed["win64"])
    assert {"python3.dll", "vcruntime140_1.dll"} <= set(imports)
    assert [dll for dll in imports if dll not in PYTHON_WINDOWS_DLLS and not _universal_crt(dll)] == []
    objdump = shutil.which("objdump")
    if objdump:
        path = tmp_path / "lib.dll"
        path.write_bytes(python_backed["win64"])
        assert _objdump_imports(objdump, path) == imports


def test_the_docs_state_each_floor_the_tests_check():
    text = DOCS.read_text().split("## Where the binaries run")[1].split("\n## ")[0]
    stated = [f"GLIBC_{'.'.join(map(str, GLIBC_FLOOR))}", "GLIBC_2.14", "glibc 2.17 or newer", "minos 11.0",
              "`kernel32.dll` and the Universal C Runtime (`api-ms-win-crt-*.dll`) only",
              *(f"{interface}_{'.'.join(map(str, version))}" for interface, version in PYTHON_LINUX_FLOORS.items()),
              *(f"`{library}`" for library in sorted(C_LINUX_LIBRARIES | PYTHON_LINUX_LIBRARIES)),
              "`python3.dll`", "`MSVCP140.dll`", "`VCRUNTIME140.dll`", "`VCRUNTIME140_1.dll`"]
    assert [phrase for phrase in stated if phrase not in text] == []


def test_a_newer_symbol_version_is_read_as_the_floor(tmp_path):
    """The reader itself: a library calling a function glibc versioned later (memfd_create, 2.27) shows it."""
    cc = shutil.which("cc")
    if cc is None or not toolchain.available("linux-x86_64"):
        pytest.skip("no C compiler for Linux here")
    source = tmp_path / "uses_memfd.c"
    source.write_text('#define _GNU_SOURCE\n#include <sys/mman.h>\n'
                      'int open_it(void) { return memfd_create("x", 0); }\n')
    library = tmp_path / "uses_memfd.so"
    subprocess.run([cc, "-shared", "-fPIC", str(source), "-o", str(library)], check=True)
    assert binary_floor.glibc_floor(library.read_bytes()) >= (2, 27)


def test_a_cpp_library_shows_its_libstdcxx_needs(tmp_path):
    """The reader itself: a C++ library that throws needs libstdc++ and names its GLIBCXX and CXXABI versions."""
    cxx = shutil.which("g++")
    if cxx is None:
        pytest.skip("no C++ compiler here")
    source = tmp_path / "throws.cpp"
    source.write_text('#include <stdexcept>\n#include <string>\n'
                      'extern "C" int throws(int x) { if (x) throw std::runtime_error(std::to_string(x)); '
                      'return 0; }\n')
    library = tmp_path / "throws.so"
    subprocess.run([cxx, "-shared", "-fPIC", str(source), "-o", str(library)], check=True)
    data = library.read_bytes()
    assert "libstdc++.so.6" in binary_floor.needed_libraries(data)
    floors = binary_floor.version_floors(data)
    assert floors["GLIBCXX"] >= (3, 4) and floors["CXXABI"] >= (1, 3)


def test_a_file_of_another_format_is_refused():
    with pytest.raises(binary_floor.BinaryFormatError, match="not a 64-bit little-endian ELF"):
        binary_floor.glibc_versions(b"MZ\x90\x00" + bytes(60))
    with pytest.raises(binary_floor.BinaryFormatError, match="not a 64-bit little-endian Mach-O"):
        binary_floor.macos_minimums(b"\x7fELF" + bytes(60))
    with pytest.raises(binary_floor.BinaryFormatError, match="not a PE file"):
        binary_floor.pe_imports(b"\x7fELF" + bytes(60))
