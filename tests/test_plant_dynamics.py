"""The plant FMU's physics against independent references: Pinocchio for the derivatives (Model Exchange),
scipy's solve_ivp for a co-simulation step response, energy conservation for the integrator."""

from ctypes import POINTER, c_double

import iiwa as P
import numpy as np
import pinocchio as pin
import pytest
from iiwa import IIWA, dynamics_functions
from pinocchio_reference import aba, build_model
from scipy.integrate import solve_ivp

ROBOT = IIWA
JOINTS = range(1, 8)


def start_values(p):
    """FMU start values that set every physical parameter to p."""
    return {parameter.name: float(value) for parameter, value in zip(P.PARAMETERS, p)}


def random_states(rng, n):
    for _ in range(n):
        q = rng.uniform(ROBOT.q_min, ROBOT.q_max)
        qd = rng.uniform(-ROBOT.qd_max, ROBOT.qd_max)
        tau = rng.uniform(-0.5 * ROBOT.tau_max, 0.5 * ROBOT.tau_max)
        yield q, qd, tau


def pointer(array):
    return array.ctypes.data_as(POINTER(c_double))


def me_derivatives(fmu, t, q, qd, tau):
    """fmi2GetDerivatives at time t and state (q, qd) with input tau."""
    x, dx = np.concatenate([q, qd]), np.zeros(14)
    fmu.setTime(t)
    fmu.setContinuousStates(pointer(x), 14)
    fmu.setReal([fmu.vr[f"tau[{i}]"] for i in JOINTS], list(tau))
    fmu.getDerivatives(pointer(dx), 14)
    return dx


PARAMETER_SETS = {
    "nominal": P.parameter_vector("drake"),
    "ifl_camp, friction, armature, payload": P.parameter_vector(
        "ifl_camp", armature=[3.4, 3.4, 3.4, 3.4, 1.3, 1.2, 1.2], damping=[2.0, 2.0, 1.5, 1.5, 1.0, 0.5, 0.5],
        coulomb=[1.5, 1.5, 1.0, 1.0, 0.5, 0.3, 0.3], coulomb_velocity=0.05, payload_mass=3.0,
        payload_position=(0.01, -0.02, 0.05), gravity=(0.3, -0.2, -9.81),
    ),
}


@pytest.mark.parametrize("name", PARAMETER_SETS)
def test_me_derivatives_match_pinocchio(plant_instance, name):
    p = PARAMETER_SETS[name]
    model = build_model(p)
    fmu = plant_instance("me", start_values(p))
    rng = np.random.default_rng(11)
    try:
        for q, qd, tau in random_states(rng, 50):
            dx = me_derivatives(fmu, 0.0, q, qd, tau)
            expected = aba(model, p, q, qd, tau)
            np.testing.assert_array_equal(dx[:7], qd)
            assert np.max(np.abs(dx[7:] - expected)) <= 1e-9 * np.max(np.abs(expected))
    finally:
        fmu.terminate()
        fmu.freeInstance()


def test_default_parameters_are_the_arm_files(plant_instance):
    fmu = plant_instance("cs")
    try:
        values = fmu.getReal([fmu.vr[parameter.name] for parameter in P.PARAMETERS])
        np.testing.assert_array_equal(values, P.file_parameter_vector())
        np.testing.assert_array_equal(fmu.getReal([fmu.vr[f"q[{i}]"] for i in JOINTS]), ROBOT.home)
        np.testing.assert_array_equal(fmu.getReal([fmu.vr[f"qd[{i}]"] for i in JOINTS]), np.zeros(7))
    finally:
        fmu.terminate()
        fmu.freeInstance()


def test_saturation_clamps_the_applied_torque(plant_instance):
    p = P.file_parameter_vector()  # the plant's defaults
    model = build_model(p)
    q, qd = ROBOT.home, np.full(7, 0.1)
    tau = 2.0 * ROBOT.tau_max * np.array([1, -1, 1, -1, 1, -1, 0.25])
    for saturation, applied in ((False, tau), (True, np.clip(tau, -ROBOT.tau_max, ROBOT.tau_max))):
        fmu = plant_instance("me", {"tau_saturation": saturation})
        try:
            dx = me_derivatives(fmu, 0.0, q, qd, tau)
        finally:
            fmu.terminate()
            fmu.freeInstance()
        expected = aba(model, p, q, qd, applied)
        assert np.max(np.abs(dx[7:] - expected)) <= 1e-9 * np.max(np.abs(expected))


def simulate_cs(fmu, tau, stop_time, step):
    fmu.setReal([fmu.vr[f"tau[{i}]"] for i in JOINTS], list(tau))
    out = [fmu.getReal([fmu.vr[f"q[{i}]"] for i in JOINTS] + [fmu.vr[f"qd[{i}]"] for i in JOINTS])]
    n = round(stop_time / step)
    for k in range(n):
        fmu.doStep(k * step, step)
        out.append(fmu.getReal([fmu.vr[f"q[{i}]"] for i in JOINTS] + [fmu.vr[f"qd[{i}]"] for i in JOINTS]))
    return np.array(out)


def reference_solution(p, x0, tau, times):
    fd = dynamics_functions()["forward_dynamics"]

    def rhs(_, x):
        return np.concatenate([x[7:], np.array(fd(x[:7], x[7:], tau, p)).ravel()])

    solution = solve_ivp(rhs, (times[0], times[-1]), x0, method="DOP853", t_eval=times, rtol=1e-10, atol=1e-12)
    assert solution.success
    return solution.y.T


def test_cs_torque_step_matches_solve_ivp(plant_instance):
    """A torque step from rest at home: the FMU's RK4 converges to the tight-tolerance solution at 4th order."""
    p = P.parameter_vector("drake")  # the rigid arm, no armature: it moves far enough for the order to show
    gravity = np.array(dynamics_functions()["generalized_gravity"](ROBOT.home, p)).ravel()
    tau = gravity + np.array([4.0, 8.0, 3.0, 5.0, 1.0, 1.5, 0.5])
    step, stop_time = 0.005, 0.4
    x0 = np.concatenate([ROBOT.home, np.zeros(7)])
    reference = reference_solution(p, x0, tau, np.arange(round(stop_time / step) + 1) * step)
    errors = {}
    for n in (1, 2, 4):
        fmu = plant_instance("cs", {"n_substeps": n, **start_values(p)})
        try:
            errors[n] = np.max(np.abs(simulate_cs(fmu, tau, stop_time, step) - reference))
        finally:
            fmu.terminate()
            fmu.freeInstance()
    assert errors[4] < 2e-6  # sub-steps of 1.25 ms; the default 9.8/9664 s / 4 is 5x finer, ~600x smaller
    assert 14 < errors[1] / errors[2] < 18 and 14 < errors[2] / errors[4] < 18  # RK4: error ~ h^4


def energy(model, x):
    data = model.createData()
    return pin.computeKineticEnergy(model, data, x[:7], x[7:]) + pin.computePotentialEnergy(model, data, x[:7])


# Without gravity the motion is slow and smooth (drift ~1e-13); falling under gravity it is fast (~1e-7).
@pytest.mark.parametrize("gravity, tolerance", [((0.0, 0.0, 0.0), 1e-10), ((0.0, 0.0, -9.81), 1e-6)])
def test_cs_conserves_energy_without_input_and_friction(plant_instance, gravity, tolerance):
    p = P.parameter_vector("drake", gravity=gravity)
    model = build_model(p)
    qd0 = np.array([0.5, -0.4, 0.6, 0.5, -0.8, 0.7, 1.0])
    values = dict(start_values(p), **{f"qd0[{i}]": qd0[i - 1] for i in JOINTS})
    fmu = plant_instance("cs", values)
    try:
        trajectory = simulate_cs(fmu, np.zeros(7), 2.0, 9.8 / 9664)
    finally:
        fmu.terminate()
        fmu.freeInstance()
    energies = np.array([energy(model, x) for x in trajectory[::20]])
    kinetic0 = 0.5 * qd0 @ pin.crba(model, model.createData(), ROBOT.home) @ qd0
    assert np.max(np.abs(energies - energies[0])) < tolerance * kinetic0
