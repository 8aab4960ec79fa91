"""The arm linearised along a reference, from the Jacobians of its inverse dynamics: plain numpy, so that the
controller FMU can use it as `ilc_fmi.analysis.linearised` does.

With rnea(q, qd, forward_dynamics(q, qd, tau)) = tau, d qdd = M^-1 (d tau - d rnea/d q d q - d rnea/d qd d qd):
a time-varying system in x = (q, qd), sampled with a zero-order hold at every sample.
"""

import numpy as np

TAYLOR_TERMS = 8  # of the zero-order hold's matrix exponential; ||A dt|| is below 0.1 here


def state_space(dtau_dq, dtau_dqd, M):
    """(A, B) per sample, (N, 2n, 2n) and (N, 2n, n), from d rnea/d q, d rnea/d qd and M per sample, (N, n, n)."""
    samples, n = len(M), M.shape[-1]
    M_inv = np.linalg.inv(M)
    A = np.zeros((samples, 2 * n, 2 * n))
    A[:, :n, n:] = np.eye(n)
    A[:, n:, :n] = -M_inv @ dtau_dq
    A[:, n:, n:] = -M_inv @ dtau_dqd
    B = np.zeros((samples, 2 * n, n))
    B[:, n:] = M_inv
    return A, B


def zero_order_hold(A, B, dt):
    """(Ad, Bd) per sample: exp([[A, B], [0, 0]] dt) by its Taylor series."""
    states, inputs = A.shape[-1], B.shape[-1]
    block = np.zeros(A.shape[:-2] + (states + inputs, states + inputs))
    block[..., :states, :states] = A * dt
    block[..., :states, states:] = B * dt
    result = np.broadcast_to(np.eye(states + inputs), block.shape).copy()
    term = result.copy()
    for k in range(1, TAYLOR_TERMS + 1):
        term = term @ block / k
        result += term
    return result[..., :states, :states], result[..., :states, states:]


def jacobians_along(jacobians, q_d, qd_d, qdd_d, p):
    """(d rnea/d q, d rnea/d qd, M), (N, n, n) each, of the CasADi Function `jacobians` (q, qd, qdd, p) ->
    (dtau_dq, dtau_dqd, M) at every sample of a reference, (N, n) arrays."""
    samples, n = np.shape(q_d)
    found = jacobians.map(samples)(q_d.T, qd_d.T, qdd_d.T, np.tile(np.asarray(p, float)[:, None], (1, samples)))
    # map() puts the samples side by side: (n, n N) -> (N, n, n)
    return tuple(np.array(m).reshape(n, samples, n).transpose(1, 0, 2) for m in found)
