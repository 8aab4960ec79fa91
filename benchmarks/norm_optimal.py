"""Group norm_optimal: the norm-optimal law against the pd law on `ellipse` and `ideal`, the same trials and draws
for both: from which trial on every trial stays within 1.2x of the floor trial's RMS, the floor ratio from trial 20
(against the same trials run with no model error and no learning), the Theil-Sen drift from trial 20, the peak
|tau_ilc|; and what one norm-optimal update costs against one trial, in both controller FMUs."""

import tempfile
import time
from pathlib import Path

import numpy as np

from ilc_fmi.run import criteria
from ilc_fmi.run.master import Master
from ilc_fmi.run.simulate import disturbance_alone, simulate
from ilc_fmi.scenario.overrides import apply_overrides
from ilc_fmi.scenario.scenario import load_scenario
from ilc_fmi.scenario.scenario_source import REFERENCE
from ilc_fmi.task.reference_file import read_reference

LAWS = {"pd": {}, "norm-optimal": {"controller.law": "norm-optimal"}}
FLOOR = {"trials.floor": "true"}


def _run(archive, trials, overrides):
    """(RMS per trial, the floor trial's RMS or None, the largest |tau_ilc| per trial) of `trials` trials."""
    with tempfile.TemporaryDirectory() as out:
        summary = simulate(archive, out=out, trials=trials, echo=lambda line: None, warn=lambda line: None,
                           overrides=overrides, plots=False, compact=True)
    rms = np.array([t["rms_all_deg"] for t in summary["trials"]])
    peak = np.array([max(t.get("max_abs_tau_ilc_Nm", [0.0])) for t in summary["trials"]])
    floor = summary.get("floor", {}).get("rms_all_deg")
    return rms, floor, peak


def law_table(archives, trials):
    """Per scenario and law: trials to 1.2x the floor, the floor ratio and drift from trial 20, peak |tau_ilc|."""
    lines = [f"### pd and norm-optimal, {trials} trials, the same draws", "",
             "| scenario | law | within 1.2x of the floor from trial | RMS trials 0-3 (deg) | floor ratio from "
             f"trial {criteria.LATE_FROM} | drift from trial {criteria.LATE_FROM} (deg/trial, 95 %) | "
             "peak abs tau_ilc (N.m) |",
             "|---|---|---:|---|---:|---|---:|"]
    for name, archive in archives.items():
        with tempfile.TemporaryDirectory() as work:
            alone_overrides = disturbance_alone(load_scenario(archive, work))
        alone, _, _ = _run(archive, trials, alone_overrides)
        for law, overrides in LAWS.items():
            rms, floor, peak = _run(archive, trials, {**FLOOR, **overrides})
            k = criteria.trials_to_floor(rms, floor)
            ratio, drift = "n/a", "n/a"  # fewer trials than the late ones need
            if trials >= criteria.LATE_FROM + 3:
                late = criteria.drift(rms)
                ratio = f"{criteria.floor_ratio(rms, alone):.3f}"
                drift = f"{late.slope:+.1e} ({late.low:+.1e} to {late.high:+.1e})"
            lines.append(f"| {name} | {law} | {k if k is not None else f'not in {trials}'} | "
                         + " ".join(f"{v:.3f}" for v in rms[:4]) + f" | {ratio} | {drift} | {peak.max():.1f} |")
        lines.append(f"| {name} | floor trial, RMS | {floor:.4f} deg | | | | |")
    return "\n".join(lines)


def _trial_seconds(archive, overrides, repeats):
    """Median wall time of trial 0 with its update at the end (the memory written), `repeats` times."""
    with tempfile.TemporaryDirectory() as work:
        scenario = load_scenario(archive, Path(work) / "unpacked")
        apply_overrides(scenario, overrides)
        reference_path = scenario.root / REFERENCE
        master = Master(scenario, read_reference(reference_path).time)
        times = []
        try:
            for repeat in range(repeats):
                parameters = {"reference": str(reference_path), "memory_in": "",
                              "memory_out": str(Path(work) / f"{repeat}.npy")}
                started = time.perf_counter()
                master.run_trial(0, parameters, None)
                times.append(time.perf_counter() - started)
        finally:
            master.close()
    return float(np.median(times))


def cost_table(archives, repeats):
    """A trial with the pd update against the same trial with the norm-optimal update, per controller FMU."""
    lines = ["### The cost of one norm-optimal update (ellipse, one trial of 9665 samples and its update)", "",
             "| controller FMU | trial with the pd update (s) | with the norm-optimal update (s) | "
             "the update alone (s) | update / trial |", "|---|---:|---:|---:|---:|"]
    for label, archive in archives.items():
        pd = _trial_seconds(archive, {}, repeats)
        norm_optimal = _trial_seconds(archive, LAWS["norm-optimal"], repeats)
        update = norm_optimal - pd
        lines.append(f"| {label} | {pd:.2f} | {norm_optimal:.2f} | {update:.2f} | {update / pd:.2f} |")
    return "\n".join(lines)


def run(scenarios, native, trials=30, repeats=3):
    """The tables, with the native controller's twins of `ellipse` and `ideal` for the trials."""
    print(law_table({name: native[name] for name in ("ellipse", "ideal")}, trials))
    print()
    print(cost_table({"ilc_controller.fmu (Python)": scenarios["ellipse"],
                      "ilc_controller_native.fmu (C)": native["ellipse"]}, repeats))
    print()
