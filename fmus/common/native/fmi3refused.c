/* The FMI 3.0 calls this FMU refuses with fmi3Error and a message naming the call: the variable
 * types it has none of, clocks, derivatives, model exchange, scheduled execution, events and
 * configuration mode (fmi3.c has the rest). */
#include "fmi3glue.h"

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
