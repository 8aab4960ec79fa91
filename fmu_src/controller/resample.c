/* The reference on another time grid, as ilc_fmi/fmu/controller/resample.py computes it (see resample.h).
 *
 * The arithmetic follows numpy's order (powers by pow, the basis weights as powers @ _BASIS.T, then the
 * sum over the six knots from the first) so that the results agree with Python's to the last bit on an
 * FMA-using BLAS, to a few ulps otherwise.
 */
#include "resample.h"

#include <math.h>

/* Quintic Hermite basis on s in [0, 1]: rows are the weights of q0, dt qd0, dt^2 qdd0, q1, dt qd1,
 * dt^2 qdd1; columns the coefficients of s^0 .. s^5 (resample._BASIS). */
static const double BASIS[6][6] = {
    {1.0, 0.0, 0.0, -10.0, 15.0, -6.0}, {0.0, 1.0, 0.0, -6.0, 8.0, -3.0}, {0.0, 0.0, 0.5, -1.5, 1.5, -0.5},
    {0.0, 0.0, 0.0, 10.0, -15.0, 6.0},  {0.0, 0.0, 0.0, -4.0, 7.0, -3.0}, {0.0, 0.0, 0.0, 0.5, -1.0, 0.5},
};

size_t resample_grid_count(double duration, double h)
{
    double last = floor(duration / h + RESAMPLE_GRID_END_TOLERANCE);
    if (!(last >= 0.0) || last >= (double)((size_t)-1 / 2)) /* a negative duration, NaN, h = 0 */
        return 0;
    return (size_t)last + 1;
}

/* weights = powers @ BASIS.T. numpy's matmul runs in BLAS, whose kernels accumulate each dot product
 * with fused multiply-adds from the first term on; fma() rounds the same way, on every platform. */
static void basis_weights(const double powers[6], double weights[6])
{
    int k, j;
    for (k = 0; k < 6; k++) {
        double sum = 0.0;
        for (j = 0; j < 6; j++)
            sum = fma(powers[j], BASIS[k][j], sum);
        weights[k] = sum;
    }
}

void resample_hermite5(double dt, size_t n, size_t columns, const double *q, const double *qd, const double *qdd,
                       double h, size_t m, double *q_out, double *qd_out, double *qdd_out)
{
    double dt2 = dt * dt;
    size_t j, c;
    if (n < 2) { /* no interval to interpolate on: hold the one sample, if any */
        for (j = 0; j < m && n == 1; j++)
            for (c = 0; c < columns; c++) {
                q_out[j * columns + c] = q[c];
                qd_out[j * columns + c] = qd[c];
                qdd_out[j * columns + c] = qdd[c];
            }
        return;
    }
    for (j = 0; j < m; j++) {
        double x = (double)j * h / dt, s, powers[6], d_powers[6], dd_powers[6], w[6], dw[6], ddw[6];
        size_t i;
        int k;
        if (x < 0.0)
            x = 0.0;
        if (x > (double)n - 1.0)
            x = (double)n - 1.0;
        i = (size_t)floor(x);
        if (i > n - 2)
            i = n - 2;
        s = x - (double)i;
        for (k = 0; k < 6; k++)
            powers[k] = pow(s, (double)k);
        d_powers[0] = 0.0;
        dd_powers[0] = dd_powers[1] = 0.0;
        for (k = 1; k < 6; k++)
            d_powers[k] = powers[k - 1] * (double)k;
        for (k = 2; k < 6; k++)
            dd_powers[k] = powers[k - 2] * (double)(k * (k - 1));
        basis_weights(powers, w);
        basis_weights(d_powers, dw);
        basis_weights(dd_powers, ddw);
        for (c = 0; c < columns; c++) {
            const size_t at = i * columns + c, next = (i + 1) * columns + c;
            const double knots[6] = {q[at], dt * qd[at], dt2 * qdd[at], q[next], dt * qd[next], dt2 * qdd[next]};
            double value = 0.0, slope = 0.0, curvature = 0.0;
            for (k = 0; k < 6; k++) {
                value += w[k] * knots[k];
                slope += dw[k] * knots[k];
                curvature += ddw[k] * knots[k];
            }
            q_out[j * columns + c] = value;
            qd_out[j * columns + c] = slope / dt;
            qdd_out[j * columns + c] = curvature / dt2;
        }
    }
}
