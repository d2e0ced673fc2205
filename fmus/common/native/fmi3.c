/* FMI 3.0 Co-Simulation over instance.c: types, statuses and the calls FMI 3.0 names. The
 * variables are Float64, Int32 and Boolean scalars, plus the independent variable time
 * (value reference N_VARIABLES). Model exchange, scheduled execution, clocks and the other
 * types are refused with fmi3Error and a message (fmi3refused.c). */
#include <stdlib.h>
#include <string.h>

#include "fmi3glue.h"

#define VR_TIME N_VARIABLES

typedef struct {
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
} Host;

static void logger(Instance *inst, Status status, const char *category, const char *message)
{
    Host *host = inst->host;
    if (host && host->log && (inst->logging || status != STATUS_OK))
        host->log(host->environment, STATUS3[status], category, message);
}


const char *fmi3GetVersion(void)
{
    return fmi3Version;
}

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t n, const fmi3String categories[])
{
    INSTANCE(c);
    (void)n, (void)categories;
    inst->logging = loggingOn;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources,
                                          fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment environment, fmi3LogMessageCallback log)
{
    (void)token, (void)resources, (void)visible, (void)loggingOn;
    if (log)
        log(environment, fmi3Error, "logStatusError", "this FMU is for co-simulation; model exchange is not provided");
    (void)name;
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources,
                                         fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference required[],
                                         size_t nRequired, fmi3InstanceEnvironment environment,
                                         fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback update)
{
    (void)resources, (void)visible, (void)earlyReturnAllowed, (void)required, (void)nRequired, (void)update;
    if (eventModeUsed) {
        if (log)
            log(environment, fmi3Error, "logStatusError", "event mode is not provided (no clocks, no events)");
        return NULL;
    }
    if (!token || strcmp(token, INSTANTIATION_TOKEN)) {
        if (log)
            log(environment, fmi3Error, "logStatusError",
                "the instantiation token does not match this FMU's (a model description of another build?)");
        return NULL;
    }
    Host *host = calloc(1, sizeof *host);
    if (!host)
        return NULL;
    host->environment = environment;
    host->log = log;
    Instance *inst = instance_new(name, logger, host, loggingOn);
    if (!inst)
        free(host);
    return inst;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                               fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment environment, fmi3LogMessageCallback log,
                                               fmi3ClockUpdateCallback clock, fmi3LockPreemptionCallback lock,
                                               fmi3UnlockPreemptionCallback unlock)
{
    (void)name, (void)token, (void)resources, (void)visible, (void)loggingOn, (void)clock, (void)lock, (void)unlock;
    if (log)
        log(environment, fmi3Error, "logStatusError", "scheduled execution is not provided");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c)
{
    Instance *inst = c;
    if (!inst)
        return;
    free(inst->host);
    instance_free(inst);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    INSTANCE(c);
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    return STATUS3[instance_enter_initialization(inst, startTime)];
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    INSTANCE(c);
    return STATUS3[instance_exit_initialization(inst)];
}

fmi3Status fmi3EnterEventMode(fmi3Instance c)
{
    INSTANCE(c);
    return STATUS3[misuse(inst, "enterEventMode: this FMU has no events")];
}

fmi3Status fmi3Terminate(fmi3Instance c)
{
    INSTANCE(c);
    return STATUS3[instance_terminate(inst)];
}

fmi3Status fmi3Reset(fmi3Instance c)
{
    INSTANCE(c);
    instance_reset(inst);
    return fmi3OK;
}

#define CHUNK 64

static fmi3Status get(Instance *inst, const fmi3ValueReference vr[], size_t n, size_t n_values, Kind kind,
                      const char *type, void *out, int element)
{
    if (n_values != n)
        return STATUS3[misuse(inst, "get%s: %zu values for %zu value references (this FMU has no arrays)", type,
                              n_values, n)];
    double buffer[CHUNK];
    for (size_t done = 0; done < n;) {
        size_t m = 0;
        if (element == 0 && vr[done] == VR_TIME) {
            buffer[0] = inst->time;
            m = 1;
        } else {
            while (done + m < n && m < CHUNK && !(element == 0 && vr[done + m] == VR_TIME))
                m++;
            Status status = instance_get(inst, vr + done, m, kind, type, buffer);
            if (status != STATUS_OK)
                return STATUS3[status];
        }
        for (size_t i = 0; i < m; i++) {
            if (element == 0)
                ((fmi3Float64 *)out)[done + i] = buffer[i];
            else if (element == 1)
                ((fmi3Int32 *)out)[done + i] = (fmi3Int32)buffer[i];
            else
                ((fmi3Boolean *)out)[done + i] = buffer[i] != 0.0;
        }
        done += m;
    }
    return fmi3OK;
}

static fmi3Status set(Instance *inst, const fmi3ValueReference vr[], size_t n, size_t n_values, Kind kind,
                      const char *type, const void *in, int element)
{
    if (n_values != n)
        return STATUS3[misuse(inst, "set%s: %zu values for %zu value references (this FMU has no arrays)", type,
                              n_values, n)];
    double buffer[CHUNK];
    for (size_t done = 0; done < n; done += CHUNK) {
        size_t m = n - done < CHUNK ? n - done : CHUNK;
        for (size_t i = 0; i < m; i++) {
            if (vr[done + i] == VR_TIME)
                return STATUS3[misuse(inst, "set%s: time (value reference %u) is the independent variable; it "
                                      "cannot be set", type, (unsigned)VR_TIME)];
            buffer[i] = element == 0 ? ((const fmi3Float64 *)in)[done + i]
                        : element == 1 ? (double)((const fmi3Int32 *)in)[done + i]
                                       : (double)(((const fmi3Boolean *)in)[done + i] != 0);
        }
        Status status = instance_set(inst, vr + done, m, kind, type, buffer);
        if (status != STATUS_OK)
            return STATUS3[status];
    }
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv)
{
    INSTANCE(c);
    return get(inst, vr, n, nv, KIND_REAL, "Float64", v, 0);
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int32 v[], size_t nv)
{
    INSTANCE(c);
    return get(inst, vr, n, nv, KIND_INTEGER, "Int32", v, 1);
}

fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Boolean v[], size_t nv)
{
    INSTANCE(c);
    return get(inst, vr, n, nv, KIND_BOOLEAN, "Boolean", v, 2);
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[], size_t nv)
{
    INSTANCE(c);
    return set(inst, vr, n, nv, KIND_REAL, "Float64", v, 0);
}

fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 v[], size_t nv)
{
    INSTANCE(c);
    return set(inst, vr, n, nv, KIND_INTEGER, "Int32", v, 1);
}

fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Boolean v[], size_t nv)
{
    INSTANCE(c);
    return set(inst, vr, n, nv, KIND_BOOLEAN, "Boolean", v, 2);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n)
{
    INSTANCE(c);
    (void)vr, (void)n;
    return STATUS3[misuse(inst, "getNumberOfVariableDependencies is not provided (see the model description)")];
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent, size_t e[],
                                       fmi3ValueReference independents[], size_t k[], fmi3DependencyKind kinds[],
                                       size_t n)
{
    INSTANCE(c);
    (void)dependent, (void)e, (void)independents, (void)k, (void)kinds, (void)n;
    return STATUS3[misuse(inst, "getVariableDependencies is not provided (see the model description)")];
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state)
{
    INSTANCE(c);
    return STATUS3[instance_get_state(inst, state)];
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state)
{
    INSTANCE(c);
    return STATUS3[instance_set_state(inst, state)];
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state)
{
    INSTANCE(c);
    return STATUS3[instance_free_state(inst, state)];
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size)
{
    INSTANCE(c);
    return STATUS3[instance_serialized_size(inst, state, size)];
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte bytes[], size_t size)
{
    INSTANCE(c);
    return STATUS3[instance_serialize(inst, state, (char *)bytes, size)];
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte bytes[], size_t size, fmi3FMUState *state)
{
    INSTANCE(c);
    return STATUS3[instance_deserialize(inst, (const char *)bytes, size, state)];
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime)
{
    INSTANCE(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    Status status = instance_do_step(inst, t, h);
    if (eventHandlingNeeded)
        *eventHandlingNeeded = fmi3False;
    if (terminateSimulation)
        *terminateSimulation = fmi3False;
    if (earlyReturn)
        *earlyReturn = fmi3False;
    if (lastSuccessfulTime)
        *lastSuccessfulTime = inst->time;
    return STATUS3[status];
}
