"""The norm-optimal learning law (Amann, Owens and Rogers): `law = "norm-optimal"`.

Each update chooses the change du = tau_ilc' - tau_ilc that minimises, over the trial's N samples,

    J(du) = sum_n  (e[n] - dq[n])' Qe (e[n] - dq[n])  +  du[n]' R du[n],

where e is this trial's tracking error and dq = G du the change of the joints' position that du makes in the
controller's linear model of its own loop: its nominal model linearised along the reference
(`linear_model`), closed by the PD on the velocity it is given (the plant's, or the backward difference of
the position), with one sample of computation delay and `learning_shift - 2` samples of communication
delay (learning_shift counts the loop's delay, see `law`), its drives' inertia `norm_optimal_armature`
added, and, where trials start settled, a start that moves with tau_ilc[0] (`ClosedLoop`). The next
error is then e - G du, the smallest in the weighted sense that R allows. Solved as a tracking problem
over the trial, not with the N x N lifted G: a backward Riccati recursion with its costate driven by e,
then a forward pass of the model, O(N s^3) for s = (4 + delay) n states ((3 + delay) n with the
plant's velocity); the L samples that set a settled start are solved together, O(L^3 n^3) once.

Weights, per joint: Qe_j = norm_optimal_qe[j] (1 by default) and R_j = norm_optimal_r[j] Qe_j / Kp_j^2.
Kp_j e is the torque the PD answers an error with, so r_j weighs a change of the learned torque against
the PD's torque for this trial's error: at low frequencies, where the loop follows (G ~ 1 / Kp), the
update removes the fraction 1 / (1 + r) of the repetitive error per trial on the model; at higher
frequencies, where |G| Kp falls below sqrt(r), it learns ever less, the law's own robustness to the
model's error there. The same saturation rule, Q-filter and bounds as the pd law apply to tau_ilc + du
(`law.next_tau_ilc` with du as the correction).

Only numpy here, so that the module can be bundled into the FMU as it is.
"""

import numpy as np

from .law import next_tau_ilc, q_filter

NAME = "norm-optimal"
DEFAULT_QE = 1.0
DEFAULT_R = 0.1  # see the scenarios' comments: within 1.2x of the floor in 3 trials on `ellipse`
LOOP_SAMPLES = 2  # of learning_shift that are not communication delay: computation, and the sampled plant
START_PERIODS = 1.0  # of the Q-filter's cutoff: the samples of tau_ilc whose filtered mean holds the start


class ClosedLoop:
    """The controller's linear model of its loop, sample by sample: z[n+1] = A[n] z[n] + B du[n], dq[n] = C z[n].

    z = (dq, dqd, b_0 .. b_D, [dq of the sample before]): the arm's state, the commands sent but not yet
    applied (b_j = tau[n - 1 - j]; the arm applies b_D over the step) and, with the velocity from the
    position, the last position. du enters b_0 with the PD's answer to the state.

    The start: z[0] = Z0 v, v the change of the torque the arm is held with before the trial. A trial that
    starts where it was put, whatever it learned, has Z0 = 0. A settled start (`ilc_fmi.scenario.initial_state`)
    moves with tau_ilc[0]: at rest under the PD and the held command, (start_stiffness + Kp) dq[0] = v with
    start_stiffness = d rnea / d q at (q_d(0), 0, 0), the commands before the trial are that held command,
    v - Kp dq[0], and the last position dq[0]. v = sum_j start_weights[j] du[j]: the next trial's tau_ilc[0]
    is the Q-filter's output, a weighted mean of the first samples (`start_weights`), and without the filter
    du[0] itself. (With v = du[0] and the filter, the update would move the start with a one-sample pulse
    that costs little in J and that the filter then removes: the start would learn slowly.)
    """

    def __init__(self, Ad, Bd, Kp, Kd, delay, velocity_from_position, dt, start_stiffness=None,
                 start_weights=(1.0,)):
        self.Ad, self.Bd = Ad, Bd
        self.n = n = Ad.shape[-1] // 2
        self.buffer = [slice((2 + j) * n, (3 + j) * n) for j in range(delay + 1)]
        self.states = (3 + delay + bool(velocity_from_position)) * n
        A = np.zeros((self.states, self.states))
        b0, bD = self.buffer[0], self.buffer[-1]
        q, qd = slice(0, n), slice(n, 2 * n)
        A[b0, q] = -np.diag(Kp)
        if velocity_from_position:
            last = slice(self.states - n, self.states)
            A[b0, q] -= np.diag(Kd) / dt
            A[b0, last] = np.diag(Kd) / dt
            A[last, q] = np.eye(n)
        else:
            A[b0, qd] = -np.diag(Kd)
        for before, after in zip(self.buffer[:-1], self.buffer[1:]):
            A[after, before] = np.eye(n)
        self._A, self._x, self._bD = A, slice(0, 2 * n), bD
        self.start_weights = np.asarray(start_weights, float)
        self.Z0 = np.zeros((self.states, n))
        if start_stiffness is not None:
            settle = np.linalg.inv(np.asarray(start_stiffness, float) + np.diag(Kp))
            self.Z0[q] = settle
            for rows in self.buffer:
                self.Z0[rows] = np.eye(n) - np.diag(Kp) @ settle
            if velocity_from_position:
                self.Z0[self.states - n:] = settle

    def A(self, m):
        A = self._A.copy()
        A[self._x, self._x] = self.Ad[m]
        A[self._x, self._bD] = self.Bd[m]
        return A

    @property
    def input_rows(self):
        """Where du enters z (B is the identity there, zero elsewhere)."""
        return self.buffer[0]


def check_weights(Kp, qe, r):
    """Refuse weights the law cannot use: Kp, Qe and r positive and finite, and R = r Qe / Kp^2 a float that is
    neither 0 nor infinite. A joint's R of 0 (Qe = 0, or Kp^2 beyond a float) makes the update singular: the
    change of its torque costs nothing in the last samples, whose effect no sample sees; an infinite R (Kp^2
    below a float) leaves the joint learning nothing."""
    Kp, qe, r = (np.asarray(v, float) for v in (Kp, qe, r))
    for name, values in (("Kp", Kp), ("norm_optimal_qe", qe), ("norm_optimal_r", r)):
        bad = ~np.isfinite(values) | (values <= 0.0)
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(f"{name}[{i + 1}] = {values[i]} must be finite and positive for law = {NAME!r}")
    with np.errstate(all="ignore"):
        R = weights(Kp, qe, r)[1]
    bad = ~np.isfinite(R) | (R < np.finfo(float).tiny)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"Kp[{i + 1}] = {Kp[i]}, norm_optimal_qe[{i + 1}] = {qe[i]} and norm_optimal_r[{i + 1}] = "
                         f"{r[i]} make the weight R = r Qe / Kp^2 = {R[i]:g} for law = {NAME!r}, beyond a float: "
                         "the update would be singular or learn nothing")


def weights(Kp, qe, r):
    """(Qe, R) per joint: Qe = qe, R = r qe / Kp^2."""
    Kp, qe, r = (np.asarray(v, float) for v in (Kp, qe, r))
    return qe, r * qe / Kp**2


def optimal_change(loop, e, Qe, R, held=None):
    """du (N, n) minimising sum (e - C z)' diag(Qe) (e - C z) + du' diag(R) du along `loop`,
    z[0] = Z0 (held + sum_j w[j] du[j]), w = loop.start_weights (L of them), `held` the change of the start's
    torque that comes without du (0 by default).

    Backward, for samples N - 1 .. L: P[N] = 0, s[N] = 0; S = R + B' P B, K = -S^-1 B' P A, k = S^-1 B' s,
    P = C' Qe C + A' P (A + B K), s = C' Qe e + (A + B K)' s. The first L samples, which also set the start,
    together: U = du[:L] stacked, z[m] = Phi[m] U (Phi[0] = Z0 w', Phi[m + 1] = A Phi[m] + B E[m]),
    U = H^-1 (sum Phi' C' Qe (e - C psi) + Phi[L]' (s[L] - P[L] psi[L])), H = sum Phi' C' Qe C Phi + R
    + Phi[L]' P[L] Phi[L], psi the free response from Z0 held. Forward from z[L] = Phi[L] U + psi[L]:
    du = K z + k, z' = A z + B du.
    """
    samples, n = e.shape
    rows = loop.input_rows
    first = min(len(loop.start_weights), samples)
    P = np.zeros((loop.states, loop.states))
    s = np.zeros(loop.states)
    K = np.empty((samples, n, loop.states))
    k = np.empty((samples, n))
    for m in range(samples - 1, first - 1, -1):
        A = loop.A(m)
        PA = P[rows] @ A  # B' P A
        S = np.diag(R) + P[rows, rows]
        K[m] = -np.linalg.solve(S, PA)
        k[m] = np.linalg.solve(S, s[rows])
        closed = A.copy()
        closed[rows] += K[m]
        P = A.T @ (P @ closed)
        P = 0.5 * (P + P.T)
        P[:n, :n] += np.diag(Qe)
        s = closed.T @ s
        s[:n] += Qe * e[m]
    du = np.empty((samples, n))
    Phi = np.kron(loop.start_weights[None, :first], loop.Z0)  # (states, first n): block j is Z0 w[j]
    psi = loop.Z0 @ (np.zeros(n) if held is None else held)
    H = np.diag(np.tile(R, first))
    g = np.zeros(first * n)
    for m in range(first):
        H += Phi[:n].T @ (Qe[:, None] * Phi[:n])
        g += Phi[:n].T @ (Qe * (e[m] - psi[:n]))
        A = loop.A(m)
        Phi = A @ Phi
        Phi[rows, m * n:(m + 1) * n] += np.eye(n)
        psi = A @ psi
    H += Phi.T @ P @ Phi
    g += Phi.T @ (s - P @ psi)
    U = np.linalg.solve(H, g)
    du[:first] = U.reshape(first, n)
    z = Phi @ U + psi
    for m in range(first, samples):
        du[m] = K[m] @ z + k[m]
        z = loop.A(m) @ z
        z[rows] += du[m]
    return du


def start_weights(cutoff, dt, samples):
    """w with Q[x][0] ~ sum_j w[j] x[j]: the Q-filter's output at sample 0 as a weighted sum of its input's first
    START_PERIODS periods of the cutoff (the rest weighs less than 2 % together); [1] without the filter."""
    if cutoff <= 0.0:
        return np.ones(1)
    span = min(samples, int(np.ceil(START_PERIODS / (cutoff * dt))))
    pulses = np.zeros((samples, span))
    pulses[np.arange(span), np.arange(span)] = 1.0
    return q_filter(pulses, cutoff, dt)[0]


def loop_of(Ad, Bd, gains, velocity_from_position, dt, start_stiffness=None):
    """The ClosedLoop of a controller's gains (law.Gains) around its linearised nominal model Ad, Bd; with a
    settled start (start_stiffness given), the start follows the Q-filtered tau_ilc[0]."""
    delay = max(gains.learning_shift - LOOP_SAMPLES, 0)
    weights = (1.0,) if start_stiffness is None else start_weights(gains.q_filter_cutoff, dt, len(Ad))
    return ClosedLoop(Ad, Bd, gains.Kp, gains.Kd, delay, velocity_from_position, dt, start_stiffness, weights)


def scenario_view(start, plant_values):
    """What a scenario tells the law's model of its loop, as controller parameters: whether its trials start
    settled and whether the plant reports the velocity as the difference of the position (only where set)."""
    view = {}
    if str(plant_values.get("velocity_from_position", False)).lower() in ("true", "1"):
        view["norm_optimal_velocity_from_position"] = True
    if start == "settled":
        view["norm_optimal_settled_start"] = True
    return view


def next_norm_optimal_tau_ilc(trial, loop, qe, r):
    """The next trial's tau_ilc from a finished law.Trial: tau_ilc + du, then the pd law's saturation rule,
    Q-filter and bounds."""
    trial.check_complete()
    g = trial.gains
    Qe, R = weights(g.Kp, qe, r)
    held = None
    if g.q_filter_cutoff > 0.0:  # the filter moves tau_ilc[0], and with it a settled start, by itself too
        held = q_filter(trial.tau_ilc, g.q_filter_cutoff, trial.dt)[0] - trial.tau_ilc[0]
    du = optimal_change(loop, trial.e, Qe, R, held)
    bad = ~np.isfinite(du)
    if bad.any():
        m, i = np.argwhere(bad)[0]
        raise ValueError(f"the norm-optimal update is not finite (joint {i + 1}, sample {m}): the law's model of its "
                         "loop is unstable; see norm_optimal_armature")
    return next_tau_ilc(trial.tau_ilc, du, 1.0, shift=0, saturated=trial.saturated, tau_id=trial.tau_id,
                        tau_max=g.tau_max, cutoff=g.q_filter_cutoff, dt=trial.dt, tau_ilc_max=g.tau_ilc_max)
