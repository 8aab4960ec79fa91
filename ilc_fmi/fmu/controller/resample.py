"""The reference on another time grid: a quintic Hermite spline through q_d, qd_d and qdd_d.

When a host steps the controller with a period h other than the reference's dt, the controller
needs q_d, qd_d and qdd_d at t_n = n h. On each reference interval [t_i, t_i + dt] the spline is
the one quintic polynomial that takes the reference's q_d, qd_d and qdd_d at both ends; the
resampled q_d, qd_d and qdd_d are its value and its first and second time derivatives. Why this one:
- qd_d and qdd_d stay consistent with q_d: they are its exact derivatives, not separately
  interpolated signals, so tau_id = rnea(q_d, qd_d, qdd_d) describes the motion q_d really makes;
- it uses all three signals of the reference (the reference's filtered velocity and acceleration
  are its best knowledge of the motion), is continuous up to the acceleration, passes through
  every reference sample (to rounding) and reproduces any quintic motion exactly;
- it is local (two samples per interval) and vectorised, a few milliseconds for a trial.
Linear interpolation of each signal would break the consistency (the derivative of a piecewise
linear q_d is a staircase, not the interpolated qd_d); a cubic spline through q_d alone would
ignore the reference's velocities and accelerations and its second derivative is only piecewise
linear.

The grid covers the reference's span [0, T]: t_n = n h for n = 0 .. floor(T / h), the last point
counted when it lies within 1e-6 h of T.

numpy only, so that the module can be bundled into the FMU as it is.
"""

import numpy as np

# Quintic Hermite basis on s in [0, 1]: rows are the weights of q0, dt qd0, dt^2 qdd0, q1, dt qd1, dt^2 qdd1,
# columns the coefficients of s^0 .. s^5.
_BASIS = np.array([
    [1.0, 0.0, 0.0, -10.0, 15.0, -6.0],
    [0.0, 1.0, 0.0, -6.0, 8.0, -3.0],
    [0.0, 0.0, 0.5, -1.5, 1.5, -0.5],
    [0.0, 0.0, 0.0, 10.0, -15.0, 6.0],
    [0.0, 0.0, 0.0, -4.0, 7.0, -3.0],
    [0.0, 0.0, 0.0, 0.5, -1.0, 0.5],
])
GRID_END_TOLERANCE = 1e-6  # in steps: a grid point this close to the reference's end is part of the grid


def grid(duration, step):
    """The communication points n * step covering [0, duration]."""
    count = int(np.floor(duration / step + GRID_END_TOLERANCE)) + 1
    return np.arange(count) * step


def hermite5(dt, q, qd, qdd, time):
    """q, qd, qdd (N, m) sampled every dt from 0, evaluated at `time` (M,): three (M, m) arrays."""
    n = len(q)
    x = np.clip(np.asarray(time, dtype=float) / dt, 0.0, n - 1.0)
    i = np.minimum(np.floor(x).astype(int), n - 2)
    s = (x - i)[:, None]
    powers = s ** np.arange(6)
    d_powers = np.concatenate([np.zeros_like(s), powers[:, :5] * np.arange(1, 6)], axis=1)
    dd_powers = np.concatenate([np.zeros((len(s), 2)), powers[:, :4] * (np.arange(2, 6) * np.arange(1, 5))], axis=1)
    knots = (q[i], dt * qd[i], dt**2 * qdd[i], q[i + 1], dt * qd[i + 1], dt**2 * qdd[i + 1])

    def combine(p):
        weights = p @ _BASIS.T  # (M, 6): each basis function at s
        return sum(weights[:, k : k + 1] * knots[k] for k in range(6))

    return combine(powers), combine(d_powers) / dt, combine(dd_powers) / dt**2
