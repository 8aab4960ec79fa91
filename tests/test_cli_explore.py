"""Exploring from the command line: list scenarios, show one's parameters, run it with values set over it,
and output that tells the truth (trial counts, small numbers, divergence, Table III only where it belongs)."""

import io
import json
import re
import shutil

import numpy as np
import pytest
from fmpy.util import read_csv
from scenario_builds import SHORT_SOURCE

from ilc_fmi.cli import DIVERGED, main
from ilc_fmi.run import results
from ilc_fmi.run import simulate as simulate_module
from ilc_fmi.run.eta import duration_text
from ilc_fmi.run.report import convergence_table, number
from ilc_fmi.run.results import ResultsError
from ilc_fmi.run.simulate import Progress, divergence, simulate
from ilc_fmi.scenario.overrides import SET_BY_THE_MASTER, SETTABLE_TRIAL_SETTINGS


def quiet(*_):
    pass


def alone(archive, folder):
    """A copy of `archive` with no source beside it, so that the command runs it as it is."""
    folder.mkdir(exist_ok=True)
    return shutil.copy(archive, folder / archive.name)


def test_scenarios_lists_the_shipped_ones_and_the_local_sources(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.toml").write_text(SHORT_SOURCE.replace('name = "short"', 'name = "mine"\n'
                                                             'description = "My own. More text."'))
    (tmp_path / "pyproject.toml").write_text("[project]\nname = 'x'\n")  # not a scenario source
    assert main(["scenarios"]) == 0
    lines = capsys.readouterr().out.splitlines()
    names = [line.split()[0] for line in lines[1:]]
    assert {"ellipse", "nominal", "payload", "noisy", "mine"} <= set(names) and "pyproject" not in names
    assert any(line.split()[:3] == ["mine", "mine.toml", "My"] and line.endswith("My own") for line in lines)


def test_show_lists_every_parameter_with_value_unit_range_and_description(full_build, capsys):
    archive = full_build["archive"]["ellipse"]
    assert main(["show", str(alone(archive, archive.parent / "alone")), "--set", "controller.gamma=0.25"]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line for line in out.splitlines() if line.startswith("  plant.")
            or line.startswith("  controller.")}
    assert "*0.25  " in rows["controller.gamma"] and "[0, 10000]" in rows["controller.gamma"]
    assert rows["controller.Kp"].split("]")[0].split()[1:] == ["*[300,", "250,", "200,", "150,", "50,", "40,", "20"]
    assert "N.m/rad" in rows["controller.Kp"]  # a vector on one line
    assert "Proportional gain of joint i" in rows["controller.Kp"]
    assert "[1, 100000]" in rows["plant.n_substeps"]
    assert "trials.count = 6" in out and "trials.paper_table_iii = true" in out
    assert len(out.splitlines()) < 100
    # every parameter of both FMUs, none that the master sets for each trial, in the JSON as in the lines
    assert main(["show", str(archive), "--json"]) == 0
    described = json.loads(capsys.readouterr().out)
    shown = described["parameters"]
    # where a trial starts: the reference's first sample, and (ellipse starts settled) trial 0's q0, at rest
    from ilc_fmi.task.reference_file import read_reference

    reference = read_reference(full_build["reference"])
    assert described["start"]["q_d"] == reference.q_d[0].tolist()
    assert described["start"]["qd_d"] == reference.qd_d[0].tolist()
    settled = described["start"]["settled_q0"]
    assert len(settled) == 7 and max(abs(a - b) for a, b in zip(settled, reference.q_d[0])) < 0.1
    assert f"trial 0 starts settled, at rest on q0 [{settled[0]:.6g}, " in out
    assert set(shown) - {f"trials.{n}" for n in SETTABLE_TRIAL_SETTINGS} == set(rows)
    from fmpy import read_model_description

    for role, fmu in (("plant", full_build["plant"]), ("controller", full_build["controller"])):
        variables = {v.name: v for v in read_model_description(str(fmu)).modelVariables
                     if v.causality == "parameter"}
        flat = {}
        for name, row in shown.items():
            if name.startswith(role + "."):
                base = name.split(".", 1)[1]
                values = row["value"] if isinstance(row["value"], list) else [row["value"]]
                names = [f"{base}[{i}]" for i in range(1, len(values) + 1)] if isinstance(row["value"], list) \
                    else [base]
                flat.update(zip(names, values))
        assert set(flat) == set(variables) - SET_BY_THE_MASTER
    assert shown["controller.Kp"] == {"value": [300.0, 250.0, 200.0, 150.0, 50.0, 40.0, 20.0], "unit": "N.m/rad",
                                      "min": 0.0, "max": None, "description": "Proportional gain of joint i",
                                      "set": True}


def test_show_filters_by_glob_and_suggests_the_closest_name(full_build, capsys):
    archive = full_build["archive"]["ellipse"]
    archive = str(alone(archive, archive.parent / "alone"))
    assert main(["show", archive, "gamma*", "--json"]) == 0
    assert set(json.loads(capsys.readouterr().out)["parameters"]) == {"controller.gamma", "controller.gamma_weight"}
    assert main(["show", archive, "plant.payload_*"]) == 0
    names = [line.split()[0] for line in capsys.readouterr().out.splitlines() if line.startswith("  plant.")]
    assert names == ["plant.payload_mass", "plant.payload_x", "plant.payload_y", "plant.payload_z"]
    assert main(["show", archive, "gama"]) == 1
    assert capsys.readouterr().err == ("ilc-fmi: error: gama: no setting or parameter matches; did you mean "
                                       "controller.gamma?\n")
    assert main(["show", archive, "--set", "controller.gama=1"]) == 1
    assert capsys.readouterr().err.strip().endswith("has no parameter 'gama'; did you mean gamma?")


def test_set_gives_the_same_run_as_an_archive_with_those_values(make_short_archive, tmp_path):
    changed = SHORT_SOURCE.replace("gamma = 1.0", "gamma = 0.5").replace("platform_accel_rms = 0.1",
                                                                        "platform_accel_rms = 0.1\npayload_mass = 2.0")
    packed = simulate(make_short_archive(changed), out=tmp_path / "packed", trials=2, echo=quiet, plots=False)
    overridden = simulate(make_short_archive(), out=tmp_path / "set", trials=2, echo=quiet, plots=False,
                          overrides={"controller.gamma": "0.5", "plant.payload_mass": "2"})
    for k in (0, 1):
        assert results.trial_file(tmp_path / "packed", k).read_bytes() == results.trial_file(tmp_path / "set",
                                                                                             k).read_bytes()
    assert overridden["overrides"] == {"controller.gamma": 0.5, "plant.payload_mass": 2.0}
    assert overridden["parameters"]["controller"]["gamma"] == 0.5 == packed["parameters"]["controller"]["gamma"]
    assert overridden["parameters"]["plant"]["n_substeps"] == 4  # a default, recorded too
    assert overridden["trials"] == packed["trials"]


def test_set_vectors_and_trial_settings(make_short_archive, tmp_path):
    summary = simulate(make_short_archive(), out=tmp_path / "out", echo=quiet, plots=False,
                       overrides={"controller.Kd": "[70, 70, 50, 40, 15, 12, 8]", "trials.count": "1",
                                  "plant.seed": "9"})
    assert [t["trial"] for t in summary["trials"]] == [0]
    assert summary["parameters"]["controller"]["Kd[3]"] == 50.0 and summary["parameters"]["plant"]["seed"] == 9
    assert summary["settings"]["seed"] == 9


@pytest.mark.parametrize(("item", "message"), [
    ("controller.gamma", "expected NAME=VALUE"),
    ("gamma=1", "names start with plant., controller. or trials."),
    ("controller.gama=1", "ilc_controller.fmu has no parameter 'gama'"),
    ("controller.gamma=fast", "'fast' is not a valid Real"),
    ("controller.gamma=-1", "'gamma' = -1.0 is below its minimum 0"),
    ("controller.gamma=nan", "'gamma' = nan is not finite"),
    ("plant.n_substeps=2.5", "'2.5' is not a valid Integer"),
    ("controller.Kp=[1, 2]", "a vector needs [7 values]"),
    ("controller.memory_out=/tmp/x.npy", "'memory_out' is set by ilc-fmi for each trial"),
    ("trials.count=0", "count = 0 must be from 1"),
    ("trials.step_size=0.002", "trial settings are count, seed"),
])
def test_set_refuses_what_the_archive_would_refuse_in_one_line(make_short_archive, tmp_path, capsys,
                                                               item, message):
    archive = alone(make_short_archive(), tmp_path / "alone")
    assert main(["simulate", str(archive), "--out", str(tmp_path / "out"), "--set", item]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("ilc-fmi: error: --set ") and message in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "out" / "summary.json").exists()


def test_resume_compares_the_values_set_too(make_short_archive, tmp_path):
    archive = make_short_archive()
    simulate(archive, out=tmp_path / "out", trials=1, echo=quiet, plots=False, overrides={"controller.gamma": "0.5"})
    with pytest.raises(ResultsError, match=r"controller.gamma 0.5 -> 0.6"):
        simulate(archive, out=tmp_path / "out", trials=2, resume=True, echo=quiet, plots=False,
                 overrides={"controller.gamma": "0.6"})
    resumed = simulate(archive, out=tmp_path / "out", trials=2, resume=True, echo=quiet, plots=False,
                       overrides={"controller.gamma": "0.5"})
    assert [t["trial"] for t in resumed["trials"]] == [0, 1]


def test_a_variant_goes_to_a_folder_named_for_its_values_beside_the_baseline(make_short_archive, tmp_path,
                                                                              monkeypatch, capsys):
    archive = alone(make_short_archive(), tmp_path / "alone")
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", str(archive), "--trials", "1"]) == 0
    baseline = tmp_path / "results" / archive.stem
    before = (baseline / "summary.json").read_bytes()
    capsys.readouterr()
    assert main(["simulate", str(archive), "--trials", "1", "--set", "controller.gamma=0.8",
                 "--set", "controller.Kp[2]=500"]) == 0
    variant = tmp_path / "results" / f"{archive.stem}-Kp2=500.0-gamma=0.8"
    assert f"results go to {variant.relative_to(tmp_path)}" in capsys.readouterr().out
    assert results.read_summary(variant)["overrides"] == {"controller.gamma": 0.8, "controller.Kp[2]": 500.0}
    assert (baseline / "summary.json").read_bytes() == before
    # The same values in another order: the same folder; many values: a bounded name, told apart by a digest.
    assert simulate_module.default_results_folder(archive, {"controller.Kp[2]": 500.0, "controller.gamma": 0.8}) \
        == variant.relative_to(tmp_path)
    many = {f"controller.Kp[{i}]": 400.0 + i for i in range(1, 8)}
    name = simulate_module.variant_name(many)
    assert len(name) <= simulate_module.VARIANT_NAME_MAX and name.startswith("Kp1=401.0-Kp2=402.0-")
    assert name != simulate_module.variant_name({**many, "controller.Kp[7]": 0.0})


def test_simulate_takes_a_source_or_a_name_and_packs_it(full_build, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.toml").write_text(SHORT_SOURCE.replace('name = "short"', 'name = "mine"'))
    build_dir = str(full_build["reference"].parent)
    assert main(["simulate", "mine", "--trials", "1", "--build-dir", build_dir, "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and (tmp_path / "mine.ssp").is_file()
    assert results.read_summary(tmp_path / "results" / "mine")["scenario"] == "mine"
    assert main(["simulate", "mine.toml", "--trials", "1", "--build-dir", build_dir]) == 0
    out = capsys.readouterr().out
    assert "trial 0: max |e|" in out and "Table III" not in out  # not the paper's experiment
    assert main(["simulate", "nothing"]) == 1
    assert "nothing: no such scenario here or among the shipped ones (ellipse, " in capsys.readouterr().err


def test_table_iii_only_for_the_papers_experiment(full_build, tmp_path, capsys):
    archive = alone(full_build["archive"]["ellipse"], tmp_path / "alone")
    assert main(["simulate", str(archive), "--trials", "1", "--out", str(tmp_path / "out")]) == 0
    assert "Table III" in capsys.readouterr().out


def test_a_divergent_run_warns_and_can_fail(make_short_archive, tmp_path, monkeypatch, capsys):
    archive = alone(make_short_archive(), tmp_path / "alone")
    monkeypatch.setattr(simulate_module, "DIVERGENCE_BOUND_DEG", 1e-6)  # any error counts as runaway here
    assert main(["simulate", str(archive), "--trials", "1", "--out", str(tmp_path / "a")]) == 0
    assert "ilc-fmi: warning: trial 0: max |e|" in capsys.readouterr().err
    status = main(["simulate", str(archive), "--trials", "1", "--out", str(tmp_path / "b"), "--fail-on-divergence"])
    assert status == DIVERGED and "above 1e-06 deg" in results.read_summary(tmp_path / "b")["diverging"]


def test_log_level_and_verbose_choose_what_standard_error_tells(make_short_archive, tmp_path, monkeypatch, capsys):
    archive = alone(make_short_archive(), tmp_path / "alone")
    assert main(["show", str(archive), "gamma"]) == 0
    assert capsys.readouterr().err == ""
    assert main(["show", str(archive), "gamma", "-v"]) == 0
    assert capsys.readouterr().err == f"{archive}: {archive}, build folder {main_build_dir()}\n"
    monkeypatch.setattr(simulate_module, "DIVERGENCE_BOUND_DEG", 1e-6)  # any error counts as runaway here
    assert main(["simulate", str(archive), "--trials", "1", "--out", str(tmp_path / "a"), "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.startswith("ilc-fmi: warning: trial 0: max |e|")
    assert main(["simulate", str(archive), "--trials", "1", "--out", str(tmp_path / "b"), "--log-level", "error"]) == 0
    captured = capsys.readouterr()
    assert "trial 0: max |e|" in captured.out and captured.err == ""


def main_build_dir():
    from ilc_fmi.build import BUILD_DIR

    return BUILD_DIR


def test_divergence_is_two_rises_running_beyond_the_draws_spread_or_a_runaway():
    def trials(*rms, worst=1.0):
        return [{"trial": k, "rms_all_deg": r, "max_abs_error_deg": [worst, 0.0]} for k, r in enumerate(rms)]

    assert divergence(trials(5.0, 1.0, 0.5, 0.8)) is None  # one rise is noise
    assert divergence(trials(5.0, 0.5, 0.6, 0.7)) is None  # 1.4 times the lowest: what a noisy trial can do
    why = divergence(trials(5.0, 0.5, 0.6, 0.8))
    assert why.startswith("RMS error rose in 2 trials running, to 1.6 times its lowest (0.5 deg in trial 1): "
                          "0.5 -> 0.6 -> 0.8 deg (trials 1 to 3)"), why
    assert divergence(trials(0.5, 0.6, 0.75)) is not None  # rising from trial 0 on
    assert divergence(trials(1.0, worst=50.0)).startswith("trial 0: max |e| 50 deg is above 45 deg")


def test_progress_counts_trials_from_one_of_n_with_the_runs_time_left(make_short_archive, tmp_path):
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    screen = Terminal()
    simulate(make_short_archive(), out=tmp_path / "out", trials=2, echo=quiet, plots=False, progress=Progress(screen))
    drawn = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", screen.getvalue())  # without the terminal's colours and moves
    # the percentage is of the whole run: the second of two trials starts at half way; then the run's time left
    assert re.search(r"trial 0 \(1 of 2\) \S+ +([0-9]|[1-4][0-9]|50)% [0-9:-]+ left", drawn), drawn
    assert re.search(r"trial 1 \(2 of 2\) \S+ +([5-9][0-9]|100)% [0-9:-]+ left", drawn), drawn
    assert not re.search(r"trial 1 \(2 of 2\) \S+ +([0-9]|[1-4][0-9])% ", drawn), drawn
    assert duration_text(59.6) == "1 min 00 s" and duration_text(3725) == "1 h 02 min" and duration_text(4) == "4 s"
    silent, not_a_terminal = Terminal(), io.StringIO()
    simulate(make_short_archive(), out=tmp_path / "q", trials=1, echo=quiet, plots=False,
             progress=Progress(silent, quiet=True))
    simulate(make_short_archive(), out=tmp_path / "p", trials=1, echo=quiet, plots=False,
             progress=Progress(not_a_terminal))
    assert silent.getvalue() == "" and not_a_terminal.getvalue() == ""


def test_small_numbers_are_shown_in_scientific_notation():
    assert number(0.00042, 9) == "  4.2e-04" and number(1.5, 9) == "    1.500" and number(0.0) == "0.000"
    table = convergence_table({"trials": [{"trial": 0, "max_abs_error_deg": [1e-5] * 7,
                                           "rms_error_deg": [2e-6] * 7, "rms_all_deg": 2e-6}]})
    assert "1.0e-05" in table and "2.00e-06" in table and "0.000 " not in table


def test_version(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.startswith("ilc-fmi ")


def test_the_interrupt_hint_is_the_command_to_run(make_short_archive, tmp_path, monkeypatch, capsys):
    archive = alone(make_short_archive(), tmp_path / "alone")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(simulate_module, "simulate", interrupted)
    assert main(["simulate", str(archive), "--out", str(tmp_path / "out")]) == 130
    assert f"`ilc-fmi simulate {archive} --out {tmp_path / 'out'} --resume` continues" in capsys.readouterr().err


def test_rms_over_all_joints_is_in_the_summary(make_short_archive, tmp_path):
    summary = simulate(make_short_archive(), out=tmp_path / "out", trials=1, echo=quiet, plots=False)
    entry = summary["trials"][0]
    assert entry["rms_all_deg"] == pytest.approx(np.sqrt(np.mean(np.square(entry["rms_error_deg"]))), rel=1e-12)


def test_the_default_npz_holds_the_csvs_numbers_in_less_than_half_the_space(make_short_archive, tmp_path):
    archive = make_short_archive()
    plain = simulate(archive, out=tmp_path / "csv", trials=2, echo=quiet, plots=False, compact=False)
    default = simulate(archive, out=tmp_path / "npz", trials=2, echo=quiet, plots=False)
    assert default["trials"] == plain["trials"]
    with np.load(tmp_path / "npz" / "reference.npz") as reference:  # plain numpy reads them
        q_d = reference["q_d"]
    for k in (0, 1):
        _, from_csv = results.read_signals(results.trial_file(tmp_path / "csv", k, compact=False))
        _, from_npz = results.read_signals(results.trial_file(tmp_path / "npz", k))
        with np.load(results.trial_file(tmp_path / "npz", k)) as arrays:
            assert sorted(arrays.files) == sorted(("time",) + results.MEASURED)
            np.testing.assert_array_equal(from_npz["e"], q_d - arrays["q"])
        for name, values in from_csv.items():
            np.testing.assert_allclose(from_npz[name], values, rtol=1e-11, atol=1e-15)  # CSV keeps 12 digits
    table = read_csv(str(results.trial_file(tmp_path / "csv", 1, compact=False)))  # as fmpy reads it
    assert {"time", "q_d[2]", "q[2]", "e[2]", "tau_ilc[7]"} <= set(table.dtype.names)
    np.testing.assert_allclose(table["e[2]"], table["q_d[2]"] - table["q[2]"], atol=1e-9)
    csv_bytes = sum(results.trial_file(tmp_path / "csv", k, compact=False).stat().st_size for k in (0, 1))
    npz_bytes = sum(results.trial_file(tmp_path / "npz", k).stat().st_size for k in (0, 1))
    assert npz_bytes < 0.5 * csv_bytes, (npz_bytes, csv_bytes)
    with pytest.raises(ResultsError, match="resume it with --csv"):
        simulate(archive, out=tmp_path / "csv", trials=3, resume=True, echo=quiet, plots=False)
    with pytest.raises(ResultsError, match="resume it without --csv"):
        simulate(archive, out=tmp_path / "npz", trials=3, resume=True, echo=quiet, plots=False, compact=False)
    resumed = simulate(archive, out=tmp_path / "npz", trials=3, resume=True, echo=quiet, plots=False)
    assert [t["trial"] for t in resumed["trials"]] == [0, 1, 2]
    with pytest.raises(ResultsError, match="its q_d is in reference.npz"):
        results.parse_signals(results.trial_file(tmp_path / "npz", 0).read_bytes(), "trial_000.npz")


def test_summary_only_keeps_the_numbers_and_the_memories_and_resumes(make_short_archive, tmp_path, monkeypatch):
    archive = alone(make_short_archive(), tmp_path / "alone")
    full = simulate(archive, out=tmp_path / "full", trials=2, echo=quiet)
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", str(archive), "--trials", "2", "--out", "lean", "--summary-only", "--quiet"]) == 0
    lean = results.read_summary(tmp_path / "lean")
    assert lean["trials"] == full["trials"] and lean["signals"] is False
    kept = sorted(p.name for p in (tmp_path / "lean").iterdir())
    assert kept == [".ilc-fmi-run.json", "summary.json", "tau_ilc_001.npy", "tau_ilc_002.npy"]
    for name in ("tau_ilc_001.npy", "tau_ilc_002.npy"):
        assert (tmp_path / "lean" / name).read_bytes() == (tmp_path / "full" / name).read_bytes()
    full_bytes = sum(p.stat().st_size for p in (tmp_path / "full").iterdir())
    lean_bytes = sum(p.stat().st_size for p in (tmp_path / "lean").iterdir())
    assert lean_bytes < 0.3 * full_bytes, (lean_bytes, full_bytes)
    with pytest.raises(ResultsError, match="resume it with --summary-only"):
        simulate(archive, out=tmp_path / "lean", trials=3, resume=True, echo=quiet)
    resumed = simulate(archive, out=tmp_path / "lean", trials=3, resume=True, echo=quiet, signals=False)
    assert [t["trial"] for t in resumed["trials"]] == [0, 1, 2]
    assert resumed["trials"][:2] == full["trials"]


def test_the_docs_list_every_scenario_key():
    from dataclasses import fields

    from ilc_fmi.locations import CHECKOUT
    from ilc_fmi.scenario.scenario import TrialSettings
    from ilc_fmi.scenario.scenario_source import SECTIONS

    if CHECKOUT is None:
        pytest.skip("the docs are in the checkout")
    table = (CHECKOUT / "docs" / "scenarios.md").read_text().split("## Scenario sources", 1)[1].split("\n## ", 1)[0]
    keys = [f"`{k}`" for k in SECTIONS if k in ("name", "description")]
    keys += [f"`[trials] {f.name}`" for f in fields(TrialSettings)]
    keys += ["`[plant] inertial_set`", "`[plant] initial_offset_deg`", "`[plant] initial_velocity_offset_deg_s`",
             "`[controller] nominal_set`", "`[controller] implementation`", "`[plant] NAME = value`",
             "`[controller] NAME = value`"]
    assert [k for k in keys if k not in table] == []


def test_listings_wrap_a_long_cell_in_its_column_on_a_terminal_and_keep_rows_whole_elsewhere(monkeypatch):
    import os

    from ilc_fmi.text.console_table import table_text

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    rows = [("short", "tau[n + 1] :x:"), ("long", " ".join(["word"] * 30))]
    piped = table_text(("name", "text"), rows, io.StringIO()).splitlines()
    assert piped == ["name   text", "short  tau[n + 1] :x:", "long   " + " ".join(["word"] * 30)]  # text as given
    assert table_text(None, rows, io.StringIO(), indent=2).splitlines()[0] == "  short  tau[n + 1] :x:"
    monkeypatch.setattr("shutil.get_terminal_size", lambda *_: os.terminal_size((40, 24)))
    shown = table_text(("name", "text"), rows, Terminal()).splitlines()
    assert len(shown) > 3 and max(map(len, shown)) <= 40
    assert all(line.startswith("       word") for line in shown[3:])  # continued under its own column
    assert " ".join(" ".join(line[7:] for line in shown[2:]).split()) == rows[1][1]


def test_a_sweeps_bar_counts_its_points_on_a_terminal_only():
    from ilc_fmi.run.progress import PointsProgress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    screen, piped = Terminal(), io.StringIO()
    for stream in (screen, piped):
        with PointsProgress(3, stream) as bar:
            bar.done(1)
            if bar.bar is not None:
                bar.bar.refresh()  # draw it now, not at rich's next tick
            bar.done(2)
    drawn = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", screen.getvalue())
    assert re.search(r"points \S+ 1/3 [0-9:-]+ left", drawn) and "2/3" in drawn, drawn
    assert piped.getvalue() == ""
