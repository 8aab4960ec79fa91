"""The convergence criteria for noisy trials, on sequences whose answer is known, and in simulate's summary."""

import tempfile

import numpy as np
import pytest

from ilc_fmi.run import criteria
from ilc_fmi.run.simulate import simulate
from ilc_fmi.scenario.scenario import load_scenario


def noisy(count, spread=0.05, seed=3):
    """RMS values of trials that only differ by their draw: mean 1, `spread` std / mean."""
    return 1.0 + spread * np.random.default_rng(seed).standard_normal(count)


def test_the_floor_ratio_compares_the_same_trials():
    alone = noisy(100)
    assert criteria.floor_ratio(1.1 * alone, alone) == pytest.approx(1.1)
    assert criteria.floor_ratio(np.r_[np.full(20, 9.0), alone[20:]], alone) == pytest.approx(1.0)  # from trial 20
    assert criteria.floor_ratio(1.1 * alone, alone[:40]) == pytest.approx(1.1)  # the trials both runs have
    with pytest.raises(ValueError, match="more than 20 trials"):
        criteria.floor_ratio(alone, alone[:20])


def test_drift_finds_a_slow_rise_in_noise_and_none_in_noise_alone():
    flat = noisy(100)
    assert not criteria.drift(flat).upward
    rising = flat + 0.002 * np.arange(100)  # 16 % over trials 20-99, under a 5 % spread
    found = criteria.drift(rising)
    assert found.upward and found.low <= 0.002 <= found.high
    assert found.relative_rise == pytest.approx(0.16, abs=0.05)


def test_drift_is_not_fooled_by_a_few_unlucky_draws_at_the_end():
    values = noisy(100)
    values[-4:] = 1.5  # four draws far off: a least-squares line would tilt up
    assert not criteria.drift(values).upward
    assert np.polyfit(np.arange(20, 100), values[20:], 1)[0] > 0.0


def test_window_means_rise_against_the_lowest_earlier_one():
    values = np.r_[np.full(10, 2.0), np.full(10, 1.0), np.full(10, 1.08), np.full(5, 9.0)]
    assert criteria.window_means(values).tolist() == pytest.approx([2.0, 1.0, 1.08])  # whole windows only
    assert criteria.rise_against_lowest_earlier(values) == pytest.approx(0.08)
    assert criteria.rise_against_lowest_earlier(np.full(15, 1.0)) == 0.0


def test_the_per_trial_rule_and_the_floor_trial():
    assert criteria.rise_above_running_minimum([3.0, 1.0, 1.2, 0.9]) == pytest.approx(0.2)
    assert criteria.trials_to_floor([5.0, 3.0, 1.1, 1.3, 1.15], 1.0) == 4
    assert criteria.trials_to_floor([1.0, 1.1], 1.0) == 0
    assert criteria.trials_to_floor([5.0, 1.1, 1.3], 1.0) is None


def test_summarise_gives_drift_only_with_enough_trials_and_the_per_trial_rule_only_where_it_repeats():
    trials = [{"trial": k, "rms_all_deg": v, "max_abs_tau_ilc_Nm": [k * 0.1] * 7} for k, v in enumerate(noisy(40))]
    found = criteria.summarise(trials, {"rms_all_deg": 1.0}, rated=np.full(7, 10.0), repeats=False)
    assert found["drifting"] is False and "rise_above_running_minimum" not in found
    assert found["learned_torque_ratio"] == pytest.approx(0.39)
    assert set(criteria.summarise(trials[:10], repeats=True)) == {"rise_above_running_minimum"}
    assert criteria.describe(found, 40)[0].startswith(("within 1.2x of the floor from trial",
                                                       "not within 1.2x of the floor in 40 trials"))


def test_which_shipped_scenarios_repeat_exactly(full_build):
    found = {}
    for name in ("ellipse", "ideal", "noisy"):
        with tempfile.TemporaryDirectory() as work:
            found[name] = criteria.repeats_exactly(load_scenario(full_build["archive"][name], work).units["plant"])
    assert found == {"ellipse": False, "ideal": True, "noisy": False}


def test_simulate_says_from_which_trial_it_is_within_the_floor(make_short_archive, tmp_path):
    from scenario_builds import SHORT_SOURCE

    archive = make_short_archive(SHORT_SOURCE.replace("count = 3", "count = 4\nfloor = true"))
    lines = []
    summary = simulate(archive, out=tmp_path, echo=lines.append, plots=False)
    found = summary["convergence"]
    rms = [t["rms_all_deg"] for t in summary["trials"]]
    assert found["within_floor_from_trial"] == criteria.trials_to_floor(rms, summary["floor"]["rms_all_deg"])
    assert found["last_to_floor"] == pytest.approx(rms[-1] / summary["floor"]["rms_all_deg"])
    assert any(line.startswith(("within 1.2x of the floor", "not within 1.2x of the floor")) for line in lines)


def test_points_csv_carries_the_criteria_of_each_point():
    from ilc_fmi.sweep.table import rows

    trial = {"trial": 0, "max_abs_error_deg": [1.0] * 7, "rms_error_deg": [1.0] * 7, "rms_all_deg": 1.0}
    records = [{"point": "point_0000", "status": "done", "values": {}, "trials": [trial], "seconds": 1.0,
                "message": "", "convergence": {"within_floor_from_trial": 3, "drifting": False}},
               {"point": "point_0001", "status": "pending", "values": {}, "trials": []}]
    header, table = rows(records, [])
    first, second = (dict(zip(header, row)) for row in table)
    assert (first["within_floor_from_trial"], first["drifting"]) == (3, "false")
    assert (second["within_floor_from_trial"], second["drifting"]) == ("", "")
