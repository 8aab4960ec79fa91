"""Whether the learning law converges monotonically: |Q (1 - gamma z^d T)| per joint and frequency.

Each joint is linearised about the start of the reference as J qdd + b qd = u, with J the
plant's joint-space inertia (diagonal of M(q_d(0)), armature included) and b its viscous
friction, sampled with a zero-order hold at the reference's period dt. The controller measures
(q, qd) at t_n and its torque tau_n acts over the next-but-one interval (one sample of
computation delay, as the master couples the FMUs), optionally `extra_delay` samples later (a
communication delay):

    u[n] = tau[n - 1 - extra_delay],  tau = tau_ilc + tau_fb,  tau_fb = -(Kp q + Kd qd) + ...

so that tau_fb = -T tau_ilc + (terms the trial repeats), T = L / (1 + L), L the loop gain. The
update tau_ilc' = Q[tau_ilc + gamma z^d tau_fb] moves the difference to its fixed point by
Q (1 - gamma z^d T) per trial; below 1 at every frequency, it shrinks in every trial (the
monotonic-convergence condition of frequency-domain ILC). Q is the zero-phase Q-filter:
|H|^2 of the order-2 Butterworth run forwards and backwards, 1 without it. With `velocity_by_difference`
the controller's velocity is the backward difference of the measured position (what the
plant's measurement model does with `velocity_from_position`).

Coulomb friction, the coupling between joints and the change of M along the lap are left out:
this is the small-signal check, the 100-trial runs are the large-signal one.
"""

import numpy as np
from scipy.linalg import expm
from scipy.signal import butter, freqz

from ..laws.law import Q_FILTER_ORDER


def _zoh(J, b, dt):
    """Discrete (A, B) of the double integrator with damping, states (q, qd), input u."""
    a = np.array([[0.0, 1.0, 0.0], [0.0, -b / J, 1.0 / J], [0.0, 0.0, 0.0]])
    e = expm(a * dt)
    return e[:2, :2], e[:2, 2]


def q_filter_gain(cutoff, dt, freqs):
    """|Q| of the zero-phase Q-filter at `freqs` (Hz); 1 when cutoff is 0 (no filter)."""
    if cutoff <= 0.0:
        return np.ones_like(freqs)
    b, a = butter(Q_FILTER_ORDER, cutoff, fs=1.0 / dt)
    _, h = freqz(b, a, worN=freqs, fs=1.0 / dt)
    return np.abs(h) ** 2


def closed_loop(J, b, Kp, Kd, dt, freqs, extra_delay=0, velocity_by_difference=False):
    """T(e^{j w dt}) of one joint: from tau_ilc to -tau_fb."""
    A, B = _zoh(J, b, dt)
    z = np.exp(2j * np.pi * np.asarray(freqs) * dt)
    T = np.empty(z.shape, dtype=complex)
    for k, zk in enumerate(z):
        gq, gqd = np.linalg.solve(zk * np.eye(2) - A, B)
        if velocity_by_difference:
            gqd = gq * (1.0 - 1.0 / zk) / dt
        loop = zk ** -(1 + extra_delay) * (Kp * gq + Kd * gqd)
        T[k] = loop / (1.0 + loop)
    return T


def learning_gain(J, b, Kp, Kd, gamma, shift, cutoff, dt, freqs, extra_delay=0, velocity_by_difference=False):
    """|Q (1 - gamma z^shift T)| of one joint at `freqs` (Hz)."""
    T = closed_loop(J, b, Kp, Kd, dt, freqs, extra_delay, velocity_by_difference)
    z = np.exp(2j * np.pi * np.asarray(freqs) * dt)
    return q_filter_gain(cutoff, dt, freqs) * np.abs(1.0 - gamma * z**shift * T)


def frequencies(dt, count=4000):
    """A log grid from 0.01 Hz to just below Nyquist."""
    return np.logspace(-2.0, np.log10(0.5 / dt), count)[:-1]


def joint_table(J, b, Kp, Kd, gamma, shift, cutoff, dt, extra_delay=0, velocity_by_difference=False):
    """Per joint: (max over frequency of |Q(1 - gamma z^d T)|, the frequency of that max in Hz)."""
    freqs = frequencies(dt)
    rows = []
    for j in range(len(J)):
        g = learning_gain(J[j], b[j], Kp[j], Kd[j], gamma[j], shift, cutoff, dt, freqs, extra_delay,
                          velocity_by_difference)
        k = int(np.argmax(g))
        rows.append((float(g[k]), float(freqs[k])))
    return rows


def scenario_table(scenario, reference):
    """Per joint of a loaded scenario's defaults: (max |Q (1 - gamma z^d T)|, its frequency in Hz), with J the
    diagonal of the plant's M(q_d(0)), b its damping, the controller's gains, learning shift and Q-filter,
    and the plant's communication delay at its worst (input_delay + input_jitter steps)."""
    from ..arm.dynamics import dynamics_functions
    from ..arm.parameters import layout
    from ..scenario.initial_state import joint_vector, parameter_value, plant_parameter_vector

    plant, controller, arm = scenario.units["plant"], scenario.units["controller"], scenario.arm
    p = plant_parameter_vector(plant, arm)
    J = np.diag(np.array(dynamics_functions(arm)["crba"](reference.q_d[0], p)))
    gamma = float(parameter_value(controller, "gamma")) * joint_vector(controller, "gamma_weight")
    extra = int(parameter_value(plant, "input_delay")) + int(parameter_value(plant, "input_jitter"))
    by_difference = str(parameter_value(plant, "velocity_from_position")).lower() in ("true", "1")
    shift = int(parameter_value(controller, "learning_shift"))
    cutoff = float(parameter_value(controller, "q_filter_cutoff"))
    return joint_table(J, p[layout(arm).damping], joint_vector(controller, "Kp"), joint_vector(controller, "Kd"), gamma,
                       shift, cutoff, reference.dt, extra, by_difference)


def carried_noise_factor(gamma):
    """How far learning raises the RMS error a trial-to-trial disturbance leaves by itself, once the
    repetitive error is learned, in the band where the loop follows (T = 1) and the Q-filter passes:
    sqrt(1 + gamma / (2 - gamma)), for 0 <= gamma < 2.

    The learned torque then carries the earlier trials' non-repetitive responses, L_k = (1 - gamma) L_{k-1}
    + gamma n_{k-1}, so var L = gamma / (2 - gamma) var n for independent draws n, and the error n_k - L_k
    has the RMS of n times this factor (1.118 at gamma 0.4). Per frequency it is 1 + |gamma Q T|^2 /
    (1 - |Q (1 - gamma z^d T)|^2): a Q-filter lowers it, a closed loop that peaks (|T| > 1) raises it."""
    return float(np.sqrt(1.0 + gamma / (2.0 - gamma)))
