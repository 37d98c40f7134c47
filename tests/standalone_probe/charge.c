/*
 * charge.c -- the test component of tests/standalone_probe (its docstring) written by hand against
 * wc_component.h: dx/dt = rate u, y = gain x, z = gain u, finished at t >= t_stop. The tables
 * list the parameters in another order than the block declares them (the shells map by name).
 * A step is exact (x is linear in t with u held): x += rate u h.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "wc_component.h"

struct wc_instance {
    double p[4];              /* gain, rate, t_stop, x0 (the order of the tables below) */
    double u, x, t, rtol;
    int initialized;
};
enum { GAIN, RATE, T_STOP, X0 };

static const char *const parameter_names[] = {"gain", "rate", "t_stop", "x0"};
static const char *const parameter_units[] = {"1", "1/s", "s", "1"};
static const double parameter_defaults[] = {3.0, 2.0, 1e9, 1.0};
static const double parameter_min[] = {-5.0, 0.0, 0.0, -100.0};
static const double parameter_max[] = {5.0, 10.0, INFINITY, 100.0};
static const int parameter_tunable[] = {0, 1, 0, 0};
static const char *const input_names[] = {"u"};
static const char *const input_units[] = {"1"};
static const double input_starts[] = {0.5};
static const char *const output_names[] = {"z", "y"};
static const char *const output_units[] = {"1", "1"};
static const int output_averaged[] = {0, 0};
static const char *const state_names[] = {"Charge.state.x"};
static const char *const state_units[] = {"1"};
static const double state_nominals[] = {1e-2};

const wc_info WC_INFO = {
    "Charge", 4, 1, 2, 1, 0,
    parameter_names, parameter_units, parameter_defaults, parameter_min, parameter_max, parameter_tunable,
    input_names, input_units, input_starts,
    output_names, output_units, output_averaged,
    state_names, state_units, state_nominals,
    0.0, sizeof(struct wc_instance),
};

void wc_reset(wc_instance *w) {
    memset(w, 0, sizeof *w);
    memcpy(w->p, parameter_defaults, sizeof w->p);
    w->u = input_starts[0];
    w->rtol = 1e-6;
}

int wc_set_parameter(wc_instance *w, int i, double v, char *msg, size_t n) {
    if (!(v >= parameter_min[i] && v <= parameter_max[i])) {
        snprintf(msg, n, "Charge: parameter '%s' = %g is outside its range", parameter_names[i], v);
        return WC_ERROR;
    }
    w->p[i] = v;
    return WC_OK;
}

double wc_get_parameter(const wc_instance *w, int i) { return w->p[i]; }
void wc_set_tolerance(wc_instance *w, double rtol) { w->rtol = rtol; }
double wc_get_tolerance(const wc_instance *w) { return w->rtol; }
double wc_get_input(const wc_instance *w, int i) { (void)i; return w->u; }
double wc_sample_period(const wc_instance *w) { (void)w; return 0.0; }

int wc_initialize(wc_instance *w, double t0, char *msg, size_t n) {
    (void)msg, (void)n;
    w->t = t0;
    w->x = w->p[X0];
    w->initialized = 1;
    return WC_OK;
}

void wc_set_input(wc_instance *w, int i, double v) {
    (void)i;
    w->u = v;
}

int wc_refresh(wc_instance *w, char *msg, size_t n) {
    (void)w, (void)msg, (void)n;
    return WC_OK;
}

double wc_get_output(const wc_instance *w, int i) { return i == 0 ? w->p[GAIN] * w->u : w->p[GAIN] * w->x; }
double wc_time(const wc_instance *w) { return w->t; }
int wc_finished(const wc_instance *w) { return w->t >= w->p[T_STOP]; }

int wc_do_step(wc_instance *w, double h, char *msg, size_t n) {
    if (!(h > 0.0 && isfinite(h))) {
        snprintf(msg, n, "step size %g must be positive and finite", h);
        return WC_ERROR;
    }
    w->x += w->p[RATE] * w->u * h;
    w->t += h;
    return WC_OK;
}

void wc_me_set_time(wc_instance *w, double t) { w->t = t; }
void wc_me_get_states(const wc_instance *w, double *x) { x[0] = w->x; }
void wc_me_set_states(wc_instance *w, const double *x) { w->x = x[0]; }

int wc_me_derivatives(wc_instance *w, double *dx, char *msg, size_t n) {
    (void)msg, (void)n;
    dx[0] = w->p[RATE] * w->u;
    return WC_OK;
}

int wc_me_event_indicators(wc_instance *w, double *g, char *msg, size_t n) {
    (void)w, (void)g, (void)msg, (void)n;
    return WC_OK;
}

int wc_me_handle_events(wc_instance *w, int *states_changed, char *msg, size_t n) {
    (void)w, (void)msg, (void)n;
    *states_changed = 0;
    return WC_OK;
}

int wc_me_completed_step(wc_instance *w, int *enter_event_mode, char *msg, size_t n) {
    (void)w, (void)msg, (void)n;
    *enter_event_mode = 0;
    return WC_OK;
}
