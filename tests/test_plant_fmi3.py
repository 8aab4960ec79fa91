"""The FMI 3.0 edition iiwa14_fmi3.fmu: valid, the same interface as arrays, the same numbers as FMI 2.0, its
own sources rebuild, and the FMI 3.0 API checks what the FMI 2.0 one checks."""

import shutil
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.build import build_platform_binary
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from lxml import etree

SCHEMA = Path(fmpy.__file__).parent / "schema" / "fmi3"
START_2 = {"tau[2]": 30.0, "tau[4]": -10.0, "tau_saturation": True, "tau_max[2]": 20.0, "platform_accel_rms": 0.5,
           "platform_tilt_max": 0.02, "seed": 7, "trial": 2, "payload_mass": 2.0, "damping[3]": 1.5}
START_3 = {"tau": [0.0, 30.0, 0.0, -10.0, 0.0, 0.0, 0.0], "tau_saturation": True,
           "tau_max": [320.0, 20.0, 176.0, 176.0, 110.0, 40.0, 40.0], "platform_accel_rms": 0.5,
           "platform_tilt_max": 0.02, "seed": 7, "trial": 2, "payload_mass": 2.0,
           "damping": [0.5, 0.5, 1.5, 0.5, 0.5, 0.5, 0.5]}  # START_2's: damping[3] set, the others the file's


def test_fmpy_validation_finds_no_problems(plant_fmu3):
    assert validate_fmu(str(plant_fmu3)) == []


@pytest.mark.parametrize("member, schema", [("modelDescription.xml", "fmi3ModelDescription.xsd"),
                                            ("sources/buildDescription.xml", "fmi3BuildDescription.xsd")])
def test_descriptions_are_valid_against_the_fmi3_schema(plant_fmu3, member, schema):
    with zipfile.ZipFile(plant_fmu3) as archive:
        document = etree.fromstring(archive.read(member))
    xsd = etree.XMLSchema(file=str(SCHEMA / schema))
    assert xsd.validate(document), xsd.error_log


def test_interface_is_the_fmi2_one_with_arrays(plant_fmu, plant_fmu3):
    two, three = read_model_description(str(plant_fmu)), read_model_description(str(plant_fmu3))
    assert three.fmiVersion == "3.0" and three.modelExchange and three.coSimulation
    variables = {v.name: v for v in three.modelVariables}
    for name, causality, unit in (("tau", "input", "N.m"), ("q", "output", "rad"), ("qd", "output", "rad/s")):
        v = variables[name]
        assert (v.type, v.causality, [int(d.start) for d in v.dimensions]) == ("Float64", causality, [7])
        assert (v.unit or v.declaredType.unit) == unit
    # every FMI 2.0 scalar is an element of an FMI 3.0 variable of the same value reference block and type
    scalars = {}
    for v in three.modelVariables:
        size = int(v.dimensions[0].start) if v.dimensions else 1
        for k in range(size):
            scalars[v.valueReference + k] = (v.name, {"Float64": "Real", "Int32": "Integer"}.get(v.type, v.type))
    for v in two.modelVariables:
        name, kind = scalars[v.valueReference]
        assert kind == v.type and v.name.split("[")[0].replace("der(", "") == name.replace("der(", "").rstrip(")")
    assert len(scalars) == len(two.modelVariables) + 1  # and time, the independent variable
    assert [d.variable.name for d in three.derivatives] == ["der(q)", "der(qd)"]
    assert three.defaultExperiment.stopTime == two.defaultExperiment.stopTime


def _q(result, fmi3):
    return result["q"] if fmi3 else np.array([result[f"q[{i}]"] for i in range(1, 8)]).T


@pytest.mark.parametrize("fmi_type", ["CoSimulation", "ModelExchange"])
def test_fmi3_edition_equals_the_fmi2_edition(plant_fmu, plant_fmu3, fmi_type):
    common = dict(stop_time=0.5, output_interval=1e-3, fmi_type=fmi_type)
    two = simulate_fmu(str(plant_fmu), start_values=START_2, **common)
    three = simulate_fmu(str(plant_fmu3), start_values=START_3, **common)
    assert np.ptp(_q(two, False), axis=0)[1] > 0.05  # the arm moves
    # the same binary code on the same inputs; ME goes through fmpy's CVode in both
    np.testing.assert_allclose(_q(three, True), _q(two, False), rtol=0, atol=1e-12)


def test_rebuilt_from_its_sources_gives_identical_outputs(plant_fmu3, tmp_path):
    unzipped = Path(extract(str(plant_fmu3), str(tmp_path / "unzipped")))
    shutil.rmtree(unzipped / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(unzipped, build_dir=tmp_path / "cmake")
    assert (unzipped / "binaries" / "x86_64-linux" / "iiwa14_fmi3.so").is_file()
    rebuilt = simulate_fmu(str(unzipped), stop_time=0.3, output_interval=1e-3, start_values=START_3)
    original = simulate_fmu(str(plant_fmu3), stop_time=0.3, output_interval=1e-3, start_values=START_3)
    np.testing.assert_array_equal(rebuilt["q"], original["q"])


class Log:
    def __init__(self):
        self.texts = []

    def __call__(self, environment, status, category, message):
        self.texts.append(message.decode())


@pytest.fixture
def slave(plant_fmu3, tmp_path):
    from fmpy.fmi3 import FMU3Slave

    unzipped = extract(str(plant_fmu3), str(tmp_path / "fmu"))
    description = read_model_description(unzipped)
    made = []

    def make(start=None):
        log = Log()
        fmu = FMU3Slave(guid=description.guid, unzipDirectory=unzipped, modelIdentifier="iiwa14_fmi3",
                         instanceName="p")
        fmu.instantiate(logMessage=log)
        fmu.enterInitializationMode(startTime=0.0)
        vr = {v.name: v.valueReference for v in description.modelVariables}
        for name, value in (start or {}).items():
            (fmu.setInt32 if name == "n_substeps" else fmu.setFloat64)([vr[name]], value)
        fmu.exitInitializationMode()
        fmu.vr, fmu.log = vr, log
        made.append(fmu)
        return fmu

    yield make
    for fmu in made:
        fmu.freeInstance()


def test_fmu_state_round_trip_and_a_corrupted_state_is_refused(slave):
    fmu = slave()
    tau = [5.0, 30.0, 2.0, -10.0, 1.0, 2.0, 0.5]
    fmu.setFloat64([fmu.vr["tau"]], tau)
    step = 9.8 / 9664
    for k in range(50):
        fmu.doStep(k * step, step)
    state = fmu.getFMUState()
    for k in range(50, 100):
        fmu.doStep(k * step, step)
    after = fmu.getFloat64([fmu.vr["q"]], 7)
    serialized = bytes(fmu.serializeFMUState(state))
    fmu.setFMUState(state)
    for k in range(50, 100):
        fmu.doStep(k * step, step)
    assert fmu.getFloat64([fmu.vr["q"]], 7) == after
    fmu.freeFMUState(state)

    other = slave({"n_substeps": [7]})
    differ = [k for k, (a, b) in enumerate(zip(serialized, bytes(other.serializeFMUState(other.getFMUState()))))
              if a != b]
    n_substeps = bytearray(bytes(other.serializeFMUState(other.getFMUState())))
    offset = next(k for k in differ if n_substeps[k] == 7)
    n_substeps[offset:offset + 4] = (0).to_bytes(4, "little")
    with pytest.raises(FMICallException):
        other.deserializeFMUState(bytes(n_substeps))
    assert "n_substeps = 0 is outside [1, 100000]" in other.log.texts[-1]


def test_arrays_are_checked_and_divergence_is_a_discarded_step(slave):
    from fmpy.fmi3 import fmi3Discard

    fmu = slave({"n_substeps": [1]})
    with pytest.raises(FMICallException):
        fmu.setFloat64([fmu.vr["tau"]], [1.0, 2.0])  # an array of 7 takes 7 values
    assert "the variables hold 7 values, nValues is 2" in fmu.log.texts[-1]
    fmu.reset()
    fmu.enterInitializationMode(startTime=0.0)
    fmu.setInt32([fmu.vr["n_substeps"]], [1])
    fmu.exitInitializationMode()
    fmu.setFloat64([fmu.vr["tau"]], [0.0] * 5 + [1e300, 0.0])
    with pytest.raises(FMICallException) as failed:
        for k in range(10):
            fmu.doStep(k * 0.001, 0.001)
    assert failed.value.status == fmi3Discard
    assert "non-finite" in fmu.log.texts[-1] or "not finite" in fmu.log.texts[-1]
    fmu.terminate()  # allowed after fmi3Discard
