/* A compact C host that runs one case and writes every output of every step as raw
   doubles, so that two builds (linux64 .so, win64 .dll under Wine) can be compared bit
   for bit (tests/fmu/test_wine.py). Portable C99: dlopen or LoadLibrary. The host does
   no arithmetic of its own beyond t_k = k * H: the loads come sampled in the case file.

       case_host fmu LIBRARY GUID CASE OUT      an FMI 2.0 co-simulation FMU's binary
       case_host dostep LIBRARY CASE OUT        a compiled doStep (shearer_core/_dostep.h)

   CASE holds little-endian doubles (counts too):
     fmu:    n_set, (vr, value) x n_set, n_in, vr x n_in, n_out, vr x n_out, n_steps, H,
             inputs n_steps x n_in (row k: the inputs set before the step from k H)
     dostep: n_p, p x n_p, x0 x SHEARER_N_STATES, external, n_sub, n_steps, H, n_in (must be
             SHEARER_N_INPUTS), inputs n_steps x n_in
   OUT: (n_steps + 1) rows of the outputs (after initialization, then after each step).
   Prints "ok N" and exits 0 only when every call returned fmi2OK / SHEARER_OK; otherwise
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
typedef void Outputs(const double *, const double *, const double *, int, double *);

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

    outputs(x, inputs, p, external, row);
    fwrite(row, sizeof *row, SHEARER_N_OUTPUTS, out);
    for (long k = 0; k < n_steps; k++) {
        long where = -1;
        int status = do_step(x, H, n_sub, inputs + k * n_in, NULL, p, external, row, work, &where);   /* held */
        if (status != SHEARER_OK) fail(3, "shearer_do_step refused a step", k);
        if (fwrite(row, sizeof *row, SHEARER_N_OUTPUTS, out) != SHEARER_N_OUTPUTS) fail(2, "cannot write", k);
    }
    return (int)n_steps;
}

int main(int argc, char **argv)
{
    int fmu = argc == 6 && strcmp(argv[1], "fmu") == 0, dostep = argc == 5 && strcmp(argv[1], "dostep") == 0;
    if (!fmu && !dostep) {
        fprintf(stderr, "usage: case_host fmu LIBRARY GUID CASE OUT | case_host dostep LIBRARY CASE OUT\n");
        return 2;
    }
    void *library = open_library(argv[2]);
    if (!library) fail(3, "cannot load the library", 0);
    read_case(argv[fmu ? 4 : 3]);
    FILE *out = fopen(argv[fmu ? 5 : 4], "wb");
    if (!out) fail(2, "cannot open the output file", 0);
    int steps = fmu ? run_fmu(library, argv[3], out) : run_dostep(library, out);
    if (fclose(out) != 0) fail(2, "cannot close the output file", 0);
    printf("ok %d\n", steps);
    return 0;
}
