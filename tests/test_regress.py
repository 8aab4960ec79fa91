"""`ilc-fmi regress`: every committed case passes, and broken results fail with a report that says why."""

import dataclasses
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cpu_dispatch import baseline_environment, baseline_only
from fmpy import extract
from fmpy.build import build_platform_binary

from ilc_fmi import regress
from ilc_fmi.cli import main
from ilc_fmi.regress.cases import Tolerance
from ilc_fmi.regress.compare import compare, parse_csv, read_reference, to_csv
from ilc_fmi.regress.run import run_case

CASES = regress.find_cases()
PLANT_CASES = [c for c in CASES if c.stem.startswith("plant_")]
CLOSED_ELLIPSE = regress.load_case(next(c for c in CASES if c.stem == "closed_ellipse"))


@pytest.fixture(scope="session")
def regression_artifacts(full_build):
    return regress.Artifacts(full_build["plant"].parent, plant=full_build["plant"],
                             controller=full_build["controller"], archives=full_build["archive"])


@pytest.mark.parametrize("case", CASES, ids=[c.stem for c in CASES])
def test_committed_case_passes(fmu_regression, case):
    assert fmu_regression(case).compared > 0


# The committed cases again, in a process whose numpy runs its baseline SIMD paths and BLAS kernel: what
# another CPU of this architecture rounds differently must stay inside every tolerance (tests/cpu_dispatch.py).
DISPATCH_RUN = """
import json, sys
from ilc_fmi import regress
paths = json.loads(sys.argv[1])
artifacts = regress.Artifacts(paths["build"], plant=paths["plant"], controller=paths["controller"],
                              archives=paths["archives"])
for case in regress.find_cases():
    outcome = regress.check_case(case, artifacts)
    print(("PASS " if outcome.passed else "FAIL ") + outcome.report().splitlines()[0])
"""


def test_committed_cases_pass_on_numpy_baseline_paths(regression_artifacts, tmp_path):
    if not baseline_only():
        pytest.skip("this CPU runs no numpy dispatch target beyond the baseline")
    paths = {"build": str(tmp_path), "plant": str(regression_artifacts.plant()),
             "controller": str(regression_artifacts.controller()),
             "archives": {name: str(regression_artifacts.archive(name)) for name in ("nominal", "ellipse")}}
    completed = subprocess.run([sys.executable, "-c", DISPATCH_RUN, json.dumps(paths)], capture_output=True,
                               text=True, env=baseline_environment(), timeout=900)
    assert completed.returncode == 0, completed.stderr
    lines = completed.stdout.splitlines()
    assert len(lines) == len(CASES) and all(line.startswith("PASS") for line in lines), completed.stdout


@pytest.fixture(scope="module")
def perturbed_closed_ellipse(regression_artifacts, tmp_path_factory):
    """closed_ellipse run with Kp[2] changed by 1e-12 relative: rounding-sized, as another CPU's last bits."""
    case = dataclasses.replace(CLOSED_ELLIPSE, overrides=dict(CLOSED_ELLIPSE.overrides,
                                                              **{"controller.Kp[2]": "250.00000000025"}))
    run = run_case(case, regression_artifacts, tmp_path_factory.mktemp("perturbed"))
    return case, {name: run.signals[name][::case.decimate] for name in run.signals}, run.time[::case.decimate]


def test_closed_loop_case_holds_under_a_rounding_sized_change(perturbed_closed_ellipse):
    # With the encoder's quantisation this change moves q by 3.8e-3 rad (regression/cases/closed_ellipse.toml).
    case, result, time = perturbed_closed_ellipse
    ref_time, reference = read_reference(case.reference_path)
    outcome = compare(time, {name: result[name] for name in reference}, ref_time, reference, case.tolerance_for)
    assert outcome.passed, [f.message for f in outcome.findings]


def test_closed_loop_case_fails_on_a_perturbed_reference(perturbed_closed_ellipse):
    case, result, time = perturbed_closed_ellipse
    ref_time, reference = read_reference(case.reference_path)
    reference["q[4]"] = reference["q[4]"].copy()
    reference["q[4]"][500:520] += 1e-8  # ten times the tolerance, for 0.2 s of trial 1
    outcome = compare(time, {name: result[name] for name in reference}, ref_time, reference, case.tolerance_for)
    assert [f.signal for f in outcome.findings] == ["q[4]"]
    assert 500 <= int(np.argmin(np.abs(ref_time - outcome.findings[0].time))) < 520


def test_closed_loop_case_fails_on_a_one_percent_gain_change(regression_artifacts):
    gamma = {"controller.gamma": "0.404"}  # the scenario's 0.4
    case = dataclasses.replace(CLOSED_ELLIPSE, overrides=dict(CLOSED_ELLIPSE.overrides, **gamma))
    outcome = regress.check_case(case, regression_artifacts)
    assert not outcome.passed
    assert {f.signal.split("[")[0] for f in outcome.findings} == {"q", "tau"}


def test_references_are_compact():
    sizes = [c.parent.parent.joinpath("references", f"{c.stem}.csv").stat().st_size for c in CASES]
    assert sum(sizes) < 1_000_000


def test_plant_cases_pass_on_the_fmu_rebuilt_from_its_sources(regression_artifacts, tmp_path):
    unzipped = Path(extract(str(regression_artifacts.plant()), str(tmp_path / "unzipped")))
    shutil.rmtree(unzipped / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(unzipped, build_dir=tmp_path / "cmake")
    rebuilt = regress.Artifacts(tmp_path, plant=unzipped)
    for case in PLANT_CASES:
        outcome = regress.check_case(case, rebuilt)
        assert outcome.passed, outcome.report()


@pytest.fixture
def plant_case(tmp_path):
    """A copy of the CS plant case and its reference, to break."""
    source = CASES[0].parent / "plant_cs_torques.toml"
    (tmp_path / "cases").mkdir()
    (tmp_path / "references").mkdir()
    shutil.copy(source, tmp_path / "cases" / source.name)
    shutil.copy(source.parent.parent / "references" / "plant_cs_torques.csv", tmp_path / "references")
    return regress.load_case(tmp_path / "cases" / source.name)


def _edit_reference(case, edit):
    time, signals = parse_csv(case.reference_path.read_text(), case.reference_path)
    time, signals = edit(time, dict(signals))
    case.reference_path.write_text(to_csv(time, signals))


def _shift(name, amount, rows=slice(60, 80)):
    def edit(time, signals):
        signals[name] = signals[name].copy()
        signals[name][rows] += amount(signals[name][rows])
        return time, signals

    return edit


def test_perturbed_reference_fails_with_a_report_naming_the_signal(plant_case, regression_artifacts, tmp_path):
    # 10 times the tolerance on q[3] between 0.6 and 0.8 s
    _edit_reference(plant_case, _shift("q[3]", lambda q: 10 * np.maximum(1e-9, 1e-9 * np.abs(q))))
    outcome = regress.check_case(plant_case, regression_artifacts, report_dir=tmp_path / "report")
    assert not outcome.passed
    [finding] = outcome.findings
    assert finding.signal == "q[3]" and 0.6 <= finding.time <= 0.79
    assert finding.tolerance == pytest.approx(1e-9) and abs(finding.deviation) > 5 * finding.tolerance
    text = outcome.report()
    assert "FAIL plant_cs_torques" in text and "q[3]: 20 of 151 samples outside" in text
    assert "worst at t = 0.7" in text and "tolerance" in text and "deviation" in text
    assert outcome.plot.is_file() and outcome.plot.stat().st_size > 10_000


def test_perturbation_inside_the_tolerance_passes(plant_case, regression_artifacts):
    _edit_reference(plant_case, _shift("q[3]", lambda q: 0.5 * np.maximum(1e-9, 1e-9 * np.abs(q))))
    outcome = regress.check_case(plant_case, regression_artifacts)
    assert outcome.passed, outcome.report()
    assert 0.3 < outcome.comparison.worst[1] < 0.7 and outcome.comparison.worst[0] == "q[3]"


def test_time_tolerance_widens_the_tube(plant_case, regression_artifacts):
    """A reference delayed by one output sample: the tube widened by that much in time takes every sample
    of the result but the last, whose value the delayed reference no longer holds."""
    _edit_reference(plant_case, lambda time, signals: (time, {n: np.r_[v[0], v[:-1]] for n, v in signals.items()}))
    assert len(regress.check_case(plant_case, regression_artifacts).findings) == 14
    wide = Tolerance(abs=1e-9, rel=1e-9, time=0.0101)
    outcome = regress.check_case(dataclasses.replace(plant_case, tolerance=wide, tolerance_overrides={}),
                                 regression_artifacts)
    assert len(outcome.findings) == 14
    assert all(f.time == 1.5 and "1 of 151 samples" in f.message for f in outcome.findings), outcome.report()


def test_missing_signal_and_different_time_grid_fail_clearly(plant_case, regression_artifacts):
    _edit_reference(plant_case, lambda time, signals: (time, {n: v for n, v in signals.items() if n != "qd[7]"}))
    outcome = regress.check_case(plant_case, regression_artifacts)
    assert [f.signal for f in outcome.findings] == ["qd[7]"]
    assert "qd[7]: not in the reference" in outcome.report()

    _edit_reference(plant_case, lambda time, signals: (time[::2], {n: v[::2] for n, v in signals.items()}))
    outcome = regress.check_case(plant_case, regression_artifacts)
    assert "different time grid: the result has 151 samples" in outcome.report()

    plant_case.reference_path.unlink()
    outcome = regress.check_case(plant_case, regression_artifacts)
    assert not outcome.passed and "--update" in outcome.report()


def test_nan_in_a_result_fails_clearly(plant_case, regression_artifacts):
    broken = dataclasses.replace(plant_case, start_values=dict(plant_case.start_values, **{"damping[1]": np.nan}))
    outcome = regress.check_case(broken, regression_artifacts)
    assert not outcome.passed
    assert "not finite" in outcome.report() or "the run stopped" in outcome.report()


def test_compare_reports_nan_missing_and_worst_sample():
    time = np.arange(5) * 0.1
    reference = {"a": np.array([0.0, 1.0, 2.0, 3.0, 4.0]), "b": np.ones(5)}
    result = {"a": np.array([0.0, 1.0, 2.5, 3.0, np.nan]), "c": np.ones(5)}
    findings = {f.signal: f for f in compare(time, result, time, reference, lambda _: Tolerance(abs=0.1)).findings}
    assert set(findings) == {"a", "b", "c"}
    assert "1 of 5 samples are not finite" in findings["a"].message and findings["a"].time == pytest.approx(0.4)
    assert "missing from the result" in findings["b"].message and "not in the reference" in findings["c"].message
    result = {"a": np.array([0.0, 1.05, 2.5, 3.2, 4.0]), "b": np.ones(5)}
    [worst] = compare(time, result, time, reference, lambda _: Tolerance(abs=0.1, rel=0.05)).findings
    assert (worst.time, worst.deviation, worst.tolerance) == pytest.approx((0.2, 0.5, 0.1))
    assert "2 of 5 samples outside" in worst.message


def test_update_rewrites_the_reference_and_says_what_changed(plant_case, regression_artifacts):
    assert "unchanged" in regress.update_case(plant_case, regression_artifacts)
    original = plant_case.reference_path.read_text()
    _edit_reference(plant_case, _shift("qd[2]", lambda qd: 1e-3 + 0 * qd))
    message = regress.update_case(plant_case, regression_artifacts)
    assert "updated" in message and "1 of 14 signals changed, the most qd[2] by -1.000e-03" in message
    assert plant_case.reference_path.read_text() == original
    plant_case.reference_path.unlink()
    assert "new reference (151 samples, 14 signals" in regress.update_case(plant_case, regression_artifacts)
    assert plant_case.reference_path.read_text() == original


def test_update_writes_through_no_link(plant_case, regression_artifacts, tmp_path):
    """The reference is written to a fresh temporary file beside it, not to a fixed `.tmp` name that a link
    may hold, and a link in the reference's place is refused, not written through."""
    victim = tmp_path / "victim.txt"
    victim.write_text("the user's own")
    path = plant_case.reference_path
    path.with_name(path.name + ".tmp").symlink_to(victim)  # where the reference used to be written first
    _edit_reference(plant_case, _shift("qd[2]", lambda qd: 1e-3 + 0 * qd))
    assert "updated" in regress.update_case(plant_case, regression_artifacts)
    assert victim.read_text() == "the user's own"
    path.unlink()
    path.symlink_to(victim)
    with pytest.raises(OSError, match="is a symbolic link, not a regular file: not replaced"):
        regress.update_case(plant_case, regression_artifacts)
    assert victim.read_text() == "the user's own" and path.is_symlink()


def test_fixture_fails_the_test_with_the_report(plant_case, fmu_regression):
    _edit_reference(plant_case, _shift("qd[5]", lambda qd: 1.0 + 0 * qd))
    with pytest.raises(pytest.fail.Exception, match=r"qd\[5\]: 20 of 151 samples outside"):
        fmu_regression(plant_case.path)


def test_command_exit_status(plant_case, regression_artifacts, tmp_path, capsys):
    build = ["--build-dir", str(regression_artifacts.build_dir), "--report", str(tmp_path / "report")]
    assert main(["regress", str(plant_case.path), *build]) == 0
    assert "1 of 1 cases passed" in capsys.readouterr().out

    _edit_reference(plant_case, _shift("q[1]", lambda q: 1e-3 + 0 * q))
    assert main(["regress", str(plant_case.path), *build]) == 1
    out = capsys.readouterr().out
    assert "FAIL plant_cs_torques" in out and "q[1]:" in out
    assert (tmp_path / "report" / "plant_cs_torques.png").is_file()

    assert main(["regress", "--update", str(plant_case.path), *build]) == 0
    assert "the most q[1] by -1.000e-03" in capsys.readouterr().out


def test_the_report_folder_follows_the_results_folders_rule(plant_case, regression_artifacts, tmp_path, capsys):
    """A failing case's plot never replaces a user's own file nor goes through a link; the next run removes
    the plots of the run before (passing: nothing is written, the folder is not even made)."""
    report = tmp_path / "report"
    build = ["--build-dir", str(regression_artifacts.build_dir), "--report", str(report)]
    assert main(["regress", str(plant_case.path), *build]) == 0
    assert not report.exists()
    _edit_reference(plant_case, _shift("q[1]", lambda q: 1e-3 + 0 * q))
    report.mkdir()
    (report / "plant_cs_torques.png").write_text("the user's own")
    assert main(["regress", str(plant_case.path), *build]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "plant_cs_torques.png" in err and "Traceback" not in err
    assert (report / "plant_cs_torques.png").read_text() == "the user's own"
    (report / "plant_cs_torques.png").unlink()
    precious = tmp_path / "precious.txt"
    precious.write_text("keep")
    (report / "plant_cs_torques.png").symlink_to(precious)
    assert main(["regress", str(plant_case.path), *build]) == 2
    assert precious.read_text() == "keep"
    capsys.readouterr()
    (report / "plant_cs_torques.png").unlink()
    assert main(["regress", str(plant_case.path), *build]) == 1
    assert (report / "plant_cs_torques.png").stat().st_size > 10_000
    stale = report / "other_case.png"  # as a previous run of another case would have left it, in the manifest
    manifest = json.loads((report / ".ilc-fmi-run.json").read_text())
    manifest["files"].append(stale.name)
    (report / ".ilc-fmi-run.json").write_text(json.dumps(manifest))
    stale.write_bytes(b"png")
    (report / "notes.txt").write_text("mine")
    assert main(["regress", str(plant_case.path), *build]) == 1
    assert not stale.exists() and (report / "notes.txt").read_text() == "mine"
    capsys.readouterr()


def test_a_case_file_whose_name_cannot_name_a_plot_is_refused(tmp_path, capsys):
    path = tmp_path / "cases" / "a b;c.toml"
    path.parent.mkdir()
    path.write_text('kind = "plant_cs"\nsignals = ["q"]\nstop_time = 0.01\n')
    assert main(["regress", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "a case file's name" in err


@pytest.mark.parametrize("text, message", [
    (None, "no such case file"),
    ("kind = \n", "not valid TOML"),
    ("kind = \"plant_xx\"\nsignals = [\"q\"]\n", "kind = 'plant_xx' is not one of"),
    ("kind = \"plant_cs\"\nsignals = [\"q\", \"torque\"]\nstop_time = 0.01\n", "'torque' is not an output"),
    ("kind = \"plant_cs\"\nsignals = [\"q\"]\nstop_time = 0.01\n[inputs.\"q[1]\"]\nconstant = 1\n",
     "'q[1]' is not a Real input"),
    ("kind = \"plant_cs\"\nsignals = [\"q\"]\nstop_time = 0.01\nsolver_tolerance = 1e-8\n", "unknown key(s)"),
    ("kind = \"closed_loop\"\nsignals = [\"q\"]\nscenario = \"nowhere\"\n", "scenario 'nowhere'"),
])
def test_bad_input_is_one_line_and_exit_status_2(tmp_path, regression_artifacts, capsys, text, message):
    path = tmp_path / "cases" / "bad.toml"
    if text is not None:
        path.parent.mkdir()
        path.write_text(text)
    assert main(["regress", str(path), "--build-dir", str(regression_artifacts.build_dir)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err
