/* A staircase of time events: y = k dy on [k T, (k+1) T), raised at each t = k T announced by
 * nextEventTime, and its integral x' = y, so
 *
 *     x(t) = dy (T k (k - 1) / 2 + k (t - k T)),   k = floor(t / T). */
#define MODEL_GUID "{0e7d2c41-6b3a-4f58-a1c9-93d5e8f2b402}"
#define NR 5
#define NI 1
#define NB 0
#define NX 1
#define NZ 0
#define X_VRS {0}
#define DX_VRS {1}
#define X_NOMINALS {1.0}
#include "cfmu_me.h"

#define X r[0]
#define DX r[1]
#define Y r[2]
#define PERIOD r[3]
#define DY r[4]
#define STEPS i[0]

/* a time within this fraction of the period of the next step is that step's time */
#define TIME_EPS 1e-9

static void model_defaults(Instance *c) {
    c->d.X = 0.0; c->d.PERIOD = 0.25; c->d.DY = 1.0; c->d.STEPS = 0;
}
static void model_initial(Instance *c) {
    c->d.STEPS = (int)floor(c->d.time / c->d.PERIOD + TIME_EPS);
    c->d.next_time = (c->d.STEPS + 1) * c->d.PERIOD;
    c->d.next_defined = 1;
}
static void model_evaluate(Instance *c) {
    c->d.Y = c->d.STEPS * c->d.DY;
    c->d.DX = c->d.Y;
}
static void model_indicators(Instance *c, double z[]) { (void)c; (void)z; }
static int model_event(Instance *c) {
    while (c->d.time >= c->d.next_time - TIME_EPS * c->d.PERIOD) {
        c->d.STEPS += 1;
        c->d.next_time = (c->d.STEPS + 1) * c->d.PERIOD;
    }
    return 0;
}
