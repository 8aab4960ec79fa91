"""One C build for every FMU and platform: C sources to a shared library, warning-free and reproducible.

Every platform is compiled with zig (`python -m ziglang cc`, the optional `ziglang` package) for the oldest
system the binaries support: glibc 2.17 on Linux (the manylinux2014 floor), macOS 11 (the first arm64
macOS), Windows 10 with the UCRT. Without zig, Linux x86-64 is built with the machine's C compiler (`CC`,
default `cc`), which links against the machine's glibc. Each library is cached by the digest of everything
it is made from, so an FMU rebuilds only the platforms whose inputs changed.

    library(target, sources_dir, sources, cache_dir) -> bytes of the shared library
"""

import hashlib
import importlib.util
import os
import platform
import shutil
import struct
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cache
from pathlib import Path

WARNINGS = ("-Wall", "-Wextra", "-Wpedantic", "-Werror")
# So that every compiler and platform rounds the same operations the same way: -ffp-contract=off, no fused
# multiply-add; -fno-builtin, a libm call stays a call (clang evaluates pow(s, 2.0) as s * s, which differs
# from libm's pow, and numpy's, in the last bit).
CFLAGS = ("-std=c99", "-O2", "-fvisibility=hidden", "-ffp-contract=off", "-fno-builtin", *WARNINGS)


class ToolchainError(RuntimeError):
    """A library could not be built; the message says which step failed and why."""


@dataclass(frozen=True)
class Target:
    """One operating system and architecture."""

    name: str  # e.g. "windows-x86_64"
    zig: str  # zig's -target, with the oldest OS version the binary supports
    host_fallback: bool  # without zig, the machine's own compiler builds it (on that very platform)
    suffix: str  # .so, .dll, .dylib
    cflags: tuple[str, ...]
    ldflags: tuple[str, ...]


GLIBC_FLOOR = "2.17"
MACOS_FLOOR = "11.0"
TARGETS = {
    t.name: t
    for t in (
        Target("linux-x86_64", f"x86_64-linux-gnu.{GLIBC_FLOOR}", True, ".so", ("-fPIC",),
               ("-shared", "-s", "-Wl,--no-undefined", "-lm")),
        Target("windows-x86_64", "x86_64-windows-gnu", False, ".dll", (), ("-shared", "-s")),
        Target("macos-x86_64", f"x86_64-macos.{MACOS_FLOOR}", False, ".dylib", ("-fPIC",), ("-shared", "-s", "-lm")),
        Target("macos-aarch64", f"aarch64-macos.{MACOS_FLOOR}", False, ".dylib", ("-fPIC",),
               ("-shared", "-s", "-lm")),
    )
}
NATIVE = "linux-x86_64"


def zig_available() -> bool:
    return importlib.util.find_spec("ziglang") is not None


def _on_native_machine() -> bool:
    return sys.platform == "linux" and os.uname().machine == "x86_64"


def uses_host_compiler(target_name: str) -> bool:
    """Whether the target is built with the machine's own compiler (zig is missing), not for its OS floor."""
    return not zig_available() and TARGETS[target_name].host_fallback


def _compiler(target: Target) -> list[str]:
    if uses_host_compiler(target.name):
        return [os.environ.get("CC", "cc")]
    if not zig_available():
        raise ToolchainError(f"building for {target.name} needs zig: pip install ziglang")
    return [sys.executable, "-m", "ziglang", "cc", "-target", target.zig]


def available(target_name: str) -> bool:
    """Whether this machine can build for the target."""
    return zig_available() or (TARGETS[target_name].host_fallback and _on_native_machine())


def minimum_os(target_name: str) -> str:
    """The oldest system a library built here for the target loads on, in words."""
    if uses_host_compiler(target_name):
        glibc = platform.libc_ver()[1] or "unknown"
        return (f"built without zig against this machine's glibc {glibc}: it may need a glibc as new "
                "(the build names the versions it needs)")
    return {"linux": f"glibc {GLIBC_FLOOR} or newer (RHEL/CentOS 7, Ubuntu 14.04, Debian 8 and later)",
            "windows": "Windows 10 or newer (the Universal C Runtime; Windows 7 and 8.1 with its update KB2999226)",
            "macos": f"macOS {MACOS_FLOOR} (Big Sur) or newer"}[target_name.split("-")[0]]


def compiler_identity(target_name: str) -> str:
    return _identity(tuple(_compiler(TARGETS[target_name]) + ["--version"]))


@cache
def _identity(command: tuple[str, ...]) -> str:
    try:
        with tempfile.TemporaryDirectory() as scratch:  # `zig cc -target x86_64-windows-gnu --version` writes a.o
            result = subprocess.run(command, capture_output=True, text=True, check=True, cwd=scratch)
    except (OSError, subprocess.CalledProcessError) as error:
        raise ToolchainError(f"C compiler {' '.join(command[:-1])!r} not usable: {error}") from error
    return result.stdout.splitlines()[0] if result.stdout else command[0]


def _run(command: list[str], cwd: Path, what: str) -> None:
    result = subprocess.run(command, cwd=cwd, capture_output=True, text=True)
    if result.returncode != 0:
        raise ToolchainError(f"{what} failed:\n{(result.stderr or result.stdout).strip()}")


def compile_library(target_name: str, sources_dir: Path, sources, output: Path, *, defines=()) -> None:
    """Compile `sources` (names in sources_dir) into the shared library `output`. Paths are given relative to
    sources_dir and the library is linked under its bare name, so nothing machine-specific ends up in it."""
    target = TARGETS[target_name]
    compiler = _compiler(target)
    output = Path(output).resolve()
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as objects:

        def compile_one(name: str) -> str:
            obj = str(Path(objects) / (Path(name).stem + ".o"))
            command = [*compiler, *CFLAGS, *target.cflags, *(f"-D{d}" for d in defines), "-I.", "-c", name, "-o", obj]
            _run(command, sources_dir, f"compiling {name} for {target.name}")
            return obj

        with ThreadPoolExecutor(max_workers=2) as pool:
            objs = list(pool.map(compile_one, sources))
        link_dir = Path(objects) / "link"
        link_dir.mkdir()
        ldflags = list(target.ldflags)
        if target.name.startswith("macos"):
            ldflags.insert(1, f"-Wl,-install_name,@rpath/{output.name}")
        command = [*compiler, *ldflags[:1], "-o", output.name, *objs, *ldflags[1:]]
        _run(command, link_dir, f"linking {output.name} for {target.name}")
        if target.suffix == ".dll":
            _clear_pe_timestamp(link_dir / output.name)
        shutil.move(str(link_dir / output.name), output)


def _clear_pe_timestamp(path: Path) -> None:
    """The linker writes the time of linking into the PE file header; a fixed 0 makes the DLL reproducible."""
    data = bytearray(path.read_bytes())
    header = struct.unpack_from("<I", data, 0x3C)[0]  # e_lfanew: where "PE\0\0" and the COFF header start
    if data[header:header + 4] != b"PE\0\0":
        raise ToolchainError(f"{path.name} is not a PE file")
    struct.pack_into("<I", data, header + 8, 0)  # COFF TimeDateStamp
    path.write_bytes(bytes(data))


def library(target_name: str, sources_dir: Path, sources, cache_dir: Path, name: str, *, defines=()) -> bytes:
    """The library `name` + suffix built from sources_dir for the target, taken from cache_dir when it was
    built from the same files with the same compiler and flags before."""
    target = TARGETS[target_name]
    digest = hashlib.sha256()
    for path in sorted(Path(sources_dir).iterdir()):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update(Path(__file__).read_bytes())  # how this module builds
    settings = [target_name, name, compiler_identity(target_name), *CFLAGS, *target.cflags, *target.ldflags,
                *sources, *defines]
    digest.update("\0".join(settings).encode())
    cached = Path(cache_dir) / f"{name}-{target_name}-{digest.hexdigest()[:32]}{target.suffix}"
    if not cached.is_file():
        cached.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=cached.parent) as work:
            built = Path(work) / (name + target.suffix)
            compile_library(target_name, sources_dir, sources, built, defines=defines)
            os.replace(built, cached)
    return cached.read_bytes()


def default_cache_dir() -> Path:
    """Where built libraries are kept: $ILC_FMI_CACHE, else the user's cache folder."""
    if os.environ.get("ILC_FMI_CACHE"):
        return Path(os.environ["ILC_FMI_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "ilc-fmi" / "libraries"


_FAT_MAGIC = 0xCAFEBABE
_FAT_ALIGN = 14  # 16 KiB, the page size of arm64 macOS


def universal_binary(slices: list[bytes]) -> bytes:
    """A Mach-O universal ("fat") binary holding the given thin 64-bit Mach-O files, as lipo makes it: a
    big-endian header with one (cputype, cpusubtype, offset, size, alignment) entry per slice, each slice
    at a 16 KiB boundary."""
    align = 1 << _FAT_ALIGN
    out = bytearray(struct.pack(">II", _FAT_MAGIC, len(slices)))
    offsets, offset = [], align
    for data in slices:
        if struct.unpack("<I", data[:4])[0] != 0xFEEDFACF:
            raise ToolchainError("universal_binary takes 64-bit little-endian Mach-O files only")
        offsets.append(offset)
        offset = (offset + len(data) + align - 1) // align * align
    for data, at in zip(slices, offsets):
        cputype, cpusubtype = struct.unpack("<iI", data[4:12])
        out += struct.pack(">iIIII", cputype, cpusubtype, at, len(data), _FAT_ALIGN)
    for data, at in zip(slices, offsets):
        out += b"\0" * (at - len(out)) + data
    return bytes(out)
