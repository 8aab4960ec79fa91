"""Whether a run's trials have converged, judged as a noisy sequence where the scenario does not repeat.

A trial's RMS error varies with its draw of the non-repetitive effects by itself (on `ellipse` by 5 %,
std / mean, and 25 % above the running minimum over 100 trials, with no model error and no learning), so
no rule on single trials tells convergence from noise there. These criteria look at many trials at once:

- the floor ratio: the mean RMS from trial 20 on against that of the same trials and draws run with no
  model error and no learning (`simulate.disturbance_alone`): what learning leaves over what the
  disturbance leaves by itself;
- drift: the Theil-Sen slope of the RMS from trial 20 on, with its confidence interval (robust to a few
  unlucky draws): wind-up shows as a slope whose interval lies above 0;
- disjoint 10-trial means, each against the lowest earlier one: a run that keeps converging never rises
  far above what it reached before;
- the learned torque against the joints' rating;
- the per-trial rule (no trial far above the lowest before it) only where the scenario repeats exactly.

`trials_to_floor` is the short run's reading: from which trial on every trial stays within 1.2 times the
floor trial's RMS (trial 0 with the plant's own inverse dynamics as feedforward).
"""

from dataclasses import dataclass

import numpy as np

LATE_FROM = 20  # trials before this one are still learning the repetitive error
WINDOW = 10  # trials per disjoint mean
FLOOR_FACTOR = 1.2
CONFIDENCE = 0.95
# The plant's parameters whose effect differs from trial to trial (drawn from seed and trial): with all of
# them 0, a scenario repeats exactly.
NON_REPETITIVE = ("platform_accel_rms", "platform_accel_rms_z", "platform_tilt_max", "platform_rock_rms",
                  "friction_variation", "input_jitter")


def floor_ratio(rms, alone, start=LATE_FROM):
    """mean(rms[start:]) / mean(alone[start:]) over the trials both runs have; `alone` the same trials and
    draws with no model error and no learning."""
    count = min(len(rms), len(alone))
    if count <= start:
        raise ValueError(f"the floor ratio from trial {start} needs more than {start} trials of both runs, "
                         f"got {len(rms)} and {len(alone)}")
    return float(np.mean(rms[start:count]) / np.mean(alone[start:count]))


@dataclass(frozen=True)
class Drift:
    """The Theil-Sen slope of a sequence per trial, its confidence interval, and the rise it makes over the
    trials it was fitted to, relative to their median."""

    slope: float
    low: float
    high: float
    relative_rise: float

    @property
    def upward(self):
        """The slope is above 0 with the interval's confidence."""
        return self.low > 0.0


def drift(values, start=LATE_FROM, confidence=CONFIDENCE):
    """Drift of values[start:] (at least 3 of them)."""
    tail = np.asarray(values[start:], dtype=float)
    if len(tail) < 3:
        raise ValueError(f"a drift from trial {start} needs at least 3 trials there, got {len(tail)}")
    from scipy.stats import theilslopes  # here: importing scipy.stats takes a second

    slope, _, low, high = theilslopes(tail, np.arange(start, start + len(tail)), alpha=confidence)
    return Drift(float(slope), float(low), float(high), float(slope * (len(tail) - 1) / np.median(tail)))


def window_means(values, width=WINDOW):
    """Means of the disjoint windows values[0:width], values[width:2 width], ... (whole windows only)."""
    count = len(values) // width
    return np.asarray(values[:count * width], dtype=float).reshape(count, width).mean(axis=1)


def rise_against_lowest_earlier(values, width=WINDOW):
    """The largest rise of a disjoint window's mean over the lowest earlier one (0.1 = 10 %); 0 with fewer
    than two windows."""
    means = window_means(values, width)
    if len(means) < 2:
        return 0.0
    return float(max(0.0, np.max(means[1:] / np.minimum.accumulate(means)[:-1]) - 1.0))


def rise_above_running_minimum(values):
    """The largest values[k] / min(values[:k + 1]) - 1: the per-trial rule, for scenarios that repeat exactly."""
    values = np.asarray(values, dtype=float)
    return float(np.max(values / np.minimum.accumulate(values)) - 1.0)


def learned_torque_ratio(max_abs_tau_ilc, rated):
    """The largest |tau_ilc| over trials and joints as a fraction of the joint's rating; rows per trial."""
    return float(np.max(np.asarray(max_abs_tau_ilc, dtype=float) / np.asarray(rated, dtype=float)))


def trials_to_floor(rms, floor, factor=FLOOR_FACTOR):
    """The first trial from which every trial's RMS is within `factor` times `floor`; None if the last is not."""
    within = np.asarray(rms, dtype=float) <= factor * floor
    if not within.size or not within[-1]:
        return None
    outside = np.flatnonzero(~within)
    return int(outside[-1] + 1) if outside.size else 0


def repeats_exactly(plant):
    """Whether a loaded scenario's plant draws nothing from trial to trial."""
    from ..scenario.initial_state import parameter_value

    return all(float(parameter_value(plant, name)) == 0.0 for name in NON_REPETITIVE)


def summarise(trials, floor=None, rated=None, repeats=False):
    """The criteria a run's summary can give from its own trials (entries of summary.json's "trials"),
    its floor trial's statistics and the joints' rated torque."""
    rms = [t["rms_all_deg"] for t in trials]
    found = {}
    if floor is not None and rms:
        found["floor_factor"] = FLOOR_FACTOR
        found["within_floor_from_trial"] = trials_to_floor(rms, floor["rms_all_deg"])
        found["last_to_floor"] = rms[-1] / floor["rms_all_deg"]
    if len(rms) >= LATE_FROM + WINDOW:
        late = drift(rms)
        found.update(drift_per_trial_deg=late.slope, drift_interval_deg=[late.low, late.high],
                     drift_relative_rise=late.relative_rise, drifting=late.upward)
        found["window_rise"] = rise_against_lowest_earlier(rms)
    if rated is not None and any("max_abs_tau_ilc_Nm" in t for t in trials):
        found["learned_torque_ratio"] = learned_torque_ratio(
            [t["max_abs_tau_ilc_Nm"] for t in trials if "max_abs_tau_ilc_Nm" in t], rated)
    if repeats and rms:
        found["rise_above_running_minimum"] = rise_above_running_minimum(rms)
    return found


def describe(found, trials):
    """The criteria as lines of text for the end of a run."""
    lines = []
    if "within_floor_from_trial" in found:
        k, factor = found["within_floor_from_trial"], found["floor_factor"]
        lines.append(f"within {factor:g}x of the floor from trial {k}" if k is not None else
                     f"not within {factor:g}x of the floor in {trials} trials (last trial: "
                     f"{found['last_to_floor']:.2f}x)")
    if "drifting" in found:
        low, high = found["drift_interval_deg"]
        lines.append(f"drift from trial {LATE_FROM}: {found['drift_per_trial_deg']:+.2e} deg per trial "
                     f"({100 * CONFIDENCE:g} % interval {low:+.2e} to {high:+.2e}; "
                     f"{'rising' if found['drifting'] else 'none'}); {WINDOW}-trial means rise at most "
                     f"{100 * found['window_rise']:.1f} % above the lowest earlier one")
    if "learned_torque_ratio" in found:
        lines.append(f"learned torque: at most {100 * found['learned_torque_ratio']:.1f} % of a joint's rating")
    if "rise_above_running_minimum" in found:
        lines.append(f"repeats exactly: RMS at most {100 * found['rise_above_running_minimum']:.1f} % above its "
                     "running minimum")
    return lines
