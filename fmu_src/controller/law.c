/* The learning law (law.h): the same operations in the same order as ilc_fmi/laws/law.py, so that the
 * two agree to the last bit wherever numpy and C round alike. */
#include "law.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "q_filter.h"

#define Q_FILTER_ORDER 2

void law_format_number(double x, char *text) {
    char e[40], digits[20];
    size_t n = 0, i;
    int exponent, precision;
    const char *p;
    char *out = text;
    if (isnan(x)) {
        strcpy(text, "nan");
        return;
    }
    if (isinf(x)) {
        strcpy(text, x > 0 ? "inf" : "-inf");
        return;
    }
    if (x == 0.0) {
        strcpy(text, signbit(x) ? "-0.0" : "0.0");
        return;
    }
    /* The shortest digits that read back as x, as repr finds them. */
    for (precision = 1; precision <= 17; precision++) {
        snprintf(e, sizeof(e), "%.*e", precision - 1, x);
        if (strtod(e, NULL) == x) break;
    }
    if (x < 0) *out++ = '-';
    for (p = e; *p && *p != 'e' && *p != 'E'; p++) {
        if (*p >= '0' && *p <= '9' && n < sizeof(digits) - 1) digits[n++] = *p;
    }
    exponent = atoi(p + 1);
    while (n > 1 && digits[n - 1] == '0') n--;
    if (exponent < -4 || exponent >= 16) {
        *out++ = digits[0];
        if (n > 1) {
            *out++ = '.';
            for (i = 1; i < n; i++) *out++ = digits[i];
        }
        sprintf(out, "e%c%02d", exponent < 0 ? '-' : '+', abs(exponent));
        return;
    }
    if (exponent < 0) {
        *out++ = '0';
        *out++ = '.';
        for (i = 1; i < (size_t)-exponent; i++) *out++ = '0';
        for (i = 0; i < n; i++) *out++ = digits[i];
    } else {
        for (i = 0; i <= (size_t)exponent; i++) *out++ = i < n ? digits[i] : '0';
        *out++ = '.';
        if (n <= (size_t)exponent + 1) *out++ = '0';
        for (i = (size_t)exponent + 1; i < n; i++) *out++ = digits[i];
    }
    *out = '\0';
}

static int check_vector(const char *name, const double *value, int positive, char *msg, size_t msg_size) {
    int i;
    for (i = 0; i < N_JOINTS; i++) {
        if (!isfinite(value[i]) || (positive ? value[i] <= 0.0 : value[i] < 0.0)) {
            char number[32];
            law_format_number(value[i], number);
            snprintf(msg, msg_size, "%s[%d] = %s must be finite and %s", name, i + 1, number,
                     positive ? "positive" : "non-negative");
            return -1;
        }
    }
    return 0;
}

int law_check_gains(const Gains *g, char *msg, size_t msg_size) {
    char number[32];
    if (check_vector("Kp", g->Kp, 0, msg, msg_size) || check_vector("Kd", g->Kd, 0, msg, msg_size) ||
        check_vector("gamma_weight", g->gamma_weight, 0, msg, msg_size))
        return -1;
    if (!isfinite(g->gamma) || g->gamma < 0.0) {
        law_format_number(g->gamma, number);
        snprintf(msg, msg_size, "gamma = %s must be finite and non-negative", number);
        return -1;
    }
    if (g->saturation && check_vector("tau_max", g->tau_max, 1, msg, msg_size)) return -1;
    if (!isfinite(g->q_filter_cutoff) || g->q_filter_cutoff < 0.0) {
        law_format_number(g->q_filter_cutoff, number);
        snprintf(msg, msg_size, "q_filter_cutoff = %s Hz must be finite and non-negative (0 = off)", number);
        return -1;
    }
    if (g->learning_shift < 0) {
        snprintf(msg, msg_size, "learning_shift = %d must be a non-negative whole number of samples",
                 g->learning_shift);
        return -1;
    }
    return check_vector("tau_ilc_max", g->tau_max, 1, msg, msg_size);
}

void law_trial_free(Trial *t) {
    free(t->tau_ilc);
    free(t->tau_fb);
    free(t->saturated);
    free(t->computed);
    memset(t, 0, sizeof(*t));
}

int law_trial_init(Trial *t, size_t n, double dt, const double *q_d, const double *qd_d, const double *tau_id,
                   const double *tau_ilc, const Gains *g, char *msg, size_t msg_size) {
    const double nyquist = 0.5 / dt;
    const size_t values = n * N_JOINTS;
    memset(t, 0, sizeof(*t));
    if (g->q_filter_cutoff >= nyquist) {
        char cutoff[32], limit[32];
        law_format_number(g->q_filter_cutoff, cutoff);
        law_format_number(nyquist, limit);
        snprintf(msg, msg_size, "q_filter_cutoff = %s Hz must be below the Nyquist frequency %s Hz", cutoff, limit);
        return -1;
    }
    /* As law.check_q_filter: below one period over the trial the filter's design loses every digit. */
    if (g->q_filter_cutoff > 0.0 && n > 1 && g->q_filter_cutoff < 1.0 / ((double)(n - 1) * dt)) {
        snprintf(msg, msg_size, "q_filter_cutoff = %g Hz must be at least one period over the trial (%.3g Hz), "
                 "or 0 for no Q-filter", g->q_filter_cutoff, 1.0 / ((double)(n - 1) * dt));
        return -1;
    }
    if (g->q_filter_cutoff > 0.0 && n <= 3 * (Q_FILTER_ORDER + 1)) {
        snprintf(msg, msg_size, "the Q-filter needs more than %d samples, got %lu", 3 * (Q_FILTER_ORDER + 1),
                 (unsigned long)n);
        return -1;
    }
    t->tau_ilc = (double *)calloc(values, sizeof(double));
    t->tau_fb = (double *)calloc(values, sizeof(double));
    t->saturated = (unsigned char *)calloc(values, 1);
    t->computed = (unsigned char *)calloc(n, 1);
    if (!t->tau_ilc || !t->tau_fb || !t->saturated || !t->computed) {
        law_trial_free(t);
        snprintf(msg, msg_size, "out of memory for a trial of %lu samples", (unsigned long)n);
        return -1;
    }
    if (tau_ilc) memcpy(t->tau_ilc, tau_ilc, values * sizeof(double));
    t->n = n;
    t->dt = dt;
    t->q_d = q_d;
    t->qd_d = qd_d;
    t->tau_id = tau_id;
    return 0;
}

/* numpy.clip: NaN stays NaN. */
static double clip(double x, double low, double high) { return x < low ? low : (x > high ? high : x); }

void law_sample(Trial *t, const Gains *g, size_t k, const double q[N_JOINTS], const double qd[N_JOINTS],
                double e[N_JOINTS], double tau_fb[N_JOINTS], double tau[N_JOINTS],
                double tau_id[N_JOINTS], double tau_ilc[N_JOINTS]) {
    const size_t row = k * N_JOINTS;
    int i;
    for (i = 0; i < N_JOINTS; i++) {
        const double sum_ff = t->tau_ilc[row + i] + t->tau_id[row + i];
        double total;
        e[i] = t->q_d[row + i] - q[i];
        tau_fb[i] = g->Kp[i] * e[i] + g->Kd[i] * (t->qd_d[row + i] - qd[i]);
        total = sum_ff + tau_fb[i];
        t->saturated[row + i] = g->saturation && fabs(total) > g->tau_max[i];
        if (g->saturation) total = clip(total, -g->tau_max[i], g->tau_max[i]);
        tau[i] = total;
        tau_id[i] = t->tau_id[row + i];
        tau_ilc[i] = t->tau_ilc[row + i];
        t->tau_fb[row + i] = tau_fb[i];
    }
    t->computed[k] = 1;
}

int law_trial_incomplete(const Trial *t, char *msg, size_t msg_size) {
    size_t k, missing = 0, first = 0;
    for (k = t->n; k-- > 0;) {
        if (!t->computed[k]) {
            missing++;
            first = k;
        }
    }
    if (missing)
        snprintf(msg, msg_size,
                 "the trial is incomplete: %lu of %lu samples not computed (first: sample %lu, t = %.6g s)",
                 (unsigned long)missing, (unsigned long)t->n, (unsigned long)first, (double)first * t->dt);
    return missing > 0;
}

int law_next_tau_ilc(const Trial *t, const Gains *g, double *out, char *msg, size_t msg_size) {
    const size_t n = t->n, shift = (size_t)g->learning_shift;
    size_t k;
    double gamma[N_JOINTS];
    int i;
    if (law_trial_incomplete(t, msg, msg_size)) return -1;
    for (i = 0; i < N_JOINTS; i++) gamma[i] = g->gamma * g->gamma_weight[i];
    for (k = 0; k < n; k++) {
        for (i = 0; i < N_JOINTS; i++) {
            const size_t at = k * N_JOINTS + i;
            const double correction = shift < n && k < n - shift ? t->tau_fb[at + shift * N_JOINTS] : 0.0;
            const double learned = t->tau_ilc[at] + gamma[i] * correction;
            out[at] = g->saturation && t->saturated[at] ? t->tau_ilc[at] : learned;
        }
    }
    if (g->q_filter_cutoff > 0.0 && q_filter_apply(out, n, N_JOINTS, g->q_filter_cutoff, t->dt, msg, msg_size))
        return -1;
    for (k = 0; k < n; k++) {
        for (i = 0; i < N_JOINTS; i++) {
            const size_t at = k * N_JOINTS + i;
            if (g->saturation) out[at] = clip(out[at], -g->tau_max[i] - t->tau_id[at], g->tau_max[i] - t->tau_id[at]);
            out[at] = clip(out[at], -g->tau_max[i], g->tau_max[i]);
        }
    }
    return 0;
}
