/* The pythonfmu FMUs' binary: FMI 2.0's life cycle in front of pythonfmu's library.

   pythonfmu 0.7's C++ layer ignores every Python return value but do_step's
   and turns exceptions into fmi2Fatal, so the Python slaves alone cannot
   return fmi2Error, nor refuse a call out of order. This library is the FMU's
   binaries/linux64/<model>.so; pythonfmu's (patched: shearer_host/binary_patch.py)
   lies beside it as INNER_LIBRARY (shim_config.h) and is loaded from the folder
   this library was loaded from. Every fmi2 function:

   - refuses a pointer that is no live instance (fmi2_registry.h) and a call
     outside the states FMI 2.0 allows (the masks generated from
     shearer_core/lifecycle.py), with fmi2Error and a log line naming the
     function and the state;
   - forwards the call and returns the worse of pythonfmu's status and the
     worst status the slave logged during it: a slave that logs with
     Fmi2Status.error makes the call return fmi2Error (the glue's contract,
     fmu_src/shearer_fmi_glue/);
   - moves the instance to the state the table says.

   pythonfmu is instantiated with logging always on and this library's logger,
   so every message of the slave is seen (pythonfmu forwards nothing with
   logging off); the host gets them as its fmi2SetDebugLogging settings say
   (fmi2_log_filter.h, as the native FMU). FMU states are wrapped, so that
   fmi2SetFMUstate restores the life-cycle state they were taken in; their
   serialized bytes are the slave's alone (shearer_core/state_bytes.py checks
   them), so a state made from bytes restores stepComplete, the state
   checkpoints are taken in (the slave refuses a step its state cannot make).
   Two things bypass pythonfmu, through what the slave hands over while it is made
   (shearer_shim_attach, called by shearer_fmi_glue.attach_shim during fmi2Instantiate
   and fmi2Reset, on the thread that called them):
   - fmi2GetReal of Real value references is answered from the slave's buffer of Real
     values (indexed by value reference) while the slave says the buffer holds what its
     get_real would answer; any other read goes to pythonfmu. A read through pythonfmu
     costs a Python call, a list and a float per value (about 2-6 us); C hosts such as
     the FMI Compliance Checker make one call per output per step;
   - fmi2SetRealInputDerivatives, fmi2GetRealOutputDerivatives and
     fmi2GetDirectionalDerivative, which pythonfmu 0.7 lacks, call the slave's
     fmi_set_input_derivatives, fmi_get_output_derivatives and
     fmi_get_directional_derivative (ctypes callbacks, which take the GIL), or are
     refused when the slave class defines none.
   C99 plus a thread-local and, to find and load pythonfmu's library, POSIX
   dlopen/dladdr (Linux: Py* symbols resolve from the process, as for pythonfmu's
   library alone) or Windows' LoadLibrary/GetModuleFileName (library_* below). */
#define _GNU_SOURCE
#ifdef _WIN32
#define WIN32_LEAN_AND_MEAN   /* no winsock: its send() */
#include <windows.h>
#else
#include <dlfcn.h>
#endif
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "shim_config.h"
#include "shim_slave.h"
#include "fmi2_registry.h"
#include "fmi2_log_filter.h"
#include "fmi2_status_queries.h"
#include "fmi2_entry.h"

#define SHIM_MAGIC 0x53484d49u      /* a live Shim */
#define STATE_MAGIC 0x53485354u     /* a wrapped FMU state */
#define RESTORED_FROM_BYTES ST_STEP_COMPLETE   /* the life-cycle state of a state made from bytes */

/* pythonfmu's functions, looked up once in INNER_LIBRARY */
#define INNER_FUNCTIONS(X) \
    X(Instantiate) X(FreeInstance) X(SetupExperiment) X(EnterInitializationMode) X(ExitInitializationMode) \
    X(Terminate) X(Reset) X(GetReal) X(GetInteger) X(GetBoolean) X(GetString) X(SetReal) X(SetInteger) \
    X(SetBoolean) X(SetString) X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate) X(SerializedFMUstateSize) \
    X(SerializeFMUstate) X(DeSerializeFMUstate) X(DoStep)
#define FIELD(F) fmi2##F##TYPE *F;
static struct { INNER_FUNCTIONS(FIELD) } inner;
static volatile RegistryLock loading;
static int loaded;   /* 1: inner is complete; -1: loading failed (load_error says why) */
static char load_error[4200 + 200];
static const char anchor = 0;   /* an address inside this library, for dladdr */

/* What a slave hands over (ShimSlave, READ_*, SHIM_LOG_QUEUED, SHIM_SLAVE_VERSION) is in shim_slave.h,
   generated with the glue's ctypes side from one table (shearer_core/shim_handover.py). */

typedef struct {
    uint32_t magic;
    int state;                      /* one ST_* bit */
    fmi2Component inner;
    char *name;
    HostLog host;                   /* the host's logger and settings (fmi2_entry.h) */
    fmi2CallbackFunctions mine;     /* pythonfmu's: the host's, with our logger and this Shim as environment */
    fmi2Status worst;               /* the worst status the slave logged in the current call */
    char last_error[600];           /* its last error message: why the state is error */
    double time;                    /* fmi2LastSuccessfulTime: the start time, then each step's end */
    int time_known;                 /* 0 after restoring a state made from bytes, until a step */
    ShimSlave slave;                /* what the current Python slave handed over (zeros: nothing) */
} Shim;

typedef struct {
    uint32_t magic;
    int state;                      /* the life-cycle state the FMU state was taken in */
    double time;                    /* and its time (time_known 0: made from bytes, not known) */
    int time_known;
    fmi2FMUstate inner;
} ShimState;

static Registry live_instances, live_states;

/* The instance whose Python slave is being made on this thread (fmi2Instantiate, fmi2Reset). */
static __thread Shim *attaching;

/* Called by the slave while it is made (shearer_fmi_glue.attach_shim, through ctypes: this
   library, opened again by its path, is the same handle). 1 if taken; 0 outside
   fmi2Instantiate/fmi2Reset or for another layout (the slave then answers everything itself). */
FMI2_Export int shearer_shim_attach(const ShimSlave *slave)
{
    Shim *m = attaching;
    if (!m || !slave || slave->version != SHIM_SLAVE_VERSION || slave->size != sizeof *slave) return 0;
    m->slave = *slave;
    return 1;
}

/* pythonfmu's library takes libpython's symbols from the process (a Python host, or a C host
   with `shearer host-env`'s LD_PRELOAD). So does this one: without them the FMU fails to load
   at once ("undefined symbol: _Py_NoneStruct"), as pythonfmu's library alone does, rather
   than loading and then refusing every instance (a host such as ecos runs on without them). */
#ifndef _WIN32   /* a DLL names the DLLs it imports: pythonfmu's does, this one needs none */
extern char _Py_NoneStruct;
char *const shim_needs_python = &_Py_NoneStruct;
#endif

static void log_message(Shim *m, fmi2Status status, const char *format, ...)
{
    char text[4600];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    host_log(&m->host, status, NULL, text);
}

/* pythonfmu's logger: its message is plain text (pythonfmu passes it as the format). */
static void slave_logger(fmi2ComponentEnvironment environment, fmi2String instance, fmi2Status status,
                         fmi2String category, fmi2String message, ...)
{
    Shim *m = (Shim *)environment;
    (void)instance;
    if (!m || !message) return;
    if (status > m->worst && status <= fmi2Fatal) m->worst = status;
    if (status >= fmi2Error) snprintf(m->last_error, sizeof m->last_error, "%s", message);
    host_log(&m->host, status, category, message);
}

/* -- the platform's library loader: this library's own file, open another, look a name up -- */
#ifdef _WIN32
static int library_own_path(char *path, size_t size)
{
    HMODULE self = NULL;
    DWORD n = 0;
    if (GetModuleHandleExA(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS | GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                           (LPCSTR)&anchor, &self))
        n = GetModuleFileNameA(self, path, (DWORD)size);
    return n > 0 && n < size;
}
/* its dependencies (Python's DLL) searched from its own folder first, as a host that loaded
   pythonfmu's DLL from the FMU's binaries folder would have them */
static void *library_open(const char *path)
{
    return (void *)LoadLibraryExA(path, NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
}
static void *library_symbol(void *library, const char *name)
{
    return (void *)GetProcAddress((HMODULE)library, name);
}
static const char *library_error(char *text, size_t size)
{
    snprintf(text, size, "LoadLibrary error %lu", (unsigned long)GetLastError());
    return text;
}
#else
static int library_own_path(char *path, size_t size)
{
    Dl_info self;
    return dladdr((const void *)&anchor, &self) && self.dli_fname &&
           snprintf(path, size, "%s", self.dli_fname) < (int)size;
}
static void *library_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *library_symbol(void *library, const char *name) { return dlsym(library, name); }
static const char *library_error(char *text, size_t size)
{
    snprintf(text, size, "%s", dlerror());
    return text;
}
#endif

/* Load pythonfmu's library from the folder this one was loaded from (once per process). */
static int load_inner(void)
{
    char self[4096], path[4096], why[600];
    while (__sync_lock_test_and_set(&loading, 1)) {}
    if (loaded == 0) {
        void *library = NULL;
        const char *slash = NULL;
        /* the last separator, by hand: newer glibc headers make strrchr a C11 _Generic macro (not C99) */
        if (library_own_path(self, sizeof self))
            for (const char *p = self; *p; p++)
                if (*p == '/' || *p == '\\') slash = p;
        if (!slash) {
            snprintf(load_error, sizeof load_error, "cannot tell where %s was loaded from", MODEL_IDENTIFIER);
        } else if (snprintf(path, sizeof path, "%.*s%c%s", (int)(slash - self), self, *slash, INNER_LIBRARY)
                   >= (int)sizeof path) {
            snprintf(load_error, sizeof load_error, "the FMU's path is too long");
        } else if (!(library = library_open(path))) {
            snprintf(load_error, sizeof load_error, "cannot load pythonfmu's library %s: %s", path,
                     library_error(why, sizeof why));
        }
        loaded = library ? 1 : -1;
#define LOOKUP(F) \
        if (loaded == 1 && !(*(void **)&inner.F = library_symbol(library, "fmi2" #F))) { \
            snprintf(load_error, sizeof load_error, "%s has no fmi2" #F, path); \
            loaded = -1; \
        }
        INNER_FUNCTIONS(LOOKUP)
    }
    __sync_lock_release(&loading);
    return loaded == 1;
}

static Shim *shim_of(fmi2Component c)
{
    Shim *m = (Shim *)c;
    return registry_has(&live_instances, m) && m->magic == SHIM_MAGIC ? m : NULL;
}

static int allowed(Shim *m, int mask, const char *function, const char *states)
{
    char text[4600];
    int state = m->state;
    if (entry_allowed(&state, mask, function, states, m->state == ST_ERROR ? m->last_error : "", text, sizeof text))
        return 1;
    log_message(m, fmi2Error, "%s", text);
    m->state = state;
    return 0;
}

static fmi2Status finished(Shim *m, int to, fmi2Status status)
{
    if (to != ST_RESTORED) m->state = to;
    return status;
}

/* The first line of every function F: m is the live Shim c, in a state F is allowed in. */
#define ENTER(F) \
    Shim *m = shim_of(c); \
    if (!m || !allowed(m, MASK_##F, #F, ALLOWED_TEXT_##F)) return fmi2Error; \
    m->worst = fmi2OK
/* Return the worse of `call`'s status and what the slave logged; move as the table says. */
#define LEAVE(F, call) \
    do { \
        fmi2Status status_ = (call); \
        if (m->worst > status_) status_ = m->worst; \
        return finished(m, LIFECYCLE_AFTER(F, m->state, status_), status_); \
    } while (0)
#define FORWARD(F, ...) \
    ENTER(fmi2##F); \
    LEAVE(fmi2##F, inner.F(m->inner, __VA_ARGS__))

/* pythonfmu sends the slave's queued messages at the end of each call, except Instantiate and
   Reset (which make a new Python instance), and sends what is still queued from its destructor,
   after its logger is gone: an instance freed right after either crashed the host. A call
   that reads nothing (getInteger of no variable) sends them now, within the call that made them. */
static fmi2Status flush_log(Shim *m)
{
    return inner.GetInteger(m->inner, NULL, 0, NULL);
}

/* -- creation and logging ------------------------------------------------------------ */

/* fmi2GetTypesPlatform, fmi2GetVersion and fmi2SetDebugLogging, the native FMU's too: handled
   here, pythonfmu keeps logging everything to us and the host's settings filter. */
#define ENTRY_HOST_LOG (&m->host)
#define ENTRY_LOG_ERROR(...) log_message(m, fmi2Error, __VA_ARGS__)
#define FMI2_ENTRY_FUNCTIONS
#include "fmi2_entry.h"

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn)
{
    if (!functions) return NULL;
    Shim *m = calloc(1, sizeof *m);
    const char *name = instanceName ? instanceName : "?";
    if (!m || !(m->name = malloc(strlen(name) + 1))) {
        free(m);
        return NULL;
    }
    strcpy(m->name, name);
    m->magic = SHIM_MAGIC;
    host_log_init(&m->host, functions, m->name, loggingOn);
    m->mine = *functions;
    m->mine.logger = slave_logger;
    m->mine.componentEnvironment = m;
    if (!load_inner()) {
        log_message(m, fmi2Error, "fmi2Instantiate: %s", load_error);
    } else {
        attaching = m;   /* the Python slave made now hands its buffer over (shearer_shim_attach) */
        m->inner = inner.Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, &m->mine, visible,
                                     fmi2True);
        attaching = NULL;
        if (m->inner && registry_add(&live_instances, m)) {
            m->state = ON_OK_fmi2Instantiate;
            flush_log(m);
            return m;
        }
        if (m->inner) inner.FreeInstance(m->inner);
    }
    free(m->name);
    free(m);
    return NULL;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c)
{
    Shim *m = shim_of(c);   /* a second free, or a pointer never ours: not live, ignored */
    if (!m || !allowed(m, MASK_fmi2FreeInstance, "fmi2FreeInstance", ALLOWED_TEXT_fmi2FreeInstance)) return;
    if (!registry_remove(&live_instances, m)) return;
    inner.FreeInstance(m->inner);   /* first: it may still log through m */
    free_unregistered(m, &m->magic, m->name);
}

/* -- life cycle, variables, step: forwarded ----------------------------------------------- */

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ENTER(fmi2SetupExperiment);
    const fmi2Status status = inner.SetupExperiment(m->inner, toleranceDefined, tolerance, startTime,
                                                    stopTimeDefined, stopTime);
    if (status <= fmi2Warning && m->worst <= fmi2Warning) m->time = startTime, m->time_known = 1;
    LEAVE(fmi2SetupExperiment, status);
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ENTER(fmi2EnterInitializationMode);
    LEAVE(fmi2EnterInitializationMode, inner.EnterInitializationMode(m->inner));
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ENTER(fmi2ExitInitializationMode);
    LEAVE(fmi2ExitInitializationMode, inner.ExitInitializationMode(m->inner));
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c)
{
    ENTER(fmi2Terminate);
    LEAVE(fmi2Terminate, inner.Terminate(m->inner));
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c)
{
    ENTER(fmi2Reset);
    m->last_error[0] = '\0';
    memset(&m->slave, 0, sizeof m->slave);   /* pythonfmu drops the slave and makes a new one */
    attaching = m;
    fmi2Status status = inner.Reset(m->inner);
    attaching = NULL;
    if (status <= fmi2Warning) status = flush_log(m);
    if (status <= fmi2Warning && m->worst <= fmi2Warning) m->time = 0.0, m->time_known = 1;
    LEAVE(fmi2Reset, status);
}

/* fmi2GetReal and fmi2SetReal are below (reads answered from the slave's buffer when it can). */
#define GET_SET(T, V) \
    FMI2_Export fmi2Status fmi2Get##T(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, V value[]) \
    { \
        FORWARD(Get##T, vr, nvr, value); \
    } \
    FMI2_Export fmi2Status fmi2Set##T(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, \
                                      const V value[]) \
    { \
        FORWARD(Set##T, vr, nvr, value); \
    }
GET_SET(Integer, fmi2Integer)
GET_SET(Boolean, fmi2Boolean)
GET_SET(String, fmi2String)

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    FORWARD(SetReal, vr, nvr, value);
}

/* 1 if every vr is one the slave's buffer answers now (and the values are copied). */
static int read_from_buffer(const ShimSlave *s, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    if (!s->real) return 0;
    for (size_t i = 0; i < nvr; i++) {
        unsigned char how = vr[i] < s->n_values ? s->readable[vr[i]] : READ_NO;
        if (how == READ_NO || (how == READ_FRESH && !*s->fresh)) return 0;
    }
    for (size_t i = 0; i < nvr; i++) value[i] = s->real[vr[i]];
    return 1;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    ENTER(fmi2GetReal);
    if (nvr > 0 && (!vr || !value)) {
        log_message(m, fmi2Error, "fmi2GetReal: refused, %s is NULL with nvr = %lu", !vr ? "vr" : "value",
                    (unsigned long)nvr);
        LEAVE(fmi2GetReal, fmi2Error);
    }
    if (read_from_buffer(&m->slave, vr, nvr, value)) LEAVE(fmi2GetReal, fmi2OK);
    LEAVE(fmi2GetReal, inner.GetReal(m->inner, vr, nvr, value));
}

/* -- what pythonfmu lacks: the slave's fmi_* methods (shearer_fmi_glue, docs/fmu.md) -------- */

static fmi2Status not_provided(Shim *m, const char *function, const char *method, const char *attribute)
{
    log_message(m, fmi2Error, "%s: %s does not provide it (its slave defines no %s; %s is not declared)",
                function, MODEL_IDENTIFIER, method, attribute);
    return fmi2Error;
}

static fmi2Status null_argument(Shim *m, const char *function, const char *argument, size_t n)
{
    log_message(m, fmi2Error, "%s: refused, %s is NULL with %lu variables", function, argument, (unsigned long)n);
    return fmi2Error;
}

/* A callback's answer as a status: what it queued is sent now (pythonfmu would send it only
   at its next call), and a refusal is logged with its reason, within this call. */
static fmi2Status answered(Shim *m, const char *function, int answer, const char *why)
{
    fmi2Status status = (fmi2Status)(answer & ~SHIM_LOG_QUEUED);
    if (answer & SHIM_LOG_QUEUED) flush_log(m);
    if (status < fmi2OK || status > fmi2Fatal) status = fmi2Error;
    if (status >= fmi2Error) log_message(m, fmi2Error, "%s: %s", function, why[0] ? why : "refused");
    return status;
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[], const fmi2Real value[])
{
    ENTER(fmi2SetRealInputDerivatives);
    char why[1000] = "";
    if (!m->slave.set_input_derivatives)
        LEAVE(fmi2SetRealInputDerivatives, not_provided(m, "fmi2SetRealInputDerivatives", "fmi_set_input_derivatives",
                                                        "canInterpolateInputs"));
    if (nvr > 0 && (!vr || !order || !value))
        return null_argument(m, "fmi2SetRealInputDerivatives", !vr ? "vr" : !order ? "order" : "value", nvr);
    LEAVE(fmi2SetRealInputDerivatives, answered(m, "fmi2SetRealInputDerivatives",
                                                m->slave.set_input_derivatives(vr, nvr, order, value, why,
                                                                               sizeof why), why));
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[], fmi2Real value[])
{
    ENTER(fmi2GetRealOutputDerivatives);
    char why[1000] = "";
    if (!m->slave.get_output_derivatives)
        LEAVE(fmi2GetRealOutputDerivatives, not_provided(m, "fmi2GetRealOutputDerivatives",
                                                         "fmi_get_output_derivatives", "maxOutputDerivativeOrder"));
    if (nvr > 0 && (!vr || !order || !value))
        return null_argument(m, "fmi2GetRealOutputDerivatives", !vr ? "vr" : !order ? "order" : "value", nvr);
    LEAVE(fmi2GetRealOutputDerivatives, answered(m, "fmi2GetRealOutputDerivatives",
                                                 m->slave.get_output_derivatives(vr, nvr, order, value, why,
                                                                                 sizeof why), why));
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    ENTER(fmi2GetDirectionalDerivative);
    char why[1000] = "";
    if (!m->slave.get_directional_derivative)
        LEAVE(fmi2GetDirectionalDerivative, not_provided(m, "fmi2GetDirectionalDerivative",
                                                         "fmi_get_directional_derivative",
                                                         "providesDirectionalDerivative"));
    if (nUnknown > 0 && (!vUnknown_ref || !dvUnknown))
        return null_argument(m, "fmi2GetDirectionalDerivative", !vUnknown_ref ? "vUnknown_ref" : "dvUnknown",
                             nUnknown);
    if (nKnown > 0 && (!vKnown_ref || !dvKnown))
        return null_argument(m, "fmi2GetDirectionalDerivative", !vKnown_ref ? "vKnown_ref" : "dvKnown", nKnown);
    LEAVE(fmi2GetDirectionalDerivative,
          answered(m, "fmi2GetDirectionalDerivative",
                   m->slave.get_directional_derivative(vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown,
                                                       dvUnknown, why, sizeof why), why));
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    ENTER(fmi2DoStep);
    const fmi2Status status = inner.DoStep(m->inner, currentCommunicationPoint, communicationStepSize,
                                           noSetFMUStatePriorToCurrentPoint);
    if (status <= fmi2Warning && m->worst <= fmi2Warning)   /* the slaves' own t + H */
        m->time = currentCommunicationPoint + communicationStepSize, m->time_known = 1;
    LEAVE(fmi2DoStep, status);
}

/* Allowed only while a step is pending, which never happens: always refused by ENTER. */
FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c)
{
    ENTER(fmi2CancelStep);
    LEAVE(fmi2CancelStep, fmi2Error);
}

/* Answered here, as the native FMU does (fmi2_status_queries.h): pythonfmu answers
   fmi2LastSuccessfulTime NaN before the first step and refuses the other queries. */
static fmi2Status status_answer(Shim *m, StatusQuery query, fmi2StatusKind s, void *value)
{
    char why[400];
    const fmi2Status status = status_query(query, s, value, m->time_known ? &m->time : NULL, why, sizeof why);
    if (status != fmi2OK) log_message(m, status, "%s", why);
    return status;
}

/* fmi2GetStatus, fmi2GetRealStatus, ...: the native front's too; a refusal moves as the table says */
#define FMI2_STATUS_FUNCTIONS
#include "fmi2_status_queries.h"

/* -- FMU states: pythonfmu's, wrapped with the life-cycle state ---------------------------- */

static ShimState *state_of(Shim *m, fmi2FMUstate state, const char *function)
{
    ShimState *s = (ShimState *)state;
    if (registry_has(&live_states, s) && s->magic == STATE_MAGIC) return s;
    log_message(m, fmi2Error, "%s: %s is not an FMU state of %s", function, s ? "the pointer" : "NULL",
                MODEL_IDENTIFIER);
    return NULL;
}

/* The FMU state `state` of a call that writes to `out` (named `out_name`), else NULL (logged:
   no FMU state of ours, or out NULL). */
static ShimState *state_to_write(Shim *m, fmi2FMUstate state, const void *out, const char *out_name,
                                 const char *function)
{
    ShimState *s = state_of(m, state, function);
    if (s && !out) log_message(m, fmi2Error, "%s: %s is NULL", function, out_name);
    return s && out ? s : NULL;
}

static ShimState *new_state(Shim *m, const char *function)
{
    ShimState *s = calloc(1, sizeof *s);
    if (s && registry_add(&live_states, s)) {
        s->magic = STATE_MAGIC;
        return s;
    }
    free(s);
    log_message(m, fmi2Error, "%s: out of memory", function);
    return NULL;
}

static void free_state(Shim *m, ShimState *s)
{
    if (!registry_remove(&live_states, s)) return;
    if (s->inner) inner.FreeFMUstate(m->inner, &s->inner);
    free_unregistered(s, &s->magic, NULL);
}

/* Replace s's pythonfmu state by `fresh` (freeing the one it held). */
static void hold(Shim *m, ShimState *s, fmi2FMUstate fresh, int state, int time_known)
{
    if (s->inner && s->inner != fresh) inner.FreeFMUstate(m->inner, &s->inner);
    s->inner = fresh;
    s->state = state;
    s->time = m->time;
    s->time_known = time_known;
}

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    ENTER(fmi2GetFMUstate);
    if (!FMUstate) {
        log_message(m, fmi2Error, "fmi2GetFMUstate: FMUstate is NULL");
        LEAVE(fmi2GetFMUstate, fmi2Error);
    }
    ShimState *s = *FMUstate ? state_of(m, *FMUstate, "fmi2GetFMUstate") : new_state(m, "fmi2GetFMUstate");
    fmi2FMUstate fresh = NULL;
    if (!s) LEAVE(fmi2GetFMUstate, fmi2Error);
    fmi2Status status = inner.GetFMUstate(m->inner, &fresh);
    if (m->worst > status) status = m->worst;
    if (status <= fmi2Warning && fresh) {
        hold(m, s, fresh, m->state, m->time_known);
        *FMUstate = s;
    } else if (!*FMUstate) {
        free_state(m, s);
    }
    LEAVE(fmi2GetFMUstate, status);
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    ENTER(fmi2SetFMUstate);
    ShimState *s = state_of(m, FMUstate, "setting the FMU state failed, the instance is unchanged");
    if (!s) LEAVE(fmi2SetFMUstate, fmi2Error);
    fmi2Status status = inner.SetFMUstate(m->inner, s->inner);
    if (m->worst > status) status = m->worst;
    if (status <= fmi2Warning) {   /* the state it was taken in, and its time */
        m->state = s->state;
        m->time = s->time, m->time_known = s->time_known;
    }
    LEAVE(fmi2SetFMUstate, status);
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    ENTER(fmi2FreeFMUstate);
    if (!FMUstate || !*FMUstate) return fmi2OK;   /* nothing to free */
    ShimState *s = state_of(m, *FMUstate, "fmi2FreeFMUstate");
    if (!s) LEAVE(fmi2FreeFMUstate, fmi2Error);
    free_state(m, s);
    *FMUstate = NULL;
    LEAVE(fmi2FreeFMUstate, fmi2OK);
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    ENTER(fmi2SerializedFMUstateSize);
    ShimState *s = state_to_write(m, FMUstate, size, "size", "fmi2SerializedFMUstateSize");
    if (!s) LEAVE(fmi2SerializedFMUstateSize, fmi2Error);
    LEAVE(fmi2SerializedFMUstateSize, inner.SerializedFMUstateSize(m->inner, s->inner, size));
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                             size_t size)
{
    ENTER(fmi2SerializeFMUstate);
    ShimState *s = state_to_write(m, FMUstate, serializedState, "serializedState", "fmi2SerializeFMUstate");
    if (!s) LEAVE(fmi2SerializeFMUstate, fmi2Error);
    LEAVE(fmi2SerializeFMUstate, inner.SerializeFMUstate(m->inner, s->inner, serializedState, size));
}

/* The state handed in (*FMUstate not NULL) is reused and its old contents freed (FMI 2.0). */
FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                               fmi2FMUstate *FMUstate)
{
    ENTER(fmi2DeSerializeFMUstate);
    const char *problem = !FMUstate ? "FMUstate is NULL" : !serializedState ? "serializedState is NULL" : NULL;
    if (problem) {   /* the bytes themselves are the slave's to check */
        log_message(m, fmi2Error, "fmi2DeSerializeFMUstate: refused, %s", problem);
        LEAVE(fmi2DeSerializeFMUstate, fmi2Error);
    }
    ShimState *s = *FMUstate ? state_of(m, *FMUstate, "fmi2DeSerializeFMUstate")
                             : new_state(m, "fmi2DeSerializeFMUstate");
    fmi2FMUstate fresh = NULL;   /* pythonfmu overwrites what it is handed: always a new one */
    if (!s) LEAVE(fmi2DeSerializeFMUstate, fmi2Error);
    fmi2Status status = inner.DeSerializeFMUstate(m->inner, serializedState, size, &fresh);
    if (m->worst > status) status = m->worst;
    if (status <= fmi2Warning && fresh) {
        hold(m, s, fresh, RESTORED_FROM_BYTES, 0);
        *FMUstate = s;
    } else {
        if (fresh) inner.FreeFMUstate(m->inner, &fresh);
        if (!*FMUstate) free_state(m, s);
    }
    LEAVE(fmi2DeSerializeFMUstate, status);
}
