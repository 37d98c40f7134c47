/*
 * cfmu3.h -- FMI 3.0 Co-Simulation scaffolding of the hand-written C test FMUs of tests/cfmus3/.
 *
 * A model file defines, before including this header,
 *   MODEL_TOKEN            the instantiationToken of its modelDescription.xml
 *   typedef ... Model;     a struct with one field per variable (standard C types: double, float,
 *                          int8_t ... uint64_t, bool, char[] for a String, and for a Binary a
 *                          uint8_t[] with a size_t beside it holding its length)
 * and, after including it, the table of its variables and the model hooks
 *   static const Var *model_vars(size_t *n);     the variables (see Var below), TIME_VAR first
 *   static void model_defaults(Model *m);        start values of all variables
 *   static void model_calculate(Instance *x);    outputs from inputs and parameters
 *   static void model_step(Instance *x, double t, double h, bool *event);   advance over [t, t+h]
 *                                                with the inputs held; *event asks for an event
 *   static void model_event(Instance *x);        the discrete update of an event (in event mode,
 *                                                or inside fmi3DoStep if the importer does not
 *                                                use event mode)
 *
 * The FMU has no clocks, no Model Exchange or Scheduled Execution interface, no directional
 * derivatives and no early return; those functions return fmi3Error with a message.
 * The FMI 3.0 Co-Simulation state machine is enforced: a call where the standard does not allow
 * it returns fmi3Error with a log message naming the function and the state.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <stdarg.h>
#include <stddef.h>
#include <math.h>
#include "fmi3Functions.h"

enum { ST_INSTANTIATED, ST_CONFIG, ST_INIT, ST_EVENT, ST_STEP, ST_TERMINATED, ST_ERROR };
static const char *const STATE_NAMES[] = {"instantiated", "configurationMode", "initializationMode",
                                          "eventMode", "stepMode", "terminated", "error"};
#define M_INST (1 << ST_INSTANTIATED)
#define M_CONF (1 << ST_CONFIG)
#define M_INIT (1 << ST_INIT)
#define M_EVENT (1 << ST_EVENT)
#define M_STEP (1 << ST_STEP)
#define M_TERM (1 << ST_TERMINATED)
#define M_ERR (1 << ST_ERROR)
#define M_ANY (M_INST | M_CONF | M_INIT | M_EVENT | M_STEP | M_TERM | M_ERR)

typedef enum { T_FLOAT32, T_FLOAT64, T_INT8, T_UINT8, T_INT16, T_UINT16, T_INT32, T_UINT32, T_INT64,
               T_UINT64, T_BOOLEAN, T_STRING, T_BINARY, T_ENUM } VarType;
static const char *const TYPE_NAMES[] = {"Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32",
                                         "UInt32", "Int64", "UInt64", "Boolean", "String", "Binary",
                                         "Enumeration"};
/* what may be set when: an input, a fixed parameter, a structural parameter (in configuration mode,
 * and also in the instantiated state, where FMPy's simulate_fmu sets start values; the dimensions
 * are checked on leaving configuration mode and on entering initialization mode), an output */
typedef enum { K_INPUT, K_PARAMETER, K_STRUCTURAL, K_OUTPUT } VarKind;

/* One variable at byte ``offset`` of Data: its elements are ``fixed`` times the value of the UInt64
 * structural parameter at offset ``dim`` (or ``fixed`` alone when dim < 0), at most ``capacity``. A String is a char[capacity]
 * field; a Binary a uint8_t[capacity] field with its length in the size_t at offset ``dim``. */
typedef struct {
    fmi3ValueReference vr;
    VarType type;
    VarKind kind;
    size_t offset;
    size_t fixed;
    long dim;
    size_t capacity;
} Var;

typedef struct {
    Model m;
    double time;
    int state;
    bool event_pending;   /* fmi3DoStep asked for an event that event mode has not handled yet */
} Data;

typedef struct {
    Data d;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    bool event_mode_used;
    char name[256];
} Instance;

static const Var *model_vars(size_t *n);
static void model_defaults(Model *m);
static void model_calculate(Instance *x);
static void model_step(Instance *x, double t, double h, bool *event);
static void model_event(Instance *x);

static void logmsg(Instance *x, fmi3Status status, const char *category, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (x->log) x->log(x->env, status, category, buf);
}

/* refuse the call unless the instance is in one of the states of mask */
#define ALLOW(mask, fname) \
    Instance *x = (Instance *)instance; \
    if (!x) return fmi3Error; \
    if (!((1 << x->d.state) & (mask))) { \
        logmsg(x, fmi3Error, "error", "%s is not allowed in state %s", fname, STATE_NAMES[x->d.state]); \
        return fmi3Error; }

#define REFUSE(fname, why) { \
    Instance *x = (Instance *)instance; \
    if (x) logmsg(x, fmi3Error, "error", "%s: %s", fname, why); \
    return fmi3Error; }

static char *field(Instance *x, const Var *v) { return (char *)&x->d + v->offset; }

static size_t elements(Instance *x, const Var *v) {
    if (v->type == T_STRING || v->type == T_BINARY || v->dim < 0) return v->fixed;
    return v->fixed * (size_t)*(uint64_t *)((char *)&x->d + v->dim);
}

/* the variable of value reference vr and type t (Int64 includes Enumeration), or NULL (logged) */
static const Var *lookup(Instance *x, fmi3ValueReference vr, VarType t, const char *fname) {
    size_t n;
    const Var *vars = model_vars(&n);
    for (size_t k = 0; k < n; k++) {
        if (vars[k].vr != vr) continue;
        if (vars[k].type == t || (t == T_INT64 && vars[k].type == T_ENUM)) return &vars[k];
        logmsg(x, fmi3Error, "error", "%s: value reference %u is a %s", fname, vr, TYPE_NAMES[vars[k].type]);
        return NULL;
    }
    logmsg(x, fmi3Error, "error", "%s: illegal value reference %u", fname, vr);
    return NULL;
}

/* every array within its capacity (after the structural parameters were set) */
static bool dimensions_ok(Instance *x, const char *fname) {
    size_t n;
    const Var *vars = model_vars(&n);
    for (size_t k = 0; k < n; k++) {
        if (elements(x, &vars[k]) > vars[k].capacity) {
            logmsg(x, fmi3Error, "error", "%s: value reference %u has %zu elements, at most %zu", fname,
                   vars[k].vr, elements(x, &vars[k]), vars[k].capacity);
            return false;
        }
    }
    return true;
}

static bool settable(Instance *x, const Var *v, const char *fname) {
    int mask = v->kind == K_INPUT ? (M_INST | M_INIT | M_EVENT | M_STEP)
             : v->kind == K_PARAMETER ? (M_INST | M_INIT)
             : v->kind == K_STRUCTURAL ? (M_INST | M_CONF) : 0;
    if ((1 << x->d.state) & mask) return true;
    logmsg(x, fmi3Error, "error", "%s: value reference %u cannot be set in state %s", fname, v->vr,
           STATE_NAMES[x->d.state]);
    return false;
}

#define M_GET (M_CONF | M_INIT | M_EVENT | M_STEP | M_TERM | M_ERR)

#define GETTER(Name, ctype, TCODE) \
fmi3Status fmi3Get##Name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                         ctype values[], size_t nValues) { \
    ALLOW(M_GET, "fmi3Get" #Name); \
    size_t pos = 0; \
    if (x->d.state != ST_CONFIG) model_calculate(x); \
    for (size_t k = 0; k < nvr; k++) { \
        const Var *v = lookup(x, vr[k], TCODE, "fmi3Get" #Name); \
        if (!v) return fmi3Error; \
        size_t n = elements(x, v); \
        if (pos + n > nValues) break; \
        memcpy(values + pos, field(x, v), n * sizeof(ctype)); \
        pos += n; \
    } \
    if (pos != nValues) { \
        logmsg(x, fmi3Error, "error", "fmi3Get" #Name ": nValues %zu does not match the variables", nValues); \
        return fmi3Error; } \
    return fmi3OK; }

#define SETTER(Name, ctype, TCODE) \
fmi3Status fmi3Set##Name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                         const ctype values[], size_t nValues) { \
    ALLOW(M_INST | M_CONF | M_INIT | M_EVENT | M_STEP, "fmi3Set" #Name); \
    size_t pos = 0; \
    for (size_t k = 0; k < nvr; k++) { \
        const Var *v = lookup(x, vr[k], TCODE, "fmi3Set" #Name); \
        if (!v || !settable(x, v, "fmi3Set" #Name)) return fmi3Error; \
        size_t n = elements(x, v); \
        if (pos + n > nValues) break; \
        memcpy(field(x, v), values + pos, n * sizeof(ctype)); \
        pos += n; \
    } \
    if (pos != nValues) { \
        logmsg(x, fmi3Error, "error", "fmi3Set" #Name ": nValues %zu does not match the variables", nValues); \
        return fmi3Error; } \
    return fmi3OK; }

#define GETSET(Name, ctype, TCODE) GETTER(Name, ctype, TCODE) SETTER(Name, ctype, TCODE)
GETSET(Float32, fmi3Float32, T_FLOAT32)
GETSET(Float64, fmi3Float64, T_FLOAT64)
GETSET(Int8, fmi3Int8, T_INT8)
GETSET(UInt8, fmi3UInt8, T_UINT8)
GETSET(Int16, fmi3Int16, T_INT16)
GETSET(UInt16, fmi3UInt16, T_UINT16)
GETSET(Int32, fmi3Int32, T_INT32)
GETSET(UInt32, fmi3UInt32, T_UINT32)
GETSET(Int64, fmi3Int64, T_INT64)
GETSET(UInt64, fmi3UInt64, T_UINT64)
GETSET(Boolean, fmi3Boolean, T_BOOLEAN)

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         fmi3String values[], size_t nValues) {
    ALLOW(M_GET, "fmi3GetString");
    if (nValues != nvr) { logmsg(x, fmi3Error, "error", "fmi3GetString: Strings are scalars"); return fmi3Error; }
    model_calculate(x);
    for (size_t k = 0; k < nvr; k++) {
        const Var *v = lookup(x, vr[k], T_STRING, "fmi3GetString");
        if (!v) return fmi3Error;
        values[k] = field(x, v);
    }
    return fmi3OK;
}
fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String values[], size_t nValues) {
    ALLOW(M_INST | M_INIT | M_EVENT | M_STEP, "fmi3SetString");
    if (nValues != nvr) { logmsg(x, fmi3Error, "error", "fmi3SetString: Strings are scalars"); return fmi3Error; }
    for (size_t k = 0; k < nvr; k++) {
        const Var *v = lookup(x, vr[k], T_STRING, "fmi3SetString");
        if (!v || !settable(x, v, "fmi3SetString")) return fmi3Error;
        if (!values[k] || strlen(values[k]) >= v->capacity) {
            logmsg(x, fmi3Error, "error", "fmi3SetString: value reference %u takes at most %zu characters",
                   vr[k], v->capacity - 1);
            return fmi3Error;
        }
        strcpy(field(x, v), values[k]);
    }
    return fmi3OK;
}
fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    ALLOW(M_GET, "fmi3GetBinary");
    if (nValues != nvr) { logmsg(x, fmi3Error, "error", "fmi3GetBinary: Binaries are scalars"); return fmi3Error; }
    model_calculate(x);
    for (size_t k = 0; k < nvr; k++) {
        const Var *v = lookup(x, vr[k], T_BINARY, "fmi3GetBinary");
        if (!v) return fmi3Error;
        values[k] = (const fmi3Byte *)field(x, v);
        valueSizes[k] = *(size_t *)((char *)&x->d + v->dim);
    }
    return fmi3OK;
}
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    ALLOW(M_INST | M_INIT | M_EVENT | M_STEP, "fmi3SetBinary");
    if (nValues != nvr) { logmsg(x, fmi3Error, "error", "fmi3SetBinary: Binaries are scalars"); return fmi3Error; }
    for (size_t k = 0; k < nvr; k++) {
        const Var *v = lookup(x, vr[k], T_BINARY, "fmi3SetBinary");
        if (!v || !settable(x, v, "fmi3SetBinary")) return fmi3Error;
        if (valueSizes[k] > v->capacity) {
            logmsg(x, fmi3Error, "error", "fmi3SetBinary: value reference %u takes at most %zu bytes",
                   vr[k], v->capacity);
            return fmi3Error;
        }
        memcpy(field(x, v), values[k], valueSizes[k]);
        *(size_t *)((char *)&x->d + v->dim) = valueSizes[k];
    }
    return fmi3OK;
}

/* ---- inquire version, logging, creation and destruction ---------------------------------- */
const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean on, size_t n, const fmi3String cat[]) {
    (void)on; (void)n; (void)cat;
    ALLOW(M_ANY, "fmi3SetDebugLogging");
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String token, fmi3String resourcePath,
                                         fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference required[],
                                         size_t nRequired, fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath; (void)visible; (void)loggingOn; (void)earlyReturnAllowed; (void)required;
    (void)intermediateUpdate;
    if (!token || strcmp(token, MODEL_TOKEN) != 0 || nRequired > 0) {
        if (logMessage)
            logMessage(env, fmi3Error, "error", nRequired > 0 ? "there are no intermediate variables"
                                                              : "wrong instantiationToken");
        return NULL;
    }
    Instance *x = (Instance *)calloc(1, sizeof(Instance));
    if (!x) return NULL;
    x->env = env;
    x->log = logMessage;
    x->event_mode_used = eventModeUsed;
    snprintf(x->name, sizeof x->name, "%s", instanceName ? instanceName : "");
    x->d.state = ST_INSTANTIATED;
    model_defaults(&x->d.m);
    return x;
}
fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String token, fmi3String resourcePath,
                                          fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)token; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage) logMessage(env, fmi3Error, "error", "this FMU has only a Co-Simulation interface");
    return NULL;
}
fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String token, fmi3String resourcePath,
                                               fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)token; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage) logMessage(env, fmi3Error, "error", "this FMU has only a Co-Simulation interface");
    return NULL;
}
void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

/* ---- configuration, initialization, events, termination ---------------------------------- */
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    ALLOW(M_INST, "fmi3EnterConfigurationMode");
    x->d.state = ST_CONFIG;
    return fmi3OK;
}
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    ALLOW(M_CONF, "fmi3ExitConfigurationMode");
    if (!dimensions_ok(x, "fmi3ExitConfigurationMode")) return fmi3Error;
    x->d.state = ST_INSTANTIATED;
    return fmi3OK;
}
fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tolDefined, fmi3Float64 tol,
                                       fmi3Float64 startTime, fmi3Boolean stopDefined, fmi3Float64 stopTime) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stopTime;
    ALLOW(M_INST, "fmi3EnterInitializationMode");
    if (!dimensions_ok(x, "fmi3EnterInitializationMode")) return fmi3Error;
    x->d.time = startTime;
    x->d.state = ST_INIT;
    return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    ALLOW(M_INIT, "fmi3ExitInitializationMode");
    model_calculate(x);
    x->d.state = x->event_mode_used ? ST_EVENT : ST_STEP;
    return fmi3OK;
}
fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    ALLOW(M_STEP, "fmi3EnterEventMode");
    if (!x->event_mode_used) {
        logmsg(x, fmi3Error, "error", "fmi3EnterEventMode: the FMU was instantiated with eventModeUsed = false");
        return fmi3Error;
    }
    x->d.state = ST_EVENT;
    return fmi3OK;
}
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *needUpdate, fmi3Boolean *terminate,
                                    fmi3Boolean *nominalsChanged, fmi3Boolean *valuesChanged,
                                    fmi3Boolean *nextDefined, fmi3Float64 *nextTime) {
    ALLOW(M_EVENT, "fmi3UpdateDiscreteStates");
    if (x->d.event_pending) {
        model_event(x);
        x->d.event_pending = false;
    }
    model_calculate(x);
    *needUpdate = *terminate = *nominalsChanged = *valuesChanged = *nextDefined = fmi3False;
    *nextTime = 0.0;
    return fmi3OK;
}
fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    ALLOW(M_EVENT, "fmi3EnterStepMode");
    x->d.state = ST_STEP;
    return fmi3OK;
}
fmi3Status fmi3Terminate(fmi3Instance instance) {
    ALLOW(M_EVENT | M_STEP | M_ERR, "fmi3Terminate");
    x->d.state = ST_TERMINATED;
    return fmi3OK;
}
fmi3Status fmi3Reset(fmi3Instance instance) {
    ALLOW(M_ANY, "fmi3Reset");
    memset(&x->d, 0, sizeof x->d);
    x->d.state = ST_INSTANTIATED;
    model_defaults(&x->d.m);
    return fmi3OK;
}

/* ---- co-simulation ----------------------------------------------------------------------- */
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetPrior;
    ALLOW(M_STEP, "fmi3DoStep");
    if (x->d.event_pending) {
        logmsg(x, fmi3Error, "error", "fmi3DoStep: the event asked for at t=%.17g was not handled", x->d.time);
        return fmi3Error;
    }
    bool event = false;
    model_step(x, t, h, &event);
    x->d.time = t + h;
    if (event) {
        if (x->event_mode_used) x->d.event_pending = true;
        else model_event(x);
    }
    model_calculate(x);
    *eventHandlingNeeded = x->event_mode_used && event;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = x->d.time;
    return fmi3OK;
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    (void)vr; (void)nvr; (void)orders; (void)values; (void)nValues;
    REFUSE("fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

/* ---- FMU state: a copy of the data block (the mode of the state machine included) -------- */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *s) {
    ALLOW(M_INIT | M_EVENT | M_STEP | M_TERM | M_ERR, "fmi3GetFMUState");
    if (!*s) { *s = malloc(sizeof(Data)); if (!*s) return fmi3Error; }
    memcpy(*s, &x->d, sizeof(Data));
    return fmi3OK;
}
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState s) {
    ALLOW(M_INIT | M_EVENT | M_STEP | M_TERM | M_ERR, "fmi3SetFMUState");
    if (!s) { logmsg(x, fmi3Error, "error", "fmi3SetFMUState: no state"); return fmi3Error; }
    memcpy(&x->d, s, sizeof(Data));
    return fmi3OK;
}
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *s) { (void)instance; free(*s); *s = NULL; return fmi3OK; }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState s, size_t *size) {
    (void)instance; (void)s; *size = sizeof(Data); return fmi3OK;
}
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState s, fmi3Byte buf[], size_t size) {
    (void)instance;
    if (size < sizeof(Data)) return fmi3Error;
    memcpy(buf, s, sizeof(Data));
    return fmi3OK;
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte buf[], size_t size, fmi3FMUState *s) {
    (void)instance;
    if (size != sizeof(Data)) return fmi3Error;
    if (!*s) { *s = malloc(sizeof(Data)); if (!*s) return fmi3Error; }
    memcpy(*s, buf, sizeof(Data));
    return fmi3OK;
}

/* ---- not provided: dependencies, partial derivatives, clocks, ME, SE --------------------- */
#include "cfmu3_not_provided.h"    /* dependencies, partial derivatives, clocks */
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { REFUSE("fmi3EvaluateDiscreteStates", "no clocks"); }
#define NO_ME(fname) REFUSE(fname, "no Model Exchange interface")
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { NO_ME("fmi3EnterContinuousTimeMode"); }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetPrior, fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminate) {
    (void)noSetPrior; (void)enterEventMode; (void)terminate; NO_ME("fmi3CompletedIntegratorStep");
}
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 t) { (void)t; NO_ME("fmi3SetTime"); }
fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 v[], size_t n) {
    (void)v; (void)n; NO_ME("fmi3SetContinuousStates");
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 v[], size_t n) {
    (void)v; (void)n; NO_ME("fmi3GetContinuousStateDerivatives");
}
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 v[], size_t n) {
    (void)v; (void)n; NO_ME("fmi3GetEventIndicators");
}
fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 v[], size_t n) {
    (void)v; (void)n; NO_ME("fmi3GetContinuousStates");
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 v[], size_t n) {
    (void)v; (void)n; NO_ME("fmi3GetNominalsOfContinuousStates");
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) {
    (void)n; NO_ME("fmi3GetNumberOfEventIndicators");
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) {
    (void)n; NO_ME("fmi3GetNumberOfContinuousStates");
}

/* helpers of the model tables (offsets into Data): the independent variable time (value reference
 * 0), a scalar, an array sized by a structural
 * parameter (fixed x dim, capacity cap), a String, a Binary (data and the size_t of its length) */
#define TIME_VAR {0, T_FLOAT64, K_OUTPUT, offsetof(Data, time), 1, -1, 1}
#define SCALAR(vr, type, kind, f) {vr, type, kind, offsetof(Data, m.f), 1, -1, 1}
#define SIZED(vr, type, kind, f, fixed, dimf, cap) {vr, type, kind, offsetof(Data, m.f), fixed, offsetof(Data, m.dimf), cap}
#define STRING(vr, kind, f) {vr, T_STRING, kind, offsetof(Data, m.f), 1, -1, sizeof(((Model *)0)->f)}
#define BINARY(vr, kind, f, sizef) {vr, T_BINARY, kind, offsetof(Data, m.f), 1, offsetof(Data, m.sizef), sizeof(((Model *)0)->f)}
