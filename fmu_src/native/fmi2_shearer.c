/* The FMI 2.0 front of the native CoalShearer FMU: argument shapes, the life cycle and
   FMI 2.0's types and logger, over the version-neutral instance layer (shearer_instance.h),
   which holds the variables, checks, doStep and FMU states and explains every refusal.

   Where pythonfmu cannot return a status (invalid parameters, calls out of order, fixed
   parameters set late) this FMU returns fmi2Error, as FMI intends. An instance is Model
   Exchange or co-simulation, as fmi2Instantiate asked. The calls allowed in each state are
   FMI 2.0's for its interface (shearer_core/lifecycle.py, generated into fmi2_lifecycle.h:
   the masks are this front's, FMI 3.0's state machine is another): every exported
   function starts with ENTER, which refuses a pointer that is no live instance of ours
   (the registry: never read through a freed one) and a call outside its states.
   Portable C99. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "shearer_instance.h"
#include "fmi2_lifecycle.h"
#include "fmi2_registry.h"
#include "fmi2_log_filter.h"
#include "fmi2_status_queries.h"
#include "fmi2_entry.h"

#define COMPONENT_MAGIC 0x53484541u   /* marks a live Component */

/* What an fmi2Component points to: the instance and the host's logging. */
typedef struct {
    uint32_t magic;
    Instance core;
    char *name;
    HostLog host;                   /* the host's logger and settings (fmi2_entry.h) */
    int refusing;                   /* 1 while the life cycle refuses a call (its line is no reason) */
    char last_error[640];           /* the last error's message: why the instance is in the error state */
} Component;

/* The instance's logger: to the host, if its logging settings want it (fmi2_entry.h). */
static void to_host(void *context, InstanceStatus status, const char *text)
{
    Component *c = (Component *)context;
    if (status >= INSTANCE_ERROR && !c->refusing) snprintf(c->last_error, sizeof c->last_error, "%s", text);
    host_log(&c->host, (fmi2Status)status, NULL, text);
}

static Registry live_components;

static Component *component_of(fmi2Component c)
{
    Component *k = (Component *)c;
    return registry_has(&live_components, k) && k->magic == COMPONENT_MAGIC ? k : NULL;
}

/* 1 if the instance's state allows `function` (mask, from the life-cycle table); else logged, and
   the instance is in the error state (FMI 2.0: any fmi2Error; lifecycle.error_moves). */
static int allowed(Component *k, int mask, const char *function, const char *states)
{
    Instance *m = &k->core;
    char text[1200];
    const char *why = m->s.mode != ST_ERROR ? "" : k->last_error[0] ? k->last_error : m->s.init_error;
    int mode = m->s.mode;
    if (entry_allowed(&mode, mask, function, states, why, text, sizeof text)) return 1;
    k->refusing = 1;
    instance_log(m, INSTANCE_ERROR, "%s", text);
    k->refusing = 0;
    m->s.mode = mode;
    return 0;
}

static fmi2Status moved(Instance *m, int to, fmi2Status status)
{
    if (to != ST_RESTORED) m->s.mode = to;
    return status;
}

/* F's mask and allowed states in the table of m's interface */
#define MASK_OF(m, F) ((m)->s.model_exchange ? ME_MASK_##F : MASK_##F)
#define ALLOWED_TEXT_OF(m, F) ((m)->s.model_exchange ? ME_ALLOWED_TEXT_##F : ALLOWED_TEXT_##F)

/* The first lines of every exported function F: k the live component c, m its instance, in a
   state F is allowed in. */
#define ENTER(F) \
    Component *k = component_of(c); \
    if (!k || !allowed(k, MASK_OF(&k->core, F), #F, ALLOWED_TEXT_OF(&k->core, F))) return fmi2Error; \
    Instance *const m = &k->core; \
    (void)m
/* Return the status of `call`, the instance moved to the state the table says F leaves. */
#define LEAVE(F, call) \
    do { \
        const fmi2Status status_ = (fmi2Status)(call); \
        return moved(m, m->s.model_exchange ? LIFECYCLE_AFTER_ME(F, m->s.mode, status_) \
                                            : LIFECYCLE_AFTER(F, m->s.mode, status_), status_); \
    } while (0)

/* -- creation, logging, life cycle ---------------------------------------------------------- */

/* fmi2GetTypesPlatform, fmi2GetVersion, fmi2SetDebugLogging: the shim's too */
#define ENTRY_HOST_LOG (&k->host)
#define ENTRY_LOG_ERROR(...) instance_log(m, INSTANCE_ERROR, __VA_ARGS__)
#define FMI2_ENTRY_FUNCTIONS
#include "fmi2_entry.h"

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                          fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation;   /* nothing is read from resources/ */
    (void)visible;
    if (!functions) return NULL;
    Component probe;   /* logs before the instance exists */
    memset(&probe, 0, sizeof probe);
    host_log_init(&probe.host, functions, instanceName ? instanceName : "?", fmi2False);
    probe.core.log = to_host;
    probe.core.log_context = &probe;
    if (!instanceName || !*instanceName) {
        instance_log(&probe.core, INSTANCE_ERROR, "fmi2Instantiate: instanceName must be a non-empty string");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange) {
        instance_log(&probe.core, INSTANCE_ERROR, "fmi2Instantiate: fmuType %d is neither fmi2ModelExchange (%d) nor "
                     "fmi2CoSimulation (%d)", (int)fmuType, (int)fmi2ModelExchange, (int)fmi2CoSimulation);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, INSTANTIATION_TOKEN) != 0) {
        instance_log(&probe.core, INSTANCE_ERROR, "fmi2Instantiate: GUID %s is not this FMU's %s",
                     fmuGUID ? fmuGUID : "NULL", INSTANTIATION_TOKEN);
        return NULL;
    }
    Component *k = calloc(1, sizeof *k);
    char *name = malloc(strlen(instanceName) + 1);
    if (!k || !name) {
        free(k);
        free(name);
        instance_log(&probe.core, INSTANCE_FATAL, "fmi2Instantiate: out of memory");
        return NULL;
    }
    strcpy(name, instanceName);
    k->magic = COMPONENT_MAGIC;
    k->name = name;
    host_log_init(&k->host, functions, name, loggingOn);
    instance_init(&k->core, to_host, k);
    k->core.s.model_exchange = fmuType == fmi2ModelExchange;
    k->core.s.mode = k->core.s.model_exchange ? ME_ON_OK_fmi2Instantiate : ON_OK_fmi2Instantiate;
    if (!registry_add(&live_components, k)) {
        free(k);
        free(name);
        instance_log(&probe.core, INSTANCE_FATAL, "fmi2Instantiate: out of memory");
        return NULL;
    }
    instance_log(&k->core, INSTANCE_OK,
                 "%s %s, sources %s: native FMU, %s, the generated C doStep (%d variables)", MODEL_IDENTIFIER,
                 TOOL_VERSION, INSTANTIATION_TOKEN, k->core.s.model_exchange ? "Model Exchange" : "co-simulation",
                 N_VARIABLES);
    return k;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c)
{
    Component *k = component_of(c);   /* a second free, or a pointer never ours: not live, ignored */
    if (!k || !allowed(k, MASK_OF(&k->core, fmi2FreeInstance), "fmi2FreeInstance",
                       ALLOWED_TEXT_OF(&k->core, fmi2FreeInstance)))
        return;
    if (!registry_remove(&live_components, k)) return;
    free_unregistered(k, &k->magic, k->name);
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ENTER(fmi2SetupExperiment);
    (void)toleranceDefined, (void)tolerance;   /* fixed-step RK4 */
    LEAVE(fmi2SetupExperiment, instance_set_experiment(m, startTime, stopTimeDefined != fmi2False, stopTime,
                                               "fmi2SetupExperiment"));
}

LIFE_CYCLE_FUNCTION(FMI2_Export, fmi2Status, fmi2Component c, fmi2EnterInitializationMode)

/* Invalid parameters or initial state: fmi2Error (the error state), the reason logged and
   repeated by every call refused in that state until fmi2Reset. */
FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ENTER(fmi2ExitInitializationMode);
    LEAVE(fmi2ExitInitializationMode, instance_exit_initialization(m));
}

LIFE_CYCLE_FUNCTION(FMI2_Export, fmi2Status, fmi2Component c, fmi2Terminate)

FMI2_Export fmi2Status fmi2Reset(fmi2Component c)
{
    ENTER(fmi2Reset);
    instance_reset(m);
    k->last_error[0] = '\0';
    m->s.mode = m->s.model_exchange ? ME_ON_OK_fmi2Instantiate : ON_OK_fmi2Instantiate;
    LEAVE(fmi2Reset, fmi2OK);
}

/* -- variables -------------------------------------------------------------------------------- */

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
FORWARD_TO_INSTANCE(fmi2GetReal, instance_get_reals, vr, nvr, value)

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[])
FORWARD_TO_INSTANCE(fmi2SetReal, instance_set_reals, vr, nvr, value)

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Boolean value[])
{
    ENTER(fmi2GetBoolean);
    if (!instance_arrays_given(m, vr, nvr, value, "fmi2GetBoolean")) LEAVE(fmi2GetBoolean, fmi2Error);
    for (size_t i = 0; i < nvr; i++) {
        int b = 0;
        if (instance_get_boolean(m, vr[i], &b, "fmi2GetBoolean") != INSTANCE_OK) LEAVE(fmi2GetBoolean, fmi2Error);
        value[i] = b ? fmi2True : fmi2False;
    }
    LEAVE(fmi2GetBoolean, fmi2OK);
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Boolean value[])
{
    ENTER(fmi2SetBoolean);
    fmi2Status status = fmi2OK;
    if (!instance_arrays_given(m, vr, nvr, value, "fmi2SetBoolean")) LEAVE(fmi2SetBoolean, fmi2Error);
    for (size_t i = 0; i < nvr; i++)   /* every value checked first: a refused call sets none */
        if (!instance_settable(m, vr[i], value[i] != fmi2False, T_BOOLEAN, "fmi2SetBoolean")) status = fmi2Error;
    for (size_t i = 0; i < nvr && status == fmi2OK; i++)
        instance_set_boolean(m, vr[i], value[i] != fmi2False, "fmi2SetBoolean");
    LEAVE(fmi2SetBoolean, status);
}

/* CoalShearer has no Integer or String variable: any value reference is refused
   (fmi2GetInteger, fmi2SetInteger, fmi2GetString, fmi2SetString; as the FMI 3.0 front's
   NO_VARIABLES_OF_TYPE). */
#define NO_VARIABLES_OF_TYPE(T, VALUE_TYPE, KIND)                                                              \
    FMI2_Export fmi2Status fmi2Get##T(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,             \
                                      VALUE_TYPE value[])                                                     \
    FORWARD_TO_INSTANCE(fmi2Get##T, instance_no_variable_of_type, vr, nvr, value, KIND)                       \
    FMI2_Export fmi2Status fmi2Set##T(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,             \
                                      const VALUE_TYPE value[])                                               \
    FORWARD_TO_INSTANCE(fmi2Set##T, instance_no_variable_of_type, vr, nvr, value, KIND)
NO_VARIABLES_OF_TYPE(Integer, fmi2Integer, T_INTEGER)
NO_VARIABLES_OF_TYPE(String, fmi2String, T_STRING)
#undef NO_VARIABLES_OF_TYPE

/* -- the step --------------------------------------------------------------------------------- */

/* A refused step is fmi2Discard with the state kept: the instance is then stepFailed until
   fmi2SetFMUstate or fmi2Reset. */
FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER(fmi2DoStep);
    LEAVE(fmi2DoStep, instance_do_step(m, currentCommunicationPoint, communicationStepSize));
}

/* Allowed only while a step is pending (stepInProgress), which this FMU never has:
   ENTER always refuses it with fmi2Error. */
FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c)
{
    ENTER(fmi2CancelStep);
    LEAVE(fmi2CancelStep, fmi2Error);
}

/* The status queries: one answer for every FMI 2.0 FMU of the project (fmi2_status_queries.h). */
static fmi2Status status_answer(Instance *m, StatusQuery query, fmi2StatusKind s, void *value)
{
    char why[400];
    const fmi2Status status = status_query(query, s, value, &m->s.time, why, sizeof why);
    if (status != fmi2OK) instance_log(m, (InstanceStatus)status, "%s", why);
    return status;
}

/* fmi2GetStatus, fmi2GetRealStatus, ...: the shim's too; a refusal moves as the table says */
#define FMI2_STATUS_FUNCTIONS
#include "fmi2_status_queries.h"

static fmi2Status not_provided(Instance *m, const char *function, const char *why)
{
    instance_log(m, INSTANCE_ERROR, "%s is not provided: %s", function, why);
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[], const fmi2Real value[])
FORWARD_TO_INSTANCE(fmi2SetRealInputDerivatives, instance_set_input_derivatives, vr, nvr, order, value)

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[], fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    ENTER(fmi2GetRealOutputDerivatives);
    LEAVE(fmi2GetRealOutputDerivatives,
          not_provided(m, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0"));
}

/* Exact (the generated Jacobian), in every state FMI 2.0 allows it in: outputs and state
   derivatives by states and inputs (instance_get_directional_derivative). */
FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[])
FORWARD_TO_INSTANCE(fmi2GetDirectionalDerivative, instance_get_directional_derivative,
                    vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown)

/* -- FMU state -------------------------------------------------------------------------------- */

/* Only states an FMU state can hold in the instance's FMI 2.0 life cycle are deserialized. */
FMU_STATE_FUNCTIONS(FMI2_Export, fmi2Status, fmi2Component c, fmi2FMUstate, fmi2Byte,
                    fmi2GetFMUstate, fmi2SetFMUstate, fmi2FreeFMUstate, fmi2SerializedFMUstateSize,
                    fmi2SerializeFMUstate, fmi2DeSerializeFMUstate, m->s.model_exchange ? ME_ST_SAVABLE : ST_SAVABLE)

/* -- Model Exchange ------------------------------------------------------------------------------
   No events: the loads and the port are continuous inputs and nothing in the model switches, so
   there are no event indicators, no time events, and an event iteration needs no new discrete
   states. */

LIFE_CYCLE_FUNCTION(FMI2_Export, fmi2Status, fmi2Component c, fmi2EnterEventMode)

FMI2_Export fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo)
{
    ENTER(fmi2NewDiscreteStates);
    if (!eventInfo) {
        instance_log(m, INSTANCE_ERROR, "fmi2NewDiscreteStates: eventInfo is NULL");
        LEAVE(fmi2NewDiscreteStates, fmi2Error);
    }
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    LEAVE(fmi2NewDiscreteStates, fmi2OK);
}

LIFE_CYCLE_FUNCTION(FMI2_Export, fmi2Status, fmi2Component c, fmi2EnterContinuousTimeMode)

FMI2_Export fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER(fmi2CompletedIntegratorStep);
    if (!enterEventMode || !terminateSimulation) {
        instance_log(m, INSTANCE_ERROR, "fmi2CompletedIntegratorStep: %s is NULL",
                     enterEventMode ? "terminateSimulation" : "enterEventMode");
        LEAVE(fmi2CompletedIntegratorStep, fmi2Error);
    }
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    LEAVE(fmi2CompletedIntegratorStep, fmi2OK);
}

FMI2_Export fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    ENTER(fmi2SetTime);
    if (m->s.mode == ST_EVENT_MODE) {   /* the table's footnote 8: in eventMode only without continuous states */
        instance_log(m, INSTANCE_ERROR, "fmi2SetTime is not allowed in eventMode for an FMU with continuous states "
                     "(%s has %d): call it in continuousTimeMode", MODEL_IDENTIFIER, SHEARER_N_STATES);
        LEAVE(fmi2SetTime, fmi2Error);
    }
    LEAVE(fmi2SetTime, instance_set_time(m, time, "fmi2SetTime"));
}

ME_ARRAY_FUNCTIONS(FMI2_Export, fmi2Status, fmi2Component c, fmi2Real, fmi2SetContinuousStates,
                   fmi2GetContinuousStates, fmi2GetDerivatives, fmi2GetNominalsOfContinuousStates,
                   fmi2GetEventIndicators)
