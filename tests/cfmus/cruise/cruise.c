/* Speed controller in SI units (the consumer of the vehicle's rpm and km/h outputs):
 *     torque = torque_offset + kp (speed_setpoint - vehicle_speed) - kd shaft_speed
 * direct feedthrough, no state. */
#define MODEL_GUID "{8c4e810f-3df3-4a00-8276-176fa3c9f004}"
#define NR 8
#define NI 1
#define NB 0
#define VR_FAULT_TIME 0
#define VR_FAULT_MODE 0
#include "cfmu.h"

static void model_defaults(Instance *c) {
    c->d.r[0] = 0.0; c->d.r[1] = 0.0; c->d.r[2] = 0.0; c->d.r[3] = 0.0;
    c->d.r[4] = 8.0; c->d.r[5] = 2000.0; c->d.r[6] = 0.5; c->d.r[7] = 116.92307692307692;
}
static void model_initial(Instance *c) { (void)c; }
static void model_outputs(Instance *c) {
    c->d.r[3] = c->d.r[7] + c->d.r[5] * (c->d.r[4] - c->d.r[2]) - c->d.r[6] * c->d.r[1];
}
static void model_step(Instance *c, double t, double h) { (void)c; (void)t; (void)h; }
static void model_nan(Instance *c) { c->d.r[3] = NAN; }
