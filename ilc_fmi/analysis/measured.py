"""The measured route: the trial-to-trial map identified through the scenario's FMUs.

One trial with a learning memory of zeros, then one per joint with the excitation of `trial_map` in that
joint's column, all with the same seed and trial index (1), so that every non-repetitive effect (the
platform, the friction's variation, the jitter's draw) is the same in each and cancels in the
difference. What is compared is what the controller FMU writes as the next trial's memory (the update
as the FMU computes it: shift, Q-filter, bounds) and the tau_fb it puts out. Encoder quantisation is a
nonlinearity that the pulses would stir differently in every trial, so it is switched off here
(`UNQUANTISED`). Cost: n + 1 trials (8 on the iiwa: about 13 s with the Python-backed controller, 7 s with
the native one, on a shared 2-core machine).
"""

import tempfile
from pathlib import Path

import numpy as np

from ..fmu.controller.memory import read_memory, write_memory
from ..run import results
from ..run.master import Master, TrialFailed
from ..scenario.initial_state import trial_start

TRIAL = 1  # the trial index every identification trial runs as (trial 0 reads no memory)
UNQUANTISED = {"plant.encoder_resolution": "0"}


def _run(master, reference, reference_path, memory_in, memory_out, start):
    """(the next trial's tau_ilc as the controller wrote it, the trial's tau_fb), (N, n) each."""
    record = master.run_trial(TRIAL, {"reference": str(reference_path), "memory_in": str(memory_in),
                                      "memory_out": str(memory_out)}, None, start)
    return read_memory(memory_out, len(reference), reference.n_joints), results.signals_of(record, reference)["tau_fb"]


def measured_responses(scenario, reference, reference_path, pulses, echo=lambda line: None):
    """For each joint j: (change of the next tau_ilc, change of -tau_fb), (N, n) each, measured through the
    FMUs of a loaded scenario (quantisation already off) when joint j's tau_ilc carries pulses[:, j]."""
    samples, n = pulses.shape
    out = []
    with tempfile.TemporaryDirectory(prefix="ilc-fmi-analyze-") as work, Master(scenario, reference.time) as master:
        work = Path(work)
        try:
            zero = work / "zero.npy"
            write_memory(zero, np.zeros((samples, n)))
            start = trial_start(scenario, reference, str(zero))
            echo("measured: the trial without pulses ...")
            base_update, base_fb = _run(master, reference, reference_path, zero, work / "next.npy", start)
            for j in range(n):
                echo(f"measured: pulses in joint {j + 1} ...")
                memory = np.zeros((samples, n))
                memory[:, j] = pulses[:, j]
                write_memory(work / "pulses.npy", memory)
                update, fb = _run(master, reference, reference_path, work / "pulses.npy", work / "next.npy", start)
                out.append((update - base_update, base_fb - fb))
        except TrialFailed as err:  # the controller names its memories: not the private folder they are in
            raise err.naming(work, "the identification's ") from None
    return out
