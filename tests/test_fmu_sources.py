"""Every C FMU's sources/ as a tool that imports source-code FMUs uses them: warning-free as C99 and as C++11,
with and without a function prefix, and two differently prefixed copies linked into one program."""

import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from ilc_fmi.task.reference_file import read_reference

WARNINGS = ["-Wall", "-Wextra", "-Wpedantic", "-Werror"]
LANGUAGES = {"C99": ("gcc", ["-x", "c", "-std=c99"]), "C++11": ("g++", ["-x", "c++", "-std=c++11"])}
STEPS = 300


def _compiler(name):
    path = shutil.which(name)
    if path is None:
        pytest.skip(f"{name} not installed")
    return path


def _unpack_sources(fmu, folder):
    with zipfile.ZipFile(fmu) as archive:
        for name in archive.namelist():
            if name.startswith("sources/"):
                (folder / Path(name).name).write_bytes(archive.read(name))
    return folder


@pytest.fixture(scope="module")
def fmus(plant_fmu, plant_fmu3, native_controller_fmu):
    return {"plant": plant_fmu, "plant3": plant_fmu3, "controller": native_controller_fmu}


@pytest.fixture(scope="module")
def sources(fmus, tmp_path_factory):
    """{FMU: its unpacked sources/ folder}."""
    return {name: _unpack_sources(fmu, tmp_path_factory.mktemp(f"{name}_sources")) for name, fmu in fmus.items()}


def _c_files(folder):
    files = sorted(p.name for p in folder.glob("*.c"))
    assert ("fmi2Functions.c" in files or "fmi3Functions.c" in files) and "model.c" in files
    return files


def _prefix_macro(fmu):
    return "FMI3_FUNCTION_PREFIX" if fmu == "plant3" else "FMI2_FUNCTION_PREFIX"


@pytest.mark.parametrize("fmu", ["plant", "plant3", "controller"])
@pytest.mark.parametrize("language", LANGUAGES)
def test_every_source_compiles_warning_free(sources, tmp_path, fmu, language):
    compiler, flags = LANGUAGES[language]
    cc, folder = _compiler(compiler), sources[fmu]
    for name in _c_files(folder):
        for prefix in ([], [f"-D{_prefix_macro(fmu)}=copy_"]):
            command = [cc, *flags, *WARNINGS, *prefix, "-I.", "-c", name, "-o", str(tmp_path / "out.o")]
            result = subprocess.run(command, cwd=folder, capture_output=True, text=True)
            assert result.returncode == 0, f"{' '.join(command)}\n{result.stderr}"


@pytest.mark.parametrize("fmu, functions", [("plant", 44), ("controller", 44), ("plant3", 75)])
def test_with_a_prefix_every_external_symbol_carries_it(sources, tmp_path, fmu, functions):
    cc, nm = _compiler("gcc"), _compiler("nm")
    objects = []
    for name in _c_files(sources[fmu]):
        obj = tmp_path / (name + ".o")
        subprocess.run([cc, "-std=c99", *WARNINGS, f"-D{_prefix_macro(fmu)}=arm_", "-I.", "-c", name, "-o",
                        str(obj)], cwd=sources[fmu], check=True)
        objects.append(str(obj))
    listing = subprocess.run([nm, "-g", "--defined-only", *objects], capture_output=True, text=True,
                             check=True).stdout
    symbols = [line.split()[-1] for line in listing.splitlines() if len(line.split()) == 3]
    assert len(symbols) > 60
    assert [s for s in symbols if not s.startswith("arm_")] == []
    assert sum(s.startswith("arm_fmi") for s in symbols) == functions


# Two copies of one FMI 2.0 Co-Simulation FMU in one program: `left_` with its default parameters, `right_`
# with other values for RIGHT_VR. Both get STRING_VALUE for STRING_VR (if any) and the same inputs
# INPUT_VALUES at INPUT_VR before each of STEPS interleaved steps, and print OUTPUT_VR at the end.
_HOST = r"""
#include <stdio.h>
#include "fmi2FunctionTypes.h"

#define DECLARE(prefix) \
    extern fmi2InstantiateTYPE prefix##fmi2Instantiate; \
    extern fmi2SetupExperimentTYPE prefix##fmi2SetupExperiment; \
    extern fmi2EnterInitializationModeTYPE prefix##fmi2EnterInitializationMode; \
    extern fmi2ExitInitializationModeTYPE prefix##fmi2ExitInitializationMode; \
    extern fmi2SetRealTYPE prefix##fmi2SetReal; \
    extern fmi2SetStringTYPE prefix##fmi2SetString; \
    extern fmi2GetRealTYPE prefix##fmi2GetReal; \
    extern fmi2DoStepTYPE prefix##fmi2DoStep; \
    extern fmi2FreeInstanceTYPE prefix##fmi2FreeInstance;
DECLARE(left_)
DECLARE(right_)

static void logger(fmi2ComponentEnvironment e, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)e; (void)status; (void)category;
    fprintf(stderr, "%s: %s\n", name, message);
}

int main(void) {
    const fmi2CallbackFunctions callbacks = {logger, NULL, NULL, NULL, NULL};
    const fmi2ValueReference in_vr[] = {INPUT_VR}, out_vr[] = {OUTPUT_VR}, right_vr[] = {RIGHT_VR};
    const fmi2Real in[] = {INPUT_VALUES}, right[] = {RIGHT_VALUES};
    const size_t n_in = sizeof in_vr / sizeof in_vr[0], n_out = sizeof out_vr / sizeof out_vr[0];
    const size_t n_right = sizeof right_vr / sizeof right_vr[0];
    fmi2Real out[64];
    fmi2Status status = fmi2OK;
    size_t i;
    int k;
    fmi2Component a = left_fmi2Instantiate("left", fmi2CoSimulation, GUID, RESOURCES, &callbacks, 0, 0);
    fmi2Component b = right_fmi2Instantiate("right", fmi2CoSimulation, GUID, RESOURCES, &callbacks, 0, 0);
    if (!a || !b || n_out > 64) return 2;
    status |= left_fmi2SetupExperiment(a, 0, 0.0, 0.0, 0, 0.0);
    status |= right_fmi2SetupExperiment(b, 0, 0.0, 0.0, 0, 0.0);
    status |= left_fmi2EnterInitializationMode(a);
    status |= right_fmi2EnterInitializationMode(b);
#ifdef STRING_VR
    {
        const fmi2ValueReference string_vr[1] = {STRING_VR};
        const fmi2String string_value[1] = {STRING_VALUE};
        status |= left_fmi2SetString(a, string_vr, 1, string_value);
        status |= right_fmi2SetString(b, string_vr, 1, string_value);
    }
#endif
    status |= right_fmi2SetReal(b, right_vr, n_right, right);
    status |= left_fmi2ExitInitializationMode(a);
    status |= right_fmi2ExitInitializationMode(b);
    for (k = 0; k < STEPS; k++) { /* interleaved: a step of one, then a step of the other */
        status |= left_fmi2SetReal(a, in_vr, n_in, in);
        status |= left_fmi2DoStep(a, k * STEP, STEP, fmi2True);
        status |= right_fmi2SetReal(b, in_vr, n_in, in);
        status |= right_fmi2DoStep(b, k * STEP, STEP, fmi2True);
    }
    status |= left_fmi2GetReal(a, out_vr, n_out, out);
    for (i = 0; i < n_out; i++) printf("%.17g ", out[i]);
    printf("\n");
    status |= right_fmi2GetReal(b, out_vr, n_out, out);
    for (i = 0; i < n_out; i++) printf("%.17g ", out[i]);
    printf("\n");
    left_fmi2FreeInstance(a);
    right_fmi2FreeInstance(b);
    return status == fmi2OK ? 0 : 1;
}
"""


def _case(fmu, fmu_path, controller_reference):
    """(inputs, outputs, the right copy's parameters, string parameters, step) of the two-copies program."""
    description = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in description.modelVariables}
    joints = range(1, 8)
    if fmu == "plant":
        inputs = {f"tau[{i}]": t for i, t in zip(joints, (5.0, 30.0, 2.0, -10.0, 1.0, 2.0, 0.5))}
        return description, vr, inputs, [f"q[{i}]" for i in joints], {"payload_mass": 8.0, "damping[2]": 5.0}, {}, \
            9.8 / 9664
    ref = read_reference(controller_reference)
    q = ref.q_d[0] - 0.01  # a plant a little off the reference's start, held still
    inputs = {**{f"q[{i}]": q[i - 1] for i in joints}, **{f"qd[{i}]": 0.0 for i in joints}}
    return description, vr, inputs, [f"tau[{i}]" for i in joints], {"Kp[2]": 900.0, "Kd[4]": 5.0}, \
        {"reference": str(controller_reference)}, ref.dt


def _one_binary(fmu_path, description, vr, inputs, outputs, right, strings, step, tmp_path, name):
    unzipped = extract(str(fmu_path), str(tmp_path / name))
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=unzipped,
                    modelIdentifier=description.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    if strings:
        fmu.setString([vr[n] for n in strings], list(strings.values()))
    if right:
        fmu.setReal([vr[n] for n in right], list(right.values()))
    fmu.exitInitializationMode()
    for k in range(STEPS):
        fmu.setReal([vr[n] for n in inputs], list(inputs.values()))
        fmu.doStep(k * step, step)
    values = np.array(fmu.getReal([vr[n] for n in outputs]))
    fmu.terminate()
    fmu.freeInstance()
    return values


@pytest.mark.parametrize("fmu", ["plant", "controller"])
def test_two_prefixed_copies_link_into_one_program_and_step_independently(fmus, sources, controller_reference,
                                                                          tmp_path, fmu):
    cc, folder = _compiler("gcc"), sources[fmu]
    description, vr, inputs, outputs, right, strings, step = _case(fmu, fmus[fmu], controller_reference)
    objects = []
    for prefix in ("left_", "right_"):
        for name in _c_files(folder):
            obj = tmp_path / f"{prefix}{name}.o"
            subprocess.run([cc, "-std=c99", "-O2", *WARNINGS, f"-DFMI2_FUNCTION_PREFIX={prefix}", "-I.", "-c",
                            name, "-o", str(obj)], cwd=folder, check=True)
            objects.append(str(obj))
    host = tmp_path / "two_copies.c"
    host.write_text(_HOST)
    program = tmp_path / "two_copies"

    def numbers(values):
        return ",".join(repr(float(v)) for v in values)

    def references(names):
        return ",".join(str(vr[n]) for n in names)

    defines = [f"-DINPUT_VR={references(inputs)}", f"-DINPUT_VALUES={numbers(inputs.values())}",
               f"-DOUTPUT_VR={references(outputs)}", f"-DRIGHT_VR={references(right)}",
               f"-DRIGHT_VALUES={numbers(right.values())}", f"-DSTEP={step!r}", f"-DSTEPS={STEPS}",
               f'-DGUID="{description.guid}"', '-DRESOURCES=""']
    for name, value in strings.items():
        defines += [f"-DSTRING_VR={vr[name]}", f'-DSTRING_VALUE="{value}"']
    subprocess.run([cc, "-std=c99", *WARNINGS, *defines, f"-I{folder}", str(host), *objects, "-o", str(program),
                    "-lm"], check=True)
    completed = subprocess.run([str(program)], capture_output=True, text=True, timeout=60)
    assert completed.returncode == 0, completed.stderr
    left, right_values = (np.array(line.split(), dtype=float) for line in completed.stdout.splitlines())

    # each copy gives what the FMU's own binary gives alone
    for values, start, name in ((left, {}, "alone_left"), (right_values, right, "alone_right")):
        expected = _one_binary(fmus[fmu], description, vr, inputs, outputs, start, strings, step, tmp_path, name)
        np.testing.assert_allclose(values, expected, rtol=0, atol=1e-12)
    assert np.max(np.abs(left - right_values)) > 1e-3


_BOTH_EDITIONS_HOST = r"""
#include <stdio.h>
const char *PREFIX2(fmi2GetVersion)(void);
const char *PREFIX3(fmi3GetVersion)(void);
int main(void) {
    printf("%s %s\n", PREFIX2(fmi2GetVersion)(), PREFIX3(fmi3GetVersion)());
    return 0;
}
"""


def test_both_plant_editions_link_into_one_program_each_prefixed_with_its_model_identifier(fmus, sources, tmp_path):
    """As a source-code importer does it: each FMU's sources compiled with its modelIdentifier_ as the function
    prefix. The two editions have distinct identifiers, so no symbol of one is a symbol of the other."""
    cc, nm = _compiler("gcc"), _compiler("nm")
    identifiers = {fmu: read_model_description(str(fmus[fmu])).coSimulation.modelIdentifier
                   for fmu in ("plant", "plant3")}
    assert identifiers == {"plant": "iiwa14", "plant3": "iiwa14_fmi3"}
    objects, defined = [], {}
    for fmu, identifier in identifiers.items():
        for name in _c_files(sources[fmu]):
            obj = tmp_path / f"{fmu}_{name}.o"
            subprocess.run([cc, "-std=c99", *WARNINGS, f"-D{_prefix_macro(fmu)}={identifier}_", "-I.", "-c", name,
                            "-o", str(obj)], cwd=sources[fmu], check=True)
            objects.append(str(obj))
            listing = subprocess.run([nm, "-g", "--defined-only", str(obj)], capture_output=True, text=True,
                                     check=True).stdout
            defined.setdefault(fmu, set()).update(line.split()[-1] for line in listing.splitlines()
                                                  if len(line.split()) == 3)
    assert len(defined["plant"]) > 60 and len(defined["plant3"]) > 60
    assert defined["plant"] & defined["plant3"] == set()
    host = tmp_path / "both_editions.c"
    host.write_text(_BOTH_EDITIONS_HOST)
    program = tmp_path / "both_editions"
    subprocess.run([cc, "-std=c99", *WARNINGS, f"-DPREFIX2(f)={identifiers['plant']}_##f",
                    f"-DPREFIX3(f)={identifiers['plant3']}_##f", str(host), *objects, "-o", str(program), "-lm"],
                   check=True)
    completed = subprocess.run([str(program)], capture_output=True, text=True, timeout=60, check=True)
    assert completed.stdout.split() == ["2.0", "3.0"]
