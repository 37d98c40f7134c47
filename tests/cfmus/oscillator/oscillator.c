/* One mass of a two-mass oscillator, coupled to the other mass through its position:
 *
 *     m x'' = -k x - kc (x - x_in) - c x'
 *
 * For the input x_in held over a step this is a damped harmonic oscillator about
 * x_eq = kc x_in / (k + kc); it is integrated exactly (closed form), so a co-simulation of two
 * of them has only the coupling error. Underdamped only (c^2 < 4 m (k + kc)). */
#define MODEL_GUID "{8c4e810f-3df3-4a00-8276-176fa3c9f002}"
#define NR 10
#define NI 1
#define NB 0
#define VR_FAULT_TIME 0
#define VR_FAULT_MODE 0
#include "cfmu.h"

#define XIN r[1]
#define X r[2]
#define V r[3]
#define M r[4]
#define K r[5]
#define KC r[6]
#define C r[7]
#define X0 r[8]
#define V0 r[9]

static void model_defaults(Instance *c) {
    c->d.r[0] = 0.0; c->d.XIN = 0.0; c->d.X = 0.0; c->d.V = 0.0;
    c->d.M = 1.0; c->d.K = 1.0; c->d.KC = 1.0; c->d.C = 0.0; c->d.X0 = 0.0; c->d.V0 = 0.0;
}
static void model_initial(Instance *c) { c->d.X = c->d.X0; c->d.V = c->d.V0; }
static void model_outputs(Instance *c) { (void)c; }
static void model_step(Instance *c, double t, double h) {
    (void)t;
    double ks = c->d.K + c->d.KC;
    double w2 = ks / c->d.M;
    double a = 0.5 * c->d.C / c->d.M;
    double wd = sqrt(w2 - a * a);
    double xeq = c->d.KC * c->d.XIN / ks;
    double y0 = c->d.X - xeq, v0 = c->d.V;
    double e = exp(-a * h), cs = cos(wd * h), sn = sin(wd * h);
    c->d.X = xeq + e * (y0 * cs + (v0 + a * y0) / wd * sn);
    c->d.V = e * (v0 * cs - (w2 * y0 + a * v0) / wd * sn);
}
static void model_nan(Instance *c) { c->d.X = NAN; }
