/* A C host (no Python of its own) for the shim's derivative channel: tests/fmu/test_shim_channel.py.

       channel_host BINARY RESOURCE_URI GUID VR_F1 VR_F2 VR_U VR_S1

   Instantiates the DerivativeProbe FMU, initializes it, sets f1 = 1 and f2 = 2 and f1's first
   and second derivatives 3 and 4, steps 0.5 s, then reads u, u's derivatives (orders 2, 1), the
   directional derivative of (u, s1) for the seed (1, 10) on (f1, f2), and one refused call
   (s1's output derivative), then calls with NULL arrays and an FMU state's size and bytes
   asked into NULL. Each refusal leaves the instance in the
   error state (FMI 2.0.5, 2.1.3), so fmi2Reset and a new initialization follow it. Prints one JSON line per call ({"call", "status", "values"}) and
   per log message ({"status", "log"}). Run with the `shearer host-env` settings. */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env, (void)name, (void)category;
    printf("{\"status\": %d, \"log\": \"", (int)status);
    for (const char *p = message; *p; p++) {   /* JSON-escape the little a message may hold */
        if (*p == '"' || *p == '\\') putchar('\\');
        if ((unsigned char)*p >= 0x20) putchar(*p);
    }
    printf("\"}\n");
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

static void report(const char *call, fmi2Status status, const double *values, size_t n)
{
    printf("{\"call\": \"%s\", \"status\": %d", call, (int)status);
    if (values != NULL) {
        printf(", \"values\": [");
        for (size_t i = 0; i < n; i++) printf("%s%.17g", i ? ", " : "", values[i]);
        printf("]");
    }
    printf("}\n");
    fflush(stdout);
}

int main(int argc, char **argv)
{
    if (argc != 8) {
        fprintf(stderr, "usage: channel_host BINARY RESOURCE_URI GUID VR_F1 VR_F2 VR_U VR_S1\n");
        return 2;
    }
    void *library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        fprintf(stderr, "%s\n", dlerror());
        return 2;
    }
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)symbol(library, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)symbol(library, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter =
        (fmi2EnterInitializationModeTYPE *)symbol(library, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_init =
        (fmi2ExitInitializationModeTYPE *)symbol(library, "fmi2ExitInitializationMode");
    fmi2SetRealTYPE *set_real = (fmi2SetRealTYPE *)symbol(library, "fmi2SetReal");
    fmi2GetRealTYPE *get_real = (fmi2GetRealTYPE *)symbol(library, "fmi2GetReal");
    fmi2DoStepTYPE *do_step = (fmi2DoStepTYPE *)symbol(library, "fmi2DoStep");
    fmi2SetRealInputDerivativesTYPE *set_derivatives =
        (fmi2SetRealInputDerivativesTYPE *)symbol(library, "fmi2SetRealInputDerivatives");
    fmi2GetRealOutputDerivativesTYPE *get_derivatives =
        (fmi2GetRealOutputDerivativesTYPE *)symbol(library, "fmi2GetRealOutputDerivatives");
    fmi2GetDirectionalDerivativeTYPE *directional =
        (fmi2GetDirectionalDerivativeTYPE *)symbol(library, "fmi2GetDirectionalDerivative");
    fmi2ResetTYPE *reset = (fmi2ResetTYPE *)symbol(library, "fmi2Reset");
    fmi2TerminateTYPE *terminate = (fmi2TerminateTYPE *)symbol(library, "fmi2Terminate");
    fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)symbol(library, "fmi2FreeInstance");
    fmi2GetFMUstateTYPE *get_state = (fmi2GetFMUstateTYPE *)symbol(library, "fmi2GetFMUstate");
    fmi2FreeFMUstateTYPE *free_state = (fmi2FreeFMUstateTYPE *)symbol(library, "fmi2FreeFMUstate");
    fmi2SerializedFMUstateSizeTYPE *state_size =
        (fmi2SerializedFMUstateSizeTYPE *)symbol(library, "fmi2SerializedFMUstateSize");
    fmi2SerializeFMUstateTYPE *serialize = (fmi2SerializeFMUstateTYPE *)symbol(library, "fmi2SerializeFMUstate");

    fmi2ValueReference f1 = (fmi2ValueReference)atoi(argv[4]), f2 = (fmi2ValueReference)atoi(argv[5]);
    fmi2ValueReference u = (fmi2ValueReference)atoi(argv[6]), s1 = (fmi2ValueReference)atoi(argv[7]);
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("channel", fmi2CoSimulation, argv[3], argv[2], &callbacks, fmi2False, fmi2True);
    if (c == NULL) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        return 1;
    }
#define INITIALIZE() (setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning || enter(c) > fmi2Warning || \
                      exit_init(c) > fmi2Warning)
#define AGAIN() (reset(c) > fmi2Warning || INITIALIZE())   /* out of the error state a refusal left */
    int failed = INITIALIZE();
    const fmi2ValueReference inputs[2] = {f1, f2}, rated[2] = {f1, f1}, outputs[2] = {u, s1}, twice[2] = {u, u};
    const fmi2Real values[2] = {1.0, 2.0}, rates[2] = {3.0, 4.0}, seed[2] = {1.0, 10.0};
    const fmi2Integer orders[2] = {1, 2}, reversed[2] = {2, 1};
    fmi2Real read[2] = {-1.0, -1.0};
    failed |= set_real(c, inputs, 2, values) > fmi2Warning;
    report("set_input_derivatives", set_derivatives(c, rated, 2, orders, rates), NULL, 0);
    report("step", do_step(c, 0.0, 0.5, fmi2True), NULL, 0);
    fmi2Status status = get_real(c, &u, 1, read);
    report("get_u", status, read, 1);
    status = get_derivatives(c, twice, 2, reversed, read);
    report("get_output_derivatives", status, read, 2);
    status = directional(c, outputs, 2, inputs, 2, seed, read);
    report("directional", status, read, 2);
    report("refused", get_derivatives(c, &s1, 1, orders, read), NULL, 0);
    failed |= AGAIN();
    /* NULL arrays with variables to go with them: refused, never read */
    report("null_get_real", get_real(c, NULL, 1, read), NULL, 0);
    failed |= AGAIN();
    report("null_set_input_derivatives", set_derivatives(c, rated, 1, NULL, rates), NULL, 0);
    failed |= AGAIN();
    report("null_get_output_derivatives", get_derivatives(c, twice, 1, orders, NULL), NULL, 0);
    failed |= AGAIN();
    report("null_directional", directional(c, outputs, 1, NULL, 1, seed, read), NULL, 0);
    failed |= AGAIN();
    fmi2FMUstate state = NULL;
    failed |= get_state(c, &state) > fmi2Warning;
    report("null_state_size", state_size(c, state, NULL), NULL, 0);
    failed |= AGAIN();
    report("null_serialize", serialize(c, state, NULL, 16), NULL, 0);
    failed |= AGAIN();
    failed |= free_state(c, &state) > fmi2Warning;
    failed |= terminate(c) > fmi2Warning;
    free_instance(c);
    return failed;
}
