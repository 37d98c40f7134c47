/* An integrate-and-fire counter that asks for event handling in fmi3DoStep:
 *     x' = u over each step (exact: x += u h); when x >= threshold at the end of a step the step
 *     reports eventHandlingNeeded, and the event (in event mode, or inside the step if the importer
 *     does not use event mode) does level += 1, x -= threshold. */
#include <stdint.h>
#include <stdbool.h>
#define MODEL_TOKEN "{f3a1c2d4-1e5b-4c7a-9d8e-0a1b2c3d4e04}"
typedef struct { double u, threshold, x; int32_t level; } Model;
#include "cfmu3.h"

static const Var VARS[] = {
    TIME_VAR,
    SCALAR(1, T_FLOAT64, K_INPUT, u),
    SCALAR(2, T_FLOAT64, K_PARAMETER, threshold),
    SCALAR(3, T_FLOAT64, K_OUTPUT, x),
    SCALAR(4, T_INT32, K_OUTPUT, level),
};
static const Var *model_vars(size_t *n) { *n = sizeof VARS / sizeof VARS[0]; return VARS; }
static void model_defaults(Model *m) { m->u = 1.0; m->threshold = 0.5; m->x = 0.0; m->level = 0; }
static void model_calculate(Instance *x) { (void)x; }
static void model_step(Instance *x, double t, double h, bool *event) {
    (void)t;
    x->d.m.x += x->d.m.u * h;
    *event = x->d.m.x >= x->d.m.threshold;
}
static void model_event(Instance *x) {
    x->d.m.level += 1;
    x->d.m.x -= x->d.m.threshold;
}
