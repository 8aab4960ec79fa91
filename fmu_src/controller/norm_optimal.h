/* The norm-optimal learning law (law = "norm-optimal"): the C twin of ilc_fmi/laws/norm_optimal.py.
 *
 * The update du = tau_ilc' - tau_ilc minimises sum_n (e[n] - dq[n])' Qe (e[n] - dq[n]) + du[n]' R du[n] over
 * the trial, dq the change of position du makes in the controller's nominal model linearised along the
 * trial's reference (the generated ilc_controller_rnea_jacobians) and closed by the PD, one sample of
 * computation delay and learning_shift - 2 of communication delay; Qe = norm_optimal_qe, R = norm_optimal_r
 * Qe / Kp^2 per joint; with a settled start the start moves with the Q-filtered du[0], a weighted sum of the
 * first samples. A backward Riccati recursion with its costate driven by e, the first samples solved together
 * with the start, then a forward pass; then
 * the pd law's saturation rule, Q-filter and bounds on tau_ilc + du (law_next_tau_ilc).
 */
#ifndef CONTROLLER_NORM_OPTIMAL_H
#define CONTROLLER_NORM_OPTIMAL_H

#include <stddef.h>

#include "internal_names.h"
#include "law.h"
#include "reference_csv.h"
#include "variables.h" /* generated: N_JOINTS, N_P */

#define NORM_OPTIMAL_NAME "norm-optimal"
#define norm_optimal_check INTERNAL_NAME(norm_optimal_check)
#define norm_optimal_record INTERNAL_NAME(norm_optimal_record)
#define norm_optimal_release INTERNAL_NAME(norm_optimal_release)
#define norm_optimal_next_tau_ilc INTERNAL_NAME(norm_optimal_next_tau_ilc)

typedef struct {
    double qe[N_JOINTS], r[N_JOINTS]; /* the weights, as set */
    double armature[N_JOINTS];        /* kg.m2, added to the nominal model's mass matrix */
    int velocity_from_position;       /* the model's PD acts on the backward difference of q */
    int settled_start;                /* each trial starts at rest where the PD and tau_ilc[0] hold q_d(0) */
    int active;                       /* law = "norm-optimal": the trial's error is recorded */
    double *e;                        /* samples x N_JOINTS: the trial's tracking error, recorded */
    size_t samples;
    int out_of_memory;                /* recording e failed */
} NormOptimal;

/* The weights' checks of norm_optimal.check_weights. Returns 0, or -1 with the message. */
int norm_optimal_check(const NormOptimal *no, const double Kp[N_JOINTS], char *msg, size_t msg_size);

/* Record e of sample k of a trial of n samples (allocated at the first sample of another n). */
void norm_optimal_record(NormOptimal *no, size_t n, size_t k, const double e[N_JOINTS]);

/* Release the recorded error; safe twice. */
void norm_optimal_release(NormOptimal *no);

/* The next trial's tau_ilc (t->n x N_JOINTS into out) from the finished trial t on the reference ref or on
   its resampling onto the trial's grid; p_nominal the nominal model. Returns 0, or -1 with the message. */
int norm_optimal_next_tau_ilc(const NormOptimal *no, const Reference *ref, const Trial *t, const Gains *g,
                              const double p_nominal[N_P], double *out, char *msg, size_t msg_size);

#endif
