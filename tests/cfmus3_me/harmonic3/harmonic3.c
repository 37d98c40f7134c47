/* An undamped harmonic oscillator x'' = -w^2 x, the FMI 3.0 twin of tests/cfmus_me/harmonic, with
 * the output amplitude = sqrt(x^2 + (v/w)^2), exactly sqrt(x0^2 + (v0/w)^2) for all t;
 * x = x0 cos(w t) + v0/w sin(w t). It asks for fmi3CompletedIntegratorStep (never requesting an
 * event). */
#include <stdint.h>
#include <stdbool.h>
#define MODEL_TOKEN "{c2b7e0a4-3f19-4d6b-8e21-5a9d0c3f3e02}"
typedef struct { double x, der_x, v, der_v, w, amplitude; } Model;
#define NX 2
#define NZ 0
#define X_VRS {1, 3}
#define DX_VRS {2, 4}
#define X_NOMINALS {1.0, 1.0}
#define Z_VRS {}
#include "cfmu3_me.h"

static const Var VARS[] = {
    TIME_VAR,
    SCALAR(1, T_FLOAT64, K_STATE, x),
    SCALAR(2, T_FLOAT64, K_CALCULATED, der_x),
    SCALAR(3, T_FLOAT64, K_STATE, v),
    SCALAR(4, T_FLOAT64, K_CALCULATED, der_v),
    SCALAR(5, T_FLOAT64, K_PARAMETER, w),
    SCALAR(6, T_FLOAT64, K_CALCULATED, amplitude),
};
static const Var *model_vars(size_t *n) { *n = sizeof VARS / sizeof VARS[0]; return VARS; }
static void model_defaults(Model *m) { m->x = 1.0; m->v = 0.0; m->w = 2.0; }
static void model_initial(Instance *x) { (void)x; }
static void model_evaluate(Instance *x) {
    Model *m = &x->d.m;
    m->der_x = m->v;
    m->der_v = -m->w * m->w * m->x;
    m->amplitude = sqrt(m->x * m->x + (m->v / m->w) * (m->v / m->w));
}
static int model_event(Instance *x) { (void)x; return 0; }
