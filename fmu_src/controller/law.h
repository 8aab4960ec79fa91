/* The learning law of the controller, the paper's eqs. (3)-(6): the C twin of ilc_fmi/laws/law.py.
 *
 *   tau      = tau_ilc + tau_id + tau_fb                 (3)
 *   tau_fb   = Kp e + Kd de,  e = q_d - q,  de = qd_d - qd (5)
 *   tau_ilc' = Q[tau_ilc + gamma tau_fb[. + learning_shift]] (6), delay-aware, saturation-aware
 *
 * Messages are law.py's, numbers written as Python writes them. The number of joints, N_JOINTS, is fixed at
 * compile time by the generated variables.h: the gains and the per-sample vectors are arrays of that size.
 */
#ifndef CONTROLLER_LAW_H
#define CONTROLLER_LAW_H

#include <stddef.h>

#include "internal_names.h"
#include "variables.h" /* generated: N_JOINTS, the arm's number of joints */

#define law_check_gains INTERNAL_NAME(law_check_gains)
#define law_trial_init INTERNAL_NAME(law_trial_init)
#define law_trial_free INTERNAL_NAME(law_trial_free)
#define law_sample INTERNAL_NAME(law_sample)
#define law_next_tau_ilc INTERNAL_NAME(law_next_tau_ilc)
#define law_trial_incomplete INTERNAL_NAME(law_trial_incomplete)
#define law_format_number INTERNAL_NAME(law_format_number)

typedef struct {
    double Kp[N_JOINTS], Kd[N_JOINTS]; /* N.m/rad, N.m.s/rad */
    double gamma, gamma_weight[N_JOINTS];
    int saturation;                       /* clip tau at +-tau_max (law.Gains.tau_max given) */
    double tau_max[N_JOINTS];           /* N.m; also the bound of tau_ilc (tau_ilc_max) */
    double q_filter_cutoff;               /* Hz, 0 = no Q-filter */
    int learning_shift;                   /* samples */
} Gains;

/* One trial over n samples of period dt. */
typedef struct {
    size_t n;
    double dt;
    const double *q_d, *qd_d, *tau_id; /* n x N_JOINTS, row-major, owned by the caller */
    double *tau_ilc;                   /* n x N_JOINTS */
    double *tau_fb;                    /* n x N_JOINTS, recorded by law_sample */
    unsigned char *saturated;          /* n x N_JOINTS */
    unsigned char *computed;           /* n */
} Trial;

/* law.Gains' checks, in its order. Returns 0, or -1 with the message in msg. */
int law_check_gains(const Gains *g, char *msg, size_t msg_size);

/* law.Trial: checks the Q-filter against dt and n, allocates; tau_ilc (n x N_JOINTS) is copied, NULL = zeros.
   Returns 0, or -1 with the message (the trial then holds nothing). */
int law_trial_init(Trial *t, size_t n, double dt, const double *q_d, const double *qd_d, const double *tau_id,
                   const double *tau_ilc, const Gains *g, char *msg, size_t msg_size);

/* Release what law_trial_init allocated; safe on a zeroed Trial and twice. */
void law_trial_free(Trial *t);

/* Sample k from the measurement (q, qd): e, tau_fb, tau and the tau_id, tau_ilc used; recorded for learning. */
void law_sample(Trial *t, const Gains *g, size_t k, const double q[N_JOINTS], const double qd[N_JOINTS],
                double e[N_JOINTS], double tau_fb[N_JOINTS], double tau[N_JOINTS],
                double tau_id[N_JOINTS], double tau_ilc[N_JOINTS]);

/* 1 with the message (Trial.incomplete's) when a sample of the trial was not computed, else 0. */
int law_trial_incomplete(const Trial *t, char *msg, size_t msg_size);

/* The next trial's tau_ilc (n x N_JOINTS into out), as law.next_tau_ilc; every sample must have been computed.
   Returns 0, or -1 with the message. */
int law_next_tau_ilc(const Trial *t, const Gains *g, double *out, char *msg, size_t msg_size);

/* x as Python's repr(float) writes it ("400.0", "1e+308", "nan"), into text (at least 32 bytes). */
void law_format_number(double x, char *text);

#endif
