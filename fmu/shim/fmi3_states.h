/*
 * The FMI 3.0 states of an instance, one copy for both FMI 3.0 fronts: fmu/fmi3/front/fmi3_front.c
 * (the pythonfmu3 FMUs' front end, Co-Simulation only) and fmu/standalone/shell/fmi3_shell.c (the
 * standalone FMUs' shell, Co-Simulation and Model Exchange). Each call of an instance is checked
 * against its state before it reaches the model (FMI 3.0 section 2.3.1, the state machine of
 * Co-Simulation and Model Exchange); a call not allowed there returns fmi3Error with a message that
 * names the call, the instance's state and the states that allow it (call_refusal), and the call has
 * no effect.
 *
 *   Instantiated            fmi3Instantiate*, fmi3Reset
 *   Initialization Mode     fmi3EnterInitializationMode
 *   Step Mode               fmi3ExitInitializationMode of a Co-Simulation instance
 *   Event Mode              fmi3ExitInitializationMode, fmi3EnterEventMode (Model Exchange)
 *   Continuous-Time Mode    fmi3EnterContinuousTimeMode (Model Exchange)
 *   Terminated              fmi3Terminate
 *   error                   a call returned fmi3Error
 *   fatal                   a call returned fmi3Fatal: only fmi3FreeInstance
 */
#ifndef FMI3_STATES_H
#define FMI3_STATES_H
#include <stdio.h>
#include <string.h>

enum { ST_INSTANTIATED = 1, ST_INIT = 2, ST_STEP = 4, ST_EVENT = 8, ST_CONTINUOUS = 16, ST_TERMINATED = 32,
       ST_ERROR = 64, ST_FATAL = 128 };
#define ST_ANY_BUT_FATAL (ST_INSTANTIATED | ST_INIT | ST_STEP | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR)
#define ST_READABLE (ST_INIT | ST_STEP | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR)
#define ST_ME_READ (ST_INIT | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR)

static const char *state_name(int state) {
    switch (state) {
        case ST_INSTANTIATED: return "Instantiated";
        case ST_INIT: return "Initialization Mode";
        case ST_STEP: return "Step Mode";
        case ST_EVENT: return "Event Mode";
        case ST_CONTINUOUS: return "Continuous-Time Mode";
        case ST_TERMINATED: return "Terminated";
        case ST_ERROR: return "error";
        default: return "fatal";
    }
}

/* NULL when an instance in `state` (made for Model Exchange: me) may make a call that the
 * states `states` allow; else why[] says why not */
static const char *call_refusal(int state, int me, int states, char *why, size_t size) {
    if (state & states) return NULL;
    if (state == ST_FATAL) {
        snprintf(why, size, "the instance is in state fatal (an earlier call returned fmi3Fatal): it can only be "
                 "freed (fmi3FreeInstance)");
        return why;
    }
    char list[256] = "";
    int mine = states & (me ? ~ST_STEP : ~(ST_EVENT | ST_CONTINUOUS));   /* the states of its interface */
    for (int s = ST_INSTANTIATED; s <= ST_FATAL; s <<= 1) {
        if (!(mine & s)) continue;
        size_t n = strlen(list);
        snprintf(list + n, sizeof list - n, "%s%s", n ? ", " : "", state_name(s));
    }
    if (!mine)
        snprintf(why, size, "a %s function, but the instance was made for %s", me ? "Co-Simulation" : "Model Exchange",
                 me ? "Model Exchange" : "Co-Simulation");
    else
        snprintf(why, size, "not allowed in state %s (FMI 3.0 allows it in %s)", state_name(state), list);
    return why;
}

/* the state after a call that returned `status` (the FMI 3.0 codes: 3 Error, 4 Fatal) and moves
 * the instance to `next` when it succeeds (0: stays) */
static int state_after_call(int state, int status, int next) {
    if (status == 4) return ST_FATAL;
    if (status == 3) return ST_ERROR;
    return next ? next : state;
}
#endif
