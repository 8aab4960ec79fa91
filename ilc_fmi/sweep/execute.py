"""Running a sweep's points: one task per point (all its trials, in one process), serially or on Dask.

How the scenario reaches the workers: the archive's bytes are sent once to every worker (Dask
`scatter` with `broadcast`), and each worker keeps the archive, unpacked once, with the FMUs of its
trials instantiated once, for every later point on it (`worker`); the point's run takes them from there
where `ilc-fmi simulate` would load its own. A worker therefore needs ilc-fmi installed (the controller
FMU runs in its Python) but no build, no checkout and no shared file system. The plant FMU's native
binary must suit the worker's platform (the archive carries linux64, and win64 and darwin64 when built
with zig).

Where the results go: on the local cluster (and serially) each point writes its folder under the
sweep's folder directly, as `simulate --out` does, so a point stopped half-way resumes from its
last complete trial. With `--scheduler` the workers may be other machines: each point runs into
a temporary folder on its worker, and the folder's files (the summary and the learning memories, and
the trials' signals only with `--keep-signals`) come back with the task's result, to be written into
place by the rule of a run's folder; a point stopped there starts again from trial 0 on resume.

What a task returns besides: its status, the per-trial statistics and the convergence verdict that
the sweep's table and plots need, and its times: wall and CPU seconds of the whole task and of its
trials (Master.run_trial), whose difference is what running it as a point cost.
"""

import json
import os
import resource
import shutil
import tempfile
import threading
import time
from pathlib import Path

from .spec import SweepError
from .worker import kept, release_all, warm_up

LOOPBACK = "127.0.0.1"  # where the local cluster listens
# The local cluster's defaults, under what `dask_config` sets: its workers' statistical profiler (100 samples a
# second of the running point, for the dashboard's profile page) is off, and the memory and system monitors
# look every second or two instead of 10 and 2 times a second; on a machine whose every core runs a point,
# these threads take the cores' time from the points.
LOCAL_CLUSTER_SETTINGS = {"distributed.worker.profile.enabled": False,
                          "distributed.worker.memory.monitor-interval": "1s",
                          "distributed.admin.system-monitor.interval": "2s"}


class _Quiet:
    def trial(self, label, left=0):
        return lambda fraction: None


def run_point(archive, out, overrides, resume=False, ship_back=False, signals=False, trusted_laws=()):
    """Run one point: `archive` is (file name, digest, bytes); results go to `out` (or, with `ship_back`,
    to a temporary folder whose files are returned as `files`, {name: bytes}): the summary and the learning
    memories, and the trials' signals with `signals`; `trusted_laws` are the modules of user's laws the sweep's
    user trusts. Returns the point's outcome; never raises for a run that fails (that is the outcome)."""
    from ..run.simulate import simulate

    started, cpu = time.perf_counter(), time.process_time()
    folder = Path(tempfile.mkdtemp(prefix="ilc-fmi-point-")) if ship_back else Path(out)
    outcome = {"status": "done", "message": "", "trials": []}
    summary, trials_before, here = None, (0.0, 0.0), None
    try:
        here = kept(*archive)  # this process's copy of the archive, its reference and FMUs
        trials_before = here.trial_seconds()
        summary = simulate(here.archive, out=folder, resume=resume and not ship_back, echo=lambda line: None,
                           progress=_Quiet(), overrides=overrides, warn=lambda line: None, plots=False,
                           signals=signals, loads=here, trusted_laws=trusted_laws)
        if summary.get("diverging"):
            outcome.update(status="diverged", message=summary["diverging"])
    except Exception as err:  # noqa: BLE001  (a failed point is a result, and the sweep goes on)
        outcome.update(status="failed", message=" ".join(str(err).split()) or type(err).__name__)
        summary = _partial_summary(folder)
    outcome["trials"] = [{key: entry[key] for key in ("trial", "max_abs_error_deg", "rms_error_deg", "rms_all_deg")}
                         for entry in (summary or {}).get("trials", [])]
    outcome["digest"] = (summary or {}).get("digest", "")
    outcome["convergence"] = (summary or {}).get("convergence", {})
    if ship_back:
        outcome["files"] = _folder_files(folder)
        shutil.rmtree(folder, ignore_errors=True)
    trials = here.trial_seconds() if here is not None else trials_before
    outcome.update(seconds=time.perf_counter() - started, cpu_seconds=time.process_time() - cpu,
                   trial_seconds=trials[0] - trials_before[0], trial_cpu_seconds=trials[1] - trials_before[1],
                   worker=os.getpid(), max_rss_kib=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
    return outcome


def _partial_summary(folder):
    from ..run.results import ResultsError, read_summary

    try:
        return read_summary(folder)
    except ResultsError:
        return None


def _folder_files(folder):
    """{name: bytes} of the files a point's run wrote into `folder` (not its lock, nor a temporary file)."""
    return {path.name: path.read_bytes() for path in sorted(Path(folder).iterdir())
            if path.is_file() and not path.name.endswith(".part") and path.name != ".ilc-fmi.lock"}


def unpack_point(files, out, within=None):
    """A point's results folder as it came back from a remote worker ({name: bytes}), written into `out` as a
    run writes its folder (`results.RunFolder`): what the previous run there wrote is replaced, a user's own
    files stay; summary.json comes last, so a point cut short here is not taken for complete. `within`: the
    sweep's folder, held open (files.Folder), in which `out` is opened without following a link."""
    from ..run.results import MANIFEST, RunFolder

    try:
        shipped = json.loads(files.get(MANIFEST, b"{}"))
    except ValueError:
        shipped = None
    shipped = shipped if isinstance(shipped, dict) else {}
    with RunFolder(out, within=within) as folder:
        folder.start(str(shipped.get("archive", "")), str(shipped.get("digest", "")), keep_previous=False)
        names = sorted(name for name in files if folder.owns(name) and name != "summary.json")
        for name in names + ["summary.json"] * ("summary.json" in files):
            folder.write(name, lambda f, data=files[name]: f.write(data))


def engine_for(workers=None, scheduler=None, dask_config=None):
    """Where the points run: in this process for `workers` 0, else on Dask (see OnDask). A context manager.
    With `workers` 0 and a `scheduler` the points still ship their files back, as from a remote worker."""
    return Serial(remote=bool(scheduler)) if workers == 0 else OnDask(workers, scheduler, dask_config)


class Serial:
    """Points one after the other in this process: `--workers 0`, and the reference the tests compare with."""

    dashboard = None

    def __init__(self, remote=False):
        self.remote = remote  # whether the points ship their files back instead of writing their folders

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        release_all()  # this process goes on after the sweep: its FMUs and unpacked archive go now
        return False

    def wind_down(self):
        """The points are all in: nothing to stop here, this process goes on to the plots."""

    def run(self, task, jobs, archive=None):
        """Yield (job key, outcome) as each finishes; `jobs` is [(key, args)]."""
        for key, args in jobs:
            yield key, task(*args)


class OnDask:
    """Points as tasks on Dask: a LocalCluster of `workers` single-threaded processes, or the cluster at
    `scheduler`. A task whose worker dies is re-run by Dask (up to its allowed-failures, 3 by default).

    A Dask cluster runs whatever its clients send, as the user its workers run as. So the local cluster
    listens on the loopback only (scheduler, workers and dashboard) and speaks TLS with credentials made
    for this sweep alone (`Security.temporary`): another user of the machine cannot send it tasks. A
    `scheduler` is trusted as given; `dask_config` (settings as `dask_config.read_settings` returns them)
    carries what Dask needs to reach it safely, such as its TLS files."""

    def __init__(self, workers=None, scheduler=None, dask_config=None):
        self.workers, self.scheduler = workers, scheduler
        self.remote = bool(scheduler)  # a scheduler's workers may be other machines: the points ship their files
        self.settings = dask_config or {}
        self._client = self._cluster = self._config = self._failure = None
        self._starting = None  # the thread that starts the cluster, until it is joined
        self._stopping = None  # the thread that stops it, from wind_down until the exit joins it
        self._stop_failure = None
        self.submitted = False  # whether any point went to the workers (which then keep its archive)

    def __enter__(self):
        """Start the cluster in the background (its processes start while the caller checks the build and
        plans the points); the first use of `client` waits for it and raises what the start raised."""
        import importlib.util

        # distributed itself (0.3 s) is imported by the start, in the background
        needed = ("dask", "distributed") + (() if self.scheduler else ("cryptography",))  # the TLS credentials
        missing = next((name for name in needed if importlib.util.find_spec(name) is None), None)
        if missing:
            raise SweepError(f"{missing} is not installed: pip install 'ilc-fmi[sweep]', or run the points "
                             "in this process with --workers 0")
        import dask

        self._config = dask.config.set({**(LOCAL_CLUSTER_SETTINGS if not self.scheduler else {}), **self.settings})
        self._config.__enter__()
        self._starting = threading.Thread(target=self._start, name="ilc-fmi-cluster-start", daemon=True)
        self._starting.start()
        return self

    def _start(self):
        import logging

        try:
            from distributed import Client, LocalCluster
            from distributed.security import Security

            if self.scheduler:
                self._client = Client(self.scheduler, timeout="20s", security=Security())
            else:
                # Worker logs below CRITICAL stay quiet: a point that fails says why in its outcome, and a worker
                # whose heartbeat meets the scheduler closing at the end would print a traceback for nothing.
                self._cluster = LocalCluster(n_workers=self.workers or os.cpu_count() or 1, threads_per_worker=1,
                                             processes=True, host=LOOPBACK, dashboard_address=f"{LOOPBACK}:0",
                                             security=Security.temporary(), silence_logs=logging.CRITICAL)
                self._client = Client(self._cluster)
                self._client.run(warm_up)  # a scheduler's workers may run other sweeps: only ours are warmed
        except (OSError, TimeoutError, ValueError, TypeError) as err:
            where = self.scheduler or "the local Dask cluster"
            self._failure = SweepError(f"{where}: cannot start or reach the Dask scheduler "
                                       f"({' '.join(str(err).split())})")
        except BaseException as err:  # noqa: BLE001  (raised in the caller's thread, where it belongs)
            self._failure = err

    def _join(self):
        """Wait for the start, if it is under way."""
        if self._starting is not None:
            self._starting.join()
            self._starting = None

    def _ready(self):
        self._join()
        if self._failure is not None:
            raise self._failure

    @property
    def client(self):
        self._ready()
        return self._client

    @property
    def cluster(self):
        self._ready()
        return self._cluster

    def wind_down(self):
        """The points are all in: stop the cluster in the background (a second or so of waiting for its
        processes) while the caller writes the plots; the exit waits for it."""
        self._join()
        self._stopping = threading.Thread(target=self._stop_for_exit, name="ilc-fmi-cluster-stop", daemon=True)
        self._stopping.start()

    def _stop_for_exit(self):
        try:
            self._stop()
        except BaseException as err:  # noqa: BLE001  (raised by the exit, in the caller's thread)
            self._stop_failure = err

    def __exit__(self, *exc):
        self._join()
        if self._stopping is None:
            self._stop()
        else:
            self._stopping.join()
            self._stopping = None
        if self._config is not None:
            self._config.__exit__(None, None, None)
            self._config = None
        if self._stop_failure is not None and not any(exc):
            raise self._stop_failure
        return False

    def _stop(self):
        if self._client is not None:
            # What the workers kept (FMUs, unpacked archives) goes with the sweep: a scheduler's workers outlive
            # it, and the local cluster's are stopped without their exit handlers.
            try:
                if self.submitted:
                    self._client.run(release_all, on_error="ignore")
            except Exception:  # noqa: BLE001  (a lost cluster keeps nothing of ours that we could reach)
                pass
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    @property
    def dashboard(self):
        client = self.client
        try:
            services = client.scheduler_info().get("services", {})
        except Exception:  # noqa: BLE001  (no dashboard to show is no error)
            return None
        if "dashboard" not in services:
            return None
        import importlib.util

        if self._cluster is not None and importlib.util.find_spec("bokeh") is None:
            return f"{client.dashboard_link} (a page that asks for bokeh>=3.1: pip install bokeh)"
        return client.dashboard_link

    def run(self, task, jobs, archive=None):
        from distributed import as_completed

        shared = self.client.scatter(archive, broadcast=True) if archive is not None else None
        futures = {}
        self.submitted = self.submitted or bool(jobs)
        for key, args in jobs:
            args = tuple(shared if a is archive and shared is not None else a for a in args)
            futures[self.client.submit(task, *args, key=f"ilc-fmi-point-{key}-{os.urandom(4).hex()}",
                                       pure=False)] = key
        for future in as_completed(futures):
            try:
                outcome = future.result()
            except Exception as err:  # noqa: BLE001  (a worker that died too often, a lost connection)
                outcome = {"status": "failed", "message": f"{type(err).__name__}: {' '.join(str(err).split())}",
                           "trials": []}
            yield futures[future], outcome
