/* A C host (no Python of its own) that steps a CoalShearer FMU and reads its
   outputs every step, either with one fmi2GetReal per output (as the FMI
   Compliance Checker does) or with one call for all of them. Used by
   bench/bench_c_host.py (the figures) and tests/fmu/test_fmu_threads.py (the
   mechanism). Run the pythonfmu FMU with the `shearer host-env` settings.

       cc -O2 -I FMI_HEADERS fmu_reads.c -ldl -lpthread -o fmu_reads
       ./fmu_reads MODE BINARY RESOURCE_URI GUID T_END H NTHREADS LOADS IN_VRS VR...

   MODE: "each" (one call per output), "batch" (one call for all), or
   "tstate" (a few steps, then whether this thread's Python thread state, as
   PyGILState_GetThisThreadState sees it, survives between fmi2 calls).
   NTHREADS instances, each stepped on a thread of its own, started together.
   LOADS: a file of doubles, len(IN_VRS) per step, set with one fmi2SetReal
   before each doStep (the inputs of a co-simulation), or "-" for none; IN_VRS:
   their value references, comma-separated ("-": none). VR...: the outputs read.
   Prints one JSON object per instance, then one for the run. */
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h"

#define MAX_VRS 256
#define MAX_THREADS 64

static struct {
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2TerminateTYPE *Terminate;
    fmi2GetRealTYPE *GetReal;
    fmi2SetRealTYPE *SetReal;
    fmi2DoStepTYPE *DoStep;
} fmi;

static const char *mode, *resources, *guid;
static double t_end, h;
static fmi2ValueReference vrs[MAX_VRS], in_vrs[MAX_VRS];
static size_t n_vrs, n_in;
static double *loads;   /* n_in per step, or NULL */
static long n_loads;    /* steps' worth of loads */
static pthread_barrier_t start_together;
static void *(*this_thread_state)(void);   /* PyGILState_GetThisThreadState, if libpython is loaded */

typedef struct {
    int index;
    double seconds, checksum;
    long steps, errors, tstate_kept, tstate_changed;
    void *first_tstate;
} Run;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env, (void)category;
    if (status > fmi2Warning) fprintf(stderr, "%s [%d]: %s\n", name, (int)status, message);
}

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

/* After an fmi2 call returned: does this thread still have the same Python thread state? */
static void note_tstate(Run *run)
{
    void *tstate = this_thread_state ? this_thread_state() : NULL;
    if (tstate != NULL && run->first_tstate == NULL) run->first_tstate = tstate;
    if (tstate != NULL && tstate == run->first_tstate) run->tstate_kept++;
    else run->tstate_changed++;
}

static void *simulate(void *arg)
{
    Run *run = arg;
    char name[32];
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Real values[MAX_VRS];
    snprintf(name, sizeof name, "instance%d", run->index);
    pthread_barrier_wait(&start_together);
    fmi2Component c = fmi.Instantiate(name, fmi2CoSimulation, guid, resources, &callbacks, fmi2False, fmi2False);
    if (c == NULL) {
        run->errors++;
        return NULL;
    }
    int tstate = strcmp(mode, "tstate") == 0, each = strcmp(mode, "each") == 0 || tstate;
    run->errors += fmi.SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, t_end) > fmi2Warning;
    run->errors += fmi.EnterInitializationMode(c) > fmi2Warning;
    run->errors += fmi.ExitInitializationMode(c) > fmi2Warning;
    long n = tstate ? 50 : (long)(t_end / h + 0.5);
    double start = now();
    for (long k = 0; k < n; k++) {
        if (loads != NULL && n_in > 0)
            run->errors += fmi.SetReal(c, in_vrs, n_in, &loads[(k < n_loads ? k : n_loads - 1) * n_in]) > fmi2Warning;
        run->errors += fmi.DoStep(c, k * h, h, fmi2True) > fmi2Warning;
        if (tstate) note_tstate(run);
        if (each) {
            for (size_t i = 0; i < n_vrs; i++) {
                run->errors += fmi.GetReal(c, &vrs[i], 1, &values[i]) > fmi2Warning;
                if (tstate) note_tstate(run);
            }
        } else {
            run->errors += fmi.GetReal(c, vrs, n_vrs, values) > fmi2Warning;
        }
        run->steps++;
    }
    run->seconds = now() - start;
    for (size_t i = 0; i < n_vrs; i++) run->checksum += values[i];
    fmi.Terminate(c);
    fmi.FreeInstance(c);
    return NULL;
}

static void *symbol(void *library, const char *name)
{
    void *f = dlsym(library, name);
    if (f == NULL) {
        fprintf(stderr, "%s not exported\n", name);
        exit(2);
    }
    return f;
}

int main(int argc, char **argv)
{
    if (argc < 11) {
        fprintf(stderr, "usage: fmu_reads each|batch|tstate BINARY RESOURCE_URI GUID T_END H NTHREADS "
                        "LOADS IN_VRS VR...\n");
        return 2;
    }
    mode = argv[1], resources = argv[3], guid = argv[4];
    t_end = atof(argv[5]), h = atof(argv[6]);
    int n_threads = atoi(argv[7]);
    n_vrs = (size_t)(argc - 10);
    if (n_vrs > MAX_VRS || n_threads < 1 || n_threads > MAX_THREADS) return 2;
    for (size_t i = 0; i < n_vrs; i++) vrs[i] = (fmi2ValueReference)strtoul(argv[10 + i], NULL, 10);
    for (char *p = argv[9]; strcmp(argv[9], "-") != 0 && *p != '\0' && n_in < MAX_VRS; n_in++) {
        in_vrs[n_in] = (fmi2ValueReference)strtoul(p, &p, 10);
        if (*p == ',') p++;
    }
    if (strcmp(argv[8], "-") != 0 && n_in > 0) {
        FILE *file = fopen(argv[8], "rb");
        if (file == NULL) {
            fprintf(stderr, "cannot open %s\n", argv[8]);
            return 2;
        }
        fseek(file, 0, SEEK_END);
        n_loads = ftell(file) / (long)(sizeof(double) * n_in);
        rewind(file);
        loads = malloc((size_t)(n_loads > 0 ? n_loads : 1) * n_in * sizeof(double));
        if (n_loads < 1 || fread(loads, sizeof(double) * n_in, (size_t)n_loads, file) != (size_t)n_loads) {
            fprintf(stderr, "%s: no whole step of %zu loads\n", argv[8], n_in);
            return 2;
        }
        fclose(file);
    }
    void *library = dlopen(argv[2], RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        fprintf(stderr, "%s\n", dlerror());
        return 2;
    }
    *(void **)&fmi.Instantiate = symbol(library, "fmi2Instantiate");
    *(void **)&fmi.FreeInstance = symbol(library, "fmi2FreeInstance");
    *(void **)&fmi.SetupExperiment = symbol(library, "fmi2SetupExperiment");
    *(void **)&fmi.EnterInitializationMode = symbol(library, "fmi2EnterInitializationMode");
    *(void **)&fmi.ExitInitializationMode = symbol(library, "fmi2ExitInitializationMode");
    *(void **)&fmi.Terminate = symbol(library, "fmi2Terminate");
    *(void **)&fmi.GetReal = symbol(library, "fmi2GetReal");
    *(void **)&fmi.SetReal = symbol(library, "fmi2SetReal");
    *(void **)&fmi.DoStep = symbol(library, "fmi2DoStep");
    *(void **)&this_thread_state = dlsym(RTLD_DEFAULT, "PyGILState_GetThisThreadState");

    Run runs[MAX_THREADS];
    pthread_t threads[MAX_THREADS];
    memset(runs, 0, sizeof runs);
    pthread_barrier_init(&start_together, NULL, (unsigned)n_threads);
    double start = now();
    for (int i = 0; i < n_threads; i++) {
        runs[i].index = i;
        pthread_create(&threads[i], NULL, simulate, &runs[i]);
    }
    long errors = 0;
    for (int i = 0; i < n_threads; i++) {
        pthread_join(threads[i], NULL);
        Run *r = &runs[i];
        errors += r->errors;
        printf("{\"instance\": %d, \"steps\": %ld, \"loop_s\": %.9g, \"checksum\": %.17g, \"errors\": %ld, "
               "\"tstate_kept\": %ld, \"tstate_changed\": %ld, \"tstate\": \"%p\"}\n",
               i, r->steps, r->seconds, r->checksum, r->errors, r->tstate_kept, r->tstate_changed, r->first_tstate);
    }
    printf("{\"mode\": \"%s\", \"threads\": %d, \"outputs\": %zu, \"wall_s\": %.9g, \"errors\": %ld, "
           "\"python_loaded\": %s}\n", mode, n_threads, n_vrs, now() - start, errors,
           this_thread_state ? "true" : "false");
    free(loads);
    return errors != 0;
}
