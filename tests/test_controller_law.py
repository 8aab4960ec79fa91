"""The learning law against hand computations: eqs. (3), (5), (6), gains, Q-filter, saturation."""

import numpy as np
import pytest

from ilc_fmi.laws import law

ONES = np.ones(7)


def gains(**kwargs):
    """Gains for hand computations; the update unshifted (eq. 6 as printed) unless a test asks."""
    values = dict(Kp=[10.0, 20, 30, 40, 50, 60, 70], Kd=[1.0, 2, 3, 4, 5, 6, 7], gamma=0.5, learning_shift=0)
    values.update(kwargs)
    return law.Gains(**values)


def small_trial(n=4, **kwargs):
    q_d = np.arange(n * 7, dtype=float).reshape(n, 7) * 0.01
    qd_d = np.full((n, 7), 0.1)
    tau_id = np.full((n, 7), 5.0)
    tau_ilc = np.full((n, 7), -1.0)
    return law.Trial(q_d, qd_d, tau_id, tau_ilc, gains(**kwargs), dt=0.001)


def test_sample_is_the_torque_sum_of_eqs_3_and_5():
    trial = small_trial()
    q = trial.q_d[2] - 0.02  # e = 0.02 on every joint
    qd = np.full(7, 0.4)  # de = 0.1 - 0.4 = -0.3
    s = trial.sample(2, q, qd)
    tau_fb = np.array([10.0, 20, 30, 40, 50, 60, 70]) * 0.02 + np.array([1.0, 2, 3, 4, 5, 6, 7]) * -0.3
    np.testing.assert_allclose(s.e, 0.02, rtol=1e-12)
    np.testing.assert_allclose(s.tau_fb, tau_fb, rtol=1e-12)
    np.testing.assert_allclose(s.tau, -1.0 + 5.0 + tau_fb, rtol=1e-12)
    assert trial.computed.tolist() == [False, False, True, False]


def test_update_of_eq_6():
    trial = small_trial()
    for n in range(len(trial)):
        trial.sample(n, trial.q_d[n] - 0.01 * n, trial.qd_d[n])  # tau_fb = Kp * 0.01 n
    expected = -1.0 + 0.5 * np.outer(0.01 * np.arange(4), [10.0, 20, 30, 40, 50, 60, 70])
    np.testing.assert_allclose(trial.next_tau_ilc(), expected, rtol=1e-12, atol=1e-15)


def test_delay_aware_update_learns_from_the_sample_the_torque_reaches():
    n, shift = 6, 2
    trial = small_trial(n=n, learning_shift=shift)
    for k in range(n):
        trial.sample(k, trial.q_d[k] - 0.01 * (k + 1), trial.qd_d[k])  # tau_fb[k] = Kp 0.01 (k + 1)
    kp = np.array([10.0, 20, 30, 40, 50, 60, 70])
    expected = np.full((n, 7), -1.0)
    for k in range(n - shift):
        expected[k] += 0.5 * kp * 0.01 * (k + 1 + shift)  # tau_ilc[k] <- tau_fb[k + 2]
    np.testing.assert_allclose(trial.next_tau_ilc(), expected, rtol=1e-12, atol=1e-14)
    # tau_fb[0] and tau_fb[1] (set by the initial state) are never learned from; the last two
    # samples of tau_ilc keep their value.
    np.testing.assert_array_equal(trial.next_tau_ilc()[n - shift:], -1.0)


def test_the_default_update_is_shifted_by_the_loop_delay():
    assert law.DEFAULT_LEARNING_SHIFT == 2
    assert law.Gains(Kp=ONES, Kd=ONES, gamma=1.0).learning_shift == 2


def test_learned_torque_stays_within_its_bound():
    n = 4
    tau_ilc = np.full((n, 7), 150.0)
    tau_fb = np.full((n, 7), 40.0)
    bound = np.array([320.0, 320, 176, 176, 110, 40, 40])
    learned = law.next_tau_ilc(tau_ilc, tau_fb, 1.0, tau_ilc_max=bound)
    np.testing.assert_allclose(learned, np.tile(np.minimum(190.0, bound), (n, 1)))
    learned = law.next_tau_ilc(-tau_ilc, -tau_fb, 1.0, tau_ilc_max=bound)
    np.testing.assert_allclose(learned, np.tile(-np.minimum(190.0, bound), (n, 1)))


def test_update_needs_every_sample():
    trial = small_trial()
    trial.sample(0, trial.q_d[0], trial.qd_d[0])
    with pytest.raises(ValueError, match="3 of 4 samples not computed"):
        trial.next_tau_ilc()


def test_per_joint_learning_gains():
    weight = np.array([1.0, 0.0, 2.0, 1.0, 1.0, 0.5, 1.0])
    trial = small_trial(gamma_weight=weight)
    for n in range(len(trial)):
        trial.sample(n, trial.q_d[n] - 0.1, trial.qd_d[n])
    tau_fb = np.array([10.0, 20, 30, 40, 50, 60, 70]) * 0.1
    np.testing.assert_allclose(trial.next_tau_ilc(), np.tile(-1.0 + 0.5 * weight * tau_fb, (4, 1)), rtol=1e-12)


def test_zero_gamma_keeps_the_memory():
    trial = small_trial(gamma=0.0)
    for n in range(len(trial)):
        trial.sample(n, trial.q_d[n] - 0.1, trial.qd_d[n])
    np.testing.assert_array_equal(trial.next_tau_ilc(), trial.tau_ilc)


def test_q_filter_attenuates_high_frequency_keeps_low_without_phase():
    dt = 1e-3
    t = np.arange(2000) * dt
    low, high = np.sin(2 * np.pi * 1.0 * t), np.sin(2 * np.pi * 100.0 * t)
    signal = np.column_stack([low + 0.5 * high] * 7)
    filtered = law.q_filter(signal, cutoff=10.0, dt=dt)
    inner = slice(200, -200)  # away from the ends, where the padding acts
    np.testing.assert_allclose(filtered[inner, 0], low[inner], atol=0.02)  # zero phase: no lag
    spectrum = np.abs(np.fft.rfft(filtered[:, 3] - low))
    freq = np.fft.rfftfreq(len(t), dt)
    assert spectrum[np.argmin(np.abs(freq - 100.0))] < 0.01 * np.abs(np.fft.rfft(0.5 * high)).max()


def test_q_filter_in_the_update():
    n, dt = 1000, 1e-3
    t = np.arange(n) * dt
    noise = np.random.default_rng(0).normal(0.0, 0.2, (n, 7))
    q_d = np.zeros((n, 7))
    trial = law.Trial(q_d, q_d, q_d, q_d, gains(gamma=1.0, q_filter_cutoff=5.0), dt)
    for k in range(n):
        trial.sample(k, -np.sin(2 * np.pi * t[k]) * ONES / 10.0 - noise[k] / 10.0, np.zeros(7))
    learned = trial.next_tau_ilc()  # Q[Kp (sin + noise) / 10]
    expected = np.outer(np.sin(2 * np.pi * t), [1.0, 2, 3, 4, 5, 6, 7])
    assert np.abs(learned - expected)[100:-100].max() < 0.15 * np.abs(expected).max()
    unfiltered = law.next_tau_ilc(trial.tau_ilc, trial.tau_fb, 1.0)
    assert np.std(np.diff(learned, axis=0)) < 0.05 * np.std(np.diff(unfiltered, axis=0))


def test_saturation_clips_and_does_not_learn_there():
    tau_max = np.full(7, 10.0)
    trial = small_trial(tau_max=tau_max, gamma=1.0)
    trial.sample(0, trial.q_d[0] - 0.01, trial.qd_d[0])  # tau_fb = Kp 0.01, small
    big = trial.sample(1, trial.q_d[1] - 1.0, trial.qd_d[1])  # tau_fb = Kp, clips on joints 2..7
    trial.sample(2, trial.q_d[2], trial.qd_d[2])
    trial.sample(3, trial.q_d[3], trial.qd_d[3])
    assert np.all(np.abs(big.tau) <= tau_max)
    np.testing.assert_allclose(big.tau, [10.0] * 7)  # joint 1: -1 + 5 + 10 = 14 -> 10 too
    assert trial.saturated[1].all() and not trial.saturated[[0, 2, 3]].any()
    learned = trial.next_tau_ilc()
    np.testing.assert_allclose(learned[1], -1.0)  # saturated: no learning
    np.testing.assert_allclose(learned[0], -1.0 + np.array([10.0, 20, 30, 40, 50, 60, 70]) * 0.01)


def test_saturation_keeps_the_feedforward_within_limits():
    tau_max = np.full(7, 10.0)
    n = 3
    tau_id = np.full((n, 7), 8.0)
    tau_ilc = np.zeros((n, 7))
    tau_fb = np.full((n, 7), 1.5)  # tau = 9.5: no clipping, but 8 + 1.5 * 2 = 11 would exceed
    learned = law.next_tau_ilc(tau_ilc, tau_fb, 2.0, saturated=np.zeros((n, 7), bool), tau_id=tau_id,
                               tau_max=tau_max)
    np.testing.assert_allclose(learned + tau_id, 10.0)
    free = law.next_tau_ilc(tau_ilc, tau_fb, 2.0)
    np.testing.assert_allclose(free, 3.0)  # without saturation handling the update is plain eq. (6)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(Kp=[10.0, -1, 3, 4, 5, 6, 7]), r"Kp\[2\] = -1.0 must be finite and non-negative"),
        (dict(Kd=[1.0, 2, 3, float("nan"), 5, 6, 7]), r"Kd\[4\] = nan must be finite"),
        (dict(gamma=-0.1), "gamma = -0.1 must be finite and non-negative"),
        (dict(gamma=float("nan")), "gamma = nan"),
        (dict(gamma_weight=[1.0] * 6 + [-2.0]), r"gamma_weight\[7\] = -2.0"),
        (dict(tau_max=[0.0] * 7), r"tau_max\[1\] = 0.0 must be finite and positive"),
        (dict(q_filter_cutoff=-1.0), "q_filter_cutoff = -1.0 Hz"),
        (dict(Kp=[1.0] * 6), r"Kd must have 6 entries \(one per joint, as Kp\), got shape \(7,\)"),
        (dict(Kp=[]), r"Kp must have one entry per joint \(at least one\), got shape \(0,\)"),
        (dict(gamma_weight=[1.0] * 8), r"gamma_weight must have 7 entries"),
        (dict(learning_shift=-1), "learning_shift = -1 must be a non-negative whole number"),
        (dict(learning_shift=1.5), "learning_shift = 1.5 must be a non-negative whole number"),
        (dict(tau_ilc_max=[1.0] * 6 + [0.0]), r"tau_ilc_max\[7\] = 0.0 must be finite and positive"),
    ],
)
def test_bad_gains_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gains(**kwargs)


def test_q_filter_cutoff_must_be_below_nyquist():
    with pytest.raises(ValueError, match="below the Nyquist frequency 500.0 Hz"):
        small_trial(n=100, q_filter_cutoff=500.0)


@pytest.mark.parametrize("n_joints", [1, 2, 12])
def test_any_number_of_joints_is_each_joint_on_its_own(n_joints):
    """An arm of n joints: the gains say n, and each joint's torque and update are what a 1-joint law gives."""
    rng = np.random.default_rng(n_joints)
    n = 40
    q_d, qd_d, tau_id, tau_ilc = (rng.normal(size=(n, n_joints)) for _ in range(4))
    kp, kd = rng.uniform(1, 50, n_joints), rng.uniform(0, 5, n_joints)
    weight, tau_max = rng.uniform(0, 1, n_joints), rng.uniform(2, 4, n_joints)
    settings = dict(gamma=0.7, tau_max=tau_max, tau_ilc_max=tau_max, learning_shift=2, q_filter_cutoff=50.0)
    whole = law.Trial(q_d, qd_d, tau_id, tau_ilc, law.Gains(Kp=kp, Kd=kd, gamma_weight=weight, **settings), 1e-3)
    assert np.array_equal(law.Gains(Kp=kp, Kd=kd, gamma=0.5).gamma_weight, np.ones(n_joints))
    joints = [law.Trial(q_d[:, [i]], qd_d[:, [i]], tau_id[:, [i]], tau_ilc[:, [i]],
                        law.Gains(Kp=kp[[i]], Kd=kd[[i]], gamma_weight=weight[[i]],
                                  **{k: v[[i]] if isinstance(v, np.ndarray) else v for k, v in settings.items()}),
                        1e-3) for i in range(n_joints)]
    for k in range(n):
        q, qd = q_d[k] + rng.normal(scale=0.1, size=n_joints), rng.normal(size=n_joints)
        s = whole.sample(k, q, qd)
        for i, joint in enumerate(joints):
            assert joint.sample(k, q[[i]], qd[[i]]).tau[0] == s.tau[i]
    update = whole.next_tau_ilc()
    assert update.shape == (n, n_joints)
    for i, joint in enumerate(joints):
        assert np.array_equal(joint.next_tau_ilc()[:, 0], update[:, i])


def test_a_trial_needs_as_many_joints_as_the_gains():
    with pytest.raises(ValueError, match=r"q_d must have shape \(4, 7\) \(samples, the gains' joints\), got \(4, 6\)"):
        law.Trial(np.zeros((4, 6)), np.zeros((4, 6)), np.zeros((4, 6)), np.zeros((4, 6)), gains(), dt=0.001)
