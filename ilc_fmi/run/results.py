"""The results folder of a run: per-trial signals, learning memories, summary.json; and resuming.

    trial_000.npz ...      signals of each trial (time, q, qd, tau, tau_id, tau_fb, tau_ilc; e = q_d - q)
    reference.npz          the reference every trial tracks (time, q_d), once for the whole run
    trial_000.csv ...      instead of the .npz on request: every signal, q_d and e too, as text
    tau_ilc_001.npy ...    learning memory that trial k reads, written by trial k-1 (N x joints, N.m)
    floor.npz              the perfect-feedforward run, when the scenario asks for it (floor.csv with CSV)
    summary.json           per trial, per joint error statistics in degrees
    convergence_map.png    what `ilc-fmi analyze` draws, when it is given this folder
    .ilc-fmi-run.json      the manifest: which scenario archive ran here and every file the run wrote

Every file is written to a temporary name and renamed, so an interrupted run leaves only
complete files; a trial counts as complete once its entry is in summary.json.

A run owns its folder (`RunFolder`, by the rule of `owned_folder`): it holds a lock on it while it
writes, so a second run into the same folder is refused; it records each file in the manifest
before writing it; and a new run deletes only the files the manifest lists that have a run's
names. A file with one of a run's names that no run wrote (a user's own `summary.json`, say)
makes the run refuse the folder instead of replacing it.
"""

import io
import json
import zipfile
from pathlib import Path

import numpy as np

from ..files.owned_folder import MANIFEST as MANIFEST
from ..files.owned_folder import OwnedFolder, ResultsError, exact, numbered
from ..files.regular import read_regular_file
from .report import PLOTS

SIGNALS = ("q_d", "q", "qd", "e", "tau", "tau_id", "tau_fb", "tau_ilc")
# What a trial's .npz holds: the reference q_d is the same in every trial (reference.npz has it once) and
# e = q_d - q gives back the very numbers the run computed; the two make up a third of a trial's bytes.
MEASURED = ("q", "qd", "tau", "tau_id", "tau_fb", "tau_ilc")
REFERENCE_SIGNALS = "reference.npz"
ANALYSIS_PLOT = "convergence_map.png"


def trial_name(trial, compact=True):
    """The signals of `trial`: a compressed NumPy archive (numpy.load reads it), or CSV without `compact`."""
    return f"trial_{trial:03d}.{'npz' if compact else 'csv'}"


def floor_name(compact=True):
    return "floor.npz" if compact else "floor.csv"


def memory_name(trial):
    """The learning memory that `trial` reads (trial 0 reads none)."""
    return f"tau_ilc_{trial:03d}.npy"


def trial_file(out, trial, compact=True):
    return Path(out) / trial_name(trial, compact)


def memory_path(out, trial):
    return Path(out) / memory_name(trial)


def _columns(signal, n):
    return [f"{signal}[{i}]" for i in range(1, n + 1)]


def _joint_count(names, stem):
    """How many of `stem[1]`, `stem[2]`, ... are among `names`, in a row from 1."""
    n = 0
    while f"{stem}[{n + 1}]" in names:
        n += 1
    return n


def signals_of(record, reference):
    """The named (N, joints) signals of a trial record, with e = q_d - q from the plant's q."""
    def joints(source, stem):
        return np.column_stack([source[f"{stem}[{i}]"] for i in range(1, _joint_count(source, stem) + 1)])

    q = joints(record.plant, "q")
    signals = {"q_d": reference.q_d, "q": q, "qd": joints(record.plant, "qd"), "e": reference.q_d - q}
    for stem in ("tau", "tau_id", "tau_fb", "tau_ilc"):
        signals[stem] = joints(record.controller, stem)
    return signals


def signals_writer(name, time, signals):
    """write(binary file) for the signals (N, joints each) and time as CSV (every signal), or as compressed .npz
    (arrays `time` and the MEASURED ones), by the suffix of `name`."""
    if Path(name).suffix == ".npz":
        arrays = {"time": np.asarray(time), **{s: np.asarray(signals[s]) for s in MEASURED}}
        return lambda f: _write_npz(f, arrays)
    n = np.shape(signals["q"])[1]
    header = ",".join(["time"] + [c for s in SIGNALS for c in _columns(s, n)])
    data = np.column_stack([time] + [signals[s] for s in SIGNALS])
    return lambda f: np.savetxt(f, data, delimiter=",", header=header, comments="", fmt="%.12g")


def reference_writer(time, q_d):
    """write(binary file) for reference.npz: the arrays `time` and `q_d` (N, joints)."""
    arrays = {"time": np.asarray(time), "q_d": np.asarray(q_d)}
    return lambda f: _write_npz(f, arrays)


def _write_npz(f, arrays):
    """What numpy.savez_compressed writes, but with a fixed date on each member (numpy's is the clock's), so that
    the same run writes the same bytes."""
    with zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, values in arrays.items():
            member = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            member.compress_type = zipfile.ZIP_DEFLATED
            with archive.open(member, "w", force_zip64=True) as out:
                np.lib.format.write_array(out, values, allow_pickle=False)


def parse_signals(data, name, q_d=None):
    """The (N, joints) signals of a trial file's bytes (CSV or .npz, by the suffix of `name`), and its time column.
    A .npz without q_d (as runs write them) needs the run's reference `q_d`; e is q_d - q."""
    if Path(name).suffix == ".npz":
        with np.load(io.BytesIO(data), allow_pickle=False) as arrays:
            signals = {s: arrays[s] for s in arrays.files if s in SIGNALS}
            time = arrays["time"]
        if "q_d" not in signals:
            if q_d is None:
                raise ResultsError(f"{name}: its q_d is in {REFERENCE_SIGNALS} of the same run")
            signals["q_d"] = np.asarray(q_d)
        signals.setdefault("e", signals["q_d"] - signals["q"])
        return time, {s: signals[s] for s in SIGNALS}
    with io.StringIO(data.decode()) as f:
        header = f.readline().strip().split(",")
        table = np.loadtxt(f, delimiter=",", ndmin=2)
    column = {name: i for i, name in enumerate(header)}
    n = _joint_count(column, "q")
    signals = {s: table[:, [column[c] for c in _columns(s, n)]] for s in SIGNALS}
    return table[:, 0], signals


def read_signals(path):
    """The (N, joints) signals of a trial file (CSV or .npz) by name, and its time column; a .npz takes q_d from
    the reference.npz beside it."""
    path = Path(path)
    q_d = None
    if path.suffix == ".npz" and (path.parent / REFERENCE_SIGNALS).is_file():
        with np.load(path.parent / REFERENCE_SIGNALS, allow_pickle=False) as arrays:
            q_d = arrays["q_d"]
    return parse_signals(path.read_bytes(), path, q_d)


def error_statistics(e):
    """Per-joint statistics of |e| in degrees, as lists of one float per joint."""
    abs_deg = np.degrees(np.abs(e))
    return {
        "max_abs_error_deg": abs_deg.max(axis=0).tolist(),
        "mean_abs_error_deg": abs_deg.mean(axis=0).tolist(),
        "min_abs_error_deg": abs_deg.min(axis=0).tolist(),
        "rms_error_deg": np.sqrt(np.mean(abs_deg**2, axis=0)).tolist(),
        "rms_all_deg": float(np.sqrt(np.mean(abs_deg**2))),  # over every joint and sample
    }


# what a run writes, and `analyze` beside it: exactly the names above, by the formats of trial_name and memory_name
OUTPUT_NAMES = (numbered("trial_", 3, ".npz"), numbered("trial_", 3, ".csv"), numbered("tau_ilc_", 3, ".npy"),
                *map(exact, (REFERENCE_SIGNALS, floor_name(True), floor_name(False), "summary.json", ANALYSIS_PLOT,
                             *PLOTS)))
MAX_JSON_BYTES = 64 << 20
MAX_TRIAL_BYTES = 1 << 31


def _read_json(read, path):
    """JSON from read(path's name, limit), None where there is no such file."""
    try:
        return json.loads(read(MAX_JSON_BYTES))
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
    """summary.json of the results folder `out` (a path, or the RunFolder being written), None if absent."""
    if isinstance(out, RunFolder):
        path, summary = out.path / "summary.json", _read_json(lambda limit: out.read("summary.json", limit),
                                                              out.path / "summary.json")
    else:
        path = Path(out) / "summary.json"
        summary = _read_json(lambda limit: read_regular_file(path, limit), path)
    if summary is not None and not (isinstance(summary, dict) and isinstance(summary.get("trials"), list)):
        raise ResultsError(f"{path}: not an ilc-fmi summary; remove it or choose another --out")
    return summary


def write_summary(folder, summary):
    text = json.dumps(summary, indent=1) + "\n"
    folder.write("summary.json", lambda f: f.write(text.encode()))


def completed_trials(folder, summary):
    """Trials of `summary` whose files are all in `folder` (a RunFolder), in order, up to the first gap."""
    done = []
    compact = (summary or {}).get("compact", False)
    for entry in (summary or {}).get("trials", []):
        k = entry["trial"]
        signals_missing = summary.get("signals", True) and not folder.is_file(trial_name(k, compact))
        if k != len(done) or signals_missing or not folder.is_file(memory_name(k + 1)):
            break
        done.append(entry)
    return done


class RunFolder(OwnedFolder):
    """A results folder while one run writes it: locked, with a manifest of what the run wrote.

    Use as a context manager; `previous` is the manifest found on entry (None in a new folder).
    `within` (a files.Folder) opens it inside that folder, as a sweep does its points.
    """

    def __init__(self, out, within=None):
        super().__init__(out, OUTPUT_NAMES, within=within)

    @property
    def out(self):
        return self.path

    def start(self, archive, digest, keep_previous):
        """Begin this run's manifest; without `keep_previous`, first delete what the previous run wrote."""
        super().start(keep_previous, archive=str(Path(archive).resolve()), digest=digest)

    def refuse_other_archive(self, archive):
        """Refuse the folder where it holds the results of another archive file (for a folder not chosen by --out,
        which is named after the archive's file)."""
        if self.previous and self.previous.get("archive") != str(Path(archive).resolve()):
            raise ResultsError(f"{self.path}: holds the results of {self.previous.get('archive')}; give this run "
                               "another folder with --out, or remove that one")

    def add(self, archive, name, write):
        """Write `name` beside what the folder holds, deleting nothing: the manifest found goes on with `name` in
        it, or one for `archive` begins."""
        if self.previous:
            fields = {key: value for key, value in self.previous.items() if key != "files"}
        else:
            fields = {"archive": str(Path(archive).resolve())}
        super().start(True, **fields)
        self.write(name, write)
