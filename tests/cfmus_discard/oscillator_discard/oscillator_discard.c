/* The oscillator of tests/cfmus/oscillator (one mass of a two-mass oscillator, integrated exactly
 * over each step with its input held) that discards any step longer than its parameter h_max [s]:
 * fmi2DoStep returns fmi2Discard (without fmi2Terminated) and leaves its state as it was, as a
 * solver-based FMU does when it cannot complete the step. The header's fmi2DoStep is kept under
 * the name cfmu_do_step and called for the steps it accepts. */
#define MODEL_GUID "{3f0b6a52-9d1e-4c07-a1f4-6b2d5e8c7a10}"
#define NR 11
#define NI 1
#define NB 0
#define VR_FAULT_TIME 0
#define VR_FAULT_MODE 0
#include "fmi2Functions.h"
#undef fmi2DoStep
#define fmi2DoStep cfmu_do_step
#include "cfmu.h"
#undef fmi2DoStep
#define fmi2DoStep fmi2FullName(fmi2DoStep)

#define XIN r[1]
#define X r[2]
#define V r[3]
#define M r[4]
#define K r[5]
#define KC r[6]
#define C r[7]
#define X0 r[8]
#define V0 r[9]
#define HMAX r[10]

static void model_defaults(Instance *c) {
    c->d.r[0] = 0.0; c->d.XIN = 0.0; c->d.X = 0.0; c->d.V = 0.0;
    c->d.M = 1.0; c->d.K = 1.0; c->d.KC = 1.0; c->d.C = 0.0; c->d.X0 = 0.0; c->d.V0 = 0.0; c->d.HMAX = 1e300;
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

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Instance *x = (Instance *)c;
    if (x->d.state == ST_STEP && !x->d.terminated && h > x->d.HMAX * (1.0 + 1e-12)) {
        logmsg(x, fmi2Discard, "discard", "step of %.9g s from t=%.9g longer than h_max %.9g s", h, t, x->d.HMAX);
        return fmi2Discard;
    }
    return cfmu_do_step(c, t, h, noSetPrior);
}
