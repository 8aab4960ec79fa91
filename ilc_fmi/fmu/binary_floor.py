"""What a shipped binary asks of the machine that loads it, read from the file itself: the libraries and
symbol versions an ELF shared library needs, the DLLs a PE library imports, and the minimum macOS of each slice
of a Mach-O library.

    glibc_floor(elf) -> (2, 17)            the newest GLIBC_x.y the library needs, () when none
    version_floors(elf) -> {"GLIBC": (2, 32), "GLIBCXX": (3, 4, 30), "CXXABI": (1, 3, 9), "GCC": (3, 0)}
    needed_libraries(elf) -> ["libstdc++.so.6", "libc.so.6"]
    pe_imports(dll) -> ["kernel32.dll", "api-ms-win-crt-heap-l1-1-0.dll"]   (lower case, in file order)
    macos_minimums(macho) -> {"x86_64": (11, 0, 0), "arm64": (11, 0, 0)}
"""

import struct

_SHT_GNU_VERNEED = 0x6FFFFFFE
_SHT_DYNAMIC = 6
_DT_NEEDED = 1
_LC_VERSION_MIN_MACOSX = 0x24
_LC_BUILD_VERSION = 0x32
_CPU_TYPES = {0x01000007: "x86_64", 0x0100000C: "arm64"}


class BinaryFormatError(ValueError):
    """The bytes are not a binary of the expected format."""


def _string(data: bytes, offset: int) -> str:
    return data[offset:data.index(b"\0", offset)].decode("ascii")


def _elf_sections(elf: bytes):
    """Every section header (Elf64_Shdr fields) of a 64-bit little-endian ELF file."""
    if elf[:6] != b"\x7fELF\x02\x01":
        raise BinaryFormatError("not a 64-bit little-endian ELF file")
    shoff, = struct.unpack_from("<Q", elf, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", elf, 0x3A)
    return [struct.unpack_from("<IIQQQQIIQQ", elf, shoff + i * shentsize) for i in range(shnum)]


def symbol_versions(elf: bytes) -> set[str]:
    """Every symbol version the ELF needs of other libraries (its .gnu.version_r): GLIBC_2.14, GLIBCXX_3.4.30..."""
    sections = _elf_sections(elf)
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
                versions.add(_string(elf, strings + name))
                at += next_aux
            entry += next_entry
    return versions


def version_floors(elf: bytes) -> dict[str, tuple[int, ...]]:
    """The newest version the ELF needs of each versioned library interface (GLIBC, GLIBCXX, CXXABI, GCC, ...)."""
    floors = {}
    for version in symbol_versions(elf):
        interface, _, number = version.rpartition("_")
        if interface and number.replace(".", "").isdigit():
            floors[interface] = max(floors.get(interface, ()), tuple(int(part) for part in number.split(".")))
    return floors


def glibc_versions(elf: bytes) -> set[tuple[int, ...]]:
    """Every GLIBC_x.y version of libc or libm the 64-bit little-endian ELF needs (its .gnu.version_r)."""
    return {tuple(int(part) for part in v[6:].split(".")) for v in symbol_versions(elf)
            if v.startswith("GLIBC_") and v[6:].replace(".", "").isdigit()}


def needed_libraries(elf: bytes) -> list[str]:
    """The shared libraries the ELF names as DT_NEEDED, in its order."""
    sections = _elf_sections(elf)
    needed = []
    for _, kind, _, _, offset, size, link, _, _, _ in sections:
        if kind != _SHT_DYNAMIC:
            continue
        strings = sections[link][4]
        for at in range(offset, offset + size, 16):  # Elf64_Dyn: tag, value
            tag, value = struct.unpack_from("<qQ", elf, at)
            if tag == _DT_NEEDED:
                needed.append(_string(elf, strings + value))
    return needed


def pe_imports(pe: bytes) -> list[str]:
    """The DLLs a 64-bit PE file (PE32+) imports, lower case, in the order of its import directory."""
    if pe[:2] != b"MZ":
        raise BinaryFormatError("not a PE file")
    header, = struct.unpack_from("<I", pe, 0x3C)
    if pe[header:header + 4] != b"PE\0\0":
        raise BinaryFormatError("not a PE file")
    n_sections, = struct.unpack_from("<H", pe, header + 6)
    optional_size, = struct.unpack_from("<H", pe, header + 20)
    optional = header + 24
    if struct.unpack_from("<H", pe, optional)[0] != 0x20B:
        raise BinaryFormatError("not a 64-bit (PE32+) PE file")
    import_rva, _ = struct.unpack_from("<II", pe, optional + 112 + 8)  # data directory 1: the import table
    sections = [struct.unpack_from("<IIII", pe, optional + optional_size + 40 * i + 8) for i in range(n_sections)]

    def offset(rva):  # VirtualSize, VirtualAddress, SizeOfRawData, PointerToRawData
        for virtual_size, address, raw_size, raw in sections:
            if address <= rva < address + max(virtual_size, raw_size):
                return raw + rva - address
        raise BinaryFormatError(f"PE address {rva:#x} is in no section")

    imports, at = [], offset(import_rva) if import_rva else None
    while at is not None:  # IMAGE_IMPORT_DESCRIPTOR: lookup table, time stamp, forwarder, name, address table
        lookup, _, _, name, thunks = struct.unpack_from("<IIIII", pe, at)
        if not (lookup or name or thunks):
            break
        imports.append(_string(pe, offset(name)).lower())
        at += 20
    return imports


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
