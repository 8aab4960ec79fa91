"""A plant FMU alone is its arm file: every parameter starts at the file's value, in modelDescription.xml and in
the C code's defaults alike; the documented set-up (set q0, connect the controller) tracks with nothing else set;
an inertia the arm file reader accepts initialises."""

from pathlib import Path

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from ilc_fmi.arm import load_arm
from ilc_fmi.fmu.plant import build_plant_fmu

TEST_ARMS = Path(__file__).with_name("arms")


def _slave(path, name):
    md = read_model_description(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=name)
    fmu.instantiate()
    return fmu, md, {v.name: v for v in md.modelVariables}


def test_start_values_are_the_arm_files(plant_fmu, plant_fmu3):
    """armature, damping, coulomb and the inertials start at the file's numbers, in both editions."""
    arm = load_arm("iiwa14")
    for path in (plant_fmu, plant_fmu3):
        variables = {v.name: v for v in read_model_description(path).modelVariables}

        def start(stem, i, variables=variables):
            if f"{stem}[{i}]" in variables:
                return float(variables[f"{stem}[{i}]"].start)
            return float(variables[stem].start.split()[i - 1])  # an FMI 3.0 array

        for i in range(1, arm.n + 1):
            assert start("armature", i) == arm.armature[i - 1] != 0.0
            assert start("damping", i) == arm.damping[i - 1]
            assert start("coulomb", i) == arm.coulomb[i - 1]
            link = arm.inertial_sets[arm.default_set][i - 1]
            assert [start(f"com_{axis}", i) for axis in "xyz"] == link.com.tolist()
            assert start("I_yy", i) == link.inertia[1, 1]


def test_the_c_defaults_are_the_model_descriptions_start_values(plant_fmu):
    """What the C code holds after instantiation (and after a reset) is each Real parameter's XML start."""
    fmu, _, variables = _slave(plant_fmu, "defaults")
    parameters = [v for v in variables.values() if v.causality == "parameter" and v.type == "Real"]
    vrs = [v.valueReference for v in parameters]
    expected = [float(v.start) for v in parameters]
    assert fmu.getReal(vrs) == expected
    fmu.setReal(vrs, [0.5 * x for x in expected])  # within every bound
    fmu.reset()
    assert fmu.getReal(vrs) == expected
    fmu.freeInstance()


def _documented_trial(plant_fmu, controller_fmu, extra=None):
    """One trial as the Simulink and Modelica set-ups of the controller's page have it: a fixed 1 ms step, the
    plant's q0 set to the reference's first row and nothing else, plant q, qd into the controller, its tau back.
    (max |e| in rad, (time, status) of the first plant step that did not return OK, or None)."""
    plant, _, p_vars = _slave(plant_fmu, "plant")
    controller, c_md, c_vars = _slave(controller_fmu, "controller")
    n = len([name for name in c_vars if name.startswith("q[")])

    def vr(variables, stem):
        return [variables[f"{stem}[{i}]"].valueReference for i in range(1, n + 1)]

    q_d0 = np.loadtxt(f"{extract(controller_fmu)}/resources/reference.csv", delimiter=",", skiprows=1,
                      max_rows=1)[1:n + 1]
    step, stop = 1e-3, float(c_md.defaultExperiment.stopTime)
    for fmu in (plant, controller):
        fmu.setupExperiment(startTime=0.0, stopTime=stop)
        fmu.enterInitializationMode()
    plant.setReal(vr(p_vars, "q0"), list(q_d0))
    for name, value in (extra or {}).items():
        plant.setReal([p_vars[name].valueReference], [value])
    measured = vr(p_vars, "q") + vr(p_vars, "qd")
    controller.setReal(vr(c_vars, "q") + vr(c_vars, "qd"), plant.getReal(measured))
    plant.exitInitializationMode()
    controller.exitInitializationMode()
    worst, failed = 0.0, None
    for k in range(int(round(stop / step))):
        plant.setReal(vr(p_vars, "tau"), controller.getReal(vr(c_vars, "tau")))
        try:
            plant.doStep(k * step, step)
        except FMICallException as error:  # the plant refuses the step (Discard: the state left its bounds)
            failed = (k * step, error.status)
            break
        controller.setReal(vr(c_vars, "q") + vr(c_vars, "qd"), plant.getReal(measured))
        controller.doStep(k * step, step)
        worst = max(worst, float(np.abs(controller.getReal(vr(c_vars, "e"))).max()))
    for fmu in (plant, controller):
        fmu.terminate()
        fmu.freeInstance()
    return worst, failed


def test_the_documented_set_up_tracks_with_nothing_else_set(plant_fmu, native_controller_fmu):
    worst, failed = _documented_trial(plant_fmu, native_controller_fmu)
    assert failed is None
    assert worst < np.radians(3.0), np.degrees(worst)  # trial 0 on the short swing: 2.1 deg


def test_without_the_files_armature_the_same_set_up_diverges(plant_fmu, native_controller_fmu):
    """What the plant did when its armature started at 0: the gains, made for the real arm, throw it off."""
    arm = load_arm("iiwa14")
    worst, failed = _documented_trial(plant_fmu, native_controller_fmu,
                                      {f"armature[{i}]": 0.0 for i in range(1, arm.n + 1)})
    assert failed is not None, np.degrees(worst)


def _with_link_1_inertia(folder, values, name):
    """two_link, renamed `name`, with link 1's inertia [xx, yy, zz, xy, xz, yz] = values, read by the reader."""
    text = (TEST_ARMS / "two_link.toml").read_text()
    old = "inertia = [0.02495, 0.021456, 0.018594, 0.000539, 0.000677, -0.009872]"
    assert old in text
    text = text.replace('name = "two_link"', f'name = "{name}"').replace(
        old, "inertia = [" + ", ".join(repr(float(v)) for v in values) + "]")
    path = folder / f"{name}.toml"
    path.write_text(text)
    return load_arm(path)


def _turned_disk():
    """A thin disk, principal moments (0.175, 0.35, 0.175) exactly on the triangle inequality's boundary, turned
    by RotZ(1 deg) RotX(2 deg): its second moment's minors come out a rounding residue below 0, which the C
    check once refused."""
    def rotation(axis, degrees):
        c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
        return {"x": np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]),
                "z": np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])}[axis]

    turn = rotation("z", 1.0) @ rotation("x", 2.0)
    inertia = turn @ np.diag([0.175, 0.35, 0.175]) @ turn.T
    return [float(inertia[0, 0]), float(inertia[1, 1]), float(inertia[2, 2]), float(inertia[0, 1]),
            float(inertia[0, 2]), float(inertia[1, 2])]


@pytest.fixture(scope="module")
def disk_fmu(tmp_path_factory):
    folder = tmp_path_factory.mktemp("disk")
    arm = _with_link_1_inertia(folder, _turned_disk(), "disk_link")  # `arm show` reads it so
    return build_plant_fmu(folder / "build", arm=arm, progress=lambda message: None)


def _initialises(fmu_path, inertia=None):
    """Whether the plant leaves initialization mode, with link 1's inertia set to `inertia` if given."""
    fmu, _, variables = _slave(fmu_path, "disk")
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    if inertia is not None:
        names = [f"{stem}[1]" for stem in ("I_xx", "I_yy", "I_zz", "I_xy", "I_xz", "I_yz")]
        fmu.setReal([variables[name].valueReference for name in names], inertia)
    try:
        fmu.exitInitializationMode()
    except FMICallException:
        fmu.freeInstance()
        return False
    fmu.freeInstance()
    return True


def test_an_inertia_on_the_triangle_boundary_builds_initialises_and_steps(disk_fmu):
    fmu, _, variables = _slave(disk_fmu, "disk")
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    for k in range(100):
        fmu.doStep(k * 1e-3, 1e-3)
    q = fmu.getReal([variables[f"q[{i}]"].valueReference for i in (1, 2)])
    assert np.all(np.isfinite(q))
    assert fmu.getReal([variables["I_xx[1]"].valueReference]) == [_turned_disk()[0]]
    fmu.freeInstance()


@pytest.mark.parametrize("excess", [0.5, 2.0])
def test_the_c_check_and_the_reader_draw_the_triangle_line_at_the_same_place(disk_fmu, tmp_path, excess):
    """Principal moments (0.1, 0.2, 0.3 + x) with 0.1 + 0.2 - c = -excess TRIANGLE_TOLERANCE tr: half the
    tolerance is accepted by both, twice it refused by both."""
    from ilc_fmi.arm import ArmError
    from ilc_fmi.arm.description import TRIANGLE_TOLERANCE

    x = excess * TRIANGLE_TOLERANCE * 0.6 / (1.0 - excess * TRIANGLE_TOLERANCE)
    inertia = [0.1, 0.2, 0.3 + x, 0.0, 0.0, 0.0]
    try:
        _with_link_1_inertia(tmp_path, inertia, "edge")
        reader_accepts = True
    except ArmError:
        reader_accepts = False
    assert reader_accepts == (excess < 1.0)
    assert _initialises(disk_fmu, inertia) == reader_accepts


def test_a_standard_dh_plant_starts_at_the_files_own_numbers(tmp_path):
    """For standard DH too every link and joint parameter starts at the number the file writes, in its frame."""
    arm = load_arm(TEST_ARMS / "two_link.toml")
    raw = tomllib.loads(arm.data.decode())
    fmu_path = build_plant_fmu(tmp_path / "build", arm=arm, progress=lambda message: None)
    start = {v.name: float(v.start) for v in read_model_description(fmu_path).modelVariables if v.type == "Real"
             and v.start is not None}
    for i, (link, joint) in enumerate(zip(raw["inertial_sets"]["nominal"]["links"], raw["joints"]), start=1):
        assert start[f"mass[{i}]"] == link["mass"]
        assert [start[f"com_{axis}[{i}]"] for axis in "xyz"] == link["com"]
        assert [start[f"{stem}[{i}]"] for stem in ("I_xx", "I_yy", "I_zz", "I_xy", "I_xz", "I_yz")] == link["inertia"]
        assert [start[f"{stem}[{i}]"] for stem in ("armature", "damping", "coulomb")] == [
            joint["armature"], joint["damping"], joint["coulomb"]]


@pytest.mark.parametrize("edition", ["2.0", "3.0"])
def test_the_plant_pages_fmpy_recipe_runs_as_written(plant_fmu, plant_fmu3, tmp_path, edition):
    """The fmpy block of the FMU's own page, run as it stands beside the FMU: it prints a finite joint angle."""
    import html
    import re
    import shutil
    import subprocess
    import sys
    import zipfile

    fmu = plant_fmu if edition == "2.0" else plant_fmu3
    with zipfile.ZipFile(fmu) as z:
        page = z.read("documentation/index.html").decode()
    blocks = [html.unescape(b) for b in re.findall(r"<pre>(.*?)</pre>", page, re.S) if "simulate_fmu" in b]
    assert len(blocks) == 1
    shutil.copy(fmu, tmp_path / fmu.name)
    done = subprocess.run([sys.executable, "-c", blocks[0]], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-1000:]
    printed = [float(v) for v in done.stdout.replace("[", " ").replace("]", " ").split()]
    assert printed and np.all(np.isfinite(printed))
