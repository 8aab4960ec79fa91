"""`ilc-fmi sweep`: the sweep file, its points, runs on a 2-worker LocalCluster and on a scheduler started
here, equal to `simulate` of each point; failures, a dying worker, resume after a kill, bad files."""

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

from ilc_fmi.cli import DIVERGED, main
from ilc_fmi.locations import SWEEP_DIR
from ilc_fmi.run import results
from ilc_fmi.run import simulate as simulate_module
from ilc_fmi.run.simulate import simulate
from ilc_fmi.scenario.catalog import find_sweep
from ilc_fmi.sweep import SweepError, load_sweep, plan, run_sweep
from ilc_fmi.sweep.execute import run_point
from ilc_fmi.sweep.table import read_table
from ilc_fmi.sweep.worker import kept, release_all

pytest.importorskip("distributed")


class Quiet:
    def trial(self, label, left=0):
        return lambda fraction: None


@pytest.fixture(scope="module")
def archive(make_short_archive, tmp_path_factory):
    """The short scenario's archive alone in a folder (no source beside it to rebuild from)."""
    folder = tmp_path_factory.mktemp("sweep_archive")
    return Path(shutil.copy(make_short_archive(), folder / "short.ssp"))


def sweep_file(folder, archive, body, name="study"):
    path = Path(folder) / f"{name}.toml"
    path.write_text(f'scenario = "{archive}"\n' + body)
    return path


def serial(archive, overrides, out, signals=False):
    return simulate(archive, out=out, echo=lambda line: None, progress=Quiet(), overrides=overrides,
                    warn=lambda line: None, plots=False, signals=signals)


def same_run(a, b):
    """Two results folders hold the same run, file for file, bit for bit (the memories, and the trials' signals
    where they were kept): the same code on the same machine, whichever process ran it."""
    names = sorted(p.name for p in Path(a).glob("trial_*.npz")) + sorted(p.name for p in Path(a).glob("tau_ilc_*"))
    assert names and names == sorted(p.name for p in Path(b).glob("trial_*.npz")) + sorted(
        p.name for p in Path(b).glob("tau_ilc_*"))
    for name in names:
        assert (Path(a) / name).read_bytes() == (Path(b) / name).read_bytes(), name
    assert results.read_summary(a) == results.read_summary(b)


def test_points_are_the_product_of_grid_zip_and_random_axes(archive, tmp_path):
    path = sweep_file(tmp_path, archive, """
trials = 2
[set]
"controller.Kd[1]" = 70
[grid]
"controller.gamma" = {start = 0.1, stop = 0.3, step = 0.1}
"scale(controller.Kp)" = {start = 0.5, stop = 2.0, num = 2, log = true}
[zip]
"plant.payload_mass" = [0.0, 1.0]
"controller.Kp[7]" = [20.0, 30.0]
[random]
count = 2
seed = 7
"plant.seed" = {integers = [1, 1000]}
""")
    sweep = load_sweep(path)
    points = plan(sweep, archive)
    assert len(points) == 3 * 2 * 2 * 2
    assert [p.values["controller.gamma"] for p in points[::8]] == [0.1, 0.2, 0.3]  # 0.1 + 2 * 0.1 shown as 0.3
    assert [p.values["scale(controller.Kp)"] for p in points[:8:4]] == [0.5, 2.0]
    first, second = points[0], points[1]
    assert first.cell == second.cell and first.values["plant.seed"] != second.values["plant.seed"]
    assert [p.values["plant.seed"] for p in points[2:4]] == [first.values["plant.seed"], second.values["plant.seed"]]
    o = first.overrides
    assert o["controller.Kd[1]"] == "70" and o["trials.count"] == "2" and o["controller.gamma"] == "0.1"
    # the scale multiplies the scenario's Kp; the zipped Kp[7] is set over it (the axis that comes later wins)
    assert o["controller.Kp[1]"] == repr(0.5 * 300.0) and o["controller.Kp[7]"] == "20.0"
    assert len({p.digest for p in points}) == len(points)
    assert [p.values for p in plan(load_sweep(path), archive)] == [p.values for p in points]  # same seed, same draws


def test_two_workers_give_the_serial_results_and_a_failing_point_does_not_stop_the_others(archive, tmp_path):
    path = sweep_file(tmp_path, archive, """
trials = 2
[grid]
"controller.gamma" = [0.5, 1.0]
"scale(controller.Kp)" = [0.8]
"controller.q_filter_cutoff" = [0.0, 600.0]   # above the 500 Hz Nyquist frequency: the controller refuses it
""")
    sweep = load_sweep(path)
    points = plan(sweep, archive)
    lines = []
    records = run_sweep(sweep, points, archive, out=tmp_path / "out", workers=2, echo=lines.append)
    assert [r["status"] for r in records] == ["done", "failed", "done", "failed"]
    assert not list((tmp_path / "out" / points[0].folder).glob("trial_*"))  # signals only when asked
    assert "Nyquist" in records[1]["message"] and len(set(r["worker"] for r in records)) == 2
    kept_folders = [list(Path(tempfile.gettempdir()).glob(f"ilc-fmi-worker-{r['worker']}-*")) for r in records]
    assert not any(kept_folders)  # the workers' unpacked archives went with the cluster
    for point in (points[0], points[2]):
        serial(archive, point.overrides, tmp_path / "serial" / point.folder)
        same_run(tmp_path / "out" / point.folder, tmp_path / "serial" / point.folder)
    table = read_table(tmp_path / "out" / "points.csv")
    assert [row["status"] for row in table] == ["done", "failed", "done", "failed"]
    summary = results.read_summary(tmp_path / "serial" / points[2].folder)
    assert float(table[2]["final_rms_deg"]) == summary["trials"][-1]["rms_all_deg"]
    assert float(table[2]["t0_max_deg_j2"]) == summary["trials"][0]["max_abs_error_deg"][1]
    assert table[2]["controller.gamma"] == "1.0" and table[2]["stopped_trial"] == "1"
    assert any(line.startswith("[4/4]") for line in lines) and "2 failed" in lines[-1]
    for png in ("final_rms.png", "heatmap.png", "convergence.png"):
        assert (tmp_path / "out" / png).stat().st_size > 5000


def test_a_point_on_a_worker_that_ran_other_points_gives_what_a_new_worker_gives(archive, tmp_path):
    """The worker keeps the unpacked archive and its two FMU instances from point to point; a point's summary,
    memories and signals are the same bytes as on a new worker, after points that set other values, after a
    point that failed in its FMUs, and with its floor trial (the plant's own model in the controller)."""
    data = archive.read_bytes()
    shipped = (archive.name, hashlib.sha256(data).hexdigest(), data)
    base = {"trials.count": "2", "trials.floor": "true"}
    other = dict(base, **{"plant.payload_mass": "2.0", "controller.Kd[1]": "70", "controller.gamma": "1.5",
                          "trials.seed": "11"})
    # no rigid body has it (a + b < c): the plant FMU refuses it when trial 0 initialises it
    failing = dict(base, **{"plant.I_zz[2]": "100"})
    point = dict(base, **{"controller.gamma": "0.5"})

    def run(overrides, name):
        outcome = run_point(shipped, str(tmp_path / name), overrides, signals=True)
        assert outcome["status"] == ("failed" if overrides is failing else "done"), outcome["message"]
        assert 0 < outcome["trial_cpu_seconds"] <= outcome["cpu_seconds"]
        return tmp_path / name

    release_all()
    fresh = run(point, "fresh")
    release_all()
    run(other, "other")
    after_other = run(point, "after_other")
    run(failing, "failing")
    after_failure = run(point, "after_failure")
    assert kept(*shipped).masters_made == 2  # one for the first three points, a new one after the failure
    release_all()
    names = sorted(p.name for p in fresh.iterdir() if p.suffix in (".npz", ".npy") or p.name == "summary.json")
    assert "floor.npz" in names and "tau_ilc_002.npy" in names
    for reused in (after_other, after_failure):
        assert names == sorted(p.name for p in reused.iterdir() if p.name in names)
        for name in names:
            assert (fresh / name).read_bytes() == (reused / name).read_bytes(), (reused.name, name)
    assert (tmp_path / "other" / "summary.json").read_bytes() != (fresh / "summary.json").read_bytes()
    # a worker with several threads runs a point in each: no two threads share what they keep
    mine, theirs = kept(*shipped), []
    thread = threading.Thread(target=lambda: theirs.append(kept(*shipped)))
    thread.start()
    thread.join()
    assert theirs[0] is not mine and theirs[0].folder != mine.folder and kept(*shipped) is mine
    release_all()
    assert not mine.folder.exists() and not theirs[0].folder.exists()


def test_the_local_clusters_workers_leave_their_cores_to_the_points_unless_the_dask_config_says_otherwise():
    """No profiler on the local cluster's workers, memory and system monitors every 1 and 2 s; the sweep's
    --dask-config settings come first."""
    import dask

    from ilc_fmi.sweep.execute import OnDask

    def settings():
        return [dask.config.get(key) for key in ("distributed.worker.profile.enabled",
                                                 "distributed.worker.memory.monitor-interval",
                                                 "distributed.admin.system-monitor.interval")]

    with OnDask(workers=1) as engine:
        assert list(engine.client.run(settings).values()) == [[False, "1s", "2s"]]
    with OnDask(workers=1, dask_config={"distributed.worker.profile.enabled": True}) as engine:
        assert list(engine.client.run(settings).values()) == [[True, "1s", "2s"]]
    assert settings()[0] is True  # Dask's own default again, once the sweep is over


@pytest.mark.parametrize("package", ["distributed", "cryptography"])
def test_a_missing_sweep_package_is_named_on_one_line_with_the_install_command(package, monkeypatch):
    import importlib.util

    from ilc_fmi.sweep.execute import OnDask

    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == package else find_spec(name, *a))
    with pytest.raises(SweepError) as raised:
        OnDask(workers=1).__enter__()
    assert str(raised.value) == (f"{package} is not installed: pip install 'ilc-fmi[sweep]', or run the points in "
                                 "this process with --workers 0")


def test_a_point_whose_worker_dies_is_run_again(archive, tmp_path):
    from sweep_tasks import dies_once  # tests/ is on the path of the workers too (they start as this process)

    path = sweep_file(tmp_path, archive, 'trials = 1\n[grid]\n"controller.gamma" = [0.5, 1.0]\n')
    sweep = load_sweep(path)
    points = plan(sweep, archive)
    records = run_sweep(sweep, points, archive, out=tmp_path / "out", workers=2, echo=lambda line: None,
                        task=dies_once, plot=False)
    assert (tmp_path / "out" / "a-worker-died").exists()
    assert [r["status"] for r in records] == ["done", "done"]
    serial(archive, points[1].overrides, tmp_path / "serial")
    same_run(tmp_path / "out" / points[1].folder, tmp_path / "serial")


def test_resume_after_killing_the_sweep_skips_the_finished_points(archive, tmp_path):
    path = sweep_file(tmp_path, archive, 'trials = 2\n[grid]\n"controller.gamma" = [0.25, 0.5, 0.75, 1.0]\n')
    out = tmp_path / "out"
    command = [sys.executable, "-c", "import sys; from ilc_fmi.cli import main; sys.exit(main(sys.argv[1:]))",
               "sweep", str(path), "--workers", "2", "--out", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and process.poll() is None:
            state = json.loads((out / "sweep.json").read_text()) if (out / "sweep.json").is_file() else None
            if state and sum(p["status"] == "done" for p in state["points"]) >= 1:
                break
            time.sleep(0.05)
        assert process.poll() is None, process.stdout.read().decode()[-2000:]
    finally:
        os.killpg(process.pid, signal.SIGKILL)  # the sweep and the worker processes it started
        process.wait(timeout=30)
    state = json.loads((out / "sweep.json").read_text())
    finished = [p["point"] for p in state["points"] if p["status"] == "done"]
    assert 1 <= len(finished) < 4
    stamps = {name: (out / name / "summary.json").stat().st_mtime_ns for name in finished}
    lines = []
    sweep = load_sweep(path)
    points = plan(sweep, archive)
    records = run_sweep(sweep, points, archive, out=out, workers=2, resume=True, echo=lines.append, plot=False)
    assert f"{len(finished)} finished before" in lines[0]
    assert sum(line.startswith("[") for line in lines) == 4 - len(finished)
    assert {name: (out / name / "summary.json").stat().st_mtime_ns for name in finished} == stamps
    assert [r["status"] for r in records] == ["done"] * 4
    for point in points:
        serial(archive, point.overrides, tmp_path / "serial" / point.folder)
        same_run(out / point.folder, tmp_path / "serial" / point.folder)
    assert len(read_table(out / "points.csv")) == 4


def test_an_interrupt_while_the_cluster_starts_ends_the_sweep_with_the_resume_hint_and_no_worker_left(archive,
                                                                                                     tmp_path):
    """The local cluster starts in the background while the command checks the build and plans: Ctrl-C then
    waits for the start, stops the cluster and exits 130 with the command that resumes, on one line."""
    psutil = pytest.importorskip("psutil")  # installed with distributed
    path = sweep_file(tmp_path, archive, 'trials = 1\n[grid]\n"controller.gamma" = [0.5, 1.0]\n')
    command = [sys.executable, "-c", "import sys; from ilc_fmi.cli import main; sys.exit(main(sys.argv[1:]))",
               "sweep", str(path), "--workers", "2", "--out", str(tmp_path / "out")]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        parent, deadline = psutil.Process(process.pid), time.monotonic() + 30
        while not parent.children(recursive=True) and time.monotonic() < deadline:  # the cluster is starting
            time.sleep(0.01)
        started = parent.children(recursive=True)
        assert started, "no worker process started"
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, (out, err)
    assert err.splitlines()[-1] == (f"ilc-fmi: interrupted; `ilc-fmi sweep {path} --workers 2 --out "
                                    f"{tmp_path / 'out'} --resume` continues from the last complete trial"), err
    assert "Traceback" not in err
    deadline = time.monotonic() + 10
    while any(p.is_running() and p.status() != psutil.STATUS_ZOMBIE for p in started) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [p for p in started if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]


def test_workers_0_runs_the_points_here_and_resume_runs_nothing_twice(archive, tmp_path, capsys):
    path = sweep_file(tmp_path, archive, 'trials = 1\n[grid]\n"plant.payload_mass" = [1.0]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--workers", "0", "--out", str(out), "--keep-signals"]) == 0
    assert "[1/1] point_0000 plant.payload_mass=1: 1 trials" in capsys.readouterr().out
    assert (out / "point_0000" / "trial_000.npz").is_file()
    assert [row["status"] for row in read_table(out / "points.csv")] == ["done"]
    assert main(["sweep", str(path), "--workers", "0", "--out", str(out), "--resume", "--keep-signals"]) == 0
    text = capsys.readouterr().out
    assert "1 finished before" in text and "[1/1]" not in text
    serial(archive, {"trials.count": "1", "plant.payload_mass": "1.0"}, tmp_path / "serial", signals=True)
    same_run(out / "point_0000", tmp_path / "serial")


@pytest.fixture
def dask_cluster(tmp_path):
    """`dask scheduler` and `dask worker` (2 single-threaded processes) on 127.0.0.1, stopped afterwards."""
    scheduler_file = tmp_path / "scheduler.json"
    started = []

    def start(*args):
        started.append(subprocess.Popen([sys.executable, "-m", *args], stdout=subprocess.DEVNULL,
                                        stderr=subprocess.DEVNULL, start_new_session=True, cwd=tmp_path))

    try:
        start("distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
              "--scheduler-file", str(scheduler_file))
        deadline = time.monotonic() + 60
        while not scheduler_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert scheduler_file.is_file(), "the scheduler did not start"
        time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        start("distributed.cli.dask_worker", address, "--nworkers", "2", "--nthreads", "1", "--host", "127.0.0.1",
              "--no-dashboard", "--local-directory", str(tmp_path / "workers"))
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for process in reversed(started):
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=30)


def test_a_scheduler_started_here_gives_the_serial_results(archive, tmp_path, dask_cluster):
    path = sweep_file(tmp_path, archive, 'trials = 2\n[zip]\n"controller.gamma" = [0.5, 1.0]\n'
                      '"plant.payload_mass" = [0.0, 2.0]\n')
    assert main(["sweep", str(path), "--scheduler", dask_cluster, "--out", str(tmp_path / "out")]) == 0
    for point in plan(load_sweep(path), archive):
        serial(archive, point.overrides, tmp_path / "serial" / point.folder)
        same_run(tmp_path / "out" / point.folder, tmp_path / "serial" / point.folder)


BAD = [
    ('[grid]\n"controller.gama" = [0.5]\n', "grid.'controller.gama': ilc_controller.fmu has no parameter 'gama'"),
    ('[grid]\n"controller.gamma" = []\n', "grid.'controller.gamma': empty axis"),
    ('[grid]\n"controller.gamma" = 0.5\n', "grid.'controller.gamma': 0.5 is not a list of values or a range"),
    ('[grid]\n"controller.gamma" = ["high"]\n', "grid.'controller.gamma': 'high' is not a valid Real"),
    ('[grid]\n"plant.payload_mass" = {start = 0, stop = 2, step = 0}\n',
     "grid.'plant.payload_mass': range step is 0"),
    ('[grid]\n"trials.count" = [1.5]\n', "grid.'trials.count': '1.5' is not a valid Integer"),
    ('[zip]\n"controller.gamma" = [0.5]\n"plant.payload_mass" = [0, 1]\n', "zip: zipped axes need the same"),
    ('[random]\ncount = 3\n"plant.seed" = {integers = [1, 9]}\n', "random.seed: None is not a seed"),
    ('[grid]\n"scale(controller.gamma)" = [2.0]\n', "is not a vector parameter"),
    ('trials = 0\n', "trials: 0 is not a number of trials"),
    ('[grids]\n', "grids: unknown key"),
]


@pytest.mark.parametrize("body, message", BAD, ids=[m.split(":")[0] for _, m in BAD])
def test_bad_sweep_files_give_one_line_errors_naming_the_file_and_key(archive, tmp_path, capsys, body, message):
    path = sweep_file(tmp_path, archive, body)
    assert main(["sweep", str(path), "--workers", "0", "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"ilc-fmi: error: {path}: ") and message in err, err
    assert not (tmp_path / "out").exists()


def test_unknown_scenario_and_bad_toml(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text('scenario = "nosuch"\n')
    assert main(["sweep", str(path), "--workers", "0"]) == 1
    assert capsys.readouterr().err.startswith("ilc-fmi: error: nosuch: no such scenario")
    path.write_text("scenario = \n")
    with pytest.raises(SweepError, match=f"{path}: not valid TOML"):
        load_sweep(path)


def test_a_diverged_point_can_fail_the_sweep_and_each_line_gives_the_points_own_time(archive, tmp_path,
                                                                                      monkeypatch, capsys):
    path = sweep_file(tmp_path, archive, 'trials = 1\n[grid]\n"plant.payload_mass" = [0.0, 1.0]\n')
    monkeypatch.setattr(simulate_module, "DIVERGENCE_BOUND_DEG", 1e-6)  # any error counts as runaway here
    assert main(["sweep", str(path), "--workers", "0", "--out", str(tmp_path / "a")]) == 0
    capsys.readouterr()
    assert main(["sweep", str(path), "--workers", "0", "--out", str(tmp_path / "b"), "--fail-on-divergence"]) \
        == DIVERGED
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("[")]
    records = json.loads((tmp_path / "b" / "sweep.json").read_text())["points"]
    assert [r["status"] for r in records] == ["diverged", "diverged"]
    shown = [re.search(r"\[([0-9.]+) s(; [0-9]+ s left)?\]$", line) for line in lines]
    assert [m.group(1) for m in shown] == [f"{r['seconds']:.1f}" for r in records]  # each point's own run time
    assert shown[0].group(2) and not shown[1].group(2)  # then the time the sweep has left, until the last


def test_shipped_sweeps_resolve_by_name_and_a_local_file_comes_first(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert find_sweep("gamma_kp") == SWEEP_DIR / "gamma_kp.toml"
    assert load_sweep(find_sweep("gamma_kp")).axis_names() == ["controller.gamma", "scale(controller.Kp)"]
    (tmp_path / "gamma_kp.toml").write_text('scenario = "ellipse"\n')
    assert find_sweep("gamma_kp") == Path("gamma_kp.toml")
    assert main(["sweeps"]) == 0
    listed = capsys.readouterr().out.splitlines()
    assert listed[0].split() == ["name", "question"]
    assert [line.split()[0] for line in listed[1:]] == ["gamma_kp", "seeds_payload"]
    assert "Which learning gain and which PD stiffness" in listed[1]
    assert main(["sweep", "nosuch", "--workers", "0"]) == 1
    err = capsys.readouterr().err
    assert err == "ilc-fmi: error: nosuch: no such sweep here or among the shipped ones (gamma_kp, seeds_payload)\n"
