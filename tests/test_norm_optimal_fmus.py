"""The norm-optimal law through the controller FMUs: the Python-backed and the native one agree sample by sample
and memory by memory (open loop on a short reference, on its grid and resampled; and on the ellipse's trials),
and on `ideal` and `ellipse` it comes within 1.2x of the floor in fewer trials than the pd law.

Cost, measured on a shared 2-core machine at a load of about 5: the open-loop cases take seconds; the ellipse's
agreement runs 3 trials with each FMU (60 s; 19 s at a load of 1); each convergence case runs 8 trials of each
law and the floor trial with the native controller (74 s on `ideal`, 102 s on `ellipse`; 26 s at a load of 1)."""

import numpy as np
import pytest
from test_native_controller import _ellipse_settings, _run_trial

from ilc_fmi.run import criteria
from ilc_fmi.run.simulate import simulate
from ilc_fmi.scenario.ssp import ScenarioError
from ilc_fmi.task.reference_file import read_reference

# N.m, as the pd law's two implementations agree (tests/test_native_controller.py); open loop the two differ by
# up to 9e-14 N.m in trial 0, on the reference's grid and at 1.5 ms, with numpy's BLAS kernel with or without
# fused multiply-adds alike
TAU_TOLERANCE = 1e-9
NORM_OPTIMAL = {"controller.law": "norm-optimal"}
TRIALS = 8


SHORT = dict(_ellipse_settings(), law="norm-optimal", norm_optimal_settled_start=True,
             norm_optimal_velocity_from_position=True,
             **{f"norm_optimal_armature[{i}]": a for i, a in enumerate((3.4, 3.4, 3.4, 3.4, 1.3, 1.2, 1.2), 1)},
             **{f"norm_optimal_r[{i}]": r for i, r in enumerate((0.1, 0.2, 0.05, 0.1, 0.3, 0.1, 1.0), 1)},
             **{f"norm_optimal_qe[{i}]": q for i, q in enumerate((1.0, 2.0, 1.0, 0.5, 1.0, 1.0, 1.0), 1)})


@pytest.mark.parametrize("step", [None, 1.5e-3])
def test_python_and_native_fmus_agree_open_loop(step, controller_fmu, native_controller_fmu, controller_reference,
                                                tmp_path):
    """Three trials each, with a deterministic measurement; at 1.5 ms the reference is resampled for the trial."""
    ref = read_reference(controller_reference)
    step = step or ref.dt
    for trial in range(3):
        results, memories = [], []
        for label, fmu in (("python", controller_fmu), ("native", native_controller_fmu)):
            settings = dict(SHORT, trial=trial, memory_in=str(tmp_path / f"{label}_{trial}.npy") if trial else "",
                            memory_out=str(tmp_path / f"{label}_{trial + 1}.npy"))
            if step != ref.dt:
                settings["reference"] = str(controller_reference)
            results.append(_run_trial(fmu, ref, settings, step))
            memories.append(np.load(tmp_path / f"{label}_{trial + 1}.npy"))
        np.testing.assert_allclose(results[1], results[0], rtol=0, atol=TAU_TOLERANCE)
        np.testing.assert_allclose(memories[1], memories[0], rtol=0, atol=TAU_TOLERANCE)
        assert np.abs(memories[0]).max() > 1.0  # it learns


def _run(archive, out, trials, overrides):
    return simulate(archive, out=out, trials=trials, echo=lambda line: None, warn=lambda line: None,
                    overrides=overrides, plots=False, compact=True)


def test_python_and_native_fmus_agree_on_three_ellipse_trials(full_build, native_archives, tmp_path):
    # The ellipse without its encoder's quantisation: the two Riccati solutions differ in the last bits (their
    # sums run in another order), and quantised, one position in 9665 samples may then fall on the other side
    # of a count and set the trials apart by a count's worth. Everything else of the ellipse stays.
    overrides = dict(NORM_OPTIMAL, **{"plant.encoder_resolution": "0", "trials.floor": "false"})
    found = {}
    for label, archive in (("python", full_build["archive"]["ellipse"]), ("native", native_archives["ellipse"])):
        summary = _run(archive, tmp_path / label, 3, overrides)
        found[label] = ([t["rms_all_deg"] for t in summary["trials"]],
                        [np.load(tmp_path / label / f"tau_ilc_{k:03d}.npy") for k in (1, 2, 3)])
    (python_rms, python_memories), (native_rms, native_memories) = found["python"], found["native"]
    np.testing.assert_allclose(native_rms, python_rms, rtol=1e-9)
    for python, native in zip(python_memories, native_memories):
        np.testing.assert_allclose(native, python, rtol=0, atol=TAU_TOLERANCE)
    assert python_rms[2] < 0.2 * python_rms[0]  # it learns, and fast


@pytest.mark.parametrize("name", ["ideal", "ellipse"])
def test_norm_optimal_reaches_the_floor_in_fewer_trials_than_pd(name, native_archives, tmp_path):
    reached = {}
    for law, overrides in (("pd", {}), ("norm-optimal", NORM_OPTIMAL)):
        summary = _run(native_archives[name], tmp_path / law, TRIALS, dict(overrides, **{"trials.floor": "true"}))
        rms = [t["rms_all_deg"] for t in summary["trials"]]
        reached[law] = criteria.trials_to_floor(rms, summary["floor"]["rms_all_deg"])
    assert reached["norm-optimal"] is not None
    assert reached["pd"] is None or reached["norm-optimal"] < reached["pd"]


@pytest.mark.parametrize("implementation", ["python", "native"])
def test_a_weight_the_law_cannot_use_is_refused_before_trial_0_with_one_line(implementation, full_build,
                                                                             native_archives, tmp_path):
    archive = (full_build["archive"] if implementation == "python" else native_archives)["ideal"]
    with pytest.raises(ScenarioError, match=r"controller\.norm_optimal_r\[2\] = 0\.0 must be finite and positive "
                                            r"for law = 'norm-optimal'"):
        _run(archive, tmp_path / "out", 1, dict(NORM_OPTIMAL, **{"controller.norm_optimal_r[2]": "0"}))
    assert not (tmp_path / "out").exists()

