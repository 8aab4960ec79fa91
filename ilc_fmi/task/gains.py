"""PD gains from the arm's inertia and the loop's step and delay.

Each joint is taken as the double integrator D qdd = u, D the diagonal of the real arm's M at the home
posture (armature included), under a PD with both poles at -omega_j: Kp = D omega_j^2, Kd = 2 zeta D omega_j,
zeta = 1 (critically damped).

omega, the delay's bound: the loop gain (Kp + Kd s) / (D s^2) crosses 1 at w_c = x omega, x^2 = 2 zeta^2 +
sqrt(4 zeta^4 + 1) (x = 2.06), with the phase margin atan(2 zeta x) (76.3 deg) before delay. The loop's
delay, `delay_steps` whole steps dt plus half a step for the zero-order hold, costs w_c (delay_steps + 1/2) dt
of it; omega leaves PHASE_MARGIN_DEG.

omega_j = sqrt(s) omega, for the coupling: s is the smallest eigenvalue of D^-1/2 M(q) D^-1/2 over the lap's
postures. In those coordinates the arm's loop falls apart into modes mu_i y'' + 2 zeta sqrt(s) omega y' +
s omega^2 y = 0 with mu_i >= s: each at or below omega, damped zeta / sqrt(mu_i). Gains from D and omega alone
put a mode lighter than the diagonal says (the Panda's joints 1 and 3 as joint 2 nears 0) far beyond omega,
past what the delay allows.
"""

import numpy as np

PHASE_MARGIN_DEG = 60.0
ZETA = 1.0
COMMUNICATION_DELAY = 2  # steps, as `ellipse`'s two hops, beyond the computation's one
COUPLING_STRIDE = 50  # the postures of the lap M is checked at: every 50th sample


def crossover_ratio(zeta=ZETA):
    """w_c / omega of the PD loop on a double integrator."""
    return float(np.sqrt(2.0 * zeta**2 + np.sqrt(4.0 * zeta**4 + 1.0)))


def bandwidth(dt, delay_steps, phase_margin_deg=PHASE_MARGIN_DEG, zeta=ZETA):
    """omega (rad/s): the PD's pole that leaves `phase_margin_deg` with the loop's delay."""
    x = crossover_ratio(zeta)
    spare = np.arctan(2.0 * zeta * x) - np.radians(phase_margin_deg)
    if spare <= 0.0:
        raise ValueError(f"a phase margin of {phase_margin_deg:g} deg is more than the PD has ({np.degrees(spare):g})")
    return float(spare / (x * (delay_steps + 0.5) * dt))


def joint_inertia(arm, q=None):
    """Diagonal of the real arm's M (armature included) at `q` (default: home), kg.m2."""
    return np.diag(np.array(arm.crba(arm.home if q is None else q, arm.p))).copy()


def coupling_scale(arm, postures, J):
    """s: the smallest eigenvalue of J^-1/2 M(q) J^-1/2 over `postures` (N, n), at most 1."""
    crba = arm.crba.map(len(postures))
    M = np.array(crba(np.asarray(postures).T, arm.p)).reshape(arm.n, len(postures), arm.n).transpose(1, 0, 2)
    scale = 1.0 / np.sqrt(J)
    return float(min(1.0, min(np.linalg.eigvalsh(scale[:, None] * m * scale[None, :]).min() for m in M)))


def lap_gains(arm, reference, delay_steps=1 + COMMUNICATION_DELAY):
    """(Kp, Kd, omega_j, D, s) of `arm` on the lap `reference` (its step and postures) with `ellipse`'s delay."""
    D = joint_inertia(arm)
    coupling = coupling_scale(arm, reference.q_d[::COUPLING_STRIDE], D)
    Kp, Kd, omega_j = pd_gains(D, reference.dt, delay_steps, coupling)
    return Kp, Kd, omega_j, D, coupling


def pd_gains(D, dt, delay_steps, coupling=1.0, phase_margin_deg=PHASE_MARGIN_DEG, zeta=ZETA):
    """(Kp, Kd, omega_j) for joint inertias D and the coupling scale s (`coupling_scale`)."""
    omega = np.sqrt(coupling) * bandwidth(dt, delay_steps, phase_margin_deg, zeta)
    D = np.asarray(D, dtype=float)
    return D * omega**2, 2.0 * zeta * D * omega, omega
