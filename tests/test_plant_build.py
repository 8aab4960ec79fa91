"""The plant FMU as a file: standard-clean, complete, reproducible, cached, and rebuildable from its sources."""

import platform
import shutil
import subprocess
import time
import zipfile
from pathlib import Path

import fmpy
import iiwa as P
import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.build import build_platform_binary
from fmpy.validation import validate_fmu
from iiwa import IIWA
from lxml import etree

from ilc_fmi.fmu.plant import build_plant_fmu

SCHEMA = Path(fmpy.__file__).parent / "schema" / "fmi2" / "fmi2ModelDescription.xsd"


def test_fmpy_validation_finds_no_problems(plant_fmu):
    assert validate_fmu(str(plant_fmu)) == []


def test_model_description_is_valid_against_the_fmi2_schema(plant_fmu):
    with zipfile.ZipFile(plant_fmu) as archive:
        document = etree.fromstring(archive.read("modelDescription.xml"))
    schema = etree.XMLSchema(file=str(SCHEMA))
    assert schema.validate(document), schema.error_log


def test_archive_holds_binary_sources_and_documentation(plant_fmu):
    with zipfile.ZipFile(plant_fmu) as archive:
        names = set(archive.namelist())
    description = read_model_description(str(plant_fmu))
    sources = {f"sources/{name}" for name in description.buildConfigurations[0].sourceFileSets[0].sourceFiles}
    assert {"modelDescription.xml", "binaries/linux64/iiwa14.so", "documentation/index.html"} <= names
    assert sources <= names
    headers = {"fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h", "model.h", "platform.h",
               "variables.h", "iiwa14_dynamics.h"}
    assert {f"sources/{name}" for name in headers} <= names


def test_interface_and_parameters_follow_the_design(plant_fmu):
    description = read_model_description(str(plant_fmu))
    variables = {v.name: v for v in description.modelVariables}
    joints = range(1, 8)
    assert [v.name for v in description.modelVariables if v.causality == "input"] == [f"tau[{i}]" for i in joints]
    outputs = [v.name for v in description.modelVariables if v.causality == "output"]
    assert outputs == [f"q[{i}]" for i in joints] + [f"qd[{i}]" for i in joints]
    assert [u.variable.name for u in description.derivatives] == (
        [f"der(q[{i}])" for i in joints] + [f"der(qd[{i}])" for i in joints])
    assert all(u.variable.derivative.name == u.variable.name[4:-1] for u in description.derivatives)
    units = {"q[1]": "rad", "qd[1]": "rad/s", "tau[1]": "N.m"}
    for name, unit in units.items():
        assert (variables[name].unit or variables[name].declaredType.unit) == unit

    nominal = P.file_parameter_vector()  # the arm file's drake set, armature and friction
    for parameter, value in zip(P.PARAMETERS, nominal):
        v = variables[parameter.name]
        assert (v.causality, v.unit, v.description) == ("parameter", parameter.unit, parameter.description)
        assert float(v.start) == value
    robot = IIWA
    for i in joints:
        assert float(variables[f"q0[{i}]"].start) == robot.home[i - 1]
        assert float(variables[f"tau_max[{i}]"].start) == robot.tau_max[i - 1]
    for name in ("n_substeps", "seed", "trial", "tau_saturation", "platform_accel_rms", "platform_tilt_max"):
        assert variables[name].causality == "parameter"
    assert description.coSimulation.canHandleVariableCommunicationStepSize
    assert description.coSimulation.canGetAndSetFMUstate and description.coSimulation.canSerializeFMUstate
    assert description.defaultExperiment.stopTime == "1.0"


def test_binary_exports_only_the_fmi_api_and_no_build_paths(plant_fmu, build_dir):
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("nm not available")
    with zipfile.ZipFile(plant_fmu) as archive:
        binary = archive.read("binaries/linux64/iiwa14.so")
    library = build_dir / "exports_check.so"
    library.write_bytes(binary)
    exported = subprocess.run([nm, "-D", "--defined-only", str(library)], capture_output=True, text=True,
                              check=True).stdout.split()[2::3]
    assert len(exported) == 44 and all(name.startswith("fmi2") for name in exported)
    assert str(build_dir).encode() not in binary and b"/tmp" not in binary


def test_build_is_reproducible_and_cached(plant_fmu, tmp_path, capsys):
    other = build_plant_fmu(tmp_path / "elsewhere")
    assert other.read_bytes() == plant_fmu.read_bytes()  # another directory, same bytes

    modified = other.stat().st_mtime_ns
    start = time.perf_counter()
    assert build_plant_fmu(tmp_path / "elsewhere") == other
    assert time.perf_counter() - start < 1.0
    assert other.stat().st_mtime_ns == modified
    assert "up to date" in capsys.readouterr().out

    other.write_bytes(b"damaged")  # a changed output is not mistaken for a cached one
    build_plant_fmu(tmp_path / "elsewhere")
    assert other.read_bytes() == plant_fmu.read_bytes()


def _outputs(fmu_or_dir):
    start_values = {"tau[2]": 30.0, "tau[4]": -10.0, "tau_saturation": True, "tau_max[2]": 20.0,
                    "platform_accel_rms": 0.5, "platform_tilt_max": 0.02, "seed": 7, "trial": 2}
    result = simulate_fmu(str(fmu_or_dir), stop_time=0.5, output_interval=1e-3, start_values=start_values)
    return np.array(result.tolist())


def test_rebuilt_from_sources_gives_identical_outputs(plant_fmu, tmp_path):
    unzipped = Path(extract(str(plant_fmu), str(tmp_path / "unzipped")))
    shutil.rmtree(unzipped / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(unzipped, build_dir=tmp_path / "cmake")
    assert (unzipped / "binaries" / "linux64" / "iiwa14.so").is_file()
    rebuilt, packed = _outputs(unzipped), _outputs(plant_fmu)
    if platform.machine() in ("x86_64", "AMD64"):
        # Bit-identical: no -ffast-math in either build, and x86-64 without -march has no FMA to contract into.
        np.testing.assert_array_equal(rebuilt, packed)
    else:
        # CMake's compiler may fuse a * b + c where ours does not (-ffp-contract=off); built so here (-mfma
        # -ffp-contract=fast), the 0.5 s moved q by 2.7e-14 rad and qd by 5.4e-13 rad/s (|qd| up to 75)
        np.testing.assert_allclose(rebuilt, packed, rtol=0, atol=1e-12 * np.abs(packed).max())


@pytest.mark.parametrize("edition", ["2.0", "3.0"])
def test_documentation_has_the_platform_table_and_marks_each_host(plant_fmu, plant_fmu3, edition):
    fmu = plant_fmu if edition == "2.0" else plant_fmu3
    with zipfile.ZipFile(fmu) as archive:
        page = archive.read("documentation/index.html").decode()
        folders = sorted({n.split("/")[1] for n in archive.namelist() if n.startswith("binaries/")})
    etree.HTML(page)  # well-formed enough to parse
    table = page.split("<h2 id=\"platforms\">Platforms</h2>")[1].split("</table>")[0]
    for folder in folders:
        row = table.split(f"<tr><td><code>{folder}</code></td>")[1].split("</tr>")[0]
        assert "built without zig" not in row and ("tested" in row or "test suite" in row), row
    for host, mark in [("fmpy", "tested"), ("fmusim (Reference-FMUs)", "tested"), ("Dymola", "untested"),
                       ("OpenModelica", "untested"), ("Simulink", "untested")]:
        assert f"<h3>{host} <b>[{mark}]</b></h3>" in page, host
    assert f"FMI {edition}" in page and "FUNCTION_PREFIX" in page


def test_linux_binary_needs_only_the_c_library(plant_fmu, build_dir):
    objdump = shutil.which("objdump")
    if objdump is None:
        pytest.skip("objdump not available")
    library = build_dir / "needed_check.so"
    with zipfile.ZipFile(plant_fmu) as archive:
        library.write_bytes(archive.read("binaries/linux64/iiwa14.so"))
    listing = subprocess.run([objdump, "-p", str(library)], capture_output=True, text=True, check=True).stdout
    needed = {line.split()[1] for line in listing.splitlines() if line.strip().startswith("NEEDED")}
    assert needed <= {"libm.so.6", "libc.so.6"} and "libc.so.6" in needed, needed
