/* The FMI 2.0 co-simulation layer of the native CoalShearer FMU.

   Hand-written and free of physics: the variables (value references, types,
   start values, checks) come from shearer_config.h, generated at build time
   by shearer_host.native from shearer_core/interface.py; one doStep is one
   call of shearer_do_step from the generated shearer_core/_dostep.c. The
   semantics are those of the pythonfmu CoalShearer (fmu_src/coal_shearer_fmu.py,
   docs/fmu.md): held inputs, ceil(H / rk4_max_step) substeps, refused steps
   answered fmi2Discard with the state kept, and every problem explained
   through the logger, naming the variable. Where pythonfmu cannot return a
   status (invalid parameters, calls out of order, fixed parameters set late)
   this layer returns fmi2Error, as FMI intends.

   No function here trusts its arguments: NULL pointers, unknown value
   references, NaN and absurd values, calls out of order and foreign FMU
   state bytes are refused with a status and a log line, never a crash.
   The calls allowed in each state are FMI 2.0's (shearer_core/lifecycle.py,
   generated into shearer_config.h): every exported function starts with
   ENTER, which refuses a pointer that is no live instance of ours (the
   registry: never read through a freed one) and a call outside its states.
   Portable C99 (no %zu: the MinGW runtime's printf may lack it). */
#include <fenv.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "_dostep.h"
#include "shearer_config.h"
#include "fmi2_registry.h"
#include "fmi2_log_filter.h"

#define INSTANCE_MAGIC 0x53484541u   /* marks a live Instance */
#define STATE_MAGIC 0x53544154u      /* marks an FMU state made by fmi2GetFMUstate */
#define BLOB_MAGIC "SHEARFMU"        /* 8 bytes at the head of a serialized FMU state */
#define BLOB_VERSION 1u
#define TOKEN_BYTES 64

enum { T_INTEGER = 2, T_STRING = 3 };   /* beside the config's T_REAL, T_BOOLEAN: types no variable has */
static const char *const TYPE_NAMES[] = {"Real", "Boolean", "Integer", "String"};

/* Everything an FMU state saves: a later fmi2SetFMUstate, in this or any other
   instance of the FMU, continues from it bit for bit. */
typedef struct {
    uint32_t magic;
    int32_t mode;                   /* the life-cycle state: one ST_* bit (shearer_config.h) */
    double time;                    /* s: the model time (the start time before initialization) */
    double values[N_VARIABLES];     /* by value reference; Booleans as 0.0 / 1.0 */
    double x[SHEARER_N_STATES];     /* q then qd */
    double port_ref[4];             /* s_ref1, s_dot_ref1, s_ref2, s_dot_ref2: where the cylinders evaluated */
    char init_error[640];           /* why exitInitializationMode failed ("" if it did not) */
} Snapshot;

typedef struct {
    uint32_t magic;
    Snapshot s;
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    int logging_on;
    unsigned categories;            /* bit i: LOG_CATEGORIES[i] enabled */
    double work[SHEARER_WORK_SIZE];
} Instance;

/* The generated doStep's own words for its refusals (_dostep.h). */
static const char *const STATE_CHECKS[] = SHEARER_STATE_CHECKS;
static const char *const KERNEL_INPUTS[] = SHEARER_INPUT_NAMES;
#define N_STATE_CHECKS ((long)(sizeof STATE_CHECKS / sizeof STATE_CHECKS[0]))

/* -- the FMU's own floating-point environment ----------------------------------------------

   Whatever computes (doStep, exitInitializationMode, setupExperiment, the provisional
   outputs of getReal before initialization, a message with a number) runs in IEEE 754's
   default environment whatever the host set (traps enabled, another rounding mode,
   flush-to-zero) and hands the host back its own, flags included: the FMU's numbers and
   refusals never depend on the host, a NaN, overflow or division by zero inside (a step
   that diverges, a NaN parameter) never traps, and no flag raised inside leaks out. The
   other calls compute nothing (they copy values), so the hot getReal/setReal pay nothing.
   On x86-64 the FMU's arithmetic is SSE only, so the environment is the MXCSR register
   (about 30 ns a call; C99's fegetenv/fesetenv also save the x87 unit: about 0.5-0.8 us);
   elsewhere C99 fenv (cheap on aarch64). */
#if defined(__x86_64__) || defined(_M_X64)
#include <xmmintrin.h>
#define MXCSR_DEFAULT 0x1f80u   /* all exceptions masked, round to nearest, no flush-to-zero, no flags */
typedef unsigned int FpEnvironment;
static FpEnvironment fp_enter(void)
{
    const FpEnvironment host = _mm_getcsr();
    _mm_setcsr(MXCSR_DEFAULT);
    return host;
}
static void fp_leave(FpEnvironment host) { _mm_setcsr(host); }
#else
typedef fenv_t FpEnvironment;
static FpEnvironment fp_enter(void)
{
    FpEnvironment host;
    fegetenv(&host);
    fesetenv(FE_DFL_ENV);
    return host;
}
static void fp_leave(FpEnvironment host) { fesetenv(&host); }
#endif
#define IN_FMU_ENVIRONMENT(call)                  \
    do {                                          \
        const FpEnvironment host_ = fp_enter();   \
        const fmi2Status status_ = (call);        \
        fp_leave(host_);                          \
        return status_;                           \
    } while (0)

/* -- messages ---------------------------------------------------------------------- */

/* Exponents with at least two digits, as C99 and Python write them (old MSVC runtimes: three). */
static void two_digit_exponent(char *text)
{
    char *digits = strchr(text, 'e');
    if (!digits || (digits[1] != '+' && digits[1] != '-')) return;
    digits += 2;
    while (digits[0] == '0' && strlen(digits) > 2) memmove(digits, digits + 1, strlen(digits));
}

/* Above this, %.15g would read back beyond DBL_MAX (an overflow): such a v takes %.17g, as
   params.number_text decides too (its 15 digits cannot read back as v). */
#define LARGEST_15_DIGITS 1.79769313486231e308

/* v as params.number_text writes it, into buf[32]: %.15g if that reads back as v, else %.17g,
   ".0" added if that leaves an integer; "nan" whatever its sign. */
static const char *real_text(double v, char *buf)
{
    if (isnan(v)) return "nan";
    if (isinf(v)) return signbit(v) ? "-inf" : "inf";
    snprintf(buf, 32, "%.15g", v);
    if (!(fabs(v) <= LARGEST_15_DIGITS && strtod(buf, NULL) == v)) snprintf(buf, 32, "%.17g", v);
    two_digit_exponent(buf);
    if (!strpbrk(buf, ".e")) strcat(buf, ".0");
    return buf;
}

/* A bound as Python's format(x, "g") writes it ({low:g} in a message template), into buf[32]. */
static const char *g_text(double v, char *buf)
{
    snprintf(buf, 32, "%g", v);
    two_digit_exponent(buf);
    return buf;
}

/* A message template of the Python (str.format syntax, from shearer_config.h) with each {key}
   replaced by its field's text; shearer_host.native refuses a template with other fields. */
typedef struct {
    const char *key, *text;
} Field;

static void fill(char *out, size_t size, const char *template, const Field *fields, size_t n)
{
    size_t used = 0;
    for (const char *c = template; *c && used + 1 < size;) {
        const char *end = *c == '{' ? strchr(c, '}') : NULL;
        size_t k = 0;
        while (end && k < n && !(strlen(fields[k].key) == (size_t)(end - c - 1) &&
                                 strncmp(c + 1, fields[k].key, (size_t)(end - c - 1)) == 0))
            k++;
        if (end && k < n) {
            for (const char *t = fields[k].text; *t && used + 1 < size;) out[used++] = *t++;
            c = end + 1;
        } else {
            out[used++] = *c++;
        }
    }
    out[used] = '\0';
}
#define FILL(out, size, template, ...) \
    fill(out, size, template, (const Field[]){__VA_ARGS__}, sizeof((const Field[]){__VA_ARGS__}) / sizeof(Field))

/* x as params._short writes it in ranges and hints: 5e6 as "5e6", 0.05 as "0.05". */
static const char *short_text(double x, char *buf)
{
    if (x != 0.0 && !(1e-3 <= fabs(x) && fabs(x) < 1e4)) {
        char mantissa[32];
        snprintf(mantissa, sizeof mantissa, "%.5e", x);
        char *e = strchr(mantissa, 'e');
        const int exponent = atoi(e + 1);
        *e = '\0';
        size_t n = strlen(mantissa);
        while (n > 0 && mantissa[n - 1] == '0') mantissa[--n] = '\0';
        if (n > 0 && mantissa[n - 1] == '.') mantissa[--n] = '\0';
        snprintf(buf, 48, "%se%d", mantissa, exponent);
    } else {
        snprintf(buf, 48, "%g", x);
    }
    return buf;
}

/* Send one message to the host, if its logging settings want it (fmi2_log_filter.h).
   The text goes out as the logger's format, so '%' is doubled. */
static void log_message(Instance *m, fmi2Status status, const char *format, ...)
{
    char text[1200], safe[2400];
    unsigned category = category_of(status);
    if (!m->logger) return;
    if (!log_wanted(m->logging_on, m->categories, status)) return;
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    size_t j = 0;
    for (size_t i = 0; text[i] && j + 2 < sizeof safe; i++) {
        if (text[i] == '%') safe[j++] = '%';
        safe[j++] = text[i];
    }
    safe[j] = '\0';
    m->logger(m->environment, m->name, status, LOG_CATEGORIES[category], safe);
}

static Registry live_instances, live_states;

static Instance *instance_of(fmi2Component c)
{
    Instance *m = (Instance *)c;
    return registry_has(&live_instances, m) && m->magic == INSTANCE_MAGIC ? m : NULL;
}

/* 1 if the instance's state allows `function` (mask, from the life-cycle table); else logged. */
static int allowed(Instance *m, int mask, const char *function, const char *states)
{
    if (m->s.mode & mask) return 1;
    log_message(m, fmi2Error, "%s is not allowed in state %s (FMI 2.0 allows it in: %s)%s%s", function,
                lifecycle_state_name(m->s.mode), states, m->s.mode == ST_ERROR && m->s.init_error[0] ? "; " : "",
                m->s.mode == ST_ERROR ? m->s.init_error : "");
    return 0;
}

static fmi2Status moved(Instance *m, int to, fmi2Status status)
{
    if (to != ST_RESTORED) m->s.mode = to;
    return status;
}

/* The first line of every exported function F: m is the live instance c, in a state F is allowed in. */
#define ENTER(F) \
    Instance *m = instance_of(c); \
    if (!m || !allowed(m, MASK_##F, #F, ALLOWED_TEXT_##F)) return fmi2Error
/* Return the status of `call`, the instance moved to the state the table says F leaves. */
#define LEAVE(F, call) \
    do { \
        const fmi2Status status_ = (call); \
        return moved(m, LIFECYCLE_AFTER(F, m->s.mode, status_), status_); \
    } while (0)

/* -- values and checks ---------------------------------------------------------------- */

/* The doStep's input vector from the FMU's inputs (INPUT_SLOTS: where each goes;
   a doStep input the FMU does not have would stay 0). */
static void kernel_inputs(const double *values, double *inputs)
{
    for (int i = 0; i < SHEARER_N_INPUTS; i++) inputs[i] = 0.0;
    for (int i = 0; i < N_FMU_INPUTS; i++) inputs[INPUT_SLOTS[i]] = values[VR_INPUTS + i];
}

static void fresh_snapshot(Snapshot *s)
{
    memset(s, 0, sizeof *s);
    s->magic = STATE_MAGIC;
    s->mode = ON_OK_fmi2Instantiate;
    s->time = 0.0;
    for (int vr = 0; vr < N_VARIABLES; vr++) s->values[vr] = VARIABLES[vr].start;
}

static int slip_hint(int vr, double value, char *hint, size_t size);

/* params.rule_passes, with quiet comparisons (a NaN raises no FE_INVALID; it fails as in Python). */
static int rule_passes(const Rule *r, double value)
{
    switch (r->test) {
    case TEST_FINITE: return isfinite(value);
    case TEST_ABOVE: return isgreater(value, r->low);
    case TEST_AT_LEAST: return isgreaterequal(value, r->low);
    case TEST_WITHIN: return islessequal(r->low, value) && islessequal(value, r->high);
    case TEST_MAGNITUDE: return islessequal(fabs(value), r->high);
    default: return 0;
    }
}

/* As params.rules_problem over shearer_config.h's RULES (the ShearerParams fields, the initial
   values, rk4_max_step, in the pythonfmu FMU's order): 0 if all pass, else the first problem in msg. */
static int parameter_problem(const double *values, char *msg, size_t size)
{
    char a[32], low[32], high[32], hint[800];
    for (int k = 0; k < N_RULES; k++) {
        const Rule *r = &RULES[k];
        const double value = values[r->vr];
        if (rule_passes(r, value)) continue;
        hint[0] = '\0';
        if (strstr(RULE_MESSAGES[r->message], "{hint}") && slip_hint(r->vr, value, hint + 2, sizeof hint - 2))
            memcpy(hint, ": ", 2);
        FILL(msg, size, RULE_MESSAGES[r->message], {"name", VARIABLES[r->vr].name}, {"value", real_text(value, a)},
             {"unit", r->unit}, {"description", r->description}, {"low:g", g_text(r->low, low)},
             {"high:g", g_text(r->high, high)}, {"hint", hint});
        return 1;
    }
    return 0;
}

/* "u = ..., w = ..., ..." for a state the doStep refused, named as the variables
   from value reference first_vr on (the outputs, or the initial values). */
static void state_text(const double *x, int first_vr, char *text, size_t size)
{
    char a[32];
    size_t used = 0;
    text[0] = '\0';
    for (int i = 0; i < SHEARER_N_STATES && used < size; i++) {
        int n = snprintf(text + used, size - used, "%s%s = %s", i ? ", " : "", VARIABLES[first_vr + i].name,
                         real_text(x[i], a));
        if (n < 0) break;
        used += (size_t)n;
    }
}

/* 0 if the current start values make a valid initial state, its outputs in
   `outputs`; else why in msg. The state bounds are the doStep's own (shearer_check_state). */
static int initial_outputs(Instance *m, double *outputs, char *msg, size_t size)
{
    const double *values = m->s.values;
    const int external = values[VR_EXTERNAL_HYDRAULICS] != 0.0;
    double no_inputs[SHEARER_N_INPUTS] = {0.0};
    long where = -1;
    if (parameter_problem(values, msg, size)) return 1;
    int status = shearer_check_state(values + VR_X0, values + VR_PARAMS, external, m->work, &where);
    if (status == SHEARER_STATE_REFUSED && where >= 0 && where < N_STATE_CHECKS) {
        char state[400];
        state_text(values + VR_X0, VR_X0, state, sizeof state);
        snprintf(msg, size, "initial state refused: %s (%s)", STATE_CHECKS[where], state);
        return 1;
    }
    if (status != SHEARER_OK) {
        snprintf(msg, size, "internal error: the doStep refused the initial state (status %d, code %ld)", status,
                 where);
        return 1;
    }
    shearer_outputs(values + VR_X0, no_inputs, values + VR_PARAMS, external, outputs);
    return 0;
}

static int known_vr(Instance *m, fmi2ValueReference vr, int type, const char *function)
{
    if (vr >= N_VARIABLES) {
        log_message(m, fmi2Error, "%s: unknown value reference %u (this FMU has 0 .. %d)", function, vr,
                    N_VARIABLES - 1);
        return 0;
    }
    if (VARIABLES[vr].type != type) {
        log_message(m, fmi2Error, "%s: variable %s (value reference %u) is %s, not %s", function,
                    VARIABLES[vr].name, vr, TYPE_NAMES[VARIABLES[vr].type], TYPE_NAMES[type]);
        return 0;
    }
    return 1;
}

static int arrays_given(Instance *m, const void *vr, size_t nvr, const void *value, const char *function)
{
    if (nvr > 0 && (!vr || !value)) {
        log_message(m, fmi2Error, "%s: %s is NULL with nvr = %lu", function, vr ? "value" : "vr", (unsigned long)nvr);
        return 0;
    }
    return 1;
}

static int before_initialization(const Instance *m)
{
    return (m->s.mode & (ST_INSTANTIATED | ST_INITIALIZATION_MODE)) != 0;
}

/* Outputs read before exitInitializationMode follow the start values (masters
   pass them on to other FMUs); zeros while the start values are invalid. */
static double output_value(Instance *m, fmi2ValueReference vr, double *provisional, int *ready)
{
    if (!before_initialization(m)) return m->s.values[vr];
    if (!*ready) {
        char ignored[600];
        const FpEnvironment host = fp_enter();
        if (initial_outputs(m, provisional, ignored, sizeof ignored))
            memset(provisional, 0, sizeof(double) * SHEARER_N_OUTPUTS);
        fp_leave(host);
        *ready = 1;
    }
    return provisional[vr - VR_OUTPUTS];
}

static fmi2Status get_values(Instance *m, const fmi2ValueReference vr[], size_t nvr, double *out, int type,
                             const char *function)
{
    double provisional[SHEARER_N_OUTPUTS];
    int ready = 0;
    if (!arrays_given(m, vr, nvr, out, function)) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        if (!known_vr(m, vr[i], type, function)) return fmi2Error;
        out[i] = VARIABLES[vr[i]].causality == C_OUTPUT ? output_value(m, vr[i], provisional, &ready)
                                                        : m->s.values[vr[i]];
    }
    return fmi2OK;
}

/* Store one value the host set; refused for outputs and for parameters after
   initialization. */
static fmi2Status set_value(Instance *m, fmi2ValueReference vr, double value, int type, const char *function)
{
    char a[32];
    if (!known_vr(m, vr, type, function)) return fmi2Error;
    const VariableInfo *v = &VARIABLES[vr];
    if (v->causality == C_OUTPUT) {
        log_message(m, fmi2Error, "%s: %s is an output and cannot be set", function, v->name);
        return fmi2Error;
    }
    if (v->causality == C_PARAMETER && !before_initialization(m)) {
        const FpEnvironment host = fp_enter();
        log_message(m, fmi2Error, "parameter %s is fixed after initialization; set to %s ignored", v->name,
                    type == T_BOOLEAN ? (value != 0.0 ? "true" : "false") : real_text(value, a));
        fp_leave(host);
        return fmi2Error;
    }
    m->s.values[vr] = value;
    return fmi2OK;
}

/* -- FMI: creation, logging, life cycle ---------------------------------------------- */

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                          fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation;   /* nothing is read from resources/ */
    (void)visible;
    if (!functions) return NULL;
    Instance probe = {0};   /* logs before the instance exists */
    probe.logger = functions->logger;
    probe.environment = functions->componentEnvironment;
    probe.name = (char *)(instanceName ? instanceName : "?");
    probe.categories = ~0u;
    if (!instanceName || !*instanceName) {
        log_message(&probe, fmi2Error, "fmi2Instantiate: instanceName must be a non-empty string");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        log_message(&probe, fmi2Error, "fmi2Instantiate: %s is a co-simulation FMU (fmuType %d requested)",
                    MODEL_IDENTIFIER, (int)fmuType);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, INSTANTIATION_TOKEN) != 0) {
        log_message(&probe, fmi2Error, "fmi2Instantiate: GUID %s is not this FMU's %s", fmuGUID ? fmuGUID : "NULL",
                    INSTANTIATION_TOKEN);
        return NULL;
    }
    Instance *m = calloc(1, sizeof *m);
    char *name = malloc(strlen(instanceName) + 1);
    if (!m || !name) {
        free(m);
        free(name);
        log_message(&probe, fmi2Fatal, "fmi2Instantiate: out of memory");
        return NULL;
    }
    strcpy(name, instanceName);
    m->magic = INSTANCE_MAGIC;
    m->name = name;
    m->logger = functions->logger;
    m->environment = functions->componentEnvironment;
    m->logging_on = loggingOn != fmi2False;
    m->categories = ~0u;
    fresh_snapshot(&m->s);
    if (!registry_add(&live_instances, m)) {
        free(m);
        free(name);
        log_message(&probe, fmi2Fatal, "fmi2Instantiate: out of memory");
        return NULL;
    }
    log_message(m, fmi2OK, "%s %s: native FMU, the generated C doStep (%d variables)", MODEL_IDENTIFIER,
                INSTANTIATION_TOKEN, N_VARIABLES);
    return m;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c)
{
    Instance *m = instance_of(c);   /* a second free, or a pointer never ours: not live, ignored */
    if (!m || !allowed(m, MASK_fmi2FreeInstance, "fmi2FreeInstance", ALLOWED_TEXT_fmi2FreeInstance)) return;
    if (!registry_remove(&live_instances, m)) return;
    m->magic = 0;
    free(m->name);
    free(m);
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                                           const fmi2String categories[])
{
    ENTER(fmi2SetDebugLogging);
    char why[200];
    if (!log_filter_set(&m->logging_on, &m->categories, loggingOn, nCategories, categories, why, sizeof why)) {
        log_message(m, fmi2Error, "fmi2SetDebugLogging: %s", why);
        return fmi2Error;
    }
    return fmi2OK;
}

static fmi2Status setup_experiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                   fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ENTER(fmi2SetupExperiment);
    char a[32];
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;   /* fixed-step RK4 */
    if (!isfinite(startTime)) {
        log_message(m, fmi2Error, "fmi2SetupExperiment: start time %s s is not finite", real_text(startTime, a));
        return fmi2Error;
    }
    m->s.time = startTime;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ENTER(fmi2EnterInitializationMode);
    LEAVE(fmi2EnterInitializationMode, fmi2OK);
}

/* Hints for a value outside its plausible range: the slips SLIPS[first .. first + n)
   whose factor makes it plausible (SLIP_MESSAGE, joined by SLIP_JOINER), all of them or
   only the first; 0 if none fits. */
static int slip_hints(const Plausible *p, const VariableInfo *v, double value, int first, int n, int all,
                      char *hint, size_t size)
{
    char a[48];
    int found = 0;
    for (int i = first; i < first + n; i++) {
        const double fixed = value * SLIPS[i].factor;
        if (!(islessequal(p->low, fixed) && islessequal(fixed, p->high))) continue;
        size_t used = strlen(hint);
        if (found) snprintf(hint + used, size - used, "%s", SLIP_JOINER);
        used = strlen(hint);
        FILL(hint + used, size - used, SLIP_MESSAGE, {"question", SLIPS[i].question}, {"name", v->name},
             {"fixed", short_text(fixed, a)}, {"unit", v->unit});
        found = 1;
        if (!all) break;
    }
    return found;
}

/* As params.slip_hint: every named slip (SLIP_UNITS) that fits, else the first generic one;
   0 (hint empty) if none fits or the variable has no plausible range. */
static int slip_hint(int vr, double value, char *hint, size_t size)
{
    hint[0] = '\0';
    for (int k = 0; k < N_PLAUSIBLE; k++) {
        const Plausible *p = &PLAUSIBLE[k];
        if (p->vr == vr)
            return slip_hints(p, &VARIABLES[vr], value, p->first_slip, p->n_slips, 1, hint, size) ||
                   slip_hints(p, &VARIABLES[vr], value, FIRST_GENERIC_SLIP, N_GENERIC_SLIPS, 0, hint, size);
    }
    return 0;
}

/* As params.plausibility_warnings: a value accepted but far outside what a coal
   shearer has, logged as fmi2Warning with the likely unit slip. */
static fmi2Status plausibility_warnings(Instance *m)
{
    fmi2Status status = fmi2OK;
    char a[32], hint[800], text[1200];
    for (int k = 0; k < N_PLAUSIBLE; k++) {
        const Plausible *p = &PLAUSIBLE[k];
        const VariableInfo *v = &VARIABLES[p->vr];
        const double value = m->s.values[p->vr];
        if ((islessequal(p->low, value) && islessequal(value, p->high)) || (p->zero_allowed && value == 0.0))
            continue;
        if (!slip_hint(p->vr, value, hint, sizeof hint)) snprintf(hint, sizeof hint, "%s", NO_SLIP);
        FILL(text, sizeof text, PLAUSIBILITY_MESSAGE, {"name", v->name}, {"value", real_text(value, a)},
             {"unit", v->unit}, {"range", p->range}, {"what", PLAUSIBILITY_WHAT}, {"hint", hint});
        log_message(m, fmi2Warning, "%s", text);
        status = fmi2Warning;
    }
    return status;
}

/* Invalid parameters or initial state: fmi2Error (the error state), the reason logged here and
   repeated by every call refused in that state until fmi2Reset. */
static fmi2Status exit_initialization(Instance *m)
{
    char why[600];
    if (initial_outputs(m, m->s.values + VR_OUTPUTS, why, sizeof why)) {
        memset(m->s.values + VR_OUTPUTS, 0, sizeof(double) * SHEARER_N_OUTPUTS);
        memset(m->s.init_error, 0, sizeof m->s.init_error);
        snprintf(m->s.init_error, sizeof m->s.init_error, "initialization failed: %s", why);
        log_message(m, fmi2Error, "%s", m->s.init_error);
        return fmi2Error;
    }
    memcpy(m->s.x, m->s.values + VR_X0, sizeof m->s.x);
    shearer_port_strokes(m->s.values + VR_OUTPUTS, m->s.port_ref);   /* the cylinders evaluate at the initial strokes */
    return plausibility_warnings(m);
}

static fmi2Status exit_initialization_mode(fmi2Component c)
{
    ENTER(fmi2ExitInitializationMode);
    LEAVE(fmi2ExitInitializationMode, exit_initialization(m));
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c)
{
    ENTER(fmi2Terminate);
    LEAVE(fmi2Terminate, fmi2OK);
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c)
{
    ENTER(fmi2Reset);
    fresh_snapshot(&m->s);
    LEAVE(fmi2Reset, fmi2OK);
}

/* -- FMI: variables -------------------------------------------------------------------- */

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    ENTER(fmi2GetReal);
    return get_values(m, vr, nvr, value, T_REAL, "fmi2GetReal");
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[])
{
    ENTER(fmi2SetReal);
    fmi2Status status = fmi2OK;
    if (!arrays_given(m, vr, nvr, value, "fmi2SetReal")) return fmi2Error;
    for (size_t i = 0; i < nvr; i++)   /* every value is tried, as the pythonfmu FMU does */
        if (set_value(m, vr[i], value[i], T_REAL, "fmi2SetReal") != fmi2OK) status = fmi2Error;
    return status;
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Boolean value[])
{
    ENTER(fmi2GetBoolean);
    if (!arrays_given(m, vr, nvr, value, "fmi2GetBoolean")) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        if (!known_vr(m, vr[i], T_BOOLEAN, "fmi2GetBoolean")) return fmi2Error;
        value[i] = m->s.values[vr[i]] != 0.0 ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Boolean value[])
{
    ENTER(fmi2SetBoolean);
    fmi2Status status = fmi2OK;
    if (!arrays_given(m, vr, nvr, value, "fmi2SetBoolean")) return fmi2Error;
    for (size_t i = 0; i < nvr; i++)
        if (set_value(m, vr[i], value[i] != fmi2False ? 1.0 : 0.0, T_BOOLEAN, "fmi2SetBoolean") != fmi2OK)
            status = fmi2Error;
    return status;
}

/* CoalShearer has no Integer or String variable: any value reference is refused. */
static fmi2Status no_variable_of_type(Instance *m, const fmi2ValueReference vr[], size_t nvr,
                                      const void *value, int type, const char *function)
{
    if (!arrays_given(m, vr, nvr, value, function)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    known_vr(m, vr[0], type, function);   /* logs why */
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Integer value[])
{
    ENTER(fmi2GetInteger);
    return no_variable_of_type(m, vr, nvr, value, T_INTEGER, "fmi2GetInteger");
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Integer value[])
{
    ENTER(fmi2SetInteger);
    return no_variable_of_type(m, vr, nvr, value, T_INTEGER, "fmi2SetInteger");
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     fmi2String value[])
{
    ENTER(fmi2GetString);
    return no_variable_of_type(m, vr, nvr, value, T_STRING, "fmi2GetString");
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     const fmi2String value[])
{
    ENTER(fmi2SetString);
    return no_variable_of_type(m, vr, nvr, value, T_STRING, "fmi2SetString");
}

/* -- FMI: the step ------------------------------------------------------------------------ */

/* As stepper.checked_step and HeldInputStepper.step: the step size, then the
   time, then the substep count; the inputs and the resulting state are checked
   by shearer_do_step, which changes nothing when it refuses (fmi2Discard: the
   instance is then stepFailed until fmi2SetFMUstate or fmi2Reset). */
static fmi2Status do_step(Instance *m, const double t, const double H)
{
    char a[32], b[32], d[32], text[1200];
    if (!(isfinite(H) && isgreater(H, 0.0))) {
        FILL(text, sizeof text, STEP_SIZE_MESSAGE, {"H", real_text(H, a)});
        log_message(m, fmi2Discard, "%s", text);
        return fmi2Discard;
    }
    if (!shearer_time_matches(t, m->s.time)) {
        FILL(text, sizeof text, STEP_TIME_MESSAGE, {"t", real_text(t, a)}, {"what", STEP_WHAT},
             {"model_t", real_text(m->s.time, b)});
        log_message(m, fmi2Discard, "%s", text);
        return fmi2Discard;
    }
    double *values = m->s.values, inputs[SHEARER_N_INPUTS];
    const double max_step = values[VR_RK4_MAX_STEP];
    const long n = shearer_substep_count(H, max_step);
    if (n == 0) {
        char most[24];
        snprintf(most, sizeof most, "%ld", SHEARER_MAX_SUBSTEPS);
        FILL(text, sizeof text, SUBSTEPS_MESSAGE, {"H", real_text(H, a)}, {"max_substeps", most},
             {"max_step", real_text(max_step, b)});
        log_message(m, fmi2Discard, "%s", text);
        return fmi2Discard;
    }
    long where = -1;
    double strokes[4];
    kernel_inputs(values, inputs);
    shearer_port_strokes(values + VR_OUTPUTS, strokes);
    shearer_refer_port(inputs, strokes, m->s.port_ref);
    int status = shearer_do_step(m->s.x, H, n, inputs, NULL, values + VR_PARAMS,
                                 values[VR_EXTERNAL_HYDRAULICS] != 0.0, values + VR_OUTPUTS, m->work, &where);
    if (status == SHEARER_OK) {
        m->s.time = t + H;
        shearer_next_reference(strokes, H, m->s.port_ref);
        return fmi2OK;
    }
    if ((status == SHEARER_INPUT_NOT_FINITE || status == SHEARER_INPUT_TOO_LARGE) && where >= 0 &&
        where < SHEARER_N_INPUTS) {
        const char *name = KERNEL_INPUTS[where], *unit = "";
        for (int i = 0; i < N_FMU_INPUTS; i++)
            if (INPUT_SLOTS[i] == where) name = VARIABLES[VR_INPUTS + i].name, unit = VARIABLES[VR_INPUTS + i].unit;
        const char *value = real_text(inputs[where], a);
        if (status == SHEARER_INPUT_NOT_FINITE)
            FILL(text, sizeof text, INPUT_NOT_FINITE_MESSAGE, {"name", name}, {"value", value});
        else
            FILL(text, sizeof text, INPUT_TOO_LARGE_MESSAGE, {"name", name}, {"value", value}, {"unit", unit},
                 {"limit:g", g_text(SHEARER_MAX_INPUT, b)});
        log_message(m, fmi2Discard, "%s", text);
    } else if (status == SHEARER_STATE_REFUSED && where >= 0 && where < N_STATE_CHECKS) {
        char state[400], problem[500];
        state_text(m->work + SHEARER_TRIAL_OFFSET, VR_OUTPUTS, state, sizeof state);
        snprintf(problem, sizeof problem, "%s (%s)", STATE_CHECKS[where], state);
        FILL(text, sizeof text, STEP_REFUSED_MESSAGE, {"t", real_text(t, a)}, {"H", real_text(H, b)},
             {"problem", problem});
        log_message(m, fmi2Discard, "%s", text);
    } else {
        log_message(m, fmi2Discard, "doStep at t = %s s: the generated doStep returned status %d (code %ld); "
                    "state unchanged", real_text(t, d), status, where);
    }
    return fmi2Discard;
}

static fmi2Status step(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize)
{
    ENTER(fmi2DoStep);
    LEAVE(fmi2DoStep, do_step(m, currentCommunicationPoint, communicationStepSize));
}

/* Allowed only while a step is pending (stepInProgress), which this FMU never has:
   ENTER always refuses it with fmi2Error. */
FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c)
{
    ENTER(fmi2CancelStep);
    return fmi2Error;
}

/* Statuses of an asynchronous step: this FMU never has one. fmi2Discard
   answers a status kind that does not apply, as FMI 2.0 says. */
FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    ENTER(fmi2GetStatus);
    (void)s, (void)value, (void)m;
    return fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    ENTER(fmi2GetIntegerStatus);
    (void)s, (void)value, (void)m;
    return fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    ENTER(fmi2GetStringStatus);
    (void)s, (void)value, (void)m;
    return fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    ENTER(fmi2GetRealStatus);
    if (!value) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = m->s.time;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    ENTER(fmi2GetBooleanStatus);
    if (!value) return fmi2Error;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False;   /* the FMU never asks the master to stop */
    return fmi2OK;
}

static fmi2Status not_provided(Instance *m, const char *function, const char *why)
{
    log_message(m, fmi2Error, "%s is not provided: %s", function, why);
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    ENTER(fmi2SetRealInputDerivatives);
    return not_provided(m, "fmi2SetRealInputDerivatives", "canInterpolateInputs is false (inputs are held)");
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[], fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    ENTER(fmi2GetRealOutputDerivatives);
    return not_provided(m, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    ENTER(fmi2GetDirectionalDerivative);
    return not_provided(m, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false");
}

/* -- FMI: FMU state ------------------------------------------------------------------------- */

static Snapshot *state_of(Instance *m, fmi2FMUstate state, const char *function)
{
    Snapshot *s = (Snapshot *)state;
    if (!registry_has(&live_states, s) || s->magic != STATE_MAGIC) {
        log_message(m, fmi2Error, "%s: %s is not an FMU state of %s", function, s ? "the pointer" : "NULL",
                    MODEL_IDENTIFIER);
        return NULL;
    }
    return s;
}

/* A new FMU state, registered as live; NULL (logged) if out of memory. */
static Snapshot *new_state(Instance *m, const char *function)
{
    Snapshot *s = malloc(sizeof *s);
    if (s && registry_add(&live_states, s)) return s;
    free(s);
    log_message(m, fmi2Error, "%s: out of memory", function);
    return NULL;
}

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    ENTER(fmi2GetFMUstate);
    if (!FMUstate) {
        log_message(m, fmi2Error, "fmi2GetFMUstate: FMUstate is NULL");
        return fmi2Error;
    }
    Snapshot *s = *FMUstate ? state_of(m, *FMUstate, "fmi2GetFMUstate") : new_state(m, "fmi2GetFMUstate");
    if (!s) return fmi2Error;
    memcpy(s, &m->s, sizeof *s);
    *FMUstate = s;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    ENTER(fmi2SetFMUstate);
    Snapshot *s = state_of(m, FMUstate, "setting the FMU state failed, the instance is unchanged");
    if (!s) return fmi2Error;
    memcpy(&m->s, s, sizeof *s);   /* its life-cycle state too */
    LEAVE(fmi2SetFMUstate, fmi2OK);
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    ENTER(fmi2FreeFMUstate);
    if (!FMUstate || !*FMUstate) return fmi2OK;   /* nothing to free */
    Snapshot *s = state_of(m, *FMUstate, "fmi2FreeFMUstate");
    if (!s || !registry_remove(&live_states, s)) return fmi2Error;
    s->magic = 0;
    free(s);
    *FMUstate = NULL;
    return fmi2OK;
}

/* Serialized state: magic, version, payload size, the instantiation token
   (so only this FMU's instances accept it), an FNV-1a checksum, the Snapshot. */
#define HEADER_BYTES (8 + 4 + 4 + 8 + TOKEN_BYTES)
#define BLOB_BYTES (HEADER_BYTES + sizeof(Snapshot))

static uint64_t checksum(const unsigned char *bytes, size_t n)
{
    uint64_t h = 1469598103934665603ull;
    for (size_t i = 0; i < n; i++) h = (h ^ bytes[i]) * 1099511628211ull;
    return h;
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    ENTER(fmi2SerializedFMUstateSize);
    if (!size) {
        log_message(m, fmi2Error, "fmi2SerializedFMUstateSize: size is NULL");
        return fmi2Error;
    }
    if (!state_of(m, FMUstate, "fmi2SerializedFMUstateSize")) return fmi2Error;
    *size = BLOB_BYTES;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                             size_t size)
{
    ENTER(fmi2SerializeFMUstate);
    const Snapshot *s = state_of(m, FMUstate, "fmi2SerializeFMUstate");
    if (!s) return fmi2Error;
    if (!serializedState || size != BLOB_BYTES) {
        log_message(m, fmi2Error, "fmi2SerializeFMUstate: needs a buffer of %lu bytes (got %s, %lu bytes)",
                    (unsigned long)BLOB_BYTES, serializedState ? "one" : "NULL", (unsigned long)size);
        return fmi2Error;
    }
    unsigned char *out = (unsigned char *)serializedState;
    const uint32_t version = BLOB_VERSION, zero = 0;
    const uint64_t sum = checksum((const unsigned char *)s, sizeof *s);
    char token[TOKEN_BYTES] = {0};
    strncpy(token, INSTANTIATION_TOKEN, TOKEN_BYTES - 1);
    memcpy(out, BLOB_MAGIC, 8);
    memcpy(out + 8, &version, 4);
    memcpy(out + 12, &zero, 4);
    memcpy(out + 16, &sum, 8);
    memcpy(out + 24, token, TOKEN_BYTES);
    memcpy(out + HEADER_BYTES, s, sizeof *s);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                               fmi2FMUstate *FMUstate)
{
    ENTER(fmi2DeSerializeFMUstate);
    const unsigned char *in = (const unsigned char *)serializedState;
    const char *problem = NULL;
    uint32_t version = 0;
    uint64_t sum = 0;
    Snapshot s;
    if (!FMUstate) problem = "FMUstate is NULL";
    else if (*FMUstate && !state_of(m, *FMUstate, "fmi2DeSerializeFMUstate")) return fmi2Error;
    else if (!in) problem = "serializedState is NULL";
    else if (size != BLOB_BYTES || memcmp(in, BLOB_MAGIC, 8) != 0) problem = "not a serialized state of this FMU";
    else {
        char token[TOKEN_BYTES] = {0};
        strncpy(token, INSTANTIATION_TOKEN, TOKEN_BYTES - 1);
        memcpy(&version, in + 8, 4);
        memcpy(&sum, in + 16, 8);
        memcpy(&s, in + HEADER_BYTES, sizeof s);
        if (version != BLOB_VERSION) problem = "a state of another version of this FMU";
        else if (memcmp(in + 24, token, TOKEN_BYTES) != 0) problem = "a state of another build of this FMU";
        else if (checksum((const unsigned char *)&s, sizeof s) != sum) problem = "checksum mismatch (damaged bytes)";
        else if (s.magic != STATE_MAGIC || s.init_error[sizeof s.init_error - 1] != '\0' ||
                 !(s.mode & ST_SAVABLE) || (s.mode & (s.mode - 1)) != 0)   /* one state of the table */
            problem = "inconsistent contents";
    }
    if (problem) {
        log_message(m, fmi2Error, "fmi2DeSerializeFMUstate: refused, %s (%lu bytes)", problem,
                    (unsigned long)size);
        return fmi2Error;
    }
    /* the state handed in is overwritten in place (FMI 2.0), else a new one is made */
    Snapshot *copy = *FMUstate ? (Snapshot *)*FMUstate : new_state(m, "fmi2DeSerializeFMUstate");
    if (!copy) return fmi2Error;
    memcpy(copy, &s, sizeof s);
    *FMUstate = copy;
    return fmi2OK;
}

/* -- FMI: the functions that compute, in the FMU's own floating-point environment (above) -- */

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    IN_FMU_ENVIRONMENT(setup_experiment(c, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime));
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    IN_FMU_ENVIRONMENT(exit_initialization_mode(c));
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    IN_FMU_ENVIRONMENT(step(c, currentCommunicationPoint, communicationStepSize));
}
