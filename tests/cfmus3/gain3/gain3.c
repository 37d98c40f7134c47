/* y = k u (Float64; u and y in m, y displayed in mm). */
#include <stdint.h>
#include <stdbool.h>
#define MODEL_TOKEN "{f3a1c2d4-1e5b-4c7a-9d8e-0a1b2c3d4e01}"
typedef struct { double k, u, y; } Model;
#include "cfmu3.h"

static const Var VARS[] = {
    TIME_VAR,
    SCALAR(1, T_FLOAT64, K_PARAMETER, k),
    SCALAR(2, T_FLOAT64, K_INPUT, u),
    SCALAR(3, T_FLOAT64, K_OUTPUT, y),
};
static const Var *model_vars(size_t *n) { *n = sizeof VARS / sizeof VARS[0]; return VARS; }
static void model_defaults(Model *m) { m->k = 2.0; m->u = 0.0; }
static void model_calculate(Instance *x) { x->d.m.y = x->d.m.k * x->d.m.u; }
static void model_step(Instance *x, double t, double h, bool *event) { (void)x; (void)t; (void)h; (void)event; }
static void model_event(Instance *x) { (void)x; }
