/*
 * blocks.native._stepper: the generic RODAS3 sub-step loop of blocks/stepper.py in C.
 *
 * Stepper._integrate's adaptive sub-steps (the loop in rodas3.h, shared with
 * blocks.native._hydraulic) for any model whose right-hand side and event indicators are
 * Python callables (a kernel's rhs / event_indicators or the flattened system's): only the
 * model is called back; the Jacobian by the forward differences of Stepper._jacobian (or the
 * kernel's analytic jacobian callable), the LU with partial pivoting of the state block of the
 * iteration matrix and the explicit solve of its quadrature rows (Stepper._lu, ._solve), the
 * stages, the error norm and the step-size control run here. Every formula is written in the
 * Python code's floating-point operation order with FMA contraction off, so the results are
 * bit-identical to the Python path (x86-64).
 *
 * The status protocol is the hydraulic one (Kernel.native_integrate): the loop stops BEFORE a
 * sub-step that would take an indicator from > 0 to <= 0 and the Python loop takes that one
 * (locating and handling the event). The counts returned leave out the work of that announced
 * sub-step (its rhs, Jacobian and two stage right-hand sides), which the Python loop redoes and
 * counts, so the stepper's statistics are those of the Python path. An exception raised in a
 * callback propagates unchanged (the counts of that call are lost with it).
 *
 * Plain C99 and the CPython API only.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

/* before any formula of this file: rodas3.h switches floating-point contraction off for
 * everything after it (bit-identity with the Python path) */
#include "rodas3.h"

/* the calling convention of integrate(); blocks/native/__init__.py checks it before use */
#define API_VERSION 1

/* --------------------------------------------------------------- the model */

/* The callables and the scratch memory of one integrate() call (the Rodas3Model context). */
typedef struct {
    PyObject *rhs;           /* rhs(t, y) -> m floats */
    PyObject *jacobian;      /* jacobian(t, y) -> m rows of n floats, or NULL: differences */
    PyObject *indicators;    /* event_indicators(t, y) -> n_events floats, or NULL: none */
    int n, m, n_events;
    const double *scale;     /* n typical magnitudes of the states, for the differences */
    double *yp, *fp;         /* m each: a perturbed state and its right-hand side */
    double *A;               /* n * n: the LU factors of the state block, row-major */
    int *perm;               /* n: the row permutation of the LU */
    const double *B;         /* the quadrature rows of the factored Jacobian (m - n rows of n) */
    double g;                /* h/2 of the factored matrix */
} Driver;

/* fn(t, [y...]) as a new reference, or NULL with the callable's exception. */
static PyObject *call_model(PyObject *fn, double t, const double *y, int m)
{
    PyObject *args[2];
    args[0] = PyFloat_FromDouble(t);
    if (args[0] == NULL)
        return NULL;
    args[1] = list_of(y, m);
    if (args[1] == NULL) {
        Py_DECREF(args[0]);
        return NULL;
    }
    PyObject *result = PyObject_Vectorcall(fn, args, 2, NULL);
    Py_DECREF(args[0]);
    Py_DECREF(args[1]);
    return result;
}

/* The n floats of a callable's result (any sequence), or -1 with TypeError/ValueError naming
 * `what`. Ints and float subclasses (numpy.float64) convert exactly as Python's arithmetic does. */
static int values_of(PyObject *result, const char *what, int n, double *out)
{
    PyObject *seq = PySequence_Fast(result, "");
    if (seq == NULL) {
        PyErr_Format(PyExc_TypeError, "%s is a %.100s, not a sequence of floats", what,
                     Py_TYPE(result)->tp_name);
        return -1;
    }
    Py_ssize_t len = PySequence_Fast_GET_SIZE(seq);
    if (len != n) {
        PyErr_Format(PyExc_ValueError, "%s has %zd values, expected %d", what, len, n);
        Py_DECREF(seq);
        return -1;
    }
    int status = 0;
    for (int i = 0; status == 0 && i < n; i++)
        status = seq_double(seq, i, n, what, 0, 1, &out[i]);
    Py_DECREF(seq);
    return status;
}

/* m rows of n floats (a sequence of sequences) into J, row-major, or -1 naming `what`. */
static int rows_of(PyObject *obj, const char *what, int m, int n, double *J)
{
    PyObject *rows = PySequence_Fast(obj, "");
    if (rows == NULL) {
        PyErr_Format(PyExc_TypeError, "%s is a %.100s, not a sequence of rows", what, Py_TYPE(obj)->tp_name);
        return -1;
    }
    int status = 0;
    if (PySequence_Fast_GET_SIZE(rows) != m) {
        PyErr_Format(PyExc_ValueError, "%s has %zd rows, expected %d", what, PySequence_Fast_GET_SIZE(rows), m);
        status = -1;
    }
    for (int i = 0; status == 0 && i < m; i++) {
        char name[80];
        snprintf(name, sizeof name, "%.60s[%d]", what, i);
        if (PySequence_Fast_GET_SIZE(rows) != m) {     /* changed by a conversion of a row before */
            PyErr_Format(PyExc_RuntimeError, "%s changed size while its rows were read", what);
            status = -1;
            break;
        }
        PyObject *row = PySequence_Fast_GET_ITEM(rows, i);
        Py_INCREF(row);
        status = values_of(row, name, n, J + (size_t)i * n);
        Py_DECREF(row);
    }
    Py_DECREF(rows);
    return status;
}

/* The n floats fn(t, y), or -1. */
static int call_values(PyObject *fn, const char *what, double t, const double *y, int m, int n, double *out)
{
    PyObject *result = call_model(fn, t, y, m);
    if (result == NULL)
        return -1;
    int status = values_of(result, what, n, out);
    Py_DECREF(result);
    return status;
}

static int driver_rhs(void *ctx, double t, const double *y, double *f)
{
    Driver *d = ctx;
    return call_values(d->rhs, "rhs(t, y)", t, y, d->m, d->m, f);
}

static int driver_indicators(void *ctx, double t, const double *y, double *g)
{
    Driver *d = ctx;
    return call_values(d->indicators, "event_indicators(t, y)", t, y, d->m, d->n_events, g);
}

/* The kernel's analytic Jacobian: m rows of n floats into J. */
static int analytic_jacobian(Driver *d, double t, const double *y, double *J)
{
    PyObject *result = call_model(d->jacobian, t, y, d->m);
    if (result == NULL)
        return -1;
    int status = rows_of(result, "jacobian(t, y)", d->m, d->n, J);
    Py_DECREF(result);
    return status;
}

/* Stepper._jacobian: J[i][j] = d f_i / d y_j over the n states, m rows: the analytic one, else
 * forward differences with a step of sqrt(eps) relative to the state or to its scale. */
static int driver_jacobian(void *ctx, double t, const double *y, const double *f0, double *J, Counts *counts)
{
    Driver *d = ctx;
    int n = d->n, m = d->m;
    if (d->jacobian != NULL)
        return analytic_jacobian(d, t, y, J);
    memcpy(d->yp, y, sizeof(double) * m);
    for (int j = 0; j < n; j++) {
        double yj = y[j];
        double dy = 1.49e-8 * py_max(fabs(yj), d->scale[j]);
        d->yp[j] = yj + dy;
        double step = d->yp[j] - yj;
        if (step == 0.0) {          /* a zero state of zero scale: Python's 1.0 / 0.0 */
            PyErr_SetString(PyExc_ZeroDivisionError, "float division by zero");
            return -1;
        }
        double inv = 1.0 / step;
        counts->rhs++;
        if (driver_rhs(d, t, d->yp, d->fp) < 0)
            return -1;
        for (int i = 0; i < m; i++)
            J[(size_t)i * n + j] = (d->fp[i] - f0[i]) * inv;
        d->yp[j] = yj;
    }
    return 0;
}

/* ------------------------------------------------------ the linear solver */

/* Stepper._lu (rodas3_lu_factor, shared with the standalone runtime); the quadrature rows of J
 * are kept for the solve. */
static void driver_factor(void *ctx, const double *J, double h)
{
    Driver *d = ctx;
    rodas3_lu_factor(d->n, J, h, d->A, d->perm);
    d->B = J + (size_t)d->n * d->n;
    d->g = 0.5 * h;
}

/* Stepper._solve with the factors of driver_factor (rodas3_lu_solve). */
static void driver_solve(void *ctx, const double *r, double *k)
{
    const Driver *d = ctx;
    rodas3_lu_solve(d->n, d->m, d->A, d->perm, d->B, d->g, r, k);
}

/* ------------------------------------------------------------ argument parsing */

/* The length of a list or tuple, or -1 with TypeError naming `what`. */
static Py_ssize_t length_of(PyObject *obj, const char *what)
{
    if (!PyList_Check(obj) && !PyTuple_Check(obj)) {
        PyErr_Format(PyExc_TypeError, "%s must be a list or tuple of floats, not %.100s", what,
                     Py_TYPE(obj)->tp_name);
        return -1;
    }
    return PySequence_Fast_GET_SIZE(obj);
}

/* A callable, or NULL for None where `optional`; -1 with TypeError naming `what`. */
static int get_callable(PyObject *obj, const char *what, int optional, PyObject **out)
{
    if (optional && obj == Py_None) {
        *out = NULL;
        return 0;
    }
    if (!PyCallable_Check(obj)) {
        PyErr_Format(PyExc_TypeError, "%s must be callable%s, not %.100s", what, optional ? " or None" : "",
                     Py_TYPE(obj)->tp_name);
        return -1;
    }
    *out = obj;
    return 0;
}

/* The driver's callables and sizes from (rhs, jacobian, event_indicators, n_events, scale, y). */
static int get_driver(PyObject *const *args, Driver *d)
{
    long n_events;
    int overflow;
    if (get_callable(args[0], "rhs", 0, &d->rhs) < 0 ||
        get_callable(args[1], "jacobian", 1, &d->jacobian) < 0 ||
        get_callable(args[2], "event_indicators", 1, &d->indicators) < 0 ||
        get_long(args[3], "n_events", &n_events, &overflow) < 0)
        return -1;
    if (n_events < 0 || n_events > INT_MAX || (n_events == 0) != (d->indicators == NULL)) {
        PyErr_SetString(PyExc_ValueError, "n_events must be > 0 with event_indicators, 0 without");
        return -1;
    }
    Py_ssize_t n = length_of(args[4], "scale"), m = length_of(args[6], "y");
    if (n < 0 || m < 0)
        return -1;
    if (n < 1 || m < n || m > INT_MAX / (12 + m)) {
        PyErr_Format(PyExc_ValueError, "scale has %zd values and y %zd: expected 1 <= len(scale) <= len(y)"
                     " (and a size that fits)", n, m);
        return -1;
    }
    d->n = (int)n;
    d->m = (int)m;
    d->n_events = (int)n_events;
    return 0;
}

/* ------------------------------------------------------------------ exported */

#define INTEGRATE_SIGNATURE \
    "(rhs, jacobian, event_indicators, n_events, scale, t, y, t_end, h_guess, rtol, atol, max_substeps)"

PyDoc_STRVAR(integrate_doc,
"integrate" INTEGRATE_SIGNATURE "\n--\n\n"
"Adaptive RODAS3 sub-steps from t toward t_end [s] with the inputs held, as the Python loop\n"
"of blocks.stepper.Stepper._integrate does, calling back only the model.\n\n"
"rhs(t, y): dy/dt, len(y) floats; jacobian(t, y): len(y) rows of n floats (d rhs / dx), or None:\n"
"forward differences of rhs; event_indicators(t, y): n_events floats, or None with n_events 0;\n"
"scale: the n states' typical magnitudes for the differences; y: the n states and the quadrature\n"
"states; h_guess: the stepper's step-size guess [s] (<= 0 or NaN: none); rtol >= 0; atol: the\n"
"n states' absolute tolerances; max_substeps >= 0 (an int too large for C: no limit).\n\n"
"Returns (status, t, y, h, h_guess, n_substeps, n_rejected, n_rhs, n_jacobians) as\n"
"blocks.native._hydraulic.integrate does (status 0: reached t_end; 1: the next sub-step, of size h,\n"
"would take an indicator from > 0 to <= 0: t and y are its start, not taken; 2: step size\n"
"underflow at t, h the rejected size; 3: more than max_substeps sub-steps at t), except that the\n"
"counts leave out the work of the sub-step announced with status 1 (the Python loop redoes it).\n"
"An exception raised by a callback propagates.");

/* The scratch memory of a call: the loop's, the perturbed state and its rhs, the LU, the state. */
static double *allocate(Driver *d, Rodas3Work *w, double **x, double **atol, double **scale)
{
    int n = d->n, m = d->m;
    size_t doubles = RODAS3_WORK_DOUBLES((size_t)n, (size_t)m, (size_t)d->n_events) + 3 * (size_t)m +
                     (size_t)n * n + 2 * (size_t)n;
    double *buffer = PyMem_Malloc(sizeof(double) * doubles + sizeof(int) * (size_t)n);
    if (buffer == NULL) {
        PyErr_NoMemory();
        return NULL;
    }
    rodas3_work_init(w, buffer, n, m, d->n_events);
    double *p = buffer + RODAS3_WORK_DOUBLES((size_t)n, (size_t)m, (size_t)d->n_events);
    d->yp = p;
    d->fp = p + m;
    *x = p + 2 * m;
    d->A = p + 3 * m;
    *atol = d->A + (size_t)n * n;
    *scale = *atol + n;
    d->perm = (int *)(*scale + n);
    return buffer;
}

static PyObject *py_integrate(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Driver d;
    Rodas3Work w;
    double t, t_end, h_guess, rtol, h, *x, *atol, *scale;
    long max_substeps;
    int overflow;
    (void)self;
    if (check_nargs("integrate", nargs, 12, INTEGRATE_SIGNATURE) < 0 || get_driver(args, &d) < 0)
        return NULL;
    double *buffer = allocate(&d, &w, &x, &atol, &scale);
    if (buffer == NULL)
        return NULL;
    d.scale = scale;
    if (get_doubles(args[4], "scale", d.n, scale, 0) < 0 ||
        get_double(args[5], "t", &t, 1) < 0 ||
        get_doubles(args[6], "y", d.m, x, 0) < 0 ||
        get_double(args[7], "t_end", &t_end, 1) < 0 ||
        get_double(args[8], "h_guess", &h_guess, 0) < 0 ||      /* as the Python loop: any value */
        get_double(args[9], "rtol", &rtol, 1) < 0 ||
        get_doubles(args[10], "atol", d.n, atol, 1) < 0 ||
        get_long(args[11], "max_substeps", &max_substeps, &overflow) < 0)
        goto fail;
    if (rtol < 0.0 || max_substeps < 0) {
        PyErr_SetString(PyExc_ValueError, rtol < 0.0 ? "rtol must be >= 0" : "max_substeps must be >= 0");
        goto fail;
    }
    Rodas3Model md = {d.n, d.m, d.n_events, &d, driver_rhs, driver_jacobian, driver_factor, driver_solve,
                      driver_indicators};
    Counts counts = {0, 0, 0, 0};
    int status = rodas3_integrate(&md, &w, &t, x, t_end, &h_guess, &h, rtol, atol, max_substeps, &counts);
    if (status == RODAS3_ERROR)
        goto fail;
    if (status == RODAS3_EVENT) {
        /* the Python loop takes the announced sub-step again: f0, Jacobian, two stage rhs */
        counts.rhs -= 3 + (d.jacobian == NULL ? d.n : 0);
        counts.jacobians -= 1;
    }
    PyObject *y = list_of(x, d.m);
    PyMem_Free(buffer);
    if (y == NULL)
        return NULL;
    return Py_BuildValue("(idNddllll)", status, t, y, h, h_guess, counts.substeps, counts.rejected,
                         counts.rhs, counts.jacobians);
fail:
    PyMem_Free(buffer);
    return NULL;
}

/* The LU and its solve alone, for the tests against Stepper._lu and ._solve. */
static PyObject *py_solve(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    long n;
    int overflow;
    double h;
    (void)self;
    if (check_nargs("_solve", nargs, 4, "(J, n, h, r)") < 0)
        return NULL;
    Py_ssize_t m = length_of(args[3], "r");
    if (m < 0 || get_long(args[1], "n", &n, &overflow) < 0 || get_double(args[2], "h", &h, 1) < 0)
        return NULL;
    if (n < 1 || n > m || m > 4096) {
        PyErr_SetString(PyExc_ValueError, "expected 1 <= n <= len(r) <= 4096");
        return NULL;
    }
    Driver d = {.n = (int)n, .m = (int)m};
    double *buffer = PyMem_Malloc(sizeof(double) * ((size_t)m * n + 2 * (size_t)m + (size_t)n * n) +
                                  sizeof(int) * (size_t)n);
    if (buffer == NULL)
        return PyErr_NoMemory();
    double *J = buffer, *r = J + m * n, *k = r + m;
    d.A = k + m;
    d.perm = (int *)(d.A + n * n);
    PyObject *result = NULL;
    if (get_doubles(args[3], "r", m, r, 0) == 0 && rows_of(args[0], "J", (int)m, (int)n, J) == 0) {
        driver_factor(&d, J, h);
        driver_solve(&d, r, k);
        result = list_of(k, (int)m);
    }
    PyMem_Free(buffer);
    return result;
}

static PyMethodDef methods[] = {
    {"integrate", (PyCFunction)(void (*)(void))py_integrate, METH_FASTCALL, integrate_doc},
    {"_solve", (PyCFunction)(void (*)(void))py_solve, METH_FASTCALL,
     "_solve(J, n, h, r) -> k solving (I/(h/2) - J) k = r for J of len(r) rows of n (the LU with "
     "partial pivoting of Stepper._lu, the solve of Stepper._solve), for tests."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_stepper",
    "The generic RODAS3 sub-step loop of blocks.stepper in C (see blocks/native/__init__.py).",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__stepper(void)
{
    PyObject *mod = PyModule_Create(&module);
    if (mod == NULL)
        return NULL;
    if (PyModule_AddIntConstant(mod, "API", API_VERSION) < 0) {
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}
