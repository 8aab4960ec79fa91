/* The interface between the FMI plumbing (instance.c, under fmi2Functions.c and fmi3Functions.c) and a model
 * (model.c).
 *
 * Nothing on this side knows about the FMI calling sequence, and the plumbing knows nothing of the model
 * but this interface. Each model provides config.h: the generated variables.h (MODEL_IDENTIFIER,
 * MODEL_GUID, the table sizes) and its ModelData struct, which must hold the model time as
 * `double time`, and says what the model supports:
 *   MODEL_EXCHANGE_SUPPORTED  1: Model Exchange too, with N_STATES continuous states; 0: Co-Simulation only
 *   FMU_STATE_SUPPORTED       1: FMU states, each a copy of the ModelData (which then owns no heap memory)
 * Every function that can fail returns MODEL_ERROR and writes a one-line reason into `msg`
 * (MODEL_MESSAGE_SIZE bytes); MODEL_DISCARD means a numerical failure (a state or derivative that is no
 * longer finite) after which the model data are unchanged; MODEL_WARNING (from model_terminate only) means
 * the call did its job but for a part the message explains, and the model may go on.
 *
 * An instance's model data start zeroed; model_instantiate runs once on them, model_set_start_values at
 * instantiation and at every reset, model_free once at the end.
 */
#ifndef MODEL_H
#define MODEL_H

#include <stddef.h>

#include "internal_names.h"

#define MODEL_MESSAGE_SIZE 512

typedef enum { MODEL_OK = 0, MODEL_ERROR = 1, MODEL_DISCARD = 2, MODEL_WARNING = 3 } ModelStatus;

typedef enum {
    KIND_UNUSED = 0, /* no variable has this value reference */
    KIND_PARAMETER,  /* settable before the end of initialization */
    KIND_INPUT,      /* settable at any time the FMI state machine allows */
    KIND_OUTPUT,     /* read only */
    KIND_LOCAL       /* read only */
} VariableKind;

/* The variable tables, generated from the same source as modelDescription.xml (variables.c). */
typedef struct {
    const char *name;
    VariableKind kind;
    int has_start;
    double start, min, max;
} RealVariable;

typedef struct {
    const char *name;
    VariableKind kind;
    int start, min, max;
} IntegerVariable;

typedef struct {
    const char *name;
    VariableKind kind;
    int start;
} BooleanVariable;

typedef struct {
    const char *name;
    VariableKind kind;
    const char *start;
} StringVariable;

#include "config.h"

#define REAL_VARIABLES INTERNAL_NAME(REAL_VARIABLES)
#define INTEGER_VARIABLES INTERNAL_NAME(INTEGER_VARIABLES)
#define BOOLEAN_VARIABLES INTERNAL_NAME(BOOLEAN_VARIABLES)
#define STRING_VARIABLES INTERNAL_NAME(STRING_VARIABLES)
#define model_value_count INTERNAL_NAME(model_value_count)
#define model_instantiate INTERNAL_NAME(model_instantiate)
#define model_set_start_values INTERNAL_NAME(model_set_start_values)
#define model_enter_initialization INTERNAL_NAME(model_enter_initialization)
#define model_exit_initialization INTERNAL_NAME(model_exit_initialization)
#define model_terminate INTERNAL_NAME(model_terminate)
#define model_free INTERNAL_NAME(model_free)
#define model_check_data INTERNAL_NAME(model_check_data)
#define model_restore INTERNAL_NAME(model_restore)
#define model_get_real INTERNAL_NAME(model_get_real)
#define model_set_real INTERNAL_NAME(model_set_real)
#define model_get_integer INTERNAL_NAME(model_get_integer)
#define model_set_integer INTERNAL_NAME(model_set_integer)
#define model_get_boolean INTERNAL_NAME(model_get_boolean)
#define model_set_boolean INTERNAL_NAME(model_set_boolean)
#define model_get_string INTERNAL_NAME(model_get_string)
#define model_set_string INTERNAL_NAME(model_set_string)
#define model_get_states INTERNAL_NAME(model_get_states)
#define model_set_states INTERNAL_NAME(model_set_states)
#define model_derivatives INTERNAL_NAME(model_derivatives)
#define model_do_step INTERNAL_NAME(model_do_step)

#ifdef __cplusplus
extern "C" {
#endif

extern const RealVariable REAL_VARIABLES[N_REAL_VR];          /* indexed by value reference */
extern const IntegerVariable INTEGER_VARIABLES[N_INTEGER_VR]; /* by value reference - VR_FIRST_INTEGER */
extern const BooleanVariable BOOLEAN_VARIABLES[N_BOOLEAN_VR]; /* by value reference - VR_FIRST_BOOLEAN */
#ifdef N_STRING_VR
extern const StringVariable STRING_VARIABLES[N_STRING_VR]; /* by value reference - VR_FIRST_STRING */
#endif

/* FMI 3.0: how many values the variable with reference vr holds (its array length, 1 for a scalar), 0 when
   there is no such variable. Element k of an array is the model's scalar vr + k. */
size_t model_value_count(unsigned int vr);

/* Once per instance, on zeroed model data, before model_set_start_values. resource_location is the
   host's fmuResourceLocation (a URI, possibly NULL); co_simulation is 1 for a Co-Simulation instance, 0 for
   Model Exchange. */
ModelStatus model_instantiate(ModelData *m, const char *resource_location, int co_simulation, char *msg);

/* Every variable to its start value, anything computed released (at instantiation and reset). */
void model_set_start_values(ModelData *m);

/* Entering initialization mode. */
void model_enter_initialization(ModelData *m);

/* Leaving initialization mode: checks of the parameters, whatever the model computes from them. */
ModelStatus model_exit_initialization(ModelData *m, char *msg);

/* fmi2Terminate after a successful start: whatever the model does at the end of a run. */
ModelStatus model_terminate(ModelData *m, char *msg);

/* Release everything the model data own (fmi2FreeInstance). */
void model_free(ModelData *m);

#if FMU_STATE_SUPPORTED
/* Everything a restored FMU state must satisfy: every value within its bounds, finite, and the
   parameter cross-checks. */
ModelStatus model_check_data(const ModelData *m, char *msg);

/* Copy a saved model data into m if model_check_data accepts it; derived data are computed afresh. */
ModelStatus model_restore(ModelData *m, const ModelData *saved, char *msg);
#endif

/* Get/set by value reference. `parameters_settable` is false once initialization has ended. */
ModelStatus model_get_real(ModelData *m, const unsigned int vr[], size_t n, double value[], char *msg);
ModelStatus model_set_real(ModelData *m, const unsigned int vr[], size_t n, const double value[],
                           int parameters_settable, char *msg);
ModelStatus model_get_integer(ModelData *m, const unsigned int vr[], size_t n, int value[], char *msg);
ModelStatus model_set_integer(ModelData *m, const unsigned int vr[], size_t n, const int value[],
                              int parameters_settable, char *msg);
ModelStatus model_get_boolean(ModelData *m, const unsigned int vr[], size_t n, int value[], char *msg);
ModelStatus model_set_boolean(ModelData *m, const unsigned int vr[], size_t n, const int value[],
                              int parameters_settable, char *msg);
/* Strings: the model copies what it is given (an element may be NULL, which it refuses); what it returns
   stays valid until the variable is set, the instance reset or freed. */
ModelStatus model_get_string(ModelData *m, const unsigned int vr[], size_t n, const char *value[], char *msg);
ModelStatus model_set_string(ModelData *m, const unsigned int vr[], size_t n, const char *const value[],
                             int parameters_settable, char *msg);

#if MODEL_EXCHANGE_SUPPORTED
/* Continuous states and their derivatives at m->time. */
void model_get_states(const ModelData *m, double x[N_STATES]);
ModelStatus model_set_states(ModelData *m, const double x[N_STATES], char *msg);
ModelStatus model_derivatives(ModelData *m, double dx[N_STATES], char *msg);
#endif

/* Advance from t0 to t0 + h, inputs held constant; time ends at t0 + h. */
ModelStatus model_do_step(ModelData *m, double t0, double h, char *msg);

#ifdef __cplusplus
}
#endif

#endif
