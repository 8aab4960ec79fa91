"""Every binary the C FMUs ship loads on the oldest system they claim: glibc 2.17 on Linux, macOS 11 on both
Mach-O architectures. The versions are read from the files themselves, and checked against binutils' and
LLVM's own readers where those are installed."""

import re
import shutil
import subprocess
import zipfile

import pytest

from ilc_fmi import binary_floor, toolchain

GLIBC_FLOOR = (2, 17)
MACOS_FLOOR = (11, 0, 0)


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


def test_a_file_of_another_format_is_refused():
    with pytest.raises(binary_floor.BinaryFormatError, match="not a 64-bit little-endian ELF"):
        binary_floor.glibc_versions(b"MZ\x90\x00" + bytes(60))
    with pytest.raises(binary_floor.BinaryFormatError, match="not a 64-bit little-endian Mach-O"):
        binary_floor.macos_minimums(b"\x7fELF" + bytes(60))
