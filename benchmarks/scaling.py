"""Group 3: how the cost grows with the trial's length (x1, x4, x16) and with the number of trials.

Longer trials repeat the ellipse lap: the reference starts and ends at rest in the same posture,
so k laps in a row are one smooth reference of k (N - 1) + 1 samples. Each length gets its own
controller FMU and archive (the ellipse scenario's source), built in a temporary folder; the
trial is timed after a first trial has warmed the process up. The number of trials is timed on
the ellipse itself, the learning memory handed on as in `ilc-fmi simulate`.
"""

import tempfile
import time
from pathlib import Path

import numpy as np

from ilc_fmi.build import SCENARIO_DIR
from ilc_fmi.fmu.controller import build_controller_fmu
from ilc_fmi.scenario.scenario_source import build_scenario
from ilc_fmi.task.reference_file import Reference, read_reference, write_reference

from .common import Trials


def _laps(reference, count):
    """`count` laps of the reference in a row."""
    n = len(reference) - 1

    def tiled(signal):
        return np.concatenate([signal[:n]] * count + [signal[n:]])

    return Reference(time=np.arange(count * n + 1) * reference.dt, q_d=tiled(reference.q_d),
                     qd_d=tiled(reference.qd_d), qdd_d=tiled(reference.qdd_d))


def _time_trials(archive, ks):
    """Cumulative wall time after trial k, for k in ks (trials 0 .. max(ks) - 1)."""
    with Trials(archive) as trials:
        start, after = time.perf_counter(), {}
        for k in range(max(ks)):
            trials.run(k)
            if k + 1 in ks:
                after[k + 1] = time.perf_counter() - start
        return after, float(trials.reference.time[-1])


def run(built, lengths=(1, 4, 16), trial_counts=(1, 10, 50), echo=print):
    reference = read_reference(built["reference"])
    echo("## 3. How the cost grows")
    echo("| trial length | steps | wall per trial | per step | / x1 |")
    echo("|---|---:|---:|---:|---:|")
    first = None
    with tempfile.TemporaryDirectory(prefix="ilc-fmi-bench-") as tmp:
        for count in lengths:
            if count == 1:
                archive = built["scenarios"]["ellipse"]
            else:
                folder = Path(tmp) / f"x{count}"
                folder.mkdir()
                reference_csv = folder / "reference.csv"
                write_reference(reference_csv, _laps(reference, count))
                controller = build_controller_fmu(folder, reference_csv)
                archive = build_scenario(SCENARIO_DIR / "ellipse.toml", built["plant"], controller, reference_csv,
                                         folder / "ellipse.ssp")
            with Trials(archive) as trials:
                trials.run(0)
                start = time.perf_counter()
                trials.run(0)
                wall = time.perf_counter() - start
                steps = len(trials.reference) - 1
            first = first or wall
            echo(f"| x{count} ({trials.reference.time[-1]:.1f} s) | {steps} | {wall:.3f} s | "
                 f"{wall / steps * 1e6:.1f} us | {wall / first:.2f} |")
    echo("")
    after, duration = _time_trials(built["scenarios"]["ellipse"], set(trial_counts))
    echo(f"| trials of {duration} s | wall, all trials | per trial | / 1 trial |")
    echo("|---|---:|---:|---:|")
    for k in sorted(after):
        echo(f"| {k} | {after[k]:.2f} s | {after[k] / k:.3f} s | {after[k] / after[min(after)]:.2f} |")
    echo("")
