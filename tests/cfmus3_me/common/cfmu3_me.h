/*
 * cfmu3_me.h -- FMI 3.0 Model Exchange scaffolding of the hand-written C test FMUs of
 * tests/cfmus3_me/ (the FMI 3.0 Co-Simulation ones use tests/cfmus3/common/cfmu3.h, the FMI 2.0
 * Model Exchange ones tests/cfmus_me/common/cfmu_me.h).
 *
 * A model file defines, before including this header,
 *   MODEL_TOKEN            the instantiationToken of its modelDescription.xml
 *   typedef ... Model;     a struct with one field per variable (double, int32_t, bool)
 *   NX, NZ                 number of continuous states (at least 1) and of event indicators
 *   X_VRS, DX_VRS          initializers {...} of the Float64 value references of the states and of
 *                          their derivatives (same order, the order of <ContinuousStateDerivative>)
 *   X_NOMINALS             initializer {...} of the states' nominal values
 *   Z_VRS                  initializer {...} of the Float64 value references of the event
 *                          indicators (the order of <EventIndicator>; {} if NZ is 0)
 * and, after including it, the table of its variables and the model hooks
 *   static const Var *model_vars(size_t *n);    the variables (see Var below), TIME_VAR first
 *   static void model_defaults(Model *m);       start values of all variables
 *   static void model_initial(Instance *x);     calculated initial values (in initialization mode)
 *   static void model_evaluate(Instance *x);    derivatives, outputs and event indicators from
 *                                               time, states and parameters
 *   static int  model_event(Instance *x);       discrete update at an event at x->d.time (also the
 *                                               initial one); may set x->d.next_time (time event,
 *                                               x->d.next_defined) and x->d.terminate; returns 1 if
 *                                               it changed a continuous state, else 0
 *
 * All variables are scalars. The FMU has no Co-Simulation or Scheduled Execution interface, no
 * structural parameters, no clocks, no String or Binary variables and no partial derivatives;
 * those functions return fmi3Error with a message. The FMI 3.0 Model Exchange state machine is
 * enforced: a call where the standard does not allow it returns fmi3Error with a log message
 * naming the function and the state.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <stdarg.h>
#include <stddef.h>
#include <math.h>
#include "fmi3Functions.h"

enum { ST_INSTANTIATED, ST_INIT, ST_EVENT, ST_CONT, ST_TERMINATED, ST_ERROR };
static const char *const STATE_NAMES[] = {"instantiated", "initializationMode", "eventMode",
                                          "continuousTimeMode", "terminated", "error"};
#define M_INST (1 << ST_INSTANTIATED)
#define M_INIT (1 << ST_INIT)
#define M_EVENT (1 << ST_EVENT)
#define M_CONT (1 << ST_CONT)
#define M_TERM (1 << ST_TERMINATED)
#define M_ERR (1 << ST_ERROR)
#define M_ANY (M_INST | M_INIT | M_EVENT | M_CONT | M_TERM | M_ERR)

typedef enum { T_FLOAT32, T_FLOAT64, T_INT8, T_UINT8, T_INT16, T_UINT16, T_INT32, T_UINT32, T_INT64,
               T_UINT64, T_BOOLEAN } VarType;
static const char *const TYPE_NAMES[] = {"Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32",
                                         "UInt32", "Int64", "UInt64", "Boolean"};
/* what may be set when: an input (not in continuous-time mode if discrete), a fixed parameter, a
 * continuous state (initial = "exact"; also by fmi3SetFloat64 in continuous-time mode, as FMI
 * 3.0.2 allows), a discrete variable with initial = "exact", a calculated variable (never) */
typedef enum { K_INPUT, K_PARAMETER, K_STATE, K_EXACT, K_CALCULATED } VarKind;

/* one scalar variable at byte ``offset`` of Data */
typedef struct {
    fmi3ValueReference vr;
    VarType type;
    VarKind kind;
    size_t offset;
} Var;

typedef struct {
    Model m;
    double time;
    double next_time;     /* the next time event [s], if next_defined */
    int next_defined;
    int terminate;        /* the model asks to terminate the simulation */
    int state;
} Data;

typedef struct {
    Data d;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    char name[256];
} Instance;

static const fmi3ValueReference X_VR[NX] = X_VRS;
static const fmi3ValueReference DX_VR[NX] = DX_VRS;
static const double X_NOMINAL[NX] = X_NOMINALS;
static const fmi3ValueReference Z_VR[NZ > 0 ? NZ : 1] = Z_VRS;

static const Var *model_vars(size_t *n);
static void model_defaults(Model *m);
static void model_initial(Instance *x);
static void model_evaluate(Instance *x);
static int model_event(Instance *x);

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

/* the variable of value reference vr (NULL if there is none) */
static const Var *find(fmi3ValueReference vr) {
    size_t n;
    const Var *vars = model_vars(&n);
    for (size_t k = 0; k < n; k++)
        if (vars[k].vr == vr) return &vars[k];
    return NULL;
}

/* the variable of value reference vr and type t, or NULL (logged) */
static const Var *lookup(Instance *x, fmi3ValueReference vr, VarType t, const char *fname) {
    const Var *v = find(vr);
    if (v && v->type == t) return v;
    if (v) logmsg(x, fmi3Error, "error", "%s: value reference %u is a %s", fname, vr, TYPE_NAMES[v->type]);
    else logmsg(x, fmi3Error, "error", "%s: illegal value reference %u", fname, vr);
    return NULL;
}

/* the Float64 of value reference vr (checked on instantiation: X_VRS, DX_VRS and Z_VRS exist) */
static double *real(Instance *x, fmi3ValueReference vr) { return (double *)field(x, find(vr)); }

static void refresh(Instance *x) {
    if (x->d.state == ST_INSTANTIATED || x->d.state == ST_INIT) model_initial(x);
    model_evaluate(x);
}

static bool settable(Instance *x, const Var *v, const char *fname) {
    int mask = v->kind == K_INPUT ? (M_INST | M_INIT | M_EVENT | (v->type == T_FLOAT64 ? M_CONT : 0))
             : v->kind == K_PARAMETER || v->kind == K_EXACT ? (M_INST | M_INIT)
             : v->kind == K_STATE ? (M_INST | M_INIT | M_CONT) : 0;
    if ((1 << x->d.state) & mask) return true;
    logmsg(x, fmi3Error, "error", "%s: value reference %u cannot be set in state %s", fname, v->vr,
           STATE_NAMES[x->d.state]);
    return false;
}

#define M_GET (M_INIT | M_EVENT | M_CONT | M_TERM | M_ERR)

#define GETTER(Name, ctype, TCODE) \
fmi3Status fmi3Get##Name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                         ctype values[], size_t nValues) { \
    ALLOW(M_GET, "fmi3Get" #Name); \
    if (nValues != nvr) { \
        logmsg(x, fmi3Error, "error", "fmi3Get" #Name ": nValues %zu, all variables are scalars (%zu)", nValues, nvr); \
        return fmi3Error; } \
    if (nvr > 0) refresh(x); \
    for (size_t k = 0; k < nvr; k++) { \
        const Var *v = lookup(x, vr[k], TCODE, "fmi3Get" #Name); \
        if (!v) return fmi3Error; \
        memcpy(values + k, field(x, v), sizeof(ctype)); \
    } \
    return fmi3OK; }

#define SETTER(Name, ctype, TCODE) \
fmi3Status fmi3Set##Name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                         const ctype values[], size_t nValues) { \
    ALLOW(M_INST | M_INIT | M_EVENT | M_CONT, "fmi3Set" #Name); \
    if (nValues != nvr) { \
        logmsg(x, fmi3Error, "error", "fmi3Set" #Name ": nValues %zu, all variables are scalars (%zu)", nValues, nvr); \
        return fmi3Error; } \
    for (size_t k = 0; k < nvr; k++) { \
        const Var *v = lookup(x, vr[k], TCODE, "fmi3Set" #Name); \
        if (!v || !settable(x, v, "fmi3Set" #Name)) return fmi3Error; \
        memcpy(field(x, v), values + k, sizeof(ctype)); \
    } \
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

/* no String or Binary variables: a call with value references is refused */
#define NONE_OF(kind, fname) { \
    ALLOW(M_ANY, fname); \
    if (nvr == 0) return fmi3OK; \
    logmsg(x, fmi3Error, "error", "%s: no %s variables", fname, kind); \
    return fmi3Error; }
fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         fmi3String values[], size_t nValues) {
    (void)vr; (void)values; (void)nValues; NONE_OF("String", "fmi3GetString");
}
fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String values[], size_t nValues) {
    (void)vr; (void)values; (void)nValues; NONE_OF("String", "fmi3SetString");
}
fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)vr; (void)valueSizes; (void)values; (void)nValues; NONE_OF("Binary", "fmi3GetBinary");
}
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)vr; (void)valueSizes; (void)values; (void)nValues; NONE_OF("Binary", "fmi3SetBinary");
}

/* ---- inquire version, logging, creation and destruction ---------------------------------- */
const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean on, size_t n, const fmi3String cat[]) {
    (void)on; (void)n; (void)cat;
    ALLOW(M_ANY, "fmi3SetDebugLogging");
    return fmi3OK;
}

/* the value references of X_VRS, DX_VRS and Z_VRS are Float64 variables (else a message) */
static const char *check_tables(void) {
    for (size_t k = 0; k < NX; k++) {
        const Var *x = find(X_VR[k]), *dx = find(DX_VR[k]);
        if (!x || x->type != T_FLOAT64 || x->kind != K_STATE) return "a state in X_VRS is no Float64 state";
        if (!dx || dx->type != T_FLOAT64) return "a derivative in DX_VRS is no Float64";
    }
    for (size_t k = 0; k < NZ; k++) {
        const Var *z = find(Z_VR[k]);
        if (!z || z->type != T_FLOAT64) return "an event indicator in Z_VRS is no Float64";
    }
    return NULL;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String token, fmi3String resourcePath,
                                          fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage) {
    (void)resourcePath; (void)visible; (void)loggingOn;
    const char *why = (!token || strcmp(token, MODEL_TOKEN) != 0) ? "wrong instantiationToken" : check_tables();
    if (why) {
        if (logMessage) logMessage(env, fmi3Error, "error", why);
        return NULL;
    }
    Instance *x = (Instance *)calloc(1, sizeof(Instance));
    if (!x) return NULL;
    x->env = env;
    x->log = logMessage;
    snprintf(x->name, sizeof x->name, "%s", instanceName ? instanceName : "");
    x->d.state = ST_INSTANTIATED;
    model_defaults(&x->d.m);
    return x;
}
fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String token, fmi3String resourcePath,
                                         fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference required[],
                                         size_t nRequired, fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)instanceName; (void)token; (void)resourcePath; (void)visible; (void)loggingOn; (void)eventModeUsed;
    (void)earlyReturnAllowed; (void)required; (void)nRequired; (void)intermediateUpdate;
    if (logMessage) logMessage(env, fmi3Error, "error", "this FMU has only a Model Exchange interface");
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
    if (logMessage) logMessage(env, fmi3Error, "error", "this FMU has only a Model Exchange interface");
    return NULL;
}
void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

/* ---- initialization, events, termination ------------------------------------------------- */
fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tolDefined, fmi3Float64 tol,
                                       fmi3Float64 startTime, fmi3Boolean stopDefined, fmi3Float64 stopTime) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stopTime;
    ALLOW(M_INST, "fmi3EnterInitializationMode");
    x->d.time = startTime;
    x->d.state = ST_INIT;
    return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    ALLOW(M_INIT, "fmi3ExitInitializationMode");
    refresh(x);
    x->d.state = ST_EVENT;
    return fmi3OK;
}
fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    ALLOW(M_CONT, "fmi3EnterEventMode");
    x->d.state = ST_EVENT;
    return fmi3OK;
}
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *needUpdate, fmi3Boolean *terminate,
                                    fmi3Boolean *nominalsChanged, fmi3Boolean *valuesChanged,
                                    fmi3Boolean *nextDefined, fmi3Float64 *nextTime) {
    ALLOW(M_EVENT, "fmi3UpdateDiscreteStates");
    model_evaluate(x);
    int changed = model_event(x);
    model_evaluate(x);
    *needUpdate = fmi3False;
    *terminate = x->d.terminate ? fmi3True : fmi3False;
    *nominalsChanged = fmi3False;
    *valuesChanged = changed ? fmi3True : fmi3False;
    *nextDefined = x->d.next_defined ? fmi3True : fmi3False;
    *nextTime = x->d.next_defined ? x->d.next_time : 0.0;
    return fmi3OK;
}
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    ALLOW(M_EVENT, "fmi3EnterContinuousTimeMode");
    x->d.state = ST_CONT;
    return fmi3OK;
}
fmi3Status fmi3Terminate(fmi3Instance instance) {
    ALLOW(M_EVENT | M_CONT | M_ERR, "fmi3Terminate");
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

/* ---- model exchange ---------------------------------------------------------------------- */
#define M_EVAL (M_INIT | M_EVENT | M_CONT | M_TERM | M_ERR)
#define CHECK_N(n, expected, fname, what) \
    if ((n) != (expected)) { \
        logmsg(x, fmi3Error, "error", "%s: %zu %s, expected %d", fname, (size_t)(n), what, (expected)); \
        return fmi3Error; }

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetPrior, fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminate) {
    (void)noSetPrior;
    ALLOW(M_CONT, "fmi3CompletedIntegratorStep");
    *enterEventMode = fmi3False;
    *terminate = x->d.terminate ? fmi3True : fmi3False;
    return fmi3OK;
}
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 t) {
    ALLOW(M_EVENT | M_CONT, "fmi3SetTime");
    x->d.time = t;
    return fmi3OK;
}
fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 v[], size_t n) {
    ALLOW(M_CONT, "fmi3SetContinuousStates");
    CHECK_N(n, NX, "fmi3SetContinuousStates", "states");
    for (size_t k = 0; k < n; k++) *real(x, X_VR[k]) = v[k];
    return fmi3OK;
}
fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 v[], size_t n) {
    ALLOW(M_EVAL, "fmi3GetContinuousStates");
    CHECK_N(n, NX, "fmi3GetContinuousStates", "states");
    for (size_t k = 0; k < n; k++) v[k] = *real(x, X_VR[k]);
    return fmi3OK;
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 v[], size_t n) {
    ALLOW(M_EVAL, "fmi3GetContinuousStateDerivatives");
    CHECK_N(n, NX, "fmi3GetContinuousStateDerivatives", "states");
    refresh(x);
    for (size_t k = 0; k < n; k++) v[k] = *real(x, DX_VR[k]);
    return fmi3OK;
}
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 v[], size_t n) {
    ALLOW(M_EVAL, "fmi3GetEventIndicators");
    CHECK_N(n, NZ, "fmi3GetEventIndicators", "event indicators");
    refresh(x);
    for (size_t k = 0; k < n; k++) v[k] = *real(x, Z_VR[k]);
    return fmi3OK;
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 v[], size_t n) {
    ALLOW(M_EVAL, "fmi3GetNominalsOfContinuousStates");
    CHECK_N(n, NX, "fmi3GetNominalsOfContinuousStates", "states");
    for (size_t k = 0; k < n; k++) v[k] = X_NOMINAL[k];
    return fmi3OK;
}
/* the numbers never change (no structural parameters): any state after instantiation */
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) {
    ALLOW(M_ANY, "fmi3GetNumberOfEventIndicators");
    *n = NZ;
    return fmi3OK;
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) {
    ALLOW(M_ANY, "fmi3GetNumberOfContinuousStates");
    *n = NX;
    return fmi3OK;
}

/* ---- FMU state: a copy of the data block (the mode of the state machine included) -------- */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *s) {
    ALLOW(M_INIT | M_EVENT | M_CONT | M_TERM | M_ERR, "fmi3GetFMUState");
    if (!*s) { *s = malloc(sizeof(Data)); if (!*s) return fmi3Error; }
    memcpy(*s, &x->d, sizeof(Data));
    return fmi3OK;
}
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState s) {
    ALLOW(M_INIT | M_EVENT | M_CONT | M_TERM | M_ERR, "fmi3SetFMUState");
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

/* ---- not provided: configuration, dependencies, partial derivatives, clocks, CS, SE ------ */
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    REFUSE("fmi3EnterConfigurationMode", "there are no structural parameters");
}
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    REFUSE("fmi3ExitConfigurationMode", "there are no structural parameters");
}
#include "../../cfmus3/common/cfmu3_not_provided.h"    /* dependencies, partial derivatives, clocks */
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    REFUSE("fmi3EvaluateDiscreteStates", "providesEvaluateDiscreteStates is false");
}
#define NO_CS(fname) REFUSE(fname, "no Co-Simulation interface")
fmi3Status fmi3EnterStepMode(fmi3Instance instance) { NO_CS("fmi3EnterStepMode"); }
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)t; (void)h; (void)noSetPrior; (void)eventHandlingNeeded; (void)terminateSimulation;
    (void)earlyReturn; (void)lastSuccessfulTime; NO_CS("fmi3DoStep");
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    (void)vr; (void)nvr; (void)orders; (void)values; (void)nValues; NO_CS("fmi3GetOutputDerivatives");
}

/* helpers of the model tables (offsets into Data): the independent variable time (value reference
 * 0) and a scalar */
#define TIME_VAR {0, T_FLOAT64, K_CALCULATED, offsetof(Data, time)}
#define SCALAR(vr, type, kind, f) {vr, type, kind, offsetof(Data, m.f)}
