/* The FMI 3.0 front of the native CoalShearer FMU: argument shapes, FMI 3.0's life cycle
   and types and logger, over the same version-neutral instance layer as the FMI 2.0 front
   (shearer_instance.h: variables, checks, doStep, FMU states, every refusal explained), as
   the Modelica Reference-FMUs put one model behind fmi2Functions.c and fmi3Functions.c.

   The calls allowed in each state are FMI 3.0's (shearer_core/lifecycle_fmi3.py, generated
   into fmi3_config.h): every exported function starts with ENTER, which refuses a pointer
   that is no live instance of ours (the registry: never read through a freed one), a call
   outside its states and a function of the other interface type. As FMI 3.0 says, any
   fmi3Error leaves the instance terminated and fmi3Discard changes nothing.

   What differs from FMI 2.0 and is handled here, not in the instance:
   - the independent variable `time` (value reference VR_TIME, after the FMI 2.0 ones);
   - Float64/Boolean arrays with nValues (all variables are scalars: nValues = nvr);
   - fmi3EnterInitializationMode carries the start and stop times: a step past the stop
     time is fmi3Error;
   - no event mode in co-simulation (hasEventMode = false), no clocks, no structural
     parameters: those functions refuse, saying why;
   - intermediate update (providesIntermediateUpdate): with an intermediateUpdate callback and
     requiredIntermediateVariables (of the inputs the doStep reads at its stages: f1..f4,
     F_cyl1, F_cyl2), fmi3DoStep calls it at every RK4 stage time after the step's start in
     intermediateUpdateMode, where the importer sets those inputs; it gets no intermediate
     outputs (intermediateVariableGetAllowed = false) and no early return.
   Portable C99. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* the standard's fmi3FunctionTypes.h declares two callbacks with `()`, which clang reports */
#if defined(__clang__)
#pragma clang diagnostic push
#pragma clang diagnostic ignored "-Wstrict-prototypes"
#endif
#include "fmi3Functions.h"
#if defined(__clang__)
#pragma clang diagnostic pop
#endif
#include "shearer_instance.h"
#include "fmi3_config.h"
#include "fmi2_registry.h"

/* fmi2_log_filter.h is the one body of the logging settings (shared with the FMI 2.0 front
   and the shim); FMI 3.0's statuses, Booleans and strings have FMI 2.0's values and meaning,
   so it is read with FMI 2.0's names bound to them. */
typedef fmi3Status fmi2Status;
typedef fmi3Boolean fmi2Boolean;
typedef fmi3String fmi2String;
#define fmi2OK fmi3OK
#define fmi2Warning fmi3Warning
#define fmi2Discard fmi3Discard
#define fmi2Error fmi3Error
#define fmi2Fatal fmi3Fatal
#define fmi2False fmi3False
#include "fmi2_log_filter.h"

#define COMPONENT_MAGIC 0x53484633u   /* marks a live Component ("SHF3") */

/* What an fmi3Instance points to: the instance, its interface type and the host's logging. */
typedef struct {
    uint32_t magic;
    Instance core;
    int interface;                  /* IF_ME or IF_CS (fmi3_config.h) */
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment environment;
    int logging_on;
    unsigned categories;            /* bit i: LOG_CATEGORIES[i] enabled */
    fmi3IntermediateUpdateCallback intermediate_update;   /* NULL, or the importer's (CS) */
    int in_callback;                /* 1 while intermediate_update runs (inside fmi3DoStep) */
    int after_callback;             /* 0, or the state (terminated, fatal) a call in it asked for */
    unsigned char intermediate[N_VARIABLES];   /* 1: a requiredIntermediateVariable */
    size_t n_intermediate;
} Component;

/* The states an FMU state of each interface type can be in (ST_SAVABLE less the other's modes). */
#define ME_SAVABLE (ST_SAVABLE & ~ST_STEP_MODE)
#define CS_SAVABLE (ST_SAVABLE & ~(ST_EVENT_MODE | ST_CONTINUOUS_TIME_MODE))

static void to_host(void *context, InstanceStatus status, const char *text)
{
    const Component *k = (const Component *)context;
    if (!k->logger || !log_wanted_fmi3(k->logging_on, k->categories, (fmi3Status)status)) return;
    k->logger(k->environment, (fmi3Status)status, LOG_CATEGORIES[category_of((fmi3Status)status)], text);
}

static Registry live_components;

static Component *component_of(fmi3Instance instance)
{
    Component *k = (Component *)instance;
    return registry_has(&live_components, k) && k->magic == COMPONENT_MAGIC ? k : NULL;
}

static const char *interface_name(int interface)
{
    return interface == IF_ME ? "Model Exchange" : "Co-Simulation";
}

/* The instance is terminated (or fatal). Inside the intermediate update callback it stays in
   intermediateUpdateMode until the callback returns (its fmi3DoStep is running below: nothing
   allowed only in terminated, fmi3FreeInstance, fmi3Reset, fmi3SetFMUState, may run under it),
   and the step then ends in that state. */
static void ended(Component *k, int to)
{
    if (!k->in_callback) k->core.s.mode = to;
    else if (k->after_callback != ST_FATAL) k->after_callback = to;
}

/* 1 if the instance's state and interface type allow `function`; else logged, and the
   instance is terminated (FMI 3.0: a call not allowed is fmi3Error, and fmi3Error terminates). */
static int allowed(Component *k, int mask, int interfaces, const char *function, const char *states)
{
    Instance *m = &k->core;
    if ((m->s.mode & mask) && (interfaces & k->interface)) return 1;
    if (!(interfaces & k->interface))
        instance_log(m, INSTANCE_ERROR, "%s is not a %s function (this instance is %s)", function,
                     interface_name(interfaces), interface_name(k->interface));
    else
        instance_log(m, INSTANCE_ERROR, "%s is not allowed in state %s (FMI 3.0 allows it in: %s)%s%s", function,
                     lifecycle_state_name(m->s.mode), states, m->s.init_error[0] ? "; " : "", m->s.init_error);
    if (m->s.mode != ST_FATAL) ended(k, ST_AFTER_ERROR);   /* any fmi3Error (lifecycle.error_moves) */
    return 0;
}

static fmi3Status moved(Component *k, int to, fmi3Status status)
{
    if (to == ST_INITIALIZED) to = k->interface == IF_ME ? ST_EVENT_MODE : ST_STEP_MODE;
    if (k->in_callback && (to == ST_TERMINATED || to == ST_FATAL)) ended(k, to);
    else if (to != ST_RESTORED) k->core.s.mode = to;
    return status;
}

/* The first lines of every exported function F: k the live component, m its instance, in a
   state F is allowed in. */
#define ENTER(F) \
    Component *k = component_of(instance); \
    if (!k || !allowed(k, MASK_##F, IFACE_##F, #F, ALLOWED_TEXT_##F)) return fmi3Error; \
    Instance *const m = &k->core; \
    (void)m
/* Return the status of `call`, the instance moved to the state the table says F leaves. */
#define LEAVE(F, call) \
    do { \
        const fmi3Status status_ = (fmi3Status)(call); \
        return moved(k, LIFECYCLE_AFTER(F, m->s.mode, status_), status_); \
    } while (0)

static fmi3Status refused(Instance *m, const char *function, const char *why)
{
    instance_log(m, INSTANCE_ERROR, "%s: %s", function, why);
    return fmi3Error;
}

/* -- creation, logging, life cycle ---------------------------------------------------------- */

FMI3_Export const char *fmi3GetVersion(void) { return fmi3Version; }

static fmi3Instance instantiate(int interface, fmi3String instanceName, fmi3String token,
                                fmi3Boolean loggingOn, fmi3InstanceEnvironment environment,
                                fmi3LogMessageCallback logMessage, const char *function)
{
    Component probe;   /* logs before the instance exists */
    memset(&probe, 0, sizeof probe);
    probe.logger = logMessage;
    probe.environment = environment;
    probe.categories = ~0u;
    probe.logging_on = loggingOn != fmi3False;
    probe.core.log = to_host;
    probe.core.log_context = &probe;
    if (!instanceName || !*instanceName) {
        instance_log(&probe.core, INSTANCE_ERROR, "%s: instanceName must be a non-empty string", function);
        return NULL;
    }
    if (!token || strcmp(token, INSTANTIATION_TOKEN) != 0) {
        instance_log(&probe.core, INSTANCE_ERROR, "%s: instantiationToken %s is not this FMU's %s", function,
                     token ? token : "NULL", INSTANTIATION_TOKEN);
        return NULL;
    }
    Component *k = calloc(1, sizeof *k);
    if (!k) {
        instance_log(&probe.core, INSTANCE_FATAL, "%s: out of memory", function);
        return NULL;
    }
    k->magic = COMPONENT_MAGIC;
    k->interface = interface;
    k->logger = logMessage;
    k->environment = environment;
    k->logging_on = loggingOn != fmi3False;
    k->categories = ~0u;
    instance_init(&k->core, to_host, k);
    k->core.s.model_exchange = interface == IF_ME;   /* the instance's outputs follow its states in ME */
    k->core.s.mode = ST_INSTANTIATED;
    if (!registry_add(&live_components, k)) {
        free(k);
        instance_log(&probe.core, INSTANCE_FATAL, "%s: out of memory", function);
        return NULL;
    }
    instance_log(&k->core, INSTANCE_OK,
                 "%s %s, sources %s: native FMU, FMI 3.0 %s, the generated C doStep (%d variables)", MODEL_IDENTIFIER,
                 TOOL_VERSION, INSTANTIATION_TOKEN, interface_name(interface), N_VARIABLES);
    return k;
}

/* 1 if vr is an input the doStep reads at its stages (intermediateUpdate="true" in the model
   description): f1..f4, F_cyl1, F_cyl2. */
static int intermediate_input(fmi3ValueReference vr)
{
    const fmi3ValueReference i = vr - VR_INPUTS;   /* unsigned: a vr below VR_INPUTS wraps past the inputs */
    return i < N_FMU_INPUTS && INPUT_SLOTS[i] < SHEARER_N_RATED;
}

/* 0 if the requiredIntermediateVariables are usable, else 1 and why. */
static int intermediate_variables_problem(const fmi3ValueReference vr[], size_t nvr,
                                          fmi3IntermediateUpdateCallback callback, char *why, size_t size)
{
    if (nvr == 0) return 0;
    if (!vr || !callback) {
        snprintf(why, size, "nRequiredIntermediateVariables = %lu, but %s is NULL", (unsigned long)nvr,
                 vr ? "intermediateUpdate" : "requiredIntermediateVariables");
        return 1;
    }
    for (size_t i = 0; i < nvr; i++) {
        if (intermediate_input(vr[i])) continue;
        if (vr[i] < N_VARIABLES)
            snprintf(why, size, "%s (value reference %u) has no intermediateUpdate: only the inputs f1..f4, F_cyl1, "
                     "F_cyl2 can be required intermediate variables", VARIABLES[vr[i]].name, (unsigned)vr[i]);
        else
            snprintf(why, size, "value reference %u in requiredIntermediateVariables is no variable of %s",
                     (unsigned)vr[i], MODEL_IDENTIFIER);
        return 1;
    }
    return 0;
}

FMI3_Export fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                                      fmi3String resourcePath, fmi3Boolean visible,
                                                      fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                                      fmi3LogMessageCallback logMessage)
{
    (void)resourcePath, (void)visible;   /* nothing is read from resources/ */
    return instantiate(IF_ME, instanceName, instantiationToken, loggingOn, instanceEnvironment, logMessage,
                       "fmi3InstantiateModelExchange");
}

FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                                     fmi3String resourcePath, fmi3Boolean visible,
                                                     fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                                     fmi3Boolean earlyReturnAllowed,
                                                     const fmi3ValueReference requiredIntermediateVariables[],
                                                     size_t nRequiredIntermediateVariables,
                                                     fmi3InstanceEnvironment instanceEnvironment,
                                                     fmi3LogMessageCallback logMessage,
                                                     fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)resourcePath, (void)visible, (void)earlyReturnAllowed;   /* never returns early */
    const char *function = "fmi3InstantiateCoSimulation";
    if (eventModeUsed) {
        if (logMessage && loggingOn)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       "fmi3InstantiateCoSimulation: " MODEL_IDENTIFIER " has no event mode "
                       "(hasEventMode=\"false\"): eventModeUsed must be false");
        return NULL;
    }
    char why[300];
    if (!intermediate_variables_problem(requiredIntermediateVariables, nRequiredIntermediateVariables,
                                        intermediateUpdate, why, sizeof why)) {
        Component *k = (Component *)instantiate(IF_CS, instanceName, instantiationToken, loggingOn,
                                                instanceEnvironment, logMessage, function);
        if (k && nRequiredIntermediateVariables > 0) {
            k->intermediate_update = intermediateUpdate;
            k->n_intermediate = nRequiredIntermediateVariables;
            for (size_t i = 0; i < nRequiredIntermediateVariables; i++)
                k->intermediate[requiredIntermediateVariables[i]] = 1;
        }
        return k;
    }
    if (logMessage && loggingOn) {
        char text[400];
        snprintf(text, sizeof text, "%s: %s", function, why);
        logMessage(instanceEnvironment, fmi3Error, "logStatusError", text);
    }
    return NULL;
}

FMI3_Export fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                                           fmi3String resourcePath, fmi3Boolean visible,
                                                           fmi3Boolean loggingOn,
                                                           fmi3InstanceEnvironment instanceEnvironment,
                                                           fmi3LogMessageCallback logMessage,
                                                           fmi3ClockUpdateCallback clockUpdate,
                                                           fmi3LockPreemptionCallback lockPreemption,
                                                           fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    if (logMessage && loggingOn)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: " MODEL_IDENTIFIER " has no <ScheduledExecution> interface");
    return NULL;
}

FMI3_Export void fmi3FreeInstance(fmi3Instance instance)
{
    Component *k = component_of(instance);   /* NULL, a second free, or a pointer never ours: ignored */
    if (!k) return;
    if (k->in_callback) {   /* its fmi3DoStep runs on below the callback */
        allowed(k, MASK_fmi3FreeInstance, IFACE_fmi3FreeInstance, "fmi3FreeInstance", ALLOWED_TEXT_fmi3FreeInstance);
        return;
    }
    if (!(k->core.s.mode & MASK_fmi3FreeInstance)) return;
    if (!registry_remove(&live_components, k)) return;
    free_unregistered(k, &k->magic, NULL);
}

FMI3_Export fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                                           const fmi3String categories[])
{
    ENTER(fmi3SetDebugLogging);
    char why[200];
    if (!log_filter_set(&k->logging_on, &k->categories, loggingOn, nCategories, categories, why, sizeof why))
        LEAVE(fmi3SetDebugLogging, refused(m, "fmi3SetDebugLogging", why));
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                                   fmi3Float64 tolerance, fmi3Float64 startTime,
                                                   fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    ENTER(fmi3EnterInitializationMode);
    (void)toleranceDefined, (void)tolerance;   /* fixed-step RK4 */
    LEAVE(fmi3EnterInitializationMode, instance_set_experiment(m, startTime, stopTimeDefined != fmi3False, stopTime,
                                                               "fmi3EnterInitializationMode"));
}

/* Invalid parameters or initial state: fmi3Error (terminated), the reason logged here and
   repeated by every call refused after it until fmi3Reset. */
FMI3_Export fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    ENTER(fmi3ExitInitializationMode);
    LEAVE(fmi3ExitInitializationMode, instance_exit_initialization(m));
}

/* Co-Simulation: allowed in stepMode only with eventModeUsed, which this FMU refuses. */
FMI3_Export fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    ENTER(fmi3EnterEventMode);
    if (k->interface == IF_CS)
        LEAVE(fmi3EnterEventMode, refused(m, "fmi3EnterEventMode", "this FMU has no event mode in Co-Simulation "
                                                                   "(hasEventMode=\"false\")"));
    LEAVE(fmi3EnterEventMode, fmi3OK);
}

LIFE_CYCLE_FUNCTION(FMI3_Export, fmi3Status, fmi3Instance instance, fmi3Terminate)

FMI3_Export fmi3Status fmi3Reset(fmi3Instance instance)
{
    ENTER(fmi3Reset);
    instance_reset(m);
    LEAVE(fmi3Reset, fmi3OK);
}

/* -- variables -------------------------------------------------------------------------------- */

/* Outside intermediateUpdateMode 1; in it, 1 only for a requiredIntermediateVariable (else logged). */
static int settable_in_intermediate_update(Component *k, fmi3ValueReference vr, const char *function)
{
    if (k->core.s.mode != ST_INTERMEDIATE_UPDATE_MODE || (vr < N_VARIABLES && k->intermediate[vr])) return 1;
    if (vr < N_VARIABLES)
        instance_log(&k->core, INSTANCE_ERROR, "%s: %s is not among the requiredIntermediateVariables: only those "
                     "are set in intermediateUpdateMode", function, VARIABLES[vr].name);
    else if (vr == VR_TIME)   /* fmi3SetFloat64's own refusal, said before its loop reaches it */
        instance_log(&k->core, INSTANCE_ERROR, "%s: time (the independent variable) cannot be set", function);
    else
        instance_log(&k->core, INSTANCE_ERROR, "%s: value reference %u is no variable of %s", function, (unsigned)vr,
                     MODEL_IDENTIFIER);
    return 0;
}

/* In intermediateUpdateMode 0 (logged): this FMU calls it with intermediateVariableGetAllowed = false. */
static int readable_now(Component *k, const char *function)
{
    if (k->core.s.mode != ST_INTERMEDIATE_UPDATE_MODE) return 1;
    instance_log(&k->core, INSTANCE_ERROR, "%s: no intermediate outputs (intermediateVariableGetAllowed = false): "
                 "the outputs are read at communication points", function);
    return 0;
}

/* Every variable is a scalar: nValues must equal nValueReferences. */
static int scalars(Instance *m, size_t nvr, size_t nValues, const char *function)
{
    if (nValues == nvr) return 1;
    instance_log(m, INSTANCE_ERROR, "%s: nValues = %lu, but the %lu value references are scalars (nValues = %lu)",
                 function, (unsigned long)nValues, (unsigned long)nvr, (unsigned long)nvr);
    return 0;
}

/* 1 if a typed get or set may read its arrays: nValues scalars, vr and values given (else logged). */
static int arrays_given(Instance *m, const fmi3ValueReference vr[], size_t nvr, const void *values, size_t nValues,
                        const char *function)
{
    return scalars(m, nvr, nValues, function) && instance_arrays_given(m, vr, nvr, values, function);
}

/* 1 if a typed get may read its arrays now: outside intermediateUpdateMode, nValues scalars, vr
   and values given (else logged). */
static int readable_arrays(Component *k, const fmi3ValueReference vr[], size_t nvr, const void *values,
                           size_t nValues, const char *function)
{
    return readable_now(k, function) && arrays_given(&k->core, vr, nvr, values, nValues, function);
}

/* 1 if a typed set may write its arrays now: nValues scalars, vr and values given, and in
   intermediateUpdateMode every vr a requiredIntermediateVariable (else logged). */
static int settable_arrays(Component *k, const fmi3ValueReference vr[], size_t nvr, const void *values,
                           size_t nValues, const char *function)
{
    if (!arrays_given(&k->core, vr, nvr, values, nValues, function)) return 0;
    for (size_t i = 0; i < nvr; i++)
        if (!settable_in_intermediate_update(k, vr[i], function)) return 0;
    return 1;
}

/* The first lines of a typed get or set F: ENTER(F), `function` F's name for the messages, and
   the standard's valueReferences, values and their sizes checked by `usable` (readable_arrays
   or settable_arrays), one entry for the four. */
#define ENTER_TYPED(F, usable) \
    ENTER(F); \
    const char *const function = #F; \
    if (!usable(k, valueReferences, nValueReferences, values, nValues, function)) LEAVE(F, fmi3Error)

static int holds_time(const fmi3ValueReference vr[], size_t nvr)
{
    for (size_t i = 0; i < nvr; i++)
        if (vr[i] == VR_TIME) return 1;
    return 0;
}

FMI3_Export fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    ENTER_TYPED(fmi3GetFloat64, readable_arrays);
    if (!holds_time(valueReferences, nValueReferences))
        LEAVE(fmi3GetFloat64, instance_get_reals(m, valueReferences, nValueReferences, values, function));
    for (size_t i = 0; i < nValueReferences; i++) {   /* the independent variable is the front's */
        if (valueReferences[i] == VR_TIME) values[i] = m->s.time;
        else if (instance_get_reals(m, &valueReferences[i], 1, &values[i], function) != INSTANCE_OK)
            LEAVE(fmi3GetFloat64, fmi3Error);
    }
    LEAVE(fmi3GetFloat64, fmi3OK);
}

FMI3_Export fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    ENTER_TYPED(fmi3SetFloat64, settable_arrays);
    for (size_t i = 0; i < nValueReferences; i++) {
        const fmi3ValueReference vr = valueReferences[i];
        if (vr == VR_TIME)
            LEAVE(fmi3SetFloat64, refused(m, function, "time (the independent variable) cannot be set"));
        if (m->s.mode == ST_CONTINUOUS_TIME_MODE && vr < N_VARIABLES && VARIABLES[vr].causality != C_INPUT) {
            instance_log(m, INSTANCE_ERROR, "%s: %s is no continuous input: only those are set in "
                         "continuousTimeMode", function, VARIABLES[vr].name);
            LEAVE(fmi3SetFloat64, fmi3Error);
        }
    }
    LEAVE(fmi3SetFloat64, instance_set_reals(m, valueReferences, nValueReferences, values, function));
}

FMI3_Export fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, fmi3Boolean values[], size_t nValues)
{
    ENTER_TYPED(fmi3GetBoolean, readable_arrays);
    for (size_t i = 0; i < nValueReferences; i++) {
        int b = 0;
        if (instance_get_boolean(m, valueReferences[i], &b, function) != INSTANCE_OK)
            LEAVE(fmi3GetBoolean, fmi3Error);
        values[i] = b ? fmi3True : fmi3False;
    }
    LEAVE(fmi3GetBoolean, fmi3OK);
}

FMI3_Export fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, const fmi3Boolean values[], size_t nValues)
{
    ENTER_TYPED(fmi3SetBoolean, settable_arrays);
    fmi3Status status = fmi3OK;
    for (size_t i = 0; i < nValueReferences; i++)   /* every value checked first: a refused call sets none */
        if (!instance_settable(m, valueReferences[i], values[i] != fmi3False, T_BOOLEAN, function))
            status = fmi3Error;
    for (size_t i = 0; i < nValueReferences && status == fmi3OK; i++)
        instance_set_boolean(m, valueReferences[i], values[i] != fmi3False, function);
    LEAVE(fmi3SetBoolean, status);
}

/* CoalShearer has Float64 and Boolean variables only: a value reference of any other type is
   refused (none: fmi3OK). */
static fmi3Status no_variable_of_type(Instance *m, const fmi3ValueReference vr[], size_t nvr, const char *type,
                                      const char *function)
{
    if (nvr == 0) return fmi3OK;
    if (!vr) return refused(m, function, "valueReferences is NULL");
    instance_log(m, INSTANCE_ERROR, "%s: value reference %u is no %s variable (%s has Float64 and Boolean "
                 "variables only)", function, (unsigned)vr[0], type, MODEL_IDENTIFIER);
    return fmi3Error;
}

#define NO_VARIABLES_OF_TYPE(T, VALUE_TYPE)                                                                        \
    FMI3_Export fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],          \
                                      size_t nValueReferences, VALUE_TYPE values[], size_t nValues)               \
    {                                                                                                             \
        ENTER(fmi3Get##T);                                                                                        \
        (void)values, (void)nValues;                                                                              \
        LEAVE(fmi3Get##T, no_variable_of_type(m, valueReferences, nValueReferences, #T, "fmi3Get" #T));           \
    }                                                                                                             \
    FMI3_Export fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],          \
                                      size_t nValueReferences, const VALUE_TYPE values[], size_t nValues)         \
    {                                                                                                             \
        ENTER(fmi3Set##T);                                                                                        \
        (void)values, (void)nValues;                                                                              \
        LEAVE(fmi3Set##T, no_variable_of_type(m, valueReferences, nValueReferences, #T, "fmi3Set" #T));           \
    }

NO_VARIABLES_OF_TYPE(Float32, fmi3Float32)
NO_VARIABLES_OF_TYPE(Int8, fmi3Int8)
NO_VARIABLES_OF_TYPE(UInt8, fmi3UInt8)
NO_VARIABLES_OF_TYPE(Int16, fmi3Int16)
NO_VARIABLES_OF_TYPE(UInt16, fmi3UInt16)
NO_VARIABLES_OF_TYPE(Int32, fmi3Int32)
NO_VARIABLES_OF_TYPE(UInt32, fmi3UInt32)
NO_VARIABLES_OF_TYPE(Int64, fmi3Int64)
NO_VARIABLES_OF_TYPE(UInt64, fmi3UInt64)
NO_VARIABLES_OF_TYPE(String, fmi3String)

FMI3_Export fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                     size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                                     size_t nValues)
{
    ENTER(fmi3GetBinary);
    (void)valueSizes, (void)values, (void)nValues;
    LEAVE(fmi3GetBinary, no_variable_of_type(m, valueReferences, nValueReferences, "Binary", "fmi3GetBinary"));
}

FMI3_Export fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                     size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[],
                                     size_t nValues)
{
    ENTER(fmi3SetBinary);
    (void)valueSizes, (void)values, (void)nValues;
    LEAVE(fmi3SetBinary, no_variable_of_type(m, valueReferences, nValueReferences, "Binary", "fmi3SetBinary"));
}

FMI3_Export fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, fmi3Clock values[])
{
    ENTER(fmi3GetClock);
    (void)values;
    LEAVE(fmi3GetClock, no_variable_of_type(m, valueReferences, nValueReferences, "Clock", "fmi3GetClock"));
}

FMI3_Export fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Clock values[])
{
    ENTER(fmi3SetClock);
    (void)values;
    LEAVE(fmi3SetClock, no_variable_of_type(m, valueReferences, nValueReferences, "Clock", "fmi3SetClock"));
}

/* -- dependencies: <ModelStructure>'s, from the same table (fmi3_config.h: RUNNING_UNKNOWNS after
   initialization, INITIAL_UNKNOWNS before it is left); every dependency is of kind "dependent",
   every variable a scalar (element index 0) ------------------------------------------------ */

/* The unknown's row of the table that holds now, else NULL (logged: no unknown now). */
static const UnknownDependencies *unknown_dependencies(Instance *m, fmi3ValueReference vr, const char *function)
{
    const int initial = !m->s.initialized;
    const UnknownDependencies *rows = initial ? INITIAL_UNKNOWNS : RUNNING_UNKNOWNS;
    const int n = initial ? N_INITIAL_UNKNOWNS : N_RUNNING_UNKNOWNS;
    for (int i = 0; i < n; i++)
        if (rows[i].vr == vr) return &rows[i];
    instance_log(m, INSTANCE_ERROR, "%s: value reference %u is no %s of the model structure (%s)", function,
                 (unsigned)vr, initial ? "InitialUnknown" : "Output or ContinuousStateDerivative",
                 vr < N_VARIABLES ? VARIABLES[vr].name : vr == VR_TIME ? "time" : "no variable");
    return NULL;
}

FMI3_Export fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                                           size_t *nDependencies)
{
    ENTER(fmi3GetNumberOfVariableDependencies);
    const char *function = "fmi3GetNumberOfVariableDependencies";
    if (!nDependencies) LEAVE(fmi3GetNumberOfVariableDependencies, refused(m, function, "nDependencies is NULL"));
    const UnknownDependencies *row = unknown_dependencies(m, valueReference, function);
    if (!row) LEAVE(fmi3GetNumberOfVariableDependencies, fmi3Error);
    *nDependencies = row->n;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                                   size_t elementIndicesOfDependent[],
                                                   fmi3ValueReference independents[],
                                                   size_t elementIndicesOfIndependents[],
                                                   fmi3DependencyKind dependencyKinds[], size_t nDependencies)
{
    ENTER(fmi3GetVariableDependencies);
    const char *function = "fmi3GetVariableDependencies";
    const UnknownDependencies *row = unknown_dependencies(m, dependent, function);
    if (!row) LEAVE(fmi3GetVariableDependencies, fmi3Error);
    if (nDependencies != row->n) {
        instance_log(m, INSTANCE_ERROR, "%s: nDependencies = %lu, but %s has %u (fmi3GetNumberOfVariableDependencies)",
                     function, (unsigned long)nDependencies, VARIABLES[dependent].name, row->n);
        LEAVE(fmi3GetVariableDependencies, fmi3Error);
    }
    if (nDependencies > 0 && (!elementIndicesOfDependent || !independents || !elementIndicesOfIndependents ||
                              !dependencyKinds))
        LEAVE(fmi3GetVariableDependencies, refused(m, function, "an output array is NULL with nDependencies > 0"));
    for (size_t i = 0; i < nDependencies; i++) {
        elementIndicesOfDependent[i] = 0;
        independents[i] = DEPENDENCY_KNOWNS[row->first + i];
        elementIndicesOfIndependents[i] = 0;
        dependencyKinds[i] = fmi3Dependent;
    }
    return fmi3OK;
}

/* -- FMU state (the instance's: the same bytes layout as FMI 2.0, this build's token) ----------- */

/* The instance refuses a state of the other interface type (Snapshot.model_exchange). */
FMU_STATE_FUNCTIONS(FMI3_Export, fmi3Status, fmi3Instance instance, fmi3FMUState, fmi3Byte,
                    fmi3GetFMUState, fmi3SetFMUState, fmi3FreeFMUState, fmi3SerializedFMUStateSize,
                    fmi3SerializeFMUState, fmi3DeserializeFMUState, k->interface == IF_ME ? ME_SAVABLE : CS_SAVABLE)

/* -- partial derivatives -------------------------------------------------------------------- */

FMI3_Export fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    ENTER(fmi3GetDirectionalDerivative);
    if (nSeed != nKnowns || nSensitivity != nUnknowns) {   /* every variable is a scalar */
        instance_log(m, INSTANCE_ERROR, "fmi3GetDirectionalDerivative: nSeed = %lu and nSensitivity = %lu, but the "
                     "%lu knowns and %lu unknowns are scalars", (unsigned long)nSeed, (unsigned long)nSensitivity,
                     (unsigned long)nKnowns, (unsigned long)nUnknowns);
        LEAVE(fmi3GetDirectionalDerivative, fmi3Error);
    }
    /* the instance's exact derivatives, about x itself (ME, a communication point); it names a
       value reference that is no unknown or known (time included) */
    LEAVE(fmi3GetDirectionalDerivative,
          instance_get_directional_derivative(m, unknowns, nUnknowns, knowns, nKnowns, seed, sensitivity,
                                              "fmi3GetDirectionalDerivative"));
}

FMI3_Export fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                                size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                                const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                                size_t nSensitivity)
{
    ENTER(fmi3GetAdjointDerivative);
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    LEAVE(fmi3GetAdjointDerivative, refused(m, "fmi3GetAdjointDerivative",
                                            "not provided (providesAdjointDerivatives is false)"));
}

/* -- configuration, clocks, discrete states: none in this model ------------------------------- */

FMI3_Export fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    ENTER(fmi3EnterConfigurationMode);
    LEAVE(fmi3EnterConfigurationMode, refused(m, "fmi3EnterConfigurationMode", "this FMU has no structural parameters"));
}

FMI3_Export fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    ENTER(fmi3ExitConfigurationMode);   /* never allowed: the configuration modes are never entered */
    return fmi3Error;
}

/* No clocks: every value reference is refused (none: fmi3OK). */
#define NO_CLOCKS(F, UNUSED)                                                                                   \
    {                                                                                                         \
        ENTER(F);                                                                                             \
        UNUSED;                                                                                               \
        LEAVE(F, no_variable_of_type(m, valueReferences, nValueReferences, "Clock", #F));                     \
    }
#define VR_ARGS fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences

FMI3_Export fmi3Status fmi3GetIntervalDecimal(VR_ARGS, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
NO_CLOCKS(fmi3GetIntervalDecimal, (void)intervals; (void)qualifiers)
FMI3_Export fmi3Status fmi3GetIntervalFraction(VR_ARGS, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                               fmi3IntervalQualifier qualifiers[])
NO_CLOCKS(fmi3GetIntervalFraction, (void)counters; (void)resolutions; (void)qualifiers)
FMI3_Export fmi3Status fmi3GetShiftDecimal(VR_ARGS, fmi3Float64 shifts[])
NO_CLOCKS(fmi3GetShiftDecimal, (void)shifts)
FMI3_Export fmi3Status fmi3GetShiftFraction(VR_ARGS, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
NO_CLOCKS(fmi3GetShiftFraction, (void)counters; (void)resolutions)
FMI3_Export fmi3Status fmi3SetIntervalDecimal(VR_ARGS, const fmi3Float64 intervals[])
NO_CLOCKS(fmi3SetIntervalDecimal, (void)intervals)
FMI3_Export fmi3Status fmi3SetIntervalFraction(VR_ARGS, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
NO_CLOCKS(fmi3SetIntervalFraction, (void)counters; (void)resolutions)
FMI3_Export fmi3Status fmi3SetShiftDecimal(VR_ARGS, const fmi3Float64 shifts[])
NO_CLOCKS(fmi3SetShiftDecimal, (void)shifts)
FMI3_Export fmi3Status fmi3SetShiftFraction(VR_ARGS, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
NO_CLOCKS(fmi3SetShiftFraction, (void)counters; (void)resolutions)

/* No discrete states, no events: nothing to evaluate or update. */
FMI3_Export fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    ENTER(fmi3EvaluateDiscreteStates);
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                                fmi3Boolean *terminateSimulation,
                                                fmi3Boolean *nominalsOfContinuousStatesChanged,
                                                fmi3Boolean *valuesOfContinuousStatesChanged,
                                                fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    ENTER(fmi3UpdateDiscreteStates);
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = fmi3False;
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = fmi3False;
    if (nextEventTimeDefined) *nextEventTimeDefined = fmi3False;
    if (nextEventTime) *nextEventTime = 0.0;
    return fmi3OK;
}

/* -- Model Exchange: the continuous states are the outputs u .. phi2_dot, no events ------------ */

LIFE_CYCLE_FUNCTION(FMI3_Export, fmi3Status, fmi3Instance instance, fmi3EnterContinuousTimeMode)

/* Nothing to do after an integrator step (needsCompletedIntegratorStep="false"); never an event. */
FMI3_Export fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER(fmi3CompletedIntegratorStep);
    if (!enterEventMode || !terminateSimulation)
        LEAVE(fmi3CompletedIntegratorStep, refused(m, "fmi3CompletedIntegratorStep",
                                                   "enterEventMode or terminateSimulation is NULL"));
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
FORWARD_TO_INSTANCE(fmi3SetTime, instance_set_time, time)

ME_ARRAY_FUNCTIONS(FMI3_Export, fmi3Status, fmi3Instance instance, fmi3Float64, fmi3SetContinuousStates,
                   fmi3GetContinuousStates, fmi3GetContinuousStateDerivatives, fmi3GetNominalsOfContinuousStates,
                   fmi3GetEventIndicators)

FMI3_Export fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    ENTER(fmi3GetNumberOfEventIndicators);
    if (!nEventIndicators)
        LEAVE(fmi3GetNumberOfEventIndicators, refused(m, "fmi3GetNumberOfEventIndicators", "nEventIndicators is NULL"));
    *nEventIndicators = N_EVENT_INDICATORS;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    ENTER(fmi3GetNumberOfContinuousStates);
    if (!nContinuousStates)
        LEAVE(fmi3GetNumberOfContinuousStates,
              refused(m, "fmi3GetNumberOfContinuousStates", "nContinuousStates is NULL"));
    *nContinuousStates = SHEARER_N_STATES;
    return fmi3OK;
}

/* -- Co-Simulation ---------------------------------------------------------------------------- */

/* Only from eventMode, which a Co-Simulation instance never enters. */
LIFE_CYCLE_FUNCTION(FMI3_Export, fmi3Status, fmi3Instance instance, fmi3EnterStepMode)

FMI3_Export fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                                size_t nValueReferences, const fmi3Int32 orders[],
                                                fmi3Float64 values[], size_t nValues)
{
    ENTER(fmi3GetOutputDerivatives);
    (void)valueReferences, (void)nValueReferences, (void)orders, (void)values, (void)nValues;
    LEAVE(fmi3GetOutputDerivatives, refused(m, "fmi3GetOutputDerivatives",
                                            "not provided (maxOutputDerivativeOrder is 0)"));
}

/* The instance's InstanceIntermediate: the importer's callback in intermediateUpdateMode, which
   it may set the requiredIntermediateVariables in (no outputs, no early return). A call refused
   there terminates the instance (FMI 3.0) when the callback returns, and that ends the step. */
static InstanceStatus intermediate_update(void *context, double time)
{
    Component *k = (Component *)context;
    fmi3Boolean early = fmi3False;
    fmi3Float64 early_time = time;
    k->core.s.mode = ST_INTERMEDIATE_UPDATE_MODE;
    k->in_callback = 1;
    k->after_callback = 0;
    k->intermediate_update(k->environment, time, fmi3True, fmi3False, fmi3False, fmi3False, &early, &early_time);
    k->in_callback = 0;
    if (k->after_callback) {   /* a call refused in it: the step ends, the instance terminated (or fatal) */
        k->core.s.mode = k->after_callback;
        return k->after_callback == ST_FATAL ? INSTANCE_FATAL : INSTANCE_ERROR;
    }
    k->core.s.mode = ST_STEP_MODE;
    return INSTANCE_OK;
}

static fmi3Status do_step(Component *k, double t, double H, fmi3Boolean *eventHandlingNeeded,
                          fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    Instance *m = &k->core;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return refused(m, "fmi3DoStep", "an output argument (eventHandlingNeeded, terminateSimulation, "
                                        "earlyReturn, lastSuccessfulTime) is NULL");
    const fmi3Status status = (fmi3Status)(k->n_intermediate > 0
                                               ? instance_do_step_intermediate(m, t, H, intermediate_update, k)
                                               : instance_do_step(m, t, H));
    *eventHandlingNeeded = fmi3False;   /* no events */
    *terminateSimulation = fmi3False;   /* the FMU never asks the importer to stop */
    *earlyReturn = fmi3False;           /* the whole step, or none (fmi3Discard: the state kept) */
    *lastSuccessfulTime = m->s.time;
    return status;
}

FMI3_Export fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                                  fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                  fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                                  fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER(fmi3DoStep);
    LEAVE(fmi3DoStep, do_step(k, currentCommunicationPoint, communicationStepSize, eventHandlingNeeded,
                              terminateSimulation, earlyReturn, lastSuccessfulTime));
}

/* Scheduled Execution only (fmi3InstantiateScheduledExecution refuses): never allowed. */
FMI3_Export fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                                  fmi3Float64 activationTime)
{
    (void)clockReference, (void)activationTime;
    ENTER(fmi3ActivateModelPartition);
    return fmi3Error;
}
