"""The folders ilc-fmi writes (a run, a sweep, a sweep's points, a packed archive) never take over a user's files.

Each test names the defect it pins down: a manifest found on disk that would make a run delete a
user's files, a remote point unpacked over a user's folder, a sweep that takes over any folder and
writes through links, plots drawn through a link, a packed archive written through a planted link,
a results folder swapped for a link while the run goes on, and temporary files a killed run leaves.
"""

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from scenario_builds import SHORT_SOURCE

from ilc_fmi.cli import main
from ilc_fmi.files.owned_folder import OwnedFolder
from ilc_fmi.files.zip_archive import write_zip
from ilc_fmi.run import master, results
from ilc_fmi.run.results import ResultsError, RunFolder
from ilc_fmi.run.simulate import simulate
from ilc_fmi.scenario.scenario_source import build_scenario
from ilc_fmi.sweep import load_sweep, plan, run_sweep
from ilc_fmi.sweep.driver import OUTPUTS, POINT_FOLDERS
from ilc_fmi.sweep.table import read_table


def quiet(*_):
    pass


def contents(folder):
    """{relative path: bytes, or where a link points} of everything below `folder`."""
    found = {}
    for path in sorted(Path(folder).rglob("*")):
        key = str(path.relative_to(folder))
        if path.is_symlink():
            found[key] = f"-> {os.readlink(path)}"
        elif path.is_file():
            found[key] = path.read_bytes()
    return found


def one_line_error(capsys, status, *expected):
    err = capsys.readouterr().err
    assert status == 1 and "Traceback" not in err and err.count("\n") == 1, err
    for text in expected:
        assert text in err, err
    return err


@pytest.fixture(scope="module")
def archive(make_short_archive, tmp_path_factory):
    """The short scenario's archive alone in a folder (no source beside it to rebuild from)."""
    folder = tmp_path_factory.mktemp("folders_archive")
    return Path(shutil.copy(make_short_archive(), folder / "short.ssp"))


def one_point_sweep(folder, archive):
    path = Path(folder) / "study.toml"
    path.write_text(f'scenario = "{archive}"\ntrials = 1\n[grid]\n"plant.payload_mass" = [1.0]\n')
    sweep = load_sweep(path)
    return sweep, plan(sweep, archive)


# --- 1. a manifest is input from disk ------------------------------------------------------------------------------


def test_a_planted_manifest_cannot_make_a_run_delete_a_users_files(archive, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "thesis.tex").write_text("chapter 1")
    (out / "measurements.csv").write_text("1,2,3")
    (out / results.MANIFEST).write_text(json.dumps({"archive": str(archive), "digest": "x",
                                                    "files": ["thesis.tex", "measurements.csv"]}))
    before = contents(tmp_path)
    status = main(["simulate", str(archive), "--set", "trials.count=1", "--out", str(out)])
    one_line_error(capsys, status, f"{out / results.MANIFEST}: lists 'thesis.tex', not a file that ilc-fmi writes")
    assert contents(tmp_path) == before


def test_a_planted_manifest_of_names_that_only_look_like_a_runs_deletes_nothing(archive, tmp_path, capsys):
    """The names a run writes are exact (trial_007.npz, tau_ilc_003.npy), not globs: a user's
    trial_design_notes.csv is none of them, whether a manifest lists it or not."""
    out = tmp_path / "out"
    out.mkdir()
    users = {"trial_design_notes.csv": "the design", "tau_ilc_paper_fig.npy": "a figure",
             "trial_07.npz": "not a run's", "trial_0007.csv": "nor this"}
    for name, text in users.items():
        (out / name).write_text(text)
    for listed in (["trial_design_notes.csv"], ["summary.json", "tau_ilc_paper_fig.npy"]):
        (out / results.MANIFEST).write_text(json.dumps({"archive": str(archive), "digest": "x", "files": listed}))
        before = contents(tmp_path)
        status = main(["simulate", str(archive), "--set", "trials.count=1", "--out", str(out), "--quiet"])
        one_line_error(capsys, status, f"{out / results.MANIFEST}: lists '{listed[-1]}', not a file that ilc-fmi "
                                       "writes")
        assert contents(tmp_path) == before

    # unlisted, the same files are not a run's either: the run goes on beside them, and so does the next one
    (out / results.MANIFEST).unlink()
    for _ in range(2):
        assert main(["simulate", str(archive), "--set", "trials.count=1", "--out", str(out), "--quiet"]) == 0
        assert {name: (out / name).read_text() for name in users} == users
    listed = json.loads((out / results.MANIFEST).read_text())["files"]
    assert "trial_000.npz" in listed and not set(users) & set(listed)


def test_a_run_owns_exactly_the_names_it_writes():
    owns = RunFolder("out").owns
    for name in ("trial_000.npz", "trial_007.csv", "trial_1000.npz", "tau_ilc_001.npy", "tau_ilc_100000.npy",
                 "floor.npz", "floor.csv", "reference.npz", "summary.json", "tracking.png", "convergence_map.png"):
        assert owns(name), name
    for name in ("trial_design_notes.csv", "tau_ilc_paper_fig.npy", "trial_07.npz", "trial_0007.npz", "trial_.csv",
                 "trial_000.npz.bak", "trial_\u0661\u0662\u0663.npz", "summary_json", "floor.npy", "Trial_000.npz"):
        assert not owns(name), name
    sweep = OwnedFolder("out", OUTPUTS, subfolders=POINT_FOLDERS)
    assert sweep.owns("points.csv") and not sweep.owns("points_csv") and not sweep.owns("point_0000")
    assert [bool(p.fullmatch(n)) for p in sweep.subfolders for n in ("point_0000", "point_12345", "point_notes",
                                                                       "point_000")] == [True, True, False, False]


# --- 2. a point that comes back from a remote worker ------------------------------------------------------------


def test_a_point_from_a_remote_worker_keeps_the_users_files_in_its_folder(archive, tmp_path):
    sweep, points = one_point_sweep(tmp_path, archive)
    out = tmp_path / "out"
    (out / "point_0000" / "notes").mkdir(parents=True)
    (out / "point_0000" / "notes" / "paper.tex").write_text("the user's paper")
    (out / "point_0000" / "mine.csv").write_text("the user's table")
    # workers=0 with a scheduler address: the points run here but come back zipped, as from a remote worker
    records = run_sweep(sweep, points, archive, out=out, workers=0, scheduler="tcp://remote:8786", echo=quiet,
                        plot=False, keep_signals=True)
    assert records[0]["status"] == "done", records[0]["message"]
    assert (out / "point_0000" / "notes" / "paper.tex").read_text() == "the user's paper"
    assert (out / "point_0000" / "mine.csv").read_text() == "the user's table"
    assert [t["trial"] for t in results.read_summary(out / "point_0000")["trials"]] == [0]
    assert results.trial_file(out / "point_0000", 0).is_file() and results.memory_path(out / "point_0000", 1).is_file()
    assert not (out / ".point_0000.part").exists()

    other = tmp_path / "other"  # a summary.json of the user's there is kept, and the point fails
    (other / "point_0000").mkdir(parents=True)
    (other / "point_0000" / "summary.json").write_text('{"mine": true}')
    records = run_sweep(sweep, points, archive, out=other, workers=0, scheduler="tcp://remote:8786", echo=quiet,
                        plot=False)
    assert records[0]["status"] == "failed" and "summary.json: not written by an ilc-fmi run" in records[0]["message"]
    assert contents(other / "point_0000") == {"summary.json": b'{"mine": true}'}


# --- 3. a sweep's folder follows the rule of a run's ----------------------------------------------------------------


def test_a_sweep_writes_its_manifest_and_replaces_only_its_own_files(archive, tmp_path):
    sweep, points = one_point_sweep(tmp_path, archive)
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("the user's notes")
    run_sweep(sweep, points, archive, out=out, workers=0, echo=quiet)
    manifest = json.loads((out / results.MANIFEST).read_text())
    assert sorted(manifest["files"]) == ["convergence.png", "final_rms.png", "points.csv", "sweep.json"]
    assert [row["status"] for row in read_table(out / "points.csv")] == ["done"]
    assert (out / "notes.txt").read_text() == "the user's notes"


@pytest.mark.parametrize("plant", ["foreign", "link", "point_link", "part_link"])
def test_a_sweep_takes_over_no_folder_and_writes_through_no_link(archive, tmp_path, capsys, plant):
    sweep = tmp_path / "study.toml"
    sweep.write_text(f'scenario = "{archive}"\ntrials = 1\n[grid]\n"plant.payload_mass" = [1.0]\n')
    out, victim = tmp_path / "out", tmp_path / "victim"
    out.mkdir()
    victim.mkdir()
    (victim / "victim.txt").write_text("the user's own")
    expected = {
        "foreign": ("sweep.json", "not written by an ilc-fmi run"),
        "link": ("final_rms.png", "a symbolic link with the name of a file that ilc-fmi writes"),
        "point_link": ("point_0000", "a symbolic link where ilc-fmi writes a folder"),
    }
    if plant == "foreign":
        (out / "sweep.json").write_text('{"points": []}')
    elif plant == "link":
        (out / "final_rms.png").symlink_to(victim / "victim.txt")
    elif plant == "point_link":
        (out / "point_0000").symlink_to(victim)
    else:  # a temporary file of ours, as a link: not ours to delete, and never written through
        (out / ".points.csv.0123abcd.part").symlink_to(victim / "victim.txt")
    before = contents(victim)
    status = main(["sweep", str(sweep), "--workers", "0", "--out", str(out)])
    if plant == "part_link":
        assert status == 0 and (out / ".points.csv.0123abcd.part").is_symlink()
    else:
        name, why = expected[plant]
        one_line_error(capsys, status, f"{out / name}: {why}")
        assert not (out / results.MANIFEST).exists()
    assert contents(victim) == before


# --- 6. plots go through the atomic writer -----------------------------------------------------------------------


def test_plots_are_never_drawn_through_a_link_planted_while_the_run_goes_on(archive, tmp_path, monkeypatch):
    out, victim = tmp_path / "out", tmp_path / "victim.txt"
    victim.write_text("the user's own")
    run_trial = master.Master.run_trial

    def then_plant(self, *args, **kwargs):  # as another process would, once the run has taken its folder
        record = run_trial(self, *args, **kwargs)
        (out / "tracking.png").symlink_to(victim)
        return record

    monkeypatch.setattr(master.Master, "run_trial", then_plant)
    with pytest.raises(OSError, match="is a symbolic link, not a regular file: not replaced") as err:
        simulate(archive, out=out, trials=1, echo=quiet)
    assert err.value.filename == str(out / "tracking.png")
    assert victim.read_text() == "the user's own"


# --- 7. packing an archive -----------------------------------------------------------------------------------------


def test_packing_writes_through_no_link_planted_beside_the_archive(tmp_path, plant_fmu, controller_fmu,
                                                                  controller_reference):
    victim = tmp_path / "victim.txt"
    victim.write_text("the user's own")
    target = tmp_path / "exp.ssp"
    (tmp_path / "exp.ssp.partial").symlink_to(victim)  # where the archive used to be written first
    write_zip(target, {"a.txt": b"a"})
    assert victim.read_text() == "the user's own" and zipfile.ZipFile(target).read("a.txt") == b"a"

    source = tmp_path / "exp.toml"
    source.write_text(SHORT_SOURCE)
    target.unlink()
    target.symlink_to(victim)
    with pytest.raises(OSError, match="is a symbolic link, not a regular file: not replaced"):
        build_scenario(source, plant_fmu, controller_fmu, controller_reference, target)
    assert victim.read_text() == "the user's own" and target.is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exp.ssp", "exp.ssp.partial", "exp.toml", "victim.txt"]


# --- 8. the folder as it was when the run took it ------------------------------------------------------------------


def test_a_results_folder_swapped_for_a_link_mid_run_cannot_redirect_the_run(archive, tmp_path, monkeypatch):
    out, moved, elsewhere = tmp_path / "out", tmp_path / "moved", tmp_path / "elsewhere"
    elsewhere.mkdir()
    run_trial = master.Master.run_trial

    def swap_after_trial_0(self, trial, *args, **kwargs):
        record = run_trial(self, trial, *args, **kwargs)
        if trial == 0:
            out.rename(moved)
            out.symlink_to(elsewhere)
        return record

    monkeypatch.setattr(master.Master, "run_trial", swap_after_trial_0)
    simulate(archive, out=out, trials=2, echo=quiet)
    assert list(elsewhere.iterdir()) == []
    assert [t["trial"] for t in results.read_summary(moved)["trials"]] == [0, 1]
    assert results.trial_file(moved, 1).is_file() and results.memory_path(moved, 2).is_file()
    manifest = json.loads((moved / results.MANIFEST).read_text())
    assert {"trial_001.npz", "tau_ilc_002.npy", "tracking.png"} <= set(manifest["files"])
    with pytest.raises(ResultsError, match="cannot write results here: a symbolic link, not followed"):
        RunFolder(out).__enter__()  # the link left in its place is not a folder a run takes
    assert list(elsewhere.iterdir()) == []


# --- 9. `analyze` writes its plot as a run writes its files --------------------------------------------------------


def test_analyze_adds_its_plot_to_a_runs_folder_and_its_manifest(archive, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["simulate", str(archive), "--set", "trials.count=1", "--out", str(out), "--quiet"]) == 0
    before = json.loads((out / results.MANIFEST).read_text())
    trials = contents(out)
    assert main(["analyze", str(archive), "--route", "model", "--out", str(out)]) == 0
    assert f"plot: {out / 'convergence_map.png'}" in capsys.readouterr().out
    manifest = json.loads((out / results.MANIFEST).read_text())
    assert manifest == dict(before, files=before["files"] + ["convergence_map.png"])
    assert {k: v for k, v in contents(out).items() if k not in ("convergence_map.png", results.MANIFEST)} == \
        {k: v for k, v in trials.items() if k != results.MANIFEST}
    assert (out / "convergence_map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p.name for p in out.iterdir() if p.name.endswith(".part")]
    # a run that starts afresh deletes it with the rest of what the manifest lists
    assert main(["simulate", str(archive), "--set", "trials.count=1", "--out", str(out), "--quiet"]) == 0
    assert not (out / "convergence_map.png").exists()


@pytest.mark.parametrize("plant", ["users_own", "linked_file", "linked_folder", "locked"])
def test_analyze_replaces_no_users_file_writes_through_no_link_and_waits_for_no_run(archive, tmp_path, capsys,
                                                                                     plant):
    out, victim = tmp_path / "out", tmp_path / "victim"
    victim.mkdir()
    (victim / "victim.txt").write_text("the user's own")
    if plant == "linked_folder":
        out.symlink_to(victim)
    else:
        out.mkdir()
    if plant == "users_own":
        (out / "convergence_map.png").write_bytes(b"the user's own figure")
    elif plant == "linked_file":
        (out / "convergence_map.png").symlink_to(victim / "victim.txt")
    expected = {"users_own": f"{out / 'convergence_map.png'}: not written by an ilc-fmi run",
                "linked_file": f"{out / 'convergence_map.png'}: a symbolic link with the name of a file that ilc-fmi "
                               "writes",
                "linked_folder": f"{out}: cannot write results here: a symbolic link, not followed",
                "locked": f"{out}: another ilc-fmi run is writing here"}[plant]
    before = contents(tmp_path)
    with RunFolder(tmp_path / "other") as other:  # a run in another folder does not stand in the way
        if plant == "locked":
            other.__exit__()
            other = RunFolder(out).__enter__()  # as a run in another process holds it
        status = main(["analyze", str(archive), "--route", "model", "--out", str(out)])
        other.__exit__()
    one_line_error(capsys, status, expected)
    assert {k: v for k, v in contents(tmp_path).items() if not k.startswith("other")} == before


def test_analyze_draws_through_no_link_planted_while_it_runs(archive, tmp_path, monkeypatch, capsys):
    from ilc_fmi.analysis import analyze

    out, victim = tmp_path / "out", tmp_path / "victim.txt"
    victim.write_text("the user's own")
    figures = analyze.analyze

    def then_plant(*args, **kwargs):  # as another process would, once analyze has taken its folder
        found = figures(*args, **kwargs)
        (out / "convergence_map.png").symlink_to(victim)
        return found

    monkeypatch.setattr(analyze, "analyze", then_plant)
    status = main(["analyze", str(archive), "--route", "model", "--json", "--out", str(out)])
    one_line_error(capsys, status, f"{out / 'convergence_map.png'}: is a symbolic link, not a regular file")
    assert victim.read_text() == "the user's own" and (out / "convergence_map.png").is_symlink()


# --- 11. what a killed run leaves ----------------------------------------------------------------------------------


def test_a_temporary_file_left_by_a_killed_write_is_deleted_when_the_folder_is_next_taken(tmp_path):
    out = tmp_path / "out"
    writer = subprocess.Popen([sys.executable, "-c", f"""
import time
from ilc_fmi.run.results import RunFolder

def write(f):
    f.write(b"x" * 100000)
    f.flush()
    print("writing", flush=True)
    time.sleep(60)

with RunFolder({str(out)!r}) as folder:
    folder.start("exp.ssp", "", keep_previous=False)
    folder.write("trial_001.csv", write)
"""], stdout=subprocess.PIPE, text=True)
    try:
        assert writer.stdout.readline().strip() == "writing"
    finally:
        writer.kill()
        writer.wait()
    left = [p.name for p in out.iterdir() if p.name.endswith(".part")]
    assert len(left) == 1 and left[0].startswith(".trial_001.csv.")
    (out / ".notes.txt.0123abcd.part").write_text("not a name of ours: kept")
    with RunFolder(out):
        pass
    assert sorted(p.name for p in out.iterdir()) == [".ilc-fmi-run.json", ".notes.txt.0123abcd.part"]


def test_a_results_folder_that_is_a_file_is_refused_with_one_line(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(ResultsError, match="cannot write results here: not a directory"):
        RunFolder(tmp_path / "file").__enter__()


def test_without_names_relative_to_a_directory_the_rule_still_holds_by_path(tmp_path, monkeypatch):
    from ilc_fmi.files import regular as files

    monkeypatch.setattr(files, "_AT", False)  # as on Windows: no dir_fd
    out, victim = tmp_path / "out", tmp_path / "victim.txt"
    victim.write_text("the user's own")
    with RunFolder(out) as folder:
        assert folder.folder.fd is None
        folder.start("exp.ssp", "", keep_previous=False)
        folder.write("summary.json", lambda f: f.write(b"{}"))
        assert folder.read("summary.json", 10) == b"{}"
        (out / "tracking.png").symlink_to(victim)
        with pytest.raises(OSError, match="is a symbolic link, not a regular file: not replaced"):
            folder.write("tracking.png", lambda f: f.write(b"png"))
    assert victim.read_text() == "the user's own"
    with pytest.raises(ResultsError, match="tracking.png: a symbolic link with the name of a file"):
        RunFolder(out).__enter__()
