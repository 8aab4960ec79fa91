"""The native controller FMU runs the paper's experiment as the Python-backed one does, sample for sample."""

import numpy as np

from ilc_fmi.run import results
from ilc_fmi.run.simulate import simulate

Q_TOLERANCE = 1e-9  # rad
TAU_TOLERANCE = 1e-7  # N.m


def test_the_whole_ellipse_agrees_with_the_python_backed_controller(full_build, native_archives, tmp_path):
    """Every trial of `ellipse` (6, with their non-repetitive effects) and the floor: the plant's q and the
    controller's tau at every sample. The two compute the same operations in another order in places
    (CasADi's virtual machine against its generated C, scipy's filter against ours), so the numbers
    may differ in the last bits, and a closed loop carries such differences on: the tolerances bound
    that, far below the encoder's 1.7e-4 rad. Measured: 0 rad and 0 N.m, as numpy runs here and on its
    baseline paths (tests/cpu_dispatch.py) alike: at the reference's own step nothing is resampled, and
    the law, the Q-filter and the rnea round the same on both sides (tests/test_native_c_library.py). A
    difference that reached an encoder count would show as 1.7e-4 rad, so this holds while they do."""
    quiet = {"echo": lambda line: None, "plots": False, "compact": True}
    python = simulate(full_build["archive"]["ellipse"], out=tmp_path / "python", **quiet)
    native = simulate(native_archives["ellipse"], out=tmp_path / "native", **quiet)
    assert [t["trial"] for t in native["trials"]] == list(range(6)) == [t["trial"] for t in python["trials"]]

    worst = {"q": 0.0, "tau": 0.0}
    runs = [(f"trial_{k:03d}.npz", f"trial {k}") for k in range(6)] + [("floor.npz", "floor")]
    for name, label in runs:
        _, p = results.read_signals(tmp_path / "python" / name)
        _, n = results.read_signals(tmp_path / "native" / name)
        for signal in worst:
            difference = float(np.abs(p[signal] - n[signal]).max())
            worst[signal] = max(worst[signal], difference)
            assert difference <= (Q_TOLERANCE if signal == "q" else TAU_TOLERANCE), (label, signal, difference)
    for k in range(1, 7):  # the learning memories the two wrote
        memory = f"tau_ilc_{k:03d}.npy"
        assert np.abs(np.load(tmp_path / "python" / memory) - np.load(tmp_path / "native" / memory)).max() <= 1e-7
    print(f"native vs python over the ellipse: max |dq| {worst['q']:.2e} rad, max |dtau| {worst['tau']:.2e} N.m")
    assert python["trials"][3]["max_abs_error_deg"][1] < 0.5 * python["trials"][0]["max_abs_error_deg"][1]
