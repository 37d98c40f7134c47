/*
 * fmi2_shell.c -- the FMI 2.0 functions (Co-Simulation and Model Exchange) of a standalone FMU:
 * the state machine of the pythonfmu FMUs' front end (fmi2_states.h, shared with
 * fmu/shim/fmi2_front.c: a call not allowed in the instance's state, or a value that cannot be
 * set there, returns fmi2Error with a logged message naming it) over shell_core.c (the
 * semantics of fmu/component_slave.py and fmu/model_exchange.py), over the generated component.
 * No Python, no resources read: the variables come from the generated table (SH_TABLE).
 *
 * Logging as in the pythonfmu FMUs: a message with status >= fmi2Error always reaches the host's
 * logger, the others when the host enabled debug logging for their category; every '%' of a
 * message is doubled (the text is passed as the format). The FMU state is the shell's block of
 * plain data (shell_core.h) wrapped with the instance's FMI state; serialized: the 12-byte header
 * of fmi2_states.h, then that block.
 */
#define _GNU_SOURCE
#include <limits.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#ifndef PATH_MAX
#define PATH_MAX 4096
#endif

#include "fmi2Functions.h"
#include "shell_core.h"

#include "fmi2_states.h"

typedef struct {
    sh_model *m;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    log_categories log;            /* the host's debug logging */
    int state;                    /* fmi2_states.h */
    int terminated;               /* the model asked to end the simulation */
    int me;                       /* made with fmi2ModelExchange */
    char name[256];
} Instance;

/* the FMU states of this shell (shell_core.h): fmi2_states.h's magic */
static const sh_state_kind STATES = {STATE_MAGIC, "FMUstate", ST_ANY_BUT_FATAL};

/* ------------------------------------------------------------------ logging */
static void forward_text(fmi2CallbackLogger logger, fmi2ComponentEnvironment env, const char *name,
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

static void shell_logger(void *env, int status, const char *category, const char *message) {
    Instance *c = (Instance *)env;
    if (c->logger && (status >= fmi2Error || log_category_enabled(&c->log, category)))
        forward_text(c->logger, c->env, c->name, (fmi2Status)status, category, message);
}

static fmi2Status refuse(Instance *c, const char *call, const char *why) {
    char message[1024];
    snprintf(message, sizeof message, "%s: %s refused: %s", c->name, call, why);
    if (c->logger) forward_text(c->logger, c->env, c->name, fmi2Error, "logStatusError", message);
    return fmi2Error;
}

/* 1 when the instance's state allows the call; else it is refused (0) */
static int allowed(Instance *c, const char *call, int states) {
    char why[512];
    const char *no = call_refusal(c->state, c->me, states, why, sizeof why);
    if (no) refuse(c, call, no);
    return !no;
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

/* the table of fmi2_states.h from the generated one, once per process */
static void load_variables(void) {
    static volatile int done;
    if (done) return;
    size_t n = 0;
    for (size_t i = 0; i < SH_TABLE.n_variables; i++)
        if (SH_TABLE.variables[i].vr + 1 > n) n = SH_TABLE.variables[i].vr + 1;
    Variable *of = calloc(n + 1, sizeof *of);
    if (!of) return;
    for (size_t i = 0; i < SH_TABLE.n_variables; i++) {
        const sh_variable *s = &SH_TABLE.variables[i];
        Variable *v = &of[s->vr];
        v->name = (char *)s->name;
        snprintf(v->causality, sizeof v->causality, "%s", s->causality);
        snprintf(v->variability, sizeof v->variability, "%s", s->variability);
        v->settable = settable_in(v);
    }
    variables.of[VT_REAL] = of;
    variables.n[VT_REAL] = n;
    variables.declared = 1;
    variables.model_exchange = SH_TABLE.model_exchange;
    variables.co_simulation = SH_TABLE.co_simulation;
    variables.loaded = 1;
    done = 1;
    (void)read_variables;         /* fmi2_states.h's reader of resources/fmi_variables.txt: not needed here */
    (void)unwrap;                 /* and its FMU state of the front end: this shell's is sh_saved */
}

/* ------------------------------------------------------------------ life cycle */
FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    fmi2CallbackLogger logger = functions ? functions->logger : NULL;
    fmi2ComponentEnvironment env = functions ? functions->componentEnvironment : NULL;
    char why[1024] = "";
    load_variables();
    if (!variables.loaded) snprintf(why, sizeof why, "out of memory");
    else if (fmuType == fmi2ModelExchange && !SH_TABLE.model_exchange)
        snprintf(why, sizeof why, "this FMU has no Model Exchange interface (fmuType %d)", (int)fmuType);
    else if (fmuType == fmi2CoSimulation && !SH_TABLE.co_simulation)
        snprintf(why, sizeof why, "this FMU has no Co-Simulation interface (fmuType %d)", (int)fmuType);
    else if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation)
        snprintf(why, sizeof why, "this FMU has no such an interface (fmuType %d)", (int)fmuType);
    else if (fmuGUID && strcmp(fmuGUID, SH_TABLE.token))
        snprintf(why, sizeof why, "the GUID %s is not this FMU's %s (a modelDescription.xml of another build?)",
                 fmuGUID, SH_TABLE.token);
    Instance *c = why[0] ? NULL : calloc(1, sizeof *c);
    if (!why[0] && !c) snprintf(why, sizeof why, "out of memory");
    if (c) {
        c->logger = logger;
        c->env = env;
        c->log.on = loggingOn ? 1 : 0;
        c->state = ST_INSTANTIATED;
        c->me = fmuType == fmi2ModelExchange;
        snprintf(c->name, sizeof c->name, "%s", instanceName ? instanceName : "");
        c->m = sh_new(c->name, shell_logger, c, why, sizeof why);
        if (!c->m) {
            free(c);
            c = NULL;
        }
    }
    if (!c && logger) {
        char message[1200];
        snprintf(message, sizeof message, "fmi2Instantiate: %s", why);
        forward_text(logger, env, instanceName, fmi2Error, "logStatusError", message);
    }
    return c;
}

FMI2_Export void fmi2FreeInstance(fmi2Component component) {
    Instance *c = (Instance *)component;
    if (!c) return;
    sh_free(c->m);
    free(c);
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t nCategories,
                                           const fmi2String categories[]) {
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    if (!allowed(c, "fmi2SetDebugLogging", ST_ANY_BUT_FATAL)) return fmi2Error;
    log_categories_set(&c->log, loggingOn, nCategories, categories);
    return fmi2OK;
}

#define INSTANCE(call, states)                          \
    Instance *c = (Instance *)component;                \
    if (!c) return fmi2Error;                           \
    if (!allowed(c, call, states)) return fmi2Error;

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)stopTimeDefined;
    (void)stopTime;
    INSTANCE("fmi2SetupExperiment", ST_INSTANTIATED)
    return transition(c, (fmi2Status)sh_setup_experiment(c->m, "fmi2SetupExperiment", toleranceDefined, tolerance,
                                                         startTime), 0);
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component component) {
    INSTANCE("fmi2EnterInitializationMode", ST_INSTANTIATED)
    return transition(c, (fmi2Status)sh_enter_initialization(c->m), ST_INIT);
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component component) {
    INSTANCE("fmi2ExitInitializationMode", ST_INIT)
    return transition(c, (fmi2Status)sh_exit_initialization(c->m), c->me ? ST_EVENT : ST_STEP_COMPLETE);
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component component) {
    INSTANCE("fmi2Terminate", ST_STEP_COMPLETE | ST_STEP_FAILED | ST_EVENT | ST_CONTINUOUS)
    return transition(c, fmi2OK, ST_TERMINATED);
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component component) {
    INSTANCE("fmi2Reset", ST_ANY_BUT_FATAL)
    sh_reset(c->m);
    c->terminated = 0;
    return transition(c, fmi2OK, ST_INSTANTIATED);
}

/* ------------------------------------------------------------------ values */
FMI2_Export fmi2Status fmi2GetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2Real value[]) {
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    if (!values_ok(c, "fmi2GetReal", VT_REAL, 0, vr, nvr)) return fmi2Error;
    if (nvr && !value) return refuse(c, "fmi2GetReal", "the value array is NULL");
    return keep_state(c, (fmi2Status)sh_get_real(c->m, vr, nvr, value));
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[]) {
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    if (!values_ok(c, "fmi2SetReal", VT_REAL, 1, vr, nvr)) return fmi2Error;
    if (nvr && !value) return refuse(c, "fmi2SetReal", "the value array is NULL");
    return keep_state(c, (fmi2Status)sh_set_real(c->m, "fmi2SetReal", vr, nvr, value));
}

/* no variables of these types: the state and value references are checked, nothing else happens */
#define NO_VALUES(name, type, set, ctype)                                                              \
    FMI2_Export fmi2Status name(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, \
                                ctype value[]) {                                                   \
        (void)value;                                                                                \
        Instance *c = (Instance *)component;                                                        \
        if (!c) return fmi2Error;                                                                   \
        return values_ok(c, #name, type, set, vr, nvr) ? fmi2OK : fmi2Error;                        \
    }
NO_VALUES(fmi2GetInteger, VT_INTEGER, 0, fmi2Integer)
NO_VALUES(fmi2GetBoolean, VT_BOOLEAN, 0, fmi2Boolean)
NO_VALUES(fmi2GetString, VT_STRING, 0, fmi2String)
NO_VALUES(fmi2SetInteger, VT_INTEGER, 1, const fmi2Integer)
NO_VALUES(fmi2SetBoolean, VT_BOOLEAN, 1, const fmi2Boolean)
NO_VALUES(fmi2SetString, VT_STRING, 1, const fmi2String)

/* ------------------------------------------------------------------ FMU state */
/* the call's result: refused with why (shell_core.h), else fmi2OK */
static fmi2Status done(Instance *c, const char *call, const char *why) {
    return why ? refuse(c, call, why) : fmi2OK;
}

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *state) {
    INSTANCE("fmi2GetFMUstate", ST_ANY_BUT_FATAL)
    char why[256];
    return done(c, "fmi2GetFMUstate", sh_saved_get(c->m, &STATES, state, c->state, c->terminated, why, sizeof why));
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate state) {
    INSTANCE("fmi2SetFMUstate", ST_ANY_BUT_FATAL)
    char why[256];
    return done(c, "fmi2SetFMUstate", sh_saved_set(c->m, &STATES, state, &c->state, &c->terminated, why, sizeof why));
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *state) {
    INSTANCE("fmi2FreeFMUstate", ST_ANY_BUT_FATAL)
    char why[256];
    return done(c, "fmi2FreeFMUstate", sh_saved_free(&STATES, state, why, sizeof why));
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate state, size_t *size) {
    INSTANCE("fmi2SerializedFMUstateSize", ST_ANY_BUT_FATAL)
    return done(c, "fmi2SerializedFMUstateSize", sh_saved_size(c->m, &STATES, state, size));
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate state, fmi2Byte bytes[],
                                             size_t size) {
    INSTANCE("fmi2SerializeFMUstate", ST_ANY_BUT_FATAL)
    return done(c, "fmi2SerializeFMUstate", sh_saved_serialize(c->m, &STATES, state, (unsigned char *)bytes, size));
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte bytes[], size_t size,
                                               fmi2FMUstate *state) {
    INSTANCE("fmi2DeSerializeFMUstate", ST_ANY_BUT_FATAL)
    return done(c, "fmi2DeSerializeFMUstate",
                sh_saved_deserialize(c->m, &STATES, (const unsigned char *)bytes, size, state));
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component component, const fmi2ValueReference unknown[],
                                                    size_t nUnknown, const fmi2ValueReference known[], size_t nKnown,
                                                    const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)unknown, (void)nUnknown, (void)known, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    INSTANCE("fmi2GetDirectionalDerivative", ST_READABLE)
    return refuse(c, "fmi2GetDirectionalDerivative", "this FMU provides no directional derivatives "
                  "(providesDirectionalDerivative=\"false\")");
}

/* ------------------------------------------------------------------ Co-Simulation */
FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)order, (void)value;
    INSTANCE("fmi2SetRealInputDerivatives", ST_SETTABLE)
    return nvr ? refuse(c, "fmi2SetRealInputDerivatives", "this FMU does not interpolate inputs "
                        "(canInterpolateInputs=\"false\")") : fmi2OK;
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                                    size_t nvr, const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)order, (void)value;
    INSTANCE("fmi2GetRealOutputDerivatives", ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR)
    return nvr ? refuse(c, "fmi2GetRealOutputDerivatives", "this FMU provides no output derivatives "
                        "(maxOutputDerivativeOrder=\"0\")") : fmi2OK;
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    INSTANCE("fmi2DoStep", ST_STEP_COMPLETE)
    int terminated = 0;
    fmi2Status status = (fmi2Status)sh_do_step(c->m, currentCommunicationPoint, communicationStepSize, &terminated);
    if (terminated) c->terminated = 1;
    return transition(c, status, status == fmi2Discard ? ST_STEP_FAILED : ST_STEP_COMPLETE);
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component component) {
    Instance *c = (Instance *)component;
    if (!c) return fmi2Error;
    allowed(c, "fmi2CancelStep", 0);
    return fmi2Error;
}

#define ST_STATUS (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED)
FMI2_Export fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s, fmi2Status *value) {
    INSTANCE("fmi2GetStatus", ST_STATUS)
    if (!value) return refuse(c, "fmi2GetStatus", "the value pointer is NULL");
    if (s != fmi2DoStepStatus) return refuse(c, "fmi2GetStatus", "only fmi2DoStepStatus is a status of this kind");
    *value = c->state == ST_STEP_FAILED ? fmi2Discard : fmi2OK;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value) {
    INSTANCE("fmi2GetRealStatus", ST_STATUS)
    if (!value || s != fmi2LastSuccessfulTime)
        return refuse(c, "fmi2GetRealStatus", "only fmi2LastSuccessfulTime is a Real status");
    *value = sh_time(c->m);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component component, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s, (void)value;
    INSTANCE("fmi2GetIntegerStatus", ST_STATUS)
    return refuse(c, "fmi2GetIntegerStatus", "this FMU has no Integer status");
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s, fmi2Boolean *value) {
    INSTANCE("fmi2GetBooleanStatus", ST_STATUS)
    if (!value || s != fmi2Terminated) return refuse(c, "fmi2GetBooleanStatus", "only fmi2Terminated is a Boolean status");
    *value = c->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s, fmi2String *value) {
    (void)s, (void)value;
    INSTANCE("fmi2GetStringStatus", ST_STATUS)
    return refuse(c, "fmi2GetStringStatus", "fmi2PendingStatus: this FMU never returns fmi2Pending");
}

/* ------------------------------------------------------------------ Model Exchange */
static Instance *me_instance(fmi2Component component, const char *call) {
    Instance *c = (Instance *)component;
    if (!c) return NULL;
    if (!c->me) {
        refuse(c, call, "a Model Exchange function, but the instance was made for Co-Simulation "
                        "(fmuType fmi2CoSimulation)");
        return NULL;
    }
    return c;
}

static int me_sizes(Instance *c, const char *call, const void *values, size_t n, size_t expected, const char *what) {
    char why[256];
    return done(c, call, sh_me_sizes(values, n, expected, what, why, sizeof why)) == fmi2OK;
}

#define ME_CALL(call, states)                                  \
    Instance *c = me_instance(component, call);                \
    if (!c) return fmi2Error;                                  \
    if (!allowed(c, call, states)) return fmi2Error;
#define ST_ME_READ (ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR)

FMI2_Export fmi2Status fmi2SetTime(fmi2Component component, fmi2Real time) {
    ME_CALL("fmi2SetTime", ST_EVENT | ST_CONTINUOUS)
    return transition(c, (fmi2Status)sh_me_set_time(c->m, time), 0);
}

FMI2_Export fmi2Status fmi2SetContinuousStates(fmi2Component component, const fmi2Real x[], size_t nx) {
    ME_CALL("fmi2SetContinuousStates", ST_CONTINUOUS)
    if (!me_sizes(c, "fmi2SetContinuousStates", x, nx, sh_n_states(c->m), "continuous states")) return fmi2Error;
    return transition(c, (fmi2Status)sh_me_set_states(c->m, x), 0);
}

FMI2_Export fmi2Status fmi2GetContinuousStates(fmi2Component component, fmi2Real x[], size_t nx) {
    ME_CALL("fmi2GetContinuousStates", ST_INIT | ST_ME_READ)
    if (!me_sizes(c, "fmi2GetContinuousStates", x, nx, sh_n_states(c->m), "continuous states")) return fmi2Error;
    return transition(c, (fmi2Status)sh_me_get_states(c->m, x), 0);
}

FMI2_Export fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component component, fmi2Real x_nominal[], size_t nx) {
    ME_CALL("fmi2GetNominalsOfContinuousStates", ST_INSTANTIATED | ST_ME_READ)
    if (!me_sizes(c, "fmi2GetNominalsOfContinuousStates", x_nominal, nx, sh_n_states(c->m), "continuous states"))
        return fmi2Error;
    sh_me_nominals(c->m, x_nominal);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetDerivatives(fmi2Component component, fmi2Real derivatives[], size_t nx) {
    ME_CALL("fmi2GetDerivatives", ST_ME_READ)
    if (!me_sizes(c, "fmi2GetDerivatives", derivatives, nx, sh_n_states(c->m), "continuous states")) return fmi2Error;
    return transition(c, (fmi2Status)sh_me_derivatives(c->m, derivatives), 0);
}

FMI2_Export fmi2Status fmi2GetEventIndicators(fmi2Component component, fmi2Real eventIndicators[], size_t ni) {
    ME_CALL("fmi2GetEventIndicators", ST_INIT | ST_ME_READ)
    if (!me_sizes(c, "fmi2GetEventIndicators", eventIndicators, ni, sh_n_indicators(c->m), "event indicators"))
        return fmi2Error;
    return transition(c, (fmi2Status)sh_me_indicators(c->m, eventIndicators), 0);
}

FMI2_Export fmi2Status fmi2EnterEventMode(fmi2Component component) {
    ME_CALL("fmi2EnterEventMode", ST_EVENT | ST_CONTINUOUS)
    return transition(c, (fmi2Status)sh_me_enter_event_mode(c->m), ST_EVENT);
}

FMI2_Export fmi2Status fmi2NewDiscreteStates(fmi2Component component, fmi2EventInfo *eventInfo) {
    ME_CALL("fmi2NewDiscreteStates", ST_EVENT)
    if (!eventInfo) return refuse(c, "fmi2NewDiscreteStates", "the fmi2EventInfo pointer is NULL");
    int terminate = 0, changed = 0;
    fmi2Status status = (fmi2Status)sh_me_new_discrete_states(c->m, &terminate, &changed);
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = terminate ? fmi2True : fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = changed ? fmi2True : fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return transition(c, status, 0);
}

FMI2_Export fmi2Status fmi2EnterContinuousTimeMode(fmi2Component component) {
    ME_CALL("fmi2EnterContinuousTimeMode", ST_EVENT)
    return transition(c, fmi2OK, ST_CONTINUOUS);
}

FMI2_Export fmi2Status fmi2CompletedIntegratorStep(fmi2Component component, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    ME_CALL("fmi2CompletedIntegratorStep", ST_CONTINUOUS)
    if (!enterEventMode || !terminateSimulation)
        return refuse(c, "fmi2CompletedIntegratorStep", "enterEventMode or terminateSimulation is NULL");
    int enter = 0, terminate = 0;
    fmi2Status status = (fmi2Status)sh_me_completed_step(c->m, &enter, &terminate);
    *enterEventMode = enter ? fmi2True : fmi2False;
    *terminateSimulation = terminate ? fmi2True : fmi2False;
    return transition(c, status, 0);
}
