"""A scenario names only shipped laws; a user's own law runs only when its user trusts its module (--allow-law,
ILC_FMI_TRUSTED_LAWS), and a refused law is never imported."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from scenario_builds import SHORT_SOURCE

from ilc_fmi.scenario.law_trust import ENVIRONMENT, check_law, trusted_modules
from ilc_fmi.scenario.ssp import ScenarioError
from ilc_fmi.sweep import load_sweep, plan, run_sweep

ROOT = Path(__file__).resolve().parents[1]
# modules that do something when imported: print, open a browser, make a virtualenv, start IDLE, run tests
HOSTILE = ["this:X", "antigravity:X", "venv.__main__:X", "idlelib:X", "unittest.__main__:X"]
WATCHED = ("this", "antigravity", "venv", "venv.__main__", "idlelib", "unittest.__main__")

# main() in a fresh Python, then which of WATCHED it imported, as the last line of standard output
RUN_AND_REPORT = """
import json, sys
from ilc_fmi.cli import main
status = main(sys.argv[1:])
print(json.dumps(sorted(name for name in {watched!r} if name in sys.modules)))
sys.exit(status)
"""


def with_law(law):
    return SHORT_SOURCE.replace("gamma = 1.0\n", f"gamma = 1.0\nlaw = {json.dumps(law)}\n")


def run_cli(arguments, cwd, env=None):
    """(exit status, standard error lines, the WATCHED modules imported) of the command in a fresh Python."""
    environment = {key: value for key, value in os.environ.items() if key != ENVIRONMENT}
    environment.update({"PYTHONPATH": str(ROOT), **(env or {})})
    done = subprocess.run([sys.executable, "-c", RUN_AND_REPORT.format(watched=WATCHED), *arguments], cwd=cwd,
                          env=environment, capture_output=True, text=True, timeout=300)
    return done.returncode, done.stderr.strip().splitlines(), json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("law", HOSTILE)
def test_a_scenario_naming_a_module_to_import_is_refused_in_one_line_before_the_import(law, make_short_archive,
                                                                                        tmp_path):
    archive = make_short_archive(with_law(law), name="shared")
    status, err, imported = run_cli(["simulate", str(archive), "--out", str(tmp_path / "run"), "--quiet"], tmp_path)
    module = law.partition(":")[0]
    assert status == 1 and len(err) == 1, err
    assert err[0].startswith(f"ilc-fmi: error: {archive}: law = {law!r} is a user's law"), err
    assert f"--allow-law {module} or {ENVIRONMENT}={module}" in err[0], err
    assert imported == [], imported
    assert sorted(p.name for p in tmp_path.iterdir()) == [], "nothing written in the current folder"


def test_analyze_and_sweep_refuse_it_too(make_short_archive, tmp_path):
    (tmp_path / "in").mkdir()
    archive = shutil.copy(make_short_archive(with_law("venv.__main__:X"), name="shared"), tmp_path / "in")
    status, err, imported = run_cli(["analyze", str(archive), "--route", "measured", "--out", str(tmp_path)],
                                    tmp_path)
    assert status == 1 and len(err) == 1 and "law = 'venv.__main__:X' is a user's law" in err[0], err
    assert imported == [] and not (tmp_path / "pyvenv.cfg").exists()
    pd_archive = make_short_archive()
    sweep = tmp_path / "study.toml"
    sweep.write_text(f'scenario = "{pd_archive}"\ntrials = 1\n[set]\n"controller.law" = "this:X"\n'
                     '[grid]\n"controller.gamma" = [0.5, 1.0]\n')
    with pytest.raises(ScenarioError, match=rf"^{sweep}: point 0 on .*: law = 'this:X' is a user's law"):
        plan(load_sweep(sweep), pd_archive)


def write_mylab(folder):
    """A package `mylab` in `folder` with a law of the user's own, mylab.laws:Same, that says when it is made."""
    package = folder / "mylab"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "laws.py").write_text(
        "import sys\nclass Same:\n    def __init__(self, gains, dt):\n"
        "        print('mylab.laws loaded', file=sys.stderr)\n"
        "    def next_tau_ilc(self, trial):\n        return trial.tau_ilc\n")


def test_a_sweep_hands_its_trust_to_the_points_it_runs(make_short_archive, tmp_path, monkeypatch):
    monkeypatch.delenv(ENVIRONMENT, raising=False)
    write_mylab(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    archive = make_short_archive()
    path = tmp_path / "study.toml"
    path.write_text(f'scenario = "{archive}"\ntrials = 1\n[set]\n"controller.law" = "mylab.laws:Same"\n'
                    '[grid]\n"controller.gamma" = [0.5]\n')
    sweep = load_sweep(path)
    with pytest.raises(ScenarioError, match="is a user's law"):
        plan(sweep, archive)
    points = plan(sweep, archive, ("mylab",))
    records = run_sweep(sweep, points, archive, out=tmp_path / "trusted", workers=0, echo=lambda line: None,
                        plot=False, trusted_laws=("mylab",))
    assert [r["status"] for r in records] == ["done"] and "mylab.laws" in sys.modules, records
    # a point that reaches a worker without the sweep's trust is refused there too, before the import
    records = run_sweep(sweep, points, archive, out=tmp_path / "untrusted", workers=0, echo=lambda line: None,
                        plot=False)
    assert records[0]["status"] == "failed" and "law = 'mylab.laws:Same' is a user's law" in records[0]["message"]


def test_the_environment_opts_in_for_a_module_and_the_modules_below_it(make_short_archive, tmp_path):
    # a law of the user's own, in a package below the trusted name: it runs and says so on standard error
    write_mylab(tmp_path)
    archive = make_short_archive(with_law("mylab.laws:Same"), name="shared")
    command = ["simulate", str(archive), "--out", str(tmp_path / "run"), "--quiet", "--trials", "2"]
    environment = {"PYTHONPATH": f"{ROOT}{os.pathsep}{tmp_path}"}
    status, err, _ = run_cli(command, tmp_path, env=dict(environment, **{ENVIRONMENT: "other.pkg, mylab"}))
    assert status == 0 and "mylab.laws loaded" in err, err
    status, err, _ = run_cli([*command, "--allow-law", "mylab.laws"], tmp_path, env=environment)
    assert status == 0 and "mylab.laws loaded" in err, err
    status, err, _ = run_cli([*command, "--allow-law", "mylab.other"], tmp_path, env=environment)
    assert status == 1 and len(err) == 1 and "--allow-law mylab.laws" in err[0], err


@pytest.mark.parametrize("law", ["pd", "norm-optimal"])
def test_the_shipped_laws_need_no_opt_in(law, monkeypatch):
    monkeypatch.delenv(ENVIRONMENT, raising=False)
    check_law(law, "x.toml")


@pytest.mark.parametrize("law, trusted", [("mylab.laws:A", "mylab"), ("mylab.laws:A", "mylab.laws"),
                                          ("mylab:A", "mylab")])
def test_a_trusted_name_covers_its_module_and_those_below(law, trusted, monkeypatch):
    monkeypatch.delenv(ENVIRONMENT, raising=False)
    check_law(law, "x.toml", allowed=(trusted,))
    monkeypatch.setenv(ENVIRONMENT, f"other,{trusted}")
    check_law(law, "x.toml")


@pytest.mark.parametrize("law, trusted", [("mylabx.laws:A", "mylab"), ("mylab:A", "mylab.laws"),
                                          ("mylab.laws:A", "")])
def test_a_name_is_no_prefix_of_text(law, trusted, monkeypatch):
    monkeypatch.delenv(ENVIRONMENT, raising=False)
    with pytest.raises(ScenarioError, match="is a user's law"):
        check_law(law, "x.toml", allowed=(trusted,) if trusted else ())


@pytest.mark.parametrize("law", [".x:Y", "..x:Y", "x..y:Y", "x.:Y", "x:", "x", ":Y", "x:Y.Z", "x y:Z"])
def test_a_law_that_names_no_absolute_module_is_refused_naming_it(law, monkeypatch):
    monkeypatch.setenv(ENVIRONMENT, "x")
    with pytest.raises(ScenarioError) as caught:
        check_law(law, "mine.toml")
    assert str(caught.value).startswith(f"mine.toml: law = {law!r}: expected"), caught.value


def test_a_bad_trusted_name_is_refused(monkeypatch):
    monkeypatch.setenv(ENVIRONMENT, "good, .bad")
    with pytest.raises(ScenarioError, match=rf"^{ENVIRONMENT}: '.bad' is not a module name"):
        trusted_modules()
    monkeypatch.delenv(ENVIRONMENT)
    with pytest.raises(ScenarioError, match=r"^--allow-law 'a/b': not a module name"):
        trusted_modules(("a/b",))
