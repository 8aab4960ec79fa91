/* An FMU instance whatever the FMI version: the calling sequence (modes), argument checks, logging and FMU
 * states, over the model interface of model.h. fmi2Functions.c and fmi3Functions.c map the standard's
 * functions onto these; nothing here knows a version's types, nothing there repeats these rules.
 *
 * Every function taking `function` (the FMI function's name, for the messages) returns MODEL_OK,
 * MODEL_WARNING (instance_terminate only: logged, the instance terminated all the same), MODEL_DISCARD (a numerical failure of the model: logged, the mode is left as it is, except that a failed
 * Co-Simulation step enters the step-failed state) or MODEL_ERROR (logged as one line, the instance enters
 * the error state, from which a reset, setting an FMU state or freeing it recovers).
 */
#ifndef INSTANCE_H
#define INSTANCE_H

#include <stddef.h>

#include "model.h"

typedef enum {
    MODE_INSTANTIATED = 1 << 0,
    MODE_INITIALIZATION = 1 << 1,
    MODE_EVENT = 1 << 2,
    MODE_CONTINUOUS_TIME = 1 << 3,
    MODE_STEP = 1 << 4,
    MODE_TERMINATED = 1 << 5,
    MODE_ERROR = 1 << 6,
    MODE_STEP_FAILED = 1 << 7 /* Co-Simulation: the last step returned Discard */
} Mode;

#define ANY_MODE 0xFF
#define BEFORE_STARTED (MODE_INSTANTIATED | MODE_INITIALIZATION)
#define RUNNING (MODE_EVENT | MODE_CONTINUOUS_TIME | MODE_STEP)
/* Reading is also accepted in the instantiated state (start values), a leniency beyond FMI 2.0. */
#define READABLE (MODE_INSTANTIATED | MODE_INITIALIZATION | RUNNING | MODE_STEP_FAILED | MODE_TERMINATED | MODE_ERROR)
#define SETTABLE (MODE_INSTANTIATED | MODE_INITIALIZATION | RUNNING)
#define ME_READABLE (MODE_INITIALIZATION | MODE_EVENT | MODE_CONTINUOUS_TIME | MODE_TERMINATED | MODE_ERROR)

typedef enum { MODEL_EXCHANGE = 1, CO_SIMULATION = 2 } Interface;

struct Instance;

/* What a version's plumbing gives an instance to reach its host: `emit` passes one message to `logger`
   (the host's callback, stored as a generic function pointer and cast back by `emit`). */
typedef void (*AnyFunction)(void);
typedef struct {
    void (*emit)(const struct Instance *s, ModelStatus status, const char *category, char *text);
    AnyFunction logger;
    void *environment;
    unsigned int snapshot_magic; /* tags this version's FMU states */
    const char *state_argument;  /* the version's spelling of the FMU state argument, for the messages */
} Host;

typedef struct Instance {
    ModelData m;
    Mode mode;
    Interface type;
    char *name;
    Host host;
    int log_error, log_info;
} Instance;

#define instance_new INTERNAL_NAME(instance_new)
#define instance_free INTERNAL_NAME(instance_free)
#define instance_fail INTERNAL_NAME(instance_fail)
#define instance_log_info INTERNAL_NAME(instance_log_info)
#define instance_result INTERNAL_NAME(instance_result)
#define instance_allowed INTERNAL_NAME(instance_allowed)
#define instance_allowed_for INTERNAL_NAME(instance_allowed_for)
#define instance_null_argument INTERNAL_NAME(instance_null_argument)
#define instance_set_debug_logging INTERNAL_NAME(instance_set_debug_logging)
#define instance_setup INTERNAL_NAME(instance_setup)
#define instance_enter_initialization INTERNAL_NAME(instance_enter_initialization)
#define instance_exit_initialization INTERNAL_NAME(instance_exit_initialization)
#define instance_terminate INTERNAL_NAME(instance_terminate)
#define instance_reset INTERNAL_NAME(instance_reset)
#define instance_not_provided INTERNAL_NAME(instance_not_provided)
#define instance_enter_event_mode INTERNAL_NAME(instance_enter_event_mode)
#define instance_enter_continuous_time_mode INTERNAL_NAME(instance_enter_continuous_time_mode)
#define instance_completed_integrator_step INTERNAL_NAME(instance_completed_integrator_step)
#define instance_set_time INTERNAL_NAME(instance_set_time)
#define instance_set_states INTERNAL_NAME(instance_set_states)
#define instance_get_derivatives INTERNAL_NAME(instance_get_derivatives)
#define instance_get_event_indicators INTERNAL_NAME(instance_get_event_indicators)
#define instance_get_states INTERNAL_NAME(instance_get_states)
#define instance_get_nominals INTERNAL_NAME(instance_get_nominals)
#define instance_do_step INTERNAL_NAME(instance_do_step)
#define instance_get_state INTERNAL_NAME(instance_get_state)
#define instance_set_state INTERNAL_NAME(instance_set_state)
#define instance_free_state INTERNAL_NAME(instance_free_state)
#define instance_state_size INTERNAL_NAME(instance_state_size)
#define instance_serialize_state INTERNAL_NAME(instance_serialize_state)
#define instance_deserialize_state INTERNAL_NAME(instance_deserialize_state)

#ifdef __cplusplus
extern "C" {
#endif

/* A new instance with its model instantiated and at its start values; NULL with the reason in msg
   (MODEL_MESSAGE_SIZE bytes). The name must not be empty. */
Instance *instance_new(Interface type, const char *name, const char *resource_location, int logging_on,
                       const Host *host, char *msg);
void instance_free(Instance *s);

/* Messages and checks. instance_allowed and instance_allowed_for are false (and have failed the instance)
   where the call is not allowed in the instance's mode or for its interface; instance_null_argument is true
   (and has failed it) where `pointer` is NULL. A NULL instance is never allowed and nothing is logged. */
ModelStatus instance_fail(Instance *s, const char *function, const char *format, ...);
void instance_log_info(const Instance *s, const char *format, ...);
ModelStatus instance_result(Instance *s, const char *function, ModelStatus status, const char *msg);
int instance_allowed(Instance *s, const char *function, int modes);
int instance_allowed_for(Instance *s, const char *function, Interface type, int modes);
int instance_null_argument(Instance *s, const char *function, const char *argument, const void *pointer);

/* The calling sequence. */
ModelStatus instance_set_debug_logging(Instance *s, const char *function, int logging_on, size_t n,
                                       const char *const categories[]);
ModelStatus instance_setup(Instance *s, const char *function, double start_time, int stop_time_defined,
                           double stop_time);
ModelStatus instance_enter_initialization(Instance *s, const char *function);
ModelStatus instance_exit_initialization(Instance *s, const char *function);
ModelStatus instance_terminate(Instance *s, const char *function);
ModelStatus instance_reset(Instance *s, const char *function);
ModelStatus instance_not_provided(Instance *s, const char *function, const char *why);

/* Model Exchange. `array` and `count` name the FMI function's arguments in the messages. */
ModelStatus instance_enter_event_mode(Instance *s, const char *function);
ModelStatus instance_enter_continuous_time_mode(Instance *s, const char *function);
ModelStatus instance_completed_integrator_step(Instance *s, const char *function, const void *enter_event_mode,
                                               const void *terminate_simulation);
ModelStatus instance_set_time(Instance *s, const char *function, double time);
ModelStatus instance_set_states(Instance *s, const char *function, const double x[], const char *array, size_t n,
                                const char *count);
ModelStatus instance_get_derivatives(Instance *s, const char *function, double dx[], const char *array, size_t n,
                                     const char *count);
ModelStatus instance_get_event_indicators(Instance *s, const char *function, size_t n, const char *count);
ModelStatus instance_get_states(Instance *s, const char *function, double x[], const char *array, size_t n,
                                const char *count);
ModelStatus instance_get_nominals(Instance *s, const char *function, double nominals[], const char *array,
                                  size_t n, const char *count);

/* Co-Simulation: one step from t0 (the FMU's time, up to rounding) by h >= 0. */
ModelStatus instance_do_step(Instance *s, const char *function, double t0, double h);

/* FMU states: copies of the model data and the mode, tagged with the model's GUID and the version's magic;
   a state from elsewhere, or a serialized one whose content does not hold, is refused. Without
   FMU_STATE_SUPPORTED every call fails, saying so. */
ModelStatus instance_get_state(Instance *s, const char *function, void **state);
ModelStatus instance_set_state(Instance *s, const char *function, const void *state);
ModelStatus instance_free_state(Instance *s, const char *function, void **state);
ModelStatus instance_state_size(Instance *s, const char *function, const void *state, size_t *size);
ModelStatus instance_serialize_state(Instance *s, const char *function, const void *state, void *bytes,
                                     size_t size);
ModelStatus instance_deserialize_state(Instance *s, const char *function, const void *bytes, size_t size,
                                       void **state);

#ifdef __cplusplus
}
#endif

#endif
