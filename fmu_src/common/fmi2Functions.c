/* FMI 2.0 plumbing: instances, the calling sequence, argument checks, logging, FMU states, over the
 * model interface of model.h. The model itself is in its model.c; nothing here knows about robots.
 *
 * Every instance owns all its data (no globals). Any call that fails returns fmi2Error, logs one line
 * and puts the instance into the error state, from which fmi2Reset, fmi2SetFMUstate or
 * fmi2FreeInstance recover. A numerical failure of the model (a state or derivative no longer finite)
 * returns fmi2Discard instead: in Co-Simulation the step failed (fmi2Terminate, fmi2GetRealStatus and
 * the getters still work, the values are those at the last successful time); in Model Exchange the
 * integrator may retry with a smaller step or terminate.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

typedef enum {
    MODE_INSTANTIATED = 1 << 0,
    MODE_INITIALIZATION = 1 << 1,
    MODE_EVENT = 1 << 2,
    MODE_CONTINUOUS_TIME = 1 << 3,
    MODE_STEP_COMPLETE = 1 << 4,
    MODE_TERMINATED = 1 << 5,
    MODE_ERROR = 1 << 6,
    MODE_STEP_FAILED = 1 << 7 /* Co-Simulation: the last fmi2DoStep returned fmi2Discard */
} Mode;

#define ANY_MODE 0xFF
#define BEFORE_STARTED (MODE_INSTANTIATED | MODE_INITIALIZATION)
#define RUNNING (MODE_EVENT | MODE_CONTINUOUS_TIME | MODE_STEP_COMPLETE)
/* Reading is also accepted in the instantiated state (start values), a leniency beyond FMI 2.0. */
#define READABLE (MODE_INSTANTIATED | MODE_INITIALIZATION | RUNNING | MODE_STEP_FAILED | MODE_TERMINATED | MODE_ERROR)
#define ME_READABLE (MODE_INITIALIZATION | MODE_EVENT | MODE_CONTINUOUS_TIME | MODE_TERMINATED | MODE_ERROR)

typedef struct {
    ModelData m;
    Mode mode;
    fmi2Type type;
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    int log_error, log_info;
} Instance;

#if FMU_STATE_SUPPORTED
#define SNAPSHOT_MAGIC 0x32494d46u /* "FMI2" */

/* An FMU state: the model data and the mode it was taken in, tagged so that a foreign buffer is refused. */
typedef struct {
    unsigned int magic;
    unsigned int size;
    char guid[sizeof(MODEL_GUID)];
    fmi2Type type;
    Mode mode;
    ModelData m;
} Snapshot;
#endif

static const char *mode_name(Mode mode) {
    switch (mode) {
    case MODE_INSTANTIATED: return "the instantiated state";
    case MODE_INITIALIZATION: return "initialization mode";
    case MODE_EVENT: return "event mode";
    case MODE_CONTINUOUS_TIME: return "continuous-time mode";
    case MODE_STEP_COMPLETE: return "step mode";
    case MODE_TERMINATED: return "the terminated state";
    case MODE_STEP_FAILED: return "the step-failed state";
    default: return "the error state";
    }
}

/* FMI 2.0 loggers treat the message as a printf format: keep '%' out of texts that echo caller input. */
static void send(fmi2CallbackLogger logger, fmi2ComponentEnvironment environment, const char *name,
                 fmi2Status status, const char *category, char *text) {
    char *p;
    for (p = text; *p; p++) {
        if (*p == '%') *p = '?';
    }
    logger(environment, name, status, category, text);
}

static void log_info(const Instance *s, const char *format, ...) {
    char text[MODEL_MESSAGE_SIZE];
    va_list args;
    if (!s->logger || !s->log_info) return;
    va_start(args, format);
    vsnprintf(text, sizeof(text), format, args);
    va_end(args);
    send(s->logger, s->environment, s->name, fmi2OK, "logInfo", text);
}

/* Log an error of `function`, enter the error state, return fmi2Error. */
static fmi2Status fail(Instance *s, const char *function, const char *format, ...) {
    s->mode = MODE_ERROR;
    if (s->logger && s->log_error) {
        char text[MODEL_MESSAGE_SIZE + 64];
        size_t n = (size_t)snprintf(text, sizeof(text), "%s: ", function);
        va_list args;
        va_start(args, format);
        vsnprintf(text + n, sizeof(text) - n, format, args);
        va_end(args);
        send(s->logger, s->environment, s->name, fmi2Error, "logStatusError", text);
    }
    return fmi2Error;
}

/* A numerical failure of the model: log it, return fmi2Discard; the mode is the caller's to change. */
static fmi2Status discard(Instance *s, const char *function, const char *msg) {
    if (s->logger && s->log_error) {
        char text[MODEL_MESSAGE_SIZE + 64];
        snprintf(text, sizeof(text), "%s: %s", function, msg);
        send(s->logger, s->environment, s->name, fmi2Discard, "logStatusDiscard", text);
    }
    return fmi2Discard;
}

static fmi2Status model_result(Instance *s, const char *function, ModelStatus status, const char *msg) {
    if (status == MODEL_OK) return fmi2OK;
    return status == MODEL_DISCARD ? discard(s, function, msg) : fail(s, function, "%s", msg);
}

static int allowed(Instance *s, const char *function, int modes) {
    if (!s) return 0;
    if (!(s->mode & modes)) {
        fail(s, function, "not allowed in %s", mode_name(s->mode));
        return 0;
    }
    return 1;
}

static int allowed_for(Instance *s, const char *function, fmi2Type type, int modes) {
    if (s && s->type != type) {
        fail(s, function, "only for %s instances", type == fmi2ModelExchange ? "Model Exchange" : "Co-Simulation");
        return 0;
    }
    return allowed(s, function, modes);
}

static int null_argument(Instance *s, const char *function, const char *argument, const void *pointer) {
    if (pointer) return 0;
    fail(s, function, "argument %s is NULL", argument);
    return 1;
}

/* ----------------------------------------------------------------- inquiry, logging, instances */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *s = (Instance *)c;
    size_t i;
    if (!allowed(s, "fmi2SetDebugLogging", ANY_MODE)) return fmi2Error;
    if (nCategories > 0 && null_argument(s, "fmi2SetDebugLogging", "categories", categories)) return fmi2Error;
    if (nCategories == 0) {
        s->log_error = s->log_info = loggingOn != fmi2False;
        return fmi2OK;
    }
    for (i = 0; i < nCategories; i++) {
        if (!categories[i]) return fail(s, "fmi2SetDebugLogging", "category %u is NULL", (unsigned int)i);
        if (strcmp(categories[i], "logStatusError") == 0 || strcmp(categories[i], "logStatusDiscard") == 0) {
            s->log_error = loggingOn != fmi2False;
        } else if (strcmp(categories[i], "logInfo") == 0) {
            s->log_info = loggingOn != fmi2False;
        } else {
            return fail(s, "fmi2SetDebugLogging",
                        "unknown log category \"%s\" (known: logStatusError, logStatusDiscard, logInfo)",
                        categories[i]);
        }
    }
    return fmi2OK;
}

static void instantiate_error(fmi2CallbackLogger logger, fmi2ComponentEnvironment environment, const char *name,
                              const char *reason) {
    char text[MODEL_MESSAGE_SIZE + 64];
    if (!logger) return;
    snprintf(text, sizeof(text), "fmi2Instantiate: %s", reason);
    send(logger, environment, name, fmi2Error, "logStatusError", text);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    fmi2CallbackLogger logger = functions ? functions->logger : NULL;
    fmi2ComponentEnvironment environment = functions ? functions->componentEnvironment : NULL;
    const char *name = instanceName ? instanceName : "";
    Instance *s;
    char msg[MODEL_MESSAGE_SIZE];
    (void)visible; /* no user interface */

    if (!functions) return NULL; /* FMI 2.0 requires the callbacks; without them not even a message is possible */
    if (!instanceName || !*instanceName) {
        instantiate_error(logger, environment, name, "empty instance name");
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        instantiate_error(logger, environment, name, "unknown FMU type");
        return NULL;
    }
    if (fmuType == fmi2ModelExchange && !MODEL_EXCHANGE_SUPPORTED) {
        instantiate_error(logger, environment, name, "Model Exchange is not supported: the FMU is Co-Simulation only");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        instantiate_error(logger, environment, name, "the GUID does not match this binary (expected " MODEL_GUID ")");
        return NULL;
    }
    s = (Instance *)calloc(1, sizeof(Instance));
    if (s) s->name = (char *)malloc(strlen(instanceName) + 1);
    if (!s || !s->name) {
        instantiate_error(logger, environment, name, "out of memory");
        free(s);
        return NULL;
    }
    strcpy(s->name, instanceName);
    s->type = fmuType;
    s->logger = logger;
    s->environment = environment;
    s->log_error = 1;
    s->log_info = loggingOn != fmi2False;
    s->mode = MODE_INSTANTIATED;
    if (model_instantiate(&s->m, fmuResourceLocation, msg) != MODEL_OK) {
        instantiate_error(logger, environment, name, msg);
        model_free(&s->m);
        free(s->name);
        free(s);
        return NULL;
    }
    model_set_start_values(&s->m);
    log_info(s, "instantiated for %s", fmuType == fmi2ModelExchange ? "Model Exchange" : "Co-Simulation");
    return s;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *s = (Instance *)c;
    if (!s) return;
    model_free(&s->m);
    free(s->name);
    free(s);
}

/* ----------------------------------------------------------------- initialization, termination */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *s = (Instance *)c;
    (void)toleranceDefined; /* fixed-step integration: no tolerance to adapt */
    (void)tolerance;
    if (!allowed(s, "fmi2SetupExperiment", MODE_INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime)) return fail(s, "fmi2SetupExperiment", "startTime must be finite");
    if (stopTimeDefined && !(stopTime >= startTime))
        return fail(s, "fmi2SetupExperiment", "stopTime %g is before startTime %g", stopTime, startTime);
    s->m.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *s = (Instance *)c;
    if (!allowed(s, "fmi2EnterInitializationMode", MODE_INSTANTIATED)) return fmi2Error;
    model_enter_initialization(&s->m);
    s->mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed(s, "fmi2ExitInitializationMode", MODE_INITIALIZATION)) return fmi2Error;
    if (model_exit_initialization(&s->m, msg) != MODEL_OK) return fail(s, "fmi2ExitInitializationMode", "%s", msg);
    s->mode = s->type == fmi2ModelExchange ? MODE_EVENT : MODE_STEP_COMPLETE;
    log_info(s, "initialized at t = %g s", s->m.time);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    /* FMI 2.0 allows it after fmi2Discard, not after fmi2Error (then fmi2Reset or fmi2FreeInstance). */
    if (!allowed(s, "fmi2Terminate", RUNNING | MODE_STEP_FAILED)) return fmi2Error;
    if (model_terminate(&s->m, msg) != MODEL_OK) return fail(s, "fmi2Terminate", "%s", msg);
    s->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *s = (Instance *)c;
    if (!allowed(s, "fmi2Reset", ANY_MODE)) return fmi2Error;
    model_set_start_values(&s->m);
    s->mode = MODE_INSTANTIATED;
    log_info(s, "reset to start values");
    return fmi2OK;
}

/* ----------------------------------------------------------------- getting and setting values */

#define CHECK_ARRAYS(function, vr, value)                                                                    \
    if (nvr > 0 && (null_argument(s, function, "vr", vr) || null_argument(s, function, "value", value)))   \
        return fmi2Error;

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed(s, "fmi2GetReal", READABLE)) return fmi2Error;
    CHECK_ARRAYS("fmi2GetReal", vr, value)
    return model_result(s, "fmi2GetReal", model_get_real(&s->m, vr, nvr, value, msg), msg);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed(s, "fmi2GetInteger", READABLE)) return fmi2Error;
    CHECK_ARRAYS("fmi2GetInteger", vr, value)
    return model_result(s, "fmi2GetInteger", model_get_integer(&s->m, vr, nvr, value, msg), msg);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed(s, "fmi2GetBoolean", READABLE)) return fmi2Error;
    CHECK_ARRAYS("fmi2GetBoolean", vr, value)
    return model_result(s, "fmi2GetBoolean", model_get_boolean(&s->m, vr, nvr, value, msg), msg);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed(s, "fmi2GetString", READABLE)) return fmi2Error;
    CHECK_ARRAYS("fmi2GetString", vr, value)
    return model_result(s, "fmi2GetString", model_get_string(&s->m, vr, nvr, value, msg), msg);
}

#define SETTABLE (MODE_INSTANTIATED | MODE_INITIALIZATION | RUNNING)

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed(s, "fmi2SetReal", SETTABLE)) return fmi2Error;
    CHECK_ARRAYS("fmi2SetReal", vr, value)
    return model_result(s, "fmi2SetReal",
                        model_set_real(&s->m, vr, nvr, value, (s->mode & BEFORE_STARTED) != 0, msg), msg);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed(s, "fmi2SetInteger", SETTABLE & ~MODE_CONTINUOUS_TIME)) return fmi2Error;
    CHECK_ARRAYS("fmi2SetInteger", vr, value)
    return model_result(s, "fmi2SetInteger",
                        model_set_integer(&s->m, vr, nvr, value, (s->mode & BEFORE_STARTED) != 0, msg), msg);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed(s, "fmi2SetBoolean", SETTABLE & ~MODE_CONTINUOUS_TIME)) return fmi2Error;
    CHECK_ARRAYS("fmi2SetBoolean", vr, value)
    return model_result(s, "fmi2SetBoolean",
                        model_set_boolean(&s->m, vr, nvr, value, (s->mode & BEFORE_STARTED) != 0, msg), msg);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed(s, "fmi2SetString", SETTABLE & ~MODE_CONTINUOUS_TIME)) return fmi2Error;
    CHECK_ARRAYS("fmi2SetString", vr, value)
    return model_result(s, "fmi2SetString",
                        model_set_string(&s->m, vr, nvr, value, (s->mode & BEFORE_STARTED) != 0, msg), msg);
}

/* ----------------------------------------------------------------- FMU states */
#if FMU_STATE_SUPPORTED

static int valid_snapshot(Instance *s, const char *function, const Snapshot *snapshot) {
    if (snapshot->magic != SNAPSHOT_MAGIC || snapshot->size != sizeof(Snapshot) ||
        memcmp(snapshot->guid, MODEL_GUID, sizeof(MODEL_GUID)) != 0) {
        fail(s, function, "not an FMU state of this model and build");
        return 0;
    }
    return 1;
}

/* All of a snapshot, beyond its header: the FMU type, the mode and every value of the model data. A
   serialized state comes from outside; nothing in it is used unchecked. */
static int valid_content(Instance *s, const char *function, const Snapshot *snapshot) {
    char msg[MODEL_MESSAGE_SIZE];
    const Mode me = (Mode)(MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_EVENT | MODE_CONTINUOUS_TIME |
                           MODE_TERMINATED | MODE_ERROR);
    const Mode cs = (Mode)(MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_STEP_FAILED |
                           MODE_TERMINATED | MODE_ERROR);
    const int mode = (int)snapshot->mode;
    if (snapshot->type != fmi2ModelExchange && snapshot->type != fmi2CoSimulation) {
        fail(s, function, "the FMU state has an unknown FMU type (%d)", (int)snapshot->type);
        return 0;
    }
    if (mode == 0 || (mode & (mode - 1)) != 0 || !(mode & (snapshot->type == fmi2ModelExchange ? me : cs))) {
        fail(s, function, "the FMU state has an invalid mode (%d)", mode);
        return 0;
    }
    if (model_check_data(&snapshot->m, msg) != MODEL_OK) {
        fail(s, function, "the FMU state is not valid: %s", msg);
        return 0;
    }
    return 1;
}

static void take_snapshot(const Instance *s, Snapshot *snapshot) {
    memset(snapshot, 0, sizeof(*snapshot));
    snapshot->magic = SNAPSHOT_MAGIC;
    snapshot->size = sizeof(Snapshot);
    memcpy(snapshot->guid, MODEL_GUID, sizeof(MODEL_GUID));
    snapshot->type = s->type;
    snapshot->mode = s->mode;
    snapshot->m = s->m;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *s = (Instance *)c;
    Snapshot *snapshot;
    if (!allowed(s, "fmi2GetFMUstate", ANY_MODE)) return fmi2Error;
    if (null_argument(s, "fmi2GetFMUstate", "FMUstate", FMUstate)) return fmi2Error;
    snapshot = (Snapshot *)*FMUstate;
    if (snapshot && !valid_snapshot(s, "fmi2GetFMUstate", snapshot)) return fmi2Error;
    if (!snapshot) snapshot = (Snapshot *)malloc(sizeof(Snapshot));
    if (!snapshot) return fail(s, "fmi2GetFMUstate", "out of memory");
    take_snapshot(s, snapshot);
    *FMUstate = snapshot;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    Instance *s = (Instance *)c;
    const Snapshot *snapshot = (const Snapshot *)FMUstate;
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed(s, "fmi2SetFMUstate", ANY_MODE)) return fmi2Error;
    if (null_argument(s, "fmi2SetFMUstate", "FMUstate", FMUstate)) return fmi2Error;
    if (!valid_snapshot(s, "fmi2SetFMUstate", snapshot) || !valid_content(s, "fmi2SetFMUstate", snapshot))
        return fmi2Error;
    if (snapshot->type != s->type)
        return fail(s, "fmi2SetFMUstate", "the FMU state belongs to an instance of the other FMU type");
    if (model_restore(&s->m, &snapshot->m, msg) != MODEL_OK)
        return fail(s, "fmi2SetFMUstate", "the FMU state is not valid: %s", msg);
    s->mode = snapshot->mode;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *s = (Instance *)c;
    if (!allowed(s, "fmi2FreeFMUstate", ANY_MODE)) return fmi2Error;
    if (null_argument(s, "fmi2FreeFMUstate", "FMUstate", FMUstate)) return fmi2Error;
    free(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    Instance *s = (Instance *)c;
    if (!allowed(s, "fmi2SerializedFMUstateSize", ANY_MODE)) return fmi2Error;
    if (null_argument(s, "fmi2SerializedFMUstateSize", "FMUstate", FMUstate) ||
        null_argument(s, "fmi2SerializedFMUstateSize", "size", size))
        return fmi2Error;
    *size = sizeof(Snapshot);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    Instance *s = (Instance *)c;
    if (!allowed(s, "fmi2SerializeFMUstate", ANY_MODE)) return fmi2Error;
    if (null_argument(s, "fmi2SerializeFMUstate", "FMUstate", FMUstate) ||
        null_argument(s, "fmi2SerializeFMUstate", "serializedState", serializedState))
        return fmi2Error;
    if (size != sizeof(Snapshot))
        return fail(s, "fmi2SerializeFMUstate", "size is %u bytes, expected %u", (unsigned int)size,
                    (unsigned int)sizeof(Snapshot));
    if (!valid_snapshot(s, "fmi2SerializeFMUstate", (const Snapshot *)FMUstate)) return fmi2Error;
    memcpy(serializedState, FMUstate, sizeof(Snapshot));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    Instance *s = (Instance *)c;
    Snapshot *snapshot, incoming;
    if (!allowed(s, "fmi2DeSerializeFMUstate", ANY_MODE)) return fmi2Error;
    if (null_argument(s, "fmi2DeSerializeFMUstate", "serializedState", serializedState) ||
        null_argument(s, "fmi2DeSerializeFMUstate", "FMUstate", FMUstate))
        return fmi2Error;
    if (size != sizeof(Snapshot))
        return fail(s, "fmi2DeSerializeFMUstate", "size is %u bytes, expected %u", (unsigned int)size,
                    (unsigned int)sizeof(Snapshot));
    memcpy(&incoming, serializedState, sizeof(Snapshot)); /* aligned, whatever the caller's buffer is */
    if (!valid_snapshot(s, "fmi2DeSerializeFMUstate", &incoming) ||
        !valid_content(s, "fmi2DeSerializeFMUstate", &incoming))
        return fmi2Error;
    snapshot = (Snapshot *)*FMUstate;
    if (snapshot && !valid_snapshot(s, "fmi2DeSerializeFMUstate", snapshot)) return fmi2Error;
    if (!snapshot) snapshot = (Snapshot *)malloc(sizeof(Snapshot));
    if (!snapshot) return fail(s, "fmi2DeSerializeFMUstate", "out of memory");
    *snapshot = incoming;
    *FMUstate = snapshot;
    return fmi2OK;
}

#else
/* canGetAndSetFMUstate="false": the model data own memory that a copy cannot hold. */
static fmi2Status no_fmu_state(Instance *s, const char *function) {
    if (!allowed(s, function, ANY_MODE)) return fmi2Error;
    return fail(s, function, "FMU states are not supported by this FMU (canGetAndSetFMUstate=false)");
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return no_fmu_state((Instance *)c, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    (void)FMUstate;
    return no_fmu_state((Instance *)c, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return no_fmu_state((Instance *)c, "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    (void)size;
    return no_fmu_state((Instance *)c, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    (void)FMUstate;
    (void)serializedState;
    (void)size;
    return no_fmu_state((Instance *)c, "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    (void)serializedState;
    (void)size;
    (void)FMUstate;
    return no_fmu_state((Instance *)c, "fmi2DeSerializeFMUstate");
}
#endif

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    Instance *s = (Instance *)c;
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    if (!allowed(s, "fmi2GetDirectionalDerivative", ANY_MODE)) return fmi2Error;
    return fail(s, "fmi2GetDirectionalDerivative", "not provided (providesDirectionalDerivative=false)");
}

/* ----------------------------------------------------------------- Model Exchange */

#if !MODEL_EXCHANGE_SUPPORTED
/* A Co-Simulation-only model has no continuous states. fmi2Instantiate refuses Model Exchange, so every
   function below stops at its instance type check and never reaches these. */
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

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    Instance *s = (Instance *)c;
    if (!allowed_for(s, "fmi2EnterEventMode", fmi2ModelExchange, MODE_EVENT | MODE_CONTINUOUS_TIME))
        return fmi2Error;
    s->mode = MODE_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    Instance *s = (Instance *)c;
    if (!allowed_for(s, "fmi2NewDiscreteStates", fmi2ModelExchange, MODE_EVENT)) return fmi2Error;
    if (null_argument(s, "fmi2NewDiscreteStates", "eventInfo", eventInfo)) return fmi2Error;
    /* The plant has no events. */
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    Instance *s = (Instance *)c;
    if (!allowed_for(s, "fmi2EnterContinuousTimeMode", fmi2ModelExchange, MODE_EVENT)) return fmi2Error;
    s->mode = MODE_CONTINUOUS_TIME;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    Instance *s = (Instance *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed_for(s, "fmi2CompletedIntegratorStep", fmi2ModelExchange, MODE_CONTINUOUS_TIME))
        return fmi2Error;
    if (null_argument(s, "fmi2CompletedIntegratorStep", "enterEventMode", enterEventMode) ||
        null_argument(s, "fmi2CompletedIntegratorStep", "terminateSimulation", terminateSimulation))
        return fmi2Error;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    Instance *s = (Instance *)c;
    if (!allowed_for(s, "fmi2SetTime", fmi2ModelExchange, MODE_EVENT | MODE_CONTINUOUS_TIME)) return fmi2Error;
    if (!isfinite(time)) return fail(s, "fmi2SetTime", "time must be finite, got %g", time);
    s->m.time = time;
    return fmi2OK;
}

static int wrong_size(Instance *s, const char *function, const char *what, size_t n, size_t expected) {
    if (n == expected) return 0;
    fail(s, function, "%s is %u, the model has %u", what, (unsigned int)n, (unsigned int)expected);
    return 1;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed_for(s, "fmi2SetContinuousStates", fmi2ModelExchange, MODE_CONTINUOUS_TIME)) return fmi2Error;
    if (null_argument(s, "fmi2SetContinuousStates", "x", x) ||
        wrong_size(s, "fmi2SetContinuousStates", "nx", nx, N_STATES))
        return fmi2Error;
    return model_result(s, "fmi2SetContinuousStates", model_set_states(&s->m, x, msg), msg);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed_for(s, "fmi2GetDerivatives", fmi2ModelExchange, ME_READABLE)) return fmi2Error;
    if (null_argument(s, "fmi2GetDerivatives", "derivatives", derivatives) ||
        wrong_size(s, "fmi2GetDerivatives", "nx", nx, N_STATES))
        return fmi2Error;
    return model_result(s, "fmi2GetDerivatives", model_derivatives(&s->m, derivatives, msg), msg);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    Instance *s = (Instance *)c;
    (void)eventIndicators;
    if (!allowed_for(s, "fmi2GetEventIndicators", fmi2ModelExchange, ME_READABLE)) return fmi2Error;
    return wrong_size(s, "fmi2GetEventIndicators", "ni", ni, 0) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Instance *s = (Instance *)c;
    if (!allowed_for(s, "fmi2GetContinuousStates", fmi2ModelExchange, ME_READABLE)) return fmi2Error;
    if (null_argument(s, "fmi2GetContinuousStates", "x", x) ||
        wrong_size(s, "fmi2GetContinuousStates", "nx", nx, N_STATES))
        return fmi2Error;
    model_get_states(&s->m, x);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    Instance *s = (Instance *)c;
    size_t i;
    if (!allowed_for(s, "fmi2GetNominalsOfContinuousStates", fmi2ModelExchange, MODE_INSTANTIATED | ME_READABLE))
        return fmi2Error;
    if (null_argument(s, "fmi2GetNominalsOfContinuousStates", "x_nominal", x_nominal) ||
        wrong_size(s, "fmi2GetNominalsOfContinuousStates", "nx", nx, N_STATES))
        return fmi2Error;
    for (i = 0; i < nx; i++) x_nominal[i] = 1.0; /* rad and rad/s are of order one */
    return fmi2OK;
}

/* ----------------------------------------------------------------- Co-Simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    Instance *s = (Instance *)c;
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    if (!allowed_for(s, "fmi2SetRealInputDerivatives", fmi2CoSimulation, ANY_MODE)) return fmi2Error;
    return fail(s, "fmi2SetRealInputDerivatives", "not supported (canInterpolateInputs=false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    Instance *s = (Instance *)c;
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    if (!allowed_for(s, "fmi2GetRealOutputDerivatives", fmi2CoSimulation, ANY_MODE)) return fmi2Error;
    return fail(s, "fmi2GetRealOutputDerivatives", "not supported (maxOutputDerivativeOrder=0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    const double t0 = currentCommunicationPoint, h = communicationStepSize;
    fmi2Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed_for(s, "fmi2DoStep", fmi2CoSimulation, MODE_STEP_COMPLETE)) return fmi2Error;
    if (!isfinite(t0) || !isfinite(h) || h < 0.0)
        return fail(s, "fmi2DoStep", "needs a finite communication point and step size >= 0, got %g and %g", t0, h);
    /* Masters may count time in other units (libcosim: integer nanoseconds); allow rounding only. */
    if (fabs(t0 - s->m.time) > 1e-9 * (1.0 + fabs(s->m.time)))
        return fail(s, "fmi2DoStep", "currentCommunicationPoint %.17g is not the FMU time %.17g", t0, s->m.time);
    status = model_result(s, "fmi2DoStep", model_do_step(&s->m, t0, h, msg), msg);
    if (status == fmi2Discard) s->mode = MODE_STEP_FAILED;
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    Instance *s = (Instance *)c;
    if (!allowed_for(s, "fmi2CancelStep", fmi2CoSimulation, ANY_MODE)) return fmi2Error;
    return fail(s, "fmi2CancelStep", "steps are never asynchronous, so there is nothing to cancel");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Status *value) {
    Instance *s = (Instance *)c;
    (void)kind;
    if (!allowed_for(s, "fmi2GetStatus", fmi2CoSimulation,
                     MODE_STEP_COMPLETE | MODE_STEP_FAILED | MODE_TERMINATED))
        return fmi2Error;
    if (null_argument(s, "fmi2GetStatus", "value", value)) return fmi2Error;
    return fmi2Discard; /* only meaningful after fmi2Pending, which this FMU never returns */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *value) {
    Instance *s = (Instance *)c;
    if (!allowed_for(s, "fmi2GetRealStatus", fmi2CoSimulation,
                     MODE_STEP_COMPLETE | MODE_STEP_FAILED | MODE_TERMINATED | MODE_ERROR))
        return fmi2Error;
    if (null_argument(s, "fmi2GetRealStatus", "value", value)) return fmi2Error;
    if (kind != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = s->m.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Integer *value) {
    Instance *s = (Instance *)c;
    (void)kind;
    if (!allowed_for(s, "fmi2GetIntegerStatus", fmi2CoSimulation,
                     MODE_STEP_COMPLETE | MODE_STEP_FAILED | MODE_TERMINATED))
        return fmi2Error;
    if (null_argument(s, "fmi2GetIntegerStatus", "value", value)) return fmi2Error;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Boolean *value) {
    Instance *s = (Instance *)c;
    if (!allowed_for(s, "fmi2GetBooleanStatus", fmi2CoSimulation,
                     MODE_STEP_COMPLETE | MODE_STEP_FAILED | MODE_TERMINATED))
        return fmi2Error;
    if (null_argument(s, "fmi2GetBooleanStatus", "value", value)) return fmi2Error;
    if (kind != fmi2Terminated) return fmi2Discard;
    *value = fmi2False; /* the FMU never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind kind, fmi2String *value) {
    Instance *s = (Instance *)c;
    (void)kind;
    if (!allowed_for(s, "fmi2GetStringStatus", fmi2CoSimulation,
                     MODE_STEP_COMPLETE | MODE_STEP_FAILED | MODE_TERMINATED))
        return fmi2Error;
    if (null_argument(s, "fmi2GetStringStatus", "value", value)) return fmi2Error;
    return fmi2Discard;
}
