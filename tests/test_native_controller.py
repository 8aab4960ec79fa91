"""ilc_controller_native.fmu against ilc_controller.fmu: the same variables, the same outputs sample by sample
and the same learning memories over several trials, the same messages; a valid FMU that runs without Python
in fmusim, resets, refuses FMU states, builds cached and reproducibly."""

import ctypes
import os
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path
from platform import machine

import numpy as np
import pytest
from fmi_hosts import build_host, host_tool, wine, zig
from fmpy import extract, read_csv, read_model_description, simulate_fmu
from fmpy.build import build_platform_binary
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2Discard, fmi2Error, fmi2Fatal, fmi2OK, fmi2Warning
from fmpy.validation import validate_fmu
from iiwa import PARAMETERS, parameter_vector

from ilc_fmi.files.toml_file import read_toml
from ilc_fmi.fmu import toolchain
from ilc_fmi.fmu.controller.native_build import build_native_controller_fmu
from ilc_fmi.run.fmu_log import fmu_log
from ilc_fmi.scenario.ssp import ScenarioError
from ilc_fmi.task.reference_file import Reference, read_reference, write_reference

ROOT = Path(__file__).resolve().parents[1]
# Native C against numpy, on any CPU. On the reference's own samples both compute the same sums in
# another order: 1e-9 N.m and 1e-12 rad hold (seen: below 1e-11 N.m). Where the controller resamples the
# reference to the host's step, q_d's derivatives are quintic Hermite sums of terms some 1e4 (qd_d) and
# 1e7 (qdd_d) times their value, whose rounding depends on numpy's BLAS kernel: 5.1e-9 relative on an
# AVX-512 CPU and here with OPENBLAS_CORETYPE=Sandybridge (test_native_c_library bounds it), which
# tau_id = M qdd_d + ... and Kd de carry into the torque as 1.3e-9 N.m there and 2.7e-9 N.m here. A closed
# loop carries such differences on without growing them: the plant's default quantises no encoder count.
TAU_TOLERANCE = 1e-9  # N.m
RESAMPLED_TAU_TOLERANCE = 1e-7  # N.m
E_TOLERANCE = 1e-12  # rad
JOINTS = range(1, 8)
OUTPUTS = ("tau", "tau_id", "tau_fb", "tau_ilc", "e")


@pytest.fixture(scope="module")
def native_fmu(native_controller_fmu):
    return native_controller_fmu


@pytest.fixture(scope="module")
def paper_step_reference(controller_reference, tmp_path_factory):
    """The session's reference sampled every 9.8 / 9664 s (the paper's period, as the ellipse): on it a 1 ms and a
    2 ms host step both resample."""
    ref = read_reference(controller_reference)
    dt = 9.8 / 9664
    t = np.arange(int(ref.time[-1] / dt) + 1) * dt
    columns = [np.array([np.interp(t, ref.time, signal[:, i]) for i in range(7)]).T
               for signal in (ref.q_d, ref.qd_d, ref.qdd_d)]
    path = tmp_path_factory.mktemp("paper_step") / "reference.csv"
    write_reference(path, Reference(t, *columns))
    return path


class Controller:
    """One instance of either controller FMU, with its messages kept (fmpy's logger callback)."""

    _count = 0

    def __init__(self, fmu):
        Controller._count += 1
        self.description = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}
        self.types = {v.name: v.type for v in self.description.modelVariables}
        self.name = f"controller{Controller._count}"
        self.log = fmu_log()
        self.log.own(self.name)
        unzipped = str(fmu) if Path(fmu).is_dir() else extract(str(fmu))
        self.fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=unzipped,
                             modelIdentifier=self.description.coSimulation.modelIdentifier, instanceName=self.name)
        self.fmu.instantiate(callbacks=self.log.callbacks, loggingOn=True)

    def message(self):
        return self.log.last(self.name)

    def set(self, values):
        for name, value in values.items():
            setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Boolean": self.fmu.setBoolean,
                      "String": self.fmu.setString}[self.types[name]]
            setter([self.vr[name]], [value])

    def joints(self, stem):
        return [self.vr[f"{stem}[{i}]"] for i in JOINTS]

    def start(self, settings):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(settings)

    def free(self):
        self.fmu.freeInstance()
        self.log.release(self.name)


def _measurement(ref, t):
    """q, qd at t: the reference with a deterministic perturbation, as an arm that tracks it imperfectly."""
    q = np.array([np.interp(t, ref.time, ref.q_d[:, i]) for i in range(7)]) + 0.01 * np.sin(3 * t + np.arange(7))
    qd = np.array([np.interp(t, ref.time, ref.qd_d[:, i]) for i in range(7)]) + 0.05 * np.cos(7 * t + np.arange(7))
    return list(q) + list(qd)


def _run_trial(fmu, ref, settings, step):
    """One whole trial open loop: every sample's outputs (rows: samples, columns: tau, tau_id, tau_fb, tau_ilc, e)."""
    c = Controller(fmu)
    inputs = c.joints("q") + c.joints("qd")
    outputs = [vr for stem in OUTPUTS for vr in c.joints(stem)]
    c.start(settings)
    c.fmu.setReal(inputs, _measurement(ref, 0.0))
    c.fmu.exitInitializationMode()
    rows = [c.fmu.getReal(outputs)]
    steps = int(ref.time[-1] / step + 1e-6)
    for n in range(steps):
        c.fmu.doStep(n * step, step)
        rows.append(c.fmu.getReal(outputs))
        c.fmu.setReal(inputs, _measurement(ref, (n + 1) * step))
    c.fmu.terminate()
    c.free()
    return np.array(rows)


def _ellipse_settings():
    """The [controller] settings of scenarios/ellipse.toml, as FMU start values."""
    scenario = read_toml(ROOT / "scenarios" / "ellipse.toml", 1 << 20, ScenarioError)["controller"]
    p = parameter_vector(scenario["nominal_set"])
    settings = {f"nominal.{parameter.name}": float(value) for parameter, value in zip(PARAMETERS, p)}
    for stem in ("Kp", "Kd"):
        settings.update({f"{stem}[{i}]": float(v) for i, v in zip(JOINTS, scenario[stem])})
    settings.update(gamma=float(scenario["gamma"]), learning_shift=int(scenario["learning_shift"]),
                    q_filter_cutoff=float(scenario["q_filter_cutoff"]))
    return settings


SATURATING = {"tau_saturation": True, "gamma": 0.8, **{f"gamma_weight[{i}]": w for i, w in
                                                       zip(JOINTS, (1.0, 0.5, 2.0, 0.0, 1.5, 0.7, 1.2))},
              **{f"tau_max[{i}]": m for i, m in zip(JOINTS, (20.0, 60.0, 15.0, 25.0, 3.0, 2.0, 1.0))},
              "q_filter_cutoff": 20.0}
SATURATING_LIMITS = [SATURATING[f"tau_max[{i}]"] for i in JOINTS]
CASES = {
    "defaults at the reference's step": ({}, None),
    "the ellipse's settings": (_ellipse_settings(), None),
    "saturation and per-joint gains": (SATURATING, None),
    "the ellipse's settings, 1 ms host step": (_ellipse_settings(), 1e-3),
    "saturation, 2 ms host step": (SATURATING, 2e-3),
    "an absurd gain (the learned torque overflows, then is clipped to tau_max)": ({"gamma": 1e308}, None),
}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # numpy in the Python-backed FMU
def test_trials_agree_with_the_python_fmu(case, controller_fmu, native_fmu, controller_reference,
                                          paper_step_reference, tmp_path):
    settings, step = CASES[case]
    tau_tolerance = TAU_TOLERANCE if step is None else RESAMPLED_TAU_TOLERANCE
    reference = controller_reference if step is None else paper_step_reference
    ref = read_reference(reference)
    step = step or ref.dt
    saturated = False
    for trial in range(3):
        results, memories = [], []
        for label, fmu in (("python", controller_fmu), ("native", native_fmu)):
            memory_in = str(tmp_path / f"{label}_{trial}.npy") if trial else ""
            memory_out = tmp_path / f"{label}_{trial + 1}.npy"
            trial_settings = dict(settings, trial=trial, memory_in=memory_in, memory_out=str(memory_out))
            if step != ref.dt:
                trial_settings["reference"] = str(reference)
            results.append(_run_trial(fmu, ref, trial_settings, step))
            memories.append(np.load(memory_out))
        python, native = results
        assert python.shape == native.shape == (int(ref.time[-1] / step + 1e-6) + 1, 35)
        tau_columns = slice(0, 28)
        np.testing.assert_allclose(native[:, tau_columns], python[:, tau_columns], rtol=0, atol=tau_tolerance)
        np.testing.assert_allclose(native[:, 28:], python[:, 28:], rtol=0, atol=E_TOLERANCE)
        np.testing.assert_allclose(memories[1], memories[0], rtol=0, atol=tau_tolerance)
        assert np.abs(memories[0]).max() > 0.0  # it learns
        if settings.get("tau_saturation"):
            saturated |= bool(np.any(np.abs(python[:, :7]) >= np.array(SATURATING_LIMITS) - 1e-12))
    if settings.get("tau_saturation"):
        assert saturated  # the case exercises the clipping



def test_model_description_is_valid_and_agrees_with_the_python_fmu(native_fmu, controller_fmu):
    assert validate_fmu(str(native_fmu)) == []
    native, python = read_model_description(str(native_fmu)), read_model_description(str(controller_fmu))
    assert native.coSimulation.modelIdentifier == "ilc_controller_native"
    assert native.modelExchange is None and not native.coSimulation.canGetAndSetFMUstate
    assert not native.coSimulation.needsExecutionTool
    fields = ("name", "valueReference", "type", "causality", "variability", "unit", "start", "min", "description")
    python_variables = [[getattr(v, f) for f in fields] for v in python.modelVariables]
    native_variables = [[getattr(v, f) for f in fields] for v in native.modelVariables]
    for a, b in zip(native_variables, python_variables):
        if a[2] == "Real":  # the start written with repr or %g: the same number
            a[6], b[6] = a[6] and float(a[6]), b[6] and float(b[6])  # outputs have none
            a[7], b[7] = a[7] and float(a[7]), b[7] and float(b[7])
        assert a == b
    assert len(native_variables) == len(python_variables)
    def units(description):
        exponents = ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")
        return {u.name: [getattr(u.baseUnit, e) for e in exponents] for u in description.unitDefinitions}

    assert units(native) == units(python)
    with zipfile.ZipFile(native_fmu) as z:
        names = set(z.namelist())
    assert {"resources/reference.csv", "documentation/index.html", "documentation/run_trials.py",
            "binaries/linux64/ilc_controller_native.so"} <= names


def _refusal(fmu, tmp_path, case):
    """Run `case` on a fresh instance; return (the status of the failing call, the last logged message)."""
    c = Controller(fmu)
    try:
        step = 1e-3
        settings = {"memory_out": str(tmp_path / f"{c.description.coSimulation.modelIdentifier}.npy")}
        if case == "unknown value reference":
            c.fmu.getReal([99999])
        if case == "bad gain":
            settings.update({"gamma": -1.0})
        if case == "bad per-joint gain":
            settings.update({"Kd[3]": float("nan")})
        if case == "a Q-filter slower than the trial":
            settings.update({"q_filter_cutoff": 1e-12})
        if case == "trial 1 without memory_in":
            settings.update(trial=1)
        if case == "missing memory":
            settings.update(trial=1, memory_in=str(tmp_path / "absent.npy"))
        if case == "memory of another grid":
            np.save(tmp_path / "other_grid.npy", np.zeros((151, 7)))
            settings.update(trial=1, memory_in=str(tmp_path / "other_grid.npy"))
        c.start(settings)
        c.fmu.exitInitializationMode()
        if case == "parameter set after initialization":
            c.set({"Kp[2]": 1.0})
        c.fmu.doStep(0.0, step)
        if case == "variable step":
            c.fmu.doStep(step, 2 * step)
        c.fmu.terminate()
        return fmi2OK, c.message()
    except FMICallException as error:  # fmpy raises on fmi2Discard and worse
        return error.status, c.message()
    finally:
        c.free()


REFUSALS = {  # case -> the call of the native FMU that refuses it
    "unknown value reference": "fmi2GetReal",
    "bad gain": "fmi2ExitInitializationMode",
    "bad per-joint gain": "fmi2ExitInitializationMode",
    "a Q-filter slower than the trial": "fmi2ExitInitializationMode",
    "trial 1 without memory_in": "fmi2ExitInitializationMode",
    "missing memory": "fmi2ExitInitializationMode",
    "memory of another grid": "fmi2DoStep",
    "parameter set after initialization": "fmi2SetReal",
    "variable step": "fmi2DoStep",
}


@pytest.mark.parametrize("case", list(REFUSALS))
def test_refusals_say_what_the_python_fmu_says_with_fmi2Error(case, controller_fmu, native_fmu, tmp_path):
    python_status, python_message = _refusal(controller_fmu, tmp_path, case)
    status, native_message = _refusal(native_fmu, tmp_path, case)
    assert status == fmi2Error, (status, native_message)
    # pythonfmu turns an exception into fmi2Fatal; a refused step is fmi2Discard there, to stay recoverable
    assert python_status == (fmi2Discard if REFUSALS[case] == "fmi2DoStep" else fmi2Fatal)
    # The same sentence, after the FMI function's name; the native FMU names its own model.
    expected = python_message.replace("of ilc_controller", "of ilc_controller_native")
    assert native_message == f"{REFUSALS[case]}: {expected}"


def test_step_refusal_names_the_expected_step(native_fmu, tmp_path):
    _, message = _refusal(native_fmu, tmp_path, "variable step")
    assert "differs from this trial's fixed step 0.001 s" in message


def test_reset_returns_every_variable_to_its_start_value(native_fmu, controller_reference):
    ref = read_reference(controller_reference)
    c = Controller(native_fmu)
    reals = [v for v in c.description.modelVariables if v.type == "Real" and v.start is not None]  # not outputs
    c.start({"Kp[1]": 1.0, "gamma": 0.1, "trial": 0, "tau_saturation": True, "memory_out": "x.npy",
             "learning_shift": 3, "nominal.mass[2]": 7.0})
    c.fmu.setReal(c.joints("q") + c.joints("qd"), _measurement(ref, 0.0))
    c.fmu.exitInitializationMode()
    c.fmu.doStep(0.0, ref.dt)
    c.fmu.reset()
    assert c.fmu.getReal([v.valueReference for v in reals]) == [float(v.start) for v in reals]
    assert c.fmu.getInteger([c.vr["learning_shift"], c.vr["trial"]]) == [2, 0]
    assert c.fmu.getBoolean([c.vr["tau_saturation"]]) == [False]
    assert c.fmu.getString([c.vr["memory_out"], c.vr["memory_in"], c.vr["reference"]]) == [b"", b"", b""]
    c.start({})  # and a trial runs after the reset
    c.fmu.exitInitializationMode()
    c.fmu.doStep(0.0, ref.dt)
    c.free()


def test_a_reset_reuses_the_reference_only_while_its_file_and_the_model_stay_the_same(native_fmu,
                                                                                     controller_reference, tmp_path):
    """The reference and tau_id of the last initialisation serve the next trial (no reading and no rnea
    over the whole reference again) only while the file holds the same bytes and the nominal model is
    the same; otherwise the new file or model is read, as a fresh instance would."""
    ref = read_reference(controller_reference)
    path = tmp_path / "reference.csv"
    write_reference(path, ref)

    def trial_start(c, settings):
        c.start({"reference": str(path), **settings})
        c.fmu.setReal(c.joints("q") + c.joints("qd"), _measurement(ref, 0.0))
        c.fmu.exitInitializationMode()
        c.fmu.doStep(0.0, ref.dt)
        values = c.fmu.getReal(c.joints("tau_id"))
        c.fmu.reset()
        return values

    def fresh(settings):
        c = Controller(native_fmu)
        values = trial_start(c, settings)
        c.free()
        return values

    c = Controller(native_fmu)
    first = trial_start(c, {})
    assert trial_start(c, {}) == first
    write_reference(path, Reference(ref.time, ref.q_d + 0.1, ref.qd_d, ref.qdd_d))
    moved = trial_start(c, {})
    assert moved != first and moved == fresh({})
    heavier = trial_start(c, {"nominal.mass[4]": 9.0})
    assert heavier != moved and heavier == fresh({"nominal.mass[4]": 9.0})
    path.write_text("time\n")
    with pytest.raises(FMICallException):
        trial_start(c, {})
    assert c.message().endswith("reference.csv: header is not 'time,q_d[1],...' with 22 columns")
    c.free()


def test_fmu_states_are_refused_with_a_message(native_fmu):
    c = Controller(native_fmu)
    with pytest.raises(FMICallException):
        c.fmu.getFMUState()
    assert c.message() == ("fmi2GetFMUstate: FMU states are not supported by this FMU "
                           "(canGetAndSetFMUstate=false)")
    c.free()


def test_a_host_that_sets_no_input_in_initialization_starts_on_the_reference(native_fmu, controller_fmu,
                                                                            controller_reference, tmp_path):
    """The inputs' start values are the bundled reference's first sample: a host that reads the first output
    before it set any input commands tau_id(0), as for an arm exactly on the reference, and then the trial of
    a host that sets them in initialization."""
    ref = read_reference(controller_reference)
    for fmu in (native_fmu, controller_fmu):
        description = read_model_description(str(fmu))
        start = {v.name: float(v.start) for v in description.modelVariables if v.causality == "input"}
        assert [start[f"q[{i}]"] for i in range(1, 8)] == list(ref.q_d[0])
        assert [start[f"qd[{i}]"] for i in range(1, 8)] == list(ref.qd_d[0])
    unzipped = Path(extract(str(native_fmu), str(tmp_path / "fmu")))
    host = build_host(tmp_path, False, Path(__file__).with_name("hosts") / "controller_host.c")
    measured = np.array([_measurement(ref, n * ref.dt) for n in range(len(ref))])
    on_reference = np.hstack([ref.q_d, ref.qd_d])

    def trial(inputs, *late):
        np.savetxt(tmp_path / "inputs.txt", inputs, fmt="%.17g")
        completed = subprocess.run(
            [str(host), str(unzipped / "binaries" / "linux64" / "ilc_controller_native.so"),
             read_model_description(str(native_fmu)).guid, (unzipped / "resources").as_uri(), repr(ref.dt),
             str(tmp_path / "inputs.txt"), "0", "-", "", str(tmp_path / "out.csv"), *late],
            capture_output=True, text=True, timeout=60)
        assert completed.returncode == 0, completed.stderr
        return np.loadtxt(tmp_path / "out.csv", delimiter=",")  # tau, then e

    late = trial(measured, "late")
    first = trial(on_reference)[0]  # what a host that set the reference's first sample gets
    np.testing.assert_array_equal(late[0], first)
    np.testing.assert_array_equal(late[0, 7:], np.zeros(7))  # e = 0: tau is tau_id(0) alone
    assert np.abs(late[0, :7]).max() < 200  # the arm held on the reference, not driven towards q = 0
    np.testing.assert_array_equal(late[1:], trial(measured)[1:])
    python = Controller(controller_fmu)  # the Python-backed FMU, initialized without an input set
    python.start({})
    python.fmu.exitInitializationMode()
    first_python = python.fmu.getReal(python.joints("tau") + python.joints("e"))
    python.free()
    # bit for bit on any CPU: e = 0, and tau_id(0) is CasADi's one expression evaluated in the same order by its
    # virtual machine and by its generated C (-ffp-contract=off), with the same libm in one process
    np.testing.assert_array_equal(first_python, late[0])


@pytest.mark.parametrize("which", ["native", "python"])
def test_terminating_before_the_end_warns_and_keeps_the_old_memory(which, native_fmu, controller_fmu,
                                                                   controller_reference, tmp_path):
    """A host stopped early (a user ending a run): fmi2Warning and the reason, the memory file left as it was.
    pythonfmu's fmi2Terminate returns fmi2OK whatever its slave logs, so the Python-backed FMU logs the warning
    with fmi2Warning as its status and returns fmi2OK."""
    ref = read_reference(controller_reference)
    memory = tmp_path / "memory.npy"
    np.save(memory, np.ones((len(ref), 7)))  # the memory an earlier trial wrote
    before = memory.read_bytes()
    c = Controller(native_fmu if which == "native" else controller_fmu)
    c.start({"memory_out": str(memory)})
    c.fmu.exitInitializationMode()
    for n in range(10):
        c.fmu.doStep(n * ref.dt, ref.dt)
    status = c.fmu.terminate()
    assert status == (fmi2Warning if which == "native" else fmi2OK)
    assert c.message().endswith(f"{memory}: not written, the trial is incomplete: 290 of 301 samples not computed "
                                "(first: sample 11, t = 0.011 s)")
    assert memory.read_bytes() == before
    c.free()


@pytest.mark.parametrize("which", ["native", "python"])
def test_declared_output_dependencies_are_what_the_code_does(which, native_fmu, controller_fmu,
                                                             controller_reference):
    """ModelStructure says no output depends on an input at a communication point; moving each input there
    moves no output. What a step computes from the inputs given before it: q[i] moves tau[i], tau_fb[i] and
    e[i]; qd[i] moves tau[i] and tau_fb[i]; nothing else (the documented per-joint law)."""
    fmu = native_fmu if which == "native" else controller_fmu
    description = read_model_description(str(fmu))
    outputs = [v.name for v in description.modelVariables if v.causality == "output"]
    assert [(u.variable.name, u.dependencies) for u in description.outputs] == [(name, []) for name in outputs]
    assert [u.variable.name for u in description.initialUnknowns] == outputs
    ref = read_reference(controller_reference)
    inputs = [f"{stem}[{i}]" for stem in ("q", "qd") for i in JOINTS]

    def run(perturbed):  # perturbed: step -> the input moved by 1e-3 before that step
        c = Controller(fmu)
        c.start({})
        c.fmu.exitInitializationMode()
        rows = []
        for n in range(len(inputs) + 1):
            values = dict(zip(inputs, _measurement(ref, n * ref.dt)))
            if n in perturbed:
                values[perturbed[n]] += 1e-3
            c.fmu.setReal([c.vr[name] for name in inputs], list(values.values()))
            c.fmu.doStep(n * ref.dt, ref.dt)
            rows.append(c.fmu.getReal([c.vr[name] for name in outputs]))
            c.fmu.setReal([c.vr[name] for name in inputs], [v + 0.1 for v in values.values()])
            assert c.fmu.getReal([c.vr[name] for name in outputs]) == rows[-1]  # no output moved
        c.free()
        return np.array(rows)

    base = run({})
    moved = run({n: name for n, name in enumerate(inputs)}) != base
    for n, name in enumerate(inputs):
        stem, joint = name.split("[")
        expected = {f"tau[{joint}", f"tau_fb[{joint}", f"e[{joint}"} if stem == "q" else \
            {f"tau[{joint}", f"tau_fb[{joint}"}
        assert {outputs[k] for k in np.flatnonzero(moved[n])} == expected, name
    assert not moved[len(inputs)].any()


def test_fmusim_runs_a_trial_without_python_like_fmpy(native_fmu, controller_reference, tmp_path):
    fmusim, why = host_tool("fmusim")
    if fmusim is None:
        pytest.skip(why)
    ref = read_reference(controller_reference)
    names = [f"{s}[{i}]" for s in ("q", "qd") for i in JOINTS]
    signals = np.zeros(len(ref), dtype=[("time", float)] + [(n, float) for n in names])
    signals["time"] = ref.time
    for k, t in enumerate(ref.time):
        for name, value in zip(names, _measurement(ref, t)):
            signals[name][k] = value
    inputs, output = tmp_path / "inputs.csv", tmp_path / "out.csv"
    with inputs.open("w") as f:
        f.write(",".join(["time", *names]) + "\n")
        for row in signals:
            f.write(",".join(repr(float(v)) for v in row) + "\n")
    stop = float(ref.time[-1])
    completed = subprocess.run([str(fmusim), "--interface-type", "cs", "--stop-time", repr(stop), "--output-interval",
                                repr(ref.dt), "--input-file", str(inputs), "--output-file", str(output),
                                str(native_fmu)], capture_output=True, text=True, timeout=120, env={"PATH": "/usr/bin"})
    assert completed.returncode == 0, completed.stderr + completed.stdout
    result = read_csv(str(output))
    expected = simulate_fmu(str(native_fmu), stop_time=stop, output_interval=ref.dt, input=signals)
    assert len(result) == len(expected) == len(ref)
    for stem in OUTPUTS:
        for i in JOINTS:
            # the same binary on the same inputs: equal but for the 16 digits fmusim writes
            np.testing.assert_allclose(result[f"{stem}[{i}]"], expected[f"{stem}[{i}]"], rtol=1e-15, atol=1e-12)
    assert np.ptp(result["tau[2]"]) > 1.0  # the controller acted


def test_build_is_cached_and_reproducible(native_fmu, controller_reference, tmp_path):
    messages = []
    started = time.perf_counter()
    again = build_native_controller_fmu(native_fmu.parent, controller_reference, progress=messages.append)
    assert again == native_fmu and messages == ["ilc_controller_native.fmu up to date"]
    assert time.perf_counter() - started < 5.0
    # Compiled afresh (an empty library cache) and forced: the same bytes as the session's build.
    fresh = build_native_controller_fmu(tmp_path / "a", controller_reference, force=True, progress=messages.append,
                                        cache_dir=tmp_path / "libraries")
    assert fresh.read_bytes() == native_fmu.read_bytes()
    forced = build_native_controller_fmu(native_fmu.parent, controller_reference, force=True,
                                         progress=messages.append)
    assert forced.read_bytes() == fresh.read_bytes()


def test_sources_build_with_fmpy_into_the_same_controller(native_fmu, controller_reference, tmp_path):
    unzipped = Path(extract(str(native_fmu), str(tmp_path / "unzipped")))
    shutil.rmtree(unzipped / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(unzipped, build_dir=tmp_path / "cmake")
    assert (unzipped / "binaries" / "linux64" / "ilc_controller_native.so").is_file()
    ref = read_reference(controller_reference)
    settings = dict(_ellipse_settings(), memory_out=str(tmp_path / "rebuilt.npy"))
    rebuilt = _run_trial(unzipped, ref, settings, ref.dt)
    settings["memory_out"] = str(tmp_path / "packed.npy")
    packed = _run_trial(native_fmu, ref, settings, ref.dt)
    memories = np.load(tmp_path / "rebuilt.npy"), np.load(tmp_path / "packed.npy")
    if machine() in ("x86_64", "AMD64"):  # no FMA to contract into without -march: bit for bit
        np.testing.assert_array_equal(rebuilt, packed)
        np.testing.assert_array_equal(*memories)
    else:  # CMake's compiler may fuse a * b + c where ours does not (-ffp-contract=off): last bits of the rnea
        np.testing.assert_allclose(rebuilt, packed, rtol=0, atol=TAU_TOLERANCE)
        np.testing.assert_allclose(*memories, rtol=0, atol=TAU_TOLERANCE)


def test_documented_fmpy_script_learns_with_the_native_controller(native_fmu, plant_fmu, tmp_path):
    with zipfile.ZipFile(native_fmu) as z:
        script, page = z.read("documentation/run_trials.py"), z.read("documentation/index.html").decode()
    for needle in ("What the controller does", "The trial loop, step by step", "What the host needs",
                   "Nothing but the FMU", "fmi2Error", "Simulink &mdash; <span class=\"untested\">Not tested</span>",
                   "A Modelica tool &mdash; <span class=\"untested\">Not tested</span>", "ilc_controller_native_fmu"):
        assert needle in page, needle
    (tmp_path / "run_trials.py").write_bytes(script)
    done = subprocess.run([sys.executable, "run_trials.py", str(native_fmu), str(plant_fmu), "3"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-1000:]
    rms = [float(line.split("RMS ")[1].split()[0]) for line in done.stdout.splitlines() if line.startswith("trial ")]
    assert len(rms) == 3 and rms[2] < rms[1] < rms[0], done.stdout


def test_bundled_reference_is_found_from_a_percent_encoded_resource_location(native_fmu, controller_reference,
                                                                             tmp_path):
    unzipped = Path(extract(str(native_fmu), str(tmp_path / "a folder with 100% of 'odd' names")))
    c = Controller(unzipped)  # fmpy hands file:///...a%20folder%20with%20100%25...
    c.start({})
    c.fmu.exitInitializationMode()
    c.fmu.doStep(0.0, read_reference(controller_reference).dt)
    assert c.fmu.getReal(c.joints("tau_id")) != [0.0] * 7
    c.free()


def _windows_path(path):
    """What Wine calls a path of this machine."""
    return "Z:" + str(path).replace("/", "\\")


def test_win64_binary_under_wine_runs_trials_like_linux64(native_fmu, controller_reference, tmp_path):
    wine_command, why = wine()
    if wine_command is None or zig()[0] is None:
        pytest.skip(why or zig()[1])
    unzipped = Path(extract(str(native_fmu), str(tmp_path / "fmu")))
    guid = read_model_description(str(native_fmu)).guid
    ref = read_reference(controller_reference)
    inputs = tmp_path / "inputs.txt"
    np.savetxt(inputs, np.array([_measurement(ref, n * ref.dt) for n in range(len(ref))]), fmt="%.17g")
    source = Path(__file__).with_name("hosts") / "controller_host.c"
    results = {}
    for platform in ("linux64", "win64"):
        windows = platform == "win64"
        host = build_host(tmp_path, windows, source)
        where = _windows_path if windows else str
        command = [*wine_command, str(host)] if windows else [str(host)]
        library = unzipped / "binaries" / platform / f"ilc_controller_native{'.dll' if windows else '.so'}"
        resources = f"file:///Z:{unzipped}/resources" if windows else (unzipped / "resources").as_uri()
        for trial in (0, 1):
            memory_in = where(tmp_path / f"{platform}_{trial}.npy") if trial else "-"
            output = tmp_path / f"{platform}_{trial}.csv"
            completed = subprocess.run(
                [*command, where(library), guid, resources, repr(ref.dt), where(inputs), str(trial), memory_in,
                 where(tmp_path / f"{platform}_{trial + 1}.npy"), where(output)],
                capture_output=True, text=True, timeout=120, env=dict(os.environ, WINEDEBUG="-all"))
            assert completed.returncode == 0, completed.stderr
            results[platform, trial] = np.loadtxt(output, delimiter=",")
    for trial in (0, 1):
        # glibc's and Windows' sin and cos may differ in the last bit inside the nominal rnea
        np.testing.assert_allclose(results["win64", trial][:, :7], results["linux64", trial][:, :7], rtol=0,
                                   atol=TAU_TOLERANCE)
        np.testing.assert_allclose(results["win64", trial][:, 7:], results["linux64", trial][:, 7:], rtol=0,
                                   atol=E_TOLERANCE)
        np.testing.assert_allclose(np.load(tmp_path / f"win64_{trial + 1}.npy"),
                                   np.load(tmp_path / f"linux64_{trial + 1}.npy"), rtol=0, atol=TAU_TOLERANCE)
    assert np.abs(results["linux64", 1][:, :7] - results["linux64", 0][:, :7]).max() > 0.0  # trial 1 learned


def test_calls_out_of_order_or_with_null_arguments_fail_with_a_message_and_never_crash(native_fmu):
    c = Controller(native_fmu)
    f, dll, one = c.fmu, c.fmu.dll, (ctypes.c_uint * 1)(c.vr["reference"])
    calls = [  # (what, call) on the instantiated FMU; each must return fmi2Error and log why
        ("a step before initialization", lambda: dll.fmi2DoStep(f.component, ctypes.c_double(0.0),
                                                                ctypes.c_double(1e-3), 0)),
        ("a NULL string", lambda: dll.fmi2SetString(f.component, one, 1, (ctypes.c_char_p * 1)(None))),
        ("a NULL value array", lambda: dll.fmi2GetString(f.component, one, 1, None)),
        ("terminate before initialization", lambda: dll.fmi2Terminate(f.component)),
        ("Model Exchange on a Co-Simulation FMU", lambda: dll.fmi2GetDerivatives(ctypes.c_void_p(f.component), None,
                                                                                 ctypes.c_size_t(0))),
    ]
    for what, call in calls:
        assert call() == fmi2Error, what
        assert c.message(), what
        f.reset()
    dll.fmi2FreeInstance(None)
    dll.fmi2Instantiate.restype = ctypes.c_void_p
    guid = c.description.guid.encode()
    c.log.own("me")
    assert dll.fmi2Instantiate(b"me", 0, guid, b"file:///nowhere", ctypes.byref(c.log.callbacks), 0, 1) is None
    assert c.log.last("me") == "fmi2Instantiate: Model Exchange is not supported: the FMU is Co-Simulation only"
    c.log.release("me")
    c.start({"reference": "/nonexistent.csv"})  # a failed initialization, then a reset and a good trial
    with pytest.raises(FMICallException):
        f.exitInitializationMode()
    assert c.message().endswith("/nonexistent.csv: cannot read the reference: No such file or directory")
    f.reset()
    c.start({})
    f.exitInitializationMode()
    f.doStep(0.0, 1e-3)
    f.terminate()
    c.free()


NUMBER_SHIM = """#include "law.h"
__attribute__((visibility("default"))) void t_format(double x, char *text) { law_format_number(x, text); }
"""


def test_numbers_in_messages_are_written_as_python_writes_them(tmp_path):
    for name in ("law.c", "law.h", "q_filter.c", "q_filter.h"):
        shutil.copy(ROOT / "fmu_src" / "controller" / name, tmp_path)
    shutil.copy(ROOT / "fmu_src" / "common" / "internal_names.h", tmp_path)
    (tmp_path / "variables.h").write_text("#define N_JOINTS 7\n")  # what law.h takes from the generated header
    (tmp_path / "shim.c").write_text(NUMBER_SHIM)
    library = tmp_path / "law.so"
    toolchain.compile_library(toolchain.NATIVE, tmp_path, ["shim.c", "law.c", "q_filter.c"], library)
    format_number = ctypes.CDLL(str(library)).t_format
    format_number.argtypes = (ctypes.c_double, ctypes.c_char_p)
    rng = np.random.default_rng(12)
    values = [0.0, -0.0, float("inf"), -float("inf"), float("nan"), 1.0, 400.0, 0.5, 0.1, 1e308, 1e-308, 5e-324,
              1e16, 9999999999999998.0, 1e15, 0.0001, 0.00001, 123456.789, -2.5, 9.8 / 9664, 2.0**53]
    values += list(rng.standard_normal(300) * 10.0 ** rng.integers(-30, 30, 300))
    values += [float(k) for k in rng.integers(-10**6, 10**6, 100)]
    text = ctypes.create_string_buffer(64)
    for x in values:
        format_number(x, text)
        assert text.value.decode() == repr(float(x)), x


def test_the_fmu_compliance_checker_finds_no_error(native_fmu, controller_reference, tmp_path):
    checker, why = host_tool("fmuCheck.linux64")
    if checker is None:
        pytest.skip(why)
    ref = read_reference(controller_reference)
    completed = subprocess.run([str(checker), "-h", repr(ref.dt), "-s", repr(float(ref.time[-1])), "-o",
                                str(tmp_path / "out.csv"), str(native_fmu)], capture_output=True, text=True,
                               timeout=120, cwd=tmp_path, env={"PATH": "/usr/bin"})
    report = completed.stdout + completed.stderr
    assert completed.returncode == 0, report
    assert "Simulation finished successfully" in report and "\t0 Error(s)" in report, report


def _closed_loop(controller_fmu, plant_fmu, ref, tmp_path, label, trials=3):
    """`trials` trials of the controller on the arm (armature the nominal model lacks): e of every sample."""
    c, plant = Controller(controller_fmu), Controller(plant_fmu)
    measured, torque = plant.joints("q") + plant.joints("qd"), plant.joints("tau")
    inputs, tau, e = c.joints("q") + c.joints("qd"), c.joints("tau"), c.joints("e")
    start = dict(zip((f"q0[{i}]" for i in JOINTS), ref.q_d[0]))
    start.update({f"armature[{i}]": a for i, a in zip(JOINTS, (3.4, 3.4, 3.4, 3.4, 1.3, 1.2, 1.2))})
    errors = []
    for k in range(trials):
        c.start({"trial": k, "memory_in": str(tmp_path / f"{label}_{k}.npy") if k else "",
                 "memory_out": str(tmp_path / f"{label}_{k + 1}.npy")})
        plant.start(start)
        c.fmu.setReal(inputs, plant.fmu.getReal(measured))
        plant.fmu.exitInitializationMode()
        c.fmu.exitInitializationMode()
        plant.fmu.setReal(torque, c.fmu.getReal(tau))
        for n in range(len(ref) - 1):
            plant.fmu.doStep(n * ref.dt, ref.dt)
            c.fmu.doStep(n * ref.dt, ref.dt)
            errors.append(c.fmu.getReal(e))
            plant.fmu.setReal(torque, c.fmu.getReal(tau))
            c.fmu.setReal(inputs, plant.fmu.getReal(measured))
        c.fmu.terminate()
        plant.fmu.terminate()
        c.fmu.reset()
        plant.fmu.reset()
    c.free()
    plant.free()
    return np.array(errors).reshape(trials, len(ref) - 1, 7)


def test_closed_loop_on_the_arm_agrees_with_the_python_fmu(controller_fmu, native_fmu, plant_fmu,
                                                           controller_reference, tmp_path):
    ref = read_reference(controller_reference)
    python = _closed_loop(controller_fmu, plant_fmu, ref, tmp_path, "python")
    native = _closed_loop(native_fmu, plant_fmu, ref, tmp_path, "native")
    np.testing.assert_allclose(native, python, rtol=0, atol=E_TOLERANCE)
    np.testing.assert_allclose(np.load(tmp_path / "native_3.npy"), np.load(tmp_path / "python_3.npy"), rtol=0,
                               atol=TAU_TOLERANCE)
    rms = np.sqrt(np.mean(native**2, axis=(1, 2)))
    assert rms[2] < rms[1] < rms[0]  # it learns
