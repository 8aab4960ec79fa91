/* The Q-filter: scipy.signal.filtfilt(*butter(2, cutoff, fs=1/dt), x, axis=0, padtype="even"), see q_filter.h.
 *
 * Each step follows scipy's so that the results agree to rounding: butter's bilinear transform with
 * prewarping (in closed form for the two poles), lfilter_zi's steady state, lfilter's transposed direct
 * form II, filtfilt's even extension by 9 samples at both ends.
 */
#include "q_filter.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

typedef struct {
    double b[3], a[3]; /* a[0] = 1 */
    double zi[2];      /* the state of a unit step's steady state (lfilter_zi) */
} Butterworth2;

/* Complex division as numpy does it (Smith's method), so that the coefficients round as scipy's. */
static void divide(double ar, double ai, double br, double bi, double *re, double *im)
{
    if (fabs(br) >= fabs(bi)) {
        double ratio = bi / br, scale = 1.0 / (br + bi * ratio);
        *re = (ar + ai * ratio) * scale;
        *im = (ai - ar * ratio) * scale;
    } else {
        double ratio = br / bi, scale = 1.0 / (bi + br * ratio);
        *re = (ar * ratio + ai) * scale;
        *im = (ai * ratio - ar) * scale;
    }
}

/* butter(2, cutoff, fs=1/dt) step by step as scipy computes it: the analog prototype's poles
 * -exp(+-j pi/4), scaled to the prewarped frequency, mapped by z = (4 + p) / (4 - p) (scipy normalises
 * to fs = 2), two zeros at z = -1. The poles are conjugate, so one of them is enough. */
static void design(double cutoff, double dt, Butterworth2 *filter)
{
    double fs = 1.0 / dt;
    double wn = 2.0 * cutoff / fs;
    double warped = 2.0 * 2.0 * tan(M_PI * wn / 2.0);
    /* p = warped * -exp(j pi m / 4) for m = -1 (and its conjugate for m = 1) */
    double pole_re = warped * -cos(M_PI / 4.0), pole_im = warped * sin(M_PI / 4.0);
    double z_re, z_im, product_re, product_im, inverse_re, inverse_im, gain;
    divide(4.0 + pole_re, pole_im, 4.0 - pole_re, -pole_im, &z_re, &z_im);
    /* gain = warped^2 * Re(1 / ((4 - p1)(4 - p2))) */
    product_re = (4.0 - pole_re) * (4.0 - pole_re) - (-pole_im) * pole_im;
    product_im = (4.0 - pole_re) * pole_im + (-pole_im) * (4.0 - pole_re);
    divide(1.0, 0.0, product_re, product_im, &inverse_re, &inverse_im);
    gain = warped * warped * inverse_re;

    filter->b[0] = gain;
    filter->b[1] = 2.0 * gain;
    filter->b[2] = gain;
    filter->a[0] = 1.0;
    filter->a[1] = -z_re - z_re;                 /* -(z1 + z2) */
    filter->a[2] = z_re * z_re - z_im * -z_im;   /* z1 z2 */

    /* lfilter_zi: zi = A zi + B with A the transposed companion matrix, B = b[1:] - a[1:] b[0], i.e.
     * (I - A) zi = B, solved as LAPACK's dgesv does (LU with partial pivoting, the multiplier by the
     * pivot's reciprocal): at low cutoffs the system is ill-conditioned, and the same steps give
     * numpy.linalg.solve's rounding. */
    {
        double m[2][2], rhs[2], factor, upper, x1;
        int pivot, other;
        m[0][0] = 1.0 + filter->a[1];
        m[0][1] = -1.0;
        m[1][0] = filter->a[2];
        m[1][1] = 1.0;
        rhs[0] = filter->b[1] - filter->a[1] * filter->b[0];
        rhs[1] = filter->b[2] - filter->a[2] * filter->b[0];
        pivot = fabs(m[1][0]) > fabs(m[0][0]) ? 1 : 0;
        other = 1 - pivot;
        factor = m[other][0] * (1.0 / m[pivot][0]);
        upper = m[other][1] - factor * m[pivot][1];
        x1 = (rhs[other] - factor * rhs[pivot]) / upper;
        filter->zi[1] = x1;
        filter->zi[0] = (rhs[pivot] - m[pivot][1] * x1) / m[pivot][0];
    }
}

/* lfilter(b, a, x, zi=zi * x[0]) in place on x[0 .. length-1] (stride 1). */
static void run_forwards(const Butterworth2 *f, double *x, size_t length, double start)
{
    double z0 = f->zi[0] * start, z1 = f->zi[1] * start;
    size_t k;
    for (k = 0; k < length; k++) {
        double in = x[k];
        double out = z0 + f->b[0] * in;
        z0 = z1 + in * f->b[1] - out * f->a[1];
        z1 = in * f->b[2] - out * f->a[2];
        x[k] = out;
    }
}

static void run_backwards(const Butterworth2 *f, double *x, size_t length, double start)
{
    double z0 = f->zi[0] * start, z1 = f->zi[1] * start;
    size_t k;
    for (k = length; k-- > 0;) {
        double in = x[k];
        double out = z0 + f->b[0] * in;
        z0 = z1 + in * f->b[1] - out * f->a[1];
        z1 = in * f->b[2] - out * f->a[2];
        x[k] = out;
    }
}

int q_filter_apply(double *x, size_t n, size_t columns, double cutoff, double dt, char *msg, size_t msg_size)
{
    Butterworth2 filter;
    double *padded;
    size_t column, k, length;

    if (n <= Q_FILTER_PAD) {
        snprintf(msg, msg_size, "the Q-filter needs more than %d samples, got %lu", Q_FILTER_PAD, (unsigned long)n);
        return -1;
    }
    if (!(dt > 0.0) || !(cutoff > 0.0) || !(cutoff < 0.5 / dt)) {
        snprintf(msg, msg_size, "the Q-filter needs 0 < cutoff < 0.5 / dt, got cutoff %.17g Hz, dt %.17g s", cutoff, dt);
        return -1;
    }
    if (columns == 0)
        return 0;
    length = n + 2 * Q_FILTER_PAD;
    padded = (double *)malloc(length * sizeof(double));
    if (padded == NULL) {
        snprintf(msg, msg_size, "out of memory for the Q-filter");
        return -1;
    }
    design(cutoff, dt, &filter);
    for (column = 0; column < columns; column++) {
        /* even extension: x[9] .. x[1], x[0] .. x[n-1], x[n-2] .. x[n-10] */
        for (k = 0; k < n; k++)
            padded[Q_FILTER_PAD + k] = x[k * columns + column];
        for (k = 1; k <= Q_FILTER_PAD; k++) {
            padded[Q_FILTER_PAD - k] = padded[Q_FILTER_PAD + k];
            padded[Q_FILTER_PAD + n - 1 + k] = padded[Q_FILTER_PAD + n - 1 - k];
        }
        run_forwards(&filter, padded, length, padded[0]);
        run_backwards(&filter, padded, length, padded[length - 1]);
        for (k = 0; k < n; k++)
            x[k * columns + column] = padded[Q_FILTER_PAD + k];
    }
    free(padded);
    return 0;
}
