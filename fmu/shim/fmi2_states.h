/*
 * The FMI 2.0 Co-Simulation and Model Exchange state machines, one copy for both FMI 2.0 fronts
 * (included by fmu/shim/fmi2_front.c, the pythonfmu FMUs' front end, and by
 * fmu/standalone/shell/fmi2_shell.c, the standalone FMUs' shell): the states, the refusal texts
 * (call_refusal, values_refusal) and the state after a call (state_after_call, state_kept).
 *
 * Every fmi2* call of an instance is checked against the state the instance is in (FMI 2.0
 * section 4.2.4, the table of the calls allowed per state) before it reaches the value
 * cache or the model. A call that is not allowed is refused: it returns fmi2Error and logs,
 * with status fmi2Error and category logStatusError, a message naming the call, the state and
 * the states that allow it; the call has no effect and the instance stays in its state.
 *
 *   instantiated        fmi2Instantiate, fmi2Reset
 *   initializationMode  fmi2EnterInitializationMode
 *   stepComplete        fmi2ExitInitializationMode, fmi2DoStep returning fmi2OK/fmi2Warning
 *   stepFailed          fmi2DoStep returning fmi2Discard (the model asked to stop: fmi2Terminated)
 *   terminated          fmi2Terminate
 *   error               a call returned fmi2Error (a refused call or value excepted): only
 *                       reading values (for debugging), the FMU state functions, fmi2Reset
 *                       and fmi2FreeInstance are allowed; fmi2SetFMUstate returns to the
 *                       state in which the FMU state was taken
 *   fatal               a call returned fmi2Fatal: only fmi2FreeInstance
 *
 * stepInProgress and stepCanceled never occur: fmi2DoStep completes before it returns (never
 * fmi2Pending), so fmi2CancelStep is always refused.
 *
 * An instance made with fmi2ModelExchange (FMI 2.0 section 3.2.3) goes instead through
 *
 *   eventMode           fmi2ExitInitializationMode, fmi2EnterEventMode
 *   continuousTimeMode  fmi2EnterContinuousTimeMode
 *
 * and instantiated, initializationMode, terminated, error and fatal as above; a function of
 * the other interface is refused, naming the interface the instance was made for.
 *
 * Values: fmi2Get<Type>/fmi2Set<Type> of a value reference that is no <Type> variable, and
 * fmi2Set<Type> of a variable that may not be set in the current state (FMI 2.0: outputs
 * never; inputs and tunable parameters in instantiated, initializationMode and stepComplete,
 * Model Exchange: inputs also in eventMode and continuousTimeMode, tunable parameters also in
 * eventMode; fixed parameters in instantiated and initializationMode only) are refused the same way,
 * the whole call before any value is applied, naming the variable. The variables come from
 * resources/fmi_variables.txt, which fmu/shim.py writes from the modelDescription.xml
 * ("<type> <valueReference> <causality> <variability> <name>" a line, and for an FMU with
 * Model Exchange "interfaces <the interfaces of the modelDescription>"); without that file
 * only the states are checked.
 */

/* ------------------------------------------------------------------ states */
enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,
    ST_STEP_COMPLETE = 1 << 2,
    ST_STEP_FAILED = 1 << 3,
    ST_TERMINATED = 1 << 4,
    ST_ERROR = 1 << 5,
    ST_FATAL = 1 << 6,
    ST_EVENT = 1 << 7,             /* Model Exchange */
    ST_CONTINUOUS = 1 << 8,        /* Model Exchange */
};
/* the states of each interface (an instance is only ever in those of the one it was made for) */
#define ST_COMMON (ST_INSTANTIATED | ST_INIT | ST_TERMINATED | ST_ERROR | ST_FATAL)
#define ST_CS_STATES (ST_COMMON | ST_STEP_COMPLETE | ST_STEP_FAILED)
#define ST_ME_STATES (ST_COMMON | ST_EVENT | ST_CONTINUOUS)
#define ST_ANY_BUT_FATAL ((ST_CS_STATES | ST_ME_STATES) & ~ST_FATAL)
#define ST_READABLE (ST_INIT | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR | ST_EVENT | ST_CONTINUOUS)
#define ST_SETTABLE (ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE)

static const char *state_name(int state) {
    switch (state) {
        case ST_INSTANTIATED: return "instantiated";
        case ST_INIT: return "initializationMode";
        case ST_STEP_COMPLETE: return "stepComplete";
        case ST_STEP_FAILED: return "stepFailed";
        case ST_TERMINATED: return "terminated";
        case ST_ERROR: return "error";
        case ST_FATAL: return "fatal";
        case ST_EVENT: return "eventMode";
        case ST_CONTINUOUS: return "continuousTimeMode";
        default: return "unknown";
    }
}

/* "a, b and c" of the states in mask */
static void state_list(int mask, char *out, size_t size) {
    out[0] = '\0';
    static const int order[] = {ST_INSTANTIATED, ST_INIT, ST_EVENT, ST_CONTINUOUS, ST_STEP_COMPLETE,
                                ST_STEP_FAILED, ST_TERMINATED, ST_ERROR, ST_FATAL};
    int n = 0, total = __builtin_popcount((unsigned)mask);
    for (size_t i = 0; i < sizeof order / sizeof order[0]; i++) {
        int bit = order[i];
        if (!(mask & bit)) continue;
        size_t len = strlen(out);
        snprintf(out + len, size - len, "%s%s", n == 0 ? "" : (n == total - 1 ? " and " : ", "), state_name(bit));
        n++;
    }
    if (!n) snprintf(out, size, "no state of this FMU");
}

/* the state after a call that is allowed returned status (refusals of values keep it) */
static int state_after(int state, fmi2Status status) {
    if (status == fmi2Fatal) return ST_FATAL;
    if (status == fmi2Error) return ST_ERROR;
    return state;
}

/* the state after a call that moves the instance to `next` when it succeeds (0: stays) */
static int state_after_call(int state, fmi2Status status, int next) {
    return status <= fmi2Warning && next ? next : state_after(state, status);
}

/* the state after a call that reads or writes values (or asks for something optional): a
 * refusal of the model (fmi2Error) has no effect on the state; only fmi2Fatal does */
static int state_kept(int state, fmi2Status status) {
    return status == fmi2Fatal ? ST_FATAL : state;
}

/* NULL when an instance in `state` (made for Model Exchange: me) may make a call that the
 * states `states` allow; else why[] says why not (0 states: a call of stepInProgress) */
static const char *call_refusal(int state, int me, int states, char *why, size_t size) {
    if (state & states) return NULL;
    char list[256];
    int kind = me ? ST_ME_STATES : ST_CS_STATES;
    if (state == ST_FATAL) {
        snprintf(why, size, "the instance is in state fatal (an earlier call returned fmi2Fatal): it "
                 "can only be freed (fmi2FreeInstance)");
    } else if (states && !(states & kind)) {
        snprintf(why, size, "a %s function, but the instance was made for %s (fmuType %s)",
                 me ? "Co-Simulation" : "Model Exchange", me ? "Model Exchange" : "Co-Simulation",
                 me ? "fmi2ModelExchange" : "fmi2CoSimulation");
    } else if (!states) {
        snprintf(why, size, "not allowed in state %s: FMI 2.0 allows it in stepInProgress, which this FMU "
                 "never enters (its fmi2DoStep completes before it returns)", state_name(state));
    } else {
        state_list(states & kind, list, sizeof list);
        snprintf(why, size, "not allowed in state %s (FMI 2.0 allows it in %s)", state_name(state), list);
    }
    return why;
}

/* ------------------------------------------------------------------ variables */
enum { VT_REAL, VT_INTEGER, VT_BOOLEAN, VT_STRING, VT_N };
static const char *const type_names[VT_N] = {"Real", "Integer", "Boolean", "String"};

typedef struct {
    char *name;                    /* NULL: no variable of this type has this value reference */
    char causality[24];
    char variability[16];
    int settable;                  /* the states in which a host may set it (0: never) */
} Variable;

static struct {
    int loaded;                    /* resources/fmi_variables.txt was read */
    int declared;                  /* it has an "interfaces" line (else: Co-Simulation only) */
    int model_exchange, co_simulation;   /* the interfaces it declares */
    Variable *of[VT_N];            /* by value reference */
    size_t n[VT_N];
} variables;

#define VARIABLES_FILE "fmi_variables.txt"
#define MAX_VR (1u << 20)          /* bounds the tables */

/* the states in which the variable may be set (0: never) */
static int settable_in(const Variable *v) {
    if (!strcmp(v->causality, "input")) return ST_SETTABLE | ST_EVENT | ST_CONTINUOUS;
    if (!strcmp(v->causality, "parameter"))
        return !strcmp(v->variability, "tunable") ? ST_SETTABLE | ST_EVENT : (ST_INSTANTIATED | ST_INIT);
    return 0;
}

/* read resources/fmi_variables.txt once per process (under the front end's lock) */
static void read_variables(const char *resources) {
    char path[PATH_MAX + 64];
    snprintf(path, sizeof path, "%s/" VARIABLES_FILE, resources);
    FILE *f = fopen(path, "r");
    if (!f) return;
    char line[1024], type[16], causality[24], variability[16];
    unsigned int vr;
    int offset;
    while (fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = '\0';
        if (!strncmp(line, "interfaces ", 11)) {   /* "interfaces ModelExchange CoSimulation" */
            variables.declared = 1;
            variables.model_exchange = strstr(line, " ModelExchange") != NULL;
            variables.co_simulation = strstr(line, " CoSimulation") != NULL;
            continue;
        }
        if (sscanf(line, "%15s %u %23s %15s %n", type, &vr, causality, variability, &offset) != 4 || vr >= MAX_VR)
            continue;
        int t = 0;
        while (t < VT_N && strcmp(type, type_names[t])) t++;
        if (t == VT_N) continue;
        if (vr >= variables.n[t]) {
            size_t n = vr + 1;
            Variable *grown = realloc(variables.of[t], n * sizeof *grown);
            if (!grown) break;
            memset(grown + variables.n[t], 0, (n - variables.n[t]) * sizeof *grown);
            variables.of[t] = grown;
            variables.n[t] = n;
        }
        Variable *v = &variables.of[t][vr];
        free(v->name);
        v->name = strdup(line + offset);
        snprintf(v->causality, sizeof v->causality, "%s", causality);
        snprintf(v->variability, sizeof v->variability, "%s", variability);
        v->settable = settable_in(v);
    }
    fclose(f);
    variables.loaded = 1;
}

static const Variable *variable(int type, fmi2ValueReference vr) {
    if (vr >= variables.n[type] || !variables.of[type][vr].name) return NULL;
    return &variables.of[type][vr];
}

/* 0 with why[] when a value reference of the call is no variable of the type, or (set) one may
 * not be set in state */
static int values_allowed(int type, int set, int state, int kind, const fmi2ValueReference vr[], size_t nvr,
                          char *why, size_t size) {
    if (nvr && !vr) {
        snprintf(why, size, "%zu value references given as NULL", nvr);
        return 0;
    }
    if (!variables.loaded) return 1;
    for (size_t i = 0; i < nvr; i++) {
        const Variable *v = variable(type, vr[i]);
        if (!v) {
            snprintf(why, size, "no %s variable has value reference %u", type_names[type], vr[i]);
            return 0;
        }
        if (!set) continue;
        int allowed = v->settable & kind;   /* the states of the instance's interface */
        if (!allowed) {
            if (!strcmp(v->causality, "output"))
                snprintf(why, size, "'%s' is an output: FMI 2.0 never lets a host set it", v->name);
            else
                snprintf(why, size, "'%s' (causality %s) cannot be set: FMI 2.0 never lets a host set it", v->name,
                         v->causality);
            return 0;
        }
        if (!(allowed & state)) {
            char states[160];
            state_list(allowed, states, sizeof states);
            snprintf(why, size, "'%s' (%s %s) cannot be set in state %s, only in %s", v->name,
                     strcmp(v->causality, "parameter") ? "continuous" : v->variability, v->causality,
                     state_name(state), states);
            return 0;
        }
    }
    return 1;
}

/* NULL when fmi2Get<Type> (set: fmi2Set<Type>) of these value references may be made by an
 * instance in `state`; else why[] says why not (the state first, then each value reference) */
static const char *values_refusal(int type, int set, int state, int me, const fmi2ValueReference vr[], size_t nvr,
                                  char *why, size_t size) {
    const char *no = call_refusal(state, me, set ? ST_SETTABLE | ST_EVENT | ST_CONTINUOUS : ST_READABLE, why, size);
    if (no) return no;
    return values_allowed(type, set, state, me ? ST_ME_STATES : ST_CS_STATES, vr, nvr, why, size) ? NULL : why;
}

/* ------------------------------------------------------------------ FMU states
 * fmi2SetFMUstate returns the instance to the state in which the FMU state was taken, so the
 * front end wraps pythonfmu's FMU state with it; serialized, it is a header of 12 bytes
 * ("FMS1", the state and the terminated flag, as little-endian int32) before pythonfmu's bytes. */
#define STATE_MAGIC 0x31534d46u    /* "FMS1" */
#define STATE_HEADER 12

typedef struct {
    uint32_t magic;
    int32_t state;                 /* the instance's state when it was taken */
    int32_t terminated;            /* and whether the model had asked to end the simulation */
    fmi2FMUstate inner;            /* pythonfmu's */
} WrappedState;

static WrappedState *unwrap(fmi2FMUstate s) {
    WrappedState *w = (WrappedState *)s;
    return w && w->magic == STATE_MAGIC ? w : NULL;
}
