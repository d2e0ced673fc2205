/* The FMI semantics shared by FMI 2.0 and 3.0 (fmi2.c, fmi3.c only translate types and
 * statuses): modes, variable access with its checks, outputs that follow the parameters and
 * inputs during initialisation and the step's checks (the FMU state: state.c). The same rules as the
 * Python slaves' fmu_support, but with the FMI standard's statuses: misuse is logged and
 * refused with STATUS_ERROR, a physical refusal of a step is STATUS_DISCARD.
 * No global state: everything lives in the Instance.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

static const char *CATEGORY[] = {"logAll", "logStatusWarning", "logStatusDiscard", "logStatusError",
                                 "logStatusFatal"};
static const char *KIND_NAME[] = {"Real", "Integer", "Boolean"};

/* The shortest of %.15g, %.16g, %.17g that reads back as x (Python's repr of a float). */
const char *repr(double x, char *buffer)
{
    for (int digits = 15; digits <= 17; digits++) {
        snprintf(buffer, 32, "%.*g", digits, x);
        if (strtod(buffer, NULL) == x || x != x)
            break;
    }
    if (x != x)
        strcpy(buffer, "nan");
    else if (isinf(x))
        strcpy(buffer, x > 0 ? "inf" : "-inf");
    else if (!strpbrk(buffer, ".en"))
        strcat(buffer, ".0");
    return buffer;
}

static void vlog(Instance *inst, Status status, const char *format, va_list args)
{
    char message[4096];
    int n = snprintf(message, sizeof message, "%s: ", inst->name);
    vsnprintf(message + n, sizeof message - (size_t)n, format, args);
    if (inst->logger)
        inst->logger(inst, status, CATEGORY[status], message);
}

void report(Instance *inst, Status status, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vlog(inst, status, format, args);
    va_end(args);
}

Status misuse(Instance *inst, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vlog(inst, STATUS_ERROR, format, args);
    va_end(args);
    return STATUS_ERROR;
}

void problem(Instance *inst, const char *format, ...)
{
    size_t used = strlen(inst->problems);
    if (used && used + 2 < sizeof inst->problems) {
        strcat(inst->problems, "; ");
        used += 2;
    }
    va_list args;
    va_start(args, format);
    vsnprintf(inst->problems + used, sizeof inst->problems - used, format, args);
    va_end(args);
}

Instance *instance_new(const char *name, Logger *logger, void *host, int logging)
{
    Instance *inst = calloc(1, sizeof *inst);
    if (!inst)
        return NULL;
    inst->name = malloc(strlen(name ? name : "") + 1);
    if (!inst->name) {
        free(inst);
        return NULL;
    }
    strcpy(inst->name, name ? name : "");
    inst->logger = logger;
    inst->host = host;
    inst->logging = logging;
    instance_reset(inst);
    return inst;
}

void instance_reset(Instance *inst)
{
    if (inst->model)
        model_free(inst->model);
    inst->model = NULL;
    free(inst->failed);
    inst->failed = NULL;
    inst->built = inst->initialized = 0;
    inst->phase = PHASE_INSTANTIATED;
    inst->time = inst->start_time = 0.0;
    inst->problems[0] = '\0';
    for (int i = 0; i < N_VARIABLES; i++)
        inst->values[i] = VARIABLES[i].start;
}

void instance_free(Instance *inst)
{
    if (!inst)
        return;
    if (inst->model)
        model_free(inst->model);
    instance_free_states(inst);
    free(inst->failed);
    free(inst->name);
    free(inst);
}

static int changed(const Instance *inst, Role role)
{
    for (int i = 0; i < N_VARIABLES; i++)
        if (VARIABLES[i].role == role && memcmp(&inst->values[i], &inst->built_from[i], sizeof(double)))
            return 1;
    return 0;
}

static void not_finite(Instance *inst, Role role)
{
    char text[32];
    for (int i = 0; i < N_VARIABLES; i++)
        if (VARIABLES[i].role == role && !isfinite(inst->values[i]))
            problem(inst, "%s %s = %s is not finite", role == ROLE_PARAMETER ? "parameter" : "input",
                    VARIABLES[i].name, repr(inst->values[i], text));
}

static void remember(Instance *inst, Role role)
{
    for (int i = 0; i < N_VARIABLES; i++)
        if (VARIABLES[i].role == role)
            inst->built_from[i] = inst->values[i];
}

Status instance_refuse_set_up(Instance *inst)
{
    report(inst, STATUS_ERROR, "%s", inst->problems);
    memcpy(inst->reported, inst->problems, sizeof inst->reported);
    inst->problems[0] = '\0';
    return STATUS_ERROR;
}

Status instance_prepare(Instance *inst)
{
    inst->problems[0] = '\0';
    if (!inst->built || changed(inst, ROLE_PARAMETER)) {
        if (inst->model)
            model_free(inst->model);
        inst->model = NULL;
        inst->built = inst->initialized = 0;
        not_finite(inst, ROLE_PARAMETER);
        if (!inst->problems[0])
            inst->model = model_new(inst);
        if (!inst->model) {
            if (!inst->problems[0])
                problem(inst, "out of memory");
            return instance_refuse_set_up(inst);
        }
        remember(inst, ROLE_PARAMETER);
        inst->built = 1;
    }
    if (!inst->initialized || changed(inst, ROLE_INPUT)) {
        inst->initialized = 0;
        not_finite(inst, ROLE_INPUT);
        if (inst->problems[0] || model_initialize(inst->model, inst))
            return instance_refuse_set_up(inst);
        remember(inst, ROLE_INPUT);
        inst->initialized = 1;
        model_outputs(inst->model, inst);
        inst->stale = 1;
    }
    return STATUS_OK;
}

static const char *PHASE_NAME[] = {"instantiated", "initialization", "step", "terminated"};

Status instance_enter_initialization(Instance *inst, double start_time)
{
    if (inst->phase != PHASE_INSTANTIATED)
        return misuse(inst, "enterInitializationMode called in %s mode; it belongs after instantiation",
                      PHASE_NAME[inst->phase]);
    inst->start_time = inst->time = start_time;
    inst->phase = PHASE_INITIALIZATION;
    return STATUS_OK;
}

Status instance_exit_initialization(Instance *inst)
{
    if (inst->phase != PHASE_INITIALIZATION)
        return misuse(inst, "exitInitializationMode called in %s mode, not in initialisation",
                      PHASE_NAME[inst->phase]);
    free(inst->failed);
    inst->failed = NULL;
    if (instance_prepare(inst) != STATUS_OK) {     /* still in initialisation: the host may correct and retry */
        static const char prefix[] = "initialisation failed: ";
        inst->failed = malloc(sizeof prefix + strlen(inst->reported));
        if (inst->failed)
            strcat(strcpy(inst->failed, prefix), inst->reported);
        return STATUS_ERROR;
    }
    inst->phase = PHASE_STEP;
    return STATUS_OK;
}

Status instance_terminate(Instance *inst)
{
    if (inst->phase != PHASE_STEP)
        return misuse(inst, "terminate called in %s mode", PHASE_NAME[inst->phase]);
    inst->phase = PHASE_TERMINATED;
    return STATUS_OK;
}

/* The problem with value reference vr asked as kind (writing or reading), or NULL. */
static Status check_reference(Instance *inst, unsigned int vr, Kind kind, const char *type, int writing)
{
    const char *call = writing ? "set" : "get";
    if (vr >= N_VARIABLES)
        return misuse(inst, "%s%s: value reference %u does not exist", call, type, vr);
    const Variable *v = &VARIABLES[vr];
    if (v->kind != kind)
        return misuse(inst, "%s%s: value reference %u (%s) is %s, not %s", call, type, vr, v->name,
                      KIND_NAME[v->kind], type);
    if (writing && v->role == ROLE_OUTPUT)
        return misuse(inst, "%s%s: %s (value reference %u) is an output; it cannot be set", call, type, v->name, vr);
    return STATUS_OK;
}

Status instance_get(Instance *inst, const unsigned int *vr, size_t n, Kind kind, const char *type, double *out)
{
    int outputs = 0, demand = 0;
    for (size_t i = 0; i < n; i++) {
        if (check_reference(inst, vr[i], kind, type, 0) != STATUS_OK)
            return STATUS_ERROR;
        outputs |= VARIABLES[vr[i]].role == ROLE_OUTPUT;
        demand |= VARIABLES[vr[i]].on_demand;
    }
    if (outputs && inst->phase != PHASE_STEP && inst->phase != PHASE_TERMINATED &&
        instance_prepare(inst) != STATUS_OK)
        return STATUS_ERROR;
    if (demand && inst->stale && inst->model && inst->initialized) {
        model_on_demand(inst->model, inst);
        inst->stale = 0;
    }
    for (size_t i = 0; i < n; i++)
        out[i] = inst->values[vr[i]];
    return STATUS_OK;
}

Status instance_set(Instance *inst, const unsigned int *vr, size_t n, Kind kind, const char *type,
                    const double *values)
{
    char text[32];
    for (size_t i = 0; i < n; i++) {
        if (check_reference(inst, vr[i], kind, type, 1) != STATUS_OK)
            return STATUS_ERROR;
        const Variable *v = &VARIABLES[vr[i]];
        if (v->role == ROLE_PARAMETER && (inst->phase == PHASE_STEP || inst->phase == PHASE_TERMINATED) &&
            memcmp(&values[i], &inst->values[vr[i]], sizeof(double)))
            return misuse(inst, "parameter %s is fixed: it cannot be set to %s after initialisation", v->name,
                          repr(values[i], text));
    }
    for (size_t i = 0; i < n; i++)
        inst->values[vr[i]] = values[i];
    return STATUS_OK;
}

Status instance_do_step(Instance *inst, double t, double h)
{
    char a[32], b[32];
    if (inst->phase != PHASE_STEP && inst->failed)
        return misuse(inst, "doStep at t = %s s refused: %s", repr(t, a), inst->failed);
    if (inst->phase != PHASE_STEP)
        return misuse(inst, "doStep at t = %s s called %s; step refused", repr(t, a),
                      inst->phase == PHASE_TERMINATED ? "after terminate" : "before initialisation has ended");
    if (!(isfinite(h) && h > 0))
        return misuse(inst, "doStep at t = %s s with step size h = %s: h must be > 0 and finite; step refused",
                      repr(t, a), repr(h, b));
    if (!isfinite(t) || fabs(t - inst->time) > 1e-9 * fmax(1.0, fabs(inst->time)))
        return misuse(inst, "doStep at t = %s s, but this instance is at t = %s s (a communication point must be "
                      "where the previous step ended); step refused", repr(t, a), repr(inst->time, b));
    if (inst->failed)
        return misuse(inst, "cannot step, %s", inst->failed);
    for (int i = 0; i < N_VARIABLES; i++)
        if (VARIABLES[i].role == ROLE_INPUT && !isfinite(inst->values[i]))
            return misuse(inst, "input %s = %s at t = %.9g s is not finite; step refused", VARIABLES[i].name,
                          repr(inst->values[i], a), t);
    Status status = model_step(inst->model, inst, t, h);
    memset(inst->derivative, 0, sizeof inst->derivative);      /* they were for this step */
    if (status != STATUS_OK && status != STATUS_WARNING)
        return status;
    model_outputs(inst->model, inst);
    inst->stale = 1;
    inst->time = t + h;
    return status;
}

double input_at(const Instance *inst, int vr, double dt)
{
    const double *d = inst->derivative[vr];
    return inst->values[vr] + dt * d[0] + 0.5 * dt * dt * d[1];
}

Status instance_set_derivatives(Instance *inst, const unsigned int *vr, size_t n, const int *order,
                                const double *values)
{
    char text[32];
    if (!CAN_INTERPOLATE_INPUTS)
        return misuse(inst, "setRealInputDerivatives: this unit holds its inputs over a step "
                      "(canInterpolateInputs=false)");
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VARIABLES || VARIABLES[vr[i]].role != ROLE_INPUT || VARIABLES[vr[i]].kind != KIND_REAL)
            return misuse(inst, "setRealInputDerivatives: value reference %u is not a Real input", vr[i]);
        if (order[i] < 1 || order[i] > 2)
            return misuse(inst, "setRealInputDerivatives: order %d of %s: this unit takes orders 1 and 2", order[i],
                          VARIABLES[vr[i]].name);
        if (!isfinite(values[i]))
            return misuse(inst, "setRealInputDerivatives: derivative %d of %s = %s is not finite", order[i],
                          VARIABLES[vr[i]].name, repr(values[i], text));
    }
    for (size_t i = 0; i < n; i++)
        inst->derivative[vr[i]][order[i] - 1] = values[i];
    return STATUS_OK;
}
