/* Threadlog: y = k u, whose fmi2DoStep logs from a thread of its own and waits for it (an FMU
 * with worker threads that call the host's logger). A host that holds a lock the logger needs
 * while it calls fmi2DoStep (the GIL, for a Python host) deadlocks on it. */
#include <pthread.h>
#define MODEL_GUID "{5b0f7d0e-4c1a-4a8e-9a51-8f3c2d6e7a10}"
#define NR 4
#define NI 1
#define NB 0
#define VR_FAULT_TIME 0
#define VR_FAULT_MODE 0
#include "cfmu.h"

static void model_defaults(Instance *c) { c->d.r[0] = 0.0; c->d.r[1] = 0.0; c->d.r[2] = 0.0; c->d.r[3] = 2.0; }
static void model_initial(Instance *c) { (void)c; }
static void model_outputs(Instance *c) { c->d.r[2] = c->d.r[3] * c->d.r[1]; }

typedef struct { Instance *c; double t; } Job;

static void *log_from_thread(void *arg) {
    Job *job = arg;
    logmsg(job->c, fmi2OK, "logStatusInfo", "doStep at t = %g from a thread of the FMU", job->t);
    return NULL;
}

static void model_step(Instance *c, double t, double h) {
    (void)h;
    Job job = {c, t};
    pthread_t thread;
    if (pthread_create(&thread, NULL, log_from_thread, &job) == 0)
        pthread_join(thread, NULL);
}
static void model_nan(Instance *c) { c->d.r[2] = NAN; }
