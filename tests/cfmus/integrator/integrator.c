/* Integrator: der(x) = u, integrated exactly over each step for the held input (x += u h).
 * Analytic solution for a constant input u: x(t) = x0 + u (t - t0). */
#define MODEL_GUID "{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
#define NR 4
#define NI 2
#define NB 0
#define VR_FAULT_TIME 0
#define VR_FAULT_MODE 0
#include "cfmu.h"

#define U r[1]
#define X r[2]
#define X0 r[3]

static void model_defaults(Instance *c) { c->d.r[0] = 0.0; c->d.U = 1.0; c->d.X = 0.0; c->d.X0 = 0.0; }
static void model_initial(Instance *c) { c->d.X = c->d.X0; c->d.steps = 0; }
static void model_outputs(Instance *c) { c->d.i[1] = (int)c->d.steps; }
static void model_step(Instance *c, double t, double h) { (void)t; c->d.X += c->d.U * h; }
static void model_nan(Instance *c) { c->d.X = NAN; }
