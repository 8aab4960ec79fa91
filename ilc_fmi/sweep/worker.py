"""What a process that runs sweep points keeps from point to point: each archive it was sent, unpacked once,
with its reference read once (and its tool path computed once) and the FMUs of its trials instantiated once.

A point's run (`simulate`) takes its scenario, reference, the reference's tool path and Master from here
(`Kept` answers the calls of `simulate.Fresh`): the scenario with its archive's own values back in place
before the point sets its values, and the same two FMU instances, which the Master resets (fmi2Reset:
every variable back to its start value, as in a new instance) and sets up before every trial, as it does
between the trials of one run. So a point gives the same numbers, to the bit, on a worker that ran other
points before as on a new one (tests/test_sweep.py compares the two).

Where: each archive in a private folder of this process (tempfile.mkdtemp: mode 0700, a new name), which
holds the archive's file and what load_scenario unpacks from it; nothing else writes there. Keyed by the
archive's content (sha256, checked against the bytes) and file name, per thread (a worker with several
threads runs a point in each, and FMU instances are never shared between threads). At most MAX_ARCHIVES
are kept per thread: the one used least recently goes (its FMUs freed, its folder removed), and all go
when the sweep ends (`release_all`) or the process exits; a process killed outright leaves its folders.
A point that fails lets its FMUs go, whatever state they were left in; the next point instantiates new ones.
"""

import atexit
import contextlib
import hashlib
import os
import shutil
import tempfile
import threading
import time
from collections import OrderedDict
from pathlib import Path

import numpy as np

from ..run.master import Master
from ..scenario.scenario import load_scenario
from .plan import restore_state, scenario_state
from .spec import SweepError

MAX_ARCHIVES = 2  # a sweep sends one; a worker of a shared cluster may see a few sweeps in turn
# Per thread, since FMU instances are never shared between threads (a Dask worker may run several): for each
# thread, (digest, file name) -> Kept, the most recently used last; and every thread's, to release them all.
_THREAD = threading.local()
_EVERY_THREAD = []
_LOCK = threading.Lock()


class _TimedMaster(Master):
    """A Master that adds up the wall and CPU time of its trials: what a point spends outside them is the
    price of running it as a point (loading, results, shipping)."""

    def __init__(self, scenario, time):
        super().__init__(scenario, time)
        self.trial_seconds = np.zeros(2)

    def run_trial(self, *args, **kwargs):
        wall, cpu = time.perf_counter(), time.process_time()
        try:
            return super().run_trial(*args, **kwargs)
        finally:
            self.trial_seconds += (time.perf_counter() - wall, time.process_time() - cpu)


class Kept:
    """One archive as this process keeps it (see the module's note)."""

    def __init__(self, name, digest, data):
        if hashlib.sha256(data).hexdigest() != digest:
            raise SweepError(f"{name}: the archive's bytes do not match its digest {digest[:12]}")
        self.folder = Path(tempfile.mkdtemp(prefix=f"ilc-fmi-worker-{os.getpid()}-"))
        self.archive = self.folder / name
        self.archive.write_bytes(data)
        self._scenario = self._pristine = self._master = None
        self._references = {}
        self._tool_d = None  # (q_d, arm, the tool path of q_d) of the last point
        self._trial_seconds = np.zeros(2)  # of the Masters let go
        self.masters_made = 0  # Masters instantiated for this archive (each: both FMUs)

    def scenario(self, archive, work):
        """The archive, loaded once, with its own values restored (`work`, the run's folder, is not needed)."""
        if self._scenario is None:
            unpacked = self.folder / "unpacked"
            shutil.rmtree(unpacked, ignore_errors=True)  # what a load that failed left
            self._scenario = load_scenario(archive, unpacked)
            self._pristine = scenario_state(self._scenario)
        else:
            restore_state(self._scenario, self._pristine)
        return self._scenario

    def reference(self, path, n_joints):
        from ..task.reference_file import read_reference

        key = (str(path), n_joints)
        if key not in self._references:
            reference = read_reference(path, n_joints)
            for array in (reference.time, reference.q_d, reference.qd_d, reference.qdd_d):
                array.flags.writeable = False  # shared by the points
            self._references[key] = reference
        return self._references[key]

    def reference_tool_path(self, arm, q_d):
        """The tool path of the last point's reference when this is that reference (a kept one), else anew."""
        if self._tool_d is None or self._tool_d[0] is not q_d or self._tool_d[1] is not arm:
            from ..run.simulate import tool_path

            tool = tool_path(arm, q_d)
            tool.flags.writeable = False  # shared by the points
            self._tool_d = (q_d, arm, tool)
        return self._tool_d[2]

    @contextlib.contextmanager
    def master(self, scenario, time):
        """The Master of the last point when it ran on the same time grid, else a new one; let go if the run
        fails or is stopped."""
        if self._master is not None and not np.array_equal(self._master.time, time):
            self._let_go()
        if self._master is None:
            self._master = _TimedMaster(scenario, time)
            self.masters_made += 1
        try:
            yield self._master
        except BaseException:
            self._let_go()
            raise

    def trial_seconds(self):
        """(wall, CPU) seconds of every trial this archive's runs ran in this process."""
        running = self._master.trial_seconds if self._master is not None else 0.0
        return tuple(self._trial_seconds + running)

    def _let_go(self):
        if self._master is not None:
            self._trial_seconds += self._master.trial_seconds
            master, self._master = self._master, None
            master.close()

    def close(self):
        self._let_go()
        shutil.rmtree(self.folder, ignore_errors=True)


def _this_thread():
    archives = getattr(_THREAD, "archives", None)
    if archives is None:
        archives = _THREAD.archives = OrderedDict()
        with _LOCK:
            _EVERY_THREAD.append(archives)
    return archives


def kept(name, digest, data):
    """This thread's Kept archive of these bytes, made on first use."""
    key, archives = (digest, name), _this_thread()
    entry = archives.pop(key, None)
    if entry is not None and not entry.archive.is_file():  # its folder was removed under it
        entry.close()
        entry = None
    entry = entry or Kept(name, digest, data)
    archives[key] = entry
    while len(archives) > MAX_ARCHIVES:
        archives.popitem(last=False)[1].close()
    return entry


def warm_up():
    """Import what a point's run needs (its run, and scipy.signal for the shipped scenarios' Q-filter), so
    that a new worker does it while the driver still checks the build and plans, not in its first point."""
    import scipy.signal  # noqa: F401

    from ..run import simulate  # noqa: F401


def release_all():
    """Free every kept FMU and remove every kept folder, of every thread (at exit, and when a sweep ends)."""
    with _LOCK:
        for archives in _EVERY_THREAD:
            while archives:
                archives.popitem()[1].close()


atexit.register(release_all)
