/* Tolerance probe: its outputs are the arguments of the last fmi2SetupExperiment call
 * (tolerance, startTime, stopTime; tolerance_defined, stop_time_defined as 1/0), -1 before any call.
 * Its DefaultExperiment declares tolerance 1e-5 and stopTime 1.5 s. No state, no inputs.
 *
 * The shared scaffolding (cfmu.h) ignores the tolerance; its fmi2SetupExperiment is compiled under
 * the name cfmu_setup_experiment (renamed by the macro below, after fmi2Functions.h has declared
 * the real name) and called from this file's fmi2SetupExperiment. */
#define MODEL_GUID "{8c4e810f-3df3-4a00-8276-176fa3c9f0a1}"
#define NR 4
#define NI 3
#define NB 0
#define VR_FAULT_TIME 0
#define VR_FAULT_MODE 0
#include "fmi2Functions.h"
#undef fmi2SetupExperiment
#define fmi2SetupExperiment cfmu_setup_experiment
#include "cfmu.h"
#undef fmi2SetupExperiment

#define TOL r[1]
#define START r[2]
#define STOP r[3]
#define TOL_DEFINED i[1]
#define STOP_DEFINED i[2]

static void model_defaults(Instance *c) {
    c->d.r[0] = 0.0; c->d.TOL = -1.0; c->d.START = -1.0; c->d.STOP = -1.0;
    c->d.TOL_DEFINED = -1; c->d.STOP_DEFINED = -1;
}
static void model_initial(Instance *c) { (void)c; }
static void model_outputs(Instance *c) { (void)c; }
static void model_step(Instance *c, double t, double h) { (void)c; (void)t; (void)h; }
static void model_nan(Instance *c) { c->d.TOL = NAN; }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDef, fmi2Real stop) {
    Instance *x = (Instance *)c;
    x->d.TOL = tol;
    x->d.START = start;
    x->d.STOP = stop;
    x->d.TOL_DEFINED = tolDef ? 1 : 0;
    x->d.STOP_DEFINED = stopDef ? 1 : 0;
    logmsg(x, fmi2OK, "info", "fmi2SetupExperiment(toleranceDefined=%d, tolerance=%.17g, startTime=%.17g, "
           "stopTimeDefined=%d, stopTime=%.17g)", (int)tolDef, tol, start, (int)stopDef, stop);
    return cfmu_setup_experiment(c, tolDef, tol, start, stopDef, stop);
}
