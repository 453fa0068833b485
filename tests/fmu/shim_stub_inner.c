/* A stand-in for pythonfmu's library behind the shim (tests/fmu/test_shim_windows.py):
   every fmi2 function the shim looks up, accepting every call as pythonfmu 0.7 does (no
   life cycle of its own), so that what a host is refused is the shim's doing. fmi2GetReal
   answers vr + 0.5; fmi2DoStep logs the step through the shim's logger. Built for
   x86_64-windows (run under Wine) and x86_64-linux, as <model>_pythonfmu.dll/.so. */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    fmi2CallbackFunctions callbacks;
    char name[64];
} Stub;

static int token;   /* what FMU states point at */

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Stub *s = calloc(1, sizeof *s);
    (void)fmuType, (void)fmuGUID, (void)fmuResourceLocation, (void)visible, (void)loggingOn;
    if (!s) return NULL;
    s->callbacks = *functions;
    strncpy(s->name, instanceName ? instanceName : "?", sizeof s->name - 1);
    return s;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) { free(c); }

#define ACCEPT(F, ...) \
    FMI2_Export fmi2Status fmi2##F(fmi2Component c, __VA_ARGS__) { (void)c; return fmi2OK; }
FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real d, fmi2Boolean e,
                                           fmi2Real f)
{
    (void)c, (void)a, (void)b, (void)d, (void)e, (void)f;
    return fmi2OK;
}
FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
FMI2_Export fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2OK; }

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    (void)c;
    for (size_t i = 0; i < n; i++) value[i] = vr[i] + 0.5;
    return fmi2OK;
}
FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
    (void)c, (void)vr, (void)n, (void)v;
    return fmi2OK;
}
FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{
    (void)c, (void)vr, (void)n, (void)v;
    return fmi2OK;
}
FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{
    (void)c, (void)vr, (void)n, (void)v;
    return fmi2OK;
}
ACCEPT(SetReal, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
ACCEPT(SetInteger, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
ACCEPT(SetBoolean, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
ACCEPT(SetString, const fmi2ValueReference vr[], size_t n, const fmi2String v[])

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    (void)c;
    *state = &token;
    return fmi2OK;
}
ACCEPT(SetFMUstate, fmi2FMUstate state)
ACCEPT(FreeFMUstate, fmi2FMUstate *state)
FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    (void)c, (void)state;
    *size = 0;
    return fmi2OK;
}
ACCEPT(SerializeFMUstate, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                               fmi2FMUstate *state)
{
    (void)c, (void)bytes, (void)size;
    *state = &token;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set)
{
    Stub *s = (Stub *)c;
    (void)t, (void)h, (void)no_set;
    s->callbacks.logger(s->callbacks.componentEnvironment, s->name, fmi2OK, "logAll", "stub: stepped");
    return fmi2OK;
}
ACCEPT(GetRealStatus, const fmi2StatusKind k, fmi2Real *v)
ACCEPT(GetIntegerStatus, const fmi2StatusKind k, fmi2Integer *v)
ACCEPT(GetBooleanStatus, const fmi2StatusKind k, fmi2Boolean *v)
ACCEPT(GetStringStatus, const fmi2StatusKind k, fmi2String *v)
