"""The trial-to-trial map from its responses to an excitation, and the figures it is judged by.

Both routes of `analyze` run the same experiment: trial by trial, joint j's tau_ilc carries a train of
one-sample pulses of random sign (`excitation`), and what comes back is the change of the next trial's
tau_ilc (the learning update applied to the changed tau_fb) and of -tau_fb. The frequency response of
the map, G(f) (n x n), is the H1 estimate cross-spectrum / input spectrum over Welch segments, the same
estimator for both routes, so that they differ only where the model and the FMUs differ. The lap's
variation of M(q) and the jitter of the delay average over the trial: G is the map's average over it.

Convergence: the error of tau_ilc against what it converges to evolves by G per trial; where the largest
singular value of G is below 1 at every frequency, it shrinks in every trial (monotonic convergence in
the frequency-domain sense; the lifted operator's own norm can differ by the lap's variation).
"""

import numpy as np
from scipy.signal import csd, welch

SEGMENT = 2048  # samples of a Welch segment: 0.49 Hz resolution at 1 kHz, about 8 segments in a 9.8 s trial
EXCITATION_SCALE = 1e-3  # of each joint's rated torque: linear around the trial, far above rounding
BAND_ENERGY = 0.99  # the reference's band holds this fraction of its motion's energy
PREDICTED_TRIALS = 30


def excitation(samples, amplitude, seed):
    """(N, n) pulses of random sign, +-amplitude[j] at every sample but the first (the settled start
    reads the first sample of tau_ilc, and the start must not change)."""
    rng = np.random.default_rng(seed)
    pulses = rng.choice([-1.0, 1.0], size=(samples, len(amplitude))) * np.asarray(amplitude)
    pulses[0] = 0.0
    return pulses


def frequency_response(pulses, responses, dt):
    """(f, G): G[:, i, j] the H1 estimate from pulses[:, j] to responses[j][:, i]; responses[j] (N, n) is
    the response to the pulses in joint j alone."""
    n = pulses.shape[1]
    segment = min(SEGMENT, len(pulses))
    f, _ = welch(pulses[:, 0], fs=1.0 / dt, nperseg=segment, detrend=False)
    G = np.empty((len(f), n, n), dtype=complex)
    for j in range(n):
        _, power = welch(pulses[:, j], fs=1.0 / dt, nperseg=segment, detrend=False)
        for i in range(n):
            _, cross = csd(pulses[:, j], responses[j][:, i], fs=1.0 / dt, nperseg=segment, detrend=False)
            G[:, i, j] = cross / power
    return f, G


def reference_band(q_d, dt):
    """The frequency (Hz) below which the reference's motion (q_d less its mean) holds BAND_ENERGY of its energy."""
    spectrum = np.abs(np.fft.rfft(q_d - q_d.mean(axis=0), axis=0)) ** 2
    energy = np.cumsum(spectrum.sum(axis=1))
    f = np.fft.rfftfreq(len(q_d), dt)
    return float(f[np.searchsorted(energy, BAND_ENERGY * energy[-1])])


def predicted_curve(f, G, mismatch, trials=PREDICTED_TRIALS):
    """RMS of tau_ilc's error in trials 0..trials-1 relative to trial 0, where it is the repetitive torque
    `mismatch` (N, n) the controller's model misses: ||G^k D|| / ||D|| over the Welch segments of D."""
    segment = min(SEGMENT, len(mismatch))
    step = segment // 2
    window = np.hanning(segment)
    starts = range(0, len(mismatch) - segment + 1, step)
    D = np.stack([np.fft.rfft(window[:, None] * mismatch[s:s + segment], axis=0) for s in starts])  # (S, F, n)
    if D.shape[1] != len(f):
        raise ValueError("the mismatch's segments do not match the map's frequencies")
    total = float(np.sum(np.abs(D) ** 2))
    curve, error = [], D
    for _ in range(trials):
        curve.append(np.sqrt(float(np.sum(np.abs(error) ** 2)) / total) if total > 0.0 else 0.0)
        error = np.einsum("fij,sfj->sfi", G, error)
    return curve


def figures(f, G, band_hz):
    """The figures of a map: per joint max |G_jj| over f > 0, the largest singular value over f > 0 and its
    frequency, monotonic, and the per-trial factor in the reference's band (the largest singular value at
    the frequencies up to band_hz, at least the lowest one above 0)."""
    use = f > 0.0
    f, G = f[use], G[use]
    diagonal = np.abs(np.einsum("fjj->fj", G))
    sigma = np.linalg.svd(G, compute_uv=False)[:, 0]
    peak = int(np.argmax(sigma))
    in_band = f <= max(band_hz, f[0])
    return {
        "stable": True,
        "per_joint_max_gain": diagonal.max(axis=0).tolist(),
        "per_joint_peak_frequency_hz": f[np.argmax(diagonal, axis=0)].tolist(),
        "mimo_max_gain": float(sigma[peak]),
        "peak_frequency_hz": float(f[peak]),
        "monotonic": bool(sigma[peak] < 1.0),
        "band_hz": float(band_hz),
        "band_factor": float(sigma[in_band].max()),
    }


def unstable_figures(joints, band_hz):
    """The figures of a loop that is unstable within a trial: no gains, not monotonic."""
    return {"stable": False, "per_joint_max_gain": [None] * joints, "per_joint_peak_frequency_hz": [None] * joints,
            "mimo_max_gain": None, "peak_frequency_hz": None, "monotonic": False, "band_hz": float(band_hz),
            "band_factor": None, "predicted_rms_ratio": None}


def gain_curves(f, G):
    """(f, |G_jj| (F, n), largest singular value (F,)) over f > 0, for the plot."""
    use = f > 0.0
    return f[use], np.abs(np.einsum("fjj->fj", G[use])), np.linalg.svd(G[use], compute_uv=False)[:, 0]
