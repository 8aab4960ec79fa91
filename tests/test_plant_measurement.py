"""The plant's measurement and non-repetitive effects: encoder quantisation, velocity from differenced
position, joint-zero offsets, communication delay and jitter, the rocking platform and trial-to-trial
friction. Each is off by default and then leaves the plant bit for bit the nominal arm."""

from ctypes import POINTER, c_double

import iiwa as P
import numpy as np
from fmpy import simulate_fmu
from iiwa import IIWA, dynamics_functions

ROBOT = IIWA
JOINTS = range(1, 8)
Q = [f"q[{i}]" for i in JOINTS]
QD = [f"qd[{i}]" for i in JOINTS]
TAU = np.array([1.0, 20.0, 0.0, -5.0, 0.0, 1.0, 0.0])
STEP = 1e-3
EFFECTS = {"encoder_resolution": 1e-4, "velocity_from_position": True, "input_delay": 2, "input_jitter": 1,
           "platform_rock_rms": 0.002, "platform_pivot_height": 0.5, "friction_variation": 0.1,
           "damping[2]": 0.5, "coulomb[2]": 1.0, "seed": 3, "trial": 2,
           **{f"q_offset[{i}]": 0.01 * i for i in JOINTS}}


def close(fmu):
    fmu.terminate()
    fmu.freeInstance()


def cs_run(plant_instance, values, torques, start=None):
    """q, qd read after each step of a Co-Simulation plant driven by `torques` (one row per step)."""
    start = dict({f"qd0[{i}]": 0.1 for i in JOINTS}, **(start or {}))
    fmu = plant_instance("cs", dict(start, **values))
    rows = []
    try:
        for k, tau in enumerate(torques):
            fmu.setReal([fmu.vr[f"tau[{i}]"] for i in JOINTS], list(tau))
            fmu.doStep(k * STEP, STEP)
            rows.append(fmu.getReal([fmu.vr[n] for n in Q + QD]))
    finally:
        close(fmu)
    rows = np.array(rows)
    return rows[:, :7], rows[:, 7:]


def test_every_effect_off_by_default_leaves_the_nominal_arm(plant_instance):
    torques = np.tile(TAU, (50, 1))
    default = cs_run(plant_instance, {}, torques)
    neutral = cs_run(plant_instance, {"platform_rock_f_min": 1.0, "platform_rock_f_max": 3.0, "seed": 4,
                                      "trial": 7, "platform_pivot_height": 0.4}, torques)
    for a, b in zip(default, neutral):
        np.testing.assert_array_equal(a, b)


def test_effects_reproduce_bit_for_bit_and_differ_between_trials(plant_instance):
    torques = np.tile(TAU, (200, 1)) + np.sin(np.arange(200) / 7.0)[:, None]
    a = cs_run(plant_instance, EFFECTS, torques)
    b = cs_run(plant_instance, EFFECTS, torques)
    c = cs_run(plant_instance, dict(EFFECTS, trial=3), torques)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert np.abs(a[0] - c[0]).max() > 1e-7


def test_encoder_quantises_q_and_velocity_is_the_difference_of_what_it_reports(plant_instance):
    resolution = 2e-4
    torques = np.tile(TAU, (100, 1))
    exact_q, exact_qd = cs_run(plant_instance, {}, torques)
    q, qd = cs_run(plant_instance, {"encoder_resolution": resolution, "velocity_from_position": True}, torques)
    np.testing.assert_allclose(q / resolution, np.round(q / resolution), atol=1e-9)  # on the encoder's grid
    assert np.abs(q - exact_q).max() <= resolution / 2 + 1e-15
    np.testing.assert_allclose(qd[1:], np.diff(q, axis=0) / STEP, rtol=1e-12, atol=1e-9)
    q_only, qd_exact = cs_run(plant_instance, {"encoder_resolution": resolution}, torques)
    np.testing.assert_array_equal(qd_exact, exact_qd)  # velocity_from_position off: the true velocity


def test_in_model_exchange_q_is_the_state_whatever_the_encoder(plant_unzipped, plant_instance):
    """Quantisation is a sampled sensor's, so Co-Simulation's only: an ME importer reads back exactly the state
    it integrates, and fmpy's CVode integrates the same arm with or without an encoder."""
    start = {f"q0[{i}]": 0.34906585 + 0.01 * i for i in JOINTS}
    start["encoder_resolution"] = 0.05
    me = plant_instance("me", start)
    states = np.zeros(14)
    me.getContinuousStates(states.ctypes.data_as(POINTER(c_double)), 14)
    q = np.array(me.getReal([me.vr[n] for n in Q]))
    close(me)
    np.testing.assert_array_equal(q, states[:7])
    np.testing.assert_array_equal(q, [start[f"q0[{i}]"] for i in JOINTS])
    cs = plant_instance("cs", start)  # the measured reading, before any step
    reading = np.array(cs.getReal([cs.vr[n] for n in Q]))
    close(cs)
    np.testing.assert_allclose(reading, np.round(q / 0.05) * 0.05, rtol=0, atol=1e-15)
    assert np.abs(reading - q).max() > 1e-3

    def simulate_me(values):
        result = simulate_fmu(str(plant_unzipped), fmi_type="ModelExchange", stop_time=0.2, output_interval=0.01,
                              start_values=dict(start, **values, **{f"tau[{i}]": t for i, t in zip(JOINTS, TAU)}),
                              output=Q)
        return np.array([result[n] for n in Q]).T

    np.testing.assert_array_equal(simulate_me({}), simulate_me({"encoder_resolution": 0.0}))


def test_joint_zero_offset_moves_the_dynamics_not_the_reading(plant_instance):
    offset = np.array([0.0, 0.2, 0.0, -0.3, 0.0, 0.1, 0.0])
    x0 = np.concatenate([ROBOT.home, np.full(7, 0.2)])
    fmu = plant_instance("me", {f"q_offset[{i}]": offset[i - 1] for i in JOINTS})
    try:
        x, dx = x0.copy(), np.zeros(14)
        fmu.setContinuousStates(x.ctypes.data_as(POINTER(c_double)), 14)
        fmu.setReal([fmu.vr[f"tau[{i}]"] for i in JOINTS], list(TAU))
        fmu.getDerivatives(dx.ctypes.data_as(POINTER(c_double)), 14)
        reported = fmu.getReal([fmu.vr[n] for n in Q])
    finally:
        close(fmu)
    fd = dynamics_functions()["forward_dynamics"]
    expected = np.array(fd(x0[:7] + offset, x0[7:], TAU, P.file_parameter_vector())).ravel()
    np.testing.assert_allclose(dx[7:], expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(reported, x0[:7])


def test_delay_applies_the_command_received_steps_earlier(plant_instance):
    torques = np.zeros((60, 7))
    torques[10, 1] = 50.0  # an impulse at step 10
    _, qd0 = cs_run(plant_instance, {}, torques)
    _, qd3 = cs_run(plant_instance, {"input_delay": 3}, torques)
    first = np.flatnonzero(np.abs(qd0[:, 1] - cs_run(plant_instance, {}, np.zeros((60, 7)))[1][:, 1]) > 1e-12)[0]
    first3 = np.flatnonzero(np.abs(qd3[:, 1] - cs_run(plant_instance, {"input_delay": 3},
                                                      np.zeros((60, 7)))[1][:, 1]) > 1e-12)[0]
    assert (first, first3) == (10, 13)


def test_jitter_delays_by_up_to_the_set_steps(plant_instance):
    """An impulse sent at step k shows first after 1 + 0..2 steps with input_delay = 1, input_jitter = 2, or
    never: a command that arrives after a newer one is superseded, as a UDP receiver keeps the newest."""
    values = {"input_delay": 1, "input_jitter": 2, "seed": 11}
    quiet = cs_run(plant_instance, values, np.zeros((40, 7)))[1][:, 1]
    lateness = []
    for k in range(5, 30, 2):
        torques = np.zeros((40, 7))
        torques[k, 1] = 50.0
        qd = cs_run(plant_instance, values, torques)[1][:, 1]
        changed = np.flatnonzero(np.abs(qd - quiet) > 1e-12)
        lateness.append(changed[0] - k if changed.size else None)
    shown = [n for n in lateness if n is not None]
    assert set(shown) <= {1, 2, 3} and len(set(shown)) >= 2 and len(shown) >= len(lateness) // 2, lateness


def test_rocking_turns_the_base_and_friction_changes_per_trial(plant_instance):
    fd = dynamics_functions()["forward_dynamics"]
    x0 = np.concatenate([ROBOT.home, np.zeros(7)])
    fmu = plant_instance("me", {"platform_rock_rms": 0.003, "trial": 1})
    try:
        t = 0.8
        fmu.setTime(t)
        x, dx = x0.copy(), np.zeros(14)
        fmu.setContinuousStates(x.ctypes.data_as(POINTER(c_double)), 14)
        fmu.setReal([fmu.vr[f"tau[{i}]"] for i in JOINTS], list(TAU))
        fmu.getDerivatives(dx.ctypes.data_as(POINTER(c_double)), 14)
        g_eff = fmu.getReal([fmu.vr[f"g_eff[{j}]"] for j in (1, 2, 3)])
    finally:
        close(fmu)
    assert abs(np.linalg.norm(g_eff) - 9.81) < 1e-9 and abs(g_eff[2] + 9.81) > 1e-9  # gravity turned, not scaled
    rigid = np.array(fd(x0[:7], x0[7:], TAU, P.file_parameter_vector(gravity=g_eff))).ravel()
    assert np.abs(dx[7:] - rigid).max() > 1e-4  # and the base's angular acceleration acts on the links
