/*
 * FMI 2.0 front end of a pythonfmu FMU (Linux).
 *
 * This library is the FMU's binaries/linux64/<modelIdentifier>.so. It does not link
 * libpython; pythonfmu's own library is packed beside it as <modelIdentifier>_pythonfmu.so
 * (it has undefined references to libpython, which is why a plain C host cannot load it).
 *
 * On the first fmi2Instantiate of the process the front end
 *   1. reuses the process's running interpreter when there is one (FMPy, libcosimpy, any
 *      Python host): Py_IsInitialized is looked up with dlsym(RTLD_DEFAULT);
 *   2. otherwise loads a libpython with RTLD_GLOBAL, in this order:
 *        - $FMU_LIBPYTHON (a path; when set, nothing else is tried),
 *        - the libpython recorded at build time in resources/python_env.txt,
 *        - the recorded soname (libpython3.X.so.1.0) through the dynamic loader
 *          (LD_LIBRARY_PATH, ld.so.cache, /lib, /usr/lib), then libpython3.{14..11}.so.1.0,
 *        - <prefix>/lib/libpython3.X.so.1.0 next to every python3 / python3.X on PATH;
 *      and initializes it (Py_InitializeEx(0): no signal handlers) with the home recorded at
 *      build time (or $FMU_PYTHONHOME, or the prefix found above the library), adds the
 *      recorded site directories (and $FMU_PYTHONPATH) ahead of the interpreter's own
 *      site-packages, checks that the required modules (numpy, scipy) import, and releases
 *      the GIL (PyEval_SaveThread) so pythonfmu's PyGILState_Ensure works from any thread.
 *      The interpreter is never finalized (numpy cannot be initialized twice);
 *   3. loads <modelIdentifier>_pythonfmu.so and hands every fmi2* call to it.
 * When no usable Python is found, fmi2Instantiate returns NULL after logging, through the
 * host's logger, what was searched.
 *
 * Status mapping: pythonfmu turns a Python exception into fmi2Fatal and a do_step returning
 * False into fmi2Discard; the FMU code reports refusals by logging with status fmi2Error.
 * The front end wraps the host's logger: every message is forwarded with the host's
 * componentEnvironment (messages with status >= fmi2Error always, others when the host
 * enabled debug logging for their category), and when a message with status >= fmi2Error
 * was logged during a call that returned fmi2OK/fmi2Warning/fmi2Discard, the call returns
 * fmi2Error. pythonfmu always gets loggingOn = fmi2True (it drops every message otherwise).
 *
 * Value cache: fmi2SetReal of inputs and fmi2GetReal of up-to-date inputs and outputs are
 * served from memory shared with the model's adapter, without entering Python (value_cache.h,
 * shared with the FMI 3.0 front end; $FMU_VALUE_CACHE=0 switches it off).
 *
 * Model Exchange: an FMU built with that interface also exports the FMI 2.0 Model Exchange
 * functions; the model's adapter (fmu/me_front_end.py) hands the front end one function at
 * its construction, which the front end calls for them (section "Model Exchange" below).
 * pythonfmu itself has no Model Exchange: it is instantiated as Co-Simulation underneath.
 *
 * State machine: every call is first checked against the FMI 2.0 Co-Simulation or Model
 * Exchange state of the instance, and fmi2Get/Set<Type> against the FMU's variables; a call that is not allowed
 * returns fmi2Error with a logged message naming the call and the state (fmi2_states.h).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <pthread.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <wchar.h>

/* ------------------------------------------------------------------ FMI 2.0 types */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    fmi2Boolean newDiscreteStatesNeeded;
    fmi2Boolean terminateSimulation;
    fmi2Boolean nominalsOfContinuousStatesChanged;
    fmi2Boolean valuesOfContinuousStatesChanged;
    fmi2Boolean nextEventTimeDefined;
    fmi2Real nextEventTime;
} fmi2EventInfo;
typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocateMemory;
    fmi2CallbackFreeMemory freeMemory;
    fmi2StepFinished stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))
#define fmi2True 1
#define fmi2False 0

#define ENV_LIBPYTHON "FMU_LIBPYTHON"
#define ENV_HOME "FMU_PYTHONHOME"
#define ENV_PATH "FMU_PYTHONPATH"
#define ENV_FILE "python_env.txt"
#define MIN_MINOR 11 /* Python 3.11 or newer */

#include "fmi2_states.h"
#include "log_categories.h"   /* the host's debug logging, shared with the standalone shells */

/* ------------------------------------------------------------------ the wrapped library */
#define FMI2_FUNCTIONS(X)                                                                        \
    X(fmi2Component, fmi2Instantiate, (fmi2String, fmi2Type, fmi2String, fmi2String,             \
                                       const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean)) \
    X(void, fmi2FreeInstance, (fmi2Component))                                                   \
    X(fmi2Status, fmi2SetDebugLogging, (fmi2Component, fmi2Boolean, size_t, const fmi2String[])) \
    X(fmi2Status, fmi2SetupExperiment, (fmi2Component, fmi2Boolean, fmi2Real, fmi2Real,          \
                                        fmi2Boolean, fmi2Real))                                  \
    X(fmi2Status, fmi2EnterInitializationMode, (fmi2Component))                                  \
    X(fmi2Status, fmi2ExitInitializationMode, (fmi2Component))                                   \
    X(fmi2Status, fmi2Terminate, (fmi2Component))                                                \
    X(fmi2Status, fmi2Reset, (fmi2Component))                                                    \
    X(fmi2Status, fmi2GetReal, (fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]))  \
    X(fmi2Status, fmi2GetInteger, (fmi2Component, const fmi2ValueReference[], size_t,            \
                                   fmi2Integer[]))                                               \
    X(fmi2Status, fmi2GetBoolean, (fmi2Component, const fmi2ValueReference[], size_t,            \
                                   fmi2Boolean[]))                                               \
    X(fmi2Status, fmi2GetString, (fmi2Component, const fmi2ValueReference[], size_t,             \
                                  fmi2String[]))                                                 \
    X(fmi2Status, fmi2SetReal, (fmi2Component, const fmi2ValueReference[], size_t,               \
                                const fmi2Real[]))                                               \
    X(fmi2Status, fmi2SetInteger, (fmi2Component, const fmi2ValueReference[], size_t,            \
                                   const fmi2Integer[]))                                         \
    X(fmi2Status, fmi2SetBoolean, (fmi2Component, const fmi2ValueReference[], size_t,            \
                                   const fmi2Boolean[]))                                         \
    X(fmi2Status, fmi2SetString, (fmi2Component, const fmi2ValueReference[], size_t,             \
                                  const fmi2String[]))                                           \
    X(fmi2Status, fmi2GetFMUstate, (fmi2Component, fmi2FMUstate *))                              \
    X(fmi2Status, fmi2SetFMUstate, (fmi2Component, fmi2FMUstate))                                \
    X(fmi2Status, fmi2FreeFMUstate, (fmi2Component, fmi2FMUstate *))                             \
    X(fmi2Status, fmi2SerializedFMUstateSize, (fmi2Component, fmi2FMUstate, size_t *))           \
    X(fmi2Status, fmi2SerializeFMUstate, (fmi2Component, fmi2FMUstate, fmi2Byte[], size_t))      \
    X(fmi2Status, fmi2DeSerializeFMUstate, (fmi2Component, const fmi2Byte[], size_t,             \
                                            fmi2FMUstate *))                                     \
    X(fmi2Status, fmi2GetDirectionalDerivative, (fmi2Component, const fmi2ValueReference[],      \
                                                 size_t, const fmi2ValueReference[], size_t,     \
                                                 const fmi2Real[], fmi2Real[]))                  \
    X(fmi2Status, fmi2SetRealInputDerivatives, (fmi2Component, const fmi2ValueReference[],       \
                                                size_t, const fmi2Integer[], const fmi2Real[]))  \
    X(fmi2Status, fmi2GetRealOutputDerivatives, (fmi2Component, const fmi2ValueReference[],      \
                                                 size_t, const fmi2Integer[], fmi2Real[]))       \
    X(fmi2Status, fmi2DoStep, (fmi2Component, fmi2Real, fmi2Real, fmi2Boolean))                  \
    X(fmi2Status, fmi2CancelStep, (fmi2Component))                                               \
    X(fmi2Status, fmi2GetStatus, (fmi2Component, const fmi2StatusKind, fmi2Status *))            \
    X(fmi2Status, fmi2GetRealStatus, (fmi2Component, const fmi2StatusKind, fmi2Real *))          \
    X(fmi2Status, fmi2GetIntegerStatus, (fmi2Component, const fmi2StatusKind, fmi2Integer *))    \
    X(fmi2Status, fmi2GetBooleanStatus, (fmi2Component, const fmi2StatusKind, fmi2Boolean *))    \
    X(fmi2Status, fmi2GetStringStatus, (fmi2Component, const fmi2StatusKind, fmi2String *))

#define DECLARE_POINTER(ret, name, args) ret(*name) args;
static struct { FMI2_FUNCTIONS(DECLARE_POINTER) } inner;
static void *inner_handle;

static void resources_dir(const char *resource, char *out, size_t size);  /* below: this front end's */
#define LOADER_LIBRARY "pythonfmu"
#define LOADER_INNER "_pythonfmu.so"
#define LOADER_PLATFORM "linux64"
#define LOADER_CALLS "fmi2"
#define RESOLVE(ret, name, args)                                                          \
    *(void **)(&inner.name) = dlsym(inner_handle, #name);                                 \
    if (!inner.name) {                                                                    \
        snprintf(err, size, "pythonfmu's library %s does not export %s", path, #name);    \
        return 0;                                                                         \
    }
#define LOADER_RESOLVE_INNER FMI2_FUNCTIONS(RESOLVE)
#include "python_loader.h"   /* the record, libpython, the package search, exit order */
#undef RESOLVE

/* the local path of a file: URI (file:///p, file:/p, file://localhost/p), percent-decoded */
static int uri_to_path(const char *uri, char *out, size_t size) {
    if (!uri) return 0;
    const char *p = uri;
    if (!strncmp(p, "file://localhost/", 17)) p += 16;
    else if (!strncmp(p, "file:///", 8)) p += 7;
    else if (!strncmp(p, "file:/", 6)) p += 5;
    else return 0;
    size_t n = 0;
    for (; *p && n + 1 < size; p++) {
        unsigned int byte;
        if (p[0] == '%' && p[1] && p[2] && sscanf(p + 1, "%2x", &byte) == 1) { out[n++] = (char)byte; p += 2; }
        else out[n++] = *p;
    }
    out[n] = '\0';
    while (n > 1 && out[n - 1] == '/') out[--n] = '\0';
    return 1;
}

/* the FMU's resources/ directory: beside our binaries/linux64/, else from the host's URI */
static void resources_dir(const char *resource_uri, char *out, size_t size) {
    char dir[PATH_MAX], stem[256], probe[PATH_MAX + 64];
    if (own_location(dir, sizeof dir, stem, sizeof stem)) {
        snprintf(probe, sizeof probe, "%s/../../resources/" ENV_FILE, dir);
        if (is_file(probe) || !uri_to_path(resource_uri, out, size)) {
            snprintf(out, size, "%s/../../resources", dir);
        }
    } else if (!uri_to_path(resource_uri, out, size)) {
        snprintf(out, size, "resources");
    }
}


/* ------------------------------------------------------------------ instances */
/* the model's Model Exchange function (fmu/me_front_end.py): operation op (ME_* below) with
 * time t, n_in values in, n_out values out and the flags of the operation; it returns an
 * fmi2Status and may write a message (NUL-terminated, at most message_size bytes) */
typedef int32_t (*MeCall)(int32_t op, double t, const double *in, size_t n_in, double *out, size_t n_out,
                          int32_t *flags, char *message, size_t message_size);
typedef struct {
    fmi2Component inner;
    fmi2CallbackFunctions callbacks;     /* given to pythonfmu: our logger, env = this */
    fmi2CallbackLogger host_logger;
    fmi2ComponentEnvironment host_env;
    log_categories log;                   /* the host's debug-logging setting (log_categories.h) */
    volatile int error_logged;            /* a message with status >= fmi2Error in this call */
    volatile int terminated;              /* the slave logged in category TERMINATED_CATEGORY */
    int state;                            /* the FMI 2.0 state (fmi2_states.h) */
    char name[256];                       /* the instance name, for the front end's messages */
    struct Cache *cache;                  /* the value cache, when the model attached one */
    char cache_note[256];                 /* why there is none */
    char cache_info[512];                 /* fmuFrontEndCacheInfo's answer */
    int me;                               /* made with fmi2ModelExchange */
    MeCall me_call;                       /* the model's Model Exchange function, once attached */
    size_t n_states, n_indicators;        /* continuous states and event indicators it declared */
} Instance;

/* the category in which our slaves announce that they want the simulation to end; their
 * doStep then returns fmi2Discard and fmi2GetBooleanStatus(fmi2Terminated) answers true */
#define TERMINATED_CATEGORY "logTerminated"

static const char *status_category(fmi2Status status) {
    switch (status) {
        case fmi2Warning: return "logStatusWarning";
        case fmi2Discard: return "logStatusDiscard";
        case fmi2Error: return "logStatusError";
        case fmi2Fatal: return "logStatusFatal";
        case fmi2Pending: return "logStatusPending";
        default: return "logAll";
    }
}

/* Forward finished text to a host logger as its format, every '%' doubled and no arguments:
 * hosts that cannot read varargs (FMPy's ctypes logger) print the format as it is, and a
 * '%' in a message is never read as a conversion (pythonfmu 0.7 passes its text that way). */
static void forward_text(fmi2CallbackLogger logger, fmi2ComponentEnvironment env, fmi2String name,
                         fmi2Status status, const char *category, const char *text) {
    char buffer[8192];
    size_t n = 0;
    for (const char *p = text ? text : ""; *p && n + 2 < sizeof buffer; p++) {
        if (*p == '%') buffer[n++] = '%';
        buffer[n++] = *p;
    }
    buffer[n] = '\0';
    logger(env, name ? name : "", status, category, buffer);
}

/* pythonfmu 0.7 passes the finished message text as the format argument, without arguments
 * (checked in its binary), so the text is taken as it is, never formatted again. */
static void front_logger(fmi2ComponentEnvironment env, fmi2String instance_name, fmi2Status status,
                         fmi2String category, fmi2String message, ...) {
    Instance *c = (Instance *)env;
    if (!c) return;
    if (status >= fmi2Error) c->error_logged = 1;
    if (category && !strcmp(category, TERMINATED_CATEGORY)) c->terminated = 1;
    const char *cat = category && category[0] ? category : status_category(status);
    if (!c->host_logger) return;
    if (status >= fmi2Error || log_category_enabled(&c->log, cat))
        forward_text(c->host_logger, c->host_env, instance_name, status, cat, message);
}

static fmi2Status mapped(Instance *c, fmi2Status status) {
    if (c->error_logged && (status == fmi2OK || status == fmi2Warning || status == fmi2Discard))
        return fmi2Error;
    return status;
}

static void log_host(const fmi2CallbackFunctions *functions, fmi2String name, fmi2Status status,
                     const char *category, const char *message) {
    if (functions && functions->logger)
        forward_text(functions->logger, functions->componentEnvironment, name, status, category, message);
}

/* ------------------------------------------------------------------ the value cache
 * fmi2SetReal of inputs and fmi2GetReal of up-to-date values served without entering Python:
 * shared with the FMI 3.0 front end (value_cache.h says how it works) */
#include "value_cache.h"
static __thread Instance *creating_me;   /* the instance being made, when it is a Model Exchange one */

/* ------------------------------------------------------------------ the FMI functions */
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

/* what the front end did in this process (diagnostics; not an FMI function) */
EXPORT const char *fmuFrontEndInfo(void) { return ready ? info : failure[0] ? failure : "not loaded yet"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                     fmi2String fmuResourceLocation,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean loggingOn) {
    if (!ensure_ready(fmuResourceLocation)) {
        char message[sizeof failure + 64];
        snprintf(message, sizeof message, "fmi2Instantiate: %s", failure);
        log_host(functions, instanceName, fmi2Error, "logStatusError", message);
        return NULL;
    }
    if (loggingOn) {
        char message[sizeof info + 32];
        snprintf(message, sizeof message, "FMU front end: %s", info);
        log_host(functions, instanceName, fmi2OK, "logAll", message);
    }
    const char *missing = fmuType == fmi2ModelExchange ? (variables.model_exchange ? NULL : "Model Exchange")
                          : fmuType == fmi2CoSimulation ? (!variables.declared || variables.co_simulation ? NULL
                                                                                                  : "Co-Simulation")
                          : "such an";
    if (missing) {
        char message[256];
        snprintf(message, sizeof message, "fmi2Instantiate: this FMU has no %s interface (fmuType %d)", missing,
                 (int)fmuType);
        log_host(functions, instanceName, fmi2Error, "logStatusError", message);
        return NULL;
    }
    Instance *c = calloc(1, sizeof *c);
    if (!c) {
        log_host(functions, instanceName, fmi2Error, "logStatusError", "fmi2Instantiate: out of memory");
        return NULL;
    }
    c->me = fmuType == fmi2ModelExchange;
    if (functions) {
        c->callbacks = *functions;
        c->host_logger = functions->logger;
        c->host_env = functions->componentEnvironment;
    }
    c->callbacks.logger = front_logger;
    c->callbacks.componentEnvironment = c;
    c->state = ST_INSTANTIATED;
    snprintf(c->name, sizeof c->name, "%s", instanceName ? instanceName : "");
    c->log.on = loggingOn ? 1 : 0;
    creating = c;                          /* the model's constructor may attach a value cache */
    creating_me = c->me ? c : NULL;        /* and must attach its Model Exchange function */
    /* pythonfmu has Co-Simulation only: a Model Exchange instance is one underneath */
    c->inner = inner.fmi2Instantiate(instanceName, fmi2CoSimulation, fmuGUID, fmuResourceLocation, &c->callbacks,
                                     visible, fmi2True);
    creating = creating_me = NULL;
    if (c->inner && c->me && !c->me_call) {
        log_host(functions, instanceName, fmi2Error, "logStatusError",
                 "fmi2Instantiate: the model attached no Model Exchange functions (fmu/me_front_end.py)");
        inner.fmi2FreeInstance(c->inner);
        c->inner = NULL;
    }
    if (!c->inner) {
        cache_free(c->cache);
        free(c);
        return NULL;
    }
    cache_returned(c->cache);
    return c;
}

EXPORT void fmi2FreeInstance(fmi2Component component) {
    Instance *c = (Instance *)component;
    if (!c) return;
    inner.fmi2FreeInstance(c->inner);
    cache_free(c->cache);
    free(c);
}

/* a refused call: fmi2Error, with the reason logged (the call had no effect) */
static fmi2Status refuse(Instance *c, const char *call, const char *why) {
    char message[1024];
    snprintf(message, sizeof message, "%s: %s refused: %s", c->name, call, why);
    if (c->host_logger) forward_text(c->host_logger, c->host_env, c->name, fmi2Error, "logStatusError", message);
    return fmi2Error;
}

/* 1 when the instance's state allows the call; else it is refused (0) */
static int allowed(Instance *c, const char *call, int states) {
    char why[512];
    const char *no = call_refusal(c->state, c->me, states, why, sizeof why);
    if (no) refuse(c, call, no);
    return !no;
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t nCategories,
                                      const fmi2String categories[]) {
    /* kept here: pythonfmu keeps logging everything, so refusals are always seen */
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2SetDebugLogging", ST_ANY_BUT_FATAL)) return fmi2Error;
    log_categories_set(&c->log, loggingOn, nCategories, categories);
    return fmi2OK;
}

/* around every call that goes to the model: the cache is invalid during it, and a
 * logged error is the call's status */
static void begin_call(Instance *c) {
    c->error_logged = 0;
    cache_forwarding(c->cache);
}

static fmi2Status end_call(Instance *c, fmi2Status status) {
    cache_returned(c->cache);
    status = mapped(c, status);
    c->error_logged = 0;
    return status;
}

/* a call that moves the instance to state `next` when it succeeds (0: stays) */
static fmi2Status transition(Instance *c, fmi2Status status, int next) {
    c->state = state_after_call(c->state, status, next);
    return status;
}

/* a call that reads or writes values (or asks for something optional) */
static fmi2Status keep_state(Instance *c, fmi2Status status) {
    c->state = state_kept(c->state, status);
    return status;
}

/* fmi2Get/Set<Type>: the state and the value references first */
static int values_ok(Instance *c, const char *call, int type, int set, const fmi2ValueReference vr[], size_t nvr) {
    char why[512];
    const char *no = values_refusal(type, set, c->state, c->me, vr, nvr, why, sizeof why);
    if (no) refuse(c, call, no);
    return !no;
}

#define FORWARD(name, states, next, params, args)                \
    EXPORT fmi2Status name params {                              \
        Instance *c = (Instance *)component;                     \
        if (!c) return fmi2Error;                                \
        if (!allowed(c, #name, states)) return fmi2Error;        \
        begin_call(c);                                           \
        return transition(c, end_call(c, inner.name args), next); \
    }

#define FORWARD_VALUES(name, type, set, params, args)                              \
    EXPORT fmi2Status name params {                                                \
        Instance *c = (Instance *)component;                                       \
        if (!c) return fmi2Error;                                                  \
        if (!values_ok(c, #name, type, set, vr, nvr)) return fmi2Error;            \
        begin_call(c);                                                             \
        return keep_state(c, end_call(c, inner.name args));                        \
    }

#define FORWARD_OPTIONAL(name, states, params, args)             \
    EXPORT fmi2Status name params {                              \
        Instance *c = (Instance *)component;                     \
        if (!c) return fmi2Error;                                \
        if (!allowed(c, #name, states)) return fmi2Error;        \
        begin_call(c);                                           \
        return keep_state(c, end_call(c, inner.name args));      \
    }

EXPORT fmi2Status fmi2SetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                              const fmi2Real value[]) {
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    if (!values_ok(c, "fmi2SetReal", VT_REAL, 1, vr, nvr)) return fmi2Error;
    if (cache_set(c->cache, vr, nvr, value)) return fmi2OK;
    begin_call(c);
    return keep_state(c, end_call(c, inner.fmi2SetReal(c->inner, vr, nvr, value)));
}

EXPORT fmi2Status fmi2GetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                              fmi2Real value[]) {
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    if (!values_ok(c, "fmi2GetReal", VT_REAL, 0, vr, nvr)) return fmi2Error;
    if (cache_get(c->cache, vr, nvr, value)) return fmi2OK;
    begin_call(c);
    return keep_state(c, end_call(c, inner.fmi2GetReal(c->inner, vr, nvr, value)));
}

/* pythonfmu resets by building a new Python object: the old cache goes (with any pending
 * inputs, which the reset discards anyway) and the new object attaches its own */
EXPORT fmi2Status fmi2Reset(fmi2Component component) {
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2Reset", ST_ANY_BUT_FATAL)) return fmi2Error;
    cache_detach(c, "the model attached no value cache again after fmi2Reset");
    begin_call(c);
    creating = c;
    creating_me = c->me ? c : NULL;
    c->me_call = NULL;                     /* the old model's: the new one attaches its own */
    fmi2Status status = inner.fmi2Reset(c->inner);
    creating = creating_me = NULL;
    if (c->me && !c->me_call && status <= fmi2Warning) {
        front_logger(c, c->name, fmi2Fatal, "logStatusFatal",
                     "fmi2Reset: the new model attached no Model Exchange functions (fmu/me_front_end.py)");
        status = fmi2Fatal;
    }
    status = transition(c, end_call(c, status), ST_INSTANTIATED);
    if (c->state == ST_INSTANTIATED) c->terminated = 0;
    return status;
}

FORWARD(fmi2SetupExperiment, ST_INSTANTIATED, 0,
        (fmi2Component component, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
         fmi2Boolean stopTimeDefined, fmi2Real stopTime),
        (c->inner, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime))
FORWARD(fmi2EnterInitializationMode, ST_INSTANTIATED, ST_INIT, (fmi2Component component), (c->inner))
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component component) {
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2ExitInitializationMode", ST_INIT)) return fmi2Error;
    begin_call(c);
    return transition(c, end_call(c, inner.fmi2ExitInitializationMode(c->inner)), c->me ? ST_EVENT : ST_STEP_COMPLETE);
}
FORWARD(fmi2Terminate, ST_STEP_COMPLETE | ST_STEP_FAILED | ST_EVENT | ST_CONTINUOUS, ST_TERMINATED,
        (fmi2Component component), (c->inner))
FORWARD_VALUES(fmi2GetInteger, VT_INTEGER, 0, (fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                               fmi2Integer value[]), (c->inner, vr, nvr, value))
FORWARD_VALUES(fmi2GetBoolean, VT_BOOLEAN, 0, (fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                               fmi2Boolean value[]), (c->inner, vr, nvr, value))
FORWARD_VALUES(fmi2GetString, VT_STRING, 0, (fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                             fmi2String value[]), (c->inner, vr, nvr, value))
FORWARD_VALUES(fmi2SetInteger, VT_INTEGER, 1, (fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                               const fmi2Integer value[]), (c->inner, vr, nvr, value))
FORWARD_VALUES(fmi2SetBoolean, VT_BOOLEAN, 1, (fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                               const fmi2Boolean value[]), (c->inner, vr, nvr, value))
FORWARD_VALUES(fmi2SetString, VT_STRING, 1, (fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                             const fmi2String value[]), (c->inner, vr, nvr, value))

/* ---- FMU states, wrapped with the instance's state (fmi2_states.h) */
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *state) {
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2GetFMUstate", ST_ANY_BUT_FATAL)) return fmi2Error;
    if (!state) return refuse(c, "fmi2GetFMUstate", "the FMUstate pointer is NULL");
    WrappedState *w = unwrap(*state);
    if (*state && !w) return refuse(c, "fmi2GetFMUstate", "*FMUstate is neither NULL nor an FMU state of this FMU");
    fmi2FMUstate inner_state = w ? w->inner : NULL;
    begin_call(c);
    fmi2Status status = end_call(c, inner.fmi2GetFMUstate(c->inner, &inner_state));
    if (status <= fmi2Warning) {
        if (!w && !(w = calloc(1, sizeof *w))) {
            inner.fmi2FreeFMUstate(c->inner, &inner_state);
            return refuse(c, "fmi2GetFMUstate", "out of memory");
        }
        w->magic = STATE_MAGIC;
        w->inner = inner_state;
        w->state = c->state;
        w->terminated = c->terminated;
        *state = w;
    }
    return transition(c, status, 0);
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate state) {
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2SetFMUstate", ST_ANY_BUT_FATAL)) return fmi2Error;
    WrappedState *w = unwrap(state);
    if (!w) return refuse(c, "fmi2SetFMUstate", "the FMUstate is not an FMU state of this FMU");
    begin_call(c);
    fmi2Status status = transition(c, end_call(c, inner.fmi2SetFMUstate(c->inner, w->inner)), w->state);
    if (status <= fmi2Warning) c->terminated = w->terminated;
    return status;
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *state) {
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2FreeFMUstate", ST_ANY_BUT_FATAL)) return fmi2Error;
    if (!state || !*state) return fmi2OK;
    WrappedState *w = unwrap(*state);
    if (!w) return refuse(c, "fmi2FreeFMUstate", "the FMUstate is not an FMU state of this FMU");
    begin_call(c);
    fmi2Status status = end_call(c, inner.fmi2FreeFMUstate(c->inner, &w->inner));
    w->magic = 0;
    free(w);
    *state = NULL;
    return transition(c, status, 0);
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate state, size_t *size) {
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2SerializedFMUstateSize", ST_ANY_BUT_FATAL)) return fmi2Error;
    WrappedState *w = unwrap(state);
    if (!w || !size) return refuse(c, "fmi2SerializedFMUstateSize", "not an FMU state of this FMU, or size is NULL");
    begin_call(c);
    fmi2Status status = end_call(c, inner.fmi2SerializedFMUstateSize(c->inner, w->inner, size));
    if (status <= fmi2Warning) *size += STATE_HEADER;
    return transition(c, status, 0);
}

static void put_le32(fmi2Byte *at, uint32_t v) {
    for (int i = 0; i < 4; i++) at[i] = (fmi2Byte)((v >> (8 * i)) & 0xffu);
}

static uint32_t get_le32(const fmi2Byte *at) {
    uint32_t v = 0;
    for (int i = 0; i < 4; i++) v |= (uint32_t)(unsigned char)at[i] << (8 * i);
    return v;
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2SerializeFMUstate", ST_ANY_BUT_FATAL)) return fmi2Error;
    WrappedState *w = unwrap(state);
    if (!w || !bytes || size < STATE_HEADER)
        return refuse(c, "fmi2SerializeFMUstate", "not an FMU state of this FMU, or the buffer is too small");
    put_le32(bytes, STATE_MAGIC);
    put_le32(bytes + 4, (uint32_t)w->state);
    put_le32(bytes + 8, (uint32_t)w->terminated);
    begin_call(c);
    return transition(c, end_call(c, inner.fmi2SerializeFMUstate(c->inner, w->inner, bytes + STATE_HEADER,
                                                                  size - STATE_HEADER)), 0);
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte bytes[], size_t size,
                                          fmi2FMUstate *state) {
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2DeSerializeFMUstate", ST_ANY_BUT_FATAL)) return fmi2Error;
    if (!state || !bytes || size < STATE_HEADER || get_le32(bytes) != STATE_MAGIC
        || !((int)get_le32(bytes + 4) & ST_ANY_BUT_FATAL) || __builtin_popcount(get_le32(bytes + 4)) != 1)
        return refuse(c, "fmi2DeSerializeFMUstate", "the bytes are not an FMU state serialized by this FMU");
    WrappedState *w = calloc(1, sizeof *w);
    if (!w) return refuse(c, "fmi2DeSerializeFMUstate", "out of memory");
    begin_call(c);
    fmi2Status status = end_call(c, inner.fmi2DeSerializeFMUstate(c->inner, bytes + STATE_HEADER,
                                                                  size - STATE_HEADER, &w->inner));
    if (status > fmi2Warning) {
        free(w);
        return transition(c, status, 0);
    }
    w->magic = STATE_MAGIC;
    w->state = (int32_t)get_le32(bytes + 4);
    w->terminated = (int32_t)get_le32(bytes + 8) != 0;
    *state = w;
    return transition(c, status, 0);
}

FORWARD_OPTIONAL(fmi2GetDirectionalDerivative, ST_READABLE,
                 (fmi2Component component, const fmi2ValueReference unknown[], size_t nUnknown,
                  const fmi2ValueReference known[], size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]),
                 (c->inner, unknown, nUnknown, known, nKnown, dvKnown, dvUnknown))
FORWARD_OPTIONAL(fmi2SetRealInputDerivatives, ST_SETTABLE,
                 (fmi2Component component, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[],
                  const fmi2Real value[]), (c->inner, vr, nvr, order, value))
FORWARD_OPTIONAL(fmi2GetRealOutputDerivatives, ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR,
                 (fmi2Component component, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[],
                  fmi2Real value[]), (c->inner, vr, nvr, order, value))

EXPORT fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                             fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2DoStep", ST_STEP_COMPLETE)) return fmi2Error;
    begin_call(c);
    fmi2Status status = end_call(c, inner.fmi2DoStep(c->inner, currentCommunicationPoint, communicationStepSize,
                                                     noSetFMUStatePriorToCurrentPoint));
    return transition(c, status, status == fmi2Discard ? ST_STEP_FAILED : ST_STEP_COMPLETE);
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component component) {
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    allowed(c, "fmi2CancelStep", 0);
    return fmi2Error;
}

#define ST_STATUS (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED)
FORWARD_OPTIONAL(fmi2GetStatus, ST_STATUS, (fmi2Component component, const fmi2StatusKind s, fmi2Status *value),
                 (c->inner, s, value))
FORWARD_OPTIONAL(fmi2GetRealStatus, ST_STATUS, (fmi2Component component, const fmi2StatusKind s, fmi2Real *value),
                 (c->inner, s, value))
FORWARD_OPTIONAL(fmi2GetIntegerStatus, ST_STATUS,
                 (fmi2Component component, const fmi2StatusKind s, fmi2Integer *value), (c->inner, s, value))
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *c = (Instance *)component;
    if (!c || !value) return fmi2Error;
    if (!allowed(c, "fmi2GetBooleanStatus", ST_STATUS)) return fmi2Error;
    if (s == fmi2Terminated) {            /* answered here: pythonfmu does not know the status */
        *value = c->terminated ? fmi2True : fmi2False;
        return fmi2OK;
    }
    begin_call(c);
    return keep_state(c, end_call(c, inner.fmi2GetBooleanStatus(c->inner, s, value)));
}
FORWARD_OPTIONAL(fmi2GetStringStatus, ST_STATUS, (fmi2Component component, const fmi2StatusKind s, fmi2String *value),
                 (c->inner, s, value))

/* ------------------------------------------------------------------ Model Exchange
 *
 * The model's adapter (fmu/me_front_end.py) attaches one function while its constructor runs
 * inside fmi2Instantiate or fmi2Reset of a Model Exchange instance; each FMI function below
 * checks the state and the sizes, then calls it like any call that goes to the model (the
 * value cache is invalid during it; the adapter takes the pending inputs and pushes). A
 * message the function writes is logged with the status it returns. The event iteration
 * runs inside one fmi2NewDiscreteStates (newDiscreteStatesNeeded is always false after it).
 */
#define ME_ABI 1                   /* the operations below: the adapter passes the one it was written for */
enum {
    ME_SET_TIME = 1, ME_SET_STATES, ME_GET_STATES, ME_GET_NOMINALS, ME_GET_DERIVATIVES, ME_GET_INDICATORS,
    ME_ENTER_EVENT_MODE, ME_NEW_DISCRETE_STATES, ME_ENTER_CONTINUOUS_TIME_MODE, ME_COMPLETED_STEP
};
/* flags of ME_NEW_DISCRETE_STATES (nextEventTime in out[0]) and of ME_COMPLETED_STEP */
enum { EV_NEEDED, EV_TERMINATE, EV_NOMINALS, EV_VALUES, EV_NEXT_TIME, EV_N };
enum { CI_NO_SET_PRIOR, CI_ENTER_EVENT, CI_TERMINATE, CI_N };

/* Called by the model's adapter while its constructor runs (not an FMI function): 1 when
 * the instance being made is a Model Exchange one of this front end and took the function */
EXPORT int32_t fmuFrontEndModelExchangeAttach(int32_t abi, MeCall call, size_t n_states, size_t n_indicators) {
    Instance *c = creating_me;
    if (!c || abi != ME_ABI || !call) return 0;
    creating_me = NULL;
    c->me_call = call;
    c->n_states = n_states;
    c->n_indicators = n_indicators;
    return 1;
}

/* the instance, when it is a Model Exchange one (else the call is refused: NULL) */
static Instance *me_instance(fmi2Component component, const char *call) {
    Instance *c = (Instance *)component;
    if (!c) return NULL;
    if (!c->me || !c->me_call) {
        refuse(c, call, c->me ? "the model has no Model Exchange functions"
                              : "a Model Exchange function, but the instance was made for Co-Simulation "
                                "(fmuType fmi2CoSimulation)");
        return NULL;
    }
    return c;
}

/* an array argument of n values where the FMU has `expected`: 1 when it fits */
static int me_sizes(Instance *c, const char *call, const void *values, size_t n, size_t expected, const char *what) {
    char why[256];
    if (n != expected) {
        snprintf(why, sizeof why, "%zu values given, but the FMU has %zu %s", n, expected, what);
    } else if (n && !values) {
        snprintf(why, sizeof why, "the array of %zu %s is NULL", n, what);
    } else {
        return 1;
    }
    refuse(c, call, why);
    return 0;
}

/* the model's function for op, in the state machine: moves to `next` (0: stays) unless it
 * failed (fmi2Error: error, fmi2Fatal: fatal) */
static fmi2Status me_forward(Instance *c, int next, int op, double t, const double *in, size_t n_in, double *out,
                             size_t n_out, int32_t *flags) {
    char message[2048] = "";
    begin_call(c);
    fmi2Status status = (fmi2Status)c->me_call(op, t, in, n_in, out, n_out, flags, message, sizeof message);
    if (status < fmi2OK || status > fmi2Fatal) status = fmi2Fatal;
    if (message[0]) front_logger(c, c->name, status, NULL, message);
    return transition(c, end_call(c, status), next);
}

#define ME_CALL(c, call, states)                               \
    Instance *c = me_instance(component, call);                \
    if (!c) return fmi2Error;                                  \
    if (!allowed(c, call, states)) return fmi2Error;

#define ST_ME_READ (ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR)

EXPORT fmi2Status fmi2SetTime(fmi2Component component, fmi2Real time) {
    ME_CALL(c, "fmi2SetTime", ST_EVENT | ST_CONTINUOUS)
    return me_forward(c, 0, ME_SET_TIME, time, NULL, 0, NULL, 0, NULL);
}

EXPORT fmi2Status fmi2SetContinuousStates(fmi2Component component, const fmi2Real x[], size_t nx) {
    ME_CALL(c, "fmi2SetContinuousStates", ST_CONTINUOUS)
    if (!me_sizes(c, "fmi2SetContinuousStates", x, nx, c->n_states, "continuous states")) return fmi2Error;
    return me_forward(c, 0, ME_SET_STATES, 0.0, x, nx, NULL, 0, NULL);
}

EXPORT fmi2Status fmi2GetContinuousStates(fmi2Component component, fmi2Real x[], size_t nx) {
    ME_CALL(c, "fmi2GetContinuousStates", ST_INIT | ST_ME_READ)
    if (!me_sizes(c, "fmi2GetContinuousStates", x, nx, c->n_states, "continuous states")) return fmi2Error;
    return me_forward(c, 0, ME_GET_STATES, 0.0, NULL, 0, x, nx, NULL);
}

EXPORT fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component component, fmi2Real x_nominal[], size_t nx) {
    ME_CALL(c, "fmi2GetNominalsOfContinuousStates", ST_INSTANTIATED | ST_ME_READ)
    if (!me_sizes(c, "fmi2GetNominalsOfContinuousStates", x_nominal, nx, c->n_states, "continuous states"))
        return fmi2Error;
    return me_forward(c, 0, ME_GET_NOMINALS, 0.0, NULL, 0, x_nominal, nx, NULL);
}

EXPORT fmi2Status fmi2GetDerivatives(fmi2Component component, fmi2Real derivatives[], size_t nx) {
    ME_CALL(c, "fmi2GetDerivatives", ST_ME_READ)
    if (!me_sizes(c, "fmi2GetDerivatives", derivatives, nx, c->n_states, "continuous states")) return fmi2Error;
    return me_forward(c, 0, ME_GET_DERIVATIVES, 0.0, NULL, 0, derivatives, nx, NULL);
}

EXPORT fmi2Status fmi2GetEventIndicators(fmi2Component component, fmi2Real eventIndicators[], size_t ni) {
    ME_CALL(c, "fmi2GetEventIndicators", ST_INIT | ST_ME_READ)
    if (!me_sizes(c, "fmi2GetEventIndicators", eventIndicators, ni, c->n_indicators, "event indicators"))
        return fmi2Error;
    return me_forward(c, 0, ME_GET_INDICATORS, 0.0, NULL, 0, eventIndicators, ni, NULL);
}

EXPORT fmi2Status fmi2EnterEventMode(fmi2Component component) {
    ME_CALL(c, "fmi2EnterEventMode", ST_EVENT | ST_CONTINUOUS)
    return me_forward(c, ST_EVENT, ME_ENTER_EVENT_MODE, 0.0, NULL, 0, NULL, 0, NULL);
}

EXPORT fmi2Status fmi2NewDiscreteStates(fmi2Component component, fmi2EventInfo *eventInfo) {
    ME_CALL(c, "fmi2NewDiscreteStates", ST_EVENT)
    if (!eventInfo) return refuse(c, "fmi2NewDiscreteStates", "the fmi2EventInfo pointer is NULL");
    int32_t flags[EV_N] = {0};
    double next_time = 0.0;
    fmi2Status status = me_forward(c, 0, ME_NEW_DISCRETE_STATES, 0.0, NULL, 0, &next_time, 1, flags);
    eventInfo->newDiscreteStatesNeeded = flags[EV_NEEDED] ? fmi2True : fmi2False;
    eventInfo->terminateSimulation = flags[EV_TERMINATE] ? fmi2True : fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = flags[EV_NOMINALS] ? fmi2True : fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = flags[EV_VALUES] ? fmi2True : fmi2False;
    eventInfo->nextEventTimeDefined = flags[EV_NEXT_TIME] ? fmi2True : fmi2False;
    eventInfo->nextEventTime = next_time;
    return status;
}

EXPORT fmi2Status fmi2EnterContinuousTimeMode(fmi2Component component) {
    ME_CALL(c, "fmi2EnterContinuousTimeMode", ST_EVENT)
    return me_forward(c, ST_CONTINUOUS, ME_ENTER_CONTINUOUS_TIME_MODE, 0.0, NULL, 0, NULL, 0, NULL);
}

EXPORT fmi2Status fmi2CompletedIntegratorStep(fmi2Component component, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                              fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    ME_CALL(c, "fmi2CompletedIntegratorStep", ST_CONTINUOUS)
    if (!enterEventMode || !terminateSimulation)
        return refuse(c, "fmi2CompletedIntegratorStep", "enterEventMode or terminateSimulation is NULL");
    int32_t flags[CI_N] = {noSetFMUStatePriorToCurrentPoint ? 1 : 0, 0, 0};
    fmi2Status status = me_forward(c, 0, ME_COMPLETED_STEP, 0.0, NULL, 0, NULL, 0, flags);
    *enterEventMode = flags[CI_ENTER_EVENT] ? fmi2True : fmi2False;
    *terminateSimulation = flags[CI_TERMINATE] ? fmi2True : fmi2False;
    return status;
}
