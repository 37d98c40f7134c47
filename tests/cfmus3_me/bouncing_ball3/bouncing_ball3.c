/* A bouncing ball (state event), the FMI 3.0 twin of tests/cfmus_me/bouncing_ball:
 *
 *     h' = v,   v' = -g;   at h = 0 with v < 0:  v := -e v, h := 0, bounces += 1
 *
 * The event indicator z is the height h. A bounce that leaves the ball slower than v_min puts it
 * to rest (h = v = 0, no gravity, z = 1: no further events). From h(0) = h0, v(0) = 0 the k-th
 * bounce is at T_1 = sqrt(2 h0 / g), T_{k+1} = T_k + 2 e^k sqrt(2 g h0) / g. */
#include <stdint.h>
#include <stdbool.h>
#define MODEL_TOKEN "{c2b7e0a4-3f19-4d6b-8e21-5a9d0c3f3e01}"
typedef struct { double h, der_h, v, der_v, g, e, v_min, z; int32_t bounces; bool resting; } Model;
#define NX 2
#define NZ 1
#define X_VRS {1, 3}
#define DX_VRS {2, 4}
#define X_NOMINALS {1.0, 1.0}
#define Z_VRS {8}
#include "cfmu3_me.h"

static const Var VARS[] = {
    TIME_VAR,
    SCALAR(1, T_FLOAT64, K_STATE, h),
    SCALAR(2, T_FLOAT64, K_CALCULATED, der_h),
    SCALAR(3, T_FLOAT64, K_STATE, v),
    SCALAR(4, T_FLOAT64, K_CALCULATED, der_v),
    SCALAR(5, T_FLOAT64, K_PARAMETER, g),
    SCALAR(6, T_FLOAT64, K_PARAMETER, e),
    SCALAR(7, T_FLOAT64, K_PARAMETER, v_min),
    SCALAR(8, T_FLOAT64, K_CALCULATED, z),
    SCALAR(9, T_INT32, K_EXACT, bounces),
    SCALAR(10, T_BOOLEAN, K_EXACT, resting),
};
static const Var *model_vars(size_t *n) { *n = sizeof VARS / sizeof VARS[0]; return VARS; }
static void model_defaults(Model *m) {
    m->h = 1.0; m->v = 0.0; m->g = 9.81; m->e = 0.8; m->v_min = 0.1; m->bounces = 0; m->resting = false;
}
static void model_initial(Instance *x) { (void)x; }
static void model_evaluate(Instance *x) {
    Model *m = &x->d.m;
    m->der_h = m->v;
    m->der_v = m->resting ? 0.0 : -m->g;
    m->z = m->resting ? 1.0 : m->h;
}
static int model_event(Instance *x) {
    Model *m = &x->d.m;
    if (m->resting || !(m->h <= 0.0 && m->v < 0.0)) return 0;
    m->bounces += 1;
    m->h = 0.0;
    m->v = -m->e * m->v;
    if (m->v < m->v_min) { m->v = 0.0; m->resting = true; }
    return 1;
}
