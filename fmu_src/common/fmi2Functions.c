/* FMI 2.0: the standard's functions over the version-neutral instance of instance.h (the calling sequence,
 * checks, logging, FMU states) and the model interface of model.h. The model itself is in its model.c;
 * nothing here knows about robots.
 *
 * Every instance owns all its data (no globals). Any call that fails returns fmi2Error, logs one line
 * and puts the instance into the error state, from which fmi2Reset, fmi2SetFMUstate or
 * fmi2FreeInstance recover. A numerical failure of the model (a state or derivative no longer finite)
 * returns fmi2Discard instead: in Co-Simulation the step failed (fmi2Terminate, fmi2GetRealStatus and
 * the getters still work, the values are those at the last successful time); in Model Exchange the
 * integrator may retry with a smaller step or terminate.
 */
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "instance.h"

#define SNAPSHOT_MAGIC 0x32494d46u /* "FMI2" */

static fmi2Status to_fmi2(ModelStatus result) {
    return result == MODEL_OK ? fmi2OK : result == MODEL_WARNING ? fmi2Warning
                                      : result == MODEL_DISCARD ? fmi2Discard : fmi2Error;
}

static fmi2Status fail(Instance *s, const char *function, const char *text) {
    return to_fmi2(instance_fail(s, function, "%s", text));
}

/* FMI 2.0 loggers treat the message as a printf format: keep '%' out of texts that echo caller input. */
static void send(fmi2CallbackLogger logger, fmi2ComponentEnvironment environment, const char *name,
                 fmi2Status level, const char *category, char *text) {
    char *p;
    for (p = text; *p; p++) {
        if (*p == '%') *p = '?';
    }
    logger(environment, name, level, category, text);
}

static void emit(const Instance *s, ModelStatus level, const char *category, char *text) {
    send((fmi2CallbackLogger)s->host.logger, s->host.environment, s->name, to_fmi2(level), category, text);
}

/* ----------------------------------------------------------------- inquiry, logging, instances */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    return to_fmi2(instance_set_debug_logging((Instance *)c, "fmi2SetDebugLogging", loggingOn != fmi2False,
                                             nCategories, categories));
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
    Host host;
    Instance *s;
    char msg[MODEL_MESSAGE_SIZE];
    (void)visible; /* no user interface */

    if (!functions) return NULL; /* FMI 2.0 requires the callbacks; without them not even a message is possible */
    if (!*name) {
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
    host.emit = emit;
    host.logger = (AnyFunction)logger;
    host.environment = environment;
    host.snapshot_magic = SNAPSHOT_MAGIC;
    host.state_argument = "FMUstate";
    s = instance_new(fmuType == fmi2ModelExchange ? MODEL_EXCHANGE : CO_SIMULATION, name, fmuResourceLocation,
                     loggingOn != fmi2False, &host, msg);
    if (!s) instantiate_error(logger, environment, name, msg);
    return s;
}

void fmi2FreeInstance(fmi2Component c) { instance_free((Instance *)c); }

/* ----------------------------------------------------------------- initialization, termination */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined; /* fixed-step integration: no tolerance to adapt */
    (void)tolerance;
    return to_fmi2(instance_setup((Instance *)c, "fmi2SetupExperiment", startTime, stopTimeDefined != fmi2False,
                                 stopTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return to_fmi2(instance_enter_initialization((Instance *)c, "fmi2EnterInitializationMode"));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return to_fmi2(instance_exit_initialization((Instance *)c, "fmi2ExitInitializationMode"));
}

fmi2Status fmi2Terminate(fmi2Component c) { return to_fmi2(instance_terminate((Instance *)c, "fmi2Terminate")); }

fmi2Status fmi2Reset(fmi2Component c) { return to_fmi2(instance_reset((Instance *)c, "fmi2Reset")); }

/* ----------------------------------------------------------------- getting and setting values */

/* The call is allowed in the instance's mode and its arrays are there. */
static int ready(Instance *s, const char *function, int modes, const fmi2ValueReference vr[], size_t nvr,
                 const void *value) {
    if (!instance_allowed(s, function, modes)) return 0;
    return nvr == 0 || !(instance_null_argument(s, function, "vr", vr) ||
                         instance_null_argument(s, function, "value", value));
}

static int parameters_settable(const Instance *s) { return (s->mode & BEFORE_STARTED) != 0; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!ready(s, "fmi2GetReal", READABLE, vr, nvr, value)) return fmi2Error;
    return to_fmi2(instance_result(s, "fmi2GetReal", model_get_real(&s->m, vr, nvr, value, msg), msg));
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!ready(s, "fmi2GetInteger", READABLE, vr, nvr, value)) return fmi2Error;
    return to_fmi2(instance_result(s, "fmi2GetInteger", model_get_integer(&s->m, vr, nvr, value, msg), msg));
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!ready(s, "fmi2GetBoolean", READABLE, vr, nvr, value)) return fmi2Error;
    return to_fmi2(instance_result(s, "fmi2GetBoolean", model_get_boolean(&s->m, vr, nvr, value, msg), msg));
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!ready(s, "fmi2GetString", READABLE, vr, nvr, value)) return fmi2Error;
    return to_fmi2(instance_result(s, "fmi2GetString", model_get_string(&s->m, vr, nvr, value, msg), msg));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!ready(s, "fmi2SetReal", SETTABLE, vr, nvr, value)) return fmi2Error;
    return to_fmi2(instance_result(s, "fmi2SetReal",
                                  model_set_real(&s->m, vr, nvr, value, parameters_settable(s), msg), msg));
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!ready(s, "fmi2SetInteger", SETTABLE & ~MODE_CONTINUOUS_TIME, vr, nvr, value)) return fmi2Error;
    return to_fmi2(instance_result(s, "fmi2SetInteger",
                                  model_set_integer(&s->m, vr, nvr, value, parameters_settable(s), msg), msg));
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!ready(s, "fmi2SetBoolean", SETTABLE & ~MODE_CONTINUOUS_TIME, vr, nvr, value)) return fmi2Error;
    return to_fmi2(instance_result(s, "fmi2SetBoolean",
                                  model_set_boolean(&s->m, vr, nvr, value, parameters_settable(s), msg), msg));
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    Instance *s = (Instance *)c;
    char msg[MODEL_MESSAGE_SIZE];
    if (!ready(s, "fmi2SetString", SETTABLE & ~MODE_CONTINUOUS_TIME, vr, nvr, value)) return fmi2Error;
    return to_fmi2(instance_result(s, "fmi2SetString",
                                  model_set_string(&s->m, vr, nvr, value, parameters_settable(s), msg), msg));
}

/* ----------------------------------------------------------------- FMU states */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    return to_fmi2(instance_get_state((Instance *)c, "fmi2GetFMUstate", FMUstate));
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    return to_fmi2(instance_set_state((Instance *)c, "fmi2SetFMUstate", FMUstate));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    return to_fmi2(instance_free_state((Instance *)c, "fmi2FreeFMUstate", FMUstate));
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    return to_fmi2(instance_state_size((Instance *)c, "fmi2SerializedFMUstateSize", FMUstate, size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    return to_fmi2(instance_serialize_state((Instance *)c, "fmi2SerializeFMUstate", FMUstate, serializedState, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    return to_fmi2(
        instance_deserialize_state((Instance *)c, "fmi2DeSerializeFMUstate", serializedState, size, FMUstate));
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return to_fmi2(instance_not_provided((Instance *)c, "fmi2GetDirectionalDerivative",
                                        "providesDirectionalDerivative=false"));
}

/* ----------------------------------------------------------------- Model Exchange */

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    return to_fmi2(instance_enter_event_mode((Instance *)c, "fmi2EnterEventMode"));
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    Instance *s = (Instance *)c;
    if (!instance_allowed_for(s, "fmi2NewDiscreteStates", MODEL_EXCHANGE, MODE_EVENT)) return fmi2Error;
    if (instance_null_argument(s, "fmi2NewDiscreteStates", "eventInfo", eventInfo)) return fmi2Error;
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
    return to_fmi2(instance_enter_continuous_time_mode((Instance *)c, "fmi2EnterContinuousTimeMode"));
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    if (instance_completed_integrator_step((Instance *)c, "fmi2CompletedIntegratorStep", enterEventMode,
                                           terminateSimulation) != MODEL_OK)
        return fmi2Error;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    return to_fmi2(instance_set_time((Instance *)c, "fmi2SetTime", time));
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    return to_fmi2(instance_set_states((Instance *)c, "fmi2SetContinuousStates", x, "x", nx, "nx"));
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    return to_fmi2(
        instance_get_derivatives((Instance *)c, "fmi2GetDerivatives", derivatives, "derivatives", nx, "nx"));
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators;
    return to_fmi2(instance_get_event_indicators((Instance *)c, "fmi2GetEventIndicators", ni, "ni"));
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    return to_fmi2(instance_get_states((Instance *)c, "fmi2GetContinuousStates", x, "x", nx, "nx"));
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    return to_fmi2(
        instance_get_nominals((Instance *)c, "fmi2GetNominalsOfContinuousStates", x_nominal, "x_nominal", nx, "nx"));
}

/* ----------------------------------------------------------------- Co-Simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    Instance *s = (Instance *)c;
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    if (!instance_allowed_for(s, "fmi2SetRealInputDerivatives", CO_SIMULATION, ANY_MODE)) return fmi2Error;
    return fail(s, "fmi2SetRealInputDerivatives", "not supported (canInterpolateInputs=false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    Instance *s = (Instance *)c;
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    if (!instance_allowed_for(s, "fmi2GetRealOutputDerivatives", CO_SIMULATION, ANY_MODE)) return fmi2Error;
    return fail(s, "fmi2GetRealOutputDerivatives", "not supported (maxOutputDerivativeOrder=0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    return to_fmi2(instance_do_step((Instance *)c, "fmi2DoStep", currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    Instance *s = (Instance *)c;
    if (!instance_allowed_for(s, "fmi2CancelStep", CO_SIMULATION, ANY_MODE)) return fmi2Error;
    return fail(s, "fmi2CancelStep", "steps are never asynchronous, so there is nothing to cancel");
}

/* The status inquiries: after a step, a failed step or the end. */
#define INQUIRABLE (MODE_STEP | MODE_STEP_FAILED | MODE_TERMINATED)

static int inquiry(Instance *s, const char *function, int modes, const void *value) {
    return instance_allowed_for(s, function, CO_SIMULATION, modes) &&
           !instance_null_argument(s, function, "value", value);
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Status *value) {
    (void)kind;
    if (!inquiry((Instance *)c, "fmi2GetStatus", INQUIRABLE, value)) return fmi2Error;
    return fmi2Discard; /* only meaningful after fmi2Pending, which this FMU never returns */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *value) {
    Instance *s = (Instance *)c;
    if (!inquiry(s, "fmi2GetRealStatus", INQUIRABLE | MODE_ERROR, value)) return fmi2Error;
    if (kind != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = s->m.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Integer *value) {
    (void)kind;
    return inquiry((Instance *)c, "fmi2GetIntegerStatus", INQUIRABLE, value) ? fmi2Discard : fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Boolean *value) {
    if (!inquiry((Instance *)c, "fmi2GetBooleanStatus", INQUIRABLE, value)) return fmi2Error;
    if (kind != fmi2Terminated) return fmi2Discard;
    *value = fmi2False; /* the FMU never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind kind, fmi2String *value) {
    (void)kind;
    return inquiry((Instance *)c, "fmi2GetStringStatus", INQUIRABLE, value) ? fmi2Discard : fmi2Error;
}
