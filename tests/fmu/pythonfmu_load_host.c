/* A minimal C FMI host: loads an FMU's binary and calls fmi2Instantiate, printing what it
 * got. tests/fmu/test_fmu_c_host_settings.py runs it with and without the settings
 * `shearer host-env` prints, to state what a C host sees (docs/fmu.md).
 * usage: pythonfmu_load_host LIBRARY GUID RESOURCE_URI [free-at-once]
 * After instantiation it sets up, initializes, terminates and frees the instance
 * (free-at-once: frees it right after fmi2Instantiate). */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *(*instantiate_t)(const char *, int, const char *, const char *, const void *, int, int);
typedef void (*free_instance_t)(void *);
typedef int (*setup_t)(void *, int, double, double, int, double);
typedef int (*call_t)(void *);

static void logger(void *env, const char *name, int status, const char *category, const char *message, ...) {
    va_list args;
    (void)env; (void)name;
    va_start(args, message);
    printf("log %s %d: ", category ? category : "-", status);
    vprintf(message, args);
    printf("\n");
    va_end(args);
}

struct callbacks { void *logger, *allocate, *free, *step_finished, *environment; };

int main(int argc, char **argv) {
    if (argc != 4 && argc != 5) return 2;
    void *library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        printf("dlopen failed: %s\n", dlerror());
        return 3;
    }
    instantiate_t instantiate = (instantiate_t)dlsym(library, "fmi2Instantiate");
    free_instance_t free_instance = (free_instance_t)dlsym(library, "fmi2FreeInstance");
    struct callbacks functions = {(void *)logger, (void *)calloc, (void *)free, NULL, NULL};
    void *instance = instantiate("a", 1 /* fmi2CoSimulation */, argv[2], argv[3], &functions, 0, 1);
    printf("fmi2Instantiate: %s\n", instance ? "an instance" : "NULL");
    fflush(stdout);
    if (!instance) return 4;
    if (argc == 4 || strcmp(argv[4], "free-at-once") != 0) {
        int status = ((setup_t)dlsym(library, "fmi2SetupExperiment"))(instance, 0, 0.0, 0.0, 0, 0.0);
        status |= ((call_t)dlsym(library, "fmi2EnterInitializationMode"))(instance);
        status |= ((call_t)dlsym(library, "fmi2ExitInitializationMode"))(instance);
        status |= ((call_t)dlsym(library, "fmi2Terminate"))(instance);
        printf("set up, initialized, terminated: %s\n", status == 0 ? "fmi2OK" : "not fmi2OK");
        fflush(stdout);
    }
    free_instance(instance);
    printf("freed\n");
    return 0;
}
