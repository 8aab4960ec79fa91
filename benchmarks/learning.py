"""Group 5: does learning keep converging? |Q (1 - gamma z^d T)| per joint of every shipped scenario, and the
100-trial curves of `ellipse` and `ideal` (max |e| over the joints, RMS over all joints, the largest learned
torque against the rated torque, and how far the RMS ever rises above its running minimum). The peer of the
`ellipse` curve is the same 100 trials, with the same draws, run with no model error and no learning: what its
non-repetitive effects leave by themselves, and how much that alone varies from trial to trial."""

import tempfile
from pathlib import Path

import numpy as np

from ilc_fmi.analysis.analyze import analyze
from ilc_fmi.analysis.siso import carried_noise_factor, scenario_table
from ilc_fmi.arm import load_arm
from ilc_fmi.run import criteria, results
from ilc_fmi.run.simulate import disturbance_alone, simulate
from ilc_fmi.scenario.initial_state import parameter_value
from ilc_fmi.scenario.scenario import load_scenario
from ilc_fmi.scenario.scenario_source import REFERENCE
from ilc_fmi.task.reference_file import read_reference

SHOWN_TRIALS = (0, 1, 2, 3, 5, 10, 20, 50, 99)
# The ellipse's non-repetitive effects, each as the plant parameters that switch it off at 0.
EFFECTS = {
    "rocking of the platform": ("platform_rock_rms",),
    "jitter on the velocity differenced from the quantised position": ("encoder_resolution", "input_jitter"),
    "friction variation": ("friction_variation",),
    "translation of the platform": ("platform_accel_rms", "platform_accel_rms_z"),
}


def learning_gain_table(archives):
    lines = ["### |Q (1 - gamma z^d T)|: the largest over frequency, per joint (below 1: monotonic convergence)", "",
             "| scenario | " + " | ".join(f"j{i}" for i in range(1, load_arm("iiwa14").n + 1)) + " | worst at |",
             "|---" * 9 + "|"]
    for name, archive in sorted(archives.items()):
        with tempfile.TemporaryDirectory() as work:
            scenario = load_scenario(archive, work)
            rows = scenario_table(scenario, read_reference(scenario.root / REFERENCE))
        worst = max(rows)
        lines.append(f"| {name} | " + " | ".join(f"{g:.3f}" for g, _ in rows) + f" | {worst[1]:.1f} Hz |")
    return "\n".join(lines)


def rms_per_trial(summary):
    """RMS error over all joints per trial, degrees."""
    return np.array([t["rms_all_deg"] for t in summary["trials"]])


def curves(summary, out):
    """Per trial: max |e| (deg, over the joints), RMS (deg, all joints), max |tau_ilc| / rated torque, and the
    RMS of tau_ilc's error against the learned torque's mean over the later half of the trials, relative to
    that mean's RMS (1 in trial 0, which learns nothing)."""
    rated = load_arm("iiwa14").tau_max
    max_e = np.array([max(t["max_abs_error_deg"]) for t in summary["trials"]])
    rms = rms_per_trial(summary)
    learned = [np.zeros_like(np.load(results.memory_path(out, 1)))]
    learned += [np.load(results.memory_path(out, k)) for k in range(1, len(rms))]
    tau_ratio = np.array([(np.abs(tau).max(axis=0) / rated).max() for tau in learned])
    converged = np.mean(learned[len(learned) // 2:], axis=0)
    scale = np.sqrt(np.mean(converged ** 2)) or 1.0  # nothing learned (gamma 0): the error itself
    torque_error = np.array([np.sqrt(np.mean((tau - converged) ** 2)) / scale for tau in learned])
    return max_e, rms, tau_ratio, torque_error


def learning_curves(archive, trials, overrides=None, label=""):
    """(Markdown lines, RMS per trial, tau_ilc's relative error per trial) of `trials` trials of `archive`, with
    `overrides` (--set) if given."""
    with tempfile.TemporaryDirectory() as out:
        summary = simulate(archive, out=out, trials=trials, echo=lambda line: None, warn=lambda line: None,
                           overrides=overrides, plots=False, compact=True)
        max_e, rms, tau_ratio, torque_error = curves(summary, Path(out))
    lines = [f"### {Path(archive).stem}{label}: {trials} trials", "",
             "| trial | max abs e (deg) | RMS e (deg) | max abs tau_ilc / rated |",
             "|---:|---:|---:|---:|"]
    for k in SHOWN_TRIALS:
        if k < trials:
            lines.append(f"| {k} | {max_e[k]:.3f} | {rms[k]:.4f} | {tau_ratio[k]:.3f} |")
    rise = criteria.rise_above_running_minimum(rms)
    lines += ["", f"RMS rises at most {100 * rise:.1f} % above its running minimum; the learned torque reaches at "
              f"most {100 * tau_ratio.max():.1f} % of a joint's rated torque.", ""]
    if trials >= criteria.LATE_FROM + criteria.WINDOW:
        late = criteria.drift(rms)
        lines += [f"Theil-Sen drift from trial {criteria.LATE_FROM}: {late.slope:+.2e} deg per trial (95 % interval "
                  f"{late.low:+.2e} to {late.high:+.2e}), {100 * late.relative_rise:+.1f} % over those trials; "
                  f"disjoint {criteria.WINDOW}-trial means rise at most "
                  f"{100 * criteria.rise_against_lowest_earlier(rms):.1f} % above the lowest earlier one.", ""]
    lines.append("all trials, RMS (deg): " + " ".join(f"{v:.4f}" for v in rms))
    lines.append("all trials, max |e| (deg): " + " ".join(f"{v:.3f}" for v in max_e))
    return "\n".join(lines), rms, torque_error


def disturbance_comparison(archive, learned_rms, trials):
    """The ellipse's learned RMS beside what its disturbance leaves alone, over the same trials and draws."""
    with tempfile.TemporaryDirectory() as work:
        scenario = load_scenario(archive, work)
        overrides = disturbance_alone(scenario)
        gamma = float(parameter_value(scenario.units["controller"], "gamma"))
    text, alone, _ = learning_curves(archive, trials, overrides, ", disturbance alone (no model error, no learning)")
    late = slice(min(criteria.LATE_FROM, trials // 2), trials)
    ratio = criteria.floor_ratio(learned_rms, alone, late.start)
    lines = [text, "", f"| from trial {late.start} on | mean RMS (deg) | trial-to-trial spread (std / mean) |",
             "|---|---:|---:|"]
    for label, rms in (("learned", learned_rms[late]), ("disturbance alone", alone[late])):
        lines.append(f"| {label} | {rms.mean():.4f} | {100 * rms.std() / rms.mean():.1f} % |")
    lines += ["", f"learned / alone: {ratio:.3f} (learning that carries each trial's noise into the next, where "
              f"the loop follows and nothing filters, at gamma {gamma}: {carried_noise_factor(gamma):.3f})"]
    return "\n".join(lines)


def effect_spread(archive, trials):
    """Each non-repetitive effect of `archive` alone (no model error, no learning): its RMS and spread."""
    with tempfile.TemporaryDirectory() as work:
        alone = disturbance_alone(load_scenario(archive, work))
    lines = [f"### {Path(archive).stem}: each non-repetitive effect alone (no model error, no learning, "
             f"{trials} trials)", "", "| effect | mean RMS (deg) | trial-to-trial spread (std / mean) |",
             "|---|---:|---:|"]
    for label in EFFECTS:
        off = {f"plant.{name}": "0" for other, others in EFFECTS.items() if other != label for name in others}
        with tempfile.TemporaryDirectory() as out:
            summary = simulate(archive, out=out, trials=trials, echo=lambda line: None, warn=lambda line: None,
                               overrides={**alone, **off}, plots=False, compact=True)
        rms = rms_per_trial(summary)
        lines.append(f"| {label} | {rms.mean():.4f} | {100 * rms.std() / rms.mean():.1f} % |")
    return "\n".join(lines)


def predicted_against_learned(archive, torque_error):
    """analyze's predicted learning curves (the plant's model, and the map measured through the FMUs) beside
    the one the trials show: tau_ilc's error against its converged value, relative to trial 0."""
    analysis = analyze(archive, model="plant")
    shown = [k for k in (1, 2, 3, 5, 10, 20) if k < len(torque_error)]
    lines = [f"### {Path(archive).stem}: the learning curve analyze predicts, and the trials' (RMS of tau_ilc "
             "against its converged value, relative to trial 0)", "",
             "| | " + " | ".join(f"trial {k}" for k in shown) + " | seconds |",
             "|---" + "|---:" * (len(shown) + 1) + "|"]
    for route, found in analysis["routes"].items():
        curve = found["figures"]["predicted_rms_ratio"]
        lines.append(f"| predicted, {route} | " + " | ".join(f"{curve[k]:.3f}" for k in shown)
                     + f" | {found['figures']['seconds']:.1f} |")
    lines.append("| the trials | " + " | ".join(f"{torque_error[k]:.3f}" for k in shown) + " | |")
    return "\n".join(lines)


def run(archives, native, trials=100):
    """The table for every scenario in `archives`; the curves with the native controller's twins in `native`
    (the same numbers to the bit as the Python-backed controller's, in less time)."""
    print(learning_gain_table(archives))
    print()
    learned, torque_error = {}, {}
    for name in ("ellipse", "ideal"):
        text, learned[name], torque_error[name] = learning_curves(native[name], trials)
        print(text)
        print()
    for name in ("ellipse", "ideal"):
        print(predicted_against_learned(native[name], torque_error[name]))
        print()
    print(disturbance_comparison(native["ellipse"], learned["ellipse"], trials))
    print()
    print(effect_spread(native["ellipse"], max(5, trials * 3 // 10)))
    print()
