"""Every shipped arm's plant, both editions, in importers nobody on this project wrote: fmpy's validation, the
Reference-FMUs `fmusim` (FMI 2.0 and 3.0) and the FMU Compliance Checker (FMI 2.0; it reads no FMI 3.0), in CS
and ME with an input file, against fmpy. The hosts are found through $ILC_FMI_HOSTS or ../shared/tools/fmi-hosts;
tests skip where they are absent."""

import subprocess

import fmi_hosts
import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.util import read_csv
from fmpy.validation import validate_fmu
from shipped_arms import SHIPPED

from ilc_fmi.arm import load_arm
from ilc_fmi.arm.dynamics import dynamics_functions
from ilc_fmi.arm.parameters import file_parameter_vector

STOP = 0.5
INTERVAL = 1e-3


@pytest.fixture(params=SHIPPED)
def plant(request, arm_plant_fmu):
    """(arm, its FMI 2.0 plant, a factory of its FMI 3.0 plant)."""
    name = request.param
    return load_arm(name), arm_plant_fmu(name), lambda: arm_plant_fmu(name, "3.0")


def _table(arm, interface):
    """Torque rows (time, tau[1..n]): the gravity at home, plus M(home) times an acceleration of alternating
    sign per joint, so that every arm moves about as much (M with the armature the FMU starts with). CS: a
    ramp from 0.5 to 1.5 rad/s2 over 1 s in two rows, which every host samples at the communication points.
    ME: 0.5 rad/s2 held, because hosts differ in how they feed a changing input to the integrator."""
    functions, p = dynamics_functions(arm), file_parameter_vector(arm)
    gravity = np.array(functions["generalized_gravity"](arm.home, p)).ravel()
    mass = np.array(functions["crba"](arm.home, p))
    signs = np.where(np.arange(arm.n) % 2 == 0, 1.0, -1.0)
    end = 1.5 if interface == "cs" else 0.5
    return np.array([[0.0, *(gravity + mass @ (0.5 * signs))], [1.0, *(gravity + mass @ (end * signs))]])


def _host(name):
    path, why = fmi_hosts.host_tool(name)
    if path is None:
        pytest.skip(why)
    return path


def _write_input(path, fmi3, table):
    with open(path, "w") as f:
        if fmi3:
            f.write('"time","tau"\n')
            for row in table:
                f.write(f"{float(row[0])!r},{' '.join(repr(float(v)) for v in row[1:])}\n")
        else:
            f.write("time," + ",".join(f"tau[{i}]" for i in range(1, len(table[0]))) + "\n")
            for row in table:
                f.write(",".join(repr(float(v)) for v in row) + "\n")


def _reference(arm, plant_fmu, interface):
    fmi_type = "CoSimulation" if interface == "cs" else "ModelExchange"
    signals = np.zeros(2, dtype=[("time", float)] + [(f"tau[{i}]", float) for i in range(1, arm.n + 1)])
    for k, row in enumerate(_table(arm, interface)):
        signals[k] = tuple(row)
    result = simulate_fmu(str(plant_fmu), stop_time=STOP, output_interval=INTERVAL, input=signals,
                          fmi_type=fmi_type, relative_tolerance=1e-10)
    return result["time"], np.array([result[f"q[{i}]"] for i in range(1, arm.n + 1)]).T


def _q_from_csv(path, fmi3):
    """(time, q as (rows, joints)) from a host's CSV output; fmusim writes an FMI 3.0 array as one column of
    space-separated values."""
    if fmi3:
        lines = path.read_text().splitlines()
        header = [h.strip('"') for h in lines[0].split(",")]
        rows = [line.split(",") for line in lines[1:]]
        column = header.index("q")
        return (np.array([float(r[0]) for r in rows]),
                np.array([[float(v) for v in r[column].split()] for r in rows]))
    data = read_csv(str(path))
    columns = [name for name in data.dtype.names if name.startswith("q[")]
    return data["time"], np.array([data[name] for name in columns]).T


def _compare(time, q, ref_time, ref_q, atol):
    assert len(time) >= round(STOP / INTERVAL)
    at = np.searchsorted(ref_time, time[-1] - 1e-9)
    assert abs(ref_time[at] - time[-1]) < 1e-9
    np.testing.assert_allclose(q[-1], ref_q[at], rtol=0, atol=atol)
    common = min(len(time), len(ref_time))
    np.testing.assert_allclose(time[:common], ref_time[:common], rtol=0, atol=1e-9)
    np.testing.assert_allclose(q[:common], ref_q[:common], rtol=0, atol=atol)
    print(f"largest |q - q_fmpy| {np.abs(q[:common] - ref_q[:common]).max():.1e} rad")


@pytest.mark.parametrize("edition", ["2.0", "3.0"])
def test_fmpy_validates_both_editions(plant, edition):
    arm, fmu2, fmu3 = plant
    assert validate_fmu(str(fmu2 if edition == "2.0" else fmu3())) == []


@pytest.mark.parametrize("edition", ["2.0", "3.0"])
@pytest.mark.parametrize("interface", ["cs", "me"])
def test_fmusim_runs_both_editions_like_fmpy(plant, tmp_path, edition, interface):
    arm, plant_fmu, plant_fmu3 = plant
    fmusim = _host("fmusim")
    fmi3 = edition == "3.0"
    inputs, output = tmp_path / "tau.csv", tmp_path / "out.csv"
    _write_input(inputs, fmi3, _table(arm, interface))
    command = [str(fmusim), "--interface-type", interface, "--stop-time", repr(STOP), "--output-interval",
               repr(INTERVAL), "--input-file", str(inputs), "--output-file", str(output)]
    if interface == "me":
        command += ["--solver", "cvode", "--tolerance", "1e-10"]
    fmu = plant_fmu3() if fmi3 else plant_fmu
    completed = subprocess.run([*command, str(fmu)], capture_output=True, text=True, timeout=300)
    assert completed.returncode == 0, completed.stderr + completed.stdout
    time, q = _q_from_csv(output, fmi3)
    ref_time, ref_q = _reference(arm, plant_fmu, interface)
    assert np.ptp(ref_q, axis=0).max() > 0.05  # the arm moves
    # CS: the same RK4 inside the FMU, fmusim prints 16 digits; ME: two CVode runs at tolerance 1e-10
    _compare(time, q, ref_time, ref_q, atol=1e-12 if interface == "cs" else 1e-6)


def _checker(checker, arm, plant_fmu, tmp_path, interface, step):
    inputs, output = tmp_path / "tau.csv", tmp_path / f"out_{interface}_{step}.csv"
    _write_input(inputs, False, _table(arm, interface))
    completed = subprocess.run([str(checker), "-k", interface, "-s", repr(STOP), "-h", repr(step), "-n", "0",
                                "-i", str(inputs), "-o", str(output), str(plant_fmu)], capture_output=True,
                               text=True, timeout=300)
    report = completed.stdout + completed.stderr
    assert completed.returncode == 0, report
    assert "Simulation finished successfully" in report and "0 Error(s)" in report, report
    return _q_from_csv(output, fmi3=False)


def test_compliance_checker_runs_the_fmi2_edition_in_cs_like_fmpy(plant, tmp_path):
    arm, plant_fmu, _ = plant
    time, q = _checker(_host("fmuCheck.linux64"), arm, plant_fmu, tmp_path, "cs", INTERVAL)
    ref_time, ref_q = _reference(arm, plant_fmu, "cs")
    _compare(time, q, ref_time, ref_q, atol=1e-12)  # the same RK4 steps; the checker prints 16 digits


def test_compliance_checker_euler_in_me_converges_to_fmpy(plant, tmp_path):
    """The checker integrates ME with explicit Euler: its error against fmpy's CVode falls with the step."""
    arm, plant_fmu, _ = plant
    checker = _host("fmuCheck.linux64")
    ref_time, ref_q = _reference(arm, plant_fmu, "me")
    errors = []
    for step in (1e-4, 1e-5):
        time, q = _checker(checker, arm, plant_fmu, tmp_path, "me", step)
        assert abs(time[-1] - STOP) < 1e-9
        errors.append(np.abs(q[-1] - ref_q[-1]).max())
    print(f"{arm.name}: Euler at 1e-4 and 1e-5 s, largest |q - q_fmpy| {errors[0]:.1e}, {errors[1]:.1e} rad")
    assert errors[1] < 0.02 and 7 < errors[0] / errors[1] < 13, errors  # first order


def test_compliance_checker_default_run_stays_finite(plant, tmp_path):
    """The checker's naive run: the default experiment, step = stop time / 500, explicit Euler in ME, zero torque."""
    _, plant_fmu, _ = plant
    checker = _host("fmuCheck.linux64")
    completed = subprocess.run([str(checker), "-o", str(tmp_path / "out.csv"), str(plant_fmu)], capture_output=True,
                               text=True, timeout=300)
    report = completed.stdout + completed.stderr
    assert completed.returncode == 0, report
    assert report.count("Simulation finished successfully") == 2, report  # ME and CS
    assert "0 Error(s)" in report and "FATAL" not in report and "Discard" not in report, report
    data = read_csv(str(tmp_path / "out.csv"))
    assert all(np.isfinite(data[name]).all() for name in data.dtype.names)
