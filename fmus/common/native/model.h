/* The contract between a unit's model source (fmus/<unit>/<name>.c) and the FMI layers shared
 * by every unit (instance.c, fmi2.c, fmi3.c), as in the Reference FMUs: the model source knows
 * no FMI type or function, the layers know no physics.
 *
 * Every variable's value lives in Instance.values, indexed by value reference (Integer and
 * Boolean values as doubles, exact). config.h, written by `gantry-cosim build-fmus` from the
 * unit's Python slave class (the one description of its interface), gives N_VARIABLES, the
 * table VARIABLES and a VR_<name> constant for each variable.
 */
#ifndef GANTRY_MODEL_H
#define GANTRY_MODEL_H

#include <stddef.h>

typedef enum { KIND_REAL, KIND_INTEGER, KIND_BOOLEAN } Kind;
typedef enum { ROLE_PARAMETER, ROLE_INPUT, ROLE_OUTPUT } Role;

typedef struct {
    const char *name;
    Kind kind;
    Role role;
    double start;
    int on_demand;                     /* an output model_on_demand computes, when first read */
} Variable;

#include "config.h"

typedef enum { STATUS_OK, STATUS_WARNING, STATUS_DISCARD, STATUS_ERROR, STATUS_FATAL } Status;
typedef enum { PHASE_INSTANTIATED, PHASE_INITIALIZATION, PHASE_STEP, PHASE_TERMINATED } Phase;

typedef struct Model Model;            /* a unit's set-up and state, its own type */
typedef struct Instance Instance;

/* the FMI layer's logger: category is one of the model description's log categories */
typedef void Logger(Instance *, Status, const char *category, const char *message);

struct Instance {
    char *name;
    Logger *logger;
    void *host;                        /* the FMI layer's callbacks */
    int logging;                       /* debug logging on */
    Phase phase;
    double time;                       /* where the next step must start [s] */
    double start_time;
    double values[N_VARIABLES];
    double built_from[N_VARIABLES];    /* the values the model was built (and initialised) from */
    double derivative[N_VARIABLES][2]; /* the inputs' first and second time derivatives for the next step */
    int built, initialized;
    int stale;                         /* the on-demand outputs are not yet computed for this state */
    Model *model;
    void *states;                      /* the FMU states this instance made and has not freed (state.c) */
    char *failed;                      /* why every further step is refused, or NULL */
    char problems[2048];               /* a set-up's problems, joined with "; " */
    char reported[2048];               /* the last problems reported */
};

/* --- provided by each unit's model source -------------------------------------------- */
/* The model for the parameters in inst->values; NULL after problem() named each bad value. */
Model *model_new(Instance *inst);
void model_free(Model *model);
/* The initial state from the inputs in inst->values; 0, or non-zero after problem(). */
int model_initialize(Model *model, Instance *inst);
/* One communication step from t over h [s]: STATUS_OK, or STATUS_DISCARD (logged, state
 * unchanged) for a physical refusal. */
Status model_step(Model *model, Instance *inst, double t, double h);
/* The outputs of the current state into inst->values, but the on-demand ones. */
void model_outputs(Model *model, Instance *inst);
/* The on-demand outputs (VARIABLES[vr].on_demand) of the current state into inst->values. */
void model_on_demand(Model *model, Instance *inst);
/* The state as doubles: its length, a copy out, a copy in. */
size_t model_state_size(const Model *model);
void model_get_state(const Model *model, double *out);
void model_set_state(Model *model, const double *in);

/* --- provided by instance.c to the model sources --------------------------------------- */
/* Name one problem of the set-up or the initial state (joined into one message). */
void problem(Instance *inst, const char *format, ...);
/* Input vr at dt [s] after the step's start: u + dt u' + dt^2/2 u'' with the derivatives the
 * host set for this step (FMI 2.0 fmi2SetRealInputDerivatives; none: the held value). */
double input_at(const Instance *inst, int vr, double dt);
/* x as Python's repr writes a float (the shortest text that reads back as x); buffer: 32 chars */
const char *repr(double x, char *buffer);
/* Log a message naming this instance, at status (category from the status). */
void report(Instance *inst, Status status, const char *format, ...);

/* --- provided by instance.c to the FMI layers ----------------------------------------- */
Instance *instance_new(const char *name, Logger *logger, void *host, int logging);
void instance_free(Instance *inst);
void instance_reset(Instance *inst);
/* Build and initialise the model if the parameters or inputs changed: STATUS_OK or
 * STATUS_ERROR (logged, with every problem named). */
Status instance_prepare(Instance *inst);
Status instance_enter_initialization(Instance *inst, double start_time);
Status instance_exit_initialization(Instance *inst);
Status instance_terminate(Instance *inst);
/* kind: the type the host asked for ("Real", "Float64", ...), for the messages */
Status instance_get(Instance *inst, const unsigned int *vr, size_t n, Kind kind, const char *type, double *out);
Status instance_set(Instance *inst, const unsigned int *vr, size_t n, Kind kind, const char *type,
                    const double *values);
Status instance_do_step(Instance *inst, double t, double h);
/* The host's derivative of the given order (1 or 2) of Real inputs for the next step. */
Status instance_set_derivatives(Instance *inst, const unsigned int *vr, size_t n, const int *order,
                                const double *values);
/* FMU state: an opaque copy (*state, replacing one given), restored, freed (*state NULL after);
 * serialised as bytes. Misuse (NULL arguments, a state of another instance or one already
 * freed, too few bytes) is logged and STATUS_ERROR: an instance knows the states it made. */
Status instance_get_state(Instance *inst, void **state);
Status instance_set_state(Instance *inst, const void *state);
Status instance_free_state(Instance *inst, void **state);
/* Free every state the instance still holds (when the instance is freed). */
void instance_free_states(Instance *inst);
Status instance_serialized_size(Instance *inst, const void *state, size_t *size);
Status instance_serialize(Instance *inst, const void *state, char *bytes, size_t size);
Status instance_deserialize(Instance *inst, const char *bytes, size_t size, void **state);
Status misuse(Instance *inst, const char *format, ...);
/* Log the set-up's problems as an error (once) and return STATUS_ERROR. */
Status instance_refuse_set_up(Instance *inst);

#endif
