/* A minimal non-Python FMI 2.0 co-simulation host: loads an FMU's shared library, runs it with
 * constant inputs and prints one output after every step. Used by test_c_host.py to check what
 * docs/fmu.md says a non-Python host needs (libpython preloaded, PYTHONHOME, PYTHONPATH).
 *
 *   c_host LIBRARY RESOURCES_URI GUID STEPS STEP_SIZE VALUE_REFERENCE
 *
 * Prints "t value" per line; exits non-zero on any FMI status other than fmi2OK.
 * The FMI types are declared here (the standard's headers are not needed for these calls).
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef int fmi2Status; /* 0 = fmi2OK */
typedef int fmi2Boolean;

typedef struct {
    void (*logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} fmi2CallbackFunctions;

static void logger(void *env, const char *name, fmi2Status status, const char *category,
                   const char *message, ...) {
    (void)env;
    (void)category;
    fprintf(stderr, "[%s, status %d] %s\n", name, status, message);
}

typedef fmi2Component (*Instantiate)(const char *, int, const char *, const char *,
                                     const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, double, double, fmi2Boolean,
                                      double);
typedef fmi2Status (*ComponentCall)(fmi2Component);
typedef fmi2Status (*DoStep)(fmi2Component, double, double, fmi2Boolean);
typedef fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference *, size_t, double *);
typedef void (*FreeInstance)(fmi2Component);

#define LOAD(type, name)                                                      \
    type name = (type)dlsym(lib, #name);                                      \
    if (!name) {                                                              \
        fprintf(stderr, "missing %s\n", #name);                               \
        return 2;                                                             \
    }
#define CHECK(call)                                                           \
    if ((call) != 0) {                                                        \
        fprintf(stderr, "%s failed\n", #call);                                \
        return 3;                                                             \
    }

int main(int argc, char **argv) {
    if (argc != 7) {
        fprintf(stderr, "usage: %s LIBRARY RESOURCES_URI GUID STEPS STEP_SIZE VR\n", argv[0]);
        return 1;
    }
    setvbuf(stdout, NULL, _IOLBF, 0); /* line-buffered: every step is visible at once */
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    LOAD(Instantiate, fmi2Instantiate)
    LOAD(SetupExperiment, fmi2SetupExperiment)
    LOAD(ComponentCall, fmi2EnterInitializationMode)
    LOAD(ComponentCall, fmi2ExitInitializationMode)
    LOAD(DoStep, fmi2DoStep)
    LOAD(GetReal, fmi2GetReal)
    LOAD(ComponentCall, fmi2Terminate)
    LOAD(FreeInstance, fmi2FreeInstance)

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("beam", 1 /* fmi2CoSimulation */, argv[3], argv[2],
                                      &callbacks, 0, 1);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        return 3;
    }
    int steps = atoi(argv[4]);
    double h = atof(argv[5]), t = 0.0, value;
    fmi2ValueReference vr = (fmi2ValueReference)atoi(argv[6]);
    CHECK(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0))
    CHECK(fmi2EnterInitializationMode(c))
    CHECK(fmi2ExitInitializationMode(c))
    for (int k = 0; k < steps; k++) {
        CHECK(fmi2DoStep(c, t, h, 1))
        t = (k + 1) * h;
        CHECK(fmi2GetReal(c, &vr, 1, &value))
        printf("%.17g %.17g\n", t, value);
    }
    CHECK(fmi2Terminate(c))
    fmi2FreeInstance(c);
    dlclose(lib);
    return 0;
}
