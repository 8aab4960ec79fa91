"""The plant FMU's C API: independent instances, FMU states, reset, and misuse answered with errors."""

import ctypes
import json
import struct
import subprocess
import sys
from ctypes import POINTER, c_double

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    free,
)

JOINTS = range(1, 8)
STEP = 9.8 / 9664


def outputs(fmu):
    return fmu.getReal([fmu.vr[f"q[{i}]"] for i in JOINTS] + [fmu.vr[f"qd[{i}]"] for i in JOINTS])


def run(fmu, steps, t0=0.0, tau=(5.0, 30.0, 2.0, -10.0, 1.0, 2.0, 0.5)):
    fmu.setReal([fmu.vr[f"tau[{i}]"] for i in JOINTS], list(tau))
    out = []
    for k in range(steps):
        fmu.doStep(t0 + k * STEP, STEP)
        out.append(outputs(fmu))
    return np.array(out)


def close(fmu):
    fmu.terminate()
    fmu.freeInstance()


class Messages:
    """fmi2 callbacks that keep the logged messages."""

    def __init__(self):
        self.texts = []
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

    def _log(self, environment, name, status, category, message):
        self.texts.append(message.decode())

    @property
    def last(self):
        return self.texts[-1] if self.texts else ""


HEAVY = {"payload_mass": 8.0, "mass[7]": 2.0, "damping[2]": 5.0, "seed": 3, "platform_accel_rms": 0.4}


def test_instances_with_different_parameters_are_independent(plant_instance):
    alone_default = run(plant_instance("cs"), 200)
    alone_heavy = run(plant_instance("cs", HEAVY), 200)
    a, b = plant_instance("cs", name="a"), plant_instance("cs", HEAVY, name="b")
    try:
        interleaved = [(run(a, 1, k * STEP), run(b, 1, k * STEP)) for k in range(200)]
    finally:
        close(a)
        close(b)
    np.testing.assert_array_equal(np.vstack([x for x, _ in interleaved]), alone_default)
    np.testing.assert_array_equal(np.vstack([y for _, y in interleaved]), alone_heavy)
    assert np.max(np.abs(alone_default - alone_heavy)) > 1e-3  # and the parameters do matter


def test_fmu_state_get_set_and_serialize_round_trip(plant_instance):
    fmu = plant_instance("cs", HEAVY)
    other = plant_instance("cs")  # default parameters: the state brings its own
    try:
        run(fmu, 100)
        state = fmu.getFMUstate()
        continued = run(fmu, 100, 100 * STEP)
        fmu.setFMUstate(state)
        np.testing.assert_array_equal(run(fmu, 100, 100 * STEP), continued)

        serialized = fmu.serializeFMUstate(state)
        fmu.freeFMUstate(state)
        restored = other.deSerializeFMUstate(serialized)
        other.setFMUstate(restored)
        other.freeFMUstate(restored)
        np.testing.assert_array_equal(run(other, 100, 100 * STEP), continued)
        assert other.getReal([other.vr["payload_mass"]]) == [HEAVY["payload_mass"]]
    finally:
        close(fmu)
        close(other)


def test_reset_reproduces_the_first_run_bit_for_bit(plant_instance):
    fmu = plant_instance("cs", HEAVY)
    try:
        first = run(fmu, 300)
        fmu.terminate()
        fmu.reset()
        assert fmu.getReal([fmu.vr["payload_mass"]]) == [0.0]  # back to start values
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        for name, value in HEAVY.items():
            (fmu.setInteger if name == "seed" else fmu.setReal)([fmu.vr[name]], [value])
        fmu.exitInitializationMode()
        np.testing.assert_array_equal(run(fmu, 300), first)
    finally:
        close(fmu)


def error_message(messages, call):
    """Run `call`, expect fmi2Error, return the logged message."""
    with pytest.raises(FMICallException):
        call()
    return messages.last


def test_misuse_is_answered_with_an_error_and_a_message(plant_instance):
    messages = Messages()
    fmu = plant_instance("cs", callbacks=messages.callbacks)
    vr = fmu.vr
    cases = [
        (lambda: fmu.setReal([999], [1.0]), "value reference 999 is not a Real variable"),
        (lambda: fmu.getInteger([vr["q[1]"]]), "value reference 1 is not an Integer variable"),
        (lambda: fmu.getBoolean([vr["seed"]]), "is not a Boolean variable"),
        (lambda: fmu.setReal([vr["q[1]"]], [0.0]), "q[1] cannot be set"),
        (lambda: fmu.setReal([vr["payload_mass"]], [1.0]), "parameter payload_mass is fixed"),
        (lambda: fmu.setReal([vr["tau[3]"]], [float("nan")]), "tau[3] must be finite"),
        (lambda: fmu.setReal([vr["tau[5]"]], [float("inf")]), "tau[5] must be finite"),
        (lambda: fmu.setupExperiment(startTime=0.0), "fmi2SetupExperiment: not allowed in step mode"),
        (lambda: fmu.doStep(1.0, STEP), "is not the FMU time"),
        (lambda: fmu.doStep(0.0, -STEP), "step size >= 0"),
    ]
    try:
        for call, expected in cases:
            assert expected in error_message(messages, call)
            # an error leaves the instance in the error state, a reset brings it back
            assert "not allowed in the error state" in error_message(messages, lambda: fmu.doStep(0.0, STEP))
            fmu.reset()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
    finally:
        fmu.freeInstance()


def test_parameters_are_checked_at_initialization(plant_instance):
    messages = Messages()
    fmu = plant_instance("cs", callbacks=messages.callbacks)
    try:
        fmu.terminate()
        fmu.reset()
        for name, value, expected in [("mass[1]", -1.0, "mass[1] = -1 is below its minimum 0"),
                                      ("platform_tilt_max", 2.0, "above its maximum 0.5")]:
            fmu.enterInitializationMode()
            assert expected in error_message(messages, lambda n=name, v=value: fmu.setReal([fmu.vr[n]], [v]))
            fmu.reset()
        assert "n_substeps = 0 is outside" in error_message(
            messages, lambda: fmu.setInteger([fmu.vr["n_substeps"]], [0]))
        fmu.reset()
        fmu.enterInitializationMode()
        fmu.setReal([fmu.vr["platform_f_min"], fmu.vr["platform_f_max"]], [6.0, 2.0])
        assert "must not exceed platform_f_max" in error_message(messages, fmu.exitInitializationMode)
    finally:
        fmu.freeInstance()


def test_a_diverging_state_discards_the_step_and_the_simulation_can_terminate(plant_instance):
    from fmpy.fmi2 import fmi2Discard, fmi2LastSuccessfulTime

    messages = Messages()
    fmu = plant_instance("cs", {"tau[6]": 1e300, "n_substeps": 1}, callbacks=messages.callbacks)
    steps = 0
    try:
        with pytest.raises(FMICallException) as failed:
            for k in range(10):
                before = outputs(fmu)
                fmu.doStep(k * STEP, STEP)
                steps += 1
        assert failed.value.status == fmi2Discard
        assert "not finite" in messages.last or "non-finite" in messages.last
        assert "[6]" in messages.last or "joint" in messages.last
        # FMI 2.0: after fmi2Discard the values are those of the last successful time, and fmi2Terminate works
        assert fmu.getRealStatus(fmi2LastSuccessfulTime) == steps * STEP
        assert outputs(fmu) == before
        fmu.terminate()
    finally:
        fmu.freeInstance()


def test_terminate_after_an_error_is_refused_as_fmi2_has_it(plant_instance):
    messages = Messages()
    fmu = plant_instance("cs", callbacks=messages.callbacks)
    try:
        error_message(messages, lambda: fmu.setReal([999], [1.0]))
        assert "fmi2Terminate: not allowed in the error state" in error_message(messages, fmu.terminate)
        fmu.reset()  # fmi2Reset and fmi2FreeInstance are what the standard allows after fmi2Error
    finally:
        fmu.freeInstance()


def test_me_checks_call_order_and_states(plant_instance):
    messages = Messages()
    fmu = plant_instance("me", callbacks=messages.callbacks)
    x = np.zeros(14)
    x[1] = np.nan
    try:
        assert "state q[2] is not finite" in error_message(
            messages, lambda: fmu.setContinuousStates(x.ctypes.data_as(POINTER(c_double)), 14))
        fmu.reset()
        assert "not allowed in the instantiated state" in error_message(
            messages, lambda: fmu.setTime(0.0))
        fmu.reset()
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        assert "nx is 3, the model has 14" in error_message(
            messages, lambda: fmu.getDerivatives(x.ctypes.data_as(POINTER(c_double)), 3))
    finally:
        fmu.freeInstance()


# What the child-process scripts below start with: the plant's library (argv[1]), its GUID (argv[2])
# and callbacks whose logger stays silent.
_LOAD_PLANT = r"""
import sys
from ctypes import *
lib = CDLL(sys.argv[1])
guid = sys.argv[2].encode()
Logger = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
log = Logger(lambda *args: None)
class Callbacks(Structure):
    _fields_ = [("logger", Logger), ("allocate", c_void_p), ("free", c_void_p), ("step", c_void_p),
                ("env", c_void_p)]
callbacks = Callbacks(log, None, None, None, None)
lib.fmi2Instantiate.restype = c_void_p
lib.fmi2Instantiate.argtypes = [c_char_p, c_int, c_char_p, c_char_p, c_void_p, c_int, c_int]
"""

def _run_on_plant(script, plant_unzipped, timeout):
    """Run `script` (after _LOAD_PLANT) in a child process on the plant's library; return what it printed."""
    guid = read_model_description(str(plant_unzipped)).guid
    library = plant_unzipped / "binaries" / "linux64" / "iiwa14.so"
    completed = subprocess.run([sys.executable, "-c", script, str(library), guid], capture_output=True,
                               text=True, timeout=timeout)
    assert completed.returncode == 0, completed.stderr
    return completed.stdout


# The calls that hand raw pointers to the FMU run in a child process, so that a crash fails one test and
# nothing else. It prints the status of each call as JSON.
_RAW_CALLS = _LOAD_PLANT + r"""
import ctypes
import json
import struct
for name in ("fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2GetReal",
             "fmi2SetReal", "fmi2DoStep", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2SerializedFMUstateSize",
             "fmi2DeSerializeFMUstate", "fmi2SetDebugLogging", "fmi2FreeInstance", "fmi2Reset", "fmi2SetTime"):
    getattr(lib, name).argtypes = None
result = {}
result["null callbacks"] = lib.fmi2Instantiate(b"p", 1, guid, b"", None, 0, 0)
result["wrong guid"] = lib.fmi2Instantiate(b"p", 1, b"{0}", b"", byref(callbacks), 0, 0)
result["empty name"] = lib.fmi2Instantiate(b"", 1, guid, b"", byref(callbacks), 0, 0)
lib.fmi2FreeInstance(None)
c = c_void_p(lib.fmi2Instantiate(b"p", 1, guid, b"", byref(callbacks), 0, 0))
vr = (c_uint * 1)(1)
value = (c_double * 1)()
result["null component"] = lib.fmi2GetReal(None, vr, c_size_t(1), value)
lib.fmi2SetupExperiment(c, 0, c_double(0), c_double(0), 0, c_double(0))
lib.fmi2EnterInitializationMode(c)
lib.fmi2ExitInitializationMode(c)
result["GetReal NULL vr"] = lib.fmi2GetReal(c, None, c_size_t(1), value)
lib.fmi2Reset(c)
result["GetReal NULL value"] = lib.fmi2GetReal(c, vr, c_size_t(1), None)
lib.fmi2Reset(c)
result["GetReal n=0 NULL"] = lib.fmi2GetReal(c, None, c_size_t(0), None)
result["SetFMUstate NULL"] = lib.fmi2SetFMUstate(c, None)
lib.fmi2Reset(c)
foreign = create_string_buffer(4096)
result["SetFMUstate foreign"] = lib.fmi2SetFMUstate(c, foreign)
lib.fmi2Reset(c)
size = c_size_t()
state = c_void_p()
lib.fmi2GetFMUstate(c, byref(state))
lib.fmi2SerializedFMUstateSize(c, state, byref(size))
result["DeSerialize short"] = lib.fmi2DeSerializeFMUstate(c, foreign, c_size_t(size.value - 8), byref(state))
lib.fmi2Reset(c)
result["DeSerialize garbage"] = lib.fmi2DeSerializeFMUstate(c, foreign, size, byref(state))
lib.fmi2Reset(c)
result["GetFMUstate NULL"] = lib.fmi2GetFMUstate(c, None)
lib.fmi2Reset(c)
result["SetDebugLogging NULL categories"] = lib.fmi2SetDebugLogging(c, 1, c_size_t(2), None)
lib.fmi2Reset(c)
result["SetTime on a CS instance"] = lib.fmi2SetTime(c, c_double(0.0))
lib.fmi2FreeInstance(c)
print(json.dumps(result))
"""


def test_raw_pointer_misuse_never_crashes(plant_unzipped):
    result = json.loads(_run_on_plant(_RAW_CALLS, plant_unzipped, timeout=60))
    for name in ("null callbacks", "wrong guid", "empty name"):
        assert result.pop(name) is None, name
    assert result.pop("GetReal n=0 NULL") == 0
    assert result == {name: 3 for name in result}  # every other call: fmi2Error


_CYCLES = _LOAD_PLANT + r"""
def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096
def cycle():
    c = c_void_p(lib.fmi2Instantiate(b"plant", 1, guid, b"", byref(callbacks), 0, 0))
    lib.fmi2SetupExperiment(c, 0, c_double(0), c_double(0), 0, c_double(0))
    lib.fmi2EnterInitializationMode(c)
    lib.fmi2ExitInitializationMode(c)
    lib.fmi2DoStep(c, c_double(0), c_double(1e-3), 1)
    state = c_void_p()
    lib.fmi2GetFMUstate(c, byref(state))
    size = c_size_t()
    lib.fmi2SerializedFMUstateSize(c, state, byref(size))
    buffer = create_string_buffer(size.value)
    lib.fmi2SerializeFMUstate(c, state, buffer, size)
    copy = c_void_p()
    lib.fmi2DeSerializeFMUstate(c, buffer, size, byref(copy))
    lib.fmi2FreeFMUstate(c, byref(state))
    lib.fmi2FreeFMUstate(c, byref(copy))
    lib.fmi2DoStep(c, c_double(0), c_double(1.0), 1)  # an error: the message path runs too
    lib.fmi2FreeInstance(c)
for _ in range(200):
    cycle()
before = rss()
for _ in range(1000):
    cycle()
print(rss() - before)
"""


def test_a_thousand_instantiate_free_cycles_do_not_grow_memory(plant_unzipped):
    growth = int(_run_on_plant(_CYCLES, plant_unzipped, timeout=120))
    assert growth < 64 * 1024  # one leaked instance per cycle would be > 3 MB


def test_variable_communication_steps_land_on_the_points_asked_for(plant_instance):
    import iiwa as P
    from fmpy.fmi2 import fmi2LastSuccessfulTime
    from iiwa import IIWA, dynamics_functions

    gravity = dynamics_functions()["generalized_gravity"](IIWA.home, P.parameter_vector("drake"))
    tau = np.array(gravity).ravel() + [4.0, 8.0, 3.0, 5.0, 1.0, 1.5, 0.5]  # a gentle torque step from rest
    uniform, varying = plant_instance("cs"), plant_instance("cs")
    try:
        run(uniform, 400, tau=tau)
        steps = np.random.default_rng(4).uniform(0.2, 1.8, 400) * STEP
        steps *= 400 * STEP / steps.sum()
        varying.setReal([varying.vr[f"tau[{i}]"] for i in JOINTS], list(tau))
        t = 0.0
        for h in steps:
            varying.doStep(t, h)
            t += h
            assert varying.getRealStatus(fmi2LastSuccessfulTime) == t
        np.testing.assert_allclose(outputs(varying), outputs(uniform), rtol=0, atol=1e-8)
    finally:
        close(uniform)
        close(varying)


def _serialized(fmu):
    state = fmu.getFMUstate()
    data = bytes(fmu.serializeFMUstate(state))
    fmu.freeFMUstate(state)
    return data


def _offset_of(plant_instance, name, a, b, size):
    """Where `name` (a field of `size` bytes, aligned to its size) sits in a serialized state: the bytes that
    differ between two states that differ in it."""
    first, second = plant_instance("cs", {name: a}), plant_instance("cs", {name: b})
    try:
        x, y = _serialized(first), _serialized(second)
    finally:
        close(first)
        close(second)
    differ = [k for k in range(len(x)) if x[k] != y[k]]
    assert differ and differ[-1] - differ[0] < size, differ  # one field
    return differ[0] - differ[0] % size, x


@pytest.mark.parametrize("n_substeps", [0, 200000])
def test_a_saved_state_is_checked_in_full_not_just_its_header(plant_instance, n_substeps):
    offset, good = _offset_of(plant_instance, "n_substeps", 4, 7, 4)
    bad = bytearray(good)
    bad[offset:offset + 4] = n_substeps.to_bytes(4, "little", signed=True)
    messages = Messages()
    fmu = plant_instance("cs", callbacks=messages.callbacks)
    try:
        expected = f"n_substeps = {n_substeps} is outside [1, 100000]"
        assert expected in error_message(messages, lambda: fmu.deSerializeFMUstate(bytes(bad)))
        assert "fmi2DeSerializeFMUstate" in messages.last
        fmu.reset()
        # the same check on fmi2SetFMUstate, for a state changed in memory
        state = fmu.deSerializeFMUstate(good)
        size = len(good)
        buffer = (ctypes.c_char * size).from_address(state.value)
        buffer[offset:offset + 4] = bytes(bad[offset:offset + 4])
        assert expected in error_message(messages, lambda: fmu.setFMUstate(state))
        fmu.reset()
        fmu.freeFMUstate(state)
        restored = fmu.deSerializeFMUstate(good)  # the untouched state is still accepted
        fmu.setFMUstate(restored)
        fmu.freeFMUstate(restored)
        assert fmu.getInteger([fmu.vr["n_substeps"]]) == [4]
    finally:
        fmu.freeInstance()


def test_a_saved_state_with_impossible_parameters_is_refused(plant_instance):
    I_zz = _inertia(3)["I_zz[3]"]
    offset, good = _offset_of(plant_instance, "I_zz[3]", I_zz, 1.001 * I_zz, 8)
    bad = bytearray(good)
    bad[offset:offset + 8] = struct.pack("<d", 0.0)
    messages = Messages()
    fmu = plant_instance("cs", callbacks=messages.callbacks)
    try:
        assert "link 3: the inertia tensor" in error_message(messages, lambda: fmu.deSerializeFMUstate(bytes(bad)))
        bad[offset:offset + 8] = struct.pack("<d", float("nan"))
        fmu.reset()
        assert "I_zz[3] is not finite" in error_message(messages, lambda: fmu.deSerializeFMUstate(bytes(bad)))
    finally:
        fmu.freeInstance()


def _inertia(link, set_name="drake"):
    import iiwa as P

    p = P.parameter_vector(set_name)
    names = ("I_xx", "I_yy", "I_zz", "I_xy", "I_xz", "I_yz")
    return {f"{n}[{link}]": float(p[P.INDEX[f"{n}[{link}]"]]) for n in names}


@pytest.mark.parametrize("changes, expected", [
    # a link without mass may hold any positive semi-definite inertia (a lumped one), not this
    ({"mass[2]": 0.0, "I_xy[2]": 10.0}, "link 2: mass[2] = 0 and the inertia tensor"),
    ({"I_xy[4]": 0.05}, "link 4: the inertia tensor (I_xx[4], I_yy[4], I_zz[4], I_xy[4], I_xz[4], I_yz[4])"),
    ({"I_zz[4]": 0.0}, "is not positive definite"),
    # principal moments 0.033, 0.0333, 0.07: positive definite, but 0.07 > 0.033 + 0.0333
    ({"I_zz[1]": 0.07}, "link 1: the principal moments of the inertia tensor"),
    # a rotated tensor whose eigenvalues (0.01, 0.01, 0.03) break the inequality only off the axes
    ({"I_xx[6]": 0.02, "I_yy[6]": 0.02, "I_zz[6]": 0.01, "I_xy[6]": 0.01, "I_xz[6]": 0.0, "I_yz[6]": 0.0},
     "violate the triangle inequality"),
])
def test_physically_impossible_inertial_parameters_are_refused_at_initialization(plant_instance, changes,
                                                                                 expected):
    messages = Messages()
    fmu = plant_instance("cs", callbacks=messages.callbacks)
    try:
        fmu.terminate()
        fmu.reset()
        fmu.enterInitializationMode()
        fmu.setReal([fmu.vr[n] for n in changes], list(changes.values()))
        assert expected in error_message(messages, fmu.exitInitializationMode)
        assert "fmi2ExitInitializationMode" in messages.last
    finally:
        fmu.freeInstance()


@pytest.mark.parametrize("set_name", ["drake", "ifl_camp"])
def test_the_published_inertial_sets_pass_the_physical_checks(plant_instance, set_name):
    import iiwa as P

    p = P.parameter_vector(set_name, armature=0.5)
    fmu = plant_instance("cs", {parameter.name: float(value) for parameter, value in zip(P.PARAMETERS, p)})
    try:
        run(fmu, 5)
    finally:
        close(fmu)


def test_a_link_without_mass_passes_the_physical_checks(plant_instance):
    """Mass 0 with a positive semi-definite inertia (a frame, or a lumped inertia as the Robotics Toolbox's Puma
    560 link 1) is what the arm file reader accepts; the plant accepts it too and steps."""
    for changes in ({"mass[3]": 0.0}, {"mass[3]": 0.0, "I_xx[3]": 0.0, "I_yy[3]": 0.0, "I_xy[3]": 0.0,
                                       "I_xz[3]": 0.0, "I_yz[3]": 0.0}):
        fmu = plant_instance("cs", changes)
        try:
            assert np.isfinite(run(fmu, 5)).all()
        finally:
            close(fmu)
