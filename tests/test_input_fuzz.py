"""Fuzzing what ilc-fmi reads besides archives: seeded hostile sweep files (and the same TOML as scenario
sources and regression cases), `--set` values, resumed `summary.json` and `sweep.json`, and zip entries
that name one file twice or are encrypted.

Whatever the case, the reader either accepts the input, and then what it accepted obeys the rules
(numbers are plain ASCII decimals within their range, vectors have one pair of brackets, a sweep's
tables each name an axis, a resumed sweep's statistics are each point's own), or refuses it with one
line that names the file (or the `--set` item), and nothing else: no other exception, no traceback,
no byte changed in the folder it refused, none outside the case's own folder.
"""

import copy
import json
import re
import shutil
import struct
import time
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest

from ilc_fmi.cli import main
from ilc_fmi.regress import CaseError, load_case
from ilc_fmi.run.results import ResultsError, read_summary
from ilc_fmi.run.simulate import simulate
from ilc_fmi.scenario.overrides import apply_overrides
from ilc_fmi.scenario.scenario import LIMITS, MAX_MAGNITUDE, load_scenario
from ilc_fmi.scenario.scenario_source import read_source, unchanged_since_packed
from ilc_fmi.scenario.ssp import ScenarioError
from ilc_fmi.sweep import SweepError, load_sweep, plan, run_sweep
from ilc_fmi.sweep.plan import restore_state, scenario_state
from ilc_fmi.sweep.table import read_table

SEED = 20261218
TOML_CASES, SET_CASES, SUMMARY_CASES, STATE_CASES = 400, 400, 24, 24

NUMBERS = ["0", "1", "-1", "3", "0.5", "2.5e2", "1e308", "-1.7e308", "1.7e308", "5e-324", "1e-300", "nan", "inf",
           "-inf", str(10**400), str(10**308), str(-10**308), str(-10**30), "2147483648", "9223372036854775808",
           "1e29", "1_000", "100000", str(10**12)]
COUNTS = ["0", "1", "2", "3", "-1", "1.5", "true", "100000", "100001", "3000000"]  # num and count: never more
# than 3e6, so that a reader without its count check allocates (and fails below) instead of running out of memory
MAX_READ_BYTES = 8 << 20  # what reading a sweep file of at most 1 MiB may take, far below 3e6 values
RANGES = ["{start = 0, stop = 1e308, step = 1e-300}", "{start = -1.7e308, stop = 1.7e308, step = 1}",
          f"{{start = -{10**308}, stop = {10**308}, step = 1}}", f"{{start = 0, stop = {10**400}, step = 1}}",
          "{start = 0, stop = 1, num = 3000000}", "{start = 5e-324, stop = 1e308, num = 3, log = true}",
          "{start = -1.7e308, stop = 1.7e308, num = 3}", "{start = 1, stop = 0, step = 0.5}",
          "{start = 0, stop = 1, step = 0}", "{start = 0, stop = 2, step = 1}"]
DRAWS = ["{uniform = [-1.7e308, 1.7e308]}", f"{{integers = [0, {10**29}]}}", "{integers = [0, 1e29]}",
         f"{{integers = [-{2**63 + 1}, 0]}}", "{log_uniform = [5e-324, 1e308]}", "{uniform = [1, 0]}",
         "{uniform = [0, 2]}", "{integers = [1, 5]}"]
SANE = ["0", "1", "2", "3", "0.5", "0.25", "5"]
NAMES = ['"controller.gamma"', '"plant.payload_mass"', '"controller.Kp[2]"', '"scale(controller.Kp)"',
         '"trials.count"', '"plant.seed"', '"controller.gamma_weight[3]"', '"bogus"', '"controller.\\u0661"',
         '"plant.x\\ny"', '"controller.learning_shift"']
SCENARIOS = ['"a\\nb"', '""', '"nosuch"', '"../../nowhere.ssp"', '"x\\u0000y"', "3", "[]"]


def toml_value(rng, depth=0):
    """A random TOML value, as often hostile as not."""
    kind = rng.integers(11 if depth < 2 else 4)
    def pick(pool):
        return pool[rng.integers(len(pool))] if rng.random() < 0.5 else SANE[rng.integers(len(SANE))]

    if kind == 0:
        return pick(NUMBERS)
    if kind == 1:
        return pick(['"high"', '"a\\nb"', '""', "true", "false"])
    if kind in (2, 3):
        return "[" + ", ".join(toml_value(rng, depth + 1) for _ in range(rng.integers(0, 4))) + "]"
    if kind in (4, 5, 6) and rng.random() < 0.5:  # an edge written out, which random parts rarely meet
        pool = DRAWS if kind == 6 else RANGES
        return pool[rng.integers(len(pool))]
    if kind == 4:
        return f"{{start = {pick(NUMBERS)}, stop = {pick(NUMBERS)}, step = {pick(NUMBERS)}}}"
    if kind == 5:
        return (f"{{start = {pick(NUMBERS)}, stop = {pick(NUMBERS)}, num = {pick(COUNTS)}, "
                f"log = {pick(['true', 'false'])}}}")
    if kind == 6:
        return f"{{{pick(['uniform', 'log_uniform', 'integers'])} = [{pick(NUMBERS)}, {pick(NUMBERS)}]}}"
    if kind == 7:
        return "{choice = " + toml_value(rng, depth + 1) + "}"
    if kind == 8:
        n = int(rng.choice([3, 17, 40, 3000]))
        return "[" * n + pick(NUMBERS) + "]" * n
    if kind == 9:
        return "{}"
    return "[" + ", ".join(pick(NUMBERS) for _ in range(rng.integers(1, 4))) + "]"


def one_axis_sweep(rng, archive):
    """The bytes of a sweep file that is sound but for one random axis (and, at times, its scenario)."""
    scenario = f'"{archive}"' if rng.random() < 0.8 else SCENARIOS[rng.integers(len(SCENARIOS))]
    section = ("grid", "zip", "random")[rng.integers(3)]
    name = NAMES[rng.integers(len(NAMES))] if rng.random() < 0.15 else ('"plant.payload_mass"', '"plant.seed"',
                                                                      '"controller.gamma"')[rng.integers(3)]
    lines = [f"scenario = {scenario}", "trials = 1", f"[{section}]"]
    if section == "random":
        lines += [f"count = {COUNTS[rng.integers(len(COUNTS))] if rng.random() < 0.3 else '2'}", "seed = 1"]
    edges = DRAWS if section == "random" else RANGES
    value = edges[rng.integers(len(edges))] if rng.random() < 0.5 else toml_value(rng)
    lines.append(f"{name} = {value}")
    return ("\n".join(lines) + "\n").encode()


def hostile_sweep(rng, archive):
    """The bytes of a sweep file: a scenario, maybe trials, and random tables of random axes."""
    scenario = f'"{archive}"' if rng.random() < 0.8 else SCENARIOS[rng.integers(len(SCENARIOS))]
    lines = [f"scenario = {scenario}"]
    if rng.random() < 0.5:
        lines.append(f"trials = {NUMBERS[rng.integers(len(NUMBERS))]}")
    for section in ("set", "grid", "zip", "random"):
        if rng.random() < 0.5:
            continue
        lines.append(f"[{section}]")
        if section == "random" and rng.random() < 0.8:
            lines += [f"count = {COUNTS[rng.integers(len(COUNTS))]}", f"seed = {NUMBERS[rng.integers(len(NUMBERS))]}"]
        for name in rng.choice(NAMES, size=int(rng.integers(0, 3)), replace=False):
            lines.append(f"{name} = {toml_value(rng)}")
    data = ("\n".join(lines) + "\n").encode()
    damage = rng.integers(12)
    if damage == 0:
        data = data[: int(rng.integers(len(data)))]
    elif damage == 1:
        at = int(rng.integers(len(data)))
        data = data[:at] + bytes([int(rng.integers(128, 256))]) + data[at:]
    return data


def assert_one_line(message, starts):
    assert "\n" not in message and message.startswith(starts), repr(message)


@pytest.fixture(scope="module")
def archive(make_short_archive, tmp_path_factory):
    folder = tmp_path_factory.mktemp("fuzz_archive")
    return Path(shutil.copy(make_short_archive(), folder / "short.ssp"))


def sections_of(data):
    return set(re.findall(rb"^\[(\w+)\]$", data, flags=re.MULTILINE))


def read_sweep_measured(path):
    """load_sweep(path), or the SweepError it raised, and the most memory it took meanwhile."""
    tracemalloc.start()
    try:
        return load_sweep(path), tracemalloc.get_traced_memory()[1]
    except SweepError as err:
        return err, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_hostile_toml_files_are_accepted_by_the_rules_or_refused_with_one_line(archive, tmp_path, capsys):
    rng = np.random.default_rng(SEED)
    outcomes = {"refused": 0, "accepted": 0, "planned": 0}
    started = time.perf_counter()
    for case in range(TOML_CASES):
        path = tmp_path / f"sweep_{case}.toml"
        data = one_axis_sweep(rng, archive) if case % 2 else hostile_sweep(rng, archive)
        path.write_bytes(data)
        label = f"case {case}: {data[:300]!r}"
        for reader, error in ((read_source, ScenarioError), (load_case, CaseError)):  # the same TOML, other readers
            try:
                reader(path)
            except error as err:
                assert_one_line(str(err), str(path))
        sweep, peak = read_sweep_measured(path)
        assert peak < MAX_READ_BYTES, f"{label}: {peak:,} bytes allocated to read it"
        if isinstance(sweep, SweepError):
            assert_one_line(str(sweep), str(path))
            outcomes["refused"] += 1
            if case % 8 == 0:  # and as the command prints it
                assert main(["sweep", str(path), "--out", str(tmp_path / "never")]) == 1
                err_lines = capsys.readouterr().err.splitlines()
                assert len(err_lines) == 1 and err_lines[0].startswith("ilc-fmi: error: "), (label, err_lines)
            continue
        outcomes["accepted"] += 1
        for section in (b"grid", b"zip"):  # every table present names an axis
            assert section not in sections_of(data) or any(a.kind == section.decode() for a in sweep.axes), label
        for axis in sweep.axes:
            for value in axis.values + list(axis.draw[1] if axis.draw else []):
                assert isinstance(value, (bool, str)) or abs(value) <= 1.7976931348623157e308, label
        if not sweep.scenario_argument().endswith("short.ssp"):
            assert main(["sweep", str(path), "--out", str(tmp_path / "never")]) == 1, label  # no such scenario
            err_lines = capsys.readouterr().err.splitlines()
            assert len(err_lines) == 1 and err_lines[0].startswith("ilc-fmi: error: "), (label, err_lines)
            continue
        if len(sweep.axes) and np.prod([len(a.values) or 1 for a in sweep.axes]) * max(sweep.random_count, 1) > 12:
            continue
        try:
            plan(sweep, archive)
            outcomes["planned"] += 1
        except SweepError as err:
            assert_one_line(str(err), str(path))
    assert not (tmp_path / "never").exists()
    assert min(outcomes.values()) > 0, outcomes
    print(f"{TOML_CASES} sweep files: {outcomes} in {time.perf_counter() - started:.1f} s")


SET_NAMES = ["controller.gamma", "controller.Kp[2]", "controller.Kp", "controller.Kd", "plant.payload_mass",
             "trials.count", "trials.seed", "plant.seed", "controller.gamma_weight[1]", "controller.learning_shift",
             "trials.floor", "controller.q_filter_cutoff"]
TEXT_PARTS = ["0", "1", "2", "7", "10", "0.5", ".", "e", "E", "+", "-", "_", "\u0661", "\uff13", "1e308", "8.8e276",
              "1e12", "1e4", "nan", "inf", " ", "true", "x", "9" * 40, ",", "\n"]


def hostile_text(rng):
    pick = lambda: TEXT_PARTS[rng.integers(len(TEXT_PARTS))]  # noqa: E731
    scalar = lambda: "".join(pick() for _ in range(rng.integers(1, 4)))  # noqa: E731
    kind = rng.integers(5)
    if kind == 0:
        return "[" + ", ".join(scalar() for _ in range(7)) + "]"
    if kind == 1:
        return "[[" + ", ".join(str(rng.integers(1, 300)) for _ in range(7)) + "]]"
    if kind == 2:
        return "[" + ", ".join(str(rng.integers(1, 300)) for _ in range(int(rng.integers(5, 9)))) + "]"
    if kind == 3:
        return str(float(rng.choice([1, -1]) * 10.0 ** rng.integers(-5, 300)))
    return scalar()


PLAIN = re.compile(r"\s*[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?\s*")  # the rule, written out again


def test_hostile_set_values_are_taken_only_as_plain_decimals_in_range(archive, tmp_path, capsys):
    rng = np.random.default_rng(SEED + 1)
    scenario = load_scenario(archive, tmp_path / "work")
    pristine = scenario_state(scenario)
    outcomes = {"refused": 0, "accepted": 0}
    for case in range(SET_CASES):
        name, text = SET_NAMES[rng.integers(len(SET_NAMES))], hostile_text(rng)
        label = f"case {case}: --set {name}={text!r}"
        restore_state(scenario, pristine)
        if "\n" in text:  # the message quotes it: the command must still print one line
            status = main(["show", str(archive), "--set", f"{name}={text}"])
            err_lines = capsys.readouterr().err.splitlines()
            assert status == 0 or (len(err_lines) == 1 and err_lines[0].startswith("ilc-fmi: error: ")), \
                (label, err_lines)
            continue
        try:
            applied = apply_overrides(scenario, {name: text})
        except ScenarioError as err:
            assert_one_line(str(err), f"--set {name}={text}")
            outcomes["refused"] += 1
            continue
        outcomes["accepted"] += 1
        parts = text[1:-1].split(",") if text.startswith("[") else [text]
        assert text.count("[") == text.count("]") <= 1, label
        for part in parts:
            assert part.strip() in ("true", "false") or PLAIN.fullmatch(part), label
        for key, value in applied.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                continue
            variable = key.split(".", 1)[1]
            low, high = LIMITS.get(variable, (None, None))
            assert np.isfinite(value) and abs(value) <= MAX_MAGNITUDE, label
            assert (low is None or value >= low) and (high is None or value <= high), label
    assert min(outcomes.values()) > 0, outcomes


HOSTILE_JSON = [None, "x", -1, 1.5, 10**30, 1e308, [], {}, True, [[[]]], "0", [1.0] * 3, {"trial": 0}]


def json_paths(value, path=()):
    """Every (path of keys and indices) in a JSON value."""
    found = [path]
    if isinstance(value, dict):
        for key, item in value.items():
            found += json_paths(item, path + (key,))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            found += json_paths(item, path + (i,))
    return found


def mutate_json(value, rng, paths_from=None):
    """A copy of `value` with one place replaced by a hostile value, deleted or doubled: (copy, what)."""
    value = copy.deepcopy(value)
    paths = [p for p in json_paths(value) if p and (paths_from is None or p[0] in paths_from)]
    path = paths[rng.integers(len(paths))]
    parent = value
    for key in path[:-1]:
        parent = parent[key]
    kind = rng.integers(4)
    if kind == 0 and isinstance(parent, dict):
        del parent[path[-1]]
        return value, f"{path} deleted"
    if kind == 1 and isinstance(parent, list):
        parent.insert(path[-1], copy.deepcopy(parent[path[-1]]))
        return value, f"{path} doubled"
    hostile = HOSTILE_JSON[rng.integers(len(HOSTILE_JSON))]
    parent[path[-1]] = copy.deepcopy(hostile)
    return value, f"{path} = {hostile!r}"


def files_of(folder):
    return {str(p.relative_to(folder)): p.read_bytes() for p in Path(folder).rglob("*") if p.is_file()}


def test_resuming_a_mutated_summary_is_refused_with_one_line_or_resumes(archive, tmp_path):
    finished = tmp_path / "finished"
    simulate(archive, out=finished, trials=2, echo=lambda line: None, warn=lambda line: None, plots=False)
    summary = read_summary(finished)
    rng = np.random.default_rng(SEED + 2)
    outcomes = {"refused": 0, "resumed": 0}
    for case in range(SUMMARY_CASES):
        out = tmp_path / f"case_{case}" / "run"
        shutil.copytree(finished, out)
        sentinel = out.parent / "beside.txt"
        sentinel.write_text("not the run's")
        # mostly the trials: the rest is compared with the run's own values and refused when it differs
        edited, what = mutate_json(summary, rng, paths_from=("trials",) if case % 4 else None)
        (out / "summary.json").write_text(json.dumps(edited))
        before = files_of(out)
        try:
            simulate(archive, out=out, trials=2, resume=True, echo=lambda line: None, warn=lambda line: None,
                     plots=False)
            outcomes["resumed"] += 1
        except (ResultsError, ScenarioError) as err:
            assert_one_line(str(err), str(out))
            assert files_of(out) == before, f"case {case} ({what}): the refused folder changed"
            outcomes["refused"] += 1
        assert sentinel.read_text() == "not the run's" and sorted(p.name for p in out.parent.iterdir()) == \
            ["beside.txt", "run"]
    assert outcomes["refused"] > 0, outcomes


def test_resuming_a_sweep_with_a_mutated_state_is_refused_or_keeps_each_points_own_statistics(archive, tmp_path):
    path = tmp_path / "two.toml"
    path.write_text(f'scenario = "{archive}"\ntrials = 1\n[grid]\n"controller.gamma" = [0.5, 1.0]\n')
    sweep = load_sweep(path)
    points = plan(sweep, archive)
    finished = tmp_path / "finished"
    run_sweep(sweep, points, archive, out=finished, workers=0, echo=lambda line: None, plot=False)
    state = json.loads((finished / "sweep.json").read_text())
    rng = np.random.default_rng(SEED + 3)
    outcomes = {"refused": 0, "resumed": 0}
    for case in range(STATE_CASES):
        out = tmp_path / f"case_{case}" / "out"
        shutil.copytree(finished, out)
        edited, what = mutate_json(state, rng, paths_from=("points",))
        (out / "sweep.json").write_text(json.dumps(edited))
        before = files_of(out)
        label = f"case {case} ({what})"
        try:
            records = run_sweep(sweep, points, archive, out=out, workers=0, resume=True, echo=lambda line: None,
                                plot=False)
        except ResultsError as err:
            assert_one_line(str(err), str(out / "sweep.json"))
            assert files_of(out) == before, f"{label}: the refused folder changed"
            outcomes["refused"] += 1
            continue
        outcomes["resumed"] += 1
        for record, row in zip(records, read_table(out / "points.csv")):
            own = read_summary(out / record["point"])["trials"]
            assert record["trials"] == [{k: t[k] for k in record["trials"][0]} for t in own], label
            assert float(row["final_rms_deg"]) == pytest.approx(own[-1]["rms_all_deg"], rel=1e-9), label
    assert min(outcomes.values()) > 0, outcomes


def flag_encrypted(path, index):
    """Set the "encrypted" flag of entry `index` in the zip's central directory (zipfile writes none)."""
    with zipfile.ZipFile(path) as z:
        at = z.start_dir
    raw = bytearray(path.read_bytes())
    for _ in range(index):  # a central directory header: 46 bytes, then its name, extra field and comment
        name, extra, comment = struct.unpack_from("<HHH", raw, at + 28)
        at += 46 + name + extra + comment
    assert raw[at:at + 4] == b"PK\x01\x02"
    raw[at + 8] |= 0x1
    path.write_bytes(bytes(raw))


def test_zip_entries_naming_one_file_twice_or_encrypted_are_refused(archive, tmp_path):
    with zipfile.ZipFile(archive) as z:
        members = [(info, z.read(info)) for info in z.infolist()]
    rng = np.random.default_rng(SEED + 4)
    for case in range(12):
        info, data = members[rng.integers(len(members))]
        kind = case % 4
        name = info.filename
        twin = {0: f"./{name}", 1: name.upper() if name != name.upper() else name.lower(),
                2: name.replace("/", "//", 1) if "/" in name else f"./{name}", 3: None}[kind]
        path = tmp_path / f"case_{case}.ssp"
        with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as z:
            for i, d in members:
                z.writestr(i.filename, d)
            if twin:
                z.writestr(twin, data[::-1])
        if twin is None:
            flag_encrypted(path, [m[0].filename for m in members].index(name))
        with pytest.raises(ScenarioError) as err:
            load_scenario(path, tmp_path / f"work_{case}")
        assert_one_line(str(err.value), str(path))
        assert ("encrypted" if twin is None else "names the same file as") in str(err.value), str(err.value)
        assert unchanged_since_packed(path) is False
