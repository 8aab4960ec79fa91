"""Reproducible zip archives (the FMUs, the SSP files): the same files give the same bytes.

Entries are sorted, dated 1980-01-01 and carry fixed Unix permissions (shared libraries
executable); the archive is written as any file ilc-fmi replaces (`files.write_atomically`: a
fresh temporary file, never a link, renamed over the target), so a reader never sees half of it.

`content_digest` is the identity of an archive's content, whatever zip tool wrote it: a sha256
over each member's name and the sha256 of its bytes, in name order.
"""

import hashlib
import zipfile

from .regular import write_atomically

DATE = (1980, 1, 1, 0, 0, 0)
LIBRARIES = (".so", ".dll", ".dylib")


def member_digests(files):
    """{member name: sha256 of its bytes} for {member name: bytes}."""
    return {name: hashlib.sha256(files[name]).hexdigest() for name in sorted(files)}


def content_digest(digests):
    """One sha256 over {member name: sha256} (as `member_digests` gives)."""
    total = hashlib.sha256()
    for name in sorted(digests):
        total.update(f"{name}\0{digests[name]}\0".encode())
    return total.hexdigest()


def write_zip(path, files, comment=b""):
    """Write {archive name: bytes} to `path`, with the archive comment `comment`."""

    def write(f):
        with zipfile.ZipFile(f, "w") as archive:
            archive.comment = comment
            for name in sorted(files):
                info = zipfile.ZipInfo(name, date_time=DATE)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.create_system = 3  # Unix, so that readers take the permissions below
                info.external_attr = (0o755 if name.endswith(LIBRARIES) else 0o644) << 16
                archive.writestr(info, files[name], compresslevel=9)

    write_atomically(path, write)
