/* An undamped harmonic oscillator x'' = -w^2 x with the output amplitude = sqrt(x^2 + (v/w)^2),
 * exactly sqrt(x0^2 + (v0/w)^2) for all t; x = x0 cos(w t) + v0/w sin(w t). It asks for
 * fmi2CompletedIntegratorStep (never requesting an event). */
#define MODEL_GUID "{a3f49b20-57c1-4e8d-b6a2-1c7e0d9f3603}"
#define NR 6
#define NI 0
#define NB 0
#define NX 2
#define NZ 0
#define X_VRS {0, 2}
#define DX_VRS {1, 3}
#define X_NOMINALS {1.0, 1.0}
#include "cfmu_me.h"

#define X r[0]
#define DX r[1]
#define V r[2]
#define DV r[3]
#define W r[4]
#define AMP r[5]

static void model_defaults(Instance *c) { c->d.X = 1.0; c->d.V = 0.0; c->d.W = 2.0; }
static void model_initial(Instance *c) { (void)c; }
static void model_evaluate(Instance *c) {
    c->d.DX = c->d.V;
    c->d.DV = -c->d.W * c->d.W * c->d.X;
    c->d.AMP = sqrt(c->d.X * c->d.X + (c->d.V / c->d.W) * (c->d.V / c->d.W));
}
static void model_indicators(Instance *c, double z[]) { (void)c; (void)z; }
static int model_event(Instance *c) { (void)c; return 0; }
