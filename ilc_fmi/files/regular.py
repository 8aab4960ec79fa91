"""Files named from outside (scenarios, FMU parameters): read only regular files of bounded size,
and replace only regular files, atomically.

A path that a scenario or a host hands us may name a device, a FIFO or a symbolic link to one:
reading `/dev/zero` never ends, opening a FIFO blocks, and renaming over `/dev/null` replaces the
device. So reads open without blocking, check what was opened and how large it is before reading;
writes go to a fresh temporary file beside the target (created with O_EXCL and O_NOFOLLOW, so it
never follows a link, and with the permissions the umask gives) and are renamed over the target
only when the target is absent or a regular file. A failed write removes its temporary file and
names the target. `Folder` does all of this relative to a directory held open.

Standard library only: the controller FMU bundles this module.
"""

import errno
import os
import re
import secrets
import stat
from pathlib import Path


def read_regular_file(path, max_bytes):
    """The bytes of `path`, which must be a regular file (links followed) of at most `max_bytes`.

    Raises OSError with `filename` set and a plain `strerror` ("not a regular file", "larger than ...").
    """
    path = Path(path)
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise OSError(errno.EINVAL, f"not a regular file ({_kind(info.st_mode)})", str(path))
        if info.st_size > max_bytes:
            raise OSError(errno.EFBIG, f"{info.st_size:,} bytes, larger than the {max_bytes:,} allowed", str(path))
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(max_bytes + 1)
        if len(data) > max_bytes:  # grew while we read
            raise OSError(errno.EFBIG, f"larger than the {max_bytes:,} bytes allowed", str(path))
        return data
    finally:
        os.close(fd)


def write_atomically(path, write):
    """Call write(binary file) on a temporary file beside `path`, sync it and rename it over `path`."""
    path = Path(path)
    with Folder(path.parent) as folder:
        folder.write(path.name, write)


# Where the system resolves names relative to an open directory (POSIX), a Folder does: a folder that
# is renamed or replaced by a link once it is open cannot redirect what is written into it. Elsewhere
# (Windows) names are joined to the folder's path, and links are refused by what lstat says.
_AT = os.open in os.supports_dir_fd and os.rename in os.supports_dir_fd and os.unlink in os.supports_dir_fd
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_BINARY = getattr(os, "O_BINARY", 0)


class Folder:
    """A directory held open, and the regular files in it by name: read without following a link, replaced
    atomically, deleted. `within` (a Folder) opens `path`'s last part inside it, not following a link; without
    `follow`, a link as `path`'s last part is not followed either."""

    def __init__(self, path, within=None, follow=True):
        self.path = Path(path)
        self.fd = None
        if not _AT:
            if not follow and self.path.is_symlink():
                raise OSError(errno.ELOOP, "a symbolic link, not followed", str(self.path))
            return
        flags = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0)
        if within is None:
            self.fd = os.open(self.path, flags | (0 if follow else _NOFOLLOW))
        else:
            self.fd = os.open(self.path.name, flags | _NOFOLLOW, dir_fd=within.fd)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None

    def _at(self, name):
        """(the name to pass, keyword arguments) for a call on `name` in this folder."""
        if self.fd is None:
            return str(self.path / name), {}
        return name, {"dir_fd": self.fd}

    def names(self):
        return sorted(os.listdir(self.fd if self.fd is not None else self.path))

    def lstat(self, name):
        """os.stat of `name` itself (a link is not followed), or None where there is none."""
        target, at = self._at(name)
        try:
            return os.stat(target, follow_symlinks=False, **at)
        except FileNotFoundError:
            return None

    def is_file(self, name):
        info = self.lstat(name)
        return info is not None and stat.S_ISREG(info.st_mode)

    def kind(self, name):
        """What `name` is when not a regular file ("symbolic link", "directory", ...), None when it is one."""
        info = self.lstat(name)
        return None if info is None or stat.S_ISREG(info.st_mode) else _kind(info.st_mode)

    def read(self, name, max_bytes):
        """The bytes of the regular file `name`, at most `max_bytes`; OSError naming it otherwise."""
        shown = str(self.path / name)
        kind = self.kind(name)
        if kind is not None:
            raise OSError(errno.EINVAL, f"not a regular file ({kind})", shown)
        target, at = self._at(name)
        try:
            fd = os.open(target, os.O_RDONLY | _NOFOLLOW | getattr(os, "O_NONBLOCK", 0) | _BINARY, **at)
        except OSError as err:
            raise OSError(err.errno, err.strerror, shown) from None
        try:
            info = os.fstat(fd)
            if not stat.S_ISREG(info.st_mode):
                raise OSError(errno.EINVAL, f"not a regular file ({_kind(info.st_mode)})", shown)
            if info.st_size > max_bytes:
                raise OSError(errno.EFBIG, f"{info.st_size:,} bytes, larger than the {max_bytes:,} allowed", shown)
            with os.fdopen(fd, "rb", closefd=False) as f:
                data = f.read(max_bytes + 1)
            if len(data) > max_bytes:
                raise OSError(errno.EFBIG, f"larger than the {max_bytes:,} bytes allowed", shown)
            return data
        finally:
            os.close(fd)

    def write(self, name, write):
        """Call write(binary file) on a new temporary file in this folder, sync it and rename it over `name`,
        which must be absent or a regular file. A failed write removes the temporary file and names `name`."""
        shown = str(self.path / name)
        kind = self.kind(name)
        if kind is not None:
            raise OSError(errno.EEXIST, f"is a {kind}, not a regular file: not replaced", shown)
        tmp, at = self._at(part_name(name))
        target, _ = self._at(name)
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _BINARY, 0o666, **at)
            with os.fdopen(fd, "wb") as f:
                write(f)
                f.flush()
                os.fsync(f.fileno())
            if self.fd is None:
                os.replace(tmp, target)
            else:
                os.replace(tmp, target, src_dir_fd=self.fd, dst_dir_fd=self.fd)
        except BaseException as err:
            try:
                os.unlink(tmp, **at)
            except OSError:
                pass
            if isinstance(err, OSError) and err.filename != shown:
                raise OSError(err.errno, err.strerror or str(err), shown) from None
            raise
        self.sync()

    def unlink(self, name):
        target, at = self._at(name)
        try:
            os.unlink(target, **at)
        except FileNotFoundError:
            pass

    def mkdir(self, name):
        """The folder `name` in this one, made if absent; a link there is not followed."""
        target, at = self._at(name)
        try:
            os.mkdir(target, **at)
        except FileExistsError:
            pass
        return Folder(self.path / name, within=self)

    def sync(self):
        """Make a rename durable (POSIX; Windows cannot open a directory)."""
        if os.name != "posix":
            return
        fd = self.fd if self.fd is not None else os.open(self.path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            if fd != self.fd:
                os.close(fd)


PART = re.compile(r"\.(.+)\.[0-9a-f]{8}\.part")


def part_name(name):
    """A fresh temporary name for a file being written as `name`: `.NAME.XXXXXXXX.part` (PART matches it)."""
    return f".{name}.{secrets.token_hex(4)}.part"


def _kind(mode):
    for test, name in ((stat.S_ISLNK, "symbolic link"), (stat.S_ISDIR, "directory"), (stat.S_ISFIFO, "FIFO"),
                       (stat.S_ISCHR, "character device"), (stat.S_ISBLK, "block device"), (stat.S_ISSOCK, "socket")):
        if test(mode):
            return name
    return "special file"
