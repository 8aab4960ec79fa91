"""The plant FMU of arms other than the iiwa (2 and 12 joints): valid, and in both interfaces the motion of the
arm's CasADi model."""

from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from ilc_fmi.arm import load_arm
from ilc_fmi.arm.dynamics import dynamics_functions
from ilc_fmi.arm.parameters import file_parameter_vector
from ilc_fmi.fmu.plant import build_plant_fmu

TEST_ARMS = Path(__file__).with_name("arms")
ARMS = ("two_link", "chain12")
STOP_TIME, STEP = 0.2, 1e-3


@pytest.fixture(scope="module", params=ARMS)
def arm_fmu(request, build_dir):
    arm = load_arm(TEST_ARMS / f"{request.param}.toml")
    return arm, build_plant_fmu(build_dir / "arms" / arm.name, arm=arm, progress=lambda message: None)


def _torque(arm):
    """A constant torque: the gravity at home plus a push of 1 % of the rated torque on every joint."""
    p = file_parameter_vector(arm)
    gravity = np.array(dynamics_functions(arm)["generalized_gravity"](arm.home, p)).ravel()
    return gravity + 0.01 * np.asarray(arm.tau_max)


def _casadi_motion(arm, tau, times):
    fd, p, n = dynamics_functions(arm)["forward_dynamics"], file_parameter_vector(arm), arm.n  # the FMU's defaults

    def rhs(_, x):
        return np.concatenate([x[n:], np.array(fd(x[:n], x[n:], tau, p)).ravel()])

    x0 = np.concatenate([arm.home, np.zeros(n)])
    solution = solve_ivp(rhs, (times[0], times[-1]), x0, method="DOP853", t_eval=times, rtol=1e-11, atol=1e-12)
    assert solution.success
    return solution.y.T


def test_the_fmu_is_valid_and_names_its_arm(arm_fmu):
    arm, fmu = arm_fmu
    assert validate_fmu(str(fmu)) == []
    md = fmpy.read_model_description(str(fmu))
    assert md.modelName == arm.name and Path(fmu).name == f"{arm.name}.fmu"
    names = [v.name for v in md.modelVariables]
    assert [f"q[{i}]" for i in range(1, arm.n + 1)] == [n for n in names if n.startswith("q[")]
    assert sum(n.startswith("mass[") for n in names) == arm.n


@pytest.mark.parametrize("interface", ["CoSimulation", "ModelExchange"])
def test_the_fmu_moves_as_the_casadi_model(arm_fmu, interface):
    arm, fmu = arm_fmu
    tau = _torque(arm)
    result = fmpy.simulate_fmu(str(fmu), fmi_type=interface, stop_time=STOP_TIME, output_interval=STEP,
                               step_size=STEP, relative_tolerance=1e-10,
                               start_values={f"tau[{i + 1}]": float(v) for i, v in enumerate(tau)},
                               output=[f"{s}[{i}]" for s in ("q", "qd") for i in range(1, arm.n + 1)])
    expected = _casadi_motion(arm, tau, result["time"])
    ours = np.column_stack([result[f"{s}[{i}]"] for s in ("q", "qd") for i in range(1, arm.n + 1)])
    assert np.ptp(ours[:, : arm.n], axis=0).max() > 1e-3  # the arm moved
    # RK4 with four sub-steps per millisecond (CS), CVode at 1e-10 (ME): within 1e-6 of each signal's scale
    scale = np.maximum(1.0, np.abs(expected).max(axis=0))
    assert np.max(np.abs(ours - expected) / scale) < 1e-6
