"""The noise-free ellipse (`ideal`) learned with the host stepping at 1, 0.5 and 2 ms instead of 9.8/9664 s,
with either controller FMU.

Both FMUs run under the project's master on the grid n h; the controller resamples the reference onto it.
What the sampling explains: the controller answers one sample late, so the loop's delay is h, and the
error changes to first order in h - dt (dt = the reference's period, 1.0141 ms). Measured after three
trials (trial 3), against the native grid: the error over time differs by at most 0.0008 deg at 1 ms,
0.029 deg at 0.5 ms and 0.057 deg at 2 ms (joint 4, where the error is 0.37 deg), that is 0.057 deg
per ms of step change at both 0.5 and 2 ms; the RMS over all joints by +0.02 %, -0.9 % and +2.1 %.
"""

import tempfile

import numpy as np
import pytest
from scenario_builds import SHORT_SOURCE

from ilc_fmi.fmu.controller import resample
from ilc_fmi.run import results
from ilc_fmi.run.master import Master
from ilc_fmi.run.simulate import simulate
from ilc_fmi.scenario.scenario import load_scenario
from ilc_fmi.scenario.scenario_source import REFERENCE
from ilc_fmi.scenario.ssp import ScenarioError
from ilc_fmi.task.reference_file import read_reference

TRIALS = 4  # trial 0 (no learning) and three learning updates
STEPS = (0.001, 0.0005, 0.002)  # s


def learned_errors(archive, step):
    """e (N, 7) in degrees of trials 0..3 on the grid n step (None: the reference's own grid), and the grid."""
    with tempfile.TemporaryDirectory(prefix="ilc-grid-") as work:
        scenario = load_scenario(archive, work)
        reference = read_reference(scenario.root / REFERENCE)
        time = reference.time if step is None else resample.grid(float(reference.time[-1]), step)
        errors = []
        with Master(scenario, time) as master:
            for k in range(TRIALS):
                memory = {"memory_in": f"{work}/m{k}.npy" if k else "", "memory_out": f"{work}/m{k + 1}.npy"}
                record = master.run_trial(k, {"reference": str(scenario.root / REFERENCE), **memory})
                errors.append(np.degrees(np.column_stack([record.controller[f"e[{i}]"] for i in range(1, 8)])))
                assert np.load(memory["memory_out"]).shape == (len(time), 7)  # the memory is on the trial's grid
    return time, errors, reference.dt


@pytest.fixture(scope="module")
def ideal(full_build, native_archives):
    """The `ideal` archive with each controller FMU."""
    return {"python": full_build["archive"]["ideal"], "native": native_archives["ideal"]}


@pytest.fixture(scope="module")
def on_reference_grid(ideal):
    return {controller: learned_errors(archive, None) for controller, archive in ideal.items()}


@pytest.mark.parametrize("controller", ["python", "native"])
@pytest.mark.parametrize("step", STEPS)
def test_learned_error_on_another_step_differs_only_as_the_sampling_explains(ideal, on_reference_grid, step,
                                                                             controller):
    time0, errors0, dt = on_reference_grid[controller]
    time, errors, _ = learned_errors(ideal[controller], step)
    change_ms = abs(step - dt) * 1e3
    rms = [np.sqrt(np.mean(e**2)) for e in errors]
    rms0 = [np.sqrt(np.mean(e**2)) for e in errors0]
    assert rms[3] < 0.05 * rms[0]  # it learns on this grid as on the native one (ideal: RMS 1.78 -> 0.019 deg)
    for k in (0, 3):
        on_native = np.column_stack([np.interp(time0, time, errors[k][:, j]) for j in range(7)])
        deviation = np.abs(on_native - errors0[k]).max()
        assert deviation <= 0.08 * change_ms + 0.002, (k, deviation)  # deg; measured 0.04 deg/ms
        # in degrees, not relative: the learned RMS is small (0.019 deg); measured 0.00066 deg at 0.5 ms
        assert abs(rms[k] - rms0[k]) <= 0.0015 * change_ms + 0.0002, (k, rms[k], rms0[k])


class Quiet:
    def trial(self, label, left=0):
        return lambda fraction: None


def test_scenario_step_size_runs_end_to_end(make_short_archive, controller_reference, tmp_path):
    archive = make_short_archive(SHORT_SOURCE.replace("seed = 5", "seed = 5\nstep_size = 0.002"), name="coarse")
    summary = simulate(archive, out=tmp_path, trials=2, echo=lambda line: None, progress=Quiet(), plots=False)
    assert (summary["samples"], summary["step_size_s"]) == (151, 0.002)  # 0.3 s at 2 ms
    time, trial = results.read_signals(tmp_path / "trial_001.npz")
    np.testing.assert_allclose(np.diff(time), 0.002, rtol=1e-9)
    ref = read_reference(controller_reference)
    np.testing.assert_allclose(trial["q_d"][::2, 2], ref.q_d[::4, 2][: len(time) // 2 + 1], atol=1e-11)
    assert np.load(tmp_path / "tau_ilc_002.npy").shape == (151, 7)
    rms = [np.mean(np.square(t["rms_error_deg"])) for t in summary["trials"]]
    assert rms[1] < 0.5 * rms[0]


def test_scenario_step_size_out_of_range_is_refused(make_short_archive):
    with pytest.raises(ScenarioError, match=r"\[trials\]: step_size = -0.001 must be a finite number >= 0"):
        make_short_archive(SHORT_SOURCE.replace("seed = 5", "seed = 5\nstep_size = -0.001"), name="negative")
