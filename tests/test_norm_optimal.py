"""The norm-optimal law (ilc_fmi.laws.norm_optimal): its Riccati solution against a direct dense solve of
the same quadratic problem, with the lifted map built by simulating the loop sample by sample."""

import numpy as np
import pytest

from ilc_fmi.laws import norm_optimal
from ilc_fmi.laws.linear_model import zero_order_hold

JOINTS, SAMPLES, DT = 2, 50, 1e-3


def _arm(rng):
    """A time-varying, coupled arm of JOINTS joints sampled at DT: (Ad, Bd) per sample."""
    A = np.zeros((SAMPLES, 2 * JOINTS, 2 * JOINTS))
    A[:, :JOINTS, JOINTS:] = np.eye(JOINTS)
    A[:, JOINTS:] = rng.normal(scale=5.0, size=(SAMPLES, JOINTS, 2 * JOINTS))
    B = np.zeros((SAMPLES, 2 * JOINTS, JOINTS))
    B[:, JOINTS:] = np.eye(JOINTS) + 0.3 * rng.normal(size=(SAMPLES, JOINTS, JOINTS))
    return zero_order_hold(A, B, DT)


def _position_response(Ad, Bd, Kp, Kd, delay, by_difference, du, stiffness, weights, held):
    """dq (N, n) of the loop when tau_ilc changes by du: the arm applies over step m the command of sample
    m - 1 - delay, the PD answers the position and the velocity (or the position's backward difference).
    With a stiffness, the arm starts at rest where the PD and held + sum_j weights[j] du[j] hold it against it."""
    x = np.zeros(2 * JOINTS)
    holding = np.zeros(JOINTS)
    if stiffness is not None:
        x[:JOINTS] = np.linalg.solve(stiffness + np.diag(Kp), held + weights @ du[:len(weights)])
        holding = stiffness @ x[:JOINTS]  # = the held change - Kp q: the command that holds it there
    q_before = x[:JOINTS].copy()
    sent = [holding] * (delay + 1)  # sent[j]: the command of sample m - 1 - j
    dq = np.zeros((SAMPLES, JOINTS))
    for m in range(SAMPLES):
        q = x[:JOINTS]
        qd = (q - q_before) / DT if by_difference else x[JOINTS:]
        q_before = q.copy()
        dq[m] = q
        command = -(Kp * q + Kd * qd) + du[m]
        x = Ad[m] @ x + Bd[m] @ sent[delay]
        sent = [command] + sent[:-1]
    return dq


@pytest.mark.parametrize("delay, by_difference, settled, start_samples", [
    (0, False, False, 1), (2, True, False, 1), (1, False, True, 1), (2, True, True, 1), (2, True, True, 7)])
def test_riccati_solution_is_the_dense_least_squares_one(delay, by_difference, settled, start_samples):
    rng = np.random.default_rng(7 + delay)
    Ad, Bd = _arm(rng)
    Kp, Kd = np.array([300.0, 40.0]), np.array([30.0, 6.0])
    e = rng.normal(scale=1e-2, size=(SAMPLES, JOINTS))
    Qe, R = norm_optimal.weights(Kp, [1.0, 2.0], [0.1, 0.3])
    stiffness = rng.normal(scale=20.0, size=(JOINTS, JOINTS)) if settled else None
    weights = np.ones(1) if start_samples == 1 else rng.uniform(0.0, 0.3, start_samples)
    held = rng.normal(size=JOINTS) if settled else np.zeros(JOINTS)
    # The lifted map, column by column: the response to a unit change of one joint's tau_ilc at one sample,
    # and the response to the held torque's change alone.
    free = _position_response(Ad, Bd, Kp, Kd, delay, by_difference, np.zeros((SAMPLES, JOINTS)), stiffness,
                              weights, held).ravel()
    G = np.zeros((SAMPLES * JOINTS, SAMPLES * JOINTS))
    for column in range(SAMPLES * JOINTS):
        du = np.zeros(SAMPLES * JOINTS)
        du[column] = 1.0
        G[:, column] = _position_response(Ad, Bd, Kp, Kd, delay, by_difference, du.reshape(SAMPLES, JOINTS),
                                          stiffness, weights, np.zeros(JOINTS)).ravel()
    W, V = np.diag(np.tile(Qe, SAMPLES)), np.diag(np.tile(R, SAMPLES))
    dense = np.linalg.solve(G.T @ W @ G + V, G.T @ W @ (e.ravel() - free)).reshape(SAMPLES, JOINTS)
    loop = norm_optimal.ClosedLoop(Ad, Bd, Kp, Kd, delay, by_difference, DT, stiffness, weights)
    found = norm_optimal.optimal_change(loop, e, Qe, R, held)
    assert np.abs(dense).max() > 1e-3  # the problem learns something
    np.testing.assert_allclose(found, dense, rtol=0, atol=1e-9 * np.abs(dense).max())
    # a change at sample m first moves the position at m + 2 + delay: none in the last 2 + delay samples
    np.testing.assert_array_equal(found[SAMPLES - 2 - delay:], 0.0)
