/*
 * FMI 3.0 front end of a pythonfmu3 FMU (Linux): the FMU's binaries/x86_64-linux/<id>.so.
 *
 * It does not link libpython; pythonfmu3's own library is packed beside it as
 * <id>_pythonfmu3.so (it has undefined references to libpython, so a plain C host cannot load
 * it). What the FMI 2.0 front end (fmu/shim/fmi2_front.c) does for pythonfmu, this does for
 * pythonfmu3, with the same search for a Python (the section "Python" below is that file's):
 *
 * On the first fmi3InstantiateCoSimulation of the process the front end reuses the process's
 * running interpreter, or loads a libpython ($FMU_LIBPYTHON, the one recorded at build time in
 * resources/python_env.txt, the recorded soname, libpython3.{14..11}.so.1.0, next to the
 * python3 on PATH) and initializes it with the recorded home and site directories; then it
 * loads <id>_pythonfmu3.so and hands the fmi3 calls of a Co-Simulation FMU to it.
 *
 * What it adds to pythonfmu3's library:
 *  - status: a message with status >= fmi3Error logged during a call that returned fmi3OK,
 *    fmi3Warning or fmi3Discard makes the call return fmi3Error (the FMU's slave reports
 *    refusals by logging them); the host's logger gets every message with status >= fmi3Error,
 *    the others when it enabled logging for their category;
 *  - fmi3EnterInitializationMode's start time and tolerance reach the model: pythonfmu3 drops
 *    them, the slave asks for them (fmuFmi3FrontEndExperiment, from fmu/fmi3/front_end.py);
 *  - fmi3DoStep's eventHandlingNeeded, earlyReturn, terminateSimulation and lastSuccessfulTime
 *    are always written;
 *  - the value cache of the FMI 2.0 front end (fmu/shim/value_cache.h, the model's side
 *    fmu/value_cache.py): fmi3SetFloat64 of inputs and fmi3GetFloat64 of up-to-date inputs and
 *    outputs are served from memory shared with the model, without entering Python; a set of a
 *    parameter, a step, an FMU state restored, a reset (every call that reaches the model)
 *    invalidate it until the model writes its values back ($FMU_VALUE_CACHE=0 switches it off);
 *  - the FMI 3.0 Co-Simulation state machine (instantiated, initialization mode, step mode,
 *    terminated, error, fatal): a call not allowed in the instance's state, fmi3GetFloat64/
 *    fmi3SetFloat64 of a variable that cannot be read or set there (the FMU's variables from
 *    resources/fmi3_variables.txt), and every function this FMU does not provide (other variable
 *    types, Model Exchange, Scheduled Execution, event mode, clocks, derivatives) return
 *    fmi3Error with a logged message naming the call.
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

#include "fmi3Functions.h"   /* the standard's header: every definition below is checked against it */

#define EXPORT FMI3_Export
#define ENV_LIBPYTHON "FMU_LIBPYTHON"
#define ENV_HOME "FMU_PYTHONHOME"
#define ENV_PATH "FMU_PYTHONPATH"
#define ENV_FILE "python_env.txt"
#define VARIABLES_FILE "fmi3_variables.txt"
#define INNER_SUFFIX "_pythonfmu3.so"
#define MIN_MINOR 11 /* Python 3.11 or newer */

/* ------------------------------------------------------------------ the wrapped library */
#define FMI3_FUNCTIONS(X) X(InstantiateCoSimulation) X(FreeInstance) X(SetDebugLogging)              \
    X(EnterInitializationMode) X(ExitInitializationMode) X(Terminate) X(Reset) X(GetFloat64)          \
    X(SetFloat64) X(DoStep) X(GetFMUState) X(SetFMUState) X(FreeFMUState) X(SerializedFMUStateSize)   \
    X(SerializeFMUState) X(DeserializeFMUState)
#define DECLARE_POINTER(name) fmi3##name##TYPE *name;
static struct { FMI3_FUNCTIONS(DECLARE_POINTER) } inner;
static void *inner_handle;

/* ------------------------------------------------------------------ the FMU's variables */
enum { CAUS_PARAMETER = 1, CAUS_INPUT = 2, CAUS_OUTPUT = 4, CAUS_OTHER = 8 };
enum { VAR_FIXED = 1, VAR_TUNABLE = 2, VAR_CONTINUOUS = 4 };
#define MAX_VR 4096
static struct { int known, causality, variability; char name[128]; } variables[MAX_VR];

static void read_variables(const char *resources);

/* ------------------------------------------------------------------ states */
#include "../../shim/fmi3_states.h"    /* the FMI 3.0 states: also the standalone shell's */

static void resources_dir(const char *resource, char *out, size_t size);  /* below: this front end's */
#define LOADER_LIBRARY "pythonfmu3"
#define LOADER_INNER INNER_SUFFIX
#define LOADER_PLATFORM "x86_64-linux"
#define LOADER_CALLS "fmi3"
#define RESOLVE(name)                                                                   \
    *(void **)(&inner.name) = dlsym(inner_handle, "fmi3" #name);                        \
    if (!inner.name) {                                                                  \
        snprintf(err, size, "pythonfmu3's library %s does not export fmi3" #name, path); \
        return 0;                                                                       \
    }
#define LOADER_RESOLVE_INNER FMI3_FUNCTIONS(RESOLVE)
#include "../../shim/python_loader.h"   /* shared with the FMI 2.0 front end */
#include "../../shim/log_categories.h"  /* the host's debug logging: also the standalone shells' */
#undef RESOLVE

/* the FMU's resources/ directory: beside our binaries/x86_64-linux/, else the host's path */
static void resources_dir(const char *resource_path, char *out, size_t size) {
    char dir[PATH_MAX], stem[256], probe[PATH_MAX + 64];
    if (own_location(dir, sizeof dir, stem, sizeof stem)) {
        snprintf(probe, sizeof probe, "%s/../../resources/" ENV_FILE, dir);
        if (is_file(probe) || !resource_path || !resource_path[0]) {
            snprintf(out, size, "%s/../../resources", dir);
            return;
        }
    }
    snprintf(out, size, "%s", resource_path && resource_path[0] ? resource_path : "resources");
    size_t n = strlen(out);
    while (n > 1 && out[n - 1] == '/') out[--n] = '\0';
}



static void read_variables(const char *resources) {
    memset(variables, 0, sizeof variables);
    char path[PATH_MAX + 64], line[512];
    snprintf(path, sizeof path, "%s/" VARIABLES_FILE, resources);
    FILE *f = fopen(path, "r");
    if (!f) return;                      /* then fmi3Get/SetFloat64 are checked by the model only */
    while (fgets(line, sizeof line, f)) {
        char type[32], causality[32], variability[32], name[128];
        unsigned int vr;
        if (line[0] == '#' || sscanf(line, "%31s %u %31s %31s %127s", type, &vr, causality, variability, name) != 5)
            continue;
        if (vr >= MAX_VR || strcmp(type, "Float64")) continue;
        variables[vr].known = 1;
        variables[vr].causality = !strcmp(causality, "parameter") ? CAUS_PARAMETER
                                  : !strcmp(causality, "input") ? CAUS_INPUT
                                  : !strcmp(causality, "output") ? CAUS_OUTPUT : CAUS_OTHER;
        variables[vr].variability = !strcmp(variability, "fixed") ? VAR_FIXED
                                    : !strcmp(variability, "tunable") ? VAR_TUNABLE : VAR_CONTINUOUS;
        snprintf(variables[vr].name, sizeof variables[vr].name, "%s", name);
    }
    fclose(f);
}

/* ------------------------------------------------------------------ instances */
typedef struct {
    fmi3Instance inner;
    fmi3LogMessageCallback host_logger;
    fmi3InstanceEnvironment host_env;
    log_categories log;           /* the host's debug logging (log_categories.h) */
    volatile int error_logged;            /* a message with status >= fmi3Error in this call */
    int state;
    char name[256];
    /* fmi3EnterInitializationMode's arguments, for the slave (fmuFmi3FrontEndExperiment) */
    fmi3Float64 start_time, tolerance;
    int tolerance_defined;
    struct Cache *cache;                  /* the value cache, when the model attached one */
    char cache_note[256];                 /* why there is none */
    char cache_info[512];                 /* fmuFrontEndCacheInfo's answer */
} Instance;

static __thread Instance *calling;        /* the instance whose call is in the model */

#include "../../shim/value_cache.h"       /* shared with the FMI 2.0 front end */

static const char *status_category(fmi3Status status) {
    switch (status) {
        case fmi3Warning: return "logStatusWarning";
        case fmi3Discard: return "logStatusDiscard";
        case fmi3Error: return "logStatusError";
        case fmi3Fatal: return "logStatusFatal";
        default: return "logAll";
    }
}

static void front_logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    Instance *c = (Instance *)env;
    if (!c) return;
    if (status >= fmi3Error) c->error_logged = 1;
    const char *cat = category && category[0] ? category : status_category(status);
    if (c->host_logger && (status >= fmi3Error || log_category_enabled(&c->log, cat)))
        c->host_logger(c->host_env, status, cat, message ? message : "");
}

static fmi3Status refuse(Instance *c, const char *call, const char *why) {
    char message[1024];
    snprintf(message, sizeof message, "%s: %s refused: %s", c->name, call, why);
    if (c->host_logger) c->host_logger(c->host_env, fmi3Error, "logStatusError", message);
    return fmi3Error;
}

static int allowed(Instance *c, const char *call, int states) {
    char why[512];
    const char *no = call_refusal(c->state, 0, states, why, sizeof why);
    if (no) refuse(c, call, no);
    return !no;
}

/* around every call that goes to the model: the value cache is invalid during it */
static void begin_call(Instance *c) {
    c->error_logged = 0;
    calling = c;
    cache_forwarding(c->cache);
}

/* the call's status (a logged error is fmi3Error) and the instance's next state (0: kept,
 * unless the status is fmi3Error or fmi3Fatal) */
static fmi3Status end_call(Instance *c, fmi3Status status, int next) {
    calling = NULL;
    cache_returned(c->cache);
    if (c->error_logged && status <= fmi3Discard) status = fmi3Error;
    c->error_logged = 0;
    c->state = state_after_call(c->state, status, next);
    return status;
}

/* a value call: a refusal by the model (fmi3Error) leaves the state as it was */
static fmi3Status end_value_call(Instance *c, fmi3Status status) {
    int state = c->state;
    status = end_call(c, status, 0);
    if (status == fmi3Error) c->state = state;
    return status;
}

/* fmi3GetFloat64/fmi3SetFloat64: the state, then each value reference */
static int values_ok(Instance *c, const char *call, int set, const fmi3ValueReference vr[], size_t nvr,
                     size_t nValues) {
    if (!allowed(c, call, set ? (ST_INSTANTIATED | ST_INIT | ST_STEP) : ST_READABLE)) return 0;
    char why[512];
    if (nValues != nvr) {
        snprintf(why, sizeof why, "%zu values for %zu value references (this FMU has scalar variables only)",
                 nValues, nvr);
        refuse(c, call, why);
        return 0;
    }
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= MAX_VR || !variables[vr[i]].known) {
            snprintf(why, sizeof why, "no Float64 variable has value reference %u", vr[i]);
            refuse(c, call, why);
            return 0;
        }
        if (!set) continue;
        int caus = variables[vr[i]].causality, var = variables[vr[i]].variability;
        const char *name = variables[vr[i]].name;
        if (!(caus & (CAUS_PARAMETER | CAUS_INPUT))) {
            snprintf(why, sizeof why, "'%s' is not a parameter or an input: it cannot be set", name);
        } else if (c->state == ST_STEP && caus == CAUS_PARAMETER && var != VAR_TUNABLE) {
            snprintf(why, sizeof why, "'%s' is a fixed parameter: it cannot be set in Step Mode", name);
        } else {
            continue;
        }
        refuse(c, call, why);
        return 0;
    }
    return 1;
}

/* ------------------------------------------------------------------ the FMI functions */
EXPORT const char *fmi3GetVersion(void) { return fmi3Version; }

/* what the front end did in this process (diagnostics; not an FMI function) */
EXPORT const char *fmuFrontEndInfo(void) { return ready ? info : failure[0] ? failure : "not loaded yet"; }

/* fmi3EnterInitializationMode's start time and tolerance for the model being called (the slave
 * asks during that call); 0 outside of it */
EXPORT int fmuFmi3FrontEndExperiment(double *start_time, int *tolerance_defined, double *tolerance) {
    Instance *c = calling;
    if (!c) return 0;
    *start_time = c->start_time;
    *tolerance_defined = c->tolerance_defined;
    *tolerance = c->tolerance;
    return 1;
}

EXPORT fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                                fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                                fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                                const fmi3ValueReference requiredIntermediateVariables[],
                                                size_t nRequiredIntermediateVariables,
                                                fmi3InstanceEnvironment instanceEnvironment,
                                                fmi3LogMessageCallback logMessage,
                                                fmi3IntermediateUpdateCallback intermediateUpdate) {
    char message[sizeof failure + 64];
    if (eventModeUsed) {
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       "fmi3InstantiateCoSimulation: eventModeUsed refused: this FMU has no event mode "
                       "(hasEventMode=\"false\")");
        return NULL;
    }
    if (!ensure_ready(resourcePath)) {
        snprintf(message, sizeof message, "fmi3InstantiateCoSimulation: %s", failure);
        if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", message);
        return NULL;
    }
    if (loggingOn && logMessage) {
        snprintf(message, sizeof message, "FMU front end: %s", info);
        logMessage(instanceEnvironment, fmi3OK, "logAll", message);
    }
    Instance *c = calloc(1, sizeof *c);
    if (!c) {
        if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "out of memory");
        return NULL;
    }
    c->host_logger = logMessage;
    c->host_env = instanceEnvironment;
    c->log.on = loggingOn ? 1 : 0;
    c->state = ST_INSTANTIATED;
    snprintf(c->name, sizeof c->name, "%s", instanceName ? instanceName : "");
    /* pythonfmu3 always logs (the filter is ours); no intermediate update (the FMU provides none) */
    creating = c;                          /* the model's constructor may attach a value cache */
    c->inner = inner.InstantiateCoSimulation(instanceName, instantiationToken, resourcePath, visible, fmi3True,
                                             fmi3False, fmi3False, requiredIntermediateVariables,
                                             nRequiredIntermediateVariables, c, front_logger, NULL);
    creating = NULL;
    (void)earlyReturnAllowed;
    (void)intermediateUpdate;
    if (!c->inner) {
        cache_free(c->cache);
        free(c);
        return NULL;
    }
    cache_returned(c->cache);
    return c;
}

EXPORT fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                                 fmi3String resourcePath, fmi3Boolean visible,
                                                 fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                                 fmi3LogMessageCallback logMessage) {
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateModelExchange refused: this FMU is Co-Simulation only");
    return NULL;
}

EXPORT fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                                      fmi3String resourcePath, fmi3Boolean visible,
                                                      fmi3Boolean loggingOn,
                                                      fmi3InstanceEnvironment instanceEnvironment,
                                                      fmi3LogMessageCallback logMessage,
                                                      fmi3ClockUpdateCallback clockUpdate,
                                                      fmi3LockPreemptionCallback lockPreemption,
                                                      fmi3UnlockPreemptionCallback unlockPreemption) {
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution refused: this FMU is Co-Simulation only");
    return NULL;
}

EXPORT void fmi3FreeInstance(fmi3Instance instance) {
    Instance *c = (Instance *)instance;
    if (!c) return;
    begin_call(c);
    inner.FreeInstance(c->inner);
    calling = NULL;
    cache_free(c->cache);
    free(c);
}

EXPORT fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                                      const fmi3String categories[]) {
    Instance *c = (Instance *)instance;
    if (!c) return fmi3Error;
    if (!allowed(c, "fmi3SetDebugLogging", ST_ANY_BUT_FATAL)) return fmi3Error;
    log_categories_set(&c->log, loggingOn, nCategories, categories);
    return fmi3OK;
}

#define INSTANCE(call, states)                              \
    Instance *c = (Instance *)instance;                     \
    if (!c) return fmi3Error;                               \
    if (!allowed(c, call, states)) return fmi3Error;        \
    begin_call(c)

EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                              fmi3Float64 tolerance, fmi3Float64 startTime,
                                              fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    INSTANCE("fmi3EnterInitializationMode", ST_INSTANTIATED);
    c->start_time = startTime;
    c->tolerance_defined = toleranceDefined ? 1 : 0;
    c->tolerance = tolerance;
    fmi3Status s = inner.EnterInitializationMode(c->inner, toleranceDefined, tolerance, startTime,
                                                 stopTimeDefined, stopTime);
    return end_call(c, s, ST_INIT);
}

EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    INSTANCE("fmi3ExitInitializationMode", ST_INIT);
    return end_call(c, inner.ExitInitializationMode(c->inner), ST_STEP);
}

EXPORT fmi3Status fmi3Terminate(fmi3Instance instance) {
    INSTANCE("fmi3Terminate", ST_STEP);
    return end_call(c, inner.Terminate(c->inner), ST_TERMINATED);
}

/* pythonfmu3 resets by building a new Python object: the old cache goes (with any pending
 * inputs, which the reset discards anyway) and the new object attaches its own */
EXPORT fmi3Status fmi3Reset(fmi3Instance instance) {
    INSTANCE("fmi3Reset", ST_ANY_BUT_FATAL);
    cache_detach(c, "the model attached no value cache again after fmi3Reset");
    creating = c;
    fmi3Status s = inner.Reset(c->inner);
    creating = NULL;
    return end_call(c, s, ST_INSTANTIATED);
}

EXPORT fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                 size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    Instance *c = (Instance *)instance;
    if (!c) return fmi3Error;
    if (!values_ok(c, "fmi3GetFloat64", 0, valueReferences, nValueReferences, nValues)) return fmi3Error;
    if (cache_get(c->cache, valueReferences, nValueReferences, values)) return fmi3OK;
    begin_call(c);
    return end_value_call(c, inner.GetFloat64(c->inner, valueReferences, nValueReferences, values, nValues));
}

EXPORT fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                 size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    Instance *c = (Instance *)instance;
    if (!c) return fmi3Error;
    if (!values_ok(c, "fmi3SetFloat64", 1, valueReferences, nValueReferences, nValues)) return fmi3Error;
    if (cache_set(c->cache, valueReferences, nValueReferences, values)) return fmi3OK;
    begin_call(c);
    return end_value_call(c, inner.SetFloat64(c->inner, valueReferences, nValueReferences, values, nValues));
}

EXPORT fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                             fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                             fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                             fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
    fmi3Float64 last = currentCommunicationPoint;
    INSTANCE("fmi3DoStep", ST_STEP);
    fmi3Status s = inner.DoStep(c->inner, currentCommunicationPoint, communicationStepSize,
                                noSetFMUStatePriorToCurrentPoint, &event, &terminate, &early, &last);
    s = end_call(c, s, 0);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;    /* no event mode */
    if (terminateSimulation) *terminateSimulation = terminate;
    if (earlyReturn) *earlyReturn = fmi3False;                    /* no early return */
    if (lastSuccessfulTime) *lastSuccessfulTime = s == fmi3OK || s == fmi3Warning
                                                      ? currentCommunicationPoint + communicationStepSize : last;
    return s;
}

/* ---- FMU states */
EXPORT fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    INSTANCE("fmi3GetFMUState", ST_ANY_BUT_FATAL);
    return end_value_call(c, inner.GetFMUState(c->inner, FMUState));
}

EXPORT fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    Instance *c = (Instance *)instance;
    if (!c) return fmi3Error;
    if (!allowed(c, "fmi3SetFMUState", ST_ANY_BUT_FATAL)) return fmi3Error;
    if (!FMUState) return refuse(c, "fmi3SetFMUState", "the FMU state is NULL");
    begin_call(c);
    return end_value_call(c, inner.SetFMUState(c->inner, FMUState));
}

EXPORT fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    Instance *c = (Instance *)instance;
    if (!c) return fmi3Error;
    if (!allowed(c, "fmi3FreeFMUState", ST_ANY_BUT_FATAL)) return fmi3Error;
    if (!FMUState || !*FMUState) return fmi3OK;
    begin_call(c);
    fmi3Status s = end_value_call(c, inner.FreeFMUState(c->inner, FMUState));
    *FMUState = NULL;
    return s;
}

EXPORT fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    INSTANCE("fmi3SerializedFMUStateSize", ST_ANY_BUT_FATAL);
    return end_value_call(c, inner.SerializedFMUStateSize(c->inner, FMUState, size));
}

EXPORT fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                        size_t size) {
    INSTANCE("fmi3SerializeFMUState", ST_ANY_BUT_FATAL);
    return end_value_call(c, inner.SerializeFMUState(c->inner, FMUState, serializedState, size));
}

EXPORT fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                          fmi3FMUState *FMUState) {
    INSTANCE("fmi3DeserializeFMUState", ST_ANY_BUT_FATAL);
    return end_value_call(c, inner.DeserializeFMUState(c->inner, serializedState, size, FMUState));
}

/* a function this FMU does not provide */
#define NOT_SUPPORTED(call)                                                                         \
    do {                                                                                            \
        Instance *c = (Instance *)instance;                                                         \
        if (!c) return fmi3Error;                                                                   \
        return refuse(c, call, "not provided by this FMU (FMI 3.0 Co-Simulation without event mode, " \
                               "clocks, directional derivatives or Model Exchange)");                \
    } while (0)

/* a getter or setter of a type this FMU has no variables of: nothing to do for no values */
#define NO_VALUES(call, type, n)                                                                    \
    do {                                                                                            \
        Instance *c = (Instance *)instance;                                                         \
        if (!c) return fmi3Error;                                                                   \
        if ((n) == 0) return fmi3OK;                                                                \
        return refuse(c, call, "this FMU has no " type " variables (Float64 ones only)");          \
    } while (0)

/* ---- the rest of the FMI 3.0 API: variables of other types (this FMU has Float64 ones only),
 * Model Exchange, Scheduled Execution, clocks, event mode, derivatives: refused with a message */
EXPORT fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    NOT_SUPPORTED("fmi3EnterEventMode");
}
EXPORT fmi3Status fmi3GetFloat32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                 size_t nValueReferences, fmi3Float32 values[], size_t nValues) {
    NO_VALUES("fmi3GetFloat32", "Float32", nValueReferences);
}
EXPORT fmi3Status fmi3GetInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                              size_t nValueReferences, fmi3Int8 values[], size_t nValues) {
    NO_VALUES("fmi3GetInt8", "Int8", nValueReferences);
}
EXPORT fmi3Status fmi3GetUInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3UInt8 values[], size_t nValues) {
    NO_VALUES("fmi3GetUInt8", "UInt8", nValueReferences);
}
EXPORT fmi3Status fmi3GetInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Int16 values[], size_t nValues) {
    NO_VALUES("fmi3GetInt16", "Int16", nValueReferences);
}
EXPORT fmi3Status fmi3GetUInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt16 values[], size_t nValues) {
    NO_VALUES("fmi3GetUInt16", "UInt16", nValueReferences);
}
EXPORT fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Int32 values[], size_t nValues) {
    NO_VALUES("fmi3GetInt32", "Int32", nValueReferences);
}
EXPORT fmi3Status fmi3GetUInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt32 values[], size_t nValues) {
    NO_VALUES("fmi3GetUInt32", "UInt32", nValueReferences);
}
EXPORT fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Int64 values[], size_t nValues) {
    NO_VALUES("fmi3GetInt64", "Int64", nValueReferences);
}
EXPORT fmi3Status fmi3GetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 values[], size_t nValues) {
    NO_VALUES("fmi3GetUInt64", "UInt64", nValueReferences);
}
EXPORT fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                 size_t nValueReferences, fmi3Boolean values[], size_t nValues) {
    NO_VALUES("fmi3GetBoolean", "Boolean", nValueReferences);
}
EXPORT fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3String values[], size_t nValues) {
    NO_VALUES("fmi3GetString", "String", nValueReferences);
}
EXPORT fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                                size_t nValues) {
    NO_VALUES("fmi3GetBinary", "Binary", nValueReferences);
}
EXPORT fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Clock values[]) {
    NO_VALUES("fmi3GetClock", "Clock", nValueReferences);
}
EXPORT fmi3Status fmi3SetFloat32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                 size_t nValueReferences, const fmi3Float32 values[], size_t nValues) {
    NO_VALUES("fmi3SetFloat32", "Float32", nValueReferences);
}
EXPORT fmi3Status fmi3SetInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                              size_t nValueReferences, const fmi3Int8 values[], size_t nValues) {
    NO_VALUES("fmi3SetInt8", "Int8", nValueReferences);
}
EXPORT fmi3Status fmi3SetUInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3UInt8 values[], size_t nValues) {
    NO_VALUES("fmi3SetUInt8", "UInt8", nValueReferences);
}
EXPORT fmi3Status fmi3SetInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Int16 values[], size_t nValues) {
    NO_VALUES("fmi3SetInt16", "Int16", nValueReferences);
}
EXPORT fmi3Status fmi3SetUInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt16 values[], size_t nValues) {
    NO_VALUES("fmi3SetUInt16", "UInt16", nValueReferences);
}
EXPORT fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Int32 values[], size_t nValues) {
    NO_VALUES("fmi3SetInt32", "Int32", nValueReferences);
}
EXPORT fmi3Status fmi3SetUInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt32 values[], size_t nValues) {
    NO_VALUES("fmi3SetUInt32", "UInt32", nValueReferences);
}
EXPORT fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Int64 values[], size_t nValues) {
    NO_VALUES("fmi3SetInt64", "Int64", nValueReferences);
}
EXPORT fmi3Status fmi3SetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 values[], size_t nValues) {
    NO_VALUES("fmi3SetUInt64", "UInt64", nValueReferences);
}
EXPORT fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                 size_t nValueReferences, const fmi3Boolean values[], size_t nValues) {
    NO_VALUES("fmi3SetBoolean", "Boolean", nValueReferences);
}
EXPORT fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3String values[], size_t nValues) {
    NO_VALUES("fmi3SetString", "String", nValueReferences);
}
EXPORT fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[],
                                size_t nValues) {
    NO_VALUES("fmi3SetBinary", "Binary", nValueReferences);
}
EXPORT fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Clock values[]) {
    NO_VALUES("fmi3SetClock", "Clock", nValueReferences);
}
EXPORT fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                                      size_t* nDependencies) {
    NOT_SUPPORTED("fmi3GetNumberOfVariableDependencies");
}
EXPORT fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                              size_t elementIndicesOfDependent[],
                                              fmi3ValueReference independents[],
                                              size_t elementIndicesOfIndependents[],
                                              fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    NOT_SUPPORTED("fmi3GetVariableDependencies");
}
EXPORT fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                               size_t nUnknowns, const fmi3ValueReference knowns[],
                                               size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                               fmi3Float64 sensitivity[], size_t nSensitivity) {
    NOT_SUPPORTED("fmi3GetDirectionalDerivative");
}
EXPORT fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                           size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                           const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                           size_t nSensitivity) {
    NOT_SUPPORTED("fmi3GetAdjointDerivative");
}
EXPORT fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    NOT_SUPPORTED("fmi3EnterConfigurationMode");
}
EXPORT fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    NOT_SUPPORTED("fmi3ExitConfigurationMode");
}
EXPORT fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                         size_t nValueReferences, fmi3Float64 intervals[],
                                         fmi3IntervalQualifier qualifiers[]) {
    NOT_SUPPORTED("fmi3GetIntervalDecimal");
}
EXPORT fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                          size_t nValueReferences, fmi3UInt64 counters[],
                                          fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
    NOT_SUPPORTED("fmi3GetIntervalFraction");
}
EXPORT fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, fmi3Float64 shifts[]) {
    NOT_SUPPORTED("fmi3GetShiftDecimal");
}
EXPORT fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                       size_t nValueReferences, fmi3UInt64 counters[],
                                       fmi3UInt64 resolutions[]) {
    NOT_SUPPORTED("fmi3GetShiftFraction");
}
EXPORT fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                         size_t nValueReferences, const fmi3Float64 intervals[]) {
    NOT_SUPPORTED("fmi3SetIntervalDecimal");
}
EXPORT fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                          size_t nValueReferences, const fmi3UInt64 counters[],
                                          const fmi3UInt64 resolutions[]) {
    NOT_SUPPORTED("fmi3SetIntervalFraction");
}
EXPORT fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, const fmi3Float64 shifts[]) {
    NOT_SUPPORTED("fmi3SetShiftDecimal");
}
EXPORT fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                       size_t nValueReferences, const fmi3UInt64 counters[],
                                       const fmi3UInt64 resolutions[]) {
    NOT_SUPPORTED("fmi3SetShiftFraction");
}
EXPORT fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    NOT_SUPPORTED("fmi3EvaluateDiscreteStates");
}
EXPORT fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean* discreteStatesNeedUpdate,
                                           fmi3Boolean* terminateSimulation,
                                           fmi3Boolean* nominalsOfContinuousStatesChanged,
                                           fmi3Boolean* valuesOfContinuousStatesChanged,
                                           fmi3Boolean* nextEventTimeDefined, fmi3Float64* nextEventTime) {
    NOT_SUPPORTED("fmi3UpdateDiscreteStates");
}
EXPORT fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    NOT_SUPPORTED("fmi3EnterContinuousTimeMode");
}
EXPORT fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                              fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                              fmi3Boolean* enterEventMode, fmi3Boolean* terminateSimulation) {
    NOT_SUPPORTED("fmi3CompletedIntegratorStep");
}
EXPORT fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    NOT_SUPPORTED("fmi3SetTime");
}
EXPORT fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                          size_t nContinuousStates) {
    NOT_SUPPORTED("fmi3SetContinuousStates");
}
EXPORT fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                                    size_t nContinuousStates) {
    NOT_SUPPORTED("fmi3GetContinuousStateDerivatives");
}
EXPORT fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                         size_t nEventIndicators) {
    NOT_SUPPORTED("fmi3GetEventIndicators");
}
EXPORT fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                          size_t nContinuousStates) {
    NOT_SUPPORTED("fmi3GetContinuousStates");
}
EXPORT fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                                    size_t nContinuousStates) {
    NOT_SUPPORTED("fmi3GetNominalsOfContinuousStates");
}
EXPORT fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t* nEventIndicators) {
    NOT_SUPPORTED("fmi3GetNumberOfEventIndicators");
}
EXPORT fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t* nContinuousStates) {
    NOT_SUPPORTED("fmi3GetNumberOfContinuousStates");
}
EXPORT fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    NOT_SUPPORTED("fmi3EnterStepMode");
}
EXPORT fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                           size_t nValueReferences, const fmi3Int32 orders[],
                                           fmi3Float64 values[], size_t nValues) {
    NOT_SUPPORTED("fmi3GetOutputDerivatives");
}
EXPORT fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                             fmi3Float64 activationTime) {
    NOT_SUPPORTED("fmi3ActivateModelPartition");
}
