/*
 * The adaptive RODAS3 sub-step loop of blocks/stepper.py in C, for any model.
 *
 * Shared by blocks.native._hydraulic (hydraulic.c: the hydraulic unit's right-hand side,
 * analytic Jacobian and block-elimination solver written in C) and blocks.native._stepper
 * (stepper.c: the right-hand side, the event indicators and an analytic Jacobian called back
 * in Python, or the Jacobian by forward differences, and an LU with partial pivoting). A model
 * plugs in through Rodas3Model (function pointers on its own context); this file holds what
 * both share: the sub-step loop of Stepper._substeps (step-size guess, rejection, underflow,
 * sub-step limit, event detection), the stages of Stepper._rodas3 and Stepper._error_norm.
 *
 * Every formula is written in the Python code's floating-point operation order (left to
 * right, the same grouping, the same libm functions), so on an IEEE machine without fused
 * multiply-adds the results are bit-identical to the Python path. The contraction of
 * a * b + c into an FMA is therefore switched off below, for this file's functions and for
 * everything after the #include (the model formulas of the includer, which must not contract
 * either; x86-64 without -march has no FMA anyway, other targets do).
 *
 * The loop stops BEFORE a sub-step that would take an event indicator from > 0 to <= 0 and
 * reports it (RODAS3_EVENT): the Python stepper takes that sub-step itself, locates the event
 * and lets the block handle it. Included after <Python.h> (the extensions): a model callback
 * that fails leaves its Python exception set and the loop returns RODAS3_ERROR; the error norm
 * raises Python's ZeroDivisionError where the Python code would divide by zero. Included
 * without it (the standalone components' runtime, fmu/standalone/runtime/wc_runtime.c): plain
 * C99 and libm, the error norm's zero division returns -1 for the includer to report, and the
 * Python argument helpers at the end are left out.
 *
 * Also shared: the LU with partial pivoting of the state block of the iteration matrix and the
 * explicit solve of its quadrature rows (Stepper._lu, Stepper._solve), rodas3_lu_factor and
 * rodas3_lu_solve, used by blocks.native._stepper and the standalone runtime.
 */
#ifndef BLOCKS_NATIVE_RODAS3_H
#define BLOCKS_NATIVE_RODAS3_H

#include <math.h>
#include <string.h>

#if defined(__clang__)
#pragma clang fp contract(off)
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

/* rodas3_integrate() statuses (the integrate() statuses of both extensions, but ERROR) */
enum {
    RODAS3_ERROR = -1,      /* a model callback failed: its Python exception is set */
    RODAS3_DONE = 0,        /* reached t_end */
    RODAS3_EVENT = 1,       /* the next sub-step would cross an event indicator: not taken */
    RODAS3_UNDERFLOW = 2,   /* step size underflow */
    RODAS3_TOO_MANY = 3,    /* more than max_substeps sub-steps */
};

/* The work of one call, as blocks.stepper.StepperStats counts it. */
typedef struct {
    long substeps, rejected, rhs, jacobians;
} Counts;

/* A model for the loop: n states (the error norm's and the linear solver's) followed by
 * m - n quadrature states (feeding back nowhere), n_events event indicators (0: none).
 * The callbacks return 0, or -1 with a Python exception set. */
typedef struct {
    int n, m, n_events;
    void *ctx;
    /* f = dy/dt at (t, y), m values */
    int (*rhs)(void *ctx, double t, const double *y, double *f);
    /* J = d f / d x (m rows of n, row-major) at (t, y), f0 = f(t, y); rhs calls counted in *counts */
    int (*jacobian)(void *ctx, double t, const double *y, const double *f0, double *J, Counts *counts);
    /* prepare solve() for (I/(h/2) - J) k = r with this J (kept unchanged until the next factor) */
    void (*factor)(void *ctx, const double *J, double h);
    /* k = (I/(h/2) - J)^-1 r, m values (k and r distinct) */
    void (*solve)(void *ctx, const double *r, double *k);
    /* g = the event indicators at (t, y), n_events values */
    int (*indicators)(void *ctx, double t, const double *y, double *g);
} Rodas3Model;

/* Scratch arrays of the loop, carved from one buffer of RODAS3_WORK_DOUBLES(n, m, n_events). */
typedef struct {
    double *f0, *y_new, *err;                   /* m each */
    double *k1, *k2, *k3, *r, *y3, *y4, *f, *d12;  /* the stages, m each */
    double *J;                                  /* m rows of n */
    double *g0, *g1;                            /* n_events each */
} Rodas3Work;

#define RODAS3_WORK_DOUBLES(n, m, n_events) (11 * (m) + (m) * (n) + 2 * (n_events))

static void rodas3_work_init(Rodas3Work *w, double *buffer, int n, int m, int n_events)
{
    double **arrays[] = {&w->f0, &w->y_new, &w->err, &w->k1, &w->k2, &w->k3, &w->r, &w->y3,
                         &w->y4, &w->f, &w->d12};
    for (size_t i = 0; i < sizeof arrays / sizeof arrays[0]; i++, buffer += m)
        *arrays[i] = buffer;
    w->J = buffer;
    buffer += (size_t)m * n;
    w->g0 = buffer;
    w->g1 = buffer + n_events;
}

/* Python's max(a, b) and min(a, b) for floats (the first argument unless the second
 * compares greater / smaller, so a NaN second argument gives the first). */
static double py_max(double a, double b) { return b > a ? b : a; }
static double py_min(double a, double b) { return b < a ? b : a; }

static int all_finite(const double *y, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(y[i]))
            return 0;
    return 1;
}

/* Stepper._rodas3: one step of size h from (t, y) with f0 = w->f0 and the factors of the last
 * factor(); into w->y_new and the error estimate w->err. */
static int rodas3_step(const Rodas3Model *md, Rodas3Work *w, double t, const double *y, double h,
                       Counts *counts)
{
    int m = md->m;
    double ih = 1.0 / h;
    double c2 = 4.0 * ih;
    double c3 = (8.0 / 3.0) * ih;
    int i;
    md->solve(md->ctx, w->f0, w->k1);
    for (i = 0; i < m; i++)
        w->r[i] = w->f0[i] + c2 * w->k1[i];
    md->solve(md->ctx, w->r, w->k2);
    for (i = 0; i < m; i++)
        w->y3[i] = y[i] + 2.0 * w->k1[i];
    counts->rhs++;
    if (md->rhs(md->ctx, t + h, w->y3, w->f) < 0)
        return -1;
    for (i = 0; i < m; i++) {
        w->d12[i] = (w->k1[i] - w->k2[i]) * ih;
        w->r[i] = w->f[i] + w->d12[i];
    }
    md->solve(md->ctx, w->r, w->k3);
    for (i = 0; i < m; i++)
        w->y4[i] = w->y3[i] + w->k3[i];
    counts->rhs++;
    if (md->rhs(md->ctx, t + h, w->y4, w->f) < 0)
        return -1;
    for (i = 0; i < m; i++)
        w->r[i] = w->f[i] + w->d12[i] - c3 * w->k3[i];
    md->solve(md->ctx, w->r, w->err);
    for (i = 0; i < m; i++)
        w->y_new[i] = w->y4[i] + w->err[i];
    return 0;
}

/* Stepper._error_norm: the RMS of the scaled error over the n states (not the quadrature
 * states) into *e; -1 with ZeroDivisionError where a scale is 0 (atol 0 at a zero state). */
static int rodas3_error_norm(int n, const double *y, const double *y_new, const double *err,
                             double rtol, const double *atol, double *e)
{
    double s = 0.0;
    for (int i = 0; i < n; i++) {
        double den = atol[i] + rtol * py_max(fabs(y[i]), fabs(y_new[i]));
        if (den == 0.0) {
#ifdef Py_PYTHON_H
            PyErr_SetString(PyExc_ZeroDivisionError, "float division by zero");
#endif
            return -1;
        }
        double r = err[i] / den;
        s += r * r;
    }
    *e = sqrt(s / n);
    return 0;
}

/* An event indicator from > 0 (g0) to <= 0 (g1). */
static int rodas3_crossed(const double *g0, const double *g1, int n_events)
{
    for (int i = 0; i < n_events; i++)
        if (g0[i] > 0.0 && 0.0 >= g1[i])
            return 1;
    return 0;
}

/* Stepper._substeps' adaptive sub-step loop from *t_io toward t_end with the state x (m values,
 * updated in place at each accepted sub-step). *h_guess is the stepper's step-size guess (in:
 * as saved, <= 0 or NaN: none; out: as the Python loop leaves it). On RODAS3_EVENT, *t_io and x
 * are the start of the sub-step that would cross an indicator and *h_out its size (after any
 * rejections); on RODAS3_UNDERFLOW *h_out is the rejected size and *t_io the sub-step's start;
 * on RODAS3_TOO_MANY *t_io is the sub-step's start. The sub-step that crosses is not counted
 * as a sub-step (the Python loop takes and counts it); its work is. */
static int rodas3_integrate(const Rodas3Model *md, Rodas3Work *w, double *t_io, double *x,
                            double t_end, double *h_guess, double *h_out, double rtol,
                            const double *atol, long max_substeps, Counts *counts)
{
    int m = md->m, n_events = md->n_events;
    void *ctx = md->ctx;
    double t = *t_io;
    double span = t_end - t;
    double h = *h_guess > 0.0 ? *h_guess : span;
    double end = t_end - 1e-15 * py_max(1.0, fabs(t_end));
    long substeps = 0;
    if (n_events > 0 && md->indicators(ctx, t, x, w->g0) < 0)
        return RODAS3_ERROR;
    while (t < end) {
        h = py_min(h, t_end - t);
        if (t + h > t_end - 1e-12 * span)
            h = t_end - t;
        counts->rhs++;
        if (md->rhs(ctx, t, x, w->f0) < 0)
            return RODAS3_ERROR;
        counts->jacobians++;
        if (md->jacobian(ctx, t, x, w->f0, w->J, counts) < 0)
            return RODAS3_ERROR;
        double e;
        for (;;) {
            md->factor(ctx, w->J, h);
            if (rodas3_step(md, w, t, x, h, counts) < 0 ||
                rodas3_error_norm(md->n, x, w->y_new, w->err, rtol, atol, &e) < 0)
                return RODAS3_ERROR;
            int finite = all_finite(w->y_new, m);
            if (e <= 1.0 && finite)
                break;
            counts->rejected++;
            /* a non-finite solution shrinks hard even where its error estimate is small */
            h *= (!isfinite(e) || !finite) ? 0.2 : py_max(0.2, 0.9 * pow(e, -1.0 / 3.0));
            if (h < 1e-14 * py_max(1.0, fabs(t))) {
                *t_io = t;
                *h_out = h;
                return RODAS3_UNDERFLOW;
            }
        }
        substeps++;
        if (substeps > max_substeps) {
            *t_io = t;
            *h_out = h;
            return RODAS3_TOO_MANY;
        }
        if (n_events > 0) {
            if (md->indicators(ctx, t + h, w->y_new, w->g1) < 0)
                return RODAS3_ERROR;
            if (rodas3_crossed(w->g0, w->g1, n_events)) {
                *t_io = t;
                *h_out = h;
                return RODAS3_EVENT;       /* the sub-step is the Python stepper's to take */
            }
            memcpy(w->g0, w->g1, sizeof(double) * n_events);
        }
        counts->substeps++;
        t = t + h;
        memcpy(x, w->y_new, sizeof(double) * m);
        *h_guess = h * py_min(5.0, py_max(0.2, 0.9 * pow(py_max(e, 1e-10), -1.0 / 3.0)));
        h = *h_guess;
    }
    *t_io = t_end;
    *h_out = h;
    return RODAS3_DONE;
}

/* Stepper._lu: the LU with partial pivoting (row-major, n x n, into A and perm) of the state
 * block of I/(h/2) - J (J: at least n rows of n); a zero pivot replaced by 1e-300. */
static inline void rodas3_lu_factor(int n, const double *J, double h, double *A, int *perm)
{
    double c = 2.0 / h;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++)
            A[i * n + j] = -J[i * n + j];
        A[i * n + i] += c;
        perm[i] = i;
    }
    for (int k = 0; k < n; k++) {
        int p = k;
        double big = fabs(A[k * n + k]);
        for (int i = k + 1; i < n; i++) {
            double a = fabs(A[i * n + k]);
            if (a > big) {
                p = i;
                big = a;
            }
        }
        double *rk = A + k * n;
        if (p != k) {
            double *rp = A + p * n;
            for (int j = 0; j < n; j++) {
                double tmp = rk[j];
                rk[j] = rp[j];
                rp[j] = tmp;
            }
            int tmp = perm[k];
            perm[k] = perm[p];
            perm[p] = tmp;
        }
        double piv = rk[k];
        if (piv == 0.0)
            piv = rk[k] = 1e-300;
        double inv = 1.0 / piv;
        for (int i = k + 1; i < n; i++) {
            double *ri = A + i * n;
            double l = ri[k] * inv;
            if (l != 0.0) {
                ri[k] = l;
                for (int j = k + 1; j < n; j++)
                    ri[j] -= l * rk[j];
            } else {
                ri[k] = 0.0;
            }
        }
    }
}

/* Stepper._solve: k = (I/(h/2) - J)^-1 r (m values) with the factors of rodas3_lu_factor; the
 * m - n quadrature rows B (the rows of J below the state block) k_q / g - B k_x = r_q
 * explicitly, g = h/2 (the iteration matrix is block lower triangular). */
static inline void rodas3_lu_solve(int n, int m, const double *A, const int *perm, const double *B, double g,
                            const double *r, double *k)
{
    for (int i = 0; i < n; i++)
        k[i] = r[perm[i]];
    for (int i = 1; i < n; i++) {
        const double *ri = A + i * n;
        double s = k[i];
        for (int j = 0; j < i; j++)
            s -= ri[j] * k[j];
        k[i] = s;
    }
    for (int i = n - 1; i >= 0; i--) {
        const double *ri = A + i * n;
        double s = k[i];
        for (int j = i + 1; j < n; j++)
            s -= ri[j] * k[j];
        k[i] = s / ri[i];
    }
    for (int q = 0; q < m - n; q++) {
        const double *row = B + (size_t)q * n;
        double s = r[n + q];
        for (int j = 0; j < n; j++)
            s += row[j] * k[j];
        k[n + q] = g * s;
    }
}

/* ------------------------------------ the arguments and results of integrate() */
#ifdef Py_PYTHON_H

/* A finite float from obj, or -1 with TypeError/ValueError naming `what`. */
static int get_double(PyObject *obj, const char *what, double *out, int finite)
{
    double v = PyFloat_AsDouble(obj);
    if (v == -1.0 && PyErr_Occurred()) {
        PyErr_Format(PyExc_TypeError, "%s must be a float, not %.100s", what, Py_TYPE(obj)->tp_name);
        return -1;
    }
    if (finite && !isfinite(v)) {
        PyErr_Format(PyExc_ValueError, "%s must be finite, not %R", what, obj);
        return -1;
    }
    *out = v;
    return 0;
}

/* Item i of the list or tuple seq, which holds n items, as a double: 0, or -1 with TypeError
 * (its message in the style of an argument, "what[i] must be a float, not str", or of a
 * callback's result, "what[i] is a str, not a float"), ValueError (not finite, when asked) or
 * RuntimeError. The item is held, and seq's length checked again, across the conversion:
 * converting anything but a float may run Python code (__float__, __index__) that changes seq. */
static int seq_double(PyObject *seq, Py_ssize_t i, Py_ssize_t n, const char *what, int finite, int result,
                      double *out)
{
    PyObject *item = PySequence_Fast_GET_ITEM(seq, i);
    Py_INCREF(item);
    double v = PyFloat_Check(item) ? PyFloat_AS_DOUBLE(item) : PyFloat_AsDouble(item);
    int status = 0;
    if (v == -1.0 && PyErr_Occurred()) {
        if (result)
            PyErr_Format(PyExc_TypeError, "%s[%zd] is a %.100s, not a float", what, i, Py_TYPE(item)->tp_name);
        else
            PyErr_Format(PyExc_TypeError, "%s[%zd] must be a float, not %.100s", what, i, Py_TYPE(item)->tp_name);
        status = -1;
    } else if (PySequence_Fast_GET_SIZE(seq) != n) {
        PyErr_Format(PyExc_RuntimeError, "%s changed size while its values were read", what);
        status = -1;
    } else if (finite && !isfinite(v)) {
        PyErr_Format(PyExc_ValueError, "%s[%zd] must be finite, not %R", what, i, item);
        status = -1;
    }
    Py_DECREF(item);
    *out = v;
    return status;
}

/* n floats from a list or tuple, or -1 with TypeError/ValueError naming `what`. */
static int get_doubles(PyObject *obj, const char *what, Py_ssize_t n, double *out, int finite)
{
    if (!PyList_Check(obj) && !PyTuple_Check(obj)) {
        PyErr_Format(PyExc_TypeError, "%s must be a list or tuple of %zd floats, not %.100s", what, n,
                     Py_TYPE(obj)->tp_name);
        return -1;
    }
    Py_ssize_t len = PySequence_Fast_GET_SIZE(obj);
    if (len != n) {
        PyErr_Format(PyExc_ValueError, "%s has %zd values, expected %zd", what, len, n);
        return -1;
    }
    for (Py_ssize_t i = 0; i < n; i++)
        if (seq_double(obj, i, n, what, finite, 0, &out[i]) < 0)
            return -1;
    return 0;
}

/* An int from obj (an int or an object with __index__), or -1 with TypeError naming `what`;
 * *overflow is +1 or -1 (and *out LONG_MAX or LONG_MIN) if it does not fit a C long. */
static int get_long(PyObject *obj, const char *what, long *out, int *overflow)
{
    PyObject *index = PyNumber_Index(obj);
    long v = index != NULL ? PyLong_AsLongAndOverflow(index, overflow) : -1;
    Py_XDECREF(index);
    if (index == NULL || (v == -1 && PyErr_Occurred())) {
        PyErr_Clear();
        PyErr_Format(PyExc_TypeError, "%s must be an int, not %.100s", what, Py_TYPE(obj)->tp_name);
        return -1;
    }
    *out = *overflow > 0 ? LONG_MAX : (*overflow < 0 ? LONG_MIN : v);
    return 0;
}

static int check_nargs(const char *name, Py_ssize_t nargs, Py_ssize_t expected, const char *signature)
{
    if (nargs != expected) {
        PyErr_Format(PyExc_TypeError, "%s%s takes %zd positional arguments (%zd given)", name, signature,
                     expected, nargs);
        return -1;
    }
    return 0;
}

static PyObject *list_of(const double *v, int n)
{
    PyObject *list = PyList_New(n);
    if (list == NULL)
        return NULL;
    for (int i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(v[i]);
        if (f == NULL) {
            Py_DECREF(list);
            return NULL;
        }
        PyList_SET_ITEM(list, i, f);
    }
    return list;
}

#endif /* Py_PYTHON_H */

#endif /* BLOCKS_NATIVE_RODAS3_H */
