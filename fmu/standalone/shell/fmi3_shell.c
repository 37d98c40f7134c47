/*
 * fmi3_shell.c -- the FMI 3.0 functions (Co-Simulation and Model Exchange) of a standalone FMU,
 * over shell_core.c (the semantics of fmu/component_slave.py and fmu/model_exchange.py) and the
 * generated component. No Python, no resources read: the variables come from SH_TABLE.
 *
 * The FMI 3.0 state machine (Instantiated, Initialization Mode, Step Mode for Co-Simulation,
 * Event Mode and Continuous-Time Mode for Model Exchange, Terminated, error, fatal): a call not
 * allowed in the instance's state, or an fmi3SetFloat64 of a variable that cannot be set there,
 * returns fmi3Error with a logged message naming it. Float64 variables only; every other variable
 * type, clocks, Scheduled Execution, event mode in Co-Simulation and derivatives are refused with
 * a message (they are not in the modelDescription). Logging: a message with status >= fmi3Error
 * always reaches the host, the others when it enabled debug logging for their category.
 * The FMU state is the shell's block of plain data (shell_core.h) with the instance's FMI state;
 * serialized: 12 bytes (magic "FMS3", state, terminated; little-endian int32), then that block.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmi3_states.h"
#include "shell_core.h"

#define EXPORT FMI3_Export
#define STATE_MAGIC 0x33534d46u    /* "FMS3" */


typedef struct {
    sh_model *m;
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
    log_categories log;            /* the host's debug logging */
    int state, terminated, me;
    char name[256];
} Instance;

/* the FMU states of this shell (shell_core.h) */
static const sh_state_kind STATES = {STATE_MAGIC, "FMUState", ST_ANY_BUT_FATAL};


static void shell_logger(void *env, int status, const char *category, const char *message) {
    Instance *c = (Instance *)env;
    if (c->logger && (status >= fmi3Error || log_category_enabled(&c->log, category)))
        c->logger(c->env, (fmi3Status)status, category, message);
}

static fmi3Status refuse(Instance *c, const char *call, const char *why) {
    char message[1024];
    snprintf(message, sizeof message, "%s: %s refused: %s", c->name, call, why);
    if (c->logger) c->logger(c->env, fmi3Error, "logStatusError", message);
    return fmi3Error;
}

static int allowed(Instance *c, const char *call, int states) {
    char why[512];
    const char *no = call_refusal(c->state, c->me, states, why, sizeof why);
    if (no) refuse(c, call, no);
    return !no;
}

/* the instance's state after a call: next (0: kept) when it succeeded */
static fmi3Status after(Instance *c, int status, int next) {
    c->state = state_after_call(c->state, status, next);
    return (fmi3Status)status;
}

/* a value call: a refused value leaves the state as it was */
static fmi3Status value_status(Instance *c, int status) {
    if (status == fmi3Fatal) c->state = ST_FATAL;
    return (fmi3Status)status;
}

static int values_ok(Instance *c, const char *call, int set, const fmi3ValueReference vr[], size_t nvr,
                     size_t nValues) {
    if (!allowed(c, call, set ? (ST_INSTANTIATED | ST_INIT | ST_STEP | ST_EVENT | ST_CONTINUOUS) : ST_READABLE))
        return 0;
    char why[512];
    if (nValues != nvr) {
        snprintf(why, sizeof why, "%zu values for %zu value references (this FMU has scalar variables only)", nValues,
                 nvr);
        refuse(c, call, why);
        return 0;
    }
    if (nvr && !vr) {
        refuse(c, call, "the value references are NULL");
        return 0;
    }
    for (size_t i = 0; i < nvr; i++) {
        const sh_variable *v = sh_variable_of(c->m, vr[i]);
        if (!v) {
            snprintf(why, sizeof why, "no Float64 variable has value reference %u", vr[i]);
            refuse(c, call, why);
            return 0;
        }
        if (!set) continue;
        int parameter = !strcmp(v->causality, "parameter"), input = !strcmp(v->causality, "input");
        int tunable = !strcmp(v->variability, "tunable");
        if (!parameter && !input)
            snprintf(why, sizeof why, "'%s' is not a parameter or an input: it cannot be set", v->name);
        else if (parameter && !tunable && (c->state & (ST_STEP | ST_EVENT | ST_CONTINUOUS)))
            snprintf(why, sizeof why, "'%s' is a fixed parameter: it cannot be set in %s", v->name,
                     state_name(c->state));
        else if (parameter && tunable && c->state == ST_CONTINUOUS)
            snprintf(why, sizeof why, "'%s' is a tunable parameter: it cannot be set in Continuous-Time Mode",
                     v->name);
        else
            continue;
        refuse(c, call, why);
        return 0;
    }
    return 1;
}

/* ------------------------------------------------------------------ life cycle */
EXPORT const char *fmi3GetVersion(void) { return fmi3Version; }

static fmi3Instance instantiate(const char *call, int me, fmi3String instanceName, fmi3String token,
                                fmi3Boolean loggingOn, fmi3InstanceEnvironment env, fmi3LogMessageCallback logger) {
    char why[1024] = "";
    if (me ? !SH_TABLE.model_exchange : !SH_TABLE.co_simulation)
        snprintf(why, sizeof why, "this FMU has no %s interface", me ? "Model Exchange" : "Co-Simulation");
    else if (token && strcmp(token, SH_TABLE.token))
        snprintf(why, sizeof why, "the instantiationToken %s is not this FMU's %s (a modelDescription.xml of another "
                 "build?)", token, SH_TABLE.token);
    Instance *c = why[0] ? NULL : calloc(1, sizeof *c);
    if (!why[0] && !c) snprintf(why, sizeof why, "out of memory");
    if (c) {
        c->logger = logger;
        c->env = env;
        c->log.on = loggingOn ? 1 : 0;
        c->state = ST_INSTANTIATED;
        c->me = me;
        snprintf(c->name, sizeof c->name, "%s", instanceName ? instanceName : "");
        c->m = sh_new(c->name, shell_logger, c, why, sizeof why);
        if (!c->m) {
            free(c);
            c = NULL;
        }
    }
    if (!c && logger) {
        char message[1200];
        snprintf(message, sizeof message, "%s: %s", call, why);
        logger(env, fmi3Error, "logStatusError", message);
    }
    return c;
}

EXPORT fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                                fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                                fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                                const fmi3ValueReference requiredIntermediateVariables[],
                                                size_t nRequiredIntermediateVariables,
                                                fmi3InstanceEnvironment instanceEnvironment,
                                                fmi3LogMessageCallback logMessage,
                                                fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath, (void)visible, (void)earlyReturnAllowed, (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables, (void)intermediateUpdate;
    if (eventModeUsed) {
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError", "fmi3InstantiateCoSimulation: eventModeUsed "
                       "refused: this FMU has no event mode (hasEventMode=\"false\")");
        return NULL;
    }
    return instantiate("fmi3InstantiateCoSimulation", 0, instanceName, instantiationToken, loggingOn,
                       instanceEnvironment, logMessage);
}

EXPORT fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                                 fmi3String resourcePath, fmi3Boolean visible,
                                                 fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                                 fmi3LogMessageCallback logMessage) {
    (void)resourcePath, (void)visible;
    return instantiate("fmi3InstantiateModelExchange", 1, instanceName, instantiationToken, loggingOn,
                       instanceEnvironment, logMessage);
}

EXPORT fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                                      fmi3String resourcePath, fmi3Boolean visible,
                                                      fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                                      fmi3LogMessageCallback logMessage,
                                                      fmi3ClockUpdateCallback clockUpdate,
                                                      fmi3LockPreemptionCallback lockPreemption,
                                                      fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution refused: this FMU has no Scheduled Execution interface");
    return NULL;
}

EXPORT void fmi3FreeInstance(fmi3Instance instance) {
    Instance *c = (Instance *)instance;
    if (!c) return;
    sh_free(c->m);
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
    if (!allowed(c, call, states)) return fmi3Error;

EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                              fmi3Float64 tolerance, fmi3Float64 startTime,
                                              fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)stopTimeDefined, (void)stopTime;
    INSTANCE("fmi3EnterInitializationMode", ST_INSTANTIATED)
    int status = sh_setup_experiment(c->m, "fmi3EnterInitializationMode", toleranceDefined, tolerance, startTime);
    if (status <= fmi3Warning) sh_enter_initialization(c->m);
    return after(c, status, ST_INIT);
}

EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    INSTANCE("fmi3ExitInitializationMode", ST_INIT)
    return after(c, sh_exit_initialization(c->m), c->me ? ST_EVENT : ST_STEP);
}

EXPORT fmi3Status fmi3Terminate(fmi3Instance instance) {
    INSTANCE("fmi3Terminate", ST_STEP | ST_EVENT | ST_CONTINUOUS)
    return after(c, fmi3OK, ST_TERMINATED);
}

EXPORT fmi3Status fmi3Reset(fmi3Instance instance) {
    INSTANCE("fmi3Reset", ST_ANY_BUT_FATAL)
    sh_reset(c->m);
    c->terminated = 0;
    return after(c, fmi3OK, ST_INSTANTIATED);
}

EXPORT fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                 size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    Instance *c = (Instance *)instance;
    if (!c) return fmi3Error;
    if (!values_ok(c, "fmi3GetFloat64", 0, valueReferences, nValueReferences, nValues)) return fmi3Error;
    if (nValues && !values) return refuse(c, "fmi3GetFloat64", "the value array is NULL");
    return value_status(c, sh_get_real(c->m, valueReferences, nValueReferences, values));
}

EXPORT fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                 size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    Instance *c = (Instance *)instance;
    if (!c) return fmi3Error;
    if (!values_ok(c, "fmi3SetFloat64", 1, valueReferences, nValueReferences, nValues)) return fmi3Error;
    if (nValues && !values) return refuse(c, "fmi3SetFloat64", "the value array is NULL");
    return value_status(c, sh_set_real(c->m, "fmi3SetFloat64", valueReferences, nValueReferences, values));
}

EXPORT fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                             fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                             fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                             fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    INSTANCE("fmi3DoStep", ST_STEP)
    int terminated = 0;
    int status = sh_do_step(c->m, currentCommunicationPoint, communicationStepSize, &terminated);
    if (terminated) c->terminated = 1;
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = terminated ? fmi3True : fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = sh_time(c->m);
    return after(c, status, 0);
}

/* ------------------------------------------------------------------ FMU state */
/* the call's result: refused with why (shell_core.h), else fmi3OK */
static fmi3Status done(Instance *c, const char *call, const char *why) {
    return why ? refuse(c, call, why) : fmi3OK;
}

EXPORT fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    INSTANCE("fmi3GetFMUState", ST_ANY_BUT_FATAL)
    char why[256];
    return done(c, "fmi3GetFMUState", sh_saved_get(c->m, &STATES, FMUState, c->state, c->terminated, why, sizeof why));
}

EXPORT fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    INSTANCE("fmi3SetFMUState", ST_ANY_BUT_FATAL)
    char why[256];
    return done(c, "fmi3SetFMUState", sh_saved_set(c->m, &STATES, FMUState, &c->state, &c->terminated, why,
                                                   sizeof why));
}

EXPORT fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    INSTANCE("fmi3FreeFMUState", ST_ANY_BUT_FATAL)
    char why[256];
    return done(c, "fmi3FreeFMUState", sh_saved_free(&STATES, FMUState, why, sizeof why));
}

EXPORT fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    INSTANCE("fmi3SerializedFMUStateSize", ST_ANY_BUT_FATAL)
    return done(c, "fmi3SerializedFMUStateSize", sh_saved_size(c->m, &STATES, FMUState, size));
}

EXPORT fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                        size_t size) {
    INSTANCE("fmi3SerializeFMUState", ST_ANY_BUT_FATAL)
    return done(c, "fmi3SerializeFMUState", sh_saved_serialize(c->m, &STATES, FMUState, serializedState, size));
}

EXPORT fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                          fmi3FMUState *FMUState) {
    INSTANCE("fmi3DeserializeFMUState", ST_ANY_BUT_FATAL)
    return done(c, "fmi3DeserializeFMUState", sh_saved_deserialize(c->m, &STATES, serializedState, size, FMUState));
}

/* ------------------------------------------------------------------ Model Exchange */
static Instance *me_instance(fmi3Instance instance, const char *call) {
    Instance *c = (Instance *)instance;
    if (!c) return NULL;
    if (!c->me) {
        refuse(c, call, "a Model Exchange function, but the instance was made for Co-Simulation");
        return NULL;
    }
    return c;
}

static int me_sizes(Instance *c, const char *call, const void *values, size_t n, size_t expected, const char *what) {
    char why[256];
    return done(c, call, sh_me_sizes(values, n, expected, what, why, sizeof why)) == fmi3OK;
}

#define ME_CALL(call, states)                                  \
    Instance *c = me_instance(instance, call);                 \
    if (!c) return fmi3Error;                                  \
    if (!allowed(c, call, states)) return fmi3Error;

EXPORT fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    ME_CALL("fmi3EnterEventMode", ST_EVENT | ST_CONTINUOUS)
    return after(c, sh_me_enter_event_mode(c->m), ST_EVENT);
}

EXPORT fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                           fmi3Boolean *terminateSimulation,
                                           fmi3Boolean *nominalsOfContinuousStatesChanged,
                                           fmi3Boolean *valuesOfContinuousStatesChanged,
                                           fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime) {
    ME_CALL("fmi3UpdateDiscreteStates", ST_EVENT)
    int terminate = 0, changed = 0;
    int status = sh_me_new_discrete_states(c->m, &terminate, &changed);
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = fmi3False;
    if (terminateSimulation) *terminateSimulation = terminate ? fmi3True : fmi3False;
    if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = fmi3False;
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = changed ? fmi3True : fmi3False;
    if (nextEventTimeDefined) *nextEventTimeDefined = fmi3False;
    if (nextEventTime) *nextEventTime = 0.0;
    return after(c, status, 0);
}

EXPORT fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    ME_CALL("fmi3EnterContinuousTimeMode", ST_EVENT)
    return after(c, fmi3OK, ST_CONTINUOUS);
}

EXPORT fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                              fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    ME_CALL("fmi3CompletedIntegratorStep", ST_CONTINUOUS)
    if (!enterEventMode || !terminateSimulation)
        return refuse(c, "fmi3CompletedIntegratorStep", "enterEventMode or terminateSimulation is NULL");
    int enter = 0, terminate = 0;
    int status = sh_me_completed_step(c->m, &enter, &terminate);
    *enterEventMode = enter ? fmi3True : fmi3False;
    *terminateSimulation = terminate ? fmi3True : fmi3False;
    return after(c, status, 0);
}

EXPORT fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    ME_CALL("fmi3SetTime", ST_EVENT | ST_CONTINUOUS)
    return after(c, sh_me_set_time(c->m, time), 0);
}

EXPORT fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                          size_t nContinuousStates) {
    ME_CALL("fmi3SetContinuousStates", ST_EVENT | ST_CONTINUOUS)
    if (!me_sizes(c, "fmi3SetContinuousStates", continuousStates, nContinuousStates, sh_n_states(c->m),
                  "continuous states"))
        return fmi3Error;
    return after(c, sh_me_set_states(c->m, continuousStates), 0);
}

EXPORT fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                                    size_t nContinuousStates) {
    ME_CALL("fmi3GetContinuousStateDerivatives", ST_ME_READ)
    if (!me_sizes(c, "fmi3GetContinuousStateDerivatives", derivatives, nContinuousStates, sh_n_states(c->m),
                  "continuous states"))
        return fmi3Error;
    return after(c, sh_me_derivatives(c->m, derivatives), 0);
}

EXPORT fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    ME_CALL("fmi3GetEventIndicators", ST_ME_READ)
    if (!me_sizes(c, "fmi3GetEventIndicators", eventIndicators, nEventIndicators, sh_n_indicators(c->m),
                  "event indicators"))
        return fmi3Error;
    return after(c, sh_me_indicators(c->m, eventIndicators), 0);
}

EXPORT fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                          size_t nContinuousStates) {
    ME_CALL("fmi3GetContinuousStates", ST_ME_READ)
    if (!me_sizes(c, "fmi3GetContinuousStates", continuousStates, nContinuousStates, sh_n_states(c->m),
                  "continuous states"))
        return fmi3Error;
    return after(c, sh_me_get_states(c->m, continuousStates), 0);
}

EXPORT fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                                    size_t nContinuousStates) {
    ME_CALL("fmi3GetNominalsOfContinuousStates", ST_INSTANTIATED | ST_ME_READ)
    if (!me_sizes(c, "fmi3GetNominalsOfContinuousStates", nominals, nContinuousStates, sh_n_states(c->m),
                  "continuous states"))
        return fmi3Error;
    sh_me_nominals(c->m, nominals);
    return fmi3OK;
}

EXPORT fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    INSTANCE("fmi3GetNumberOfEventIndicators", ST_ANY_BUT_FATAL)
    if (!nEventIndicators) return refuse(c, "fmi3GetNumberOfEventIndicators", "the pointer is NULL");
    *nEventIndicators = sh_n_indicators(c->m);
    return fmi3OK;
}

EXPORT fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    INSTANCE("fmi3GetNumberOfContinuousStates", ST_ANY_BUT_FATAL)
    if (!nContinuousStates) return refuse(c, "fmi3GetNumberOfContinuousStates", "the pointer is NULL");
    *nContinuousStates = sh_n_states(c->m);
    return fmi3OK;
}

/* ------------------------------------------------------------------ what this FMU does not provide */
#define NOT_PROVIDED(call)                                                                           \
    do {                                                                                             \
        Instance *c = (Instance *)instance;                                                          \
        if (!c) return fmi3Error;                                                                    \
        return refuse(c, call, "not provided by this FMU (no clocks, event mode in Co-Simulation, "  \
                               "configuration mode or derivatives)");                                \
    } while (0)
#define NO_VALUES(call, type, n)                                                                     \
    do {                                                                                             \
        Instance *c = (Instance *)instance;                                                          \
        if (!c) return fmi3Error;                                                                    \
        if ((n) == 0) return fmi3OK;                                                                 \
        return refuse(c, call, "this FMU has no " type " variables (Float64 ones only)");           \
    } while (0)
#define GETTER(T, ctype)                                                                                 \
    EXPORT fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],    \
                                 size_t nValueReferences, ctype values[], size_t nValues) {             \
        (void)valueReferences, (void)values, (void)nValues;                                             \
        NO_VALUES("fmi3Get" #T, #T, nValueReferences);                                                  \
    }                                                                                                   \
    EXPORT fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],    \
                                 size_t nValueReferences, const ctype values[], size_t nValues) {       \
        (void)valueReferences, (void)values, (void)nValues;                                             \
        NO_VALUES("fmi3Set" #T, #T, nValueReferences);                                                  \
    }
GETTER(Float32, fmi3Float32)
GETTER(Int8, fmi3Int8)
GETTER(UInt8, fmi3UInt8)
GETTER(Int16, fmi3Int16)
GETTER(UInt16, fmi3UInt16)
GETTER(Int32, fmi3Int32)
GETTER(UInt32, fmi3UInt32)
GETTER(Int64, fmi3Int64)
GETTER(UInt64, fmi3UInt64)
GETTER(Boolean, fmi3Boolean)
GETTER(String, fmi3String)

EXPORT fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueReferences, (void)valueSizes, (void)values, (void)nValues;
    NO_VALUES("fmi3GetBinary", "Binary", nValueReferences);
}
EXPORT fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[],
                                size_t nValues) {
    (void)valueReferences, (void)valueSizes, (void)values, (void)nValues;
    NO_VALUES("fmi3SetBinary", "Binary", nValueReferences);
}
EXPORT fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Clock values[]) {
    (void)valueReferences, (void)values;
    NO_VALUES("fmi3GetClock", "Clock", nValueReferences);
}
EXPORT fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Clock values[]) {
    (void)valueReferences, (void)values;
    NO_VALUES("fmi3SetClock", "Clock", nValueReferences);
}
EXPORT fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                                      size_t *nDependencies) {
    (void)valueReference, (void)nDependencies;
    NOT_PROVIDED("fmi3GetNumberOfVariableDependencies");
}
EXPORT fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                              size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                              size_t elementIndicesOfIndependents[],
                                              fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds, (void)nDependencies;
    NOT_PROVIDED("fmi3GetVariableDependencies");
}
EXPORT fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                               size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                               const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                               size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    NOT_PROVIDED("fmi3GetDirectionalDerivative");
}
EXPORT fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                           size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                           const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                           size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    NOT_PROVIDED("fmi3GetAdjointDerivative");
}
EXPORT fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) { NOT_PROVIDED("fmi3EnterConfigurationMode"); }
EXPORT fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { NOT_PROVIDED("fmi3ExitConfigurationMode"); }
EXPORT fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                         size_t nValueReferences, fmi3Float64 intervals[],
                                         fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences, (void)nValueReferences, (void)intervals, (void)qualifiers;
    NOT_PROVIDED("fmi3GetIntervalDecimal");
}
EXPORT fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                          size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                          fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions, (void)qualifiers;
    NOT_PROVIDED("fmi3GetIntervalFraction");
}
EXPORT fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences, (void)nValueReferences, (void)shifts;
    NOT_PROVIDED("fmi3GetShiftDecimal");
}
EXPORT fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                       size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    NOT_PROVIDED("fmi3GetShiftFraction");
}
EXPORT fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                         size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences, (void)nValueReferences, (void)intervals;
    NOT_PROVIDED("fmi3SetIntervalDecimal");
}
EXPORT fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                          size_t nValueReferences, const fmi3UInt64 counters[],
                                          const fmi3UInt64 resolutions[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    NOT_PROVIDED("fmi3SetIntervalFraction");
}
EXPORT fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences, (void)nValueReferences, (void)shifts;
    NOT_PROVIDED("fmi3SetShiftDecimal");
}
EXPORT fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                       size_t nValueReferences, const fmi3UInt64 counters[],
                                       const fmi3UInt64 resolutions[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    NOT_PROVIDED("fmi3SetShiftFraction");
}
EXPORT fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { NOT_PROVIDED("fmi3EvaluateDiscreteStates"); }
EXPORT fmi3Status fmi3EnterStepMode(fmi3Instance instance) { NOT_PROVIDED("fmi3EnterStepMode"); }
EXPORT fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                           size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                           size_t nValues) {
    (void)valueReferences, (void)nValueReferences, (void)orders, (void)values, (void)nValues;
    NOT_PROVIDED("fmi3GetOutputDerivatives");
}
EXPORT fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                             fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    NOT_PROVIDED("fmi3ActivateModelPartition");
}
