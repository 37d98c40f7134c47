/* Hostile: the integrator (der(x) = u) with crashes for the fault tests (tests/cosim/test_faults.py).
 * Besides cfmu.h's fault_mode (fmi2Error, fmi2Fatal, fmi2Discard, terminate, NaN) it has
 * crash_mode, which acts in the doStep whose interval [t, t+h) contains fault_time:
 *   1 segfault (a write through a null pointer), 2 hang (never returns), 3 abort(), 4 exit(3),
 *   5 Inf output; and from that doStep on, 6 logs from a thread of its own and waits for it (an
 *   FMU with worker threads that call the host's logger: a host that holds a lock the logger
 *   needs, the GIL for a Python host, while it calls fmi2DoStep deadlocks on it). */
#define MODEL_GUID "{5f0c2a9e-6b1d-4c3e-9a77-0d1e2f3a4b5c}"
#define NR 4
#define NI 3
#define NB 0
#define VR_FAULT_TIME 0
#define VR_FAULT_MODE 0
#include <pthread.h>
#include <stdint.h>
#include <unistd.h>
#include "cfmu.h"

static volatile uintptr_t crash_address = 0;   /* a volatile store through it: a real memory fault */

#define U r[1]
#define X r[2]
#define X0 r[3]
#define CRASH_MODE i[2]

static void model_defaults(Instance *c) {
    c->d.r[0] = 0.0; c->d.U = 1.0; c->d.X = 0.0; c->d.X0 = 0.0; c->d.CRASH_MODE = 0;
}
static void model_initial(Instance *c) { c->d.X = c->d.X0; c->d.steps = 0; }
static void model_outputs(Instance *c) { c->d.i[1] = (int)c->d.steps; }

typedef struct { Instance *c; double t; } LogJob;

static void *log_from_thread(void *arg) {
    LogJob *job = arg;
    logmsg(job->c, fmi2OK, "logStatusInfo", "doStep at t = %.9g from a thread of the FMU", job->t);
    return NULL;
}
static void model_step(Instance *c, double t, double h) {
    int mode = c->d.CRASH_MODE;
    if (mode != 0 && t + h > c->d.r[VR_FAULT_TIME] + 1e-9 * h) {
        switch (mode) {
        case 1:
            logmsg(c, fmi2OK, "info", "crashing at t=%.9g", t);
            *(volatile int *)crash_address = 42;
            break;
        case 2:
            for (;;) sleep(1);
        case 3:
            abort();
        case 4:
            exit(3);
        case 5:
            c->d.X = INFINITY;
            return;
        case 6: {
            LogJob job = {c, t};
            pthread_t thread;
            if (pthread_create(&thread, NULL, log_from_thread, &job) == 0)
                pthread_join(thread, NULL);
            break;
        }
        default:
            break;
        }
    }
    c->d.X += c->d.U * h;
}
static void model_nan(Instance *c) { c->d.X = NAN; }
