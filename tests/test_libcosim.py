"""libcosim, a second and independent co-simulation master, runs the same archive to the same numbers."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ilc_fmi.run.master import Master
from ilc_fmi.scenario.scenario import load_scenario

pytest.importorskip("libcosimpy")


@pytest.mark.parametrize("controller", ["python", "native"])
def test_libcosim_runs_trial_0_of_the_ellipse_like_our_master(full_build, native_archives, tmp_path,
                                                               controller):
    """With either controller FMU. libcosim steps in whole nanoseconds (9.8/9664 s truncates to 1014072 ns),
    so our master runs on that same time grid here. With the same coupling (Jacobi, exchange after each
    step, the same initialisation) and the same FMUs the joint angles must agree to the last bit; the
    tolerance only allows for a different summation order in a future libcosim (1e-12 rad, far below any
    physical effect)."""
    archive = full_build["archive"]["ellipse"] if controller == "python" else native_archives["ellipse"]
    steps = 9664
    out = tmp_path / "q_libcosim.npy"
    script = Path(__file__).with_name("libcosim_trial.py")
    done = subprocess.run([sys.executable, str(script), str(archive), str(out), str(steps)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    q_libcosim = np.load(out)

    time = np.arange(steps + 1, dtype=np.int64) * 1014072 / 1e9
    with Master(load_scenario(archive, tmp_path / "unpacked"), time) as master:
        record = master.run_trial(0, {"memory_out": ""})
    q_ours = np.column_stack([record.plant[f"q[{i}]"] for i in range(1, 8)])[1:]
    assert np.abs(q_ours - q_libcosim).max() <= 1e-12
    assert np.ptp(q_ours[:, 1]) > 0.4  # the arm went round the ellipse (joint 2 swings 27 degrees)
