/* A C host that drives the FMI 3.0 CoalShearer's intermediate update, also against the
   rules, for a run under valgrind (tests/fmu/test_native_fmi3_intermediate.py): inside the
   callback it frees, resets, restores and terminates the instance after a refused call, sets
   a variable that is not required and a NaN, and checks each call's status.

       iu_host LIBRARY TOKEN

   Prints "ok N" (N checks) and exits 0 when every status was the expected one; else prints
   the first that was not and exits 3 (2: usage, library). Portable C99 plus dlopen. */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

enum { VR_F1 = 0, VR_F2 = 1, VR_F3 = 2, VR_K_CYL1 = 6 };   /* interface.VARIABLES' order */

static void *library;
static const char *token;
static int checks;

static void *need(const char *name)
{
    void *f = dlsym(library, name);
    if (!f) {
        printf("FAILED: %s missing\n", name);
        exit(2);
    }
    return f;
}
#define F(name) ((name##TYPE *)need(#name))

static void expect(int got, int want, const char *what)
{
    checks++;
    if (got == want) return;
    printf("FAILED: %s: status %d, expected %d\n", what, got, want);
    exit(3);
}

static void quiet(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env, (void)status, (void)category, (void)message;
}

/* What the callback does, and the instance it does it to. */
typedef enum { SET_LOADS, REFUSED_THEN_FREE, REFUSED_THEN_RESET, REFUSED_THEN_RESTORE, REFUSED_THEN_TERMINATE,
               FREE, SET_NAN, SET_NOT_REQUIRED } Action;
static Action action;
static fmi3Instance instance;
static fmi3FMUState saved;
static int updates;

static void update(fmi3InstanceEnvironment env, fmi3Float64 time, fmi3Boolean set_requested,
                   fmi3Boolean get_allowed, fmi3Boolean step_finished, fmi3Boolean can_return_early,
                   fmi3Boolean *early_return_requested, fmi3Float64 *early_return_time)
{
    (void)env, (void)get_allowed, (void)step_finished, (void)can_return_early, (void)early_return_time;
    *early_return_requested = fmi3False;
    updates++;
    expect(set_requested, fmi3True, "intermediateVariableSetRequested");
    const fmi3ValueReference loads[2] = {VR_F1, VR_F2}, f3 = VR_F3;
    const double values[2] = {2e4 + 1e6 * time, -3e4}, nan_values[2] = {1e4, NAN}, one = 1e4;
    fmi3SetFloat64TYPE *set = F(fmi3SetFloat64);
    switch (action) {
    case SET_LOADS: expect(set(instance, loads, 2, values, 2), fmi3OK, "set f1, f2"); break;
    case SET_NAN: expect(set(instance, loads, 2, nan_values, 2), fmi3OK, "set f1, f2 = nan"); break;
    case SET_NOT_REQUIRED: expect(set(instance, &f3, 1, &one, 1), fmi3Error, "set f3 (not required)"); break;
    case FREE: F(fmi3FreeInstance)(instance); break;   /* refused: must not free */
    default:
        expect(set(instance, &f3, 1, &one, 1), fmi3Error, "set f3 (not required)");
        if (action == REFUSED_THEN_FREE) F(fmi3FreeInstance)(instance);
        if (action == REFUSED_THEN_RESET) expect(F(fmi3Reset)(instance), fmi3Error, "fmi3Reset inside");
        if (action == REFUSED_THEN_RESTORE)
            expect(F(fmi3SetFMUState)(instance, saved), fmi3Error, "fmi3SetFMUState inside");
        if (action == REFUSED_THEN_TERMINATE) expect(F(fmi3Terminate)(instance), fmi3Error, "fmi3Terminate inside");
    }
}

/* One instance, initialized, two steps with `what` in the callback; the second step's status
   expected `step` (the first is clean). */
static void scenario(Action what, fmi3Status step, const char *name)
{
    const fmi3ValueReference required[2] = {VR_F1, VR_F2};
    instance = F(fmi3InstantiateCoSimulation)(name, token, NULL, fmi3False, fmi3True, fmi3False, fmi3False, required,
                                              2, NULL, quiet, update);
    expect(instance != NULL, 1, name);
    expect(F(fmi3EnterInitializationMode)(instance, fmi3False, 0.0, 0.0, fmi3False, 0.0), fmi3OK, "enter");
    expect(F(fmi3ExitInitializationMode)(instance), fmi3OK, "exit");
    fmi3Boolean event, stop, early;
    double reached;
    action = SET_LOADS;
    expect(F(fmi3DoStep)(instance, 0.0, 1e-3, fmi3True, &event, &stop, &early, &reached), fmi3OK, "first step");
    saved = NULL;
    expect(F(fmi3GetFMUState)(instance, &saved), fmi3OK, "fmi3GetFMUState");
    action = what;
    expect(F(fmi3DoStep)(instance, 1e-3, 1e-3, fmi3True, &event, &stop, &early, &reached), step, name);
    if (step == fmi3Error) expect(F(fmi3Reset)(instance), fmi3OK, "fmi3Reset after the step");
    expect(F(fmi3FreeFMUState)(instance, &saved), fmi3OK, "fmi3FreeFMUState");
    F(fmi3FreeInstance)(instance);
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: iu_host LIBRARY TOKEN\n");
        return 2;
    }
    library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        printf("FAILED: cannot load %s\n", argv[1]);
        return 2;
    }
    token = argv[2];
    scenario(SET_LOADS, fmi3OK, "set-loads");
    scenario(SET_NAN, fmi3Discard, "nan");
    scenario(SET_NOT_REQUIRED, fmi3Error, "not-required");
    scenario(FREE, fmi3Error, "free");
    scenario(REFUSED_THEN_FREE, fmi3Error, "refused-then-free");
    scenario(REFUSED_THEN_RESET, fmi3Error, "refused-then-reset");
    scenario(REFUSED_THEN_RESTORE, fmi3Error, "refused-then-restore");
    scenario(REFUSED_THEN_TERMINATE, fmi3Error, "refused-then-terminate");
    expect(updates > 8, 1, "updates were made");
    dlclose(library);
    printf("ok %d\n", checks);
    return 0;
}
