"""The learning law of the controller: the paper's eqs. (3)-(6) for an arm of n joints, plain numpy.

    tau       = tau_ilc + tau_id + tau_fb                        (3)
    tau_id    = rnea(q_d, qd_d, qdd_d, p_nominal)                 (4), the same in every trial
    tau_fb    = Kp e + Kd de,  e = q_d - q,  de = qd_d - qd       (5)
    tau_ilc'  = tau_ilc + gamma tau_fb                            (6), tau_ilc = 0 in trial 0

Indices: `n` is the sample of the reference (time n dt), the paper's k is the trial. A trial
holds the whole reference: tau_id and tau_ilc as arrays of N samples by one column per joint (as
many joints as the gains have), and it records tau_fb at every sample so that the next trial's
tau_ilc can be computed when it ends.

The update is delay-aware (on by default): tau_ilc'[n] = tau_ilc[n] + gamma tau_fb[n + d].
The torque of sample n reaches the arm one sample later (computation delay) and shows in the
measured position and velocity one sample after that (the sampled plant), so tau_fb[n] first
changes at n + 2: d = `learning_shift` = 2 samples. The first d samples of tau_fb are set by the
initial state alone and no torque can change them; the paper's eq. (6) (d = 0) learns from them
anyway and adds the same gamma tau_fb[0] to tau_ilc[0] in every trial, without limit. With the
shift they are never learned from, and the last d samples of tau_ilc, whose effect no sample of
the trial sees, keep their value. d = 0 is the paper's eq. (6) as printed.

The learned torque is kept within the joints' rated torque (`tau_ilc_max`, the datasheet
values in the FMU): a feedforward beyond what a joint can deliver is no feedforward.

Beyond the paper, each off by default:
- per-joint learning gains: joint i learns with gamma * gamma_weight[i] (weights default to 1);
- a Q-filter: tau_ilc' = Q[tau_ilc + gamma tau_fb] with Q a zero-phase Butterworth low-pass
  (order 2 run forwards and backwards), the usual guard against noise piling up over trials;
- torque saturation at tau_max, with an update that knows about it (anti-windup): where the
  total torque saturated, tau_ilc does not learn, and the stored tau_ilc keeps tau_ilc + tau_id
  within +-tau_max.

Monotonic convergence: per joint, with the loop linearised, the error of the learned torque
evolves as Q (1 - gamma z^d T) per trial, T the closed loop from tau_ilc to -tau_fb; it shrinks
in every trial at every frequency when |Q (1 - gamma z^d T)| < 1 (`ilc_fmi.analysis.siso`
computes it).

Only numpy and scipy here, so that the module can be bundled into the FMU as it is.
"""

import math
from dataclasses import dataclass

import numpy as np

Q_FILTER_ORDER = 2

# Defaults of the controller FMU for the KUKA LBR iiwa 14 (another arm brings its own gains). The PD
# gives about 10 rad/s and damping 0.5 on joints whose inertia includes the real arm's reflected
# rotor inertia (1.2-3.4 kg.m2); with gamma = 0.5 the update converges monotonically on smooth
# references. On a plant without armature, joints 6-7 are far lighter and these gains are too high
# for a 1 kHz loop with one sample of delay.
DEFAULT_KP = (400.0, 400.0, 400.0, 400.0, 200.0, 100.0, 100.0)  # N.m/rad
DEFAULT_KD = (40.0, 40.0, 40.0, 40.0, 20.0, 10.0, 10.0)  # N.m.s/rad
DEFAULT_GAMMA = 0.5
DEFAULT_LEARNING_SHIFT = 2  # samples: one of computation delay, one of the sampled plant


def feedback_torque(Kp, Kd, e, de):
    """tau_fb = Kp e + Kd de (eq. 5), gains per joint."""
    return Kp * e + Kd * de


def total_torque(tau_ilc, tau_id, tau_fb, tau_max=None):
    """tau = tau_ilc + tau_id + tau_fb (eq. 3), clipped at +-tau_max when given.

    Returns the torque and a boolean array that is True where the sum was clipped.
    """
    tau = tau_ilc + tau_id + tau_fb
    if tau_max is None:
        return tau, np.zeros(np.shape(tau), dtype=bool)
    return np.clip(tau, -tau_max, tau_max), np.abs(tau) > tau_max


def q_filter(signal, cutoff, dt):
    """Zero-phase low-pass along the time axis (axis 0): Butterworth, forwards and backwards.

    The ends are padded by even reflection: odd reflection (filtfilt's default) keeps the end
    samples as they are, noise included, and a trial's first sample is the one the settled start
    holds the arm with.
    """
    from scipy.signal import butter, filtfilt  # here: importing scipy.signal takes over a second

    b, a = butter(Q_FILTER_ORDER, cutoff, fs=1.0 / dt)
    return filtfilt(b, a, signal, axis=0, padtype="even")


def check_q_filter(cutoff, dt, samples):
    """Refuse a Q-filter cutoff (Hz, 0 = off) that no filter of a trial of `samples` samples of `dt` can have:
    at or above the Nyquist frequency, or below one period over the trial, where the filter passes little
    more than the trial's mean and its design loses every digit (far below, filtfilt's start is singular).
    Also a trial too short for the filter's padding."""
    if cutoff <= 0.0:
        return
    nyquist, slowest = 0.5 / dt, 1.0 / ((samples - 1) * dt) if samples > 1 else math.inf
    if cutoff >= nyquist:
        raise ValueError(f"q_filter_cutoff = {cutoff} Hz must be below the Nyquist frequency {nyquist} Hz")
    if cutoff < slowest:
        raise ValueError(f"q_filter_cutoff = {cutoff:g} Hz must be at least one period over the trial "
                         f"({slowest:.3g} Hz), or 0 for no Q-filter")
    if samples <= 3 * (Q_FILTER_ORDER + 1):
        raise ValueError(f"the Q-filter needs more than {3 * (Q_FILTER_ORDER + 1)} samples, got {samples}")


def next_tau_ilc(tau_ilc, tau_fb, gamma, *, shift=0, saturated=None, tau_id=None, tau_max=None, cutoff=0.0,
                 dt=None, tau_ilc_max=None):
    """The next trial's tau_ilc from this trial's tau_ilc and recorded tau_fb, (samples, joints) each.

    tau_ilc'[n] = Q[tau_ilc + gamma tau_fb[. + shift]][n] (eq. 6 with the update shifted by `shift`
    samples and the optional Q-filter, cutoff in Hz, 0 = off); the last `shift` samples do not
    learn. With tau_max given (saturation on): no learning at samples where tau saturated, and the
    result is clipped so that tau_ilc' + tau_id stays within +-tau_max. With tau_ilc_max given,
    the result is clipped to +-tau_ilc_max.
    """
    n = len(tau_fb)
    correction = np.zeros_like(np.asarray(tau_fb, dtype=float))
    if shift < n:
        correction[: n - shift] = tau_fb[shift:]
    learned = tau_ilc + gamma * correction
    if tau_max is not None:
        learned = np.where(saturated, tau_ilc, learned)
    if cutoff > 0.0:
        learned = q_filter(learned, cutoff, dt)
    if tau_max is not None:
        learned = np.clip(learned, -tau_max - tau_id, tau_max - tau_id)
    if tau_ilc_max is not None:
        learned = np.clip(learned, -tau_ilc_max, tau_ilc_max)
    return learned


def _check_vector(name, value, n_joints, *, positive=False):
    value = np.asarray(value, dtype=float)
    if value.shape != (n_joints,):
        raise ValueError(f"{name} must have {n_joints} entries (one per joint, as Kp), got shape {value.shape}")
    bad = ~np.isfinite(value) | ((value <= 0.0) if positive else (value < 0.0))
    if bad.any():
        i = int(np.argmax(bad))
        need = "positive" if positive else "non-negative"
        raise ValueError(f"{name}[{i + 1}] = {value[i]} must be finite and {need}")
    return value


@dataclass(frozen=True)
class Gains:
    """Controller settings, per joint where it matters (Kp's length is the number of joints); `tau_max` None
    means no saturation."""

    Kp: np.ndarray  # N.m/rad
    Kd: np.ndarray  # N.m.s/rad
    gamma: float  # learning gain, 1
    gamma_weight: np.ndarray | None = None  # per-joint factor on gamma, 1; None = ones
    tau_max: np.ndarray | None = None  # N.m
    q_filter_cutoff: float = 0.0  # Hz, 0 = no Q-filter
    learning_shift: int = DEFAULT_LEARNING_SHIFT  # samples, 0 = the paper's eq. (6) as printed
    tau_ilc_max: np.ndarray | None = None  # N.m, bound of the learned torque; None = unbounded

    def __post_init__(self):
        n_joints = np.size(self.Kp) if np.ndim(self.Kp) == 1 else 0
        if n_joints == 0:
            raise ValueError(f"Kp must have one entry per joint (at least one), got shape {np.shape(self.Kp)}")
        if self.gamma_weight is None:
            object.__setattr__(self, "gamma_weight", np.ones(n_joints))
        for name in ("Kp", "Kd", "gamma_weight"):
            object.__setattr__(self, name, _check_vector(name, getattr(self, name), n_joints))
        gamma = float(self.gamma)
        if not np.isfinite(gamma) or gamma < 0.0:
            raise ValueError(f"gamma = {gamma} must be finite and non-negative")
        object.__setattr__(self, "gamma", gamma)
        if self.tau_max is not None:
            object.__setattr__(self, "tau_max", _check_vector("tau_max", self.tau_max, n_joints, positive=True))
        cutoff = float(self.q_filter_cutoff)
        if not np.isfinite(cutoff) or cutoff < 0.0:
            raise ValueError(f"q_filter_cutoff = {cutoff} Hz must be finite and non-negative (0 = off)")
        object.__setattr__(self, "q_filter_cutoff", cutoff)
        shift = self.learning_shift
        if isinstance(shift, bool) or int(shift) != shift or shift < 0:
            raise ValueError(f"learning_shift = {shift} must be a non-negative whole number of samples")
        object.__setattr__(self, "learning_shift", int(shift))
        if self.tau_ilc_max is not None:
            bound = _check_vector("tau_ilc_max", self.tau_ilc_max, n_joints, positive=True)
            object.__setattr__(self, "tau_ilc_max", bound)


@dataclass(frozen=True)
class Sample:
    """What the controller puts out at one sample."""

    e: np.ndarray
    tau_fb: np.ndarray
    tau: np.ndarray
    tau_id: np.ndarray
    tau_ilc: np.ndarray


class Trial:
    """One trial over a reference of N samples: computes samples and the next trial's tau_ilc."""

    def __init__(self, q_d, qd_d, tau_id, tau_ilc, gains, dt):
        n, n_joints = len(q_d), len(gains.Kp)
        for name, array in (("q_d", q_d), ("qd_d", qd_d), ("tau_id", tau_id), ("tau_ilc", tau_ilc)):
            if np.shape(array) != (n, n_joints):
                raise ValueError(f"{name} must have shape ({n}, {n_joints}) (samples, the gains' joints), "
                                 f"got {np.shape(array)}")
        check_q_filter(gains.q_filter_cutoff, dt, n)
        self.q_d, self.qd_d = np.asarray(q_d, float), np.asarray(qd_d, float)
        self.tau_id, self.tau_ilc = np.asarray(tau_id, float), np.asarray(tau_ilc, float)
        self.gains, self.dt = gains, dt
        self.tau_fb = np.zeros((n, n_joints))
        self.e = np.zeros((n, n_joints))
        self.saturated = np.zeros((n, n_joints), dtype=bool)
        self.computed = np.zeros(n, dtype=bool)

    def __len__(self):
        return len(self.q_d)

    def sample(self, n, q, qd):
        """The controller at sample n from the measurement (q, qd) at time n dt; recorded for learning."""
        g = self.gains
        e = self.q_d[n] - q
        tau_fb = feedback_torque(g.Kp, g.Kd, e, self.qd_d[n] - qd)
        tau, saturated = total_torque(self.tau_ilc[n], self.tau_id[n], tau_fb, g.tau_max)
        self.tau_fb[n], self.e[n], self.saturated[n], self.computed[n] = tau_fb, e, saturated, True
        return Sample(e=e, tau_fb=tau_fb, tau=tau, tau_id=self.tau_id[n], tau_ilc=self.tau_ilc[n])

    def incomplete(self) -> str:
        """Why the trial cannot learn yet (samples not computed), or "" when every sample was."""
        missing = np.flatnonzero(~self.computed)
        if not missing.size:
            return ""
        return (f"the trial is incomplete: {missing.size} of {len(self)} samples not computed "
                f"(first: sample {missing[0]}, t = {missing[0] * self.dt:.6g} s)")

    def check_complete(self):
        """Refuse a trial with samples not computed: no update can learn from it."""
        if self.incomplete():
            raise ValueError(self.incomplete())

    def next_tau_ilc(self):
        """The next trial's tau_ilc; every sample must have been computed."""
        self.check_complete()
        g = self.gains
        return next_tau_ilc(
            self.tau_ilc, self.tau_fb, g.gamma * g.gamma_weight, shift=g.learning_shift, saturated=self.saturated,
            tau_id=self.tau_id, tau_max=g.tau_max, cutoff=g.q_filter_cutoff, dt=self.dt, tau_ilc_max=g.tau_ilc_max,
        )
