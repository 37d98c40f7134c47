/* Gain: y = k u, direct feedthrough, no state. */
#define MODEL_GUID "{8c4e810f-3df3-4a00-8276-176fa3c9f001}"
#define NR 4
#define NI 1
#define NB 0
#define VR_FAULT_TIME 0
#define VR_FAULT_MODE 0
#include "cfmu.h"

static void model_defaults(Instance *c) { c->d.r[0] = 0.0; c->d.r[1] = 0.0; c->d.r[2] = 0.0; c->d.r[3] = 2.0; }
static void model_initial(Instance *c) { (void)c; }
static void model_outputs(Instance *c) { c->d.r[2] = c->d.r[3] * c->d.r[1]; }
static void model_step(Instance *c, double t, double h) { (void)c; (void)t; (void)h; }
static void model_nan(Instance *c) { c->d.r[2] = NAN; }
