"""The controller's law closing the loop on the model in plain Python: learning must reduce the error.

Plant: IFL-CAMP inertials plus the real arm's reflected rotor inertia and viscous damping.
Controller: the nominal Drake rigid-body set, so tau_id misses armature, damping and ~30% of
mass. The coupling is the FMU's: the torque computed at sample n from the measurement at t_n
is applied from t_{n+1} to t_{n+2} (sample 0 also on the first interval).
"""

import casadi as ca
import numpy as np
import pytest
from iiwa import IIWA, N_PARAMETERS, dynamics_functions, parameter_vector

from ilc_fmi.laws import law

DT = 1e-3
N = 1501  # 1.5 s


def rk4_step():
    """x = (q, qd) over one sample period with the torque held."""
    fd = dynamics_functions()["forward_dynamics"]
    x, tau, p = ca.SX.sym("x", 14), ca.SX.sym("tau", 7), ca.SX.sym("p", N_PARAMETERS)

    def f(x):
        return ca.vertcat(x[7:], fd(x[:7], x[7:], tau, p))

    k1 = f(x)
    k2 = f(x + DT / 2 * k1)
    k3 = f(x + DT / 2 * k2)
    k4 = f(x + DT * k3)
    return ca.Function("step", [x, tau, p], [x + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])


def run_trial(trial, step, p_plant):
    x = np.concatenate([trial.q_d[0], trial.qd_d[0]])  # A2: the trial starts on the reference
    q = np.empty((len(trial), 7))
    q[0] = x[:7]
    applied = trial.sample(0, x[:7], x[7:]).tau  # end of initialisation
    for n in range(len(trial) - 1):
        computed = trial.sample(n, x[:7], x[7:]).tau
        x = np.array(step(x, applied, p_plant)).ravel()
        applied = computed
        q[n + 1] = x[:7]
    trial.sample(len(trial) - 1, x[:7], x[7:])  # terminate
    return q


@pytest.mark.parametrize("cutoff", [0.0, 20.0])
def test_tracking_error_falls_over_five_trials(cutoff):
    robot = IIWA
    t = np.arange(N)[:, None] * DT
    amplitude, w = np.array([0.3, 0.3, 0.2, 0.3, 0.2, 0.3, 0.3]), 2 * np.pi * 0.5
    q_d = robot.home + amplitude * (1 - np.cos(w * t))
    qd_d, qdd_d = amplitude * w * np.sin(w * t), amplitude * w**2 * np.cos(w * t)
    rnea = dynamics_functions()["rnea"]
    tau_id = np.array(rnea.map(N)(q_d.T, qd_d.T, qdd_d.T, parameter_vector("drake"))).T
    p_plant = parameter_vector("ifl_camp", armature=robot.armature, damping=0.5)
    gains = law.Gains(Kp=law.DEFAULT_KP, Kd=law.DEFAULT_KD, gamma=law.DEFAULT_GAMMA, q_filter_cutoff=cutoff)
    step = rk4_step()

    tau_ilc, rms = np.zeros((N, 7)), []
    for _ in range(5):
        trial = law.Trial(q_d, qd_d, tau_id, tau_ilc, gains, DT)
        q = run_trial(trial, step, p_plant)
        rms.append(np.sqrt(np.mean((q_d - q) ** 2)))
        tau_ilc = trial.next_tau_ilc()

    assert np.degrees(rms[0]) > 0.5  # the mismatch is real: trial 0 tracks visibly worse
    assert all(later < earlier for earlier, later in zip(rms, rms[1:])), np.degrees(rms)
    assert rms[-1] < 0.5 * rms[0], np.degrees(rms)
