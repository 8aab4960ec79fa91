/* The iiwa 14 plant's side of the model interface (model.h): its variables and its model data. */
#ifndef CONFIG_H
#define CONFIG_H

#include "platform.h"
#include "variables.h" /* generated: value references, sizes, GUID */

#define MODEL_EXCHANGE_SUPPORTED 1
#define FMU_STATE_SUPPORTED 1

/* Everything that defines an instance's behaviour; an FMU state is a copy of this struct. */
typedef struct {
    double time;
    double q[N_JOINTS], qd[N_JOINTS]; /* continuous states */
    double tau[N_JOINTS];             /* input */
    double q0[N_JOINTS], qd0[N_JOINTS];
    double p[N_P]; /* physical parameters, in the order of ilc_fmi.robot.parameters.PARAMETERS */
    double tau_max[N_JOINTS];
    double platform_accel_rms, platform_accel_rms_z, platform_f_min, platform_f_max, platform_tilt_max;
    double q_offset[N_JOINTS];  /* joint-zero offsets: the dynamics act at q + q_offset */
    double encoder_resolution;  /* rad, quantisation of the reported q; 0 = exact */
    PlatformRocking rocking;
    int n_substeps, seed, trial;
    int input_delay, input_jitter; /* communication steps */
    int tau_saturation, velocity_from_position;
    Platform platform;
    /* Co-Simulation measurement and communication state, reset with the initial state. */
    int steps;                                  /* communication steps taken */
    int last_applied;                           /* index of the command applied in the last step */
    double received[MAX_INPUT_DELAY * 2 + 2][N_JOINTS]; /* ring buffer of the commands received */
    double tau_applied[N_JOINTS];               /* the command acting over the current step */
    int use_applied;                            /* 1 while do_step applies tau_applied */
    double q_reported[N_JOINTS], qd_reported[N_JOINTS];
    int have_reported;                          /* 1 once a step has reported (q, qd) */
    int sampled; /* 1 in Co-Simulation: the measurement effects act at communication points */
} ModelData;

#endif
