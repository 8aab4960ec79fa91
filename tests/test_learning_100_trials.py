"""Learning keeps converging: 100 trials of `ideal` and `ellipse` with their defaults (slow: about a minute each).

They run with the native controller, which computes what the Python-backed one does to the bit
(test_native_controller_ellipse), in less time, and are judged by `ilc_fmi.run.criteria`. `ideal`
repeats exactly from trial to trial: its RMS error over all joints never rises more than 10 % above its
running minimum. `ellipse` has what differs from trial to trial, and a trial's RMS varies with its draw by
itself: with no model error and no learning the same trials spread by 5 % (std / mean) and rise 25 % above
their running minimum over 100 trials, so no learning law can hold the per-trial bound there. For `ellipse`
no disjoint 10-trial mean rises more than 10 % above the lowest earlier one, the Theil-Sen line through
trials 20-99 rises by 5 % at most (nothing winds up), and from trial 20 on the RMS stays within what
learning that carries each trial's noise into the next adds, where the loop follows, to what the
disturbance leaves alone in the same trials (the floor ratio against carried_noise_factor). In both the
learned torque never leaves the joints' rated torque, and no run is taken for divergent (simulate's
warning). The small-signal condition behind it, |Q (1 - gamma z^d T)| < 1 on every joint at every
frequency, is checked for every shipped scenario.
"""

import tempfile

import numpy as np
import pytest
from iiwa import IIWA
from scipy.signal import lfilter

from ilc_fmi.analysis.siso import carried_noise_factor, scenario_table
from ilc_fmi.run import criteria
from ilc_fmi.run.simulate import disturbance_alone, simulate
from ilc_fmi.scenario.initial_state import parameter_value
from ilc_fmi.scenario.scenario import load_scenario
from ilc_fmi.scenario.scenario_source import REFERENCE
from ilc_fmi.task.reference_file import read_reference

TRIALS = 100


@pytest.mark.parametrize("name", ["ellipse", "ideal", "nominal", "payload", "noisy"])
def test_every_shipped_scenario_meets_the_monotonic_convergence_condition(full_build, name):
    with tempfile.TemporaryDirectory() as work:
        scenario = load_scenario(full_build["archive"][name], work)
        rows = scenario_table(scenario, read_reference(scenario.root / REFERENCE))
    assert max(gain for gain, _ in rows) < 1.0, rows


def test_the_condition_fails_for_eq_6_as_printed(full_build):
    """The check can fail: the unshifted, unfiltered update of the paper on the `ideal` plant."""
    with tempfile.TemporaryDirectory() as work:
        scenario = load_scenario(full_build["archive"]["ideal"], work)
        scenario.units["controller"].parameters.update(learning_shift=0, q_filter_cutoff=0.0)
        rows = scenario_table(scenario, read_reference(scenario.root / REFERENCE))
    assert min(gain for gain, _ in rows) > 1.0, rows


def run_trials(archive, out, trials=TRIALS, overrides=None):
    """RMS per trial and the largest learned torque against the rating; the run must not have looked
    divergent (a converged run does not warn)."""
    summary = simulate(archive, out=out, trials=trials, echo=lambda line: None, warn=lambda line: None,
                       overrides=overrides, plots=False, compact=True)
    assert "diverging" not in summary, summary["diverging"]
    rms = np.array([t["rms_all_deg"] for t in summary["trials"]])
    return rms, criteria.learned_torque_ratio([t["max_abs_tau_ilc_Nm"] for t in summary["trials"]],
                                              IIWA.tau_max)


@pytest.mark.slow
def test_hundred_trials_of_ideal_converge_monotonically(native_archives, tmp_path):
    rms, torque = run_trials(native_archives["ideal"], tmp_path)
    assert len(rms) == TRIALS and rms[-1] < 0.01 * rms[0]
    assert criteria.rise_above_running_minimum(rms) <= 0.10, rms.round(4).tolist()  # it repeats exactly
    assert torque <= 1.0


@pytest.mark.slow
def test_hundred_trials_of_ellipse_converge_without_wind_up(native_archives, tmp_path):
    archive = native_archives["ellipse"]
    rms, torque = run_trials(archive, tmp_path / "learned")
    assert len(rms) == TRIALS and rms[-1] < 0.1 * rms[0]
    assert criteria.rise_against_lowest_earlier(rms) <= 0.10, rms.round(4).tolist()
    late = criteria.drift(rms)
    assert late.relative_rise <= 0.05, (late, rms.round(4).tolist())  # nothing winds up
    assert torque <= 1.0

    with tempfile.TemporaryDirectory() as work:
        scenario = load_scenario(archive, work)
        overrides = disturbance_alone(scenario)
        gamma = float(parameter_value(scenario.units["controller"], "gamma"))
    alone, _ = run_trials(archive, tmp_path / "alone", trials=40, overrides=overrides)
    # trials 20-39 of both, the same draws; 3 % for what the means of 20 trials still spread
    ratio = criteria.floor_ratio(rms, alone)
    assert ratio <= 1.03 * carried_noise_factor(gamma), ratio


@pytest.mark.parametrize("gamma", [0.2, 0.4, 1.0])
def test_carried_noise_factor_is_what_the_update_does_to_independent_noise(gamma):
    """The recursion L_k = (1 - gamma) L_{k-1} + gamma n_{k-1}, run on independent draws n."""
    n = np.random.default_rng(1).standard_normal(400_000)
    learned = lfilter([0.0, gamma], [1.0, gamma - 1.0], n)
    measured = np.std(n[1000:] - learned[1000:]) / np.std(n[1000:])
    assert measured == pytest.approx(carried_noise_factor(gamma), rel=0.01)
