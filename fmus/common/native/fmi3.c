/* FMI 3.0 Co-Simulation over instance.c: types, statuses and the calls FMI 3.0 names. The
 * variables are Float64, Int32 and Boolean scalars, plus the independent variable time
 * (value reference N_VARIABLES). Model exchange, scheduled execution, clocks and the other
 * types are refused with fmi3Error and a message. */
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "model.h"

#define VR_TIME N_VARIABLES

static const fmi3Status STATUS3[] = {fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal};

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

#define INSTANCE(c) Instance *inst = (Instance *)(c); if (!inst) return fmi3Error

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

/* the types this FMU has no variable of */
#define NO_VARIABLES(call, T)                                                                                      \
    fmi3Status fmi3##call(fmi3Instance c, const fmi3ValueReference vr[], size_t n, T v[], size_t nv)                \
    {                                                                                                              \
        INSTANCE(c);                                                                                               \
        (void)v, (void)nv;                                                                                         \
        if (n == 0)                                                                                                \
            return fmi3OK;                                                                                         \
        return STATUS3[misuse(inst, #call ": value reference %u is not of this type (this FMU has Float64, Int32 " \
                              "and Boolean variables only)", vr[0])];                                              \
    }
NO_VARIABLES(GetFloat32, fmi3Float32)
NO_VARIABLES(GetInt8, fmi3Int8)
NO_VARIABLES(GetUInt8, fmi3UInt8)
NO_VARIABLES(GetInt16, fmi3Int16)
NO_VARIABLES(GetUInt16, fmi3UInt16)
NO_VARIABLES(GetUInt32, fmi3UInt32)
NO_VARIABLES(GetInt64, fmi3Int64)
NO_VARIABLES(GetUInt64, fmi3UInt64)
NO_VARIABLES(GetString, fmi3String)
NO_VARIABLES(SetFloat32, const fmi3Float32)
NO_VARIABLES(SetInt8, const fmi3Int8)
NO_VARIABLES(SetUInt8, const fmi3UInt8)
NO_VARIABLES(SetInt16, const fmi3Int16)
NO_VARIABLES(SetUInt16, const fmi3UInt16)
NO_VARIABLES(SetUInt32, const fmi3UInt32)
NO_VARIABLES(SetInt64, const fmi3Int64)
NO_VARIABLES(SetUInt64, const fmi3UInt64)
NO_VARIABLES(SetString, const fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, size_t sizes[], fmi3Binary v[],
                         size_t nv)
{
    INSTANCE(c);
    (void)sizes, (void)v, (void)nv;
    if (n == 0)
        return fmi3OK;
    return STATUS3[misuse(inst, "GetBinary: value reference %u is not Binary (this FMU has none)", vr[0])];
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                         const fmi3Binary v[], size_t nv)
{
    INSTANCE(c);
    (void)sizes, (void)v, (void)nv;
    if (n == 0)
        return fmi3OK;
    return STATUS3[misuse(inst, "SetBinary: value reference %u is not Binary (this FMU has none)", vr[0])];
}

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Clock v[])
{
    INSTANCE(c);
    (void)vr, (void)n, (void)v;
    return STATUS3[misuse(inst, "GetClock: this FMU has no clocks")];
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Clock v[])
{
    INSTANCE(c);
    (void)vr, (void)n, (void)v;
    return STATUS3[misuse(inst, "SetClock: this FMU has no clocks")];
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
    (void)inst;
    instance_free_state(state);
    return fmi3OK;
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

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nu,
                                        const fmi3ValueReference knowns[], size_t nk, const fmi3Float64 seed[],
                                        size_t ns, fmi3Float64 sensitivity[], size_t nsens)
{
    INSTANCE(c);
    (void)unknowns, (void)nu, (void)knowns, (void)nk, (void)seed, (void)ns, (void)sensitivity, (void)nsens;
    return STATUS3[misuse(inst, "getDirectionalDerivative is not provided (providesDirectionalDerivatives=false)")];
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nu,
                                    const fmi3ValueReference knowns[], size_t nk, const fmi3Float64 seed[], size_t ns,
                                    fmi3Float64 sensitivity[], size_t nsens)
{
    INSTANCE(c);
    (void)unknowns, (void)nu, (void)knowns, (void)nk, (void)seed, (void)ns, (void)sensitivity, (void)nsens;
    return STATUS3[misuse(inst, "getAdjointDerivative is not provided (providesAdjointDerivatives=false)")];
}

/* calls of interfaces and features this FMU does not provide */
#define NOT_PROVIDED(call, params, uses, why)                                                                     \
    fmi3Status fmi3##call params                                                                                  \
    {                                                                                                             \
        INSTANCE(c);                                                                                              \
        uses;                                                                                                     \
        return STATUS3[misuse(inst, #call " is not provided: " why)];                                             \
    }
NOT_PROVIDED(EnterConfigurationMode, (fmi3Instance c), (void)0, "this FMU has no structural parameters")
NOT_PROVIDED(ExitConfigurationMode, (fmi3Instance c), (void)0, "this FMU has no structural parameters")
NOT_PROVIDED(GetIntervalDecimal, (fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 i[],
             fmi3IntervalQualifier q[]), ((void)vr, (void)n, (void)i, (void)q), "this FMU has no clocks")
NOT_PROVIDED(GetIntervalFraction, (fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 i[],
             fmi3UInt64 r[], fmi3IntervalQualifier q[]), ((void)vr, (void)n, (void)i, (void)r, (void)q),
             "this FMU has no clocks")
NOT_PROVIDED(GetShiftDecimal, (fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 s[]),
             ((void)vr, (void)n, (void)s), "this FMU has no clocks")
NOT_PROVIDED(GetShiftFraction, (fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 s[],
             fmi3UInt64 r[]), ((void)vr, (void)n, (void)s, (void)r), "this FMU has no clocks")
NOT_PROVIDED(SetIntervalDecimal, (fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 i[]),
             ((void)vr, (void)n, (void)i), "this FMU has no clocks")
NOT_PROVIDED(SetIntervalFraction, (fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 i[],
             const fmi3UInt64 r[]), ((void)vr, (void)n, (void)i, (void)r), "this FMU has no clocks")
NOT_PROVIDED(SetShiftDecimal, (fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 s[]),
             ((void)vr, (void)n, (void)s), "this FMU has no clocks")
NOT_PROVIDED(SetShiftFraction, (fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 s[],
             const fmi3UInt64 r[]), ((void)vr, (void)n, (void)s, (void)r), "this FMU has no clocks")
NOT_PROVIDED(EvaluateDiscreteStates, (fmi3Instance c), (void)0, "this FMU has no events")
NOT_PROVIDED(UpdateDiscreteStates, (fmi3Instance c, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *d,
             fmi3Boolean *e, fmi3Boolean *f, fmi3Float64 *g), ((void)a, (void)b, (void)d, (void)e, (void)f, (void)g),
             "this FMU has no events")
NOT_PROVIDED(EnterContinuousTimeMode, (fmi3Instance c), (void)0, "model exchange")
NOT_PROVIDED(CompletedIntegratorStep, (fmi3Instance c, fmi3Boolean a, fmi3Boolean *b, fmi3Boolean *d),
             ((void)a, (void)b, (void)d), "model exchange")
NOT_PROVIDED(SetTime, (fmi3Instance c, fmi3Float64 t), (void)t, "model exchange")
NOT_PROVIDED(SetContinuousStates, (fmi3Instance c, const fmi3Float64 x[], size_t n), ((void)x, (void)n),
             "model exchange")
NOT_PROVIDED(GetContinuousStateDerivatives, (fmi3Instance c, fmi3Float64 x[], size_t n), ((void)x, (void)n),
             "model exchange")
NOT_PROVIDED(GetEventIndicators, (fmi3Instance c, fmi3Float64 x[], size_t n), ((void)x, (void)n), "model exchange")
NOT_PROVIDED(GetContinuousStates, (fmi3Instance c, fmi3Float64 x[], size_t n), ((void)x, (void)n), "model exchange")
NOT_PROVIDED(GetNominalsOfContinuousStates, (fmi3Instance c, fmi3Float64 x[], size_t n), ((void)x, (void)n),
             "model exchange")
NOT_PROVIDED(GetNumberOfEventIndicators, (fmi3Instance c, size_t *n), (void)n, "model exchange")
NOT_PROVIDED(GetNumberOfContinuousStates, (fmi3Instance c, size_t *n), (void)n, "model exchange")
NOT_PROVIDED(EnterStepMode, (fmi3Instance c), (void)0, "this FMU has no event mode")
NOT_PROVIDED(GetOutputDerivatives, (fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 o[],
             fmi3Float64 v[], size_t nv), ((void)vr, (void)n, (void)o, (void)v, (void)nv),
             "maxOutputDerivativeOrder is 0")
NOT_PROVIDED(ActivateModelPartition, (fmi3Instance c, fmi3ValueReference vr, fmi3Float64 t), ((void)vr, (void)t),
             "scheduled execution")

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
