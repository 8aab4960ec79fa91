"""The mobile-platform disturbance: off by default, seeded, reproducible, with the set RMS, band and tilt,
entering the dynamics as effective gravity and integrated at the RK4 stage times."""

from ctypes import POINTER, c_double

import iiwa as P
import numpy as np
from iiwa import IIWA, dynamics_functions
from scipy.integrate import solve_ivp

ROBOT = IIWA
JOINTS = range(1, 8)
G = np.array([0.0, 0.0, -9.81])
ON = {"platform_accel_rms": 0.3, "platform_accel_rms_z": 0.1, "platform_tilt_max": 0.03, "seed": 5, "trial": 1}


def close(fmu):
    fmu.terminate()
    fmu.freeInstance()


def sample(fmu, names, times):
    """Values of `names` at the given times (Model Exchange: set the time, read)."""
    vrs = [fmu.vr[name] for name in names]
    out = []
    for t in times:
        fmu.setTime(float(t))
        out.append(fmu.getReal(vrs))
    return np.array(out)


def derivatives(fmu, t, x, tau):
    x, dx = np.asarray(x, dtype=float).copy(), np.zeros(14)
    fmu.setTime(float(t))
    fmu.setContinuousStates(x.ctypes.data_as(POINTER(c_double)), 14)
    fmu.setReal([fmu.vr[f"tau[{i}]"] for i in JOINTS], list(tau))
    fmu.getDerivatives(dx.ctypes.data_as(POINTER(c_double)), 14)
    return dx


A_BASE = [f"a_base[{j}]" for j in (1, 2, 3)]
G_EFF = [f"g_eff[{j}]" for j in (1, 2, 3)]
X0 = np.concatenate([ROBOT.home, np.full(7, 0.2)])
TAU = np.array([1.0, 20.0, 0.0, -5.0, 0.0, 1.0, 0.0])


def test_off_by_default_has_no_effect(plant_instance):
    default = plant_instance("me")
    seeded = plant_instance("me", {"seed": 9, "trial": 4, "platform_f_min": 1.0})  # rms and tilt still 0
    try:
        times = [0.0, 0.37, 5.0, 123.4]
        for fmu in (default, seeded):
            np.testing.assert_array_equal(sample(fmu, A_BASE, times), 0.0)
            np.testing.assert_array_equal(sample(fmu, G_EFF, times), np.tile(G, (4, 1)))
        for t in times:
            np.testing.assert_array_equal(derivatives(seeded, t, X0, TAU), derivatives(default, 0.0, X0, TAU))
    finally:
        close(default)
        close(seeded)


def test_trials_differ_and_each_reproduces_bit_for_bit(plant_instance):
    times = np.linspace(0.0, 9.8, 50)
    runs = {}
    for key, trial in (("a", 1), ("b", 1), ("c", 2)):
        fmu = plant_instance("me", dict(ON, trial=trial))
        try:
            runs[key] = sample(fmu, A_BASE + G_EFF, times)
        finally:
            close(fmu)
    np.testing.assert_array_equal(runs["a"], runs["b"])
    assert np.min(np.abs(runs["a"] - runs["c"]).max(axis=0)) > 1e-3  # every component differs
    other_seed = plant_instance("me", dict(ON, seed=6))
    try:
        assert np.abs(sample(other_seed, A_BASE, times) - runs["a"][:, :3]).max() > 1e-3
    finally:
        close(other_seed)


def test_platform_acceleration_has_the_set_rms_and_band(plant_instance):
    rms, rms_z, f_min, f_max = 0.4, 0.15, 0.8, 4.0
    fmu = plant_instance("me", {"platform_accel_rms": rms, "platform_accel_rms_z": rms_z, "platform_f_min": f_min,
                                "platform_f_max": f_max, "trial": 3})
    try:
        rate, duration = 20.0, 600.0
        a = sample(fmu, A_BASE, np.arange(int(rate * duration)) / rate)
    finally:
        close(fmu)
    # 32 sinusoids per axis: over 600 s the cross terms of close frequencies leave a few per cent.
    np.testing.assert_allclose(np.sqrt(np.mean(a**2, axis=0)), [rms, rms, rms_z], rtol=0.05)
    assert abs(np.mean(a[:, 0] * a[:, 1])) < 0.05 * rms**2  # the axes are drawn independently
    spectrum = np.abs(np.fft.rfft(a * np.hanning(len(a))[:, None], axis=0)) ** 2
    frequency = np.fft.rfftfreq(len(a), 1.0 / rate)
    in_band = (frequency >= f_min - 0.05) & (frequency <= f_max + 0.05)
    assert np.all(spectrum[in_band].sum(axis=0) / spectrum.sum(axis=0) > 0.995)


def test_tilt_is_a_rotation_within_the_set_angle(plant_instance):
    tilt_max = 0.05
    angles, azimuths = [], []
    for trial in range(60):
        fmu = plant_instance("me", {"platform_tilt_max": tilt_max, "trial": trial})
        try:
            g_eff = sample(fmu, G_EFF, [0.0])[0]
        finally:
            close(fmu)
        assert abs(np.linalg.norm(g_eff) - 9.81) < 1e-12
        angles.append(np.arccos(np.clip(g_eff @ G / 9.81**2, -1.0, 1.0)))
        azimuths.append(np.arctan2(g_eff[1], g_eff[0]))
    angles = np.array(angles)
    assert angles.max() <= tilt_max + 1e-12 and angles.min() >= 0.0
    assert abs(angles.mean() - tilt_max / 2) < 0.15 * tilt_max  # uniform in [0, tilt_max]
    assert np.ptp(azimuths) > 5.0  # azimuths all around


def test_dynamics_see_the_effective_gravity(plant_instance):
    fd = dynamics_functions()["forward_dynamics"]
    fmu = plant_instance("me", ON)
    try:
        for t in (0.0, 1.3, 4.2):
            g_eff = sample(fmu, G_EFF, [t])[0]
            p = P.file_parameter_vector(gravity=g_eff)
            expected = np.array(fd(X0[:7], X0[7:], TAU, p)).ravel()
            np.testing.assert_allclose(derivatives(fmu, t, X0, TAU)[7:], expected, rtol=1e-12, atol=1e-12)
    finally:
        close(fmu)


def test_co_simulation_evaluates_the_disturbance_at_the_stage_times(plant_instance):
    """Against solve_ivp with g_eff(t) taken from the FMU: 4th-order convergence. A disturbance held over
    the step would leave a first-order error and the ratios would be near 2, not 16."""
    strong = dict(ON, platform_accel_rms=3.0, platform_f_min=2.0, platform_f_max=8.0)
    me = plant_instance("me", strong)
    fd = dynamics_functions()["forward_dynamics"]

    def rhs(t, x):
        p = P.file_parameter_vector(gravity=sample(me, G_EFF, [t])[0])
        return np.concatenate([x[7:], np.array(fd(x[:7], x[7:], TAU, p)).ravel()])

    step, steps = 0.01, 20
    times = np.arange(steps + 1) * step
    try:
        reference = solve_ivp(rhs, (0.0, times[-1]), X0, method="DOP853", t_eval=times, rtol=1e-11,
                              atol=1e-12).y.T
    finally:
        close(me)
    errors = {}
    for n in (1, 2, 4):
        cs = plant_instance("cs", dict(strong, n_substeps=n, **{f"qd0[{i}]": 0.2 for i in JOINTS}))
        try:
            cs.setReal([cs.vr[f"tau[{i}]"] for i in JOINTS], list(TAU))
            out = [cs.getReal([cs.vr[f"q[{i}]"] for i in JOINTS] + [cs.vr[f"qd[{i}]"] for i in JOINTS])]
            for k in range(steps):
                cs.doStep(times[k], step)
                out.append(cs.getReal([cs.vr[f"q[{i}]"] for i in JOINTS] + [cs.vr[f"qd[{i}]"] for i in JOINTS]))
        finally:
            close(cs)
        errors[n] = np.abs(np.array(out) - reference).max()
    assert 12 < errors[1] / errors[2] < 20 and 12 < errors[2] / errors[4] < 20
