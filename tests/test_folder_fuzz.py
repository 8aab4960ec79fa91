"""Fuzzing the folders ilc-fmi writes: seeded hostile folder contents, and no byte changed outside a run's own files.

Every case builds a folder tree of a few seeded hostile plants: a manifest naming foreign or odd
names, links with a run's names pointing outside, FIFOs and directories with those names, a user's
files with those names or with others, temporary files left by a killed run (ours and not), and,
while the run goes on, a link planted with one of its names or the whole folder swapped for a
link. Then `ilc-fmi simulate` runs one trial of the short scenario into it (or a one-point sweep
whose point comes back zipped as from a remote worker, or an archive is packed beside the plants).
Whatever the case, the run ends or is refused with one line and no traceback, and afterwards the
only entries that differ are files with a run's own names directly in the folder it took, that were
absent or its own before; a killed run's temporary files of ours are gone after a run.
"""

import json
import os
import re
import shutil
import stat
from pathlib import Path

import numpy as np
import pytest
from scenario_builds import SHORT_SOURCE

from ilc_fmi.cli import main
from ilc_fmi.files.owned_folder import MANIFEST, ResultsError
from ilc_fmi.files.regular import PART
from ilc_fmi.run import master, results
from ilc_fmi.scenario.scenario_source import build_scenario
from ilc_fmi.sweep import driver, load_sweep, plan, run_sweep

SEED = 20261218
RUN_CASES = 16
SWEEP_CASES = 3
PACK_CASES = 4
OURS = ("summary.json", "trial_000.npz", "tau_ilc_001.npy", "tracking.png", "convergence.png", MANIFEST)
SWEEP_OURS = ("sweep.json", "points.csv", "final_rms.png", "convergence.png", MANIFEST)


def snapshot(root):
    """{relative path: what it is} of everything below `root`, links not followed."""
    found = {}
    for folder, dirs, names in os.walk(root):
        for name in dirs + names:
            path = Path(folder) / name
            info = os.lstat(path)
            key = str(path.relative_to(root))
            if stat.S_ISLNK(info.st_mode):
                found[key] = ("link", os.readlink(path))
            elif stat.S_ISREG(info.st_mode):
                found[key] = ("file", path.read_bytes())
            else:
                found[key] = (stat.S_IFMT(info.st_mode),)
    return found


def owned_by_run(before, key, folders, owns, previous):
    """Whether the run may have changed `key`: a name of its own directly in a folder it took, that was
    absent or a regular file that an earlier run wrote (listed in `previous`, that folder's manifest)."""
    parts = Path(key).parts
    if len(parts) != 2 or parts[0] not in folders or not (owns(parts[1]) or parts[1] == MANIFEST):
        return False
    was = before.get(key)
    return was is None or (was[0] == "file" and (parts[1] == MANIFEST or parts[1] in previous.get(parts[0], ())))


def check_nothing_else_changed(before, after, folders, owns, previous):
    for key in sorted(set(before) | set(after)):
        if before.get(key) == after.get(key):
            continue
        name = Path(key).name
        stale = PART.fullmatch(name)
        if key not in after and stale and before[key][0] == "file" and (owns(stale.group(1)) or
                                                                          stale.group(1) == MANIFEST):
            continue  # a killed run's temporary file of ours, deleted
        assert owned_by_run(before, key, folders, owns, previous), (key, before.get(key), after.get(key))


def check_one_line(status, err):
    assert "Traceback" not in err, err
    if status:
        assert status == 1 and err.count("\n") == 1 and err.startswith("ilc-fmi: error: "), err


def previous_manifests(root, folders):
    """{folder: names its valid manifest lists} before the run."""
    listed = {}
    for folder in folders:
        path = root / folder / MANIFEST
        try:
            listed[folder] = set(json.loads(path.read_text())["files"]) if is_regular(path) else set()
        except (OSError, ValueError, KeyError, TypeError):
            listed[folder] = set()
    return listed


def is_regular(path):
    return not path.is_symlink() and path.is_file()


def plant(rng, root, out, ours, outside, kinds=8, only=None):
    """One to three seeded hostile entries in `out`, of the last `kinds` of 8 kinds (the last 3 leave `out`
    takeable), or one of kind `only`; returns what was planted."""
    victim = outside / "victim.txt"
    planted = []
    for _ in range(1 if only is not None else int(rng.integers(1, 4))):
        kind = only if only is not None else int(rng.integers(8 - kinds, 8))
        name = ours[int(rng.integers(len(ours)))]
        if kind == 0 and (is_regular(out / MANIFEST) or not os.path.lexists(out / MANIFEST)):  # naming others
            odd = [str(victim), "../outside/victim.txt", "", ".", "..", "trial_000.csv/..",
                   "trial_../../outside/victim.txt", 42, None, ["summary.json"], "tracking.png\0x"]
            names = [odd[int(rng.integers(len(odd)))], "thesis.tex"] + ["summary.json"] * int(rng.integers(2))
            (out / "thesis.tex").write_text("the user's own")
            text = json.dumps({"archive": "x.ssp", "digest": "", "files": names})
            (out / MANIFEST).write_text(text if rng.integers(4) else text[: int(rng.integers(len(text)))])
            planted.append(f"manifest {names!r}")
            continue
        target = out / name
        if kind == 0 or os.path.lexists(target):
            continue
        if kind == 1:
            target.symlink_to(victim if rng.integers(2) else outside)
        elif kind == 2:
            os.mkfifo(target)
        elif kind == 3:
            target.mkdir()
            (target / "inside.txt").write_text("the user's own")
        elif kind == 4:
            target.write_text("the user's own, with a run's name")
        elif kind == 5:  # a killed run's temporary file of ours
            (out / f".{name}.{int(rng.integers(1 << 32)):08x}.part").write_bytes(b"half a file")
        elif kind == 6:  # temporary-looking files that are not ours: kept
            (out / f".notes.txt.{int(rng.integers(1 << 32)):08x}.part").write_text("the user's own")
            (out / f".{name}.{int(rng.integers(1 << 32)):08x}.part").symlink_to(victim)
        else:
            (out / "notes.txt").write_text("the user's own")
        planted.append(f"{kind}:{name}")
    return planted


LINKED_MID_RUN = ("tracking.png", "summary.json", "error.png", "trial_000.npz", "tool_path.png", "tau_ilc_001.npy")
# what a case does, by case % 4: one hostile plant of each kind in turn, a link planted while the run goes on,
# the folder swapped for a link while the run goes on, one to three hostile plants of any kind
ALONE, LINKED, SWAPPED, MIXED = range(4)


def mid_run_attack(case, out, outside, monkeypatch):
    """Between the trial and the writes after it, as another process would: a link with a name of the run's,
    or the folder renamed and a link left in its place. Returns the folders the run may write."""
    kind = case % 4
    if kind not in (LINKED, SWAPPED):
        return ("out",)
    run_trial = master.Master.run_trial

    def attack(self, *args, **kwargs):
        record = run_trial(self, *args, **kwargs)
        if kind == LINKED:
            name = LINKED_MID_RUN[case // 4 % len(LINKED_MID_RUN)]
            (out / name).unlink(missing_ok=True)
            (out / name).symlink_to(outside / "victim.txt")
        else:
            out.rename(out.with_name("moved"))
            out.symlink_to(outside)
        taken = out.with_name("moved") if kind == SWAPPED else out
        attack.baseline = snapshot(out.parent)
        attack.listed = set(json.loads((taken / MANIFEST).read_text())["files"])
        return record

    attack.baseline = attack.listed = None
    monkeypatch.setattr(master.Master, "run_trial", attack)
    return attack


def make_outside(root):
    outside = root / "outside"
    (outside / "deeper").mkdir(parents=True)
    (outside / "victim.txt").write_text("the user's own, outside")
    (outside / "deeper" / "paper.tex").write_text("the user's paper")
    return outside


@pytest.fixture(scope="module")
def archive(make_short_archive, tmp_path_factory):
    folder = tmp_path_factory.mktemp("folder_fuzz_archive")
    return Path(shutil.copy(make_short_archive(), folder / "short.ssp"))


@pytest.mark.parametrize("case", range(RUN_CASES))
def test_a_run_into_a_hostile_folder_changes_nothing_but_its_own_files(archive, tmp_path, case, capsys,
                                                                        monkeypatch):
    rng = np.random.default_rng([SEED, case])
    outside = make_outside(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    if rng.integers(4) == 0:  # an earlier run's folder, its manifest and files
        assert main(["simulate", str(archive), "--set", "trials.count=1", "--out", str(out), "--quiet"]) == 0
    if case % 4 == ALONE:
        planted = plant(rng, tmp_path, out, OURS, outside, only=(0, 4, 1, 2)[case // 4 % 4])
    elif case % 4 == MIXED:
        planted = plant(rng, tmp_path, out, OURS, outside)
    else:  # an attack while the run goes on: only plants that leave the folder takeable
        planted = plant(rng, tmp_path, out, OURS, outside, kinds=3)
    attack = mid_run_attack(case, out, outside, monkeypatch)
    folders = ("out", "moved") if callable(attack) else attack
    previous = previous_manifests(tmp_path, ("out",))
    capsys.readouterr()
    before = snapshot(tmp_path)
    status = main(["simulate", str(archive), "--set", "trials.count=1", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    check_one_line(status, err)
    if callable(attack) and attack.baseline is not None:  # from the attack on, against what it left
        before, previous = attack.baseline, {"out": attack.listed, "moved": attack.listed}
    check_nothing_else_changed(before, snapshot(tmp_path), folders, results.RunFolder(out).owns, previous)
    if status == 0:
        taken = tmp_path / ("moved" if (tmp_path / "moved").exists() else "out")
        assert not [p.name for p in taken.iterdir() if PART.fullmatch(p.name) and results.RunFolder(out).owns(
            PART.fullmatch(p.name).group(1)) and not p.is_symlink()], planted
        assert results.read_summary(taken)["trials"][0]["trial"] == 0


@pytest.mark.parametrize("case", range(SWEEP_CASES))
def test_a_sweep_into_a_hostile_folder_changes_nothing_but_its_own_files(archive, tmp_path, case):
    rng = np.random.default_rng([SEED, 1000 + case])
    outside = make_outside(tmp_path)
    out = tmp_path / "out"
    point = out / "point_0000"
    (point / "notes").mkdir(parents=True)
    (point / "notes" / "paper.tex").write_text("the user's paper")
    (point / "mine.csv").write_text("the user's table")
    planted = plant(rng, tmp_path, point, OURS, outside, kinds=3 if case == 0 else 8)
    if case == SWEEP_CASES - 1:
        planted += plant(rng, tmp_path, out, SWEEP_OURS, outside, only=4)
    path = tmp_path / "study.toml"
    path.write_text(f'scenario = "{archive}"\ntrials = 1\n[grid]\n"plant.payload_mass" = [1.0]\n')
    sweep = load_sweep(path)
    points = plan(sweep, archive)
    previous_sweep, previous_point = previous_manifests(tmp_path, ("out",)), previous_manifests(out, ("point_0000",))
    before = snapshot(tmp_path)
    try:  # the point comes back zipped, as from a remote worker
        records = run_sweep(sweep, points, archive, out=out, workers=0, scheduler="tcp://remote:8786",
                            echo=lambda line: None)
        assert all("\n" not in r["message"] for r in records)
    except (ResultsError, OSError) as err:
        assert "\n" not in str(err), planted
    after = snapshot(tmp_path)
    sweep_owns = driver.OwnedFolder(out, driver.OUTPUTS).owns
    point_owns = results.RunFolder(point).owns
    run_part = {k: v for k, v in before.items() if k.startswith("out/point_0000/")}
    check_nothing_else_changed({k: v for k, v in before.items() if k not in run_part},
                               {k: v for k, v in after.items() if not k.startswith("out/point_0000/")},
                               ("out",), sweep_owns, previous_sweep)
    check_nothing_else_changed({str(Path(k).relative_to("out")): v for k, v in run_part.items()},
                               {str(Path(k).relative_to("out")): v for k, v in after.items()
                                if k.startswith("out/point_0000/")}, ("point_0000",), point_owns, previous_point)


@pytest.mark.parametrize("case", range(PACK_CASES))
def test_packing_beside_hostile_entries_changes_nothing_but_the_archive(tmp_path, case, plant_fmu, controller_fmu,
                                                                        controller_reference):
    rng = np.random.default_rng([SEED, 2000 + case])
    outside = make_outside(tmp_path)
    folder = tmp_path / "src"
    folder.mkdir()
    source = folder / "exp.toml"
    source.write_text(SHORT_SOURCE)
    target = folder / "exp.ssp"
    kind = int(rng.integers(4))
    (folder / "exp.ssp.partial").symlink_to(outside / "victim.txt")  # where archives were first written
    if kind == 1:
        target.symlink_to(outside / "victim.txt")
    elif kind == 2:
        os.mkfifo(target)
    elif kind == 3:
        (folder / f".exp.ssp.{int(rng.integers(1 << 32)):08x}.part").symlink_to(outside / "victim.txt")
    before = snapshot(tmp_path)
    try:
        build_scenario(source, plant_fmu, controller_fmu, controller_reference, target)
        assert kind in (0, 3)
    except OSError as err:
        assert kind in (1, 2) and re.search("is a (symbolic link|FIFO), not a regular file", err.strerror)
    after = snapshot(tmp_path)
    changed = {k for k in set(before) | set(after) if before.get(k) != after.get(k)}
    assert changed <= ({"src/exp.ssp"} if kind in (0, 3) else set()), changed
