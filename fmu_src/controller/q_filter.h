/* The learning update's Q-filter: a zero-phase low-pass, 2nd-order Butterworth run forwards and backwards,
 * as law.q_filter computes it with scipy: filtfilt(*butter(2, cutoff, fs=1/dt), x, axis=0,
 * padtype="even") (pad length 9, initial conditions from lfilter_zi scaled by the end samples).
 */
#ifndef CONTROLLER_Q_FILTER_H
#define CONTROLLER_Q_FILTER_H

#include <stddef.h>

#include "internal_names.h"

#define Q_FILTER_PAD 9 /* 3 * (order + 1) */
#define q_filter_apply INTERNAL_NAME(q_filter_apply)

/* Filter, in place, each of the `columns` columns of the row-major n x columns array x. Needs
 * 0 < cutoff < 0.5 / dt and n > Q_FILTER_PAD; returns 0, or -1 with a reason in msg. */
int q_filter_apply(double *x, size_t n, size_t columns, double cutoff, double dt, char *msg, size_t msg_size);

#endif
