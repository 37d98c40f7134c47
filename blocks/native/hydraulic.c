/*
 * blocks.native._hydraulic: the hydraulic unit's RODAS3 sub-step loop in C.
 *
 * The same computation as the Python path of blocks/stepper.py (Stepper._integrate,
 * _rodas3, _error_norm: the loop in rodas3.h, shared with blocks.native._stepper) with the
 * kernel of blocks/library/hydraulic_fast.py (HydraulicKernel.rhs, .jacobian, .solver,
 * .event_indicators) plugged into it, for the flattened
 * hydraulic unit: states y = (p_c [Pa], x_c [m], v [m/s], p_s [Pa]) followed by
 * n_avg quadrature states (time integrals [N.s] of the pack forces F_C or F_B).
 * Pressures are gauge pressures, x_c is positive toward brake pack B (see
 * blocks/library/hydraulics.py).
 *
 * Every formula is written in the Python code's floating-point operation order
 * (left to right, the same grouping, the same libm functions), so on an IEEE
 * machine without fused multiply-adds the results are bit-identical to the Python
 * path. The contraction of a * b + c into an FMA is switched off below for that
 * reason (x86-64 without -march has no FMA anyway; other targets do).
 *
 * The loop stops BEFORE a sub-step that would take an event indicator from > 0 to
 * <= 0 and reports it (status 1): the Python stepper takes that sub-step itself,
 * locates the event and lets the piston block switch its contact mode; the next
 * call continues with the new mode. Nothing of the block framework is needed
 * here: the constants come from HydraulicKernel.prepare() as one tuple, the
 * contact mode as an int per call.
 *
 * Plain C99 and the CPython API only.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

/* before any formula of this file: rodas3.h switches floating-point contraction off for
 * everything after it (bit-identity with the Python path) */
#include "rodas3.h"

/* ------------------------------------------------------------------ layout */

/* The constants tuple, in the order of CONSTANT_NAMES (HydraulicKernel.prepare builds
 * it; the kernel compares the names before it uses this module). */
enum {
    K_GIN,      /* tau CdAd sqrt(2/rho) [m3/(s Pa^0.5)]: supply -> chamber orifice */
    K_GOUT,     /* (1 - tau) CdAd sqrt(2/rho): chamber -> drain orifice */
    K_R,        /* valve's signed-root regularisation pressure [Pa] */
    K_P0V,      /* valve's drain pressure [Pa] */
    K_AC,       /* piston area A_c [m2] (chamber volume) */
    K_V0,       /* dead volume [m3] */
    K_BETA,     /* bulk modulus [Pa] */
    K_AB,       /* pressure area A_b [m2] (net of seal friction) */
    K_M,        /* piston mass [kg] */
    K_C,        /* piston damping [N.s/m] */
    K_K,        /* return spring stiffness [N/m] */
    K_X0,       /* return spring preload [m] */
    K_H,        /* free travel h_p [m] */
    K_KNON,     /* pack stiffness [N/m] */
    K_CNON,     /* pack contact damping [N.s/m] */
    K_DELTA,    /* damping ramp delta_c [m] */
    K_EPS,      /* lift-off hysteresis [m] (Piston.LIFT_OFF_HYSTERESIS) */
    K_QP,       /* pump delivery [m3/s] */
    K_CS,       /* relief coefficient K_s sqrt(2/rho) */
    K_PK,       /* relief cracking pressure [Pa] */
    K_W,        /* relief softplus width [Pa] */
    K_RS,       /* supply's signed-root regularisation pressure [Pa] */
    K_P0S,      /* supply's drain pressure [Pa] */
    K_GAIN,     /* beta / V_y [Pa/m3] */
    N_CONST
};

static const char *const CONSTANT_NAMES[N_CONST] = {
    "gin", "gout", "r", "p0v", "A_c", "V0", "beta", "A_b", "m", "c", "k", "x0", "h",
    "k_non", "c_non", "delta", "lift_off_hysteresis", "Q_p", "c_s", "p_k", "w", "rs", "p0s", "gain",
};

/* contact modes of the piston (Piston.memory["contact"]) */
enum { MODE_FREE = 0, MODE_C = 1, MODE_B = 2 };

#define N_STATES 4
#define MAX_AVG 8
#define MAX_Y (N_STATES + MAX_AVG)

typedef struct {
    double k[N_CONST];
    int mode;              /* MODE_FREE, MODE_C or MODE_B, constant over a call */
    int n_avg;             /* number of quadrature states */
    int which[MAX_AVG];    /* per quadrature state: 0 integrates F_C, 1 integrates F_B */
} Model;

/* --------------------------------------------------------------- the model */

typedef struct {
    double f_c, f_b;          /* pack reactions [N], >= 0 */
    double dfc_x, dfc_v;      /* dF_C/dx_c [N/m], dF_C/dv [N.s/m] */
    double dfb_x, dfb_v;      /* dF_B/dx_c, dF_B/dv */
} Forces;

/* HydraulicKernel._forces: the pack forces of the contact mode and their derivatives. */
static Forces pack_forces(const Model *m, double x_c, double v)
{
    const double *k = m->k;
    Forces F = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    if (m->mode == MODE_C) {
        double pen = -x_c;
        double ramp = pen / k[K_DELTA];
        double dramp = -1.0 / k[K_DELTA];
        if (ramp > 1.0) {
            ramp = 1.0;
            dramp = 0.0;
        }
        double f = k[K_KNON] * pen - k[K_CNON] * ramp * v;
        if (f > 0.0) {
            F.f_c = f;
            F.dfc_x = -k[K_KNON] - k[K_CNON] * dramp * v;
            F.dfc_v = -k[K_CNON] * ramp;
        }
    } else if (m->mode == MODE_B) {
        double pen = x_c - k[K_H];
        double ramp = pen / k[K_DELTA];
        double dramp = 1.0 / k[K_DELTA];
        if (ramp > 1.0) {
            ramp = 1.0;
            dramp = 0.0;
        }
        double f = k[K_KNON] * pen + k[K_CNON] * ramp * v;
        if (f > 0.0) {
            F.f_b = f;
            F.dfb_x = k[K_KNON] + k[K_CNON] * dramp * v;
            F.dfb_v = k[K_CNON] * ramp;
        }
    }
    return F;
}

/* hydraulic_fast._ss: d (d^2 + r^2)^(-1/4) and its derivative (d^2/2 + r^2) (d^2 + r^2)^(-5/4). */
static double signed_root(double d, double r, double *deriv)
{
    double q = d * d + r * r;
    double root4 = sqrt(sqrt(q));
    *deriv = (0.5 * d * d + r * r) / (q * root4);
    return d / root4;
}

/* HydraulicKernel._relief: the relief flow Q_s(p_s) [m3/s]; its derivative into *dq if not NULL. */
static double relief_flow(const Model *m, double p_s, double *dq)
{
    const double *k = m->k;
    double w = k[K_W];
    double xr = p_s - k[K_PK];
    double z = xr / w;
    double sp, dsp;
    if (z > 30.0) {
        sp = xr;
        dsp = 1.0;
    } else if (z < -30.0) {
        double e = exp(z);
        sp = w * e;
        dsp = e;
    } else {
        double e = exp(z);
        sp = w * log1p(e);
        dsp = e / (1.0 + e);
    }
    double dss;
    double ss = signed_root(p_s - k[K_P0S], k[K_RS], &dss);
    if (dq != NULL)
        *dq = k[K_CS] * (dsp * ss + sp * dss);
    return k[K_CS] * sp * ss;
}

/* HydraulicKernel.rhs: f = dy/dt (4 states, then the averaged pack forces). */
static void rhs(const Model *m, const double *y, double *f)
{
    const double *k = m->k;
    double p_c = y[0], x_c = y[1], v = y[2], p_s = y[3];
    double r = k[K_R];
    double d_in = p_s - p_c;
    double q_in = k[K_GIN] * (d_in / sqrt(sqrt(d_in * d_in + r * r)));
    double d_out = p_c - k[K_P0V];
    double q_out = k[K_GOUT] * (d_out / sqrt(sqrt(d_out * d_out + r * r)));
    double q_c = q_in - q_out;
    double a = k[K_AC];
    double dp_c = k[K_BETA] / (k[K_V0] + a * x_c) * (q_c - a * v);
    Forces F = pack_forces(m, x_c, v);
    double force = p_c * k[K_AB] - k[K_C] * v - k[K_K] * (k[K_X0] + x_c) + F.f_c - F.f_b;
    double q_s = relief_flow(m, p_s, NULL);
    f[0] = dp_c;
    f[1] = v;
    f[2] = force / k[K_M];
    f[3] = k[K_GAIN] * (k[K_QP] - q_in - q_s);
    for (int i = 0; i < m->n_avg; i++)
        f[N_STATES + i] = m->which[i] ? F.f_b : F.f_c;
}

/* HydraulicKernel.jacobian: J[i][j] = d f_i / d y_j over the 4 states, 4 + n_avg rows. */
static void jacobian(const Model *m, const double *y, double J[MAX_Y][N_STATES])
{
    const double *k = m->k;
    double p_c = y[0], x_c = y[1], v = y[2], p_s = y[3];
    double r = k[K_R];
    double dss_in, dss_out;
    double ss_in = signed_root(p_s - p_c, r, &dss_in);
    double ss_out = signed_root(p_c - k[K_P0V], r, &dss_out);
    double q_in = k[K_GIN] * ss_in;
    double dqin = k[K_GIN] * dss_in;          /* d q_in / d p_s = - d q_in / d p_c */
    double q_c = q_in - k[K_GOUT] * ss_out;
    double dqc_dpc = -dqin - k[K_GOUT] * dss_out;
    double a = k[K_AC];
    double vol = k[K_V0] + a * x_c;
    double cb = k[K_BETA] / vol;
    J[0][0] = cb * dqc_dpc;
    J[0][1] = -cb * a / vol * (q_c - a * v);
    J[0][2] = -cb * a;
    J[0][3] = cb * dqin;
    J[1][0] = 0.0;
    J[1][1] = 0.0;
    J[1][2] = 1.0;
    J[1][3] = 0.0;
    Forces F = pack_forces(m, x_c, v);
    double im = 1.0 / k[K_M];
    J[2][0] = k[K_AB] * im;
    J[2][1] = (-k[K_K] + F.dfc_x - F.dfb_x) * im;
    J[2][2] = (-k[K_C] + F.dfc_v - F.dfb_v) * im;
    J[2][3] = 0.0;
    double dqs;
    relief_flow(m, p_s, &dqs);
    double g = k[K_GAIN];
    J[3][0] = g * dqin;
    J[3][1] = 0.0;
    J[3][2] = 0.0;
    J[3][3] = g * (-dqin - dqs);
    for (int i = 0; i < m->n_avg; i++) {
        double *row = J[N_STATES + i];
        row[0] = 0.0;
        row[1] = m->which[i] ? F.dfb_x : F.dfc_x;
        row[2] = m->which[i] ? F.dfb_v : F.dfc_v;
        row[3] = 0.0;
    }
}

/* Piston.event_indicators: (pack_C, pack_B); an event is a crossing from > 0 to <= 0. */
static void indicators(const Model *m, const double *y, double g[2])
{
    const double *k = m->k;
    double x_c = y[1];
    double eps = k[K_EPS];
    g[0] = m->mode == MODE_C ? eps - x_c : x_c;
    g[1] = m->mode == MODE_B ? x_c - k[K_H] + eps : k[K_H] - x_c;
}

/* ------------------------------------------------------ the linear solver */

/* HydraulicKernel.solver: the factors of (I/(h/2) - J) by block elimination. */
typedef struct {
    double ic, g;                      /* h/2 (as 1/c) and h/2 (as 0.5 h) */
    double j01, j03, j20, j21, j30;
    double e, id0, id2, id3;
    double quad[MAX_AVG][2];           /* d(quadrature row)/d(x_c, v) */
    int n_avg;
} Solver;

static void factor(const double J[MAX_Y][N_STATES], int n_avg, double h, Solver *S)
{
    double c = 2.0 / h;
    S->ic = 1.0 / c;
    S->g = 0.5 * h;
    double j00 = J[0][0], j02 = J[0][2], j22 = J[2][2], j33 = J[3][3];
    S->j01 = J[0][1];
    S->j03 = J[0][3];
    S->j20 = J[2][0];
    S->j21 = J[2][1];
    S->j30 = J[3][0];
    S->id3 = 1.0 / (c - j33);
    S->id2 = 1.0 / (c - j22 - S->j21 * S->ic);
    S->e = S->j01 * S->ic + j02;
    S->id0 = 1.0 / (c - j00 - S->j03 * S->j30 * S->id3 - S->e * S->j20 * S->id2);
    S->n_avg = n_avg;
    for (int i = 0; i < n_avg; i++) {
        S->quad[i][0] = J[N_STATES + i][1];
        S->quad[i][1] = J[N_STATES + i][2];
    }
}

/* k = (I/(h/2) - J)^-1 r */
static void solve(const Solver *S, const double *r, double *k)
{
    double ic = S->ic;
    double r0 = r[0], r1 = r[1], r2 = r[2], r3 = r[3];
    double s2 = r2 + S->j21 * r1 * ic;
    double k0 = (r0 + S->j01 * r1 * ic + S->e * s2 * S->id2 + S->j03 * r3 * S->id3) * S->id0;
    double k2 = (s2 + S->j20 * k0) * S->id2;
    double k1 = (r1 + k2) * ic;
    double k3 = (r3 + S->j30 * k0) * S->id3;
    k[0] = k0;
    k[1] = k1;
    k[2] = k2;
    k[3] = k3;
    for (int i = 0; i < S->n_avg; i++)
        k[N_STATES + i] = S->g * (r[N_STATES + i] + S->quad[i][0] * k1 + S->quad[i][1] * k2);
}

/* ------------------------------------------------ the model for the shared loop */

/* The model and the factors of its iteration matrix, the context of the Rodas3Model. */
typedef struct {
    Model model;
    Solver solver;
} Unit;

/* The right-hand side, Jacobian and indicators of the hydraulic unit do not depend on t (the
 * inputs are held over a step) and cannot fail. */
static int unit_rhs(void *ctx, double t, const double *y, double *f)
{
    (void)t;
    rhs(&((Unit *)ctx)->model, y, f);
    return 0;
}

static int unit_jacobian(void *ctx, double t, const double *y, const double *f0, double *J, Counts *counts)
{
    (void)t, (void)f0, (void)counts;
    jacobian(&((Unit *)ctx)->model, y, (double (*)[N_STATES])J);
    return 0;
}

static void unit_factor(void *ctx, const double *J, double h)
{
    Unit *u = ctx;
    factor((const double (*)[N_STATES])J, u->model.n_avg, h, &u->solver);
}

static void unit_solve(void *ctx, const double *r, double *k)
{
    solve(&((Unit *)ctx)->solver, r, k);
}

static int unit_indicators(void *ctx, double t, const double *y, double *g)
{
    (void)t;
    indicators(&((Unit *)ctx)->model, y, g);
    return 0;
}

/* Stepper._integrate's sub-step loop (rodas3.h) for the hydraulic unit m, x of 4 + n_avg values. */
static int integrate_loop(const Model *m, double *t_io, double *x, double t_end, double *h_guess,
                          double *h_out, double rtol, const double *atol, long max_substeps,
                          Counts *counts)
{
    Unit unit = {.model = *m};
    Rodas3Model md = {N_STATES, N_STATES + m->n_avg, 2, &unit,
                      unit_rhs, unit_jacobian, unit_factor, unit_solve, unit_indicators};
    double buffer[RODAS3_WORK_DOUBLES(N_STATES, MAX_Y, 2)];
    Rodas3Work w;
    rodas3_work_init(&w, buffer, md.n, md.m, md.n_events);
    return rodas3_integrate(&md, &w, t_io, x, t_end, h_guess, h_out, rtol, atol, max_substeps, counts);
}

/* ------------------------------------------------------------ argument parsing */

/* The model from (constants: tuple of N_CONST floats, mode: 0/1/2, which: tuple of 0/1). */
static int get_model(PyObject *constants, PyObject *mode, PyObject *which, Model *m)
{
    if (!PyTuple_Check(constants)) {
        PyErr_Format(PyExc_TypeError, "constants must be a tuple of %d floats, not %.100s", N_CONST,
                     Py_TYPE(constants)->tp_name);
        return -1;
    }
    if (get_doubles(constants, "constants", N_CONST, m->k, 0) < 0)
        return -1;
    long md;
    int overflow;
    if (get_long(mode, "mode", &md, &overflow) < 0)
        return -1;
    if (md != MODE_FREE && md != MODE_C && md != MODE_B) {
        PyErr_Format(PyExc_ValueError, "mode must be 0 (free), 1 (C) or 2 (B), not %ld", md);
        return -1;
    }
    m->mode = (int)md;
    if (!PyTuple_Check(which)) {
        PyErr_Format(PyExc_TypeError, "which must be a tuple of ints (0: F_C, 1: F_B), not %.100s",
                     Py_TYPE(which)->tp_name);
        return -1;
    }
    Py_ssize_t n_avg = PyTuple_GET_SIZE(which);
    if (n_avg > MAX_AVG) {
        PyErr_Format(PyExc_ValueError, "which has %zd averaged outputs, at most %d are supported", n_avg,
                     MAX_AVG);
        return -1;
    }
    m->n_avg = (int)n_avg;
    for (Py_ssize_t i = 0; i < n_avg; i++) {
        long w;
        char name[32];
        snprintf(name, sizeof name, "which[%zd]", i);
        if (get_long(PyTuple_GET_ITEM(which, i), name, &w, &overflow) < 0)
            return -1;
        if (w != 0 && w != 1) {
            PyErr_Format(PyExc_ValueError, "which[%zd] must be 0 (F_C) or 1 (F_B), not %ld", i, w);
            return -1;
        }
        m->which[i] = (int)w;
    }
    return 0;
}

/* ------------------------------------------------------------------ exported */

#define INTEGRATE_SIGNATURE \
    "(constants, mode, which, t, y, t_end, h_guess, rtol, atol, max_substeps)"

PyDoc_STRVAR(integrate_doc,
"integrate" INTEGRATE_SIGNATURE "\n--\n\n"
"Adaptive RODAS3 sub-steps from t toward t_end [s] with the inputs held, as the Python loop\n"
"of blocks.stepper.Stepper._integrate does with HydraulicKernel.\n\n"
"constants: tuple in the order of CONSTANT_NAMES (HydraulicKernel.prepare); mode: the\n"
"piston's contact mode (MODES); which: per averaged output 0 (F_C) or 1 (F_B); y: the 4\n"
"states and len(which) quadrature states; h_guess: the stepper's step-size guess [s] (<= 0 or\n"
"NaN: none, the first sub-step tries the whole span); rtol >= 0; atol: the 4 states' absolute\n"
"tolerances; max_substeps >= 0: limit of sub-steps (an int too large for C: no limit).\n\n"
"Returns (status, t, y, h, h_guess, n_substeps, n_rejected, n_rhs, n_jacobians): status 0\n"
"reached t_end (t == t_end); 1: the next sub-step, of size h, would take an event indicator\n"
"from > 0 to <= 0: t and y are its start, not taken; 2: step size underflow at t (h the\n"
"rejected size); 3: more than max_substeps sub-steps at t. h_guess is the updated guess,\n"
"n_substeps the sub-steps taken (accepted and not announced), the counts are of this call.");

static PyObject *py_integrate(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Model m;
    double t, t_end, h_guess, rtol, h, x[MAX_Y], atol[N_STATES];
    long max_substeps;
    int overflow;
    (void)self;
    if (check_nargs("integrate", nargs, 10, INTEGRATE_SIGNATURE) < 0 ||
        get_model(args[0], args[1], args[2], &m) < 0 ||
        get_double(args[3], "t", &t, 1) < 0 ||
        get_doubles(args[4], "y", N_STATES + m.n_avg, x, 0) < 0 ||
        get_double(args[5], "t_end", &t_end, 1) < 0 ||
        get_double(args[6], "h_guess", &h_guess, 0) < 0 ||      /* as the Python loop: any value */
        get_double(args[7], "rtol", &rtol, 1) < 0 ||
        get_doubles(args[8], "atol", N_STATES, atol, 1) < 0 ||
        get_long(args[9], "max_substeps", &max_substeps, &overflow) < 0)
        return NULL;
    if (rtol < 0.0 || max_substeps < 0) {
        PyErr_SetString(PyExc_ValueError, rtol < 0.0 ? "rtol must be >= 0" : "max_substeps must be >= 0");
        return NULL;
    }
    Counts counts = {0, 0, 0, 0};
    int status = integrate_loop(&m, &t, x, t_end, &h_guess, &h, rtol, atol, max_substeps, &counts);
    if (status == RODAS3_ERROR)
        return NULL;                  /* a zero error scale: ZeroDivisionError, as in Python */
    PyObject *y = list_of(x, N_STATES + m.n_avg);
    if (y == NULL)
        return NULL;
    return Py_BuildValue("(idNddllll)", status, t, y, h, h_guess, counts.substeps, counts.rejected,
                         counts.rhs, counts.jacobians);
}

/* The pieces, for the tests against the Python kernel. */

static PyObject *py_rhs(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Model m;
    double y[MAX_Y], f[MAX_Y];
    (void)self;
    if (check_nargs("_rhs", nargs, 4, "(constants, mode, which, y)") < 0 ||
        get_model(args[0], args[1], args[2], &m) < 0 ||
        get_doubles(args[3], "y", N_STATES + m.n_avg, y, 0) < 0)
        return NULL;
    rhs(&m, y, f);
    return list_of(f, N_STATES + m.n_avg);
}

static PyObject *py_jacobian(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Model m;
    double y[MAX_Y], J[MAX_Y][N_STATES];
    (void)self;
    if (check_nargs("_jacobian", nargs, 4, "(constants, mode, which, y)") < 0 ||
        get_model(args[0], args[1], args[2], &m) < 0 ||
        get_doubles(args[3], "y", N_STATES + m.n_avg, y, 0) < 0)
        return NULL;
    jacobian(&m, y, J);
    int n = N_STATES + m.n_avg;
    PyObject *rows = PyList_New(n);
    if (rows == NULL)
        return NULL;
    for (int i = 0; i < n; i++) {
        PyObject *row = list_of(J[i], N_STATES);
        if (row == NULL) {
            Py_DECREF(rows);
            return NULL;
        }
        PyList_SET_ITEM(rows, i, row);
    }
    return rows;
}

static PyObject *py_indicators(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Model m;
    double y[MAX_Y], g[2];
    (void)self;
    if (check_nargs("_indicators", nargs, 4, "(constants, mode, which, y)") < 0 ||
        get_model(args[0], args[1], args[2], &m) < 0 ||
        get_doubles(args[3], "y", N_STATES + m.n_avg, y, 0) < 0)
        return NULL;
    indicators(&m, y, g);
    return list_of(g, 2);
}

static PyObject *py_solve(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Model m;
    double y[MAX_Y], r[MAX_Y], k[MAX_Y], J[MAX_Y][N_STATES], h;
    Solver S;
    (void)self;
    if (check_nargs("_solve", nargs, 6, "(constants, mode, which, y, h, r)") < 0 ||
        get_model(args[0], args[1], args[2], &m) < 0 ||
        get_doubles(args[3], "y", N_STATES + m.n_avg, y, 0) < 0 ||
        get_double(args[4], "h", &h, 1) < 0 ||
        get_doubles(args[5], "r", N_STATES + m.n_avg, r, 0) < 0)
        return NULL;
    jacobian(&m, y, J);
    factor((const double (*)[N_STATES])J, m.n_avg, h, &S);
    solve(&S, r, k);
    return list_of(k, N_STATES + m.n_avg);
}

static PyMethodDef methods[] = {
    {"integrate", (PyCFunction)(void (*)(void))py_integrate, METH_FASTCALL, integrate_doc},
    {"_rhs", (PyCFunction)(void (*)(void))py_rhs, METH_FASTCALL,
     "_rhs(constants, mode, which, y) -> dy/dt (HydraulicKernel.rhs), for tests."},
    {"_jacobian", (PyCFunction)(void (*)(void))py_jacobian, METH_FASTCALL,
     "_jacobian(constants, mode, which, y) -> rows of d(dy/dt)/dx (HydraulicKernel.jacobian), for tests."},
    {"_indicators", (PyCFunction)(void (*)(void))py_indicators, METH_FASTCALL,
     "_indicators(constants, mode, which, y) -> [pack_C, pack_B] (Piston.event_indicators), for tests."},
    {"_solve", (PyCFunction)(void (*)(void))py_solve, METH_FASTCALL,
     "_solve(constants, mode, which, y, h, r) -> k solving (I/(h/2) - J(y)) k = r "
     "(HydraulicKernel.solver), for tests."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_hydraulic",
    "The hydraulic unit's RODAS3 sub-step loop in C (see blocks/native/__init__.py).",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__hydraulic(void)
{
    PyObject *mod = PyModule_Create(&module);
    if (mod == NULL)
        return NULL;
    PyObject *names = PyTuple_New(N_CONST);
    if (names == NULL)
        goto fail;
    for (int i = 0; i < N_CONST; i++) {
        PyObject *s = PyUnicode_FromString(CONSTANT_NAMES[i]);
        if (s == NULL) {
            Py_DECREF(names);
            goto fail;
        }
        PyTuple_SET_ITEM(names, i, s);
    }
    if (PyModule_AddObject(mod, "CONSTANT_NAMES", names) < 0) {
        Py_DECREF(names);
        goto fail;
    }
    PyObject *modes = Py_BuildValue("{sisisi}", "free", MODE_FREE, "C", MODE_C, "B", MODE_B);
    if (modes == NULL || PyModule_AddObject(mod, "MODES", modes) < 0) {
        Py_XDECREF(modes);
        goto fail;
    }
    if (PyModule_AddIntConstant(mod, "MAX_AVERAGED", MAX_AVG) < 0)
        goto fail;
    return mod;
fail:
    Py_DECREF(mod);
    return NULL;
}
