"""Group 6: `ilc-fmi sweep`, 8 points x 3 trials of the ellipse, one after the other against 2 workers.

Both runs are whole `ilc-fmi sweep` commands in a process of their own (`--workers 0`: the points
in that process, no Dask; `--workers 2`: a LocalCluster of 2 single-threaded worker processes), so
that both pay the same start (imports, the build check, loading the archive, planning, the plots).
From each point's record in sweep.json come the task's wall and CPU seconds, those of its trials
(Master.run_trial, the floor trial included), the worker's process id and its peak resident size.

- speed-up: the serial command's wall time over the 2-worker command's, each the best of `rounds` runs
  taken in turn (serial, 2 workers, the peer, serial, ...) after both cores were kept busy for a few seconds: this
  machine's cores run at up to half speed for the first second or two of load, and a shared host's
  neighbours change a run's time by tens of per cent; the best run is the one least disturbed;
- the peer, in the same rounds: the two halves of the grid (a payload each) as two serial commands at
  once, in processes of their own with no cluster: what two processes give on this machine, whose two
  busy cores each run slower than one alone;
- overhead per point: a task's time outside its trials (loading, the results folder, the statistics,
  shipping), wall and CPU, on average and for the first point of a process apart (which loads the
  archive and instantiates the FMUs that the later points reuse); on a loaded machine the wall time
  waits for a core, the CPU time does not;
- worker time in no task: (workers x wall - the tasks' seconds) / points, less the same figure of the
  serial command (its own start): the cluster's start and stop, idle workers at the end;
- what a point returns: its outcome as Dask pickles it, on the local cluster (the point wrote its
  folder itself) and from a remote worker (with the folder's files), and the driver's time to take a
  remote point in (unpickle, write its folder); from these, the driver's limit in remote workers;
- the driver's cost of rewriting sweep.json and points.csv, measured on a state of 1000 points;
- the cluster's start and stop alone, measured apart.
"""

import hashlib
import json
import os
import pickle
import resource
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ilc_fmi.files.owned_folder import OwnedFolder
from ilc_fmi.sweep.driver import WRITERS
from ilc_fmi.sweep.execute import run_point, unpack_point
from ilc_fmi.sweep.worker import release_all

from .common import ROOT

POINTS = 8
TRIALS = 3
SWEEP = f"""
scenario = "{{archive}}"
trials = {TRIALS}
[grid]
"controller.gamma" = [0.5, 0.75, 1.0, 1.25]
"plant.payload_mass" = {{payloads}}
"""
PAYLOADS = [0.0, 2.0]
COMMAND = "import sys; from ilc_fmi.cli import main; sys.exit(main(sys.argv[1:]))"
NETWORK = 125e6  # bytes per second: 1 Gbit/s


def _command(path, out, workers):
    return subprocess.Popen([sys.executable, "-c", COMMAND, "sweep", str(path), "--out", str(out), "--workers",
                             str(workers), "--log-level", "warning"], stdout=subprocess.DEVNULL, cwd=ROOT)


def _records(out, count=POINTS):
    records = json.loads((Path(out) / "sweep.json").read_text())["points"]
    assert len(records) == count and all(r["status"] == "done" for r in records), records
    return records


def _sweep(path, out, workers):
    load = os.getloadavg()[0]
    start = time.perf_counter()
    assert _command(path, out, workers).wait() == 0
    wall = time.perf_counter() - start
    return wall, _records(out), (load, os.getloadavg()[0])


def _halves(paths, out):
    """The peer: two serial commands at once, a payload each (half the points), in processes of their own
    with no cluster: what two processes give on this machine at best. Seconds until both end."""
    start = time.perf_counter()
    commands = [_command(path, Path(out) / path.stem, 0) for path in paths]
    assert [command.wait() for command in commands] == [0] * len(commands)
    wall = time.perf_counter() - start
    return wall, [r for path in paths for r in _records(Path(out) / path.stem, POINTS // len(paths))]


def _warm_cores(seconds=3.0):
    """Keep every core busy for `seconds`: a core that was idle runs slower for its first second of load."""
    code = f"import time\nend = time.perf_counter() + {seconds}\nwhile time.perf_counter() < end: pass"
    spinners = [subprocess.Popen([sys.executable, "-c", code]) for _ in range(os.cpu_count() or 1)]
    for spinner in spinners:
        spinner.wait()


def _cluster_start_stop(workers):
    from ilc_fmi.sweep.execute import OnDask

    start = time.perf_counter()
    with OnDask(workers) as engine:
        engine.client.wait_for_workers(workers)
        started = time.perf_counter() - start
    return started, time.perf_counter() - start - started


def _driver_write(records, folder):
    """Seconds to rewrite sweep.json and points.csv for a state of 1000 points like these."""
    from ilc_fmi.sweep.driver import OUTPUTS, POINT_FOLDERS, _write

    state = {"points": [dict(records[i % len(records)], point=f"point_{i:04d}") for i in range(1000)]}
    sweep = type("S", (), {"axis_names": lambda self: list(records[0]["values"])})()
    with OwnedFolder(folder, OUTPUTS, subfolders=POINT_FOLDERS) as owned:
        owned.start(keep_previous=False)
        start = time.perf_counter()
        for _ in range(5):
            _write(owned, state, sweep)
        return (time.perf_counter() - start) / 5


def _remote_point(archive, point, folder):
    """A point run as a remote worker runs it (into a temporary folder, its files in the result): the bytes
    of its outcome with and without the files; the driver's seconds to unpickle it and write its folder,
    one alone (wall, CPU) and per point when its writers take in 16 at once (wall)."""
    data = Path(archive).read_bytes()
    outcome = run_point((Path(archive).name, hashlib.sha256(data).hexdigest(), data), None, point, ship_back=True)
    release_all()  # the FMUs and the unpacked archive this process kept for the point
    shipped = pickle.dumps(outcome, protocol=pickle.HIGHEST_PROTOCOL)
    local = pickle.dumps({k: v for k, v in outcome.items() if k != "files"}, protocol=pickle.HIGHEST_PROTOCOL)

    def take_in(name):
        unpack_point(pickle.loads(shipped)["files"], Path(folder) / name)

    alone = []
    for i in range(3):
        wall, cpu = time.perf_counter(), time.process_time()
        take_in(f"alone_{i}")
        alone.append((time.perf_counter() - wall, time.process_time() - cpu))
    start = time.perf_counter()
    with ThreadPoolExecutor(WRITERS) as writers:
        list(writers.map(take_in, [f"point_{i}" for i in range(16)]))
    pooled = (time.perf_counter() - start) / 16
    return len(local), len(shipped), sorted(alone)[1], pooled, sorted(outcome["files"])


def _outside(records):
    """Mean (wall, CPU) seconds outside the trials: of every point, of a process's first point, of the others."""
    def mean(rs, key, trial_key):
        return sum(r[key] - r[trial_key] for r in rs) / len(rs) if rs else float("nan")

    first, seen = [], set()
    for r in sorted(records, key=lambda r: r["index"]):
        if r["worker"] not in seen:
            first.append(r)
            seen.add(r["worker"])
    later = [r for r in records if r not in first]
    return {name: (mean(rs, "seconds", "trial_seconds"), mean(rs, "cpu_seconds", "trial_cpu_seconds"))
            for name, rs in (("all", records), ("first", first), ("later", later))}


def run(archive, rounds=3, echo=print):
    echo(f"## 6. Sweep: {POINTS} points x {TRIALS} trials of the ellipse, serial vs 2 workers\n")
    with tempfile.TemporaryDirectory(prefix="ilc-fmi-bench-") as tmp:
        path = Path(tmp) / "bench.toml"
        path.write_text(SWEEP.format(archive=Path(archive).resolve(), payloads=PAYLOADS))
        halves = [Path(tmp) / f"half_{n}.toml" for n in range(len(PAYLOADS))]
        for half, payload in zip(halves, PAYLOADS):
            half.write_text(SWEEP.format(archive=Path(archive).resolve(), payloads=[payload]))
        _warm_cores()
        runs, peer = {0: [], 2: []}, []
        for i in range(rounds):
            for workers in runs:
                runs[workers].append(_sweep(path, Path(tmp) / f"workers_{workers}_{i}", workers))
            peer.append(_halves(halves, Path(tmp) / f"halves_{i}"))
        (serial_wall, serial, serial_load), (parallel_wall, parallel, parallel_load) = \
            (min(runs[workers], key=lambda r: r[0]) for workers in runs)
        local_bytes, remote_bytes, unpacking, pooled, files = _remote_point(archive, serial[0]["overrides"],
                                                                    Path(tmp) / "unpacked")
        write = _driver_write(parallel, Path(tmp) / "state")
    started, stopped = _cluster_start_stop(2)
    peer_wall, peer_records = min(peer, key=lambda r: r[0])
    serial_tasks = sum(r["seconds"] for r in serial)
    parallel_tasks = sum(r["seconds"] for r in parallel)
    idle = (2 * parallel_wall - parallel_tasks - (serial_wall - serial_tasks)) / POINTS
    workers = {}
    for r in parallel:
        workers[r["worker"]] = max(workers.get(r["worker"], 0), r["max_rss_kib"])
    per_point = serial_tasks / POINTS
    free_core = sum(r["cpu_seconds"] for r in serial) / POINTS  # a point's time on a core of its own
    speedup = serial_wall / parallel_wall

    def cpu(records):
        return sum(r["cpu_seconds"] for r in records) / POINTS

    def walls(workers):
        return ", ".join(f"{r[0]:.1f}" for r in runs[workers])

    echo(f"serial (--workers 0):  {serial_wall:6.1f} s   best of {rounds} ({walls(0)} s; load average "
         f"{serial_load[0]:.2f} -> {serial_load[1]:.2f})")
    echo(f"2 workers:             {parallel_wall:6.1f} s   best of {rounds} ({walls(2)} s; load average "
         f"{parallel_load[0]:.2f} -> {parallel_load[1]:.2f})")
    echo(f"speed-up:              {speedup:6.2f}   (round by round: "
         f"{', '.join(f'{s[0] / p[0]:.2f}' for s, p in zip(runs[0], runs[2]))})")
    echo(f"peer, two serial commands at once, half the points each: {peer_wall:.1f} s   best of {rounds} "
         f"({', '.join(f'{w:.1f}' for w, _ in peer)} s), speed-up {serial_wall / peer_wall:.2f} (round by round: "
         f"{', '.join(f'{s[0] / w:.2f}' for s, (w, _) in zip(runs[0], peer))}): two processes on this machine "
         f"with no cluster; 2 workers reach {peer_wall / parallel_wall:.0%} of it")
    for name, records in (("serial", serial), ("2 workers", parallel)):
        o = _outside(records)
        echo(f"overhead per point, {name}: {o['all'][0]:.3f} s wall, {o['all'][1]:.3f} s CPU outside the trials "
             f"(a process's first point {o['first'][0]:.2f} s, {o['first'][1]:.2f} s CPU; the later ones "
             f"{o['later'][0]:.3f} s, {o['later'][1]:.3f} s CPU)")
    echo(f"bytes returned per point: {local_bytes:,} B on the local cluster; {remote_bytes:,} B "
         f"({remote_bytes / 2**20:.2f} MiB) from a remote worker ({', '.join(files)})")
    echo("")
    echo("| | wall | tasks' own time | per point: wall, CPU | trials per point: wall, CPU | speed-up |")
    echo("|---|---:|---:|---:|---:|---:|")
    for name, wall, records in (("serial (`--workers 0`)", serial_wall, serial),
                                ("2 workers (LocalCluster)", parallel_wall, parallel),
                                ("peer: 2 serial commands, a half each", peer_wall, peer_records)):
        tasks = sum(r["seconds"] for r in records)
        trials = (sum(r["trial_seconds"] for r in records) / POINTS, sum(r["trial_cpu_seconds"] for r in records)
                  / POINTS)
        echo(f"| {name} | {wall:.1f} s | {tasks:.1f} s | {tasks / POINTS:.2f} s, {cpu(records):.2f} s | "
             f"{trials[0]:.2f} s, {trials[1]:.2f} s | {serial_wall / wall:.2f} |")
    echo("")
    echo(f"- worker time in no task, per point: {idle:.2f} s (cluster start and stop {started:.1f} s + "
         f"{stopped:.1f} s, measured apart)")
    echo(f"- peak memory per worker: {', '.join(f'{kib / 1024:.0f} MiB' for kib in sorted(workers.values()))} "
         f"(serial command: {resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024:.0f} MiB, "
         "the largest child of this run)")
    echo(f"- the driver rewriting sweep.json and points.csv for 1000 points: {1000 * write:.0f} ms (done at most "
         "once a second)")
    network = remote_bytes / NETWORK
    driver = max(pooled, unpacking[1], network)
    echo(f"- a remote point: the driver unpickles it and writes its folder in {1000 * unpacking[0]:.0f} ms "
         f"({1000 * unpacking[1]:.1f} ms of CPU, the rest waits on fsync); its {WRITERS} writers take in 16 at "
         f"{1000 * pooled:.1f} ms per point; its bytes take {1000 * network:.1f} ms at 1 Gbit/s. The slowest of "
         f"the three, {1000 * driver:.1f} ms per point, lets one driver keep up with about "
         f"{free_core / driver:.0f} remote workers running points of {free_core:.2f} s (a point's CPU time, "
         f"its time on a core of its own; 100 such workers send {remote_bytes * 100 / free_core / 1e6:.0f} MB/s)")
    return {"serial_wall": serial_wall, "parallel_wall": parallel_wall, "peer_wall": peer_wall,
            "per_point": per_point, "speedup": speedup,
            "idle": idle, "write": write, "local_bytes": local_bytes, "remote_bytes": remote_bytes,
            "unpacking": unpacking, "pooled": pooled}
