/*
 * wc_runtime.h -- what a generated component model (<Component>_model.c, written by
 * fmu/standalone/generate.py) and the generic runtime (wc_runtime.c) share inside the one
 * translation unit of a standalone component.
 *
 * The generated file defines the sizes below, includes this header, defines the model
 * functions declared here (the blocks' hot-path methods traced into C) and the tables, and
 * includes wc_runtime.c last. Plain C99 and libm.
 *
 * Sizes (macros of the generated file): WC_NP parameters (FMI parameter groups), WC_NC derived
 * constants (what the blocks' setup() computes), WC_NU external inputs, WC_NY component
 * outputs, WC_NX continuous states, WC_NAVG step-averaged outputs, WC_NE event indicators,
 * WC_NM memory doubles (the blocks' discrete memory, flattened), WC_NSAMPLED sampled blocks,
 * WC_NCHECK parameter range checks; WC_ANALYTIC_JACOBIAN, WC_OWN_SOLVER (0/1): the stepper's kernel
 * brings an analytic Jacobian / its own linear solver (else forward differences / the LU).
 */
#ifndef WC_RUNTIME_H
#define WC_RUNTIME_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "wc_component.h"
/* switches floating-point contraction off for everything after it (bit-identity) */
#include "rodas3.h"

#ifndef WC_ANALYTIC_JACOBIAN
#define WC_ANALYTIC_JACOBIAN 0
#endif
#ifndef WC_OWN_SOLVER
#define WC_OWN_SOLVER 0
#endif

#define WC_DIM(n) ((n) > 0 ? (n) : 1)
#define WC_NYQ (WC_NX + WC_NAVG)           /* the stepper's y: states + quadrature states */

/* the scratch of one step (part of the instance, so nothing is allocated; not state) */
#define WC_SCRATCH (RODAS3_WORK_DOUBLES(WC_NX, WC_NYQ, WC_NE) + WC_NX * WC_NX + 4 * WC_NYQ + 4 * WC_NE + 4)

struct wc_instance {
    double p[WC_DIM(WC_NP)];          /* parameter values (FMI parameter groups) */
    double c[WC_DIM(WC_NC)];          /* derived constants of the blocks' setup() */
    double u[WC_DIM(WC_NU)];          /* external inputs */
    double m[WC_DIM(WC_NM)];          /* the blocks' discrete memory */
    double m_pre[WC_DIM(WC_NM)];      /* Stepper._pre_sample_memory */
    double x[WC_DIM(WC_NX)];          /* Stepper.x */
    double y[WC_DIM(WC_NY)];          /* the outputs of the last wc_refresh */
    double averages[WC_DIM(WC_NAVG)]; /* Stepper.averages */
    double g_last[WC_DIM(WC_NE)];     /* Stepper.g_last */
    double t, h_guess, rtol;          /* Stepper.t [s], .h_guess [s], .rtol [1] */
    double sampled_at;                /* Stepper._sampled_at [s] (valid when has_sampled_at) */
    int has_sampled_at, has_pre;
    /* scratch (not state): the step's work arrays */
    double scratch[WC_SCRATCH];
    int perm[WC_DIM(WC_NX)];
    char err[256];                    /* a model error raised inside the sub-step loop */
};

/* ---- the model (generated). Each returns WC_OK or WC_ERROR with msg (the block's message). */
/* Block.setup() of every leaf, in order: w->c from w->p */
static int wcm_setup(wc_instance *w, char *msg, size_t n);
/* Block.initial_memory() into w->m and FlatSystem.initial_state() into x0 */
static int wcm_initial(wc_instance *w, double *x0, char *msg, size_t n);
/* FlatSystem.evaluate(t, x): the component outputs (averaged ones as evaluated) */
static int wcm_outputs(wc_instance *w, double t, const double *x, double *y, char *msg, size_t n);
/* the stepper's right-hand side (its kernel's, else the flattened system's): WC_NYQ values */
static int wcm_rhs(wc_instance *w, double t, const double *y, double *f, char *msg, size_t n);
/* the stepper's event indicators at the states x */
static int wcm_indicators(wc_instance *w, double t, const double *x, double *g, char *msg, size_t n);
#if WC_ANALYTIC_JACOBIAN
/* the kernel's analytic Jacobian: WC_NYQ rows of WC_NX, row-major */
static int wcm_jacobian(wc_instance *w, double t, const double *y, double *J, char *msg, size_t n);
#endif
#if WC_OWN_SOLVER
/* the kernel's solver(J, h)(r): k = (I/(h/2) - J)^-1 r */
static int wcm_solve(wc_instance *w, const double *J, double h, const double *r, double *k, char *msg, size_t n);
#endif
/* FlatSystem.derivatives and .event_indicators (Model Exchange, Stepper.initialize) */
static int wcm_derivatives(wc_instance *w, double t, const double *x, double *dx, char *msg, size_t n);
static int wcm_system_indicators(wc_instance *w, double t, const double *x, double *g, char *msg, size_t n);
/* FlatSystem.handle_event(t, x, k): the new states into xn, memory updated */
static int wcm_event(wc_instance *w, int k, double t, const double *x, double *xn, char *msg, size_t n);
/* FlatSystem.sample(t, x, [sampled leaf j]) */
static int wcm_sample(wc_instance *w, int j, double t, const double *x, char *msg, size_t n);
/* FlatSystem.finished(t) */
static int wcm_finished(const wc_instance *w, double t);
/* the sample period [s] of sampled leaf j */
static double wcm_period(const wc_instance *w, int j);

/* ---- the model's tables (generated) */
typedef struct {
    int group;                 /* the FMI parameter (index into p) */
    const char *block, *name;  /* the block and its parameter */
    const char *unit;
    int has_min, has_max;
    double min, max;
} wcm_check;

static const wcm_check wcm_checks[WC_DIM(WC_NCHECK)];
static const int wcm_averaged_outputs[WC_DIM(WC_NAVG)];   /* output index of each average */
static const char *const wcm_event_names[WC_DIM(WC_NE)];  /* "<leaf path> <event name>" */
static const char *const wcm_sampled_paths[WC_DIM(WC_NSAMPLED)];
static const double wcm_atol[WC_DIM(WC_NX)];              /* Stepper.atol */

/* ---- runtime helpers the generated code calls */
/* msg = template with every field \001k|spec\002 formatted from args[k] as Python formats it
 * (spec "": repr; "g", ".9g", ...: printf's; "+d": an int); returns WC_ERROR */
static int wc_errorf(char *msg, size_t n, const char *template_, int nargs, const double *args);
/* msg = text; returns WC_ERROR */
static int wc_fail(char *msg, size_t n, const char *text);

#endif
