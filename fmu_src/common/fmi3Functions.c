/* FMI 3.0 plumbing: instances, the calling sequence, argument checks, logging, FMU states, over the
 * model interface of model.h, for Model Exchange and Co-Simulation (no event mode in Co-Simulation, no
 * clocks, no scheduled execution).
 *
 * Arrays: an FMI 3.0 variable with value reference vr holds model_value_count(vr) values, the model's
 * scalars vr, vr + 1, ...; value reference 0 is the independent variable, time. Any call that fails
 * returns fmi3Error, logs one line and puts the instance into the error state, from which fmi3Reset,
 * fmi3SetFMUState or fmi3FreeInstance recover. A numerical failure of the model returns fmi3Discard:
 * in Co-Simulation the step is not taken (the values stay those at lastSuccessfulTime) and fmi3Terminate
 * is allowed; in Model Exchange the integrator may retry with a smaller step or terminate.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "model.h"

typedef enum {
    MODE_INSTANTIATED = 1 << 0,
    MODE_INITIALIZATION = 1 << 1,
    MODE_EVENT = 1 << 2,
    MODE_CONTINUOUS_TIME = 1 << 3,
    MODE_STEP = 1 << 4,
    MODE_TERMINATED = 1 << 5,
    MODE_ERROR = 1 << 6,
    MODE_STEP_FAILED = 1 << 7 /* Co-Simulation: the last fmi3DoStep returned fmi3Discard */
} Mode;

typedef enum { MODEL_EXCHANGE = 1, CO_SIMULATION = 2 } Interface;

#define ANY_MODE 0xFF
#define BEFORE_STARTED (MODE_INSTANTIATED | MODE_INITIALIZATION)
#define RUNNING (MODE_EVENT | MODE_CONTINUOUS_TIME | MODE_STEP)
/* Reading is also accepted in the instantiated state (start values). */
#define READABLE (MODE_INSTANTIATED | MODE_INITIALIZATION | RUNNING | MODE_STEP_FAILED | MODE_TERMINATED | MODE_ERROR)
#define SETTABLE (MODE_INSTANTIATED | MODE_INITIALIZATION | RUNNING)
#define ME_READABLE (MODE_INITIALIZATION | MODE_EVENT | MODE_CONTINUOUS_TIME | MODE_TERMINATED | MODE_ERROR)
#define TIME_VR 0u

typedef struct {
    ModelData m;
    Mode mode;
    Interface type;
    char *name;
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment environment;
    int log_error, log_info;
} Instance;

#define SNAPSHOT_MAGIC 0x33494d46u /* "FMI3" */

/* An FMU state: the model data and the mode it was taken in, tagged so that a foreign buffer is refused. */
typedef struct {
    unsigned int magic;
    unsigned int size;
    char token[sizeof(MODEL_GUID)];
    Interface type;
    Mode mode;
    ModelData m;
} Snapshot;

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

static void log_text(const Instance *s, fmi3Status status, const char *category, const char *text) {
    if (s->logger) s->logger(s->environment, status, category, text);
}

static void log_info(const Instance *s, const char *format, ...) {
    char text[MODEL_MESSAGE_SIZE];
    va_list args;
    if (!s->log_info) return;
    va_start(args, format);
    vsnprintf(text, sizeof(text), format, args);
    va_end(args);
    log_text(s, fmi3OK, "logInfo", text);
}

/* Log an error of `function`, enter the error state, return fmi3Error. */
static fmi3Status fail(Instance *s, const char *function, const char *format, ...) {
    s->mode = MODE_ERROR;
    if (s->log_error) {
        char text[MODEL_MESSAGE_SIZE + 64];
        size_t n = (size_t)snprintf(text, sizeof(text), "%s: ", function);
        va_list args;
        va_start(args, format);
        vsnprintf(text + n, sizeof(text) - n, format, args);
        va_end(args);
        log_text(s, fmi3Error, "logStatusError", text);
    }
    return fmi3Error;
}

static fmi3Status model_result(Instance *s, const char *function, ModelStatus status, const char *msg) {
    if (status == MODEL_OK) return fmi3OK;
    if (status == MODEL_ERROR) return fail(s, function, "%s", msg);
    if (s->log_error) {
        char text[MODEL_MESSAGE_SIZE + 64];
        snprintf(text, sizeof(text), "%s: %s", function, msg);
        log_text(s, fmi3Discard, "logStatusDiscard", text);
    }
    return fmi3Discard;
}

static int allowed(Instance *s, const char *function, int modes) {
    if (!s) return 0;
    if (!(s->mode & modes)) {
        fail(s, function, "not allowed in %s", mode_name(s->mode));
        return 0;
    }
    return 1;
}

static int allowed_for(Instance *s, const char *function, Interface type, int modes) {
    if (s && s->type != type) {
        fail(s, function, "only for %s instances", type == MODEL_EXCHANGE ? "Model Exchange" : "Co-Simulation");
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

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    Instance *s = (Instance *)instance;
    size_t i;
    if (!allowed(s, "fmi3SetDebugLogging", ANY_MODE)) return fmi3Error;
    if (nCategories > 0 && null_argument(s, "fmi3SetDebugLogging", "categories", categories)) return fmi3Error;
    if (nCategories == 0) {
        s->log_error = s->log_info = loggingOn ? 1 : 0;
        return fmi3OK;
    }
    for (i = 0; i < nCategories; i++) {
        if (!categories[i]) return fail(s, "fmi3SetDebugLogging", "category %u is NULL", (unsigned int)i);
        if (strcmp(categories[i], "logStatusError") == 0 || strcmp(categories[i], "logStatusDiscard") == 0) {
            s->log_error = loggingOn ? 1 : 0;
        } else if (strcmp(categories[i], "logInfo") == 0) {
            s->log_info = loggingOn ? 1 : 0;
        } else {
            return fail(s, "fmi3SetDebugLogging",
                        "unknown log category \"%s\" (known: logStatusError, logStatusDiscard, logInfo)",
                        categories[i]);
        }
    }
    return fmi3OK;
}

static void instantiate_error(fmi3LogMessageCallback logger, fmi3InstanceEnvironment environment,
                              const char *function, const char *reason) {
    char text[MODEL_MESSAGE_SIZE + 64];
    if (!logger) return;
    snprintf(text, sizeof(text), "%s: %s", function, reason);
    logger(environment, fmi3Error, "logStatusError", text);
}

static Instance *instantiate(const char *function, Interface type, fmi3String instanceName,
                             fmi3String instantiationToken, fmi3Boolean loggingOn,
                             fmi3InstanceEnvironment environment, fmi3LogMessageCallback logger) {
    Instance *s;
    char text[MODEL_MESSAGE_SIZE];
    if (!instanceName || !*instanceName) {
        instantiate_error(logger, environment, function, "empty instance name");
        return NULL;
    }
    if (!instantiationToken || strcmp(instantiationToken, MODEL_GUID) != 0) {
        instantiate_error(logger, environment, function,
                          "the instantiation token does not match this binary (expected " MODEL_GUID ")");
        return NULL;
    }
    s = (Instance *)calloc(1, sizeof(Instance));
    if (s) s->name = (char *)malloc(strlen(instanceName) + 1);
    if (!s || !s->name) {
        instantiate_error(logger, environment, function, "out of memory");
        free(s);
        return NULL;
    }
    strcpy(s->name, instanceName);
    s->type = type;
    s->logger = logger;
    s->environment = environment;
    s->log_error = 1;
    s->log_info = loggingOn ? 1 : 0;
    s->mode = MODE_INSTANTIATED;
    /* The FMI 3.0 edition serves models without resources (resourcePath is a path, not a URI). */
    if (model_instantiate(&s->m, NULL, text) != MODEL_OK) {
        instantiate_error(logger, environment, function, text);
        free(s->name);
        free(s);
        return NULL;
    }
    model_set_start_values(&s->m);
    log_info(s, "%s instantiated for %s", instanceName, type == MODEL_EXCHANGE ? "Model Exchange" : "Co-Simulation");
    return s;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)resourcePath; /* no resources */
    (void)visible;      /* no user interface */
    return instantiate("fmi3InstantiateModelExchange", MODEL_EXCHANGE, instanceName, instantiationToken, loggingOn,
                       instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed; /* the FMU never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate; /* providesIntermediateUpdate = false */
    if (eventModeUsed) {
        instantiate_error(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation",
                          "event mode is not supported (hasEventMode = false)");
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        instantiate_error(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation",
                          "intermediate variables are not supported");
        return NULL;
    }
    return instantiate("fmi3InstantiateCoSimulation", CO_SIMULATION, instanceName, instantiationToken, loggingOn,
                       instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    instantiate_error(logMessage, instanceEnvironment, "fmi3InstantiateScheduledExecution",
                      "the FMU does not support Scheduled Execution");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Instance *s = (Instance *)instance;
    if (!s) return;
    model_free(&s->m);
    free(s->name);
    free(s);
}

/* ----------------------------------------------------------------- initialization, termination */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    Instance *s = (Instance *)instance;
    (void)toleranceDefined; /* fixed-step integration: no tolerance to adapt */
    (void)tolerance;
    if (!allowed(s, "fmi3EnterInitializationMode", MODE_INSTANTIATED)) return fmi3Error;
    if (!isfinite(startTime)) return fail(s, "fmi3EnterInitializationMode", "startTime must be finite");
    if (stopTimeDefined && !(stopTime >= startTime))
        return fail(s, "fmi3EnterInitializationMode", "stopTime %g is before startTime %g", stopTime, startTime);
    s->m.time = startTime;
    model_enter_initialization(&s->m);
    s->mode = MODE_INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Instance *s = (Instance *)instance;
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed(s, "fmi3ExitInitializationMode", MODE_INITIALIZATION)) return fmi3Error;
    if (model_exit_initialization(&s->m, msg) != MODEL_OK) return fail(s, "fmi3ExitInitializationMode", "%s", msg);
    s->mode = s->type == MODEL_EXCHANGE ? MODE_EVENT : MODE_STEP;
    log_info(s, "initialized at t = %g s", s->m.time);
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    Instance *s = (Instance *)instance;
    if (!allowed_for(s, "fmi3EnterEventMode", MODEL_EXCHANGE, MODE_EVENT | MODE_CONTINUOUS_TIME)) return fmi3Error;
    s->mode = MODE_EVENT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    Instance *s = (Instance *)instance;
    /* Allowed after fmi3Discard; after fmi3Error only fmi3Reset or fmi3FreeInstance. */
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed(s, "fmi3Terminate", RUNNING | MODE_STEP_FAILED)) return fmi3Error;
    if (model_terminate(&s->m, msg) != MODEL_OK) return fail(s, "fmi3Terminate", "%s", msg);
    s->mode = MODE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    Instance *s = (Instance *)instance;
    if (!allowed(s, "fmi3Reset", ANY_MODE)) return fmi3Error;
    model_set_start_values(&s->m);
    s->mode = MODE_INSTANTIATED;
    log_info(s, "reset to start values");
    return fmi3OK;
}

/* ----------------------------------------------------------------- getting and setting values */

#define CHUNK 64 /* scalars handed to the model per call */

typedef enum { REAL, INTEGER, BOOLEAN } ValueType;

/* Get or set nvr variables of one type, array by array: values[] holds nValues scalars in order. */
static fmi3Status transfer(Instance *s, const char *function, ValueType type, int set,
                           const fmi3ValueReference vr[], size_t nvr, void *values, size_t nValues) {
    char msg[MODEL_MESSAGE_SIZE];
    unsigned int scalars[CHUNK];
    int ints[CHUNK];
    size_t i, total = 0, done = 0;
    const int parameters_settable = (s->mode & BEFORE_STARTED) != 0;

    if (nvr > 0 && (null_argument(s, function, "valueReferences", vr) || null_argument(s, function, "values", values)))
        return fmi3Error;
    for (i = 0; i < nvr; i++) {
        const size_t count = vr[i] == TIME_VR && type == REAL ? 1 : model_value_count(vr[i]);
        if (count == 0) return fail(s, function, "value reference %u is not a variable", vr[i]);
        total += count;
    }
    if (total != nValues)
        return fail(s, function, "the variables hold %u values, nValues is %u", (unsigned int)total,
                    (unsigned int)nValues);
    for (i = 0; i < nvr; i++) {
        size_t count, k, n;
        if (vr[i] == TIME_VR && type == REAL) {
            if (set) return fail(s, function, "time cannot be set (it is the independent variable)");
            ((fmi3Float64 *)values)[done++] = s->m.time;
            continue;
        }
        count = model_value_count(vr[i]);
        for (k = 0; k < count; k += n) {
            size_t j;
            ModelStatus status;
            n = count - k < CHUNK ? count - k : CHUNK;
            for (j = 0; j < n; j++) scalars[j] = vr[i] + (unsigned int)(k + j);
            if (type == REAL) {
                fmi3Float64 *v = (fmi3Float64 *)values + done;
                status = set ? model_set_real(&s->m, scalars, n, v, parameters_settable, msg)
                             : model_get_real(&s->m, scalars, n, v, msg);
            } else if (type == INTEGER) {
                fmi3Int32 *v = (fmi3Int32 *)values + done;
                for (j = 0; set && j < n; j++) ints[j] = (int)v[j];
                status = set ? model_set_integer(&s->m, scalars, n, ints, parameters_settable, msg)
                             : model_get_integer(&s->m, scalars, n, ints, msg);
                for (j = 0; !set && status == MODEL_OK && j < n; j++) v[j] = (fmi3Int32)ints[j];
            } else {
                fmi3Boolean *v = (fmi3Boolean *)values + done;
                for (j = 0; set && j < n; j++) ints[j] = v[j] ? 1 : 0;
                status = set ? model_set_boolean(&s->m, scalars, n, ints, parameters_settable, msg)
                             : model_get_boolean(&s->m, scalars, n, ints, msg);
                for (j = 0; !set && status == MODEL_OK && j < n; j++) v[j] = ints[j] ? fmi3True : fmi3False;
            }
            if (status != MODEL_OK) return model_result(s, function, status, msg);
            done += n;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    Instance *s = (Instance *)instance;
    if (!allowed(s, "fmi3GetFloat64", READABLE)) return fmi3Error;
    return transfer(s, "fmi3GetFloat64", REAL, 0, valueReferences, nValueReferences, values, nValues);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    Instance *s = (Instance *)instance;
    if (!allowed(s, "fmi3SetFloat64", SETTABLE)) return fmi3Error;
    return transfer(s, "fmi3SetFloat64", REAL, 1, valueReferences, nValueReferences, (void *)values, nValues);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues) {
    Instance *s = (Instance *)instance;
    if (!allowed(s, "fmi3GetInt32", READABLE)) return fmi3Error;
    return transfer(s, "fmi3GetInt32", INTEGER, 0, valueReferences, nValueReferences, values, nValues);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues) {
    Instance *s = (Instance *)instance;
    if (!allowed(s, "fmi3SetInt32", SETTABLE & ~MODE_CONTINUOUS_TIME)) return fmi3Error;
    return transfer(s, "fmi3SetInt32", INTEGER, 1, valueReferences, nValueReferences, (void *)values, nValues);
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues) {
    Instance *s = (Instance *)instance;
    if (!allowed(s, "fmi3GetBoolean", READABLE)) return fmi3Error;
    return transfer(s, "fmi3GetBoolean", BOOLEAN, 0, valueReferences, nValueReferences, values, nValues);
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues) {
    Instance *s = (Instance *)instance;
    if (!allowed(s, "fmi3SetBoolean", SETTABLE & ~MODE_CONTINUOUS_TIME)) return fmi3Error;
    return transfer(s, "fmi3SetBoolean", BOOLEAN, 1, valueReferences, nValueReferences, (void *)values, nValues);
}

/* The model has no variables of the other types: any value reference is wrong, none is fine. */
static fmi3Status no_such_type(Instance *s, const char *function, const char *type, int modes,
                               const fmi3ValueReference vr[], size_t nvr) {
    if (!allowed(s, function, modes)) return fmi3Error;
    if (nvr > 0 && null_argument(s, function, "valueReferences", vr)) return fmi3Error;
    if (nvr > 0) return fail(s, function, "value reference %u is not a %s variable", vr[0], type);
    return fmi3OK;
}

#define NO_VARIABLES_OF(Type, ctype)                                                                           \
    fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],               \
                             size_t nValueReferences, ctype values[], size_t nValues) {                        \
        (void)values;                                                                                          \
        (void)nValues;                                                                                         \
        return no_such_type((Instance *)instance, "fmi3Get" #Type, #Type, READABLE, valueReferences,          \
                            nValueReferences);                                                                 \
    }                                                                                                          \
    fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],               \
                             size_t nValueReferences, const ctype values[], size_t nValues) {                  \
        (void)values;                                                                                          \
        (void)nValues;                                                                                         \
        return no_such_type((Instance *)instance, "fmi3Set" #Type, #Type, SETTABLE, valueReferences,          \
                            nValueReferences);                                                                 \
    }

NO_VARIABLES_OF(Float32, fmi3Float32)
NO_VARIABLES_OF(Int8, fmi3Int8)
NO_VARIABLES_OF(UInt8, fmi3UInt8)
NO_VARIABLES_OF(Int16, fmi3Int16)
NO_VARIABLES_OF(UInt16, fmi3UInt16)
NO_VARIABLES_OF(UInt32, fmi3UInt32)
NO_VARIABLES_OF(Int64, fmi3Int64)
NO_VARIABLES_OF(UInt64, fmi3UInt64)
NO_VARIABLES_OF(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_such_type((Instance *)instance, "fmi3GetBinary", "Binary", READABLE, valueReferences, nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[],
                         size_t nValues) {
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_such_type((Instance *)instance, "fmi3SetBinary", "Binary", SETTABLE, valueReferences, nValueReferences);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[]) {
    (void)values;
    return no_such_type((Instance *)instance, "fmi3GetClock", "Clock", READABLE, valueReferences, nValueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[]) {
    (void)values;
    return no_such_type((Instance *)instance, "fmi3SetClock", "Clock", SETTABLE, valueReferences, nValueReferences);
}

/* ----------------------------------------------------------------- what the FMU does not provide */

static fmi3Status not_provided(fmi3Instance instance, const char *function, const char *why) {
    Instance *s = (Instance *)instance;
    if (!allowed(s, function, ANY_MODE)) return fmi3Error;
    return fail(s, function, "not provided (%s)", why);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference;
    (void)nDependencies;
    return not_provided(instance, "fmi3GetNumberOfVariableDependencies", "providesPerElementDependencies=false");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return not_provided(instance, "fmi3GetVariableDependencies", "providesPerElementDependencies=false");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                        size_t nSensitivity) {
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return not_provided(instance, "fmi3GetDirectionalDerivative", "providesDirectionalDerivatives=false");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return not_provided(instance, "fmi3GetAdjointDerivative", "providesAdjointDerivatives=false");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3EnterConfigurationMode", "the model has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3ExitConfigurationMode", "the model has no structural parameters");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    (void)qualifiers;
    return not_provided(instance, "fmi3GetIntervalDecimal", "the model has no clocks");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return not_provided(instance, "fmi3GetIntervalFraction", "the model has no clocks");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return not_provided(instance, "fmi3GetShiftDecimal", "the model has no clocks");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return not_provided(instance, "fmi3GetShiftFraction", "the model has no clocks");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    return not_provided(instance, "fmi3SetIntervalDecimal", "the model has no clocks");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return not_provided(instance, "fmi3SetIntervalFraction", "the model has no clocks");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return not_provided(instance, "fmi3SetShiftDecimal", "the model has no clocks");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return not_provided(instance, "fmi3SetShiftFraction", "the model has no clocks");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference;
    (void)activationTime;
    return not_provided(instance, "fmi3ActivateModelPartition", "no Scheduled Execution");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    return not_provided(instance, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder=0");
}

/* ----------------------------------------------------------------- FMU states */

static int valid_snapshot(Instance *s, const char *function, const Snapshot *snapshot) {
    char msg[MODEL_MESSAGE_SIZE];
    const int me = MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_EVENT | MODE_CONTINUOUS_TIME | MODE_TERMINATED |
                   MODE_ERROR;
    const int cs = MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP | MODE_STEP_FAILED | MODE_TERMINATED |
                   MODE_ERROR;
    const int mode = (int)snapshot->mode;
    if (snapshot->magic != SNAPSHOT_MAGIC || snapshot->size != sizeof(Snapshot) ||
        memcmp(snapshot->token, MODEL_GUID, sizeof(MODEL_GUID)) != 0) {
        fail(s, function, "not an FMU state of this model and build");
        return 0;
    }
    if (snapshot->type != MODEL_EXCHANGE && snapshot->type != CO_SIMULATION) {
        fail(s, function, "the FMU state has an unknown interface type (%d)", (int)snapshot->type);
        return 0;
    }
    if (mode == 0 || (mode & (mode - 1)) != 0 || !(mode & (snapshot->type == MODEL_EXCHANGE ? me : cs))) {
        fail(s, function, "the FMU state has an invalid mode (%d)", mode);
        return 0;
    }
    if (model_check_data(&snapshot->m, msg) != MODEL_OK) {
        fail(s, function, "the FMU state is not valid: %s", msg);
        return 0;
    }
    return 1;
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    Instance *s = (Instance *)instance;
    Snapshot *snapshot;
    if (!allowed(s, "fmi3GetFMUState", ANY_MODE)) return fmi3Error;
    if (null_argument(s, "fmi3GetFMUState", "FMUState", FMUState)) return fmi3Error;
    snapshot = (Snapshot *)*FMUState;
    if (snapshot && !valid_snapshot(s, "fmi3GetFMUState", snapshot)) return fmi3Error;
    if (!snapshot) snapshot = (Snapshot *)malloc(sizeof(Snapshot));
    if (!snapshot) return fail(s, "fmi3GetFMUState", "out of memory");
    memset(snapshot, 0, sizeof(*snapshot));
    snapshot->magic = SNAPSHOT_MAGIC;
    snapshot->size = sizeof(Snapshot);
    memcpy(snapshot->token, MODEL_GUID, sizeof(MODEL_GUID));
    snapshot->type = s->type;
    snapshot->mode = s->mode;
    snapshot->m = s->m;
    *FMUState = snapshot;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    Instance *s = (Instance *)instance;
    const Snapshot *snapshot = (const Snapshot *)FMUState;
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed(s, "fmi3SetFMUState", ANY_MODE)) return fmi3Error;
    if (null_argument(s, "fmi3SetFMUState", "FMUState", FMUState)) return fmi3Error;
    if (!valid_snapshot(s, "fmi3SetFMUState", snapshot)) return fmi3Error;
    if (snapshot->type != s->type)
        return fail(s, "fmi3SetFMUState", "the FMU state belongs to an instance of the other interface type");
    if (model_restore(&s->m, &snapshot->m, msg) != MODEL_OK)
        return fail(s, "fmi3SetFMUState", "the FMU state is not valid: %s", msg);
    s->mode = snapshot->mode;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    Instance *s = (Instance *)instance;
    if (!allowed(s, "fmi3FreeFMUState", ANY_MODE)) return fmi3Error;
    if (null_argument(s, "fmi3FreeFMUState", "FMUState", FMUState)) return fmi3Error;
    free(*FMUState);
    *FMUState = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    Instance *s = (Instance *)instance;
    if (!allowed(s, "fmi3SerializedFMUStateSize", ANY_MODE)) return fmi3Error;
    if (null_argument(s, "fmi3SerializedFMUStateSize", "FMUState", FMUState) ||
        null_argument(s, "fmi3SerializedFMUStateSize", "size", size))
        return fmi3Error;
    *size = sizeof(Snapshot);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    Instance *s = (Instance *)instance;
    if (!allowed(s, "fmi3SerializeFMUState", ANY_MODE)) return fmi3Error;
    if (null_argument(s, "fmi3SerializeFMUState", "FMUState", FMUState) ||
        null_argument(s, "fmi3SerializeFMUState", "serializedState", serializedState))
        return fmi3Error;
    if (size != sizeof(Snapshot))
        return fail(s, "fmi3SerializeFMUState", "size is %u bytes, expected %u", (unsigned int)size,
                    (unsigned int)sizeof(Snapshot));
    if (!valid_snapshot(s, "fmi3SerializeFMUState", (const Snapshot *)FMUState)) return fmi3Error;
    memcpy(serializedState, FMUState, sizeof(Snapshot));
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    Instance *s = (Instance *)instance;
    Snapshot *snapshot, incoming;
    if (!allowed(s, "fmi3DeserializeFMUState", ANY_MODE)) return fmi3Error;
    if (null_argument(s, "fmi3DeserializeFMUState", "serializedState", serializedState) ||
        null_argument(s, "fmi3DeserializeFMUState", "FMUState", FMUState))
        return fmi3Error;
    if (size != sizeof(Snapshot))
        return fail(s, "fmi3DeserializeFMUState", "size is %u bytes, expected %u", (unsigned int)size,
                    (unsigned int)sizeof(Snapshot));
    memcpy(&incoming, serializedState, sizeof(Snapshot)); /* aligned, whatever the caller's buffer is */
    if (!valid_snapshot(s, "fmi3DeserializeFMUState", &incoming)) return fmi3Error;
    snapshot = (Snapshot *)*FMUState;
    if (snapshot && !valid_snapshot(s, "fmi3DeserializeFMUState", snapshot)) return fmi3Error;
    if (!snapshot) snapshot = (Snapshot *)malloc(sizeof(Snapshot));
    if (!snapshot) return fail(s, "fmi3DeserializeFMUState", "out of memory");
    *snapshot = incoming;
    *FMUState = snapshot;
    return fmi3OK;
}

/* ----------------------------------------------------------------- Model Exchange */

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    Instance *s = (Instance *)instance;
    if (!allowed_for(s, "fmi3EvaluateDiscreteStates", MODEL_EXCHANGE, MODE_EVENT | MODE_CONTINUOUS_TIME))
        return fmi3Error;
    return fmi3OK; /* no discrete states */
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    Instance *s = (Instance *)instance;
    if (!allowed_for(s, "fmi3UpdateDiscreteStates", MODEL_EXCHANGE, MODE_EVENT)) return fmi3Error;
    /* The plant has no events; every output argument is optional (NULL allowed) as far as this FMU goes. */
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = fmi3False;
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = fmi3False;
    if (nextEventTimeDefined) *nextEventTimeDefined = fmi3False;
    if (nextEventTime) *nextEventTime = 0.0;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    Instance *s = (Instance *)instance;
    if (!allowed_for(s, "fmi3EnterContinuousTimeMode", MODEL_EXCHANGE, MODE_EVENT)) return fmi3Error;
    s->mode = MODE_CONTINUOUS_TIME;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    Instance *s = (Instance *)instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed_for(s, "fmi3CompletedIntegratorStep", MODEL_EXCHANGE, MODE_CONTINUOUS_TIME)) return fmi3Error;
    if (null_argument(s, "fmi3CompletedIntegratorStep", "enterEventMode", enterEventMode) ||
        null_argument(s, "fmi3CompletedIntegratorStep", "terminateSimulation", terminateSimulation))
        return fmi3Error;
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    Instance *s = (Instance *)instance;
    if (!allowed_for(s, "fmi3SetTime", MODEL_EXCHANGE, MODE_EVENT | MODE_CONTINUOUS_TIME)) return fmi3Error;
    if (!isfinite(time)) return fail(s, "fmi3SetTime", "time must be finite, got %g", time);
    s->m.time = time;
    return fmi3OK;
}

static int wrong_size(Instance *s, const char *function, const char *what, size_t n, size_t expected) {
    if (n == expected) return 0;
    fail(s, function, "%s is %u, the model has %u", what, (unsigned int)n, (unsigned int)expected);
    return 1;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    Instance *s = (Instance *)instance;
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed_for(s, "fmi3SetContinuousStates", MODEL_EXCHANGE, MODE_CONTINUOUS_TIME)) return fmi3Error;
    if (null_argument(s, "fmi3SetContinuousStates", "continuousStates", continuousStates) ||
        wrong_size(s, "fmi3SetContinuousStates", "nContinuousStates", nContinuousStates, N_STATES))
        return fmi3Error;
    return model_result(s, "fmi3SetContinuousStates", model_set_states(&s->m, continuousStates, msg), msg);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    Instance *s = (Instance *)instance;
    char msg[MODEL_MESSAGE_SIZE];
    if (!allowed_for(s, "fmi3GetContinuousStateDerivatives", MODEL_EXCHANGE, ME_READABLE)) return fmi3Error;
    if (null_argument(s, "fmi3GetContinuousStateDerivatives", "derivatives", derivatives) ||
        wrong_size(s, "fmi3GetContinuousStateDerivatives", "nContinuousStates", nContinuousStates, N_STATES))
        return fmi3Error;
    return model_result(s, "fmi3GetContinuousStateDerivatives", model_derivatives(&s->m, derivatives, msg), msg);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    Instance *s = (Instance *)instance;
    (void)eventIndicators;
    if (!allowed_for(s, "fmi3GetEventIndicators", MODEL_EXCHANGE, ME_READABLE)) return fmi3Error;
    return wrong_size(s, "fmi3GetEventIndicators", "nEventIndicators", nEventIndicators, 0) ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    Instance *s = (Instance *)instance;
    if (!allowed_for(s, "fmi3GetContinuousStates", MODEL_EXCHANGE, ME_READABLE)) return fmi3Error;
    if (null_argument(s, "fmi3GetContinuousStates", "continuousStates", continuousStates) ||
        wrong_size(s, "fmi3GetContinuousStates", "nContinuousStates", nContinuousStates, N_STATES))
        return fmi3Error;
    model_get_states(&s->m, continuousStates);
    return fmi3OK;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    Instance *s = (Instance *)instance;
    size_t i;
    if (!allowed_for(s, "fmi3GetNominalsOfContinuousStates", MODEL_EXCHANGE, MODE_INSTANTIATED | ME_READABLE))
        return fmi3Error;
    if (null_argument(s, "fmi3GetNominalsOfContinuousStates", "nominals", nominals) ||
        wrong_size(s, "fmi3GetNominalsOfContinuousStates", "nContinuousStates", nContinuousStates, N_STATES))
        return fmi3Error;
    for (i = 0; i < nContinuousStates; i++) nominals[i] = 1.0; /* rad and rad/s are of order one */
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    Instance *s = (Instance *)instance;
    if (!allowed_for(s, "fmi3GetNumberOfEventIndicators", MODEL_EXCHANGE, ANY_MODE)) return fmi3Error;
    if (null_argument(s, "fmi3GetNumberOfEventIndicators", "nEventIndicators", nEventIndicators)) return fmi3Error;
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    Instance *s = (Instance *)instance;
    if (!allowed_for(s, "fmi3GetNumberOfContinuousStates", MODEL_EXCHANGE, ANY_MODE)) return fmi3Error;
    if (null_argument(s, "fmi3GetNumberOfContinuousStates", "nContinuousStates", nContinuousStates))
        return fmi3Error;
    *nContinuousStates = N_STATES;
    return fmi3OK;
}

/* ----------------------------------------------------------------- Co-Simulation */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    Instance *s = (Instance *)instance;
    if (!allowed_for(s, "fmi3EnterStepMode", CO_SIMULATION, ANY_MODE)) return fmi3Error;
    return fail(s, "fmi3EnterStepMode", "not used: the FMU has no event mode in Co-Simulation");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    Instance *s = (Instance *)instance;
    char msg[MODEL_MESSAGE_SIZE];
    const double t0 = currentCommunicationPoint, h = communicationStepSize;
    fmi3Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed_for(s, "fmi3DoStep", CO_SIMULATION, MODE_STEP)) return fmi3Error;
    if (null_argument(s, "fmi3DoStep", "eventHandlingNeeded", eventHandlingNeeded) ||
        null_argument(s, "fmi3DoStep", "terminateSimulation", terminateSimulation) ||
        null_argument(s, "fmi3DoStep", "earlyReturn", earlyReturn) ||
        null_argument(s, "fmi3DoStep", "lastSuccessfulTime", lastSuccessfulTime))
        return fmi3Error;
    if (!isfinite(t0) || !isfinite(h) || h < 0.0)
        return fail(s, "fmi3DoStep", "needs a finite communication point and step size >= 0, got %g and %g", t0, h);
    /* Masters may count time in other units; allow rounding only. */
    if (fabs(t0 - s->m.time) > 1e-9 * (1.0 + fabs(s->m.time)))
        return fail(s, "fmi3DoStep", "currentCommunicationPoint %.17g is not the FMU time %.17g", t0, s->m.time);
    status = model_result(s, "fmi3DoStep", model_do_step(&s->m, t0, h, msg), msg);
    if (status == fmi3Discard) s->mode = MODE_STEP_FAILED;
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = s->m.time;
    return status;
}
