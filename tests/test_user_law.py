"""A user's law in the Python-backed controller (`law = "package.module:Class"`): the example of docs/fmus.md runs
through the FMU and does what it says, its module trusted (tests/test_law_trust.py: untrusted, it is refused); what
cannot be used is refused with one line naming the law."""

import shutil
from pathlib import Path

import numpy as np
import pytest

from ilc_fmi.cli import main
from ilc_fmi.laws import law
from ilc_fmi.laws.user_law import LawError, load_law, next_tau_ilc
from ilc_fmi.run import results
from ilc_fmi.run.master import TrialFailed
from ilc_fmi.run.simulate import simulate

FMU_DOCS = Path(__file__).resolve().parents[1] / "docs" / "fmus.md"


def readme_example():
    """The Python block of the section on a user's law in docs/fmus.md."""
    text = FMU_DOCS.read_text()
    start = text.index("```python", text.index("### Your own law")) + len("```python")
    return text[start:text.index("```", start)]


@pytest.fixture
def laws(tmp_path, monkeypatch):
    """A folder on sys.path (where the in-process controller FMU imports from) holding `readme_law.py` and
    `bad_laws.py`."""
    (tmp_path / "readme_law.py").write_text(readme_example())
    (tmp_path / "bad_laws.py").write_text(
        "import numpy as np\n"
        "class NoArguments:\n    def __init__(self):\n        pass\n"
        "    def next_tau_ilc(self, trial):\n        return trial.tau_ilc\n"
        "class TwoTrials:\n    def __init__(self, gains, dt):\n        pass\n"
        "    def next_tau_ilc(self, trial, other):\n        return trial.tau_ilc\n"
        "class Flat:\n    def __init__(self, gains, dt):\n        pass\n"
        "    def next_tau_ilc(self, trial):\n        return trial.tau_ilc[:, 0]\n"
        "class NotFinite:\n    def __init__(self, gains, dt):\n        pass\n"
        "    def next_tau_ilc(self, trial):\n        return trial.tau_ilc + np.nan\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def finished_trial(samples=20):
    gains = law.Gains(Kp=np.full(7, 10.0), Kd=np.ones(7), gamma=0.5, tau_ilc_max=np.full(7, 5.0))
    zeros = np.zeros((samples, 7))
    trial = law.Trial(zeros, zeros, zeros, zeros, gains, 1e-3)
    for n in range(samples):
        trial.sample(n, np.full(7, 0.01 * n), np.zeros(7))
    return trial


def test_the_readme_law_runs_in_the_controller_fmu_and_learns_as_it_says(laws, make_short_archive, tmp_path):
    summary = simulate(make_short_archive(), out=tmp_path / "run", echo=lambda line: None, compact=True,
                       plots=False, overrides={"controller.law": "readme_law:Forgetting"}, trusted_laws=("readme_law",))
    assert len(summary["trials"]) == 3
    _, signals = results.read_signals(results.trial_file(tmp_path / "run", 1, compact=True))
    shift = law.DEFAULT_LEARNING_SHIFT
    expected = 0.99 * signals["tau_ilc"]
    expected[:-shift] += 1.0 * signals["tau_fb"][shift:]  # gamma = 1 in the short scenario
    # elementwise IEEE operations in the law's order: bit for bit on any CPU
    np.testing.assert_array_equal(np.load(results.memory_path(tmp_path / "run", 2)), expected)


@pytest.mark.parametrize("spec, message", [
    ("readme_law", "expected 'pd' or \"package.module:Class\""),
    (".readme_law:Forgetting", "(an absolute module name)"),
    ("no_such_module:Law", "cannot import no_such_module"),
    ("readme_law:Missing", "readme_law has no class Missing"),
    ("bad_laws:NoArguments", "NoArguments(gains, dt) cannot be called as documented"),
    ("bad_laws:TwoTrials", "TwoTrials.next_tau_ilc(self, trial) cannot be called as documented"),
])
def test_a_law_that_cannot_be_loaded_is_one_line_naming_it(laws, spec, message):
    with pytest.raises(LawError) as caught:
        load_law(spec, finished_trial().gains, 1e-3)
    text = str(caught.value)
    assert text.startswith(f"law = {spec!r}: ") and message in text and "\n" not in text


@pytest.mark.parametrize("name, message", [("Flat", "returned shape (20,), expected (20, 7)"),
                                           ("NotFinite", "returned nan at sample 0, joint 1")])
def test_a_result_of_the_wrong_shape_or_not_finite_is_refused(laws, name, message):
    trial = finished_trial()
    spec = f"bad_laws:{name}"
    with pytest.raises(LawError, match=message.replace("(", r"\(").replace(")", r"\)")):
        next_tau_ilc(spec, load_law(spec, trial.gains, trial.dt), trial)


def test_the_learned_torque_stays_within_the_rating(laws):
    trial = finished_trial()
    trial.tau_ilc = np.full((20, 7), 100.0)  # far beyond tau_ilc_max = 5
    found = next_tau_ilc("readme_law:Forgetting", load_law("readme_law:Forgetting", trial.gains, trial.dt), trial)
    assert np.all(found == 5.0)


def test_the_command_stops_with_one_line_for_a_missing_module(laws, make_short_archive, tmp_path, capsys):
    archive = shutil.copy(make_short_archive(), tmp_path)  # no source beside it: run as it is
    assert main(["simulate", str(archive), "--out", str(tmp_path / "run"), "--quiet",
                 "--set", "controller.law=no_such_module:Law", "--allow-law", "no_such_module"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "law = 'no_such_module:Law': cannot import no_such_module" in err[0], err


def test_the_native_controller_says_it_has_the_shipped_laws_only(laws, native_archives, tmp_path):
    with pytest.raises(TrialFailed, match="has the laws pd and norm-optimal only; a user.s law needs the"):
        simulate(native_archives["ideal"], out=tmp_path, trials=1, echo=lambda line: None, plots=False,
                 overrides={"controller.law": "readme_law:Forgetting"}, trusted_laws=("readme_law",))
