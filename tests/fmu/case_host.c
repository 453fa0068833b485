/* A compact C host that runs one case and writes every output of every step as raw
   doubles, so that two builds (linux64 .so, win64 .dll under Wine) can be compared bit
   for bit (tests/fmu/test_wine.py). Portable C99: dlopen or LoadLibrary. The host does
   no arithmetic of its own beyond t_k = k * H (and fmi3iu's interpolant): the loads come sampled
   in the case file.

       case_host fmu LIBRARY GUID CASE OUT      an FMI 2.0 co-simulation FMU's binary
       case_host fmi3 LIBRARY TOKEN CASE OUT    an FMI 3.0 co-simulation FMU's binary (same case)
       case_host fmi3iu LIBRARY TOKEN CASE OUT  the same with intermediate update: the inputs are the
                                                requiredIntermediateVariables, and at each update the
                                                callback sets them to the case's piecewise-linear
                                                interpolant, row_k + (time - t_k) / H (row_k+1 - row_k)
                                                (the last row held)
       case_host fmi3me LIBRARY TOKEN CASE OUT  the same through FMI 3.0 Model Exchange: classical RK4
                                                of step H over fmi3GetContinuousStateDerivatives, the
                                                inputs held over each step (what the doStep does)
       case_host dostep LIBRARY CASE OUT        a compiled doStep (shearer_core/_dostep.h)

   CASE holds little-endian doubles (counts too):
     fmu:    n_set, (vr, value) x n_set, n_in, vr x n_in, n_out, vr x n_out, n_steps, H,
             inputs n_steps x n_in (row k: the inputs set before the step from k H)
     dostep: n_p, p x n_p, x0 x SHEARER_N_STATES, external, n_sub, n_steps, H, n_in (must be
             SHEARER_N_INPUTS), inputs n_steps x n_in
   OUT: (n_steps + 1) rows of the outputs (after initialization, then after each step).
   Prints "ok N" and exits 0 only when every call returned fmi2OK / fmi3OK / SHEARER_OK (and each
   fmi3DoStep reached t + H without early return, event or termination); otherwise
   prints what failed and exits 3 (2: usage or files). */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
static void *open_library(const char *path) { return (void *)LoadLibraryA(path); }
static void *symbol(void *library, const char *name) { return (void *)GetProcAddress((HMODULE)library, name); }
#else
#include <dlfcn.h>
static void *open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *symbol(void *library, const char *name) { return dlsym(library, name); }
#endif

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"
#include "_dostep.h"

static double *case_data;
static long case_size, case_at;

static void fail(int code, const char *what, long detail)
{
    printf("FAILED: %s (%ld)\n", what, detail);
    exit(code);
}

static double next(void)
{
    if (case_at >= case_size) fail(2, "case file too short", case_size);
    return case_data[case_at++];
}

static long next_count(void)
{
    double v = next();
    if (!(v >= 0 && v <= 1e9) || v != (double)(long)v) fail(2, "bad count in case file", case_at);
    return (long)v;
}

static void read_case(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) fail(2, "cannot open case file", 0);
    fseek(f, 0, SEEK_END);
    long bytes = ftell(f);
    fseek(f, 0, SEEK_SET);
    case_size = bytes / (long)sizeof(double);
    case_data = malloc((size_t)bytes + 1);
    if (!case_data || fread(case_data, sizeof(double), (size_t)case_size, f) != (size_t)case_size)
        fail(2, "cannot read case file", bytes);
    fclose(f);
}

static void *needed(void *library, const char *name)
{
    void *address = symbol(library, name);
    if (!address) {
        printf("FAILED: %s is not exported\n", name);
        exit(3);
    }
    return address;
}

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    va_list args;
    (void)env;
    fprintf(stderr, "[%s %d %s] ", name ? name : "?", (int)status, category ? category : "");
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fprintf(stderr, "\n");
}

#define OK(call) do { fmi2Status s_ = (call); if (s_ != fmi2OK) fail(3, #call, (long)s_); } while (0)

static int run_fmu(void *library, const char *guid, FILE *out)
{
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)needed(library, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)needed(library, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)needed(library,
                                                                                          "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *leave = (fmi2ExitInitializationModeTYPE *)needed(library,
                                                                                       "fmi2ExitInitializationMode");
    fmi2SetRealTYPE *set_real = (fmi2SetRealTYPE *)needed(library, "fmi2SetReal");
    fmi2GetRealTYPE *get_real = (fmi2GetRealTYPE *)needed(library, "fmi2GetReal");
    fmi2DoStepTYPE *do_step = (fmi2DoStepTYPE *)needed(library, "fmi2DoStep");
    fmi2TerminateTYPE *terminate = (fmi2TerminateTYPE *)needed(library, "fmi2Terminate");
    fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)needed(library, "fmi2FreeInstance");
    static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

    long n_set = next_count();
    fmi2ValueReference *set_vr = malloc(sizeof *set_vr * (size_t)(n_set + 1));
    double *set_value = malloc(sizeof *set_value * (size_t)(n_set + 1));
    for (long i = 0; i < n_set; i++) {
        set_vr[i] = (fmi2ValueReference)next_count();
        set_value[i] = next();
    }
    long n_in = next_count();
    fmi2ValueReference *in_vr = malloc(sizeof *in_vr * (size_t)(n_in + 1));
    for (long i = 0; i < n_in; i++) in_vr[i] = (fmi2ValueReference)next_count();
    long n_out = next_count();
    fmi2ValueReference *out_vr = malloc(sizeof *out_vr * (size_t)(n_out + 1));
    for (long i = 0; i < n_out; i++) out_vr[i] = (fmi2ValueReference)next_count();
    long n_steps = next_count();
    double H = next();
    if (case_size - case_at != n_steps * n_in) fail(2, "inputs: not n_steps x n_in doubles", case_size - case_at);
    const double *inputs = case_data + case_at;
    double *row = malloc(sizeof *row * (size_t)(n_out + 1));

    fmi2Component c = instantiate("case", fmi2CoSimulation, guid, NULL, &callbacks, fmi2False, fmi2False);
    if (!c) fail(3, "fmi2Instantiate returned NULL", 0);
    OK(setup(c, fmi2False, 0.0, 0.0, fmi2True, (double)n_steps * H));
    if (n_set) OK(set_real(c, set_vr, (size_t)n_set, set_value));
    OK(enter(c));
    if (n_in && n_steps) OK(set_real(c, in_vr, (size_t)n_in, inputs));
    OK(leave(c));
    OK(get_real(c, out_vr, (size_t)n_out, row));
    fwrite(row, sizeof *row, (size_t)n_out, out);
    for (long k = 0; k < n_steps; k++) {
        if (n_in) OK(set_real(c, in_vr, (size_t)n_in, inputs + k * n_in));
        OK(do_step(c, (double)k * H, H, fmi2True));
        OK(get_real(c, out_vr, (size_t)n_out, row));
        if (fwrite(row, sizeof *row, (size_t)n_out, out) != (size_t)n_out) fail(2, "cannot write", k);
    }
    OK(terminate(c));
    free_instance(c);
    free(set_vr), free(set_value), free(in_vr), free(out_vr), free(row);
    return (int)n_steps;
}

typedef int DoStep(double *, double, long, const double *, const double *, const double *, int, double *, double *,
                   long *);
typedef void Outputs(const double *, const double *, const double *, int, double *, double *);

static int run_dostep(void *library, FILE *out)
{
    DoStep *do_step = (DoStep *)needed(library, "shearer_do_step");
    Outputs *outputs = (Outputs *)needed(library, "shearer_outputs");
    static double work[SHEARER_WORK_SIZE];
    double x[SHEARER_N_STATES], row[SHEARER_N_OUTPUTS];
    long n_p = next_count();
    if (n_p != SHEARER_N_PARAMS) fail(2, "n_p is not SHEARER_N_PARAMS", n_p);
    double *p = case_data + case_at;
    case_at += n_p;
    for (int i = 0; i < SHEARER_N_STATES; i++) x[i] = next();
    int external = next() != 0.0;
    long n_sub = next_count(), n_steps = next_count();
    double H = next();
    long n_in = next_count();
    if (n_in != SHEARER_N_INPUTS) fail(2, "n_in is not SHEARER_N_INPUTS", n_in);
    if (case_size - case_at != n_steps * n_in) fail(2, "inputs: not n_steps x n_in doubles", case_size - case_at);
    const double *inputs = case_data + case_at;

    outputs(x, inputs, p, external, row, work);
    fwrite(row, sizeof *row, SHEARER_N_OUTPUTS, out);
    for (long k = 0; k < n_steps; k++) {
        long where = -1;
        int status = do_step(x, H, n_sub, inputs + k * n_in, NULL, p, external, row, work, &where);   /* held */
        if (status != SHEARER_OK) fail(3, "shearer_do_step refused a step", k);
        if (fwrite(row, sizeof *row, SHEARER_N_OUTPUTS, out) != SHEARER_N_OUTPUTS) fail(2, "cannot write", k);
    }
    return (int)n_steps;
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env;
    fprintf(stderr, "[fmi3 %d %s] %s\n", (int)status, category ? category : "", message ? message : "");
}

#define OK3(call) do { fmi3Status s_ = (call); if (s_ != fmi3OK) fail(3, #call, (long)s_); } while (0)

/* fmi3iu's intermediate update: the inputs between rows k and k + 1 of the case. */
typedef struct {
    fmi3SetFloat64TYPE *set_float;
    fmi3Instance instance;
    const fmi3ValueReference *vr;
    const double *row, *next_row;
    long n;
    double t, H;
    double *values;
    int failed;
} Interpolant;

static void interpolate(fmi3InstanceEnvironment env, fmi3Float64 time, fmi3Boolean set_requested,
                        fmi3Boolean get_allowed, fmi3Boolean step_finished, fmi3Boolean can_return_early,
                        fmi3Boolean *early_return_requested, fmi3Float64 *early_return_time)
{
    Interpolant *u = (Interpolant *)env;
    (void)get_allowed, (void)step_finished, (void)can_return_early, (void)early_return_time;
    *early_return_requested = fmi3False;
    if (!set_requested) return;
    const double s = (time - u->t) / u->H;
    for (long i = 0; i < u->n; i++) u->values[i] = u->row[i] + s * (u->next_row[i] - u->row[i]);
    if (u->set_float(u->instance, u->vr, (size_t)u->n, u->values, (size_t)u->n) != fmi3OK) u->failed = 1;
}

/* The FMI 2.0 case through FMI 3.0 co-simulation: parameters set in instantiated, the first
   inputs in initialization mode, then set, fmi3DoStep, get per step; with intermediate, the
   inputs also at each intermediate update (interpolate). */
static int run_fmi3(void *library, const char *token, FILE *out, int intermediate)
{
    fmi3InstantiateCoSimulationTYPE *instantiate =
        (fmi3InstantiateCoSimulationTYPE *)needed(library, "fmi3InstantiateCoSimulation");
    fmi3EnterInitializationModeTYPE *enter =
        (fmi3EnterInitializationModeTYPE *)needed(library, "fmi3EnterInitializationMode");
    fmi3ExitInitializationModeTYPE *leave =
        (fmi3ExitInitializationModeTYPE *)needed(library, "fmi3ExitInitializationMode");
    fmi3SetFloat64TYPE *set_float = (fmi3SetFloat64TYPE *)needed(library, "fmi3SetFloat64");
    fmi3GetFloat64TYPE *get_float = (fmi3GetFloat64TYPE *)needed(library, "fmi3GetFloat64");
    fmi3DoStepTYPE *do_step = (fmi3DoStepTYPE *)needed(library, "fmi3DoStep");
    fmi3TerminateTYPE *terminate = (fmi3TerminateTYPE *)needed(library, "fmi3Terminate");
    fmi3FreeInstanceTYPE *free_instance = (fmi3FreeInstanceTYPE *)needed(library, "fmi3FreeInstance");

    long n_set = next_count();
    fmi3ValueReference *set_vr = malloc(sizeof *set_vr * (size_t)(n_set + 1));
    double *set_value = malloc(sizeof *set_value * (size_t)(n_set + 1));
    for (long i = 0; i < n_set; i++) {
        set_vr[i] = (fmi3ValueReference)next_count();
        set_value[i] = next();
    }
    long n_in = next_count();
    fmi3ValueReference *in_vr = malloc(sizeof *in_vr * (size_t)(n_in + 1));
    for (long i = 0; i < n_in; i++) in_vr[i] = (fmi3ValueReference)next_count();
    long n_out = next_count();
    fmi3ValueReference *out_vr = malloc(sizeof *out_vr * (size_t)(n_out + 1));
    for (long i = 0; i < n_out; i++) out_vr[i] = (fmi3ValueReference)next_count();
    long n_steps = next_count();
    double H = next();
    if (case_size - case_at != n_steps * n_in) fail(2, "inputs: not n_steps x n_in doubles", case_size - case_at);
    const double *inputs = case_data + case_at;
    double *row = malloc(sizeof *row * (size_t)(n_out + 1));

    Interpolant u = {set_float, NULL, in_vr, inputs, inputs, n_in, 0.0, H, malloc(sizeof(double) * (size_t)(n_in + 1)),
                     0};
    fmi3Instance c = instantiate("case", token, NULL, fmi3False, fmi3True, fmi3False, fmi3False,
                                 intermediate ? in_vr : NULL, intermediate ? (size_t)n_in : 0, &u, logger3,
                                 intermediate ? interpolate : NULL);
    if (!c) fail(3, "fmi3InstantiateCoSimulation returned NULL", 0);
    u.instance = c;
    if (n_set) OK3(set_float(c, set_vr, (size_t)n_set, set_value, (size_t)n_set));
    OK3(enter(c, fmi3False, 0.0, 0.0, fmi3True, (double)n_steps * H));
    if (n_in && n_steps) OK3(set_float(c, in_vr, (size_t)n_in, inputs, (size_t)n_in));
    OK3(leave(c));
    OK3(get_float(c, out_vr, (size_t)n_out, row, (size_t)n_out));
    fwrite(row, sizeof *row, (size_t)n_out, out);
    for (long k = 0; k < n_steps; k++) {
        fmi3Boolean event = fmi3True, stop = fmi3True, early = fmi3True;
        double reached = -1.0;
        if (n_in) OK3(set_float(c, in_vr, (size_t)n_in, inputs + k * n_in, (size_t)n_in));
        u.t = (double)k * H;
        u.row = inputs + k * n_in;
        u.next_row = k + 1 < n_steps ? u.row + n_in : u.row;
        OK3(do_step(c, (double)k * H, H, fmi3True, &event, &stop, &early, &reached));
        if (event || stop || early || reached != (double)k * H + H) fail(3, "fmi3DoStep did not reach t + H", k);
        if (u.failed) fail(3, "fmi3SetFloat64 in intermediate update", k);
        OK3(get_float(c, out_vr, (size_t)n_out, row, (size_t)n_out));
        if (fwrite(row, sizeof *row, (size_t)n_out, out) != (size_t)n_out) fail(2, "cannot write", k);
    }
    OK3(terminate(c));
    free_instance(c);
    free(set_vr), free(set_value), free(in_vr), free(out_vr), free(row), free(u.values);
    return (int)n_steps;
}

/* The case through Model Exchange, integrated here by the classical RK4 the doStep uses (one
   stage per derivative call, inputs held over the step): x_{k+1} = x_k + H/6 (k1 + 2 k2 + 2 k3 + k4). */
#define ME_STATES 10
static int run_fmi3_me(void *library, const char *token, FILE *out)
{
    fmi3InstantiateModelExchangeTYPE *instantiate =
        (fmi3InstantiateModelExchangeTYPE *)needed(library, "fmi3InstantiateModelExchange");
    fmi3EnterInitializationModeTYPE *enter =
        (fmi3EnterInitializationModeTYPE *)needed(library, "fmi3EnterInitializationMode");
    fmi3ExitInitializationModeTYPE *leave =
        (fmi3ExitInitializationModeTYPE *)needed(library, "fmi3ExitInitializationMode");
    fmi3EnterContinuousTimeModeTYPE *continuous =
        (fmi3EnterContinuousTimeModeTYPE *)needed(library, "fmi3EnterContinuousTimeMode");
    fmi3UpdateDiscreteStatesTYPE *update = (fmi3UpdateDiscreteStatesTYPE *)needed(library, "fmi3UpdateDiscreteStates");
    fmi3GetNumberOfContinuousStatesTYPE *n_states =
        (fmi3GetNumberOfContinuousStatesTYPE *)needed(library, "fmi3GetNumberOfContinuousStates");
    fmi3GetContinuousStatesTYPE *get_x = (fmi3GetContinuousStatesTYPE *)needed(library, "fmi3GetContinuousStates");
    fmi3SetContinuousStatesTYPE *set_x = (fmi3SetContinuousStatesTYPE *)needed(library, "fmi3SetContinuousStates");
    fmi3GetContinuousStateDerivativesTYPE *get_dx =
        (fmi3GetContinuousStateDerivativesTYPE *)needed(library, "fmi3GetContinuousStateDerivatives");
    fmi3SetTimeTYPE *set_time = (fmi3SetTimeTYPE *)needed(library, "fmi3SetTime");
    fmi3CompletedIntegratorStepTYPE *completed =
        (fmi3CompletedIntegratorStepTYPE *)needed(library, "fmi3CompletedIntegratorStep");
    fmi3SetFloat64TYPE *set_float = (fmi3SetFloat64TYPE *)needed(library, "fmi3SetFloat64");
    fmi3GetFloat64TYPE *get_float = (fmi3GetFloat64TYPE *)needed(library, "fmi3GetFloat64");
    fmi3TerminateTYPE *terminate = (fmi3TerminateTYPE *)needed(library, "fmi3Terminate");
    fmi3FreeInstanceTYPE *free_instance = (fmi3FreeInstanceTYPE *)needed(library, "fmi3FreeInstance");

    long n_set = next_count();
    fmi3ValueReference *set_vr = malloc(sizeof *set_vr * (size_t)(n_set + 1));
    double *set_value = malloc(sizeof *set_value * (size_t)(n_set + 1));
    for (long i = 0; i < n_set; i++) {
        set_vr[i] = (fmi3ValueReference)next_count();
        set_value[i] = next();
    }
    long n_in = next_count();
    fmi3ValueReference *in_vr = malloc(sizeof *in_vr * (size_t)(n_in + 1));
    for (long i = 0; i < n_in; i++) in_vr[i] = (fmi3ValueReference)next_count();
    long n_out = next_count();
    fmi3ValueReference *out_vr = malloc(sizeof *out_vr * (size_t)(n_out + 1));
    for (long i = 0; i < n_out; i++) out_vr[i] = (fmi3ValueReference)next_count();
    long n_steps = next_count();
    double H = next();
    if (case_size - case_at != n_steps * n_in) fail(2, "inputs: not n_steps x n_in doubles", case_size - case_at);
    const double *inputs = case_data + case_at;
    double *row = malloc(sizeof *row * (size_t)(n_out + 1));
    double x[ME_STATES], stage[ME_STATES], k[4][ME_STATES];
    size_t nx = 0;
    fmi3Boolean b[6];
    double next_event = 0.0;

    fmi3Instance c = instantiate("case", token, NULL, fmi3False, fmi3True, NULL, logger3);
    if (!c) fail(3, "fmi3InstantiateModelExchange returned NULL", 0);
    OK3(n_states(c, &nx));
    if (nx != ME_STATES) fail(3, "not 10 continuous states", (long)nx);
    if (n_set) OK3(set_float(c, set_vr, (size_t)n_set, set_value, (size_t)n_set));
    OK3(enter(c, fmi3False, 0.0, 0.0, fmi3True, (double)n_steps * H));
    if (n_in && n_steps) OK3(set_float(c, in_vr, (size_t)n_in, inputs, (size_t)n_in));
    OK3(leave(c));
    OK3(update(c, &b[0], &b[1], &b[2], &b[3], &b[4], &next_event));
    OK3(continuous(c));
    OK3(get_x(c, x, nx));
    OK3(get_float(c, out_vr, (size_t)n_out, row, (size_t)n_out));
    fwrite(row, sizeof *row, (size_t)n_out, out);
    static const double at[4] = {0.0, 0.5, 0.5, 1.0};
    for (long s = 0; s < n_steps; s++) {
        const double t = (double)s * H;
        if (n_in) OK3(set_float(c, in_vr, (size_t)n_in, inputs + s * n_in, (size_t)n_in));
        for (int j = 0; j < 4; j++) {
            for (size_t i = 0; i < nx; i++) stage[i] = j == 0 ? x[i] : x[i] + at[j] * H * k[j - 1][i];
            OK3(set_time(c, t + at[j] * H));
            OK3(set_x(c, stage, nx));
            OK3(get_dx(c, k[j], nx));
        }
        for (size_t i = 0; i < nx; i++) x[i] += H / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
        OK3(set_time(c, t + H));
        OK3(set_x(c, x, nx));
        OK3(completed(c, fmi3True, &b[0], &b[1]));
        if (b[0] || b[1]) fail(3, "fmi3CompletedIntegratorStep asked for an event or to stop", s);
        OK3(get_float(c, out_vr, (size_t)n_out, row, (size_t)n_out));
        if (fwrite(row, sizeof *row, (size_t)n_out, out) != (size_t)n_out) fail(2, "cannot write", s);
    }
    OK3(terminate(c));
    free_instance(c);
    free(set_vr), free(set_value), free(in_vr), free(out_vr), free(row);
    return (int)n_steps;
}

int main(int argc, char **argv)
{
    int fmi3 = argc == 6 && strcmp(argv[1], "fmi3") == 0, fmi3me = argc == 6 && strcmp(argv[1], "fmi3me") == 0;
    int fmi3iu = argc == 6 && strcmp(argv[1], "fmi3iu") == 0;
    int fmu = fmi3 || fmi3me || fmi3iu || (argc == 6 && strcmp(argv[1], "fmu") == 0);
    int dostep = argc == 5 && strcmp(argv[1], "dostep") == 0;
    if (!fmu && !dostep) {
        fprintf(stderr, "usage: case_host fmu|fmi3|fmi3me|fmi3iu LIBRARY GUID CASE OUT | case_host dostep LIBRARY CASE "
                "OUT\n");
        return 2;
    }
    void *library = open_library(argv[2]);
    if (!library) fail(3, "cannot load the library", 0);
    read_case(argv[fmu ? 4 : 3]);
    FILE *out = fopen(argv[fmu ? 5 : 4], "wb");
    if (!out) fail(2, "cannot open the output file", 0);
    int steps = fmi3me ? run_fmi3_me(library, argv[3], out) : fmi3 || fmi3iu ? run_fmi3(library, argv[3], out, fmi3iu)
                : fmu ? run_fmu(library, argv[3], out) : run_dostep(library, out);
    if (fclose(out) != 0) fail(2, "cannot close the output file", 0);
    printf("ok %d\n", steps);
    return 0;
}
