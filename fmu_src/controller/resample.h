/* The reference on another time grid (as ilc_fmi/fmu/controller/resample.py): a quintic Hermite spline through
 * q_d, qd_d and qdd_d on each reference interval; the resampled q_d, qd_d and qdd_d are its value and
 * its first and second derivatives at t_m = m h, so the three stay consistent.
 */
#ifndef CONTROLLER_RESAMPLE_H
#define CONTROLLER_RESAMPLE_H

#include <stddef.h>

#include "internal_names.h"

#define RESAMPLE_GRID_END_TOLERANCE 1e-6 /* in steps */
#define resample_grid_count INTERNAL_NAME(resample_grid_count)
#define resample_hermite5 INTERNAL_NAME(resample_hermite5)

/* How many points m h, m = 0, 1, ..., cover [0, duration] (len(resample.grid)): the last one counts when it
 * lies within 1e-6 h beyond duration. 0 for a negative duration or when duration / h is not finite. */
size_t resample_grid_count(double duration, double h);

/* q, qd, qdd: n x columns row-major, sampled every dt from 0 (n >= 2; a single sample is held); writes
 * m x columns arrays at t_j = j h, times beyond the last sample clamped to it as resample.hermite5 does. */
void resample_hermite5(double dt, size_t n, size_t columns, const double *q, const double *qd, const double *qdd,
                       double h, size_t m, double *q_out, double *qd_out, double *qdd_out);

#endif
