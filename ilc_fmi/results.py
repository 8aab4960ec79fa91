"""The results folder of a run: per-trial signals, learning memories, summary.json; and resuming.

    trial_000.csv ...      signals of each trial (time, q_d, q, qd, e, tau, tau_id, tau_fb, tau_ilc)
    tau_ilc_001.npy ...    learning memory that trial k reads, written by trial k-1 (N x 7, N.m)
    floor.csv              the perfect-feedforward run, when the scenario asks for it
    summary.json           per trial, per joint error statistics in degrees
    .ilc-fmi-run.json      the manifest: which scenario archive ran here and every file the run wrote

Every file is written to a temporary name and renamed, so an interrupted run leaves only
complete files; a trial counts as complete once its entry is in summary.json.

A run owns its folder (`RunFolder`): it holds a lock on it while it writes, so a second run into
the same folder is refused; it records each file in the manifest before writing it; and a new
run deletes only the files the manifest lists. A file with one of a run's names that no run
wrote (a user's own `summary.json`, say) makes the run refuse the folder instead of replacing it.
"""

import errno
import json
import os
from pathlib import Path

import numpy as np

from .files import read_regular_file, write_atomically
from .report import PLOTS
from .robot.data import N_JOINTS

SIGNALS = ("q_d", "q", "qd", "e", "tau", "tau_id", "tau_fb", "tau_ilc")


def trial_file(out, trial, compact=False):
    """The signals of `trial`: CSV, or with `compact` a compressed NumPy archive (numpy.load reads it)."""
    return Path(out) / f"trial_{trial:03d}.{'npz' if compact else 'csv'}"


def memory_path(out, trial):
    """The learning memory that `trial` reads (trial 0 reads none)."""
    return Path(out) / f"tau_ilc_{trial:03d}.npy"


def _columns(signal):
    return [f"{signal}[{i}]" for i in range(1, N_JOINTS + 1)]


def signals_of(record, reference):
    """The named (N, 7) signals of a trial record, with e = q_d - q from the plant's q."""
    def joints(source, stem):
        return np.column_stack([source[f"{stem}[{i}]"] for i in range(1, N_JOINTS + 1)])

    q = joints(record.plant, "q")
    signals = {"q_d": reference.q_d, "q": q, "qd": joints(record.plant, "qd"), "e": reference.q_d - q}
    for stem in ("tau", "tau_id", "tau_fb", "tau_ilc"):
        signals[stem] = joints(record.controller, stem)
    return signals


def write_signals(path, time, signals):
    """The signals (N, 7 each) and time as CSV, or as compressed .npz (arrays `time`, `q_d`, ...) by the suffix."""
    if Path(path).suffix == ".npz":
        arrays = {"time": np.asarray(time), **{s: np.asarray(signals[s]) for s in SIGNALS}}
        write_atomically(path, lambda f: np.savez_compressed(f, **arrays))
        return
    header = ",".join(["time"] + [c for s in SIGNALS for c in _columns(s)])
    data = np.column_stack([time] + [signals[s] for s in SIGNALS])
    write_atomically(path, lambda f: np.savetxt(f, data, delimiter=",", header=header, comments="", fmt="%.12g"))


def read_signals(path):
    """The (N, 7) signals of a trial file (CSV or .npz) by name, and its time column."""
    if Path(path).suffix == ".npz":
        with np.load(path, allow_pickle=False) as arrays:
            return arrays["time"], {s: arrays[s] for s in SIGNALS}
    with open(path) as f:
        header = f.readline().strip().split(",")
        data = np.loadtxt(f, delimiter=",", ndmin=2)
    column = {name: i for i, name in enumerate(header)}
    signals = {s: data[:, [column[c] for c in _columns(s)]] for s in SIGNALS}
    return data[:, 0], signals


def error_statistics(e):
    """Per-joint statistics of |e| in degrees, as lists of 7 floats."""
    abs_deg = np.degrees(np.abs(e))
    return {
        "max_abs_error_deg": abs_deg.max(axis=0).tolist(),
        "mean_abs_error_deg": abs_deg.mean(axis=0).tolist(),
        "min_abs_error_deg": abs_deg.min(axis=0).tolist(),
        "rms_error_deg": np.sqrt(np.mean(abs_deg**2, axis=0)).tolist(),
        "rms_all_deg": float(np.sqrt(np.mean(abs_deg**2))),  # over every joint and sample
    }


class ResultsError(Exception):
    """A results folder that this run cannot use; the message names it and says why."""


MANIFEST = ".ilc-fmi-run.json"
# what a run writes
OUTPUT_PATTERNS = ("trial_*.csv", "trial_*.npz", "tau_ilc_*.npy", "floor.csv", "floor.npz", "summary.json") + PLOTS
MAX_JSON_BYTES = 64 << 20


def _read_json(path):
    try:
        return json.loads(read_regular_file(path, MAX_JSON_BYTES))
    except FileNotFoundError:
        return None
    except OSError as err:
        raise ResultsError(f"{path}: cannot read: {err.strerror}") from None
    except ValueError as err:
        raise ResultsError(f"{path}: not valid JSON ({err}); remove it or choose another --out") from None


def effort_statistics(signals):
    """Per-joint RMS of the feedback and learned torques and the largest learned torque, in N.m."""
    return {
        "rms_tau_fb_Nm": np.sqrt(np.mean(signals["tau_fb"] ** 2, axis=0)).tolist(),
        "rms_tau_ilc_Nm": np.sqrt(np.mean(signals["tau_ilc"] ** 2, axis=0)).tolist(),
        "max_abs_tau_ilc_Nm": np.abs(signals["tau_ilc"]).max(axis=0).tolist(),
    }


def tool_error_statistics(tool_d, tool):
    """Max and RMS distance of the tool point from the desired one, in mm (positions (N, 3) in m)."""
    error_mm = 1000 * np.linalg.norm(tool - tool_d, axis=1)
    return {"max_tool_error_mm": float(error_mm.max()), "rms_tool_error_mm": float(np.sqrt(np.mean(error_mm**2)))}


def read_summary(out):
    summary = _read_json(Path(out) / "summary.json")
    if summary is not None and not (isinstance(summary, dict) and isinstance(summary.get("trials"), list)):
        raise ResultsError(f"{Path(out) / 'summary.json'}: not an ilc-fmi summary; remove it or choose another --out")
    return summary


def write_summary(out, summary):
    text = json.dumps(summary, indent=1) + "\n"
    write_atomically(Path(out) / "summary.json", lambda f: f.write(text.encode()))


def completed_trials(out, summary):
    """Trials of `summary` whose files are all in place, in order, up to the first gap."""
    done = []
    for entry in (summary or {}).get("trials", []):
        k = entry["trial"]
        compact = (summary or {}).get("compact", False)
        signals_missing = summary.get("signals", True) and not trial_file(out, k, compact).is_file()
        if k != len(done) or signals_missing or not memory_path(out, k + 1).is_file():
            break
        done.append(entry)
    return done


class RunFolder:
    """A results folder while one run writes it: locked, with a manifest of what the run wrote.

    Use as a context manager; `previous` is the manifest found on entry (None in a new folder).
    """

    def __init__(self, out):
        self.out = Path(out)
        self.manifest_path = self.out / MANIFEST
        self.manifest = None
        self.previous = None
        self._lock = None

    def __enter__(self):
        self.out.mkdir(parents=True, exist_ok=True)
        self._lock = _lock_folder(self.out)
        try:
            self.previous = _read_json(self.manifest_path)
            if self.previous is not None and not (isinstance(self.previous, dict)
                                                  and isinstance(self.previous.get("files"), list)):
                raise ResultsError(f"{self.manifest_path}: not an ilc-fmi manifest; remove it or choose another --out")
            owned = set(self.previous["files"]) if self.previous else set()
            for pattern in OUTPUT_PATTERNS:
                for path in sorted(self.out.glob(pattern)):
                    if path.name not in owned:
                        raise ResultsError(f"{path}: not written by an ilc-fmi run, and a run would replace it; "
                                           "choose another --out (or move the file)")
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc):
        if self._lock is not None:
            _unlock_folder(self._lock)
            self._lock = None

    def start(self, archive, digest, keep_previous):
        """Begin this run's manifest; without `keep_previous`, first delete what the previous run wrote."""
        files = []
        if self.previous:
            if keep_previous:
                files = list(self.previous["files"])
            else:
                for name in self.previous["files"]:
                    if Path(name).name == name:  # a bare file name, as written; anything else is not ours
                        (self.out / name).unlink(missing_ok=True)
        self.manifest = {"archive": str(Path(archive).resolve()), "digest": digest, "files": files}
        self._write_manifest()

    def path(self, name):
        """The path for the output `name`, recorded in the manifest before anything is written to it."""
        if name not in self.manifest["files"]:
            self.manifest["files"].append(name)
            self._write_manifest()
        return self.out / name

    def _write_manifest(self):
        text = json.dumps(self.manifest, indent=1) + "\n"
        write_atomically(self.manifest_path, lambda f: f.write(text.encode()))


def _lock_folder(out):
    """An exclusive lock on the folder, released when the process ends however it ends."""
    try:
        import fcntl
    except ImportError:  # Windows: a lock file, locked with msvcrt
        import msvcrt

        handle = open(out / ".ilc-fmi.lock", "a+b")  # noqa: SIM115  (held for the run)
        try:
            msvcrt.locking(handle.fileno(), msvcrt.LK_NBLCK, 1)
        except OSError:
            handle.close()
            raise ResultsError(f"{out}: another ilc-fmi run is writing here; wait for it or choose another --out") \
                from None
        return handle
    fd = os.open(out, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as err:
        os.close(fd)
        if err.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            raise ResultsError(f"{out}: another ilc-fmi run is writing here; wait for it or choose another --out") \
                from None
        raise
    return fd


def _unlock_folder(lock):
    if isinstance(lock, int):
        os.close(lock)  # closing the descriptor releases the flock
    else:
        lock.close()
