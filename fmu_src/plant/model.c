#include <math.h>
#include <stdio.h>
#include <string.h>

#include "forward_dynamics.h" /* generated: the arm's FORWARD_DYNAMICS(q, qd, tau, p) -> qdd and its FD_SZ_* */
#include "model.h"

static ModelStatus fail(char *msg, const char *format, const char *name, double value) {
    snprintf(msg, MODEL_MESSAGE_SIZE, format, name, value);
    return MODEL_ERROR;
}

/* A numerical failure: the integration cannot go on from here, the caller's data are left as they were. */
static ModelStatus discard(char *msg, const char *format, const char *name, double value) {
    snprintf(msg, MODEL_MESSAGE_SIZE, format, name, value);
    return MODEL_DISCARD;
}

static int in_block(unsigned int vr, unsigned int first, unsigned int count) {
    return vr >= first && vr < first + count;
}

/* Where a stored Real lives in the model data; NULL for computed values (derivatives, a_base, g_eff). */
static double *real_ref(ModelData *m, unsigned int vr) {
    if (in_block(vr, VR_Q, N_JOINTS)) return &m->q[vr - VR_Q];
    if (in_block(vr, VR_QD, N_JOINTS)) return &m->qd[vr - VR_QD];
    if (in_block(vr, VR_TAU, N_JOINTS)) return &m->tau[vr - VR_TAU];
    if (in_block(vr, VR_Q0, N_JOINTS)) return &m->q0[vr - VR_Q0];
    if (in_block(vr, VR_QD0, N_JOINTS)) return &m->qd0[vr - VR_QD0];
    if (in_block(vr, VR_TAU_MAX, N_JOINTS)) return &m->tau_max[vr - VR_TAU_MAX];
    if (in_block(vr, VR_P, N_P)) return &m->p[vr - VR_P];
    if (in_block(vr, VR_Q_OFFSET, N_JOINTS)) return &m->q_offset[vr - VR_Q_OFFSET];
    switch (vr) {
    case VR_PLATFORM_ACCEL_RMS: return &m->platform_accel_rms;
    case VR_PLATFORM_ACCEL_RMS_Z: return &m->platform_accel_rms_z;
    case VR_PLATFORM_F_MIN: return &m->platform_f_min;
    case VR_PLATFORM_F_MAX: return &m->platform_f_max;
    case VR_PLATFORM_TILT_MAX: return &m->platform_tilt_max;
    case VR_ENCODER_RESOLUTION: return &m->encoder_resolution;
    case VR_PLATFORM_ROCK_RMS: return &m->rocking.rock_rms;
    case VR_PLATFORM_ROCK_F_MIN: return &m->rocking.rock_f_min;
    case VR_PLATFORM_ROCK_F_MAX: return &m->rocking.rock_f_max;
    case VR_PLATFORM_PIVOT_HEIGHT: return &m->rocking.pivot_height;
    case VR_FRICTION_VARIATION: return &m->rocking.friction_variation;
    default: return NULL;
    }
}

static int *integer_ref(ModelData *m, unsigned int vr) {
    switch (vr) {
    case VR_N_SUBSTEPS: return &m->n_substeps;
    case VR_SEED: return &m->seed;
    case VR_TRIAL: return &m->trial;
    case VR_INPUT_DELAY: return &m->input_delay;
    case VR_INPUT_JITTER: return &m->input_jitter;
    default: return NULL;
    }
}

static int *boolean_ref(ModelData *m, unsigned int vr) {
    if (vr == VR_TAU_SATURATION) return &m->tau_saturation;
    return vr == VR_VELOCITY_FROM_POSITION ? &m->velocity_from_position : NULL;
}

static void ensure_platform(ModelData *m) {
    if (!m->platform.ready) {
        platform_draw(&m->platform, m->seed, m->trial, m->platform_accel_rms, m->platform_accel_rms_z,
                      m->platform_f_min, m->platform_f_max, m->platform_tilt_max, &m->rocking);
    }
}

static const RealVariable *real_variable(unsigned int vr) {
    return vr < N_REAL_VR && REAL_VARIABLES[vr].kind != KIND_UNUSED ? &REAL_VARIABLES[vr] : NULL;
}

static const IntegerVariable *integer_variable(unsigned int vr) {
    return in_block(vr, VR_FIRST_INTEGER, N_INTEGER_VR) ? &INTEGER_VARIABLES[vr - VR_FIRST_INTEGER] : NULL;
}

static const BooleanVariable *boolean_variable(unsigned int vr) {
    return in_block(vr, VR_FIRST_BOOLEAN, N_BOOLEAN_VR) ? &BOOLEAN_VARIABLES[vr - VR_FIRST_BOOLEAN] : NULL;
}

static void apply_initial_state(ModelData *m);

ModelStatus model_instantiate(ModelData *m, const char *resource_location, int co_simulation, char *msg) {
    (void)resource_location; /* the plant needs no resources */
    (void)msg;
    m->sampled = co_simulation;
    return MODEL_OK;
}

void model_free(ModelData *m) { (void)m; /* owns no memory */ }

void model_set_start_values(ModelData *m) {
    const int sampled = m->sampled; /* fixed by the instance's interface */
    unsigned int vr;
    memset(m, 0, sizeof(*m));
    m->sampled = sampled;
    for (vr = 0; vr < N_REAL_VR; vr++) {
        double *ref = real_ref(m, vr);
        if (ref && REAL_VARIABLES[vr].has_start) *ref = REAL_VARIABLES[vr].start;
    }
    for (vr = VR_FIRST_INTEGER; vr < VR_FIRST_INTEGER + N_INTEGER_VR; vr++) {
        *integer_ref(m, vr) = INTEGER_VARIABLES[vr - VR_FIRST_INTEGER].start;
    }
    for (vr = VR_FIRST_BOOLEAN; vr < VR_FIRST_BOOLEAN + N_BOOLEAN_VR; vr++) {
        *boolean_ref(m, vr) = BOOLEAN_VARIABLES[vr - VR_FIRST_BOOLEAN].start;
    }
    apply_initial_state(m);
}

/* Copy the initial state parameters into the states (while initialization lasts). */
static void apply_initial_state(ModelData *m) {
    memcpy(m->q, m->q0, sizeof(m->q));
    memcpy(m->qd, m->qd0, sizeof(m->qd));
    m->steps = 0;
    m->last_applied = 0;
    m->use_applied = 0;
    m->have_reported = 0;
}

/* The joint angle as the encoder reports it: rounded to the encoder's resolution. A sampled sensor reports at
   communication points, so only Co-Simulation quantises: in Model Exchange q is the state the host integrates. */
static double quantised(const ModelData *m, double q) {
    return m->sampled && m->encoder_resolution > 0.0 ? m->encoder_resolution * floor(q / m->encoder_resolution + 0.5)
                                                     : q;
}

/* Link i's inertia about its centre of mass, row by row. */
static void link_inertia(const ModelData *m, int i, double I[3][3]) {
    I[0][0] = m->p[P_I_XX + i];
    I[1][1] = m->p[P_I_YY + i];
    I[2][2] = m->p[P_I_ZZ + i];
    I[0][1] = I[1][0] = m->p[P_I_XY + i];
    I[0][2] = I[2][0] = m->p[P_I_XZ + i];
    I[1][2] = I[2][1] = m->p[P_I_YZ + i];
}

static double det3(double a[3][3]) {
    return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
           a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
}

/* Whether the symmetric a is positive definite (Sylvester: its leading principal minors are positive). */
static int positive_definite(double a[3][3]) {
    return a[0][0] > 0.0 && a[0][0] * a[1][1] - a[0][1] * a[1][0] > 0.0 && det3(a) > 0.0;
}

/* Whether the symmetric a is positive semi-definite up to eps (all its principal minors, not only the leading
   ones, are non-negative). */
static int positive_semidefinite(double a[3][3], double eps) {
    int r, c;
    for (r = 0; r < 3; r++) {
        if (a[r][r] < -eps) return 0;
        for (c = r + 1; c < 3; c++) {
            if (a[r][r] * a[c][c] - a[r][c] * a[c][r] < -eps * eps) return 0;
        }
    }
    return det3(a) >= -eps * eps * eps;
}

/* How far the principal moments (a, b, c) may break the triangle inequality a + b >= c, relative to the trace:
   rounding, not a body. The same tolerance as the arm file reader's (TRIANGLE_TOLERANCE in
   ilc_fmi/arm/description.py), so that every arm file it accepts initialises. */
#define TRIANGLE_TOLERANCE 1e-9

/* A rigid body's mass is positive and its inertia about the centre of mass I is positive definite, with
   principal moments that satisfy the triangle inequality. The smallest eigenvalue of S = tr(I)/2 E - I (the
   body's second moment of mass) is (a + b - c)/2 for the principal moments a <= b <= c, so the inequality
   holds within the tolerance exactly when S + TRIANGLE_TOLERANCE tr(I)/2 E is positive definite. A link
   without mass (a frame, or a lumped inertia) may have any positive semi-definite I; whether the arm's mass
   matrix stays positive definite the arm file's reader checks. */
static ModelStatus check_link(const ModelData *m, int i, char *msg) {
    const double mass = m->p[P_MASS + i];
    double I[3][3], S[3][3], trace;
    int r, c;
    if (!(mass >= 0.0)) {
        snprintf(msg, MODEL_MESSAGE_SIZE, "link %d: mass[%d] = %g kg must not be negative", i + 1, i + 1, mass);
        return MODEL_ERROR;
    }
    link_inertia(m, i, I);
    if (mass == 0.0) {
        if (positive_semidefinite(I, 1e-12 * (I[0][0] + I[1][1] + I[2][2]))) return MODEL_OK;
        snprintf(msg, MODEL_MESSAGE_SIZE,
                 "link %d: mass[%d] = 0 and the inertia tensor (I_xx[%d], I_yy[%d], I_zz[%d], I_xy[%d], I_xz[%d], "
                 "I_yz[%d]) = (%g, %g, %g, %g, %g, %g) kg.m2 is not positive semi-definite",
                 i + 1, i + 1, i + 1, i + 1, i + 1, i + 1, i + 1, i + 1, I[0][0], I[1][1], I[2][2], I[0][1], I[0][2],
                 I[1][2]);
        return MODEL_ERROR;
    }
    if (!positive_definite(I)) {
        snprintf(msg, MODEL_MESSAGE_SIZE,
                 "link %d: the inertia tensor (I_xx[%d], I_yy[%d], I_zz[%d], I_xy[%d], I_xz[%d], I_yz[%d]) = "
                 "(%g, %g, %g, %g, %g, %g) kg.m2 is not positive definite",
                 i + 1, i + 1, i + 1, i + 1, i + 1, i + 1, i + 1, I[0][0], I[1][1], I[2][2], I[0][1], I[0][2], I[1][2]);
        return MODEL_ERROR;
    }
    trace = I[0][0] + I[1][1] + I[2][2];
    for (r = 0; r < 3; r++) {
        for (c = 0; c < 3; c++) S[r][c] = (r == c ? 0.5 * (1.0 + TRIANGLE_TOLERANCE) * trace : 0.0) - I[r][c];
    }
    if (!positive_definite(S)) {
        snprintf(msg, MODEL_MESSAGE_SIZE,
                 "link %d: the principal moments of the inertia tensor (I_xx[%d], I_yy[%d], I_zz[%d], I_xy[%d], "
                 "I_xz[%d], I_yz[%d]) = (%g, %g, %g, %g, %g, %g) kg.m2 violate the triangle inequality "
                 "(no rigid body has them)",
                 i + 1, i + 1, i + 1, i + 1, i + 1, i + 1, i + 1, I[0][0], I[1][1], I[2][2], I[0][1], I[0][2], I[1][2]);
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

/* Cross-checks of parameters that single min/max bounds cannot express. */
static ModelStatus check_parameters(const ModelData *m, char *msg) {
    int i;
    if (m->rocking.rock_f_min > m->rocking.rock_f_max) {
        snprintf(msg, MODEL_MESSAGE_SIZE,
                 "platform_rock_f_min (%g Hz) must not exceed platform_rock_f_max (%g Hz)", m->rocking.rock_f_min,
                 m->rocking.rock_f_max);
        return MODEL_ERROR;
    }
    if (m->platform_f_min > m->platform_f_max) {
        snprintf(msg, MODEL_MESSAGE_SIZE, "platform_f_min (%g Hz) must not exceed platform_f_max (%g Hz)",
                 m->platform_f_min, m->platform_f_max);
        return MODEL_ERROR;
    }
    for (i = 0; i < N_JOINTS; i++) {
        if (check_link(m, i, msg) != MODEL_OK) return MODEL_ERROR;
    }
    return MODEL_OK;
}

ModelStatus model_check_data(const ModelData *m, char *msg) {
    ModelData copy = *m; /* the reference helpers take a non-const pointer */
    unsigned int vr;
    if (!isfinite(m->time)) return fail(msg, "%s is not finite (%g)", "time", m->time);
    for (vr = 0; vr < N_REAL_VR; vr++) {
        const RealVariable *v = real_variable(vr);
        const double *ref = v ? real_ref(&copy, vr) : NULL;
        if (!ref) continue;
        if (!isfinite(*ref)) return fail(msg, "%s is not finite (%g)", v->name, *ref);
        if (*ref < v->min || *ref > v->max) {
            snprintf(msg, MODEL_MESSAGE_SIZE, "%s = %g is outside [%g, %g]", v->name, *ref, v->min, v->max);
            return MODEL_ERROR;
        }
    }
    for (vr = VR_FIRST_INTEGER; vr < VR_FIRST_INTEGER + N_INTEGER_VR; vr++) {
        const IntegerVariable *v = integer_variable(vr);
        const int value = *integer_ref(&copy, vr);
        if (value < v->min || value > v->max) {
            snprintf(msg, MODEL_MESSAGE_SIZE, "%s = %d is outside [%d, %d]", v->name, value, v->min, v->max);
            return MODEL_ERROR;
        }
    }
    for (vr = VR_FIRST_BOOLEAN; vr < VR_FIRST_BOOLEAN + N_BOOLEAN_VR; vr++) {
        const int value = *boolean_ref(&copy, vr);
        if (value != 0 && value != 1) {
            snprintf(msg, MODEL_MESSAGE_SIZE, "%s = %d is not a Boolean", boolean_variable(vr)->name, value);
            return MODEL_ERROR;
        }
    }
    return check_parameters(m, msg);
}

void model_enter_initialization(ModelData *m) { apply_initial_state(m); }

ModelStatus model_exit_initialization(ModelData *m, char *msg) {
    if (check_parameters(m, msg) != MODEL_OK) return MODEL_ERROR;
    apply_initial_state(m);
    return MODEL_OK;
}

ModelStatus model_terminate(ModelData *m, char *msg) {
    (void)m;
    (void)msg;
    return MODEL_OK;
}

ModelStatus model_restore(ModelData *m, const ModelData *saved, char *msg) {
    if (model_check_data(saved, msg) != MODEL_OK) return MODEL_ERROR;
    *m = *saved;
    m->platform.ready = 0; /* drawn again from the restored parameters: the same motion, never foreign data */
    return MODEL_OK;
}

/* Applied torque, effective gravity and base acceleration at time t for states (q, qd). */
static ModelStatus forward_dynamics(ModelData *m, double t, const double q[N_JOINTS], const double qd[N_JOINTS],
                                    double qdd[N_JOINTS], char *msg) {
    double tau[N_JOINTS], p[N_P], a_base[3], alpha[2], q_arm[N_JOINTS];
    const double *command = m->use_applied ? m->tau_applied : m->tau;
    const double *arg[FD_SZ_ARG];
    double *res[FD_SZ_RES];
    casadi_int iw[FD_SZ_IW + 1];
    casadi_real w[FD_SZ_W + 1];
    int i;

    for (i = 0; i < N_JOINTS; i++) {
        if (!isfinite(q[i]))
            return discard(msg, "state %s is not finite (%g)", REAL_VARIABLES[VR_Q + i].name, q[i]);
        if (!isfinite(qd[i]))
            return discard(msg, "state %s is not finite (%g)", REAL_VARIABLES[VR_QD + i].name, qd[i]);
        if (!isfinite(command[i]))
            return fail(msg, "input %s is not finite (%g)", REAL_VARIABLES[VR_TAU + i].name, command[i]);
        tau[i] = command[i];
        q_arm[i] = q[i] + m->q_offset[i];
        if (m->tau_saturation) {
            if (tau[i] > m->tau_max[i]) tau[i] = m->tau_max[i];
            if (tau[i] < -m->tau_max[i]) tau[i] = -m->tau_max[i];
        }
    }

    ensure_platform(m);
    memcpy(p, m->p, sizeof(p));
    platform_gravity(&m->platform, &m->p[P_GRAVITY], t, &p[P_GRAVITY], a_base, alpha);
    p[P_BASE_ALPHA] += alpha[0];
    p[P_BASE_ALPHA + 1] += alpha[1];
    for (i = 0; i < N_JOINTS; i++) {
        p[P_DAMPING + i] *= m->platform.friction_factor[i];
        p[P_COULOMB + i] *= m->platform.friction_factor[i];
    }

    memset(arg, 0, sizeof(arg));
    memset(res, 0, sizeof(res));
    arg[0] = q_arm;
    arg[1] = qd;
    arg[2] = tau;
    arg[3] = p;
    res[0] = qdd;
    FORWARD_DYNAMICS(arg, res, iw, w, 0);

    for (i = 0; i < N_JOINTS; i++) {
        if (!isfinite(qdd[i])) {
            snprintf(msg, MODEL_MESSAGE_SIZE,
                     "the forward dynamics gave a non-finite acceleration of joint %d at t = %g s "
                     "(state or torque too large, or inertial parameters without a positive definite mass matrix)",
                     i + 1, t);
            return MODEL_DISCARD;
        }
    }
    return MODEL_OK;
}

void model_get_states(const ModelData *m, double x[N_STATES]) {
    memcpy(x, m->q, sizeof(m->q));
    memcpy(x + N_JOINTS, m->qd, sizeof(m->qd));
}

ModelStatus model_set_states(ModelData *m, const double x[N_STATES], char *msg) {
    int i;
    for (i = 0; i < N_STATES; i++) {
        const char *name = REAL_VARIABLES[i < N_JOINTS ? VR_Q + i : VR_QD + i - N_JOINTS].name;
        if (!isfinite(x[i])) return fail(msg, "state %s is not finite (%g)", name, x[i]);
    }
    memcpy(m->q, x, sizeof(m->q));
    memcpy(m->qd, x + N_JOINTS, sizeof(m->qd));
    return MODEL_OK;
}

ModelStatus model_derivatives(ModelData *m, double dx[N_STATES], char *msg) {
    memcpy(dx, m->qd, sizeof(m->qd));
    return forward_dynamics(m, m->time, m->q, m->qd, dx + N_JOINTS, msg);
}

/* One classical RK4 step of x' = (qd, qdd(t, q, qd)) from t over hs. */
static ModelStatus rk4(ModelData *m, double t, double hs, char *msg) {
    double k[4][N_STATES], x[N_STATES], stage[N_STATES];
    const double c[4] = {0.0, 0.5, 0.5, 1.0};
    int s, i;

    model_get_states(m, x);
    for (s = 0; s < 4; s++) {
        ModelStatus status;
        for (i = 0; i < N_STATES; i++) stage[i] = s == 0 ? x[i] : x[i] + c[s] * hs * k[s - 1][i];
        memcpy(k[s], stage + N_JOINTS, N_JOINTS * sizeof(double));
        status = forward_dynamics(m, t + c[s] * hs, stage, stage + N_JOINTS, k[s] + N_JOINTS, msg);
        if (status != MODEL_OK) return status;
    }
    for (i = 0; i < N_STATES; i++) x[i] += hs / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
    for (i = 0; i < N_STATES; i++) {
        if (!isfinite(x[i])) {
            snprintf(msg, MODEL_MESSAGE_SIZE, "state %s became non-finite in the step from t = %g s",
                     REAL_VARIABLES[i < N_JOINTS ? VR_Q + i : VR_QD + i - N_JOINTS].name, t);
            return MODEL_DISCARD;
        }
    }
    memcpy(m->q, x, sizeof(m->q));
    memcpy(m->qd, x + N_JOINTS, sizeof(m->qd));
    return MODEL_OK;
}

#define N_RECEIVED (MAX_INPUT_DELAY * 2 + 2)

/* The command that acts over step n: received input_delay steps earlier, plus a jitter of up to
   input_jitter steps drawn per step; never older than the one the last step applied (the receiver
   keeps the newest command it has). */
static void choose_command(ModelData *m) {
    const int n = m->steps;
    int late = m->input_delay, index;
    memcpy(m->received[n % N_RECEIVED], m->tau, sizeof(m->tau));
    if (m->input_jitter > 0) {
        late += (int)((m->input_jitter + 1) * platform_hash_uniform(m->seed, m->trial, (unsigned int)n, 0x7A11u));
    }
    index = n - late;
    if (index < m->last_applied) index = m->last_applied;
    if (index < 0) index = 0;
    m->last_applied = index;
    memcpy(m->tau_applied, m->received[index % N_RECEIVED], sizeof(m->tau_applied));
}

ModelStatus model_do_step(ModelData *m, double t0, double h, char *msg) {
    const int n = m->n_substeps;
    double x0[N_STATES], q_before[N_JOINTS];
    const int last_applied = m->last_applied;
    int k, i;
    model_get_states(m, x0);
    for (i = 0; i < N_JOINTS; i++) q_before[i] = m->have_reported ? m->q_reported[i] : quantised(m, m->q[i]);
    m->use_applied = m->input_delay > 0 || m->input_jitter > 0;
    if (m->use_applied) choose_command(m);
    for (k = 0; k < n; k++) {
        /* Sub-step boundaries from t0 and h directly, so the last one is exactly t0 + h. */
        const double ta = t0 + h * k / n;
        const double tb = k + 1 == n ? t0 + h : t0 + h * (k + 1) / n;
        ModelStatus status;
        m->time = ta;
        status = rk4(m, ta, tb - ta, msg);
        if (status != MODEL_OK) { /* back to where the step began, so that the step can be tried again */
            memcpy(m->q, x0, sizeof(m->q));
            memcpy(m->qd, x0 + N_JOINTS, sizeof(m->qd));
            m->time = t0;
            m->last_applied = last_applied;
            m->use_applied = 0;
            return status;
        }
    }
    m->use_applied = 0;
    m->time = t0 + h;
    m->steps++;
    for (i = 0; i < N_JOINTS; i++) {
        m->q_reported[i] = quantised(m, m->q[i]);
        m->qd_reported[i] = m->velocity_from_position ? (m->q_reported[i] - q_before[i]) / h : m->qd[i];
    }
    m->have_reported = 1;
    return MODEL_OK;
}

/* Values computed from the state: der(q), der(qd) (evaluated once per call into dx), a_base, g_eff. */
static ModelStatus computed_real(ModelData *m, unsigned int vr, double dx[N_STATES], int *have_dx, double *value,
                                 char *msg) {
    double g_eff[3], a_base[3], alpha[2];
    if (in_block(vr, VR_DER_Q, N_JOINTS)) {
        *value = m->qd[vr - VR_DER_Q];
        return MODEL_OK;
    }
    if (in_block(vr, VR_DER_QD, N_JOINTS)) {
        if (!*have_dx) {
            const ModelStatus status = model_derivatives(m, dx, msg);
            if (status != MODEL_OK) return status;
        }
        *have_dx = 1;
        *value = dx[N_JOINTS + vr - VR_DER_QD];
        return MODEL_OK;
    }
    ensure_platform(m);
    platform_gravity(&m->platform, &m->p[P_GRAVITY], m->time, g_eff, a_base, alpha);
    *value = in_block(vr, VR_A_BASE, 3) ? a_base[vr - VR_A_BASE] : g_eff[vr - VR_G_EFF];
    return MODEL_OK;
}

ModelStatus model_get_real(ModelData *m, const unsigned int vr[], size_t n, double value[], char *msg) {
    double dx[N_STATES];
    int have_dx = 0;
    size_t i;
    for (i = 0; i < n; i++) {
        const double *ref;
        if (!real_variable(vr[i])) {
            snprintf(msg, MODEL_MESSAGE_SIZE, "value reference %u is not a Real variable", vr[i]);
            return MODEL_ERROR;
        }
        ref = real_ref(m, vr[i]);
        if (in_block(vr[i], VR_Q, N_JOINTS)) {
            /* The measurement: after a step what it reported, before one the quantised state. */
            const int j = (int)(vr[i] - VR_Q);
            value[i] = m->have_reported ? m->q_reported[j] : quantised(m, m->q[j]);
        } else if (in_block(vr[i], VR_QD, N_JOINTS) && m->have_reported) {
            value[i] = m->qd_reported[vr[i] - VR_QD];
        } else if (ref) {
            value[i] = *ref;
        } else {
            const ModelStatus status = computed_real(m, vr[i], dx, &have_dx, &value[i], msg);
            if (status != MODEL_OK) return status;
        }
    }
    return MODEL_OK;
}

static ModelStatus check_settable(VariableKind kind, const char *name, int parameters_settable, char *msg) {
    if (kind == KIND_INPUT || (kind == KIND_PARAMETER && parameters_settable)) return MODEL_OK;
    if (kind == KIND_PARAMETER) {
        snprintf(msg, MODEL_MESSAGE_SIZE, "parameter %s is fixed: set it before fmi2ExitInitializationMode", name);
    } else {
        snprintf(msg, MODEL_MESSAGE_SIZE, "%s cannot be set (only inputs and parameters can)", name);
    }
    return MODEL_ERROR;
}

ModelStatus model_set_real(ModelData *m, const unsigned int vr[], size_t n, const double value[],
                           int parameters_settable, char *msg) {
    size_t i;
    for (i = 0; i < n; i++) {
        const RealVariable *v = real_variable(vr[i]);
        if (!v) {
            snprintf(msg, MODEL_MESSAGE_SIZE, "value reference %u is not a Real variable", vr[i]);
            return MODEL_ERROR;
        }
        if (check_settable(v->kind, v->name, parameters_settable, msg) != MODEL_OK) return MODEL_ERROR;
        if (!isfinite(value[i])) return fail(msg, "%s must be finite, got %g", v->name, value[i]);
        if (value[i] < v->min) {
            snprintf(msg, MODEL_MESSAGE_SIZE, "%s = %g is below its minimum %g", v->name, value[i], v->min);
            return MODEL_ERROR;
        }
        if (value[i] > v->max) {
            snprintf(msg, MODEL_MESSAGE_SIZE, "%s = %g is above its maximum %g", v->name, value[i], v->max);
            return MODEL_ERROR;
        }
        *real_ref(m, vr[i]) = value[i];
        if (v->kind == KIND_PARAMETER) {
            m->platform.ready = 0;
            apply_initial_state(m);
        }
    }
    return MODEL_OK;
}

ModelStatus model_get_integer(ModelData *m, const unsigned int vr[], size_t n, int value[], char *msg) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (!integer_variable(vr[i])) {
            snprintf(msg, MODEL_MESSAGE_SIZE, "value reference %u is not an Integer variable", vr[i]);
            return MODEL_ERROR;
        }
        value[i] = *integer_ref(m, vr[i]);
    }
    return MODEL_OK;
}

ModelStatus model_set_integer(ModelData *m, const unsigned int vr[], size_t n, const int value[],
                              int parameters_settable, char *msg) {
    size_t i;
    for (i = 0; i < n; i++) {
        const IntegerVariable *v = integer_variable(vr[i]);
        if (!v) {
            snprintf(msg, MODEL_MESSAGE_SIZE, "value reference %u is not an Integer variable", vr[i]);
            return MODEL_ERROR;
        }
        if (check_settable(v->kind, v->name, parameters_settable, msg) != MODEL_OK) return MODEL_ERROR;
        if (value[i] < v->min || value[i] > v->max) {
            snprintf(msg, MODEL_MESSAGE_SIZE, "%s = %d is outside [%d, %d]", v->name, value[i], v->min, v->max);
            return MODEL_ERROR;
        }
        *integer_ref(m, vr[i]) = value[i];
        m->platform.ready = 0;
    }
    return MODEL_OK;
}

ModelStatus model_get_boolean(ModelData *m, const unsigned int vr[], size_t n, int value[], char *msg) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (!boolean_variable(vr[i])) {
            snprintf(msg, MODEL_MESSAGE_SIZE, "value reference %u is not a Boolean variable", vr[i]);
            return MODEL_ERROR;
        }
        value[i] = *boolean_ref(m, vr[i]);
    }
    return MODEL_OK;
}

ModelStatus model_set_boolean(ModelData *m, const unsigned int vr[], size_t n, const int value[],
                              int parameters_settable, char *msg) {
    size_t i;
    for (i = 0; i < n; i++) {
        const BooleanVariable *v = boolean_variable(vr[i]);
        if (!v) {
            snprintf(msg, MODEL_MESSAGE_SIZE, "value reference %u is not a Boolean variable", vr[i]);
            return MODEL_ERROR;
        }
        if (check_settable(v->kind, v->name, parameters_settable, msg) != MODEL_OK) return MODEL_ERROR;
        *boolean_ref(m, vr[i]) = value[i] != 0;
    }
    return MODEL_OK;
}

static ModelStatus no_string(const unsigned int vr[], size_t n, char *msg) {
    if (n == 0) return MODEL_OK;
    snprintf(msg, MODEL_MESSAGE_SIZE, "value reference %u is not a String variable", vr[0]);
    return MODEL_ERROR;
}

ModelStatus model_get_string(ModelData *m, const unsigned int vr[], size_t n, const char *value[], char *msg) {
    (void)m;
    (void)value;
    return no_string(vr, n, msg);
}

ModelStatus model_set_string(ModelData *m, const unsigned int vr[], size_t n, const char *const value[],
                             int parameters_settable, char *msg) {
    (void)m;
    (void)value;
    (void)parameters_settable;
    return no_string(vr, n, msg);
}
