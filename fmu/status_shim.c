/* The FMU's binary: FMI 2.0 co-simulation calls forwarded to pythonfmu 0.7's wrapper, with the
   statuses FMI prescribes.

   pythonfmu 0.7's C++ layer returns fmi2OK for every call whatever the Python slave returns
   (fmi2DoStep: OK or Discard), turns every Python exception into fmi2Fatal and then leaves the
   instance with dangling references, and forwards log messages only when the master switched
   debug logging on (docs/fmu.md, "Errors"). This shim sits between the master and that wrapper
   (renamed <model>_pythonfmu.so next to it): it instantiates the wrapper with its own logger and
   debug logging always on, passes every message on (errors and warnings always, the rest only
   when the master asked for debug logging), and returns fmi2Error from a call during which the
   slave logged an error. The slave itself never raises. */

#define _GNU_SOURCE /* dladdr */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/* the wrapper's functions this shim calls */
#define FUNCTIONS \
  F(fmi2Instantiate) \
  F(fmi2FreeInstance) \
  F(fmi2SetDebugLogging) \
  F(fmi2SetupExperiment) \
  F(fmi2EnterInitializationMode) \
  F(fmi2ExitInitializationMode) \
  F(fmi2Terminate) \
  F(fmi2Reset) \
  F(fmi2GetReal) \
  F(fmi2GetInteger) \
  F(fmi2GetBoolean) \
  F(fmi2GetString) \
  F(fmi2SetReal) \
  F(fmi2SetInteger) \
  F(fmi2SetBoolean) \
  F(fmi2SetString) \
  F(fmi2GetFMUstate) \
  F(fmi2SetFMUstate) \
  F(fmi2FreeFMUstate) \
  F(fmi2SerializedFMUstateSize) \
  F(fmi2SerializeFMUstate) \
  F(fmi2DeSerializeFMUstate) \
  F(fmi2GetDirectionalDerivative) \
  F(fmi2SetRealInputDerivatives) \
  F(fmi2GetRealOutputDerivatives) \
  F(fmi2DoStep) \
  F(fmi2CancelStep) \
  F(fmi2GetStatus) \
  F(fmi2GetRealStatus) \
  F(fmi2GetIntegerStatus) \
  F(fmi2GetBooleanStatus) \
  F(fmi2GetStringStatus)


typedef struct {
  void *lib;
  fmi2Component inner;
  fmi2CallbackFunctions own, master;
  fmi2Boolean debug;
  fmi2Status worst; /* worst status logged by the slave during the current call */
#define F(name) name##TYPE *name;
  FUNCTIONS
#undef F
} Shim;

/* a message as a format without arguments: '%' doubled, for masters that format it and those
   that print it as it is (fmpy) alike */
static void tell(const fmi2CallbackFunctions *to, fmi2String instance, fmi2Status status,
                 fmi2String category, const char *message) {
  char text[8192];
  size_t i, j = 0;
  for (i = 0; message[i] && j + 2 < sizeof text; ++i) {
    if (message[i] == '%') text[j++] = '%';
    text[j++] = message[i];
  }
  text[j] = 0;
  to->logger(to->componentEnvironment, instance, status, category, text);
}

static void relay(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                  fmi2String category, fmi2String message, ...) {
  Shim *s = (Shim *)env;
  if (status > s->worst) s->worst = status;
  if (s->master.logger && message && (status >= fmi2Warning || s->debug))
    tell(&s->master, instance, status, category, message);
}

static fmi2Status settle(Shim *s, fmi2Status status) {
  /* an error the slave logged is the call's status, unless the wrapper reported worse */
  if (s->worst >= fmi2Error && status < fmi2Error) return fmi2Error;
  return status;
}

/* A fatal message to the master, formatted here (the master's logger may not format). */
static void fatal(const fmi2CallbackFunctions *to, fmi2String instance, const char *text) {
  if (to && to->logger) tell(to, instance, fmi2Fatal, "logStatusFatal", text);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
  Dl_info info;
  char path[4096], text[6000];
  char *dot;
  const char *missing = NULL;
  Shim *s;
  if (!functions) return NULL; /* FMI 2.0 requires them; nobody to tell */
  s = (Shim *)calloc(1, sizeof(Shim));
  if (!s) {
    fatal(functions, instanceName, "out of memory for the status shim");
    return NULL;
  }
  if (!dladdr((void *)fmi2Instantiate, &info) || !info.dli_fname) {
    fatal(functions, instanceName, "the status shim cannot find its own file (dladdr)");
    free(s);
    return NULL;
  }
  snprintf(path, sizeof path, "%s", info.dli_fname);
  dot = strrchr(path, '.');
  if (!dot) {
    snprintf(text, sizeof text, "the status shim's file %s has no extension: cannot name the "
             "wrapper beside it", path);
    fatal(functions, instanceName, text);
    free(s);
    return NULL;
  }
  snprintf(dot, sizeof path - (dot - path), "_pythonfmu.so");
  s->master = *functions;
  s->debug = loggingOn;
  s->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
  if (!s->lib) {
    snprintf(text, sizeof text, "cannot load %s: %s", path, dlerror());
    fatal(functions, instanceName, text);
    free(s);
    return NULL;
  }
  /* every function this shim forwards to: a wrapper without one would be called through NULL */
#define F(name) \
  if (!(s->name = (name##TYPE *)dlsym(s->lib, #name)) && !missing) missing = #name;
  FUNCTIONS
#undef F
  if (missing) {
    snprintf(text, sizeof text, "%s has no %s: not the pythonfmu wrapper this shim forwards to",
             path, missing);
    fatal(functions, instanceName, text);
    dlclose(s->lib);
    free(s);
    return NULL;
  }
  s->own = *functions;
  s->own.logger = relay;
  s->own.componentEnvironment = s;
  s->inner = s->fmi2Instantiate(instanceName, fmuType, guid, resources, &s->own, visible, fmi2True);
  if (!s->inner) {
    dlclose(s->lib);
    free(s);
    return NULL;
  }
  s->fmi2SetDebugLogging(s->inner, fmi2True, 0, NULL);
  return s;
}

void fmi2FreeInstance(fmi2Component c) {
  Shim *s = (Shim *)c;
  if (!s) return;
  s->fmi2FreeInstance(s->inner);
  dlclose(s->lib); /* one dlopen per instance: the wrapper unloads with the last, as unwrapped */
  free(s);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                               const fmi2String categories[]) {
  (void)n, (void)categories; /* categories: the relay filters by status, not by category */
  ((Shim *)c)->debug = on; /* the wrapper keeps logging everything to the relay */
  return fmi2OK;
}

/* every other call: forward, then settle the status with what the slave logged meanwhile */
#define FORWARD(name, params, args)                 \
  fmi2Status name params {                          \
    Shim *s = (Shim *)c;                            \
    s->worst = fmi2OK;                              \
    return settle(s, s->name args);                 \
  }

FORWARD(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                              fmi2Boolean sd, fmi2Real t1), (s->inner, td, tol, t0, sd, t1))
FORWARD(fmi2EnterInitializationMode, (fmi2Component c), (s->inner))
FORWARD(fmi2ExitInitializationMode, (fmi2Component c), (s->inner))
FORWARD(fmi2Terminate, (fmi2Component c), (s->inner))
FORWARD(fmi2Reset, (fmi2Component c), (s->inner))
FORWARD(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]),
        (s->inner, vr, n, v))
FORWARD(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2Integer v[]), (s->inner, vr, n, v))
FORWARD(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2Boolean v[]), (s->inner, vr, n, v))
FORWARD(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                        fmi2String v[]), (s->inner, vr, n, v))
FORWARD(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                      const fmi2Real v[]), (s->inner, vr, n, v))
FORWARD(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2Integer v[]), (s->inner, vr, n, v))
FORWARD(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2Boolean v[]), (s->inner, vr, n, v))
FORWARD(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                        const fmi2String v[]), (s->inner, vr, n, v))
FORWARD(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *st), (s->inner, st))
FORWARD(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate st), (s->inner, st))
FORWARD(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *st), (s->inner, st))
FORWARD(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate st, size_t *n),
        (s->inner, st, n))
FORWARD(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate st, fmi2Byte b[], size_t n),
        (s->inner, st, b, n))
FORWARD(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte b[], size_t n,
                                  fmi2FMUstate *st), (s->inner, b, n, st))
FORWARD(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                       const fmi2ValueReference z[], size_t nz,
                                       const fmi2Real dv[], fmi2Real dz[]),
        (s->inner, u, nu, z, nz, dv, dz))
FORWARD(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Integer o[], const fmi2Real v[]),
        (s->inner, vr, n, o, v))
FORWARD(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer o[], fmi2Real v[]),
        (s->inner, vr, n, o, v))
FORWARD(fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean reset),
        (s->inner, t, h, reset))
FORWARD(fmi2CancelStep, (fmi2Component c), (s->inner))
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (s->inner, k, v))
FORWARD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v),
        (s->inner, k, v))
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v),
        (s->inner, k, v))
FORWARD(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v),
        (s->inner, k, v))
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v),
        (s->inner, k, v))
