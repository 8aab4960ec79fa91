"""The rule for every folder ilc-fmi writes (a run's results, a sweep, a point of a sweep).

A folder is written by one run at a time: the run holds it open and locked from start to end, and
every name goes through that open directory (`files.Folder`), so a folder renamed or replaced by a
link while the run goes on cannot redirect anything. No link is followed, neither the folder itself
(a link there is refused; its parents may be links) nor any inside it.

A folder of a kind has the names its run writes (`names`: regular expressions that match exactly the
names the run writes, `trial_007.npz` but not `trial_notes.npz`; see `exact` and `numbered`), and a
manifest, MANIFEST, of the files that runs of the kind wrote there. Taking a folder:
- the manifest must be one of ours and list only bare names of the kind: otherwise it is refused;
- every entry with one of those names must be a regular file that the manifest lists: a user's
  file, a link, a directory or a FIFO with such a name makes the run refuse the folder;
- an entry named like a subfolder of the kind (`subfolders`) must be a directory, not a link;
- our own temporary files left by a run that was killed (`.NAME.XXXXXXXX.part`) are deleted.
A run that starts afresh deletes what the manifest lists, which by the first rule are names of
the kind only; a user's other files stay as they are.
"""

import errno
import json
import os
import re
from pathlib import Path

from .regular import PART, Folder

MANIFEST = ".ilc-fmi-run.json"
MAX_MANIFEST_BYTES = 64 << 20


class ResultsError(Exception):
    """A results folder that this run cannot use; the message names it and says why."""


def is_bare_name(name):
    return isinstance(name, str) and name not in ("", ".", "..") and not any(c in name for c in "/\\\0")


def exact(name):
    """The regular expression of the one name `name`."""
    return re.escape(name)


def numbered(prefix, width, suffix):
    """The regular expression of the names f"{prefix}{k:0{width}d}{suffix}" for k >= 0, and of no other:
    `numbered("trial_", 3, ".npz")` matches trial_007.npz and trial_1000.npz, not trial_07.npz or trial_0007.npz."""
    return f"{re.escape(prefix)}(?:[0-9]{{{width}}}|[1-9][0-9]{{{width},}}){re.escape(suffix)}"


class OwnedFolder:
    """A folder while one run writes it: locked, held open, with a manifest of what the run wrote.

    Use as a context manager; `previous` is the manifest found on entry (None in a new folder).
    `within` (a files.Folder) opens the folder's last name inside that one, not following a link.
    """

    def __init__(self, path, names, subfolders=(), within=None):
        self.path = Path(path)
        self.names = tuple(re.compile(name) for name in names)
        self.subfolders = tuple(re.compile(name) for name in subfolders)
        self.within = within
        self.folder = None
        self.manifest = None
        self.previous = None
        self._lock = None

    def owns(self, name):
        """Whether `name` is one that a run of this kind writes."""
        return is_bare_name(name) and any(pattern.fullmatch(name) for pattern in self.names)

    def __enter__(self):
        self.folder = self._open()
        try:
            self._lock = _lock_folder(self.folder)
            self.previous = self._read_manifest()
            self._check_entries(set(self.previous["files"]) if self.previous else set())
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc):
        if self._lock is not None:
            _unlock_folder(self._lock)
            self._lock = None
        if self.folder is not None:
            self.folder.close()
            self.folder = None

    def _open(self):
        try:
            if self.within is not None:
                return self.within.mkdir(self.path.name)
            if self.path.is_symlink():  # the folder itself: its parents may be links of the user's
                raise OSError(errno.ELOOP, "a symbolic link")
            self.path.mkdir(parents=True, exist_ok=True)
            return Folder(self.path, follow=False)
        except OSError as err:
            why = {errno.ELOOP: "a symbolic link, not followed", errno.ENOTDIR: "not a directory",
                   errno.EEXIST: "not a directory"}.get(err.errno, err.strerror)
            raise ResultsError(f"{self.path}: cannot write results here: {why}") from None

    def _refuse(self, name, why):
        raise ResultsError(f"{self.path / name}: {why}")

    def _read_manifest(self):
        try:
            manifest = json.loads(self.folder.read(MANIFEST, MAX_MANIFEST_BYTES))
        except FileNotFoundError:
            return None
        except OSError as err:
            self._refuse(MANIFEST, f"cannot read: {err.strerror}")
        except ValueError as err:
            self._refuse(MANIFEST, f"not valid JSON ({err}); remove it or choose another --out")
        if not (isinstance(manifest, dict) and isinstance(manifest.get("files"), list)):
            self._refuse(MANIFEST, "not an ilc-fmi manifest; remove it or choose another --out")
        for name in manifest["files"]:
            if not self.owns(name):
                shown = repr(name)[:80]
                self._refuse(MANIFEST, f"lists {shown}, not a file that ilc-fmi writes here; remove the manifest "
                                       "or choose another --out")
        return manifest

    def _check_entries(self, owned):
        for name in self.folder.names():
            kind = self.folder.kind(name)
            if self.owns(name) or name == MANIFEST:
                if kind is not None:
                    self._refuse(name, f"a {kind} with the name of a file that ilc-fmi writes; "
                                       "choose another --out (or move it)")
                if name not in owned and name != MANIFEST:
                    self._refuse(name, "not written by an ilc-fmi run, and a run would replace it; "
                                       "choose another --out (or move the file)")
            elif any(pattern.fullmatch(name) for pattern in self.subfolders):
                if kind != "directory":
                    self._refuse(name, f"a {kind or 'file'} where ilc-fmi writes a folder; "
                                       "choose another --out (or move it)")
            else:
                stale = PART.fullmatch(name)
                if stale and (self.owns(stale.group(1)) or stale.group(1) == MANIFEST) and kind is None:
                    self.folder.unlink(name)

    def start(self, keep_previous, **fields):
        """Begin this run's manifest (`fields` and the files); without `keep_previous`, first delete
        what the previous run wrote."""
        files = []
        if self.previous:
            if keep_previous:
                files = list(self.previous["files"])
            else:
                for name in self.previous["files"]:  # each one of our names (checked on entry)
                    self.folder.unlink(name)
        self.manifest = dict(fields, files=files)
        self._write_manifest()

    def record(self, name):
        """Put `name` in the manifest, before anything is written to it."""
        if not self.owns(name):
            raise ValueError(f"{name!r} is not a name that this folder's run writes")
        if name not in self.manifest["files"]:
            self.manifest["files"].append(name)
            self._write_manifest()

    def write(self, name, write):
        """Record `name` and replace it atomically with what write(binary file) writes."""
        self.record(name)
        self.folder.write(name, write)

    def read(self, name, max_bytes):
        return self.folder.read(name, max_bytes)

    def is_file(self, name):
        return self.folder.is_file(name)

    def _write_manifest(self):
        text = json.dumps(self.manifest, indent=1) + "\n"
        self.folder.write(MANIFEST, lambda f: f.write(text.encode()))


def _lock_folder(folder):
    """An exclusive lock on the folder, released when the process ends however it ends."""
    try:
        import fcntl
    except ImportError:  # Windows: a lock file, locked with msvcrt
        import msvcrt

        handle = open(folder.path / ".ilc-fmi.lock", "a+b")  # noqa: SIM115  (held for the run)
        try:
            msvcrt.locking(handle.fileno(), msvcrt.LK_NBLCK, 1)
        except OSError:
            handle.close()
            raise ResultsError(f"{folder.path}: another ilc-fmi run is writing here; wait for it or choose "
                               "another --out") from None
        return handle
    # the lock's own descriptor (held until both are closed), or one of the path where names go by path
    fd = os.dup(folder.fd) if folder.fd is not None else os.open(folder.path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as err:
        os.close(fd)
        if err.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            raise ResultsError(f"{folder.path}: another ilc-fmi run is writing here; wait for it or choose "
                               "another --out") from None
        raise
    return fd


def _unlock_folder(lock):
    if isinstance(lock, int):
        os.close(lock)  # closing the descriptor releases the flock
    else:
        lock.close()
