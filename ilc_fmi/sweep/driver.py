"""`ilc-fmi sweep`: plan the points, run those without a result, keep the table and state up to date.

The sweep's folder holds `points.csv` (see `table`), `sweep.json` (each point's values, digest,
status and trial statistics: what `--resume` reads), one results folder per point
(`point_0000/` ..., as `ilc-fmi simulate --out` writes it) and the plots (see `plots`). A sweep
takes its folder as a run does (`owned_folder`): locked while it runs, with a manifest of the
files it wrote, and refused where a file with one of its names is not its own or a `point_NNNN`
entry is not a folder; a point that comes back from a remote worker is written into its folder
by the same rule (`execute.unpack_point`), by one of WRITERS threads, and counts once it is there.
Both files are rewritten as points finish (at most once a second, and less often where rewriting
them takes more than a tenth of that), so a sweep that is stopped keeps the points that finished
up to then; a finished point that missed the record is found complete in its folder and costs no
trial again.

`--resume` skips a point whose record is done (or diverged) with the same digest, and whose
folder's summary.json carries that digest too: the rule of `simulate --resume`, the archive's
content and the values set over it. Every other point runs, continuing from its last complete
trial where its folder holds a part of the same run.
"""

import contextlib
import hashlib
import json
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ..files.owned_folder import OwnedFolder, exact, numbered
from ..run import results
from ..run.eta import duration_text, time_left
from ..run.progress import PointsProgress
from ..scenario.law_trust import trusted_modules
from ..scenario.state_schema import SWEEP_TRIAL, summary_problem, sweep_state_problem
from .execute import engine_for, run_point, unpack_point
from .plots import PLOTS
from .table import table_writer

STATE = "sweep.json"
TABLE = "points.csv"
# what a sweep writes into its folder, besides the points' folders (named as plan.Point.folder names them)
OUTPUTS = tuple(map(exact, (STATE, TABLE) + PLOTS))
POINT_FOLDERS = (numbered("point_", 4, ""),)
# sweep.json and points.csv are rewritten whole (a few ms per hundred points): at most once a second,
# and after the last point, so that a sweep of thousands of short points does not wait on them
WRITE_INTERVAL = 1.0
# Remote points' folders written at once: writing one waits on the disk (a dozen fsyncs, ~70 ms here) for
# ~5 ms of CPU, so one at a time would cap a sweep near 60 remote workers of 4-second points.
WRITERS = 8
MAX_STATE_BYTES = 256 << 20  # sweep.json of MAX_POINTS points with their trials
# what the record of a finished point adds: its task's wall and CPU seconds, those of its trials, the worker's
# process id and peak resident size
TIMES = ("seconds", "cpu_seconds", "trial_seconds", "trial_cpu_seconds", "worker", "max_rss_kib")


def default_folder(sweep):
    return Path("results") / "sweeps" / sweep.path.stem


def run_sweep(sweep, points, archive, out=None, workers=None, scheduler=None, resume=False, echo=print,
              task=run_point, plot=True, keep_signals=False, dask_config=None, engine=None, trusted_laws=()):
    """Run `points` (from `plan`) of `sweep` on `archive`; return the points' records in plan order.

    A point's folder holds its summary and learning memories, and with `keep_signals` its trials'
    signals too (.npz, as `simulate` writes them).

    `workers` 0 runs the points one after the other in this process, without Dask; otherwise a
    LocalCluster of `workers` processes (default: one per core), or the cluster at `scheduler`;
    `dask_config` ({"dotted.key": value}, see `dask_config`) applies to Dask while the sweep runs.
    `engine`: instead, where the points run (`execute.engine_for`), already entered by the caller, who
    may have started it before planning the points; it decides whether the points ship their files back.
    `trusted_laws` and ILC_FMI_TRUSTED_LAWS here, not the workers' environment, say which user's laws the points
    may run (`law_trust`).
    """
    out = Path(out) if out is not None else default_folder(sweep)
    with OwnedFolder(out, OUTPUTS, subfolders=POINT_FOLDERS) as owned:
        owned.start(keep_previous=resume, sweep=str(sweep.path), archive=Path(archive).name)
        where = engine_for(workers, scheduler, dask_config) if engine is None else contextlib.nullcontext(engine)
        with where as engine:
            return _run(sweep, points, Path(archive), owned, engine, resume, echo, task, plot, keep_signals,
                        trusted_modules(trusted_laws))


def _run(sweep, points, archive, owned, engine, resume, echo, task, plot, keep_signals, trusted_laws):
    out = owned.path
    previous = _read_state(owned) if resume else {}
    records, jobs = [], []
    data = archive.read_bytes()
    shipped = (archive.name, hashlib.sha256(data).hexdigest(), data)
    ship_back = engine.remote
    for point in points:
        record = {"point": point.folder, "index": point.index, "values": point.values, "digest": point.digest,
                  "overrides": point.overrides, "cell": list(point.cell), "status": "pending", "message": "",
                  "trials": []}
        before = previous.get(point.folder, {})
        folder = out / point.folder
        summary = _point_summary(folder)
        same_run = summary is not None and summary["digest"] == point.digest
        if same_run and before.get("digest") == point.digest and before.get("status") in ("done", "diverged") \
                and summary["trials"] and "stopped" not in summary:
            # the statistics are the point's own; the sweep's record only says that it finished, and when
            record.update({key: before[key] for key in TIMES if key in before}, trials=point_trials(summary),
                          status="diverged" if summary.get("diverging") else "done",
                          message=summary.get("diverging", ""))
            records.append(record)
            continue
        records.append(record)
        continue_run = resume and same_run
        jobs.append((point.folder, (shipped, str(folder), point.overrides, continue_run, ship_back, keep_signals,
                                    trusted_laws)))
    skipped = len(points) - len(jobs)
    state = {"sweep": str(sweep.path), "archive": archive.name, "axes": sweep.axis_names(),
             "random": bool(sweep.random_count), "points": records}
    _write(owned, state, sweep)
    echo(f"sweep {sweep.path.name}: {len(points)} points on {archive.name}"
         + (f", {skipped} finished before" if skipped else "") + f"; results: {out}")
    by_folder = {record["point"]: record for record in records}
    written = []
    with PointsProgress(len(jobs)) as bar, ThreadPoolExecutor(WRITERS) as writers:
        finish = _Finisher(owned, state, sweep, by_folder, len(jobs), echo, bar)
        if jobs and engine.dashboard:
            echo(f"dashboard: {engine.dashboard}")
        for key, outcome in engine.run(task, jobs, archive=shipped):
            files = outcome.pop("files", None)
            if files is None:
                finish(key, outcome)
            else:  # from a remote worker: its folder is written by one of the writers, then the point counts
                written.append(writers.submit(_take_in, files, out / key, owned.folder, key, outcome, finish))
    for future in written:
        future.result()  # what a writer raised beyond a folder it could not write
    engine.wind_down()
    failed = sum(r["status"] == "failed" for r in records)
    diverged = sum(r["status"] == "diverged" for r in records)
    if plot and any(r["trials"] for r in records):
        from .plots import plot_sweep

        plot_sweep(owned, records, sweep)
    echo(f"{len(records) - failed} of {len(records)} points ran"
         + (f" ({diverged} look divergent)" if diverged else "") + (f"; {failed} failed" if failed else "")
         + f"; table: {out / TABLE}")
    return records


def _take_in(files, folder, within, key, outcome, finish):
    try:
        unpack_point(files, folder, within=within)
    except (results.ResultsError, OSError) as err:
        outcome.update(status="failed", message=str(err))
    finish(key, outcome)


class _Finisher:
    """Records a finished point: its record, the state files (at most every WRITE_INTERVAL seconds, and less
    often when writing them takes long, so that it never takes more than a tenth of the driver's time; always
    after the last point), its line and the bar. Called from the driver's loop and its writers, one at a time."""

    def __init__(self, owned, state, sweep, by_folder, total, echo, bar):
        self.owned, self.state, self.sweep, self.by_folder, self.total, self.echo, self.bar = \
            owned, state, sweep, by_folder, total, echo, bar
        self.n, self.lock = 0, threading.Lock()
        self.started = self.written = time.perf_counter()
        self.interval = WRITE_INTERVAL

    def __call__(self, key, outcome):
        with self.lock:
            self.n += 1
            record = self.by_folder[key]
            record.update(status=outcome["status"], message=outcome["message"], trials=outcome["trials"],
                          convergence=outcome.get("convergence", {}), **{name: outcome.get(name) for name in TIMES})
            now = time.perf_counter()
            if self.n == self.total or now - self.written >= self.interval:
                _write(self.owned, self.state, self.sweep)
                self.written = time.perf_counter()
                self.interval = max(WRITE_INTERVAL, 10 * (self.written - now))
            self.echo(_progress_line(self.n, self.total, record, time.perf_counter() - self.started))
            self.bar.done(self.n)


def _progress_line(n, total, record, elapsed):
    """One finished point, n of total, `elapsed` seconds into the sweep; [s] is the point's own run time, as a
    trial's in `simulate`, then the time the sweep has left at its pace so far."""
    values = ", ".join(f"{name}={_short(value)}" for name, value in record["values"].items())
    head = f"[{n}/{total}] {record['point']} {values}: "
    times = [f"{record['seconds']:.1f} s"] if record.get("seconds") is not None else []
    times += [f"{duration_text(time_left(elapsed, n, total))} left"] if n < total else []
    elapsed = f" [{'; '.join(times)}]" if times else ""
    if record["status"] == "failed":
        return head + f"failed: {record['message']}" + elapsed
    final = record["trials"][-1]["rms_all_deg"] if record["trials"] else float("nan")
    note = f" (diverging: {record['message']})" if record["status"] == "diverged" else ""
    return head + f"{len(record['trials'])} trials, final RMS {final:.4g} deg" + note + elapsed


def _short(value):
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def point_trials(summary):
    """The per-trial statistics a sweep keeps of a point: from the point's own summary.json."""
    return [{key: entry[key] for key in SWEEP_TRIAL} for entry in summary["trials"]]


def _point_summary(folder):
    """The point's summary.json when it is one (see state_schema), else None: the point runs again."""
    try:
        summary = results.read_summary(folder)
    except results.ResultsError:
        return None
    return summary if summary is not None and summary_problem(summary) is None else None


def _read_state(owned):
    """The records of the sweep folder's sweep.json by point folder ({} when there is none); ResultsError
    when it is not one (see state_schema)."""
    path = owned.path / STATE
    if not owned.is_file(STATE):
        return {}
    try:
        state = json.loads(owned.read(STATE, MAX_STATE_BYTES))
    except OSError as err:
        raise results.ResultsError(f"{path}: cannot read: {err.strerror}") from None
    except ValueError as err:
        raise results.ResultsError(f"{path}: not valid JSON ({err}); remove it or choose another --out") from None
    wrong = sweep_state_problem(state)
    if wrong:
        raise results.ResultsError(f"{path}: not an ilc-fmi sweep state ({wrong}); remove it or choose another --out")
    return {record["point"]: record for record in state["points"]}


def _write(owned, state, sweep):
    text = json.dumps(state, indent=1) + "\n"
    owned.write(STATE, lambda f: f.write(text.encode()))
    owned.write(TABLE, table_writer(state["points"], sweep.axis_names()))
