/* Direct feedthrough: the output y = k u depends on the input at the same instant; the state
 * x' = u integrates the input (for u = a + b t: y = k (a + b t), x = x0 + a t + b t^2 / 2). */
#define MODEL_GUID "{c81e5a07-2d94-4b6f-8e3a-5f0b7c6d1e04}"
#define NR 5
#define NI 0
#define NB 0
#define NX 1
#define NZ 0
#define X_VRS {2}
#define DX_VRS {3}
#define X_NOMINALS {1.0}
#include "cfmu_me.h"

#define U r[0]
#define Y r[1]
#define X r[2]
#define DX r[3]
#define K r[4]

static void model_defaults(Instance *c) { c->d.U = 0.0; c->d.X = 0.0; c->d.K = 2.0; }
static void model_initial(Instance *c) { (void)c; }
static void model_evaluate(Instance *c) {
    c->d.Y = c->d.K * c->d.U;
    c->d.DX = c->d.U;
}
static void model_indicators(Instance *c, double z[]) { (void)c; (void)z; }
static int model_event(Instance *c) { (void)c; return 0; }
