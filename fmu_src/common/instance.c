/* The version-neutral FMU instance of instance.h. */
#include "instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *mode_name(Mode mode) {
    switch (mode) {
    case MODE_INSTANTIATED: return "the instantiated state";
    case MODE_INITIALIZATION: return "initialization mode";
    case MODE_EVENT: return "event mode";
    case MODE_CONTINUOUS_TIME: return "continuous-time mode";
    case MODE_STEP: return "step mode";
    case MODE_TERMINATED: return "the terminated state";
    case MODE_STEP_FAILED: return "the step-failed state";
    default: return "the error state";
    }
}

static const char *interface_name(Interface type) {
    return type == MODEL_EXCHANGE ? "Model Exchange" : "Co-Simulation";
}

/* ----------------------------------------------------------------- messages and checks */

void instance_log_info(const Instance *s, const char *format, ...) {
    char text[MODEL_MESSAGE_SIZE];
    va_list args;
    if (!s->host.logger || !s->log_info) return;
    va_start(args, format);
    vsnprintf(text, sizeof(text), format, args);
    va_end(args);
    s->host.emit(s, MODEL_OK, "logInfo", text);
}

ModelStatus instance_fail(Instance *s, const char *function, const char *format, ...) {
    if (!s) return MODEL_ERROR;
    s->mode = MODE_ERROR;
    if (s->host.logger && s->log_error) {
        char text[MODEL_MESSAGE_SIZE + 64];
        size_t n = (size_t)snprintf(text, sizeof(text), "%s: ", function);
        va_list args;
        va_start(args, format);
        vsnprintf(text + n, sizeof(text) - n, format, args);
        va_end(args);
        s->host.emit(s, MODEL_ERROR, "logStatusError", text);
    }
    return MODEL_ERROR;
}

ModelStatus instance_result(Instance *s, const char *function, ModelStatus status, const char *msg) {
    if (status == MODEL_OK) return MODEL_OK;
    if (status == MODEL_ERROR) return instance_fail(s, function, "%s", msg);
    if (s->host.logger && s->log_error) {
        char text[MODEL_MESSAGE_SIZE + 64];
        snprintf(text, sizeof(text), "%s: %s", function, msg);
        s->host.emit(s, status, status == MODEL_WARNING ? "logStatusWarning" : "logStatusDiscard", text);
    }
    return status;
}

int instance_allowed(Instance *s, const char *function, int modes) {
    if (!s) return 0;
    if (!(s->mode & modes)) {
        instance_fail(s, function, "not allowed in %s", mode_name(s->mode));
        return 0;
    }
    return 1;
}

int instance_allowed_for(Instance *s, const char *function, Interface type, int modes) {
    if (s && s->type != type) {
        instance_fail(s, function, "only for %s instances", interface_name(type));
        return 0;
    }
    return instance_allowed(s, function, modes);
}

int instance_null_argument(Instance *s, const char *function, const char *argument, const void *pointer) {
    if (pointer) return 0;
    instance_fail(s, function, "argument %s is NULL", argument);
    return 1;
}

static int wrong_size(Instance *s, const char *function, const char *count, size_t n, size_t expected) {
    if (n == expected) return 0;
    instance_fail(s, function, "%s is %u, the model has %u", count, (unsigned int)n, (unsigned int)expected);
    return 1;
}

/* ----------------------------------------------------------------- instances and the calling sequence */

Instance *instance_new(Interface type, const char *name, const char *resource_location, int logging_on,
                       const Host *host, char *msg) {
    Instance *s = (Instance *)calloc(1, sizeof(Instance));
    if (s) s->name = (char *)malloc(strlen(name) + 1);
    if (!s || !s->name) {
        snprintf(msg, MODEL_MESSAGE_SIZE, "out of memory");
        free(s);
        return NULL;
    }
    strcpy(s->name, name);
    s->type = type;
    s->host = *host;
    s->log_error = 1;
    s->log_info = logging_on != 0;
    s->mode = MODE_INSTANTIATED;
    if (model_instantiate(&s->m, resource_location, type == CO_SIMULATION, msg) != MODEL_OK) {
        model_free(&s->m);
        free(s->name);
        free(s);
        return NULL;
    }
    model_set_start_values(&s->m);
    instance_log_info(s, "%s instantiated for %s", name, interface_name(type));
    return s;
}

void instance_free(Instance *s) {
    if (!s) return;
    model_free(&s->m);
    free(s->name);
    free(s);
}

ModelStatus instance_set_debug_logging(Instance *s, const char *function, int logging_on, size_t n,
                                       const char *const categories[]) {
    size_t i;
    if (!instance_allowed(s, function, ANY_MODE)) return MODEL_ERROR;
    if (n > 0 && instance_null_argument(s, function, "categories", categories)) return MODEL_ERROR;
    if (n == 0) {
        s->log_error = s->log_info = logging_on != 0;
        return MODEL_OK;
    }
    for (i = 0; i < n; i++) {
        if (!categories[i]) return instance_fail(s, function, "category %u is NULL", (unsigned int)i);
        if (strcmp(categories[i], "logStatusError") == 0 || strcmp(categories[i], "logStatusWarning") == 0 ||
            strcmp(categories[i], "logStatusDiscard") == 0) {
            s->log_error = logging_on != 0;
        } else if (strcmp(categories[i], "logInfo") == 0) {
            s->log_info = logging_on != 0;
        } else {
            return instance_fail(s, function,
                                 "unknown log category \"%s\" (known: logStatusError, logStatusWarning, "
                                 "logStatusDiscard, logInfo)",
                                 categories[i]);
        }
    }
    return MODEL_OK;
}

ModelStatus instance_setup(Instance *s, const char *function, double start_time, int stop_time_defined,
                           double stop_time) {
    if (!instance_allowed(s, function, MODE_INSTANTIATED)) return MODEL_ERROR;
    if (!isfinite(start_time)) return instance_fail(s, function, "startTime must be finite");
    if (stop_time_defined && !(stop_time >= start_time))
        return instance_fail(s, function, "stopTime %g is before startTime %g", stop_time, start_time);
    s->m.time = start_time;
    return MODEL_OK;
}

ModelStatus instance_enter_initialization(Instance *s, const char *function) {
    if (!instance_allowed(s, function, MODE_INSTANTIATED)) return MODEL_ERROR;
    model_enter_initialization(&s->m);
    s->mode = MODE_INITIALIZATION;
    return MODEL_OK;
}

ModelStatus instance_exit_initialization(Instance *s, const char *function) {
    char msg[MODEL_MESSAGE_SIZE];
    if (!instance_allowed(s, function, MODE_INITIALIZATION)) return MODEL_ERROR;
    if (model_exit_initialization(&s->m, msg) != MODEL_OK) return instance_fail(s, function, "%s", msg);
    s->mode = s->type == MODEL_EXCHANGE ? MODE_EVENT : MODE_STEP;
    instance_log_info(s, "initialized at t = %g s", s->m.time);
    return MODEL_OK;
}

ModelStatus instance_terminate(Instance *s, const char *function) {
    char msg[MODEL_MESSAGE_SIZE];
    /* Allowed after a Discard, not after an Error (then only a reset or freeing the instance). */
    if (!instance_allowed(s, function, RUNNING | MODE_STEP_FAILED)) return MODEL_ERROR;
    const ModelStatus status = model_terminate(&s->m, msg);
    if (status == MODEL_ERROR) return instance_fail(s, function, "%s", msg);
    s->mode = MODE_TERMINATED;
    return instance_result(s, function, status, msg);
}

ModelStatus instance_reset(Instance *s, const char *function) {
    if (!instance_allowed(s, function, ANY_MODE)) return MODEL_ERROR;
    model_set_start_values(&s->m);
    s->mode = MODE_INSTANTIATED;
    instance_log_info(s, "reset to start values");
    return MODEL_OK;
}

ModelStatus instance_not_provided(Instance *s, const char *function, const char *why) {
    if (!instance_allowed(s, function, ANY_MODE)) return MODEL_ERROR;
    return instance_fail(s, function, "not provided (%s)", why);
}

/* ----------------------------------------------------------------- Model Exchange */

#if !MODEL_EXCHANGE_SUPPORTED
/* A Co-Simulation-only model has no continuous states. Its instances are never Model Exchange ones, so
   every function below stops at its interface check and never reaches these. */
#define N_STATES 0
static void model_get_states(const ModelData *m, double x[]) {
    (void)m;
    (void)x;
}

static ModelStatus no_states(char *msg) {
    snprintf(msg, MODEL_MESSAGE_SIZE, "the model has no continuous states");
    return MODEL_ERROR;
}

static ModelStatus model_set_states(ModelData *m, const double x[], char *msg) {
    (void)m;
    (void)x;
    return no_states(msg);
}

static ModelStatus model_derivatives(ModelData *m, double dx[], char *msg) {
    (void)m;
    (void)dx;
    return no_states(msg);
}
#endif

ModelStatus instance_enter_event_mode(Instance *s, const char *function) {
    if (!instance_allowed_for(s, function, MODEL_EXCHANGE, MODE_EVENT | MODE_CONTINUOUS_TIME)) return MODEL_ERROR;
    s->mode = MODE_EVENT;
    return MODEL_OK;
}

ModelStatus instance_enter_continuous_time_mode(Instance *s, const char *function) {
    if (!instance_allowed_for(s, function, MODEL_EXCHANGE, MODE_EVENT)) return MODEL_ERROR;
    s->mode = MODE_CONTINUOUS_TIME;
    return MODEL_OK;
}

ModelStatus instance_completed_integrator_step(Instance *s, const char *function, const void *enter_event_mode,
                                               const void *terminate_simulation) {
    if (!instance_allowed_for(s, function, MODEL_EXCHANGE, MODE_CONTINUOUS_TIME)) return MODEL_ERROR;
    if (instance_null_argument(s, function, "enterEventMode", enter_event_mode) ||
        instance_null_argument(s, function, "terminateSimulation", terminate_simulation))
        return MODEL_ERROR;
    return MODEL_OK;
}

ModelStatus instance_set_time(Instance *s, const char *function, double time) {
    if (!instance_allowed_for(s, function, MODEL_EXCHANGE, MODE_EVENT | MODE_CONTINUOUS_TIME)) return MODEL_ERROR;
    if (!isfinite(time)) return instance_fail(s, function, "time must be finite, got %g", time);
    s->m.time = time;
    return MODEL_OK;
}

ModelStatus instance_set_states(Instance *s, const char *function, const double x[], const char *array, size_t n,
                                const char *count) {
    char msg[MODEL_MESSAGE_SIZE];
    if (!instance_allowed_for(s, function, MODEL_EXCHANGE, MODE_CONTINUOUS_TIME)) return MODEL_ERROR;
    if (instance_null_argument(s, function, array, x) || wrong_size(s, function, count, n, N_STATES))
        return MODEL_ERROR;
    return instance_result(s, function, model_set_states(&s->m, x, msg), msg);
}

ModelStatus instance_get_derivatives(Instance *s, const char *function, double dx[], const char *array, size_t n,
                                     const char *count) {
    char msg[MODEL_MESSAGE_SIZE];
    if (!instance_allowed_for(s, function, MODEL_EXCHANGE, ME_READABLE)) return MODEL_ERROR;
    if (instance_null_argument(s, function, array, dx) || wrong_size(s, function, count, n, N_STATES))
        return MODEL_ERROR;
    return instance_result(s, function, model_derivatives(&s->m, dx, msg), msg);
}

ModelStatus instance_get_event_indicators(Instance *s, const char *function, size_t n, const char *count) {
    if (!instance_allowed_for(s, function, MODEL_EXCHANGE, ME_READABLE)) return MODEL_ERROR;
    return wrong_size(s, function, count, n, 0) ? MODEL_ERROR : MODEL_OK; /* the plant has no events */
}

ModelStatus instance_get_states(Instance *s, const char *function, double x[], const char *array, size_t n,
                                const char *count) {
    if (!instance_allowed_for(s, function, MODEL_EXCHANGE, ME_READABLE)) return MODEL_ERROR;
    if (instance_null_argument(s, function, array, x) || wrong_size(s, function, count, n, N_STATES))
        return MODEL_ERROR;
    model_get_states(&s->m, x);
    return MODEL_OK;
}

ModelStatus instance_get_nominals(Instance *s, const char *function, double nominals[], const char *array,
                                  size_t n, const char *count) {
    size_t i;
    if (!instance_allowed_for(s, function, MODEL_EXCHANGE, MODE_INSTANTIATED | ME_READABLE)) return MODEL_ERROR;
    if (instance_null_argument(s, function, array, nominals) || wrong_size(s, function, count, n, N_STATES))
        return MODEL_ERROR;
    for (i = 0; i < n; i++) nominals[i] = 1.0; /* rad and rad/s are of order one */
    return MODEL_OK;
}

/* ----------------------------------------------------------------- Co-Simulation */

ModelStatus instance_do_step(Instance *s, const char *function, double t0, double h) {
    char msg[MODEL_MESSAGE_SIZE];
    ModelStatus status;
    if (!instance_allowed_for(s, function, CO_SIMULATION, MODE_STEP)) return MODEL_ERROR;
    if (!isfinite(t0) || !isfinite(h) || h < 0.0)
        return instance_fail(s, function, "needs a finite communication point and step size >= 0, got %g and %g",
                             t0, h);
    /* Masters may count time in other units (libcosim: integer nanoseconds); allow rounding only. */
    if (fabs(t0 - s->m.time) > 1e-9 * (1.0 + fabs(s->m.time)))
        return instance_fail(s, function, "currentCommunicationPoint %.17g is not the FMU time %.17g", t0,
                             s->m.time);
    status = instance_result(s, function, model_do_step(&s->m, t0, h, msg), msg);
    if (status == MODEL_DISCARD) s->mode = MODE_STEP_FAILED;
    return status;
}

/* ----------------------------------------------------------------- FMU states */
#if FMU_STATE_SUPPORTED

/* An FMU state: the model data and the mode it was taken in, tagged so that a foreign buffer is refused. */
typedef struct {
    unsigned int magic;
    unsigned int size;
    char guid[sizeof(MODEL_GUID)];
    Interface type;
    Mode mode;
    ModelData m;
} Snapshot;

/* The tag: a state of this model, build and FMI version. */
static int valid_snapshot(Instance *s, const char *function, const Snapshot *snapshot) {
    if (snapshot->magic != s->host.snapshot_magic || snapshot->size != sizeof(Snapshot) ||
        memcmp(snapshot->guid, MODEL_GUID, sizeof(MODEL_GUID)) != 0) {
        instance_fail(s, function, "not an FMU state of this model and build");
        return 0;
    }
    return 1;
}

/* All of a snapshot beyond its tag: the interface, the mode and every value of the model data. A
   serialized state comes from outside; nothing in it is used unchecked. */
static int valid_content(Instance *s, const char *function, const Snapshot *snapshot) {
    char msg[MODEL_MESSAGE_SIZE];
    const int me = MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_EVENT | MODE_CONTINUOUS_TIME | MODE_TERMINATED |
                   MODE_ERROR;
    const int cs = MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP | MODE_STEP_FAILED | MODE_TERMINATED |
                   MODE_ERROR;
    const int mode = (int)snapshot->mode;
    if (snapshot->type != MODEL_EXCHANGE && snapshot->type != CO_SIMULATION) {
        instance_fail(s, function, "the FMU state has an unknown interface type (%d)", (int)snapshot->type);
        return 0;
    }
    if (mode == 0 || (mode & (mode - 1)) != 0 || !(mode & (snapshot->type == MODEL_EXCHANGE ? me : cs))) {
        instance_fail(s, function, "the FMU state has an invalid mode (%d)", mode);
        return 0;
    }
    if (model_check_data(&snapshot->m, msg) != MODEL_OK) {
        instance_fail(s, function, "the FMU state is not valid: %s", msg);
        return 0;
    }
    return 1;
}

/* The caller's state to overwrite (checked to be one) or a new one; NULL after failing. */
static Snapshot *state_buffer(Instance *s, const char *function, void *state) {
    Snapshot *snapshot = (Snapshot *)state;
    if (snapshot && !valid_snapshot(s, function, snapshot)) return NULL;
    if (!snapshot) snapshot = (Snapshot *)malloc(sizeof(Snapshot));
    if (!snapshot) instance_fail(s, function, "out of memory");
    return snapshot;
}

ModelStatus instance_get_state(Instance *s, const char *function, void **state) {
    Snapshot *snapshot;
    if (!instance_allowed(s, function, ANY_MODE)) return MODEL_ERROR;
    if (instance_null_argument(s, function, s->host.state_argument, state)) return MODEL_ERROR;
    snapshot = state_buffer(s, function, *state);
    if (!snapshot) return MODEL_ERROR;
    memset(snapshot, 0, sizeof(*snapshot));
    snapshot->magic = s->host.snapshot_magic;
    snapshot->size = sizeof(Snapshot);
    memcpy(snapshot->guid, MODEL_GUID, sizeof(MODEL_GUID));
    snapshot->type = s->type;
    snapshot->mode = s->mode;
    snapshot->m = s->m;
    *state = snapshot;
    return MODEL_OK;
}

ModelStatus instance_set_state(Instance *s, const char *function, const void *state) {
    const Snapshot *snapshot = (const Snapshot *)state;
    char msg[MODEL_MESSAGE_SIZE];
    if (!instance_allowed(s, function, ANY_MODE)) return MODEL_ERROR;
    if (instance_null_argument(s, function, s->host.state_argument, state)) return MODEL_ERROR;
    if (!valid_snapshot(s, function, snapshot) || !valid_content(s, function, snapshot)) return MODEL_ERROR;
    if (snapshot->type != s->type)
        return instance_fail(s, function, "the FMU state belongs to a %s instance", interface_name(snapshot->type));
    if (model_restore(&s->m, &snapshot->m, msg) != MODEL_OK)
        return instance_fail(s, function, "the FMU state is not valid: %s", msg);
    s->mode = snapshot->mode;
    return MODEL_OK;
}

ModelStatus instance_free_state(Instance *s, const char *function, void **state) {
    if (!instance_allowed(s, function, ANY_MODE)) return MODEL_ERROR;
    if (instance_null_argument(s, function, s->host.state_argument, state)) return MODEL_ERROR;
    free(*state);
    *state = NULL;
    return MODEL_OK;
}

ModelStatus instance_state_size(Instance *s, const char *function, const void *state, size_t *size) {
    if (!instance_allowed(s, function, ANY_MODE)) return MODEL_ERROR;
    if (instance_null_argument(s, function, s->host.state_argument, state) ||
        instance_null_argument(s, function, "size", size))
        return MODEL_ERROR;
    *size = sizeof(Snapshot);
    return MODEL_OK;
}

static int wrong_state_size(Instance *s, const char *function, size_t size) {
    if (size == sizeof(Snapshot)) return 0;
    instance_fail(s, function, "size is %u bytes, expected %u", (unsigned int)size, (unsigned int)sizeof(Snapshot));
    return 1;
}

ModelStatus instance_serialize_state(Instance *s, const char *function, const void *state, void *bytes,
                                     size_t size) {
    if (!instance_allowed(s, function, ANY_MODE)) return MODEL_ERROR;
    if (instance_null_argument(s, function, s->host.state_argument, state) ||
        instance_null_argument(s, function, "serializedState", bytes))
        return MODEL_ERROR;
    if (wrong_state_size(s, function, size) || !valid_snapshot(s, function, (const Snapshot *)state))
        return MODEL_ERROR;
    memcpy(bytes, state, sizeof(Snapshot));
    return MODEL_OK;
}

ModelStatus instance_deserialize_state(Instance *s, const char *function, const void *bytes, size_t size,
                                       void **state) {
    Snapshot *snapshot, incoming;
    if (!instance_allowed(s, function, ANY_MODE)) return MODEL_ERROR;
    if (instance_null_argument(s, function, "serializedState", bytes) ||
        instance_null_argument(s, function, s->host.state_argument, state))
        return MODEL_ERROR;
    if (wrong_state_size(s, function, size)) return MODEL_ERROR;
    memcpy(&incoming, bytes, sizeof(Snapshot)); /* aligned, whatever the caller's buffer is */
    if (!valid_snapshot(s, function, &incoming) || !valid_content(s, function, &incoming)) return MODEL_ERROR;
    snapshot = state_buffer(s, function, *state);
    if (!snapshot) return MODEL_ERROR;
    *snapshot = incoming;
    *state = snapshot;
    return MODEL_OK;
}

#else
/* canGetAndSetFMUstate="false": the model data own memory that a copy cannot hold. */
static ModelStatus no_fmu_state(Instance *s, const char *function) {
    if (!instance_allowed(s, function, ANY_MODE)) return MODEL_ERROR;
    return instance_fail(s, function, "FMU states are not supported by this FMU (canGetAndSetFMUstate=false)");
}

ModelStatus instance_get_state(Instance *s, const char *function, void **state) {
    (void)state;
    return no_fmu_state(s, function);
}

ModelStatus instance_set_state(Instance *s, const char *function, const void *state) {
    (void)state;
    return no_fmu_state(s, function);
}

ModelStatus instance_free_state(Instance *s, const char *function, void **state) {
    (void)state;
    return no_fmu_state(s, function);
}

ModelStatus instance_state_size(Instance *s, const char *function, const void *state, size_t *size) {
    (void)state;
    (void)size;
    return no_fmu_state(s, function);
}

ModelStatus instance_serialize_state(Instance *s, const char *function, const void *state, void *bytes,
                                     size_t size) {
    (void)state;
    (void)bytes;
    (void)size;
    return no_fmu_state(s, function);
}

ModelStatus instance_deserialize_state(Instance *s, const char *function, const void *bytes, size_t size,
                                       void **state) {
    (void)bytes;
    (void)size;
    (void)state;
    return no_fmu_state(s, function);
}
#endif
