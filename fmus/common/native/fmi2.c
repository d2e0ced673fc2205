/* FMI 2.0 Co-Simulation over instance.c: types, statuses and the calls FMI 2.0 names. */
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

#define STRINGIFY(x) #x
#define NAME(x) STRINGIFY(x)

static const fmi2Status STATUS2[] = {fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal};

typedef struct {
    fmi2CallbackFunctions callbacks;
} Host;

static void logger(Instance *inst, Status status, const char *category, const char *message)
{
    Host *host = inst->host;
    if (host && host->callbacks.logger && (inst->logging || status != STATUS_OK))
        host->callbacks.logger(host->callbacks.componentEnvironment, inst->name, STATUS2[status], category, "%s",
                               message);
}

#define INSTANCE(c) Instance *inst = (Instance *)(c); if (!inst) return fmi2Error

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String categories[])
{
    INSTANCE(c);
    (void)n, (void)categories;
    inst->logging = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)resources, (void)visible;
    if (!functions || !functions->logger)
        return NULL;
    const char *instance = name ? name : "";
    if (type != fmi2CoSimulation) {
        functions->logger(functions->componentEnvironment, instance, fmi2Error, "logStatusError",
                          "%s: " NAME(MODEL_IDENTIFIER) " is a co-simulation FMU; model exchange is not provided",
                          instance);
        return NULL;
    }
    if (!guid || strcmp(guid, INSTANTIATION_TOKEN)) {
        functions->logger(functions->componentEnvironment, instance, fmi2Error, "logStatusError",
                          "%s: GUID %s does not match this FMU's %s (a model description of another build?)",
                          instance, guid ? guid : "(null)", INSTANTIATION_TOKEN);
        return NULL;
    }
    Host *host = calloc(1, sizeof *host);
    if (!host)
        return NULL;
    host->callbacks = *functions;
    Instance *inst = instance_new(instance, logger, host, loggingOn != fmi2False);
    if (!inst)
        free(host);
    return inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *inst = c;
    if (!inst)
        return;
    free(inst->host);
    instance_free(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    INSTANCE(c);
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    if (inst->phase != PHASE_INSTANTIATED)
        return STATUS2[misuse(inst, "setupExperiment called after instantiation; it belongs before initialisation")];
    inst->start_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    INSTANCE(c);
    return STATUS2[instance_enter_initialization(inst, inst->start_time)];
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    INSTANCE(c);
    return STATUS2[instance_exit_initialization(inst)];
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    INSTANCE(c);
    return STATUS2[instance_terminate(inst)];
}

fmi2Status fmi2Reset(fmi2Component c)
{
    INSTANCE(c);
    instance_reset(inst);
    return fmi2OK;
}

/* values through a buffer of doubles: the instance keeps every value as a double */
#define CHUNK 64

static fmi2Status get(Instance *inst, const fmi2ValueReference vr[], size_t n, Kind kind, const char *type,
                      void *out, int element)
{
    double buffer[CHUNK];
    for (size_t done = 0; done < n; done += CHUNK) {
        size_t m = n - done < CHUNK ? n - done : CHUNK;
        Status status = instance_get(inst, vr + done, m, kind, type, buffer);
        if (status != STATUS_OK)
            return STATUS2[status];
        for (size_t i = 0; i < m; i++) {
            if (element == 0)
                ((fmi2Real *)out)[done + i] = buffer[i];
            else if (element == 1)
                ((fmi2Integer *)out)[done + i] = (fmi2Integer)buffer[i];
            else
                ((fmi2Boolean *)out)[done + i] = buffer[i] != 0.0;
        }
    }
    return fmi2OK;
}

static fmi2Status set(Instance *inst, const fmi2ValueReference vr[], size_t n, Kind kind, const char *type,
                      const void *in, int element)
{
    double buffer[CHUNK];
    for (size_t done = 0; done < n; done += CHUNK) {
        size_t m = n - done < CHUNK ? n - done : CHUNK;
        for (size_t i = 0; i < m; i++)
            buffer[i] = element == 0 ? ((const fmi2Real *)in)[done + i]
                        : element == 1 ? (double)((const fmi2Integer *)in)[done + i]
                                       : (double)(((const fmi2Boolean *)in)[done + i] != fmi2False);
        Status status = instance_set(inst, vr + done, m, kind, type, buffer);
        if (status != STATUS_OK)
            return STATUS2[status];
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    INSTANCE(c);
    return get(inst, vr, n, KIND_REAL, "Real", value, 0);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[])
{
    INSTANCE(c);
    return get(inst, vr, n, KIND_INTEGER, "Integer", value, 1);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[])
{
    INSTANCE(c);
    return get(inst, vr, n, KIND_BOOLEAN, "Boolean", value, 2);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[])
{
    INSTANCE(c);
    (void)value;
    if (n == 0)
        return fmi2OK;
    return STATUS2[misuse(inst, "getString: value reference %u is not a String (this FMU has none)", vr[0])];
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    INSTANCE(c);
    return set(inst, vr, n, KIND_REAL, "Real", value, 0);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[])
{
    INSTANCE(c);
    return set(inst, vr, n, KIND_INTEGER, "Integer", value, 1);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[])
{
    INSTANCE(c);
    return set(inst, vr, n, KIND_BOOLEAN, "Boolean", value, 2);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[])
{
    INSTANCE(c);
    (void)value;
    if (n == 0)
        return fmi2OK;
    return STATUS2[misuse(inst, "setString: value reference %u is not a String (this FMU has none)", vr[0])];
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    INSTANCE(c);
    return STATUS2[instance_get_state(inst, state)];
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    INSTANCE(c);
    return STATUS2[instance_set_state(inst, state)];
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    INSTANCE(c);
    return STATUS2[instance_free_state(inst, state)];
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    INSTANCE(c);
    return STATUS2[instance_serialized_size(inst, state, size)];
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    INSTANCE(c);
    return STATUS2[instance_serialize(inst, state, (char *)bytes, size)];
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    INSTANCE(c);
    return STATUS2[instance_deserialize(inst, (const char *)bytes, size, state)];
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference unknown[], size_t n_unknown,
                                        const fmi2ValueReference known[], size_t n_known, const fmi2Real dv_known[],
                                        fmi2Real dv_unknown[])
{
    INSTANCE(c);
    (void)unknown, (void)n_unknown, (void)known, (void)n_known, (void)dv_known, (void)dv_unknown;
    return STATUS2[misuse(inst, "getDirectionalDerivative is not provided (providesDirectionalDerivative=false)")];
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    INSTANCE(c);
    if (inst->phase != PHASE_STEP && inst->phase != PHASE_INITIALIZATION)
        return STATUS2[misuse(inst, "setRealInputDerivatives called outside initialisation and step mode")];
    return STATUS2[instance_set_derivatives(inst, vr, n, order, value)];
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{
    INSTANCE(c);
    (void)vr, (void)n, (void)order, (void)value;
    return STATUS2[misuse(inst, "getRealOutputDerivatives is not provided (maxOutputDerivativeOrder=0)")];
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    INSTANCE(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    return STATUS2[instance_do_step(inst, t, h)];
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    INSTANCE(c);
    return STATUS2[misuse(inst, "cancelStep: doStep always completes before it returns")];
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    INSTANCE(c);
    (void)value;
    return STATUS2[misuse(inst, "getStatus(%d): doStep always completes before it returns", (int)s)];
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    INSTANCE(c);
    if (s != fmi2LastSuccessfulTime || !value)
        return STATUS2[misuse(inst, "getRealStatus(%d): only fmi2LastSuccessfulTime is provided", (int)s)];
    *value = inst->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    INSTANCE(c);
    (void)value;
    return STATUS2[misuse(inst, "getIntegerStatus(%d) is not provided", (int)s)];
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    INSTANCE(c);
    if (s == fmi2Terminated && value) {
        *value = fmi2False;
        return fmi2OK;
    }
    return STATUS2[misuse(inst, "getBooleanStatus(%d): only fmi2Terminated is provided", (int)s)];
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    INSTANCE(c);
    (void)value;
    return STATUS2[misuse(inst, "getStringStatus(%d) is not provided", (int)s)];
}
