/* Hostile Model Exchange FMU for the Model Exchange fault tests (tests/cosim/test_me_faults.py):
 * x' = 1 + u (so x = t for the input u = 0; connected, the master stops the solver at every
 * communication point) with one event indicator z = 1, and the Integer parameter mode, which acts
 * from t = fault_time on:
 *    1 der(x) is NaN                 2 der(x) is +inf
 *    3 the indicator z is NaN        4 z is -inf
 *    5 the event iteration of the time event at fault_time never ends (newDiscreteStatesNeeded)
 *    6 nextEventTime = +inf (from the initial event on: "no time event", spelled badly)
 *    7 nextEventTime 1 s before the time event at fault_time (in the past)
 *    8 nextEventTime NaN (from the time event at fault_time)
 *    9 a time event every 1e-9 s from fault_time on
 *   10 Zeno time events: each halves the distance to fault_time + 5 ms
 *   11 a chattering indicator: a relay x' = s with a band of 2e-10 around fault_time, z = x - fault_time
 *      - s 1e-10 and s := -s at each crossing, so the next crossing follows 2e-10 s later
 *   12 der(x) = -1 if x > fault_time else 1: a discontinuous derivative without an event indicator
 * HOSTILE_NOMINAL (default 1) is the nominal of x: the tests build variants with -1 and 0.
 * HOSTILE_ME_REACHED (environment, optional): a file the FMU creates the first time it is evaluated at
 * t >= fault_time, so that a test sees the run reach its fault instead of waiting a guessed while. */
#define MODEL_GUID "{8d3f1b52-7c4e-4a19-b6e0-5f2a9c8d7e31}"
#define NR 5
#define NI 2
#define NB 0
#define NX 1
#define NZ 1
#define X_VRS {0}
#define DX_VRS {1}
#ifndef HOSTILE_NOMINAL
#define HOSTILE_NOMINAL 1.0
#endif
#define X_NOMINALS {HOSTILE_NOMINAL}
#define MODEL_NEEDS_UPDATE(c) ((c)->d.i[0] == 5 && (c)->d.time >= (c)->d.r[2])   /* mode, fault_time */
#include "cfmu_me.h"

#define X r[0]
#define DX r[1]
#define FAULT_TIME r[2]
#define S r[3]
#define U r[4]
#define MODE i[0]
#define EVENTS i[1]

#define BAND 1e-10     /* half the relay's band (mode 11) */

static int active(const Instance *c) { return c->d.time >= c->d.FAULT_TIME; }

static void mark_reached(const Instance *c) {
    static int marked = 0;
    const char *path = getenv("HOSTILE_ME_REACHED");
    if (marked || !active(c) || path == NULL || !*path) return;
    FILE *f = fopen(path, "w");
    if (f != NULL) fclose(f);
    marked = 1;
}

static void model_defaults(Instance *c) {
    c->d.X = 0.0; c->d.FAULT_TIME = 0.02; c->d.S = 1.0; c->d.U = 0.0; c->d.MODE = 0; c->d.EVENTS = 0;
}
static void model_initial(Instance *c) {
    int m = c->d.MODE;
    c->d.next_defined = m == 5 || m == 6 || m == 7 || m == 8 || m == 9 || m == 10;
    c->d.next_time = m == 6 ? INFINITY : c->d.FAULT_TIME;
}
static void model_evaluate(Instance *c) {
    int m = c->d.MODE;
    double dx = 1.0 + c->d.U;
    mark_reached(c);
    if (m == 11) dx = c->d.S;
    else if (active(c) && m == 1) dx = NAN;
    else if (active(c) && m == 2) dx = INFINITY;
    else if (m == 12) dx = c->d.X > c->d.FAULT_TIME ? -1.0 : 1.0;
    c->d.DX = dx;
}
static void model_indicators(Instance *c, double z[]) {
    int m = c->d.MODE;
    z[0] = m == 11 ? c->d.X - c->d.FAULT_TIME - c->d.S * BAND : (active(c) && m == 3) ? NAN : (active(c) && m == 4) ? -INFINITY : 1.0;
}
static int model_event(Instance *c) {
    int m = c->d.MODE;
    if (m == 11) {          /* at (or within 1e-12 of) the band's edge it moves toward: turn */
        double z = c->d.S * (c->d.X - c->d.FAULT_TIME) - BAND;
        if (z >= -1e-12) { c->d.S = -c->d.S; c->d.EVENTS += 1; }
        return 0;
    }
    if (!c->d.next_defined || m == 6 || c->d.time < c->d.next_time) return 0;
    c->d.EVENTS += 1;
    if (m == 7) c->d.next_time = c->d.time - 1.0;
    else if (m == 8) c->d.next_time = NAN;
    else if (m == 9) c->d.next_time = c->d.time + 1e-9;
    else if (m == 10) c->d.next_time = c->d.time + 0.5 * (c->d.FAULT_TIME + 0.005 - c->d.time);
    else if (m != 5) c->d.next_defined = 0;
    return 0;
}
