"""`ilc-fmi sweep`: plan the points, run those without a result, keep the table and state up to date.

The sweep's folder holds `points.csv` (see `table`), `sweep.json` (each point's values, digest,
status and trial statistics: what `--resume` reads), one results folder per point
(`point_0000/` ..., as `ilc-fmi simulate --out` writes it) and the plots (see `plots`). A sweep
holds a lock on its folder while it runs. Both files are rewritten as points finish (at most
once a second), so a sweep that is stopped keeps the points that finished up to a second before;
a finished point that missed the record is found complete in its folder and costs no trial again.

`--resume` skips a point whose record is done (or diverged) with the same digest, and whose
folder's summary.json carries that digest too: the rule of `simulate --resume`, the archive's
content and the values set over it. Every other point runs, continuing from its last complete
trial where its folder holds a part of the same run.
"""

import hashlib
import json
import time
from pathlib import Path

from .. import results
from ..files import write_atomically
from .execute import OnDask, Serial, run_point, unpack_point
from .table import write_table

STATE = "sweep.json"
TABLE = "points.csv"
# sweep.json and points.csv are rewritten whole (a few ms per hundred points): at most once a second,
# and after the last point, so that a sweep of thousands of short points does not wait on them
WRITE_INTERVAL = 1.0


def default_folder(sweep):
    return Path("results") / "sweeps" / sweep.path.stem


def run_sweep(sweep, points, archive, out=None, workers=None, scheduler=None, resume=False, echo=print,
              task=run_point, plot=True):
    """Run `points` (from `plan`) of `sweep` on `archive`; return the points' records in plan order.

    `workers` 0 runs the points one after the other in this process, without Dask; otherwise a
    LocalCluster of `workers` processes (default: one per core), or the cluster at `scheduler`.
    """
    out = Path(out) if out is not None else default_folder(sweep)
    out.mkdir(parents=True, exist_ok=True)
    lock = results._lock_folder(out)
    try:
        return _run(sweep, points, Path(archive), out, workers, scheduler, resume, echo, task, plot)
    finally:
        results._unlock_folder(lock)


def _run(sweep, points, archive, out, workers, scheduler, resume, echo, task, plot):
    previous = _read_state(out) if resume else {}
    records, jobs = [], []
    data = archive.read_bytes()
    shipped = (archive.name, hashlib.sha256(data).hexdigest(), data)
    ship_back = bool(scheduler)
    for point in points:
        record = {"point": point.folder, "index": point.index, "values": point.values, "digest": point.digest,
                  "overrides": point.overrides, "cell": list(point.cell), "status": "pending", "message": "",
                  "trials": []}
        before = previous.get(point.folder, {})
        folder = out / point.folder
        if before.get("digest") == point.digest and _summary_digest(folder) == point.digest:
            if before.get("status") in ("done", "diverged"):
                records.append(dict(before, **{k: record[k] for k in ("index", "values", "cell")}))
                continue
        records.append(record)
        continue_run = resume and _summary_digest(folder) == point.digest
        jobs.append((point.folder, (shipped, str(folder), point.overrides, continue_run, ship_back)))
    skipped = len(points) - len(jobs)
    state = {"sweep": str(sweep.path), "archive": archive.name, "axes": sweep.axis_names(),
             "random": bool(sweep.random_count), "points": records}
    _write(out, state, sweep)
    echo(f"sweep {sweep.path.name}: {len(points)} points on {archive.name}"
         + (f", {skipped} finished before" if skipped else "") + f"; results: {out}")
    by_folder = {record["point"]: record for record in records}
    engine = Serial() if workers == 0 else OnDask(workers, scheduler)
    started = written = time.perf_counter()
    with engine:
        if jobs and engine.dashboard:
            echo(f"dashboard: {engine.dashboard}")
        for n, (key, outcome) in enumerate(engine.run(task, jobs, archive=shipped), start=1):
            record = by_folder[key]
            files = outcome.pop("files", None)
            if files is not None:
                unpack_point(files, out / key)
            record.update(status=outcome["status"], message=outcome["message"], trials=outcome["trials"],
                          convergence=outcome.get("convergence", {}),
                          seconds=outcome.get("seconds"), cpu_seconds=outcome.get("cpu_seconds"),
                          worker=outcome.get("worker"),
                          max_rss_kib=outcome.get("max_rss_kib"))
            if n == len(jobs) or time.perf_counter() - written >= WRITE_INTERVAL:
                _write(out, state, sweep)
                written = time.perf_counter()
            echo(_progress_line(n, len(jobs), record, started))
    failed = sum(r["status"] == "failed" for r in records)
    diverged = sum(r["status"] == "diverged" for r in records)
    if plot and any(r["trials"] for r in records):
        from .plots import plot_sweep

        plot_sweep(out, records, sweep)
    echo(f"{len(records) - failed} of {len(records)} points ran"
         + (f" ({diverged} look divergent)" if diverged else "") + (f"; {failed} failed" if failed else "")
         + f"; table: {out / TABLE}")
    return records


def _progress_line(n, total, record, started):
    values = ", ".join(f"{name}={_short(value)}" for name, value in record["values"].items())
    head = f"[{n}/{total}] {record['point']} {values}: "
    elapsed = f" [{time.perf_counter() - started:.1f} s]"
    if record["status"] == "failed":
        return head + f"failed: {record['message']}" + elapsed
    final = record["trials"][-1]["rms_all_deg"] if record["trials"] else float("nan")
    note = f" (diverging: {record['message']})" if record["status"] == "diverged" else ""
    return head + f"{len(record['trials'])} trials, final RMS {final:.4g} deg" + note + elapsed


def _short(value):
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def _summary_digest(folder):
    try:
        summary = results.read_summary(folder)
    except results.ResultsError:
        return None
    return (summary or {}).get("digest")


def _read_state(out):
    path = out / STATE
    if not path.is_file():
        return {}
    try:
        state = json.loads(path.read_text())
        return {record["point"]: record for record in state["points"]}
    except (ValueError, KeyError, TypeError):
        raise results.ResultsError(f"{path}: not an ilc-fmi sweep state; remove it or choose another --out") from None


def _write(out, state, sweep):
    text = json.dumps(state, indent=1) + "\n"
    write_atomically(out / STATE, lambda f: f.write(text.encode()))
    write_table(out / TABLE, state["points"], sweep.axis_names())
