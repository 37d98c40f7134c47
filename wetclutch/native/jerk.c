/* The jerk filter's loop (wetclutch.kpis._lfilter2) in C: the direct form II transposed of a
 * 2nd-order filter from rest, in the Python loop's order of operations. Compiled with
 * -ffp-contract=off (setup.py): every product and sum rounded as Python rounds it. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

static PyObject *lfilter2(PyObject *self, PyObject *args) {
    (void)self;
    double b0, b1, b2, a1, a2;
    Py_buffer x, y;
    if (!PyArg_ParseTuple(args, "dddddy*w*", &b0, &b1, &b2, &a1, &a2, &x, &y)) return NULL;
    PyObject *result = NULL;
    if (x.len != y.len || x.len % (Py_ssize_t)sizeof(double)) {
        PyErr_SetString(PyExc_ValueError, "lfilter2: x and out must be float64 buffers of one length");
    } else {
        const double *xs = (const double *)x.buf;
        double *ys = (double *)y.buf;
        const Py_ssize_t n = x.len / (Py_ssize_t)sizeof(double);
        const double z2 = 0.0;         /* the third state stays 0.0, as in the Python loop */
        double z0 = 0.0, z1 = 0.0;
        for (Py_ssize_t i = 0; i < n; i++) {
            const double xi = xs[i];
            const double yi = z0 + b0 * xi;
            z0 = z1 + xi * b1 - yi * a1;
            z1 = z2 + xi * b2 - yi * a2;
            ys[i] = yi;
        }
        result = Py_NewRef(Py_None);
    }
    PyBuffer_Release(&x);
    PyBuffer_Release(&y);
    return result;
}

static PyMethodDef METHODS[] = {
    {"lfilter2", lfilter2, METH_VARARGS,
     "lfilter2(b0, b1, b2, a1, a2, x, out): out[i] = y[i] of the 2nd-order filter of x (float64 buffers)"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef MODULE = {PyModuleDef_HEAD_INIT, "_jerk", "The jerk filter's loop in C.", -1, METHODS};

PyMODINIT_FUNC PyInit__jerk(void) { return PyModule_Create(&MODULE); }
