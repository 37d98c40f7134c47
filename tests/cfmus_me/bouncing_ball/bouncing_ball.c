/* A bouncing ball (state event):
 *
 *     h' = v,   v' = -g;   at h = 0 with v < 0:  v := -e v, h := 0, bounces += 1
 *
 * The event indicator is the height h. A bounce that leaves the ball slower than v_min puts it to
 * rest (h = v = 0, no gravity, no further events). From h(0) = h0, v(0) = 0 the k-th bounce is at
 * T_1 = sqrt(2 h0 / g), T_{k+1} = T_k + 2 e^k sqrt(2 g h0) / g. */
#define MODEL_GUID "{5b1c6f3e-8a62-4c0d-9f7b-2e9d4a1b7c01}"
#define NR 7
#define NI 1
#define NB 1
#define NX 2
#define NZ 1
#define X_VRS {0, 2}
#define DX_VRS {1, 3}
#define X_NOMINALS {1.0, 1.0}
#include "cfmu_me.h"

#define H r[0]
#define DH r[1]
#define V r[2]
#define DV r[3]
#define G r[4]
#define E r[5]
#define VMIN r[6]
#define BOUNCES i[0]
#define RESTING b[0]

static void model_defaults(Instance *c) {
    c->d.H = 1.0; c->d.V = 0.0; c->d.G = 9.81; c->d.E = 0.8; c->d.VMIN = 0.1;
    c->d.BOUNCES = 0; c->d.RESTING = 0;
}
static void model_initial(Instance *c) { (void)c; }
static void model_evaluate(Instance *c) {
    c->d.DH = c->d.V;
    c->d.DV = c->d.RESTING ? 0.0 : -c->d.G;
}
static void model_indicators(Instance *c, double z[]) { z[0] = c->d.RESTING ? 1.0 : c->d.H; }
static int model_event(Instance *c) {
    if (c->d.RESTING || !(c->d.H <= 0.0 && c->d.V < 0.0)) return 0;
    c->d.BOUNCES += 1;
    c->d.H = 0.0;
    c->d.V = -c->d.E * c->d.V;
    if (c->d.V < c->d.VMIN) { c->d.V = 0.0; c->d.RESTING = 1; }
    return 1;
}
