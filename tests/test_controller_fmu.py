"""ilc_controller.fmu: model description, fmpy runs against the Python law, errors, reset, cache, libcosim."""

import os
import subprocess
import sys

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
from iiwa import IIWA, PARAMETERS, dynamics_functions, parameter_vector

from ilc_fmi.fmu.controller import build_controller_fmu, resample
from ilc_fmi.fmu.controller.memory import write_memory
from ilc_fmi.laws import law
from ilc_fmi.task.reference_file import Reference, read_reference, write_reference

JOINTS = range(1, 8)
OUTPUTS = ("tau", "tau_id", "tau_fb", "tau_ilc", "e")


@pytest.fixture(scope="module")
def description(controller_fmu):
    return read_model_description(controller_fmu)


@pytest.fixture(scope="module")
def unzipped(controller_fmu, tmp_path_factory):
    return extract(controller_fmu, unzipdir=tmp_path_factory.mktemp("controller_fmu"))


class Controller:
    """One instance of the FMU in fmpy, addressed by variable names."""

    def __init__(self, description, unzipped):
        self.vars = {v.name: v for v in description.modelVariables}
        self.fmu = FMU2Slave(guid=description.guid, unzipDirectory=unzipped,
                             modelIdentifier=description.coSimulation.modelIdentifier, instanceName="controller")
        self.fmu.instantiate(loggingOn=True)

    def set(self, values):
        for name, value in values.items():
            v = self.vars[name]
            getattr(self.fmu, f"set{v.type}")([v.valueReference], [value])

    def set_vector(self, stem, values):
        self.fmu.setReal([self.vars[f"{stem}[{i}]"].valueReference for i in JOINTS], list(values))

    def get_vector(self, stem):
        return np.array(self.fmu.getReal([self.vars[f"{stem}[{i}]"].valueReference for i in JOINTS]))

    def outputs(self):
        return {stem: self.get_vector(stem) for stem in OUTPUTS}

    def start(self, q, qd, parameters=()):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(dict(parameters))
        self.set_vector("q", q)
        self.set_vector("qd", qd)
        self.fmu.exitInitializationMode()


@pytest.fixture
def controller(description, unzipped):
    c = Controller(description, unzipped)
    yield c
    c.fmu.freeInstance()


def fake_measurement(ref, n):
    """A plant that lags the reference a little: q = q_d - offset, qd = qd_d + offset."""
    offset = 0.01 * np.sin(0.05 * n + np.arange(1, 8))
    return ref.q_d[n] - offset, ref.qd_d[n] + 2 * offset


def run(controller, ref, parameters=()):
    """A whole trial as a master would run it; the outputs per sample, the last after terminate."""
    q, qd = fake_measurement(ref, 0)
    controller.start(q, qd, parameters)
    first = controller.outputs()
    rows = []
    for n in range(len(ref) - 1):
        controller.set_vector("q", fake_measurement(ref, n)[0])
        controller.set_vector("qd", fake_measurement(ref, n)[1])
        controller.fmu.doStep(n * ref.dt, ref.dt)
        rows.append(controller.outputs())
    controller.set_vector("q", fake_measurement(ref, len(ref) - 1)[0])
    controller.set_vector("qd", fake_measurement(ref, len(ref) - 1)[1])
    controller.fmu.terminate()
    rows.append(controller.outputs())
    return first, {stem: np.array([r[stem] for r in rows]) for stem in OUTPUTS}


def python_trial(ref, tau_ilc):
    """The law in this process. The FMU runs the same law.py and resampling on this process's numpy (one
    machine's paths on both sides, whatever the CPU); rtol 1e-13 leaves room for its serialized rnea."""
    tau_id = np.array(dynamics_functions()["rnea"].map(len(ref))(
        ref.q_d.T, ref.qd_d.T, ref.qdd_d.T, parameter_vector("drake"))).T
    gains = law.Gains(Kp=law.DEFAULT_KP, Kd=law.DEFAULT_KD, gamma=law.DEFAULT_GAMMA, tau_ilc_max=IIWA.tau_max)
    trial = law.Trial(ref.q_d, ref.qd_d, tau_id, tau_ilc, gains, ref.dt)
    samples = [trial.sample(n, *fake_measurement(ref, n)) for n in range(len(ref))]
    return trial, {stem: np.array([getattr(s, stem) for s in samples]) for stem in OUTPUTS}


def test_model_description_is_valid_and_complete(controller_fmu, description):
    assert validate_fmu(str(controller_fmu)) == []
    assert description.coSimulation.modelIdentifier == "ilc_controller"
    assert description.coSimulation.canHandleVariableCommunicationStepSize is False
    by_name = {v.name: v for v in description.modelVariables}
    for stem, causality, unit in [("q", "input", "rad"), ("qd", "input", "rad/s"), ("tau", "output", "N.m"),
                                  ("tau_id", "output", "N.m"), ("tau_fb", "output", "N.m"),
                                  ("tau_ilc", "output", "N.m"), ("e", "output", "rad"),
                                  ("Kp", "parameter", "N.m/rad"), ("Kd", "parameter", "N.m.s/rad"),
                                  ("gamma_weight", "parameter", "1"), ("tau_max", "parameter", "N.m")]:
        for i in JOINTS:
            v = by_name[f"{stem}[{i}]"]
            assert (v.causality, v.unit) == (causality, unit), v.name
            assert v.description
    for name, kind in [("gamma", "Real"), ("q_filter_cutoff", "Real"), ("tau_saturation", "Boolean"),
                       ("reference", "String"), ("memory_in", "String"), ("memory_out", "String"),
                       ("trial", "Integer"), ("learning_shift", "Integer")]:
        assert (by_name[name].type, by_name[name].causality) == (kind, "parameter")
    drake = parameter_vector("drake")
    for p, value in zip(PARAMETERS, drake):
        v = by_name[f"nominal.{p.name}"]
        assert (v.causality, v.unit) == ("parameter", p.unit)
        assert float(v.start) == pytest.approx(value, rel=1e-15, abs=1e-300)
    np.testing.assert_array_equal([float(by_name[f"tau_max[{i}]"].start) for i in JOINTS], IIWA.tau_max)
    ref = read_reference(controller_fmu.parent.parent / "controller_reference.csv")
    assert description.defaultExperiment.stepSize == repr(ref.dt)


def test_trial_in_fmpy_matches_the_python_law(controller, controller_reference, tmp_path):
    ref = read_reference(controller_reference)
    t = ref.time[:, None]
    tau_ilc = np.sin(2 * np.pi * t + np.arange(7)) * np.arange(1, 8)
    write_memory(tmp_path / "in.npy", tau_ilc)
    first, fmu = run(controller, ref, {"trial": 3, "memory_in": str(tmp_path / "in.npy"),
                                       "memory_out": str(tmp_path / "out.npy")})
    trial, expected = python_trial(ref, tau_ilc)
    for stem in OUTPUTS:
        np.testing.assert_allclose(fmu[stem], expected[stem], rtol=1e-13, atol=1e-12, err_msg=stem)
        np.testing.assert_allclose(first[stem], expected[stem][0], rtol=1e-13, atol=1e-12, err_msg=stem)
    np.testing.assert_allclose(fmu["tau"], fmu["tau_ilc"] + fmu["tau_id"] + fmu["tau_fb"], rtol=1e-13, atol=1e-12)
    np.testing.assert_array_equal(fmu["tau_ilc"], tau_ilc)
    np.testing.assert_allclose(np.load(tmp_path / "out.npy"), trial.next_tau_ilc(), rtol=1e-13, atol=1e-12)


def test_reset_then_next_trial_reads_the_memory(controller, controller_reference, tmp_path):
    ref = read_reference(controller_reference)
    memory = tmp_path / "tau_ilc_1.npy"
    _, trial0 = run(controller, ref, {"trial": 0, "memory_out": str(memory), "Kp[1]": 1.0})
    np.testing.assert_array_equal(trial0["tau_ilc"], 0.0)
    assert trial0["tau_fb"][0, 0] != 0.0
    learned = np.load(memory)
    shift = law.DEFAULT_LEARNING_SHIFT  # the delay-aware update: tau_ilc[n] learns from tau_fb[n + shift]
    np.testing.assert_allclose(learned[:-shift], law.DEFAULT_GAMMA * trial0["tau_fb"][shift:], rtol=1e-15)
    np.testing.assert_array_equal(learned[-shift:], 0.0)

    controller.fmu.reset()
    assert controller.get_vector("Kp")[0] == law.DEFAULT_KP[0]  # back to the start values
    _, trial1 = run(controller, ref, {"trial": 1, "memory_in": str(memory)})
    np.testing.assert_array_equal(trial1["tau_ilc"], learned)
    assert not (tmp_path / "tau_ilc_2.npy").exists()


def test_saturation_and_q_filter_options_in_the_fmu(controller, controller_reference, tmp_path):
    ref = read_reference(controller_reference)
    _, out = run(controller, ref, {"tau_saturation": True, "tau_max[2]": 30.0, "q_filter_cutoff": 5.0,
                                   "memory_out": str(tmp_path / "m.npy")})
    assert np.abs(out["tau"][:, 1]).max() == 30.0  # joint 2 holds the arm up: about 38 N.m wanted
    learned = np.load(tmp_path / "m.npy")[:, 1]
    np.testing.assert_allclose(learned + out["tau_id"][:, 1], -30.0, atol=1e-9)
    assert np.abs(learned).max() <= 30.0  # and the learned torque itself within the limit


def test_learned_torque_stays_within_the_torque_limit_in_the_fmu(controller, controller_reference, tmp_path):
    ref = read_reference(controller_reference)
    _, out = run(controller, ref, {"tau_max[2]": 3.0, "gamma": 50.0, "memory_out": str(tmp_path / "m.npy")})
    learned = np.load(tmp_path / "m.npy")
    assert np.abs(out["tau_fb"][:, 1]).max() * 50.0 > 3.0  # the plain update would pass the limit
    assert np.abs(learned[:, 1]).max() == 3.0


@pytest.mark.parametrize(
    ("parameters", "message"),
    [
        ({"trial": 1}, "trial 1 needs a learning memory: memory_in is empty"),
        ({"trial": 2, "memory_in": "{tmp}/none.npy"}, "{tmp}/none.npy: learning memory not found"),
        ({"trial": 1, "memory_in": "{tmp}/flat.npy"}, "{tmp}/flat.npy: learning memory must be 2-D"),
        ({"trial": 1, "memory_in": "{tmp}/empty.npy"}, "{tmp}/empty.npy: learning memory has no samples"),
        ({"trial": -1}, "trial = -1 must be >= 0"),
        ({"Kp[3]": -5.0}, "Kp[3] = -5.0 must be finite and non-negative"),
        ({"Kd[1]": float("nan")}, "Kd[1] = nan must be finite and non-negative"),
        ({"gamma": -1.0}, "gamma = -1.0 must be finite and non-negative"),
        ({"reference": "{tmp}/none.csv"}, "{tmp}/none.csv: cannot read the reference"),
        ({"nominal.mass[2]": float("inf")}, "nominal.mass[2] = inf must be finite"),
    ],
)
def test_bad_parameters_stop_initialisation_with_a_clear_message(controller, controller_reference, tmp_path,
                                                                capsys, parameters, message):
    np.save(tmp_path / "flat.npy", np.zeros(10))
    np.save(tmp_path / "empty.npy", np.zeros((0, 7)))
    values = {k: v.format(tmp=tmp_path) if isinstance(v, str) else v for k, v in parameters.items()}
    capsys.readouterr()
    with pytest.raises(FMICallException, match="fmi2ExitInitializationMode"):
        controller.start(*fake_measurement(read_reference(controller_reference), 0), values)
    assert message.format(tmp=tmp_path) in capsys.readouterr().out


@pytest.mark.parametrize(
    ("time", "step", "message"),
    [
        (0.0, 0.002, "communication step 0.002 s differs from this trial's fixed step 0.001 s, set by its first step"),
        (0.0, 0.001 * (1 + 1e-4), "differs from this trial's fixed step"),
        (0.0105, 0.001, "communication point 0.0105 s is not on the trial's grid"),
        (0.301, 0.001, "communication point 0.301 s is outside the reference [0, 0.3] s"),
    ],
)
def test_bad_steps_are_refused_and_leave_the_instance_usable(controller, controller_reference, capsys, time, step,
                                                             message):
    ref = read_reference(controller_reference)
    controller.start(*fake_measurement(ref, 0))
    controller.fmu.doStep(0.0, ref.dt * (1 - 8.4e-7))  # within tolerance: a step in whole nanoseconds
    capsys.readouterr()
    with pytest.raises(FMICallException, match="fmi2DoStep failed with status 2 [(]discard[)]"):
        controller.fmu.doStep(time, step)
    assert message in capsys.readouterr().out
    controller.fmu.doStep(ref.dt, ref.dt)  # the refused step changed nothing: the trial goes on


def test_first_step_must_start_the_trial(controller, controller_reference, capsys):
    controller.start(*fake_measurement(read_reference(controller_reference), 0))
    with pytest.raises(FMICallException, match="fmi2DoStep"):
        controller.fmu.doStep(0.005, 0.001)
    assert "the first communication point is 0.005 s: a trial starts at 0 s" in capsys.readouterr().out


def resampled(ref, h):
    """The reference on the grid n h, the way the FMU resamples it."""
    time = resample.grid(float(ref.time[-1]), h)
    return Reference(time, *resample.hermite5(ref.dt, ref.q_d, ref.qd_d, ref.qdd_d, time))


@pytest.mark.parametrize("h", [0.0005, 0.0007, 0.002])
def test_another_step_resamples_the_reference_and_learns_on_its_grid(controller, controller_reference, tmp_path, h):
    ref = read_reference(controller_reference)
    grid = resampled(ref, h)
    assert len(grid) == {0.0005: 601, 0.0007: 429, 0.002: 151}[h]
    tau_ilc = np.sin(2 * np.pi * grid.time[:, None] + np.arange(7))
    write_memory(tmp_path / "in.npy", tau_ilc)
    first, fmu = run(controller, grid, {"trial": 2, "memory_in": str(tmp_path / "in.npy"),
                                        "memory_out": str(tmp_path / "out.npy")})
    trial, expected = python_trial(grid, tau_ilc)
    for stem in OUTPUTS:
        np.testing.assert_allclose(fmu[stem], expected[stem], rtol=1e-13, atol=1e-12, err_msg=stem)
        np.testing.assert_allclose(first[stem], expected[stem][0], rtol=1e-13, atol=1e-12, err_msg=stem)
    np.testing.assert_allclose(np.load(tmp_path / "out.npy"), trial.next_tau_ilc(), rtol=1e-13, atol=1e-12)


def test_resampled_reference_is_consistent_and_passes_through_the_samples(controller_reference):
    ref = read_reference(controller_reference)  # 1 - cos swings: the exact motion is known
    fine = resampled(ref, 0.00025)
    amplitude, w = np.array([0.3, 0.3, 0.2, 0.3, 0.2, 0.3, 0.3]), 2 * np.pi * 0.5
    t = fine.time[:, None]
    np.testing.assert_allclose(fine.q_d, IIWA.home + amplitude * (1 - np.cos(w * t)), atol=1e-13)
    np.testing.assert_allclose(fine.qd_d, amplitude * w * np.sin(w * t), atol=1e-10)
    np.testing.assert_allclose(fine.qdd_d, amplitude * w**2 * np.cos(w * t), atol=1e-7)
    np.testing.assert_allclose(fine.q_d[::4], ref.q_d, rtol=0, atol=1e-15)  # through every reference sample
    # qd_d is the derivative of q_d: the trapezoidal rule gives back q_d from it
    from_qd = fine.q_d[0] + np.concatenate([np.zeros((1, 7)), np.cumsum(fine.qd_d[1:] + fine.qd_d[:-1], 0) * 1.25e-4])
    np.testing.assert_allclose(from_qd, fine.q_d, atol=1e-11)


def test_memory_from_another_grid_is_refused_naming_both(controller, controller_reference, tmp_path, capsys):
    ref = read_reference(controller_reference)
    write_memory(tmp_path / "native.npy", np.zeros((len(ref), 7)))  # 301 samples: the reference's 1 ms grid
    controller.start(*fake_measurement(ref, 0), {"trial": 1, "memory_in": str(tmp_path / "native.npy")})
    capsys.readouterr()
    with pytest.raises(FMICallException, match="fmi2DoStep"):
        controller.fmu.doStep(0.0, 0.002)
    assert (f"{tmp_path}/native.npy: learning memory has 301 samples, a grid of about 0.001 s, over the reference's "
            "0.3 s; this trial's grid is the host's step 0.002 s with 151 samples") in capsys.readouterr().out


def test_memory_of_another_length_is_refused_on_the_reference_grid(controller, controller_reference, tmp_path,
                                                                    capsys):
    ref = read_reference(controller_reference)
    np.save(tmp_path / "short.npy", np.zeros((10, 7)))
    controller.start(*fake_measurement(ref, 0), {"trial": 1, "memory_in": str(tmp_path / "short.npy")})
    with pytest.raises(FMICallException, match="fmi2DoStep"):
        controller.fmu.doStep(0.0, ref.dt)
    assert "short.npy: learning memory has 10 samples, a grid of about 0.0333333 s," in capsys.readouterr().out


def test_early_end_does_not_write_the_memory(controller, controller_reference, tmp_path, capsys):
    ref = read_reference(controller_reference)
    controller.start(*fake_measurement(ref, 0), {"memory_out": str(tmp_path / "m.npy")})
    for n in range(10):
        controller.fmu.doStep(n * ref.dt, ref.dt)
    capsys.readouterr()
    controller.fmu.terminate()  # a warning, not an error: the host stopped early, the model is fine
    assert "m.npy: not written, the trial is incomplete: 290 of 301 samples not computed" in capsys.readouterr().out
    assert not (tmp_path / "m.npy").exists()


def test_reference_parameter_replaces_the_bundled_one(controller, controller_reference, tmp_path):
    ref = read_reference(controller_reference)
    short = Reference(ref.time[:50], ref.q_d[:50] + 0.1, ref.qd_d[:50], ref.qdd_d[:50])
    write_reference(tmp_path / "short.csv", short)
    _, out = run(controller, short, {"reference": str(tmp_path / "short.csv"), "memory_out": str(tmp_path / "m.npy")})
    assert np.load(tmp_path / "m.npy").shape == (50, 7)
    _, expected = python_trial(short, np.zeros((50, 7)))
    np.testing.assert_allclose(out["tau"], expected["tau"], rtol=1e-13, atol=1e-12)


def test_build_is_cached_and_reproducible(controller_fmu, controller_reference, tmp_path):
    mtime = controller_fmu.stat().st_mtime_ns
    assert build_controller_fmu(controller_fmu.parent, controller_reference) == controller_fmu
    assert controller_fmu.stat().st_mtime_ns == mtime  # nothing changed: no work
    again = build_controller_fmu(tmp_path, controller_reference, force=True)
    assert again.read_bytes() == controller_fmu.read_bytes()
    again.write_bytes(b"damaged")
    assert build_controller_fmu(tmp_path, controller_reference).read_bytes() == controller_fmu.read_bytes()


def test_libcosim_runs_the_fmu(controller_fmu, description, controller_reference, tmp_path):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    ref = read_reference(controller_reference)
    vr = {v.name: v.valueReference for v in description.modelVariables}
    execution = CosimExecution.from_step_size(step_size=round(ref.dt * 1e9))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    slave = execution.add_local_slave(CosimLocalSlave(fmu_path=str(controller_fmu), instance_name="controller"))
    q, qd = ref.q_d[0] - 0.01, ref.qd_d[0]
    for i in JOINTS:
        execution.real_initial_value(slave, vr[f"q[{i}]"], float(q[i - 1]))
        execution.real_initial_value(slave, vr[f"qd[{i}]"], float(qd[i - 1]))
    execution.real_initial_value(slave, vr["Kd[1]"], 0.0)
    execution.string_initial_value(slave, vr["memory_out"], str(tmp_path / "m.npy"))
    assert execution.step(len(ref) - 1)
    tau_fb = observer.last_real_values(slave, [vr[f"tau_fb[{i}]"] for i in JOINTS])
    n = len(ref) - 2  # the last step computed sample N - 2 from the held inputs
    expected = np.array(law.DEFAULT_KP) * (ref.q_d[n] - q) + np.array(law.DEFAULT_KD) * (ref.qd_d[n] - qd)
    expected[0] = law.DEFAULT_KP[0] * (ref.q_d[n, 0] - q[0])
    np.testing.assert_allclose(tau_fb, expected, rtol=1e-12)
    del execution  # terminates the slave: the memory is written
    assert np.load(tmp_path / "m.npy").shape == (len(ref), 7)
    assert os.listdir(tmp_path) == ["m.npy"]


def test_fmu_runs_where_ilc_fmi_cannot_be_imported(controller_fmu, tmp_path):
    script = f"""
import sys
sys.modules["ilc_fmi"] = None  # any import of the project fails from here on
from fmpy import simulate_fmu
result = simulate_fmu({str(controller_fmu)!r}, output_interval=0.001,
                      start_values={{"memory_out": {str(tmp_path / "m.npy")!r}}})
print(len(result), result["tau[2]"][-1])
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[0] == "301"
    assert np.load(tmp_path / "m.npy").shape == (301, 7)
