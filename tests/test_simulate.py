"""Whole runs of the scenarios through the fmpy master: learning, results, resume, reproducibility."""

import json

import numpy as np
import pytest

from ilc_fmi.run import results
from ilc_fmi.run.simulate import simulate


class Interrupt:
    """A progress callback that raises KeyboardInterrupt half-way through one trial."""

    def __init__(self, trial):
        self.trial = trial
        self.count = 0

    def trial_progress(self, label, left=0):
        index = self.count
        self.count += 1

        def update(fraction):
            if index == self.trial and fraction > 0.5:
                raise KeyboardInterrupt

        return update


class Quiet:
    def trial(self, label, left=0):
        return lambda fraction: None


# A default `ellipse` run (6 trials and the floor, of 9665 samples each) is to stay within 20 MB, a laptop's
# share: its figures, summary and manifest 1.4 MB, and 275 bytes per sample and trial for the signals, the
# memories and the reference (CSV takes about 800).
FIGURES_BYTES = 1.3e6
BYTES_PER_SAMPLE_AND_TRIAL = (20e6 - FIGURES_BYTES - 0.1e6) / (7 * 9665)


def run(archive, out, plots=False, **kwargs):
    """The run's summary and printed text; its figures only with `plots` (they took most of a short run's time)."""
    lines = []
    summary = simulate(archive, out=out, echo=lines.append, progress=kwargs.pop("progress", Quiet()), plots=plots,
                       **kwargs)
    return summary, "\n".join(lines)


def test_ellipse_starts_near_case_i_and_learns_towards_case_ii(full_build, tmp_path):
    summary, text = run(full_build["archive"]["ellipse"], tmp_path, trials=4, plots=True)
    trials = summary["trials"]
    avg_1, max_1 = trials[0]["mean_abs_error_deg"], trials[0]["max_abs_error_deg"]
    avg_2, max_2 = trials[3]["mean_abs_error_deg"], trials[3]["max_abs_error_deg"]
    # Trial 0 (Case I): joint 2 within 30 % of the paper's avg 3.57 and max 5.78 deg, joint 4's avg of 2.05 too,
    # and joint 2 never on the reference (the settled start under a gravity mismatch; the paper's min 1.45 deg).
    assert abs(avg_1[1] / 3.57 - 1) < 0.3 and abs(max_1[1] / 5.78 - 1) < 0.3 and abs(avg_1[3] / 2.05 - 1) < 0.3
    assert trials[0]["min_abs_error_deg"][1] > 1.0
    # Trial 3 (Case II): below the paper's 1.09 and 1.53 deg on joints 2 and 4, but held off zero by what
    # differs from trial to trial.
    assert 1.09 / 3 < max_2[1] <= 1.09 and 1.53 / 3 < max_2[3] <= 1.53
    assert min(avg_2) > 0.02
    rms = [t["rms_all_deg"] for t in trials]
    assert all(b < a for a, b in zip(rms, rms[1:]))
    assert "Table III" in text and "Case II" in text and "floor" in text

    # summary.json as documented; the trials' .npz read with numpy; the memories are (N, 7).
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["scenario"] == "ellipse" and [t["trial"] for t in on_disk["trials"]] == [0, 1, 2, 3]
    for key in ("max_abs_error_deg", "mean_abs_error_deg", "rms_error_deg"):
        assert len(on_disk["trials"][0][key]) == 7
    with np.load(tmp_path / "trial_003.npz") as signals, np.load(tmp_path / "reference.npz") as reference:
        assert signals["q"].shape == reference["q_d"].shape == (9665, 7) and signals["time"].shape == (9665,)
        assert {"qd", "tau", "tau_id", "tau_fb", "tau_ilc"} <= set(signals.files)
    assert np.load(tmp_path / "tau_ilc_004.npy").shape == (9665, 7)
    for png in ("tracking.png", "error.png", "convergence.png", "tool_path.png"):
        assert (tmp_path / png).stat().st_size > 10_000
    # what a default run of all 6 trials and the floor would take, from what these 4 and the floor took
    data = sum(f.stat().st_size for f in tmp_path.iterdir() if f.suffix in (".npz", ".npy"))
    assert data / (9665 * 5) <= BYTES_PER_SAMPLE_AND_TRIAL
    assert sum(f.stat().st_size for f in tmp_path.glob("*.png")) <= FIGURES_BYTES


def test_nominal_has_little_to_learn_and_learns_it(full_build, tmp_path):
    summary, _ = run(full_build["archive"]["nominal"], tmp_path, trials=2)
    first, second = (max(t["max_abs_error_deg"]) for t in summary["trials"])
    assert first < 0.5  # a perfect model leaves only the sampled loop's own error
    assert second < first / 3


def test_controller_sees_the_plant_at_the_same_communication_point(make_short_archive, controller_reference,
                                                                   tmp_path):
    """Row n: the controller's tau_fb is computed from the plant's q(t_n), qd(t_n) (the coupling order)."""
    from ilc_fmi.task.reference_file import read_reference

    run(make_short_archive(), tmp_path, trials=1)
    _, s = results.read_signals(results.trial_file(tmp_path, 0))
    reference = read_reference(controller_reference)
    kp = np.array([300, 250, 200, 150, 50, 40, 20.0])
    kd = np.array([78, 80, 58, 50, 16, 14, 10.0])
    expected = kp * (reference.q_d - s["q"]) + kd * (reference.qd_d - s["qd"])
    np.testing.assert_allclose(s["tau_fb"], expected, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(s["tau"], s["tau_ilc"] + s["tau_id"] + s["tau_fb"], rtol=1e-11, atol=1e-9)
    assert np.abs(s["tau_fb"]).max() > 1.0  # the mismatch makes the feedback work


def test_same_scenario_same_numbers_and_resume_equals_uninterrupted(make_short_archive, tmp_path):
    archive = make_short_archive()
    run(archive, tmp_path / "a")
    run(archive, tmp_path / "b")
    with pytest.raises(KeyboardInterrupt):
        interrupt = Interrupt(trial=1)
        simulate(archive, out=tmp_path / "c", echo=lambda line: None, plots=False,
                 progress=type("P", (), {"trial": interrupt.trial_progress})())
    assert [t["trial"] for t in results.read_summary(tmp_path / "c")["trials"]] == [0]
    assert not results.trial_file(tmp_path / "c", 1).exists()
    run(archive, tmp_path / "c", resume=True)
    # bit for bit: the same code on the same machine, in one process (another CPU moves the last bits)
    for name in ("trial_000.npz", "trial_001.npz", "trial_002.npz", "reference.npz", "tau_ilc_001.npy",
                 "tau_ilc_003.npy", "summary.json"):
        a = (tmp_path / "a" / name).read_bytes()
        assert a == (tmp_path / "b" / name).read_bytes(), name
        assert a == (tmp_path / "c" / name).read_bytes(), name


def test_stop_criterion_ends_the_run_early(make_short_archive, tmp_path):
    from scenario_builds import SHORT_SOURCE

    archive = make_short_archive(SHORT_SOURCE.replace("count = 3", "count = 3\nstop_max_error_deg = 90.0"))
    summary, text = run(archive, tmp_path)
    assert [t["trial"] for t in summary["trials"]] == [0]
    assert "stop: every joint's max |e| is below 90.0 deg" in text


def test_fmu_messages_after_a_master_is_gone_do_not_crash(make_short_archive, tmp_path):
    """fmpy's native logger proxy keeps one callback per process; once our master is gone, an FMU
    instantiated with fmpy's default callbacks must still log (printed), not call freed memory."""
    import subprocess
    import sys

    script = f"""
import gc
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from ilc_fmi.run.master import Master
from ilc_fmi.task.reference_file import read_reference
from ilc_fmi.scenario.scenario import load_scenario
scenario = load_scenario({str(make_short_archive())!r}, {str(tmp_path / "unpacked")!r})
time = read_reference(scenario.root / "resources" / "reference.csv").time
with Master(scenario, time) as master:
    master.run_trial(0, {{"memory_out": ""}})
del master
gc.collect()
unit = scenario.units["plant"]
fmu = FMU2Slave(guid=unit.model_description.guid, unzipDirectory=str(unit.unzipdir),
                modelIdentifier="iiwa14", instanceName="another")
fmu.instantiate(loggingOn=True)
try:
    fmu.setReal([unit.variables["tau[1]"].valueReference], [float("nan")])
except FMICallException:
    print("refused")
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "tau[1] must be finite" in done.stdout and "refused" in done.stdout


def test_disturbance_alone_runs_trials_like_the_floor_and_learns_nothing(make_short_archive, tmp_path):
    """Every trial with the plant's own model and gamma 0: trial 0 is the floor, and no trial learns."""
    from scenario_builds import SHORT_SOURCE

    from ilc_fmi.run.simulate import disturbance_alone
    from ilc_fmi.scenario.scenario import load_scenario

    archive = make_short_archive(SHORT_SOURCE.replace("count = 3", "count = 2\nfloor = true"))
    with_model_error, _ = run(archive, tmp_path / "learned")
    overrides = disturbance_alone(load_scenario(archive, tmp_path / "work"))
    assert overrides["controller.gamma"] == "0" and float(overrides["controller.nominal.armature[1]"]) == 3.4
    alone, _ = run(archive, tmp_path / "alone", overrides=overrides)
    assert alone["trials"][0]["max_abs_error_deg"] == alone["floor"]["max_abs_error_deg"]
    assert alone["trials"][0]["rms_error_deg"] == with_model_error["floor"]["rms_error_deg"]
    assert max(alone["trials"][0]["max_abs_error_deg"]) < 0.2 * max(with_model_error["trials"][0]["max_abs_error_deg"])
    assert not np.load(results.memory_path(tmp_path / "alone", 1)).any()
    assert alone["trials"][1]["rms_error_deg"] != alone["trials"][0]["rms_error_deg"]  # a new draw of the platform
