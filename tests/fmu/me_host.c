/* A C host with no Python that integrates the native CoalShearer as FMI 2.0 Model Exchange with
   its own classical RK4, the loads linearly interpolated from a table at every stage time (so
   they are continuous in time). Built and run by tests/fmu/test_native_me.py, which compares its
   states with an independent high-accuracy solution.

       cc me_host.c -ldl -o me_host
       ./me_host BINARY GUID STARTS TABLE H T_END EVERY

   STARTS: lines "vr value" (start values set in instantiated mode; values as %.17g read back);
   TABLE: a first line "N vr_1 .. vr_N" (the inputs' value references), then rows "t u_1 .. u_N"
   at uniformly spaced t (held beyond the table's ends);
   H: the RK4 step; T_END; EVERY: print the states every EVERY steps (and at t = 0), one line
   "t x_1 .. x_10" each, %.17g. The states are read with fmi2GetContinuousStates. Exit status 1
   (with the FMU's last log line) if any call fails. */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#define NX 10
#define MAX_INPUTS 16

static char last_message[2048];

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env, (void)name, (void)category;
    if (status != fmi2OK) snprintf(last_message, sizeof last_message, "%s", message);
}

static void *symbol(void *library, const char *name)
{
    void *address = dlsym(library, name);
    if (!address) {
        fprintf(stderr, "%s is not exported\n", name);
        exit(2);
    }
    return address;
}

static void ok(fmi2Status status, const char *what)
{
    if (status != fmi2OK) {
        fprintf(stderr, "%s returned %d: %s\n", what, (int)status, last_message);
        exit(1);
    }
}

/* the input table */
static int n_inputs, n_rows;
static fmi2ValueReference input_vr[MAX_INPUTS];
static double *rows;   /* n_rows x (1 + n_inputs) */

static void read_table(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f || fscanf(f, "%d", &n_inputs) != 1 || n_inputs < 1 || n_inputs > MAX_INPUTS) exit(3);
    for (int i = 0; i < n_inputs; i++)
        if (fscanf(f, "%u", &input_vr[i]) != 1) exit(3);
    size_t capacity = 1024;
    rows = malloc(capacity * (1 + n_inputs) * sizeof *rows);
    for (;;) {
        if ((size_t)n_rows == capacity) rows = realloc(rows, (capacity *= 2) * (1 + n_inputs) * sizeof *rows);
        double *row = rows + (size_t)n_rows * (1 + n_inputs);
        if (fscanf(f, "%lf", &row[0]) != 1) break;
        for (int i = 0; i < n_inputs; i++)
            if (fscanf(f, "%lf", &row[1 + i]) != 1) exit(3);
        n_rows++;
    }
    fclose(f);
    if (n_rows < 2) exit(3);
}

/* the inputs at t, linear between the table's rows (the table's spacing is uniform) */
static void inputs_at(double t, double *u)
{
    const double t0 = rows[0], dt = rows[1 + n_inputs] - t0;
    long k = (long)((t - t0) / dt);
    if (k < 0) k = 0;
    if (k > n_rows - 2) k = n_rows - 2;
    const double *a = rows + (size_t)k * (1 + n_inputs), *b = a + 1 + n_inputs;
    const double w = (t - a[0]) / (b[0] - a[0]);
    for (int i = 0; i < n_inputs; i++) u[i] = a[1 + i] + w * (b[1 + i] - a[1 + i]);
}

static struct {
    fmi2InstantiateTYPE *Instantiate;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2NewDiscreteStatesTYPE *NewDiscreteStates;
    fmi2EnterContinuousTimeModeTYPE *EnterContinuousTimeMode;
    fmi2SetRealTYPE *SetReal;
    fmi2SetTimeTYPE *SetTime;
    fmi2SetContinuousStatesTYPE *SetContinuousStates;
    fmi2GetContinuousStatesTYPE *GetContinuousStates;
    fmi2GetDerivativesTYPE *GetDerivatives;
    fmi2CompletedIntegratorStepTYPE *CompletedIntegratorStep;
    fmi2TerminateTYPE *Terminate;
    fmi2FreeInstanceTYPE *FreeInstance;
} F;

/* x' at (t, x), the inputs at t */
static void derivative(fmi2Component c, double t, const double *x, double *dx)
{
    double u[MAX_INPUTS];
    inputs_at(t, u);
    ok(F.SetTime(c, t), "fmi2SetTime");
    ok(F.SetReal(c, input_vr, (size_t)n_inputs, u), "fmi2SetReal");
    ok(F.SetContinuousStates(c, x, NX), "fmi2SetContinuousStates");
    ok(F.GetDerivatives(c, dx, NX), "fmi2GetDerivatives");
}

static void print_state(double t, const double *x)
{
    printf("%.17g", t);
    for (int i = 0; i < NX; i++) printf(" %.17g", x[i]);
    printf("\n");
}

int main(int argc, char **argv)
{
    if (argc != 8) {
        fprintf(stderr, "usage: me_host BINARY GUID STARTS TABLE H T_END EVERY\n");
        return 2;
    }
    void *library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
#define LOAD(name) F.name = (fmi2##name##TYPE *)symbol(library, "fmi2" #name)
    LOAD(Instantiate); LOAD(SetupExperiment); LOAD(EnterInitializationMode); LOAD(ExitInitializationMode);
    LOAD(NewDiscreteStates); LOAD(EnterContinuousTimeMode); LOAD(SetReal); LOAD(SetTime);
    LOAD(SetContinuousStates); LOAD(GetContinuousStates); LOAD(GetDerivatives); LOAD(CompletedIntegratorStep);
    LOAD(Terminate); LOAD(FreeInstance);
    const double h = atof(argv[5]), t_end = atof(argv[6]);
    const long every = atol(argv[7]), n_steps = (long)(t_end / h + 0.5);
    read_table(argv[4]);

    const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = F.Instantiate("me", fmi2ModelExchange, argv[2], NULL, &callbacks, fmi2False, fmi2False);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate failed: %s\n", last_message);
        return 1;
    }
    FILE *starts = fopen(argv[3], "r");
    fmi2ValueReference vr;
    double value;
    while (starts && fscanf(starts, "%u %lf", &vr, &value) == 2) ok(F.SetReal(c, &vr, 1, &value), "fmi2SetReal");
    if (starts) fclose(starts);
    ok(F.SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
    ok(F.EnterInitializationMode(c), "fmi2EnterInitializationMode");
    double u[MAX_INPUTS];
    inputs_at(0.0, u);
    ok(F.SetReal(c, input_vr, (size_t)n_inputs, u), "fmi2SetReal");
    ok(F.ExitInitializationMode(c), "fmi2ExitInitializationMode");
    fmi2EventInfo info;
    do ok(F.NewDiscreteStates(c, &info), "fmi2NewDiscreteStates");
    while (info.newDiscreteStatesNeeded && !info.terminateSimulation);
    ok(F.EnterContinuousTimeMode(c), "fmi2EnterContinuousTimeMode");

    double x[NX], k1[NX], k2[NX], k3[NX], k4[NX], y[NX];
    ok(F.GetContinuousStates(c, x, NX), "fmi2GetContinuousStates");
    print_state(0.0, x);
    for (long n = 0; n < n_steps; n++) {
        const double t = n * h;   /* times from the step count: no drift */
        derivative(c, t, x, k1);
        for (int i = 0; i < NX; i++) y[i] = x[i] + 0.5 * h * k1[i];
        derivative(c, t + 0.5 * h, y, k2);
        for (int i = 0; i < NX; i++) y[i] = x[i] + 0.5 * h * k2[i];
        derivative(c, t + 0.5 * h, y, k3);
        for (int i = 0; i < NX; i++) y[i] = x[i] + h * k3[i];
        derivative(c, t + h, y, k4);
        for (int i = 0; i < NX; i++) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        ok(F.SetTime(c, (n + 1) * h), "fmi2SetTime");
        ok(F.SetContinuousStates(c, x, NX), "fmi2SetContinuousStates");
        fmi2Boolean enter_event_mode, terminate;
        ok(F.CompletedIntegratorStep(c, fmi2True, &enter_event_mode, &terminate), "fmi2CompletedIntegratorStep");
        if (enter_event_mode || terminate) {
            fprintf(stderr, "the FMU asked for an event or to terminate at t = %g\n", (n + 1) * h);
            return 1;
        }
        if ((n + 1) % every == 0) {
            double read[NX];
            ok(F.GetContinuousStates(c, read, NX), "fmi2GetContinuousStates");
            print_state((n + 1) * h, read);
        }
    }
    ok(F.Terminate(c), "fmi2Terminate");
    F.FreeInstance(c);
    free(rows);
    dlclose(library);
    return 0;
}
