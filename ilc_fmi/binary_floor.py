"""What a shipped binary asks of the machine that loads it, read from the file itself: the glibc symbol
versions an ELF shared library needs, and the minimum macOS of each slice of a Mach-O library.

    glibc_floor(elf) -> (2, 17)            the newest GLIBC_x.y the library needs, () when none
    macos_minimums(macho) -> {"x86_64": (11, 0, 0), "arm64": (11, 0, 0)}
"""

import struct

_SHT_GNU_VERNEED = 0x6FFFFFFE
_LC_VERSION_MIN_MACOSX = 0x24
_LC_BUILD_VERSION = 0x32
_CPU_TYPES = {0x01000007: "x86_64", 0x0100000C: "arm64"}


class BinaryFormatError(ValueError):
    """The bytes are not a binary of the expected format."""


def _string(data: bytes, offset: int) -> str:
    return data[offset:data.index(b"\0", offset)].decode("ascii")


def glibc_versions(elf: bytes) -> set[tuple[int, ...]]:
    """Every GLIBC_x.y version of libc or libm the 64-bit little-endian ELF needs (its .gnu.version_r)."""
    if elf[:6] != b"\x7fELF\x02\x01":
        raise BinaryFormatError("not a 64-bit little-endian ELF file")
    shoff, = struct.unpack_from("<Q", elf, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", elf, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", elf, shoff + i * shentsize) for i in range(shnum)]
    versions = set()
    for _, kind, _, _, offset, _, link, count, _, _ in sections:
        if kind != _SHT_GNU_VERNEED:
            continue
        strings = sections[link][4]
        entry = offset
        for _ in range(count):  # Elf64_Verneed: version, count, file, aux, next
            _, aux_count, _, aux, next_entry = struct.unpack_from("<HHIII", elf, entry)
            at = entry + aux
            for _ in range(aux_count):  # Elf64_Vernaux: hash, flags, other, name, next
                _, _, _, name, next_aux = struct.unpack_from("<IHHII", elf, at)
                version = _string(elf, strings + name)
                if version.startswith("GLIBC_") and version[6:].replace(".", "").isdigit():
                    versions.add(tuple(int(part) for part in version[6:].split(".")))
                at += next_aux
            entry += next_entry
    return versions


def glibc_floor(elf: bytes) -> tuple[int, ...]:
    """The oldest glibc that has every symbol version the library needs: the newest it names."""
    return max(glibc_versions(elf), default=())


def _thin_minimum(macho: bytes) -> tuple[str, tuple[int, int, int]]:
    magic, cputype, _, _, ncmds = struct.unpack_from("<IiIII", macho, 0)
    if magic != 0xFEEDFACF:
        raise BinaryFormatError("not a 64-bit little-endian Mach-O file")
    at, minimum = 32, None  # the load commands follow the 32-byte mach_header_64
    for _ in range(ncmds):
        command, size = struct.unpack_from("<II", macho, at)
        if command == _LC_BUILD_VERSION:
            encoded, = struct.unpack_from("<I", macho, at + 12)  # after cmd, cmdsize, platform
        elif command == _LC_VERSION_MIN_MACOSX:
            encoded, = struct.unpack_from("<I", macho, at + 8)
        else:
            at += size
            continue
        minimum = (encoded >> 16, (encoded >> 8) & 0xFF, encoded & 0xFF)  # xxxx.yy.zz
        at += size
    if minimum is None:
        raise BinaryFormatError("the Mach-O file names no minimum macOS version")
    return _CPU_TYPES.get(cputype, hex(cputype)), minimum


def macos_minimums(macho: bytes) -> dict[str, tuple[int, int, int]]:
    """The minimum macOS version (LC_BUILD_VERSION minos, or LC_VERSION_MIN_MACOSX) of every slice, by
    architecture: one slice for a thin file, each slice of a universal one."""
    if macho[:4] != b"\xca\xfe\xba\xbe":
        return dict([_thin_minimum(macho)])
    count, = struct.unpack_from(">I", macho, 4)
    slices = [struct.unpack_from(">iIIII", macho, 8 + 20 * i) for i in range(count)]
    return dict(_thin_minimum(macho[offset:offset + size]) for _, _, offset, size, _ in slices)
