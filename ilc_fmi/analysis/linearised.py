"""The model route: the trial-to-trial map of the loop linearised along the reference.

The arm M(q) qdd + C(q, qd) qd + G(q) + tau_f(qd) = tau, linearised with CasADi along (q_d, qd_d, qdd_d)
and the torque that moves it there: with rnea(q, qd, forward_dynamics(q, qd, tau)) = tau,

    d qdd = M^-1 (d tau - d rnea/d q d q - d rnea/d qd d qd),

a time-varying, coupled (MIMO) system in x = (q, qd), sampled with a zero-order hold at every sample.
Closed with the PD on what the plant reports (its velocity or the backward difference of its position),
the command link of `loop` (one sample of computation delay, the communication delay and the trial's draw
of its jitter), and the learning update itself (`law.next_tau_ilc`: the shift and the Q-filter), it is
simulated with the excitation of `trial_map`, so that its map is estimated exactly as the FMUs' is.
Why a simulation and not frozen-time transfer functions: it keeps the lap's variation of M(q) and the
coupling of the joints in the response, as the trials have them, at the cost of one linear pass per joint.
"""


import numpy as np

from ..arm.jacobians import rnea_jacobians
from ..laws.law import next_tau_ilc
from ..laws.linear_model import jacobians_along, state_space, zero_order_hold

GROWTH_LIMIT = 1e6  # times the largest pulse: a response that grows this far comes from an unstable loop


class UnstableLoop(Exception):
    """The linearised closed loop is unstable: its response to the pulses grows without bound."""


def continuous_model(arm, reference, p):
    """(A, B) per sample, (N, 2n, 2n) and (N, 2n, n): the arm linearised along the reference with parameters p."""
    return state_space(*jacobians_along(rnea_jacobians(arm), reference.q_d, reference.qd_d, reference.qdd_d, p))


def responses(Ad, Bd, loop, pulses):
    """For each joint j: (change of the next tau_ilc, change of -tau_fb), (N, n) each, when joint j's
    tau_ilc carries pulses[:, j] and the others none; Ad, Bd per sample."""
    samples, n = pulses.shape
    taps = int(loop.delays.max()) + 1
    x = np.zeros((2 * n, n))  # column j: the experiment with pulses in joint j
    q_before = np.zeros((n, n))
    commands = np.zeros((taps, n, n))  # commands[k] = tau[m - 1 - k] before step m
    tau_fb = np.zeros((samples, n, n))
    limit = GROWTH_LIMIT * np.abs(pulses).max()
    for m in range(samples):
        q, qd = x[:n], x[n:]
        if loop.velocity_by_difference:
            qd = (q - q_before) / loop.dt
            q_before = q.copy()
        fb = -(loop.Kp[:, None] * q + loop.Kd[:, None] * qd)
        tau_fb[m] = fb
        if not np.abs(fb).max() < limit:
            raise UnstableLoop(f"the closed loop is unstable: tau_fb grows {GROWTH_LIMIT:g} times the pulses' size "
                               f"within {(m + 1) * loop.dt:.3g} s")
        x = Ad[m] @ x + Bd[m] @ commands[loop.delays[m]]
        commands[1:] = commands[:-1]
        commands[0] = fb + np.diag(pulses[m])
    results = []
    for j in range(n):
        tau_ilc = np.zeros((samples, n))
        tau_ilc[:, j] = pulses[:, j]
        update = next_tau_ilc(tau_ilc, tau_fb[:, :, j], loop.gamma, shift=loop.shift, cutoff=loop.cutoff,
                              dt=loop.dt)
        results.append((update, -tau_fb[:, :, j]))
    return results


def model_responses(arm, reference, p, loop, pulses):
    """`responses` of the arm with parameters p linearised along the reference."""
    A, B = continuous_model(arm, reference, p)
    Ad, Bd = zero_order_hold(A, B, loop.dt)
    return responses(Ad, Bd, loop, pulses)
