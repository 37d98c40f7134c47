/* A staircase of time events, the FMI 3.0 twin of tests/cfmus_me/staircase: y = k dy on
 * [k T, (k+1) T), raised at each t = k T announced by nextEventTime of fmi3UpdateDiscreteStates,
 * and its integral x' = y, so
 *
 *     x(t) = dy (T k (k - 1) / 2 + k (t - k T)),   k = floor(t / T). */
#include <stdint.h>
#include <stdbool.h>
#define MODEL_TOKEN "{c2b7e0a4-3f19-4d6b-8e21-5a9d0c3f3e03}"
typedef struct { double x, der_x, y, period, dy; int32_t steps; } Model;
#define NX 1
#define NZ 0
#define X_VRS {1}
#define DX_VRS {2}
#define X_NOMINALS {1.0}
#define Z_VRS {}
#include "cfmu3_me.h"

/* a time within this fraction of the period of the next step is that step's time */
#define TIME_EPS 1e-9

static const Var VARS[] = {
    TIME_VAR,
    SCALAR(1, T_FLOAT64, K_STATE, x),
    SCALAR(2, T_FLOAT64, K_CALCULATED, der_x),
    SCALAR(3, T_FLOAT64, K_CALCULATED, y),
    SCALAR(4, T_FLOAT64, K_PARAMETER, period),
    SCALAR(5, T_FLOAT64, K_PARAMETER, dy),
    SCALAR(6, T_INT32, K_CALCULATED, steps),
};
static const Var *model_vars(size_t *n) { *n = sizeof VARS / sizeof VARS[0]; return VARS; }
static void model_defaults(Model *m) { m->x = 0.0; m->period = 0.25; m->dy = 1.0; m->steps = 0; }
static void model_initial(Instance *x) {
    Model *m = &x->d.m;
    m->steps = (int32_t)floor(x->d.time / m->period + TIME_EPS);
    x->d.next_time = (m->steps + 1) * m->period;
    x->d.next_defined = 1;
}
static void model_evaluate(Instance *x) {
    Model *m = &x->d.m;
    m->y = m->steps * m->dy;
    m->der_x = m->y;
}
static int model_event(Instance *x) {
    Model *m = &x->d.m;
    while (x->d.time >= x->d.next_time - TIME_EPS * m->period) {
        m->steps += 1;
        x->d.next_time = (m->steps + 1) * m->period;
    }
    return 0;
}
