"""Every reader of outside input is bounded and total: a hostile TOML, zip, sweep number, `--set` value or
resumed state ends in one line naming the file, never a traceback, a hang or a wrong number.

Each test names what it shows; the numbers in the comments are the issue's cases (hardening, round 2).
"""

import json
import os
import shutil
import socket
import subprocess
import sys
import tracemalloc
import zipfile
from pathlib import Path

import pytest
from scenario_builds import replace_text, rewrite_member

from ilc_fmi.cli import main
from ilc_fmi.run.results import read_summary
from ilc_fmi.run.simulate import simulate
from ilc_fmi.scenario.scenario import load_scenario
from ilc_fmi.scenario.scenario_source import read_source, unchanged_since_packed
from ilc_fmi.scenario.ssp import Budget, ScenarioError, extract_zip
from ilc_fmi.sweep import SweepError, load_sweep
from ilc_fmi.sweep.table import read_table

DEEP = "x = " + "[" * 5000 + "]" * 5000 + "\n"


def quiet(*_):
    pass


def one_line_error(capsys, argv, status=1):
    """Run the command; it must fail with `status` and exactly one line `ilc-fmi: error: ...`."""
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert code == status, captured.err
    assert len(lines) == 1 and lines[0].startswith("ilc-fmi: error: "), captured.err
    assert "Traceback" not in captured.err + captured.out
    return lines[0]


@pytest.fixture(scope="module")
def archive(make_short_archive, tmp_path_factory):
    """The short scenario's archive alone in a folder (no source beside it to rebuild from)."""
    folder = tmp_path_factory.mktemp("readers_archive")
    return Path(shutil.copy(make_short_archive(), folder / "short.ssp"))


def small_zip(path, entries):
    """A zip of (name, bytes) entries."""
    with zipfile.ZipFile(path, "w") as z:
        for name, data in entries:
            z.writestr(name, data)
    return path


def encrypted_zip(path):
    """A zip whose one entry carries the "encrypted" flag in its central directory (zipfile writes none)."""
    small_zip(path, [("SystemStructure.ssd", b"<x/>")])
    data = bytearray(path.read_bytes())
    flags = data.index(b"PK\x01\x02") + 8
    data[flags] |= 0x1
    path.write_bytes(bytes(data))
    with zipfile.ZipFile(path) as z, pytest.raises(RuntimeError, match="encrypted"):
        z.read("SystemStructure.ssd")  # what zipfile itself does with it
    return path


# --- 4. no traceback from any input ---------------------------------------------------------------------------


def test_an_encrypted_zip_entry_is_refused_and_never_read(tmp_path):
    path = encrypted_zip(tmp_path / "locked.ssp")
    with pytest.raises(ScenarioError, match=r"locked.ssp: entry 'SystemStructure.ssd' is encrypted"):
        extract_zip(path, tmp_path / "out", Budget())
    assert not (tmp_path / "out").exists()
    assert unchanged_since_packed(path) is False


def test_an_encrypted_archive_fails_simulate_with_one_line(tmp_path, capsys):
    path = encrypted_zip(tmp_path / "locked.ssp")
    assert "is encrypted" in one_line_error(capsys, ["simulate", path, "--out", tmp_path / "out"])


@pytest.mark.parametrize("suffix, argv, status", [("sweep", ["sweep", "{path}"], 1),
                                                  ("case", ["regress", "{path}"], 2)])
def test_deeply_nested_toml_is_one_line(tmp_path, capsys, suffix, argv, status):
    path = tmp_path / f"deep_{suffix}.toml"
    path.write_text(DEEP)
    line = one_line_error(capsys, [a.format(path=path) for a in argv], status)
    assert f"{path}: nested more than 16 tables or arrays deep" in line


@pytest.mark.parametrize("text", [DEEP, "x = " + "[" * 17 + "1" + "]" * 17 + "\n",
                                  "".join(f"[{'a.' * 20}b]\n")])
def test_a_deeply_nested_scenario_source_is_one_line(tmp_path, text):
    path = tmp_path / "deep.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as err:
        read_source(path)
    assert str(err.value) == f"{path}: nested more than 16 tables or arrays deep"


def test_a_non_utf8_case_file_is_one_line(tmp_path, capsys):
    path = tmp_path / "latin1.toml"
    path.write_bytes('kind = "plant_cs"\ndescription = "Gr\xfc\xdfe"\n'.encode("latin-1"))
    assert f"{path}: not UTF-8 text" in one_line_error(capsys, ["regress", path], status=2)


def test_scenarios_lists_the_others_when_one_file_is_unreadable(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("deep.toml").write_text(DEEP)
    Path("latin1.toml").write_bytes(b'description = "\xfc"\n')
    Path("mine.toml").write_text('description = "My own scenario. More text."\n')
    assert main(["scenarios"]) == 0
    captured = capsys.readouterr()
    assert "mine.toml" in captured.out and "My own scenario" in captured.out and "deep" not in captured.out
    assert "Traceback" not in captured.err


@pytest.mark.parametrize("command", ["show", "sweep"])
def test_an_unknown_name_lists_the_scenarios_in_one_line_beside_an_unreadable_file(tmp_path, capsys, monkeypatch,
                                                                                 command):
    monkeypatch.chdir(tmp_path)
    Path("deep.toml").write_text(DEEP)
    argument = "nosuch"
    if command == "sweep":
        Path("s.toml").write_text('scenario = "nosuch"\n[grid]\n"controller.gamma" = [0.5]\n')
        argument = "s.toml"
    line = one_line_error(capsys, [command, argument])
    assert "nosuch: no such scenario here or among the shipped ones (" in line and "ellipse" in line


SWEEP_NUMBERS = {
    "a step too fine for any count": ('"plant.payload_mass" = {start = 0, stop = 1e308, step = 1e-300}',
                                      "range has more than 100000 values"),
    # TOML's integers are 64-bit: the TOML reader refuses longer ones wherever they are (hardening, round 3)
    "an integer of hundreds of digits": (f'"plant.payload_mass" = {{start = 0, stop = {10**400}, step = 1}}',
                                         "grid.plant.payload_mass.stop: an integer beyond TOML's 64-bit integers"),
    "a span beyond a float": ('"plant.payload_mass" = {start = -1e308, stop = 1e308, step = 1}',
                              "spans more than a float holds"),
    "a list value of hundreds of digits": (f'"plant.payload_mass" = [{10**400}]',
                                           "grid.plant.payload_mass[1]: an integer beyond TOML's 64-bit integers"),
    "a log ratio beyond a float": ('"plant.payload_mass" = {start = 5e-324, stop = 1e308, num = 3, log = true}',
                                   "their ratio is more than a float holds"),
}
RANDOM_NUMBERS = {
    "a uniform span beyond a float": ('"plant.payload_mass" = {uniform = [-1.7e308, 1.7e308]}',
                                      "uniform from -1.7e+308 to 1.7e+308 spans more than a float holds"),
    "integer draws beyond 64 bits": (f'"plant.seed" = {{integers = [0, {10**29}]}}',
                                     "random.plant.seed.integers[2]: an integer beyond TOML's 64-bit integers"),
    "integer draws with a float bound": ('"plant.seed" = {integers = [0, 1e29]}', "needs integer bounds"),
}


@pytest.mark.parametrize("case", list(SWEEP_NUMBERS) + list(RANDOM_NUMBERS))
def test_sweep_numbers_beyond_a_float_are_one_line(tmp_path, capsys, case):
    path = tmp_path / "numbers.toml"
    if case in SWEEP_NUMBERS:
        axis, message = SWEEP_NUMBERS[case]
        path.write_text(f'scenario = "ellipse"\n[grid]\n{axis}\n')
    else:
        axis, message = RANDOM_NUMBERS[case]
        path.write_text(f'scenario = "ellipse"\n[random]\ncount = 2\nseed = 1\n{axis}\n')
    line = one_line_error(capsys, ["sweep", path])
    assert str(path) in line and message in line, line


# --- 5. a range's count is checked before anything is allocated -----------------------------------------------


@pytest.mark.parametrize("num", [3_000_000, 1_000_000_000, 2**63 - 1])  # the largest TOML integer
def test_a_range_with_a_huge_num_is_refused_before_its_values_are_made(tmp_path, num):
    path = tmp_path / "huge.toml"
    path.write_text(f'scenario = "ellipse"\n[grid]\n"controller.gamma" = {{start = 0, stop = 1, num = {num}}}\n')
    tracemalloc.start()
    try:
        with pytest.raises(SweepError, match=rf"range has {num} values; at most 100000"):
            load_sweep(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    # reading the file takes a buffer of its 1 MiB limit; 3e6 values alone would take 70 MiB
    assert peak < 4 << 20, f"{peak:,} bytes allocated to refuse it"


# --- 12. one line for a huge XML attribute; an empty [zip] does not run --------------------------------------


def test_a_15_mb_xml_attribute_is_a_one_line_error(archive, tmp_path, capsys):
    huge = rewrite_member(archive, "SystemStructure.ssd",
                          replace_text('<ssd:System name="short"', '<ssd:System description="' + "x" * (15 << 20)
                                       + '" name="short"'), tmp_path / "huge.ssp")
    with pytest.raises(ScenarioError) as err:  # libxml's own message spans two lines
        load_scenario(huge, tmp_path / "work")
    assert "\n" not in str(err.value) and "Buffer size limit exceeded" in str(err.value)
    line = one_line_error(capsys, ["simulate", huge, "--out", tmp_path / "out"])
    assert "huge.ssp:SystemStructure.ssd" in line and "not well-formed XML" in line, line


@pytest.mark.parametrize("section", ["zip", "grid"])
def test_an_empty_axis_table_is_refused_instead_of_running(tmp_path, capsys, section):
    path = tmp_path / "empty.toml"
    path.write_text(f'scenario = "ellipse"\n[{section}]\n')
    line = one_line_error(capsys, ["sweep", path, "--out", tmp_path / "out"])
    assert f"{path}: {section}: names no axis" in line
    assert not (tmp_path / "out").exists()


# --- 13. two names for one file in an archive; --set literals; gamma's range ---------------------------------


@pytest.mark.parametrize("names, message", [
    (["SystemStructure.ssd", "./SystemStructure.ssd"], "'./SystemStructure.ssd' names the same file as "
                                                       "'SystemStructure.ssd'"),
    (["resources/plant.ssv", "resources//plant.ssv"], "names the same file as 'resources/plant.ssv'"),
    (["resources/Plant.ssv", "resources/plant.ssv"], "'resources/plant.ssv' names the same file as "
                                                     "'resources/Plant.ssv'"),
    (["a.txt", "a.txt"], "'a.txt' appears twice"),
])
def test_two_entries_naming_one_file_are_refused(tmp_path, names, message):
    path = tmp_path / "twice.ssp"
    with pytest.warns(UserWarning, match="Duplicate name") if len(set(names)) == 1 else _nothing():
        small_zip(path, [(name, f"entry {i}".encode()) for i, name in enumerate(names)])
    with pytest.raises(ScenarioError, match=message):
        extract_zip(path, tmp_path / "out", Budget())
    assert not (tmp_path / "out").exists()
    assert unchanged_since_packed(path) is False


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


@pytest.mark.parametrize("value, message", [
    ("controller.gamma=1_0", "'1_0' is not a valid Real"),
    ("controller.gamma=\u0661\u0660", "is not a valid Real"),  # Arabic-Indic digits one, zero
    ("controller.Kp[2]=\uff13\uff10\uff10", "is not a valid Real"),  # full-width digits
    ("trials.count=1_0", "'1_0' is not a valid Integer"),
    ("controller.Kp=[[1, 2, 3, 4, 5, 6, 7]]", "a vector needs [7 values]"),
    ("controller.Kp=[1, 2, 3, 4, 5, 6, [7]]", "a vector needs [7 values]"),
    ("controller.gamma=8.8e276", "'gamma' = 8.8e+276 is above its maximum 10000"),
    ("controller.gamma_weight[3]=20000", "'gamma_weight[3]' = 20000.0 is above its maximum 10000"),
    ("controller.learning_shift=-1", "'learning_shift' = -1 is below its minimum 0"),
    ("plant.payload_mass=1e300", "'payload_mass' = 1e+300 is above its maximum 1e+12"),
])
def test_set_takes_plain_ascii_decimals_of_the_right_shape_within_range(archive, capsys, value, message):
    line = one_line_error(capsys, ["show", archive, "--set", value])
    assert message in line, line


def test_plain_decimals_and_exponents_are_still_taken(archive, capsys):
    assert main(["show", str(archive), "--set", "controller.gamma=+0.5", "--set", "controller.Kp[2]=2.5e2",
                 "--set", "trials.count=+7", "--set", "controller.Kd=[70, 80, 58, 50, 16, 14, 10]"]) == 0
    out = capsys.readouterr().out
    assert "trials.count = 7" in out
    assert main(["show", str(archive), "--json", "--set", "controller.gamma=+0.5", "--set", "controller.Kp[2]=2.5e2",
                 "--set", "trials.count=+7", "--set", "controller.Kd=[70, 80, 58, 50, 16, 14, 10]"]) == 0
    shown = json.loads(capsys.readouterr().out)["parameters"]
    assert shown["controller.gamma"]["value"] == 0.5 and shown["controller.Kp"]["value"][1] == 250.0
    assert shown["controller.Kd"]["value"] == [70, 80, 58, 50, 16, 14, 10] and shown["trials.count"]["value"] == 7


# --- 4 and 9. resumed state: checked, and statistics only from each point's own summary -----------------------


@pytest.fixture(scope="module")
def finished_run(archive, tmp_path_factory):
    """A folder holding a complete 2-trial run of the short archive."""
    out = tmp_path_factory.mktemp("finished") / "run"
    simulate(archive, out=out, trials=2, echo=quiet, warn=quiet, plots=False)
    return out


SUMMARY_EDITS = {
    "trials a string": lambda s: s.update(trials="abc"),
    "trials missing": lambda s: s.pop("trials"),
    "an empty trial": lambda s: s.update(trials=[{}]),
    "a trial index as text": lambda s: s["trials"][0].update(trial="0"),
    "trials out of order": lambda s: s["trials"].reverse(),
    "a joint list too short": lambda s: s["trials"][1].update(max_abs_error_deg=[1.0, 2.0]),
    "an RMS as text": lambda s: s["trials"][1].update(rms_all_deg="x"),
    "compact as a number": lambda s: s.update(compact=1),
    "parameters as a list": lambda s: s.update(parameters=[]),
}


@pytest.mark.parametrize("case", SUMMARY_EDITS)
def test_resume_refuses_an_edited_summary_that_keeps_its_digest(archive, finished_run, tmp_path, capsys, case):
    out = tmp_path / "run"
    shutil.copytree(finished_run, out)
    summary = read_summary(out)
    SUMMARY_EDITS[case](summary)
    (out / "summary.json").write_text(json.dumps(summary))
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    line = one_line_error(capsys, ["simulate", archive, "--out", out, "--resume", "--trials", "3"])
    assert f"{out / 'summary.json'}: not a" in line and "summary" in line.split("summary.json:")[1], line
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


@pytest.fixture(scope="module")
def finished_sweep(archive, tmp_path_factory):
    """A folder holding a finished sweep of 2 points of 1 trial, run in this process."""
    folder = tmp_path_factory.mktemp("finished_sweep")
    path = folder / "two.toml"
    path.write_text(f'scenario = "{archive}"\ntrials = 1\n[grid]\n"controller.gamma" = [0.5, 1.0]\n')
    assert main(["sweep", str(path), "--workers", "0", "--out", str(folder / "out")]) == 0
    return path, folder / "out"


def resumed_sweep(finished_sweep, tmp_path, edit):
    path, finished = finished_sweep
    out = tmp_path / "out"
    shutil.copytree(finished, out)
    state = json.loads((out / "sweep.json").read_text())
    edit(state)
    (out / "sweep.json").write_text(json.dumps(state))
    return ["sweep", path, "--workers", "0", "--out", out, "--resume"], out


def test_resume_takes_a_points_statistics_from_its_own_summary_not_from_the_sweep_file(finished_sweep, tmp_path,
                                                                                       capsys):
    def inflate(state):
        for record in state["points"]:
            record["trials"][0]["rms_all_deg"] = 123.0
            record["trials"][0]["rms_error_deg"] = [123.0] * 7
    argv, out = resumed_sweep(finished_sweep, tmp_path, inflate)
    assert main([str(a) for a in argv]) == 0
    assert "2 finished before" in capsys.readouterr().out
    rows = read_table(out / "points.csv")
    for row in rows:
        own = read_summary(out / row["point"])["trials"][-1]["rms_all_deg"]
        assert float(row["final_rms_deg"]) == pytest.approx(own, rel=1e-9) and own < 10
    state = json.loads((out / "sweep.json").read_text())
    assert all(r["trials"][0]["rms_all_deg"] != 123.0 for r in state["points"])


SWEEP_STATE_EDITS = {
    "done without trials": (lambda s: s["points"][0].update(trials=[]), "points[0]: is done with no trials"),
    "trials a string": (lambda s: s["points"][0].update(trials="abc"), "points[0].trials: is 'abc', needs a list"),
    "trials missing": (lambda s: s["points"][0].pop("trials"), "points[0].trials: missing"),
    "an empty trial": (lambda s: s["points"][0].update(trials=[{}]), "points[0].trials[0].trial: missing"),
    "seconds as text": (lambda s: s["points"][1].update(seconds="x"), "points[1].seconds: is 'x'"),
    "an unknown status": (lambda s: s["points"][1].update(status="won"), "points[1].status: is 'won'"),
    "points a table": (lambda s: s.update(points={}), "points: is {}, needs a list"),
    "not a table": (lambda s: s.clear() or s.update(points=[None]), "points[0]: is None, needs a table"),
}


@pytest.mark.parametrize("case", SWEEP_STATE_EDITS)
def test_resume_refuses_an_edited_sweep_state_with_one_line(finished_sweep, tmp_path, capsys, case):
    edit, message = SWEEP_STATE_EDITS[case]
    argv, out = resumed_sweep(finished_sweep, tmp_path, edit)
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    line = one_line_error(capsys, argv)
    assert f"{out / 'sweep.json'}: not an ilc-fmi sweep state ({message}" in line, line
    assert {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before


# --- 10. the local Dask cluster listens on the loopback only, and only to this sweep --------------------------


def test_the_local_cluster_listens_on_the_loopback_only_and_refuses_other_clients(tmp_path):
    pytest.importorskip("distributed")
    import dask
    from distributed import Client

    from ilc_fmi.sweep.dask_config import read_settings
    from ilc_fmi.sweep.execute import OnDask

    config = tmp_path / "dask.yaml"
    config.write_text("distributed:\n  comm:\n    timeouts:\n      connect: 17s\n")
    settings = read_settings(config)
    assert settings == {"distributed.comm.timeouts.connect": "17s"}
    with OnDask(workers=1, dask_config=settings) as engine:
        assert dask.config.get("distributed.comm.timeouts.connect") == "17s"  # --dask-config applies
        cluster = engine.cluster
        addresses = [cluster.scheduler_address, *engine.client.scheduler_info()["workers"]]
        assert all(a.startswith("tls://127.0.0.1:") for a in addresses), addresses
        bound = [s.getsockname()[0] for s in cluster.scheduler.http_server._sockets.values()]
        assert bound and all(host == "127.0.0.1" for host in bound), bound  # the dashboard
        assert engine.dashboard.startswith("http://127.0.0.1:")
        with pytest.raises((OSError, TypeError, TimeoutError)):  # no credentials: no connection
            Client(cluster.scheduler_address, timeout="2s")
    assert dask.config.get("distributed.comm.timeouts.connect") != "17s"


@pytest.mark.parametrize("text, message", [
    ("- a\n- b\n", "not a Dask config file"),
    ("a: [\n", "not valid YAML"),
    ("a:\n" + "".join("  " * i + f"  k{i}:\n" for i in range(20)) + "  " * 21 + "v: 1\n", "nested more than 16 deep"),
    ("a.b: 1\n", "a setting's name is a word"),
    ("a: &a {b: 1}\nc: {x: *a, y: *a}\n", "a YAML alias of a mapping"),
])
def test_a_bad_dask_config_file_is_one_line(tmp_path, capsys, text, message):
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    sweep = tmp_path / "s.toml"
    sweep.write_text('scenario = "ellipse"\n[grid]\n"controller.gamma" = [0.5]\n')
    line = one_line_error(capsys, ["sweep", sweep, "--dask-config", bad])
    assert str(bad) in line and message in line, line


def test_a_scheduler_that_speaks_tls_without_credentials_is_one_line(tmp_path, capsys, archive):
    pytest.importorskip("distributed")
    sweep = tmp_path / "s.toml"
    sweep.write_text(f'scenario = "{archive}"\ntrials = 1\n[grid]\n"controller.gamma" = [0.5]\n')
    with socket.socket() as unused:
        unused.bind(("127.0.0.1", 0))
        port = unused.getsockname()[1]
    line = one_line_error(capsys, ["sweep", sweep, "--scheduler", f"tls://127.0.0.1:{port}", "--out", tmp_path / "o"])
    assert f"tls://127.0.0.1:{port}: cannot start or reach the Dask scheduler" in line, line


def test_a_fifo_with_the_archives_name_does_not_block_packing(tmp_path):
    """Packing first asks whether the archive beside the source is one it packed; a FIFO with that name must be
    answered at once (not ours), never opened for reading, which would wait for a writer for ever."""
    fifo = tmp_path / "mine.ssp"
    os.mkfifo(fifo)
    script = ("from ilc_fmi.scenario.scenario_source import unchanged_since_packed; "
              f"print(unchanged_since_packed({str(fifo)!r}))")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr[-1000:]
    assert done.stdout.strip() == "False"
