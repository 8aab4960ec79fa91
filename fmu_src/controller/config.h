/* The learning controller's side of the model interface (model.h): its variables and its model data. */
#ifndef CONFIG_H
#define CONFIG_H

#include <stddef.h>

#include "law.h"
#include "norm_optimal.h"
#include "reference_csv.h"
#include "variables.h" /* generated: value references, sizes, GUID */

#define MODEL_EXCHANGE_SUPPORTED 0
#define FMU_STATE_SUPPORTED 0 /* the model data own heap memory */

/* As in ilc_fmi/fmu/controller/slave.py: masters with integer clocks round the step (libcosim steps whole
   nanoseconds), both stay far below half a sample. */
#define STEP_TOLERANCE 1e-5 /* relative, on the communication step size */
#define GRID_TOLERANCE 0.05 /* in samples, on the communication point */

/* The last initialization's reference and tau_id, kept across resets: the next trial reuses them when the
   file holds the same bytes and the nominal model is the same (trial after trial). */
typedef struct {
    Reference ref;
    double *tau_id;         /* tau_id on the reference's samples */
    char *bytes;            /* the file as it was parsed */
    size_t size;
    double p_nominal[N_P];  /* the nominal model tau_id was computed with */
} KeptReference;

typedef struct {
    double time;
    /* The variables. */
    double signals[N_SIGNALS][N_JOINTS]; /* q, qd, tau, tau_id, tau_fb, tau_ilc, e: vr = N_JOINTS * row + joint */
    double Kp[N_JOINTS], Kd[N_JOINTS], gamma, gamma_weight[N_JOINTS], q_filter_cutoff, tau_max[N_JOINTS];
    double p_nominal[N_P]; /* nominal.*, in the order of ilc_fmi.robot.parameters.PARAMETERS */
    int learning_shift, tau_saturation, trial;
    NormOptimal norm_optimal; /* its weights and option; from the end of initialization on, the trial's error */
    char *strings[N_STRING_VR]; /* reference, memory_in, memory_out: the instance's own copies */
    /* What the instance keeps, from instantiation on. */
    char *resources; /* the resources folder, with a trailing '/'; NULL when the host gave none */
    KeptReference kept;
    /* Initialization mode. */
    int initializing;         /* in it: reading an output computes sample 0 */
    int prepared;             /* the trial below is made from the parameters as they are now */
    /* From the end of initialization on (or from an output read in initialization mode); released by a
       reset. */
    int initialized;          /* parameters are fixed */
    Gains gains;
    double *memory_in;        /* tau_ilc as read from memory_in, memory_rows x N_JOINTS; NULL in trial 0 */
    size_t memory_rows;
    double *grid_q_d, *grid_qd_d, *grid_tau_id; /* the reference resampled onto another step's grid */
    Trial trial_data;         /* the trial on its grid */
    int grid_fixed;           /* the first step has fixed the grid */
} ModelData;

#endif
