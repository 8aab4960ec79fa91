/* FMI 3.0: the standard's functions over the version-neutral instance of instance.h (the calling sequence,
 * checks, logging, FMU states) and the model interface of model.h, for Model Exchange and Co-Simulation
 * (no event mode in Co-Simulation, no clocks, no scheduled execution).
 *
 * Arrays: an FMI 3.0 variable with value reference vr holds model_value_count(vr) values, the model's
 * scalars vr, vr + 1, ...; value reference 0 is the independent variable, time. Any call that fails
 * returns fmi3Error, logs one line and puts the instance into the error state, from which fmi3Reset,
 * fmi3SetFMUState or fmi3FreeInstance recover. A numerical failure of the model returns fmi3Discard:
 * in Co-Simulation the step is not taken (the values stay those at lastSuccessfulTime) and fmi3Terminate
 * is allowed; in Model Exchange the integrator may retry with a smaller step or terminate.
 */
#include <stdio.h>
#include <string.h>

#include "fmi3Functions.h"
#include "instance.h"

#define SNAPSHOT_MAGIC 0x33494d46u /* "FMI3" */
#define TIME_VR 0u

static fmi3Status to_fmi3(ModelStatus result) {
    return result == MODEL_OK ? fmi3OK : result == MODEL_WARNING ? fmi3Warning
                                      : result == MODEL_DISCARD ? fmi3Discard : fmi3Error;
}

static void emit(const Instance *s, ModelStatus level, const char *category, char *text) {
    ((fmi3LogMessageCallback)s->host.logger)(s->host.environment, to_fmi3(level), category, text);
}

/* ----------------------------------------------------------------- inquiry, logging, instances */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    return to_fmi3(instance_set_debug_logging((Instance *)instance, "fmi3SetDebugLogging", loggingOn ? 1 : 0,
                                              nCategories, categories));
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
    Host host;
    Instance *s;
    char msg[MODEL_MESSAGE_SIZE];
    if (!instanceName || !*instanceName) {
        instantiate_error(logger, environment, function, "empty instance name");
        return NULL;
    }
    if (!instantiationToken || strcmp(instantiationToken, MODEL_GUID) != 0) {
        instantiate_error(logger, environment, function,
                          "the instantiation token does not match this binary (expected " MODEL_GUID ")");
        return NULL;
    }
    host.emit = emit;
    host.logger = (AnyFunction)logger;
    host.environment = environment;
    host.snapshot_magic = SNAPSHOT_MAGIC;
    host.state_argument = "FMUState";
    /* The FMI 3.0 edition serves models without resources (resourcePath is a path, not a URI). */
    s = instance_new(type, instanceName, NULL, loggingOn ? 1 : 0, &host, msg);
    if (!s) instantiate_error(logger, environment, function, msg);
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

void fmi3FreeInstance(fmi3Instance instance) { instance_free((Instance *)instance); }

/* ----------------------------------------------------------------- initialization, termination */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    Instance *s = (Instance *)instance;
    (void)toleranceDefined; /* fixed-step integration: no tolerance to adapt */
    (void)tolerance;
    if (instance_setup(s, "fmi3EnterInitializationMode", startTime, stopTimeDefined ? 1 : 0, stopTime) != MODEL_OK)
        return fmi3Error;
    return to_fmi3(instance_enter_initialization(s, "fmi3EnterInitializationMode"));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    return to_fmi3(instance_exit_initialization((Instance *)instance, "fmi3ExitInitializationMode"));
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    return to_fmi3(instance_enter_event_mode((Instance *)instance, "fmi3EnterEventMode"));
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    return to_fmi3(instance_terminate((Instance *)instance, "fmi3Terminate"));
}

fmi3Status fmi3Reset(fmi3Instance instance) { return to_fmi3(instance_reset((Instance *)instance, "fmi3Reset")); }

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

    if (nvr > 0 && (instance_null_argument(s, function, "valueReferences", vr) ||
                    instance_null_argument(s, function, "values", values)))
        return fmi3Error;
    for (i = 0; i < nvr; i++) {
        const size_t count = vr[i] == TIME_VR && type == REAL ? 1 : model_value_count(vr[i]);
        if (count == 0) return to_fmi3(instance_fail(s, function, "value reference %u is not a variable", vr[i]));
        total += count;
    }
    if (total != nValues)
        return to_fmi3(instance_fail(s, function, "the variables hold %u values, nValues is %u",
                                     (unsigned int)total, (unsigned int)nValues));
    for (i = 0; i < nvr; i++) {
        size_t count, k, n;
        if (vr[i] == TIME_VR && type == REAL) {
            if (set) return to_fmi3(instance_fail(s, function, "time cannot be set (it is the independent variable)"));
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
            if (status != MODEL_OK) return to_fmi3(instance_result(s, function, status, msg));
            done += n;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    Instance *s = (Instance *)instance;
    if (!instance_allowed(s, "fmi3GetFloat64", READABLE)) return fmi3Error;
    return transfer(s, "fmi3GetFloat64", REAL, 0, valueReferences, nValueReferences, values, nValues);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    Instance *s = (Instance *)instance;
    if (!instance_allowed(s, "fmi3SetFloat64", SETTABLE)) return fmi3Error;
    return transfer(s, "fmi3SetFloat64", REAL, 1, valueReferences, nValueReferences, (void *)values, nValues);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues) {
    Instance *s = (Instance *)instance;
    if (!instance_allowed(s, "fmi3GetInt32", READABLE)) return fmi3Error;
    return transfer(s, "fmi3GetInt32", INTEGER, 0, valueReferences, nValueReferences, values, nValues);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues) {
    Instance *s = (Instance *)instance;
    if (!instance_allowed(s, "fmi3SetInt32", SETTABLE & ~MODE_CONTINUOUS_TIME)) return fmi3Error;
    return transfer(s, "fmi3SetInt32", INTEGER, 1, valueReferences, nValueReferences, (void *)values, nValues);
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues) {
    Instance *s = (Instance *)instance;
    if (!instance_allowed(s, "fmi3GetBoolean", READABLE)) return fmi3Error;
    return transfer(s, "fmi3GetBoolean", BOOLEAN, 0, valueReferences, nValueReferences, values, nValues);
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues) {
    Instance *s = (Instance *)instance;
    if (!instance_allowed(s, "fmi3SetBoolean", SETTABLE & ~MODE_CONTINUOUS_TIME)) return fmi3Error;
    return transfer(s, "fmi3SetBoolean", BOOLEAN, 1, valueReferences, nValueReferences, (void *)values, nValues);
}

/* The model has no variables of the other types: any value reference is wrong, none is fine. */
static fmi3Status no_such_type(Instance *s, const char *function, const char *type, int modes,
                               const fmi3ValueReference vr[], size_t nvr) {
    if (!instance_allowed(s, function, modes)) return fmi3Error;
    if (nvr > 0 && instance_null_argument(s, function, "valueReferences", vr)) return fmi3Error;
    if (nvr > 0) return to_fmi3(instance_fail(s, function, "value reference %u is not a %s variable", vr[0], type));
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
    return to_fmi3(instance_not_provided((Instance *)instance, function, why));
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

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    return to_fmi3(instance_get_state((Instance *)instance, "fmi3GetFMUState", FMUState));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    return to_fmi3(instance_set_state((Instance *)instance, "fmi3SetFMUState", FMUState));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    return to_fmi3(instance_free_state((Instance *)instance, "fmi3FreeFMUState", FMUState));
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    return to_fmi3(instance_state_size((Instance *)instance, "fmi3SerializedFMUStateSize", FMUState, size));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    return to_fmi3(
        instance_serialize_state((Instance *)instance, "fmi3SerializeFMUState", FMUState, serializedState, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    return to_fmi3(
        instance_deserialize_state((Instance *)instance, "fmi3DeserializeFMUState", serializedState, size, FMUState));
}

/* ----------------------------------------------------------------- Model Exchange */

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    Instance *s = (Instance *)instance;
    if (!instance_allowed_for(s, "fmi3EvaluateDiscreteStates", MODEL_EXCHANGE, MODE_EVENT | MODE_CONTINUOUS_TIME))
        return fmi3Error;
    return fmi3OK; /* no discrete states */
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    Instance *s = (Instance *)instance;
    if (!instance_allowed_for(s, "fmi3UpdateDiscreteStates", MODEL_EXCHANGE, MODE_EVENT)) return fmi3Error;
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
    return to_fmi3(instance_enter_continuous_time_mode((Instance *)instance, "fmi3EnterContinuousTimeMode"));
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    if (instance_completed_integrator_step((Instance *)instance, "fmi3CompletedIntegratorStep", enterEventMode,
                                           terminateSimulation) != MODEL_OK)
        return fmi3Error;
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    return to_fmi3(instance_set_time((Instance *)instance, "fmi3SetTime", time));
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    return to_fmi3(instance_set_states((Instance *)instance, "fmi3SetContinuousStates", continuousStates,
                                       "continuousStates", nContinuousStates, "nContinuousStates"));
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    return to_fmi3(instance_get_derivatives((Instance *)instance, "fmi3GetContinuousStateDerivatives", derivatives,
                                            "derivatives", nContinuousStates, "nContinuousStates"));
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    (void)eventIndicators;
    return to_fmi3(instance_get_event_indicators((Instance *)instance, "fmi3GetEventIndicators", nEventIndicators,
                                                 "nEventIndicators"));
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    return to_fmi3(instance_get_states((Instance *)instance, "fmi3GetContinuousStates", continuousStates,
                                       "continuousStates", nContinuousStates, "nContinuousStates"));
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    return to_fmi3(instance_get_nominals((Instance *)instance, "fmi3GetNominalsOfContinuousStates", nominals,
                                         "nominals", nContinuousStates, "nContinuousStates"));
}

/* How many event indicators and states there are: the pointer's target, for Model Exchange instances. */
static fmi3Status count(Instance *s, const char *function, const char *argument, size_t *target, size_t n) {
    if (!instance_allowed_for(s, function, MODEL_EXCHANGE, ANY_MODE)) return fmi3Error;
    if (instance_null_argument(s, function, argument, target)) return fmi3Error;
    *target = n;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    return count((Instance *)instance, "fmi3GetNumberOfEventIndicators", "nEventIndicators", nEventIndicators, 0);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    return count((Instance *)instance, "fmi3GetNumberOfContinuousStates", "nContinuousStates", nContinuousStates,
                 N_STATES);
}

/* ----------------------------------------------------------------- Co-Simulation */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    Instance *s = (Instance *)instance;
    if (!instance_allowed_for(s, "fmi3EnterStepMode", CO_SIMULATION, ANY_MODE)) return fmi3Error;
    return to_fmi3(instance_fail(s, "fmi3EnterStepMode", "not used: the FMU has no event mode in Co-Simulation"));
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    Instance *s = (Instance *)instance;
    fmi3Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!instance_allowed_for(s, "fmi3DoStep", CO_SIMULATION, MODE_STEP)) return fmi3Error;
    if (instance_null_argument(s, "fmi3DoStep", "eventHandlingNeeded", eventHandlingNeeded) ||
        instance_null_argument(s, "fmi3DoStep", "terminateSimulation", terminateSimulation) ||
        instance_null_argument(s, "fmi3DoStep", "earlyReturn", earlyReturn) ||
        instance_null_argument(s, "fmi3DoStep", "lastSuccessfulTime", lastSuccessfulTime))
        return fmi3Error;
    status = to_fmi3(instance_do_step(s, "fmi3DoStep", currentCommunicationPoint, communicationStepSize));
    if (status == fmi3Error) return fmi3Error;
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = s->m.time;
    return status;
}
