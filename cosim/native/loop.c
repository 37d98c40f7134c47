/*
 * cosim.native._loop -- the compiled stepping loop of the co-simulation master (and CVODE's
 * right-hand side and root function of a Model Exchange FMU: me_rhs, me_root, at the end).
 *
 * A Loop object is built once per run from a "program": a flat int64 array (and a few doubles)
 * that cosim/native/plan.py writes from the Python algorithm objects (cosim/algorithms.py:
 * Jacobi._phases, GaussSeidel._entries, _FeedthroughRefresh._due, the _Gather objects) and the
 * FMUSlave ctypes preparations (cosim/slave.py: _writers, _readers, _do_step_f). Loop.run then
 * advances many base steps per call, calling the FMUs' fmi2 functions through their C function
 * pointers, with the same operations in the same order as the Python path, so the results are
 * bit for bit the same:
 *
 *   gather   U[j] = Y[src[j]] per kind, then U = U * factor, then U = U + offset (two roundings,
 *            as numpy.multiply and numpy.add make them; no fused multiply-add, see the pragma);
 *   step     fmi2Set* per kind, fmi2DoStep(t_k, t_{k+m} - t_k, fmi2True), fmi2Get* per kind;
 *   time     t_k = (t0_ns + k h_ns) / 1e9 from int64 nanoseconds, or (t0 + k h) / 1.0;
 *   refresh  the sweeps of _FeedthroughRefresh.__call__, skipping a component whose Real inputs
 *            did not change by more than tol (1 + |u_old|);
 *   record   a row [t, values...] into the recorder's block at every record_every-th base step
 *            and at the stop bound; then every Real output is checked for NaN/Inf.
 *
 * FMI 3.0 Co-Simulation slaves (cosim/fmi3_binding.py: FMI3Binding._writes, _reads, _step_flags) are
 * stepped the same way: per FMI type one fmi3Set<Type>/fmi3Get<Type> of the whole arrays, from and
 * into the slave's own block of that type, the master's buffers scattered into it (and gathered
 * back) by C casts, which are numpy's conversions between these dtypes, with the slave's range
 * check of the narrower integers before a set (out of range: on_status with status -1, whose
 * handler raises the slave's error); fmi3DoStep writes the slave's own ctypes flags, and a status
 * other than OK, terminateSimulation, an early return or eventHandlingNeeded (in Event Mode) goes
 * to on_status(op 2), i.e. FMUSlave.step_status (FMI3Binding.step_status, then cosim/cs_stepping.py), which reads those flags (and runs the event
 * iteration) as the Python path does.
 *
 * The variable-step master (cosim/algorithm/variable_step.py) keeps its policy in Python and its loop
 * over the accepted points; a program of MODE_SUB has the slaves, the gathers (one per set of stepping
 * components), the refresh, each slave's step multiple and the gather of each subset of the sampled
 * ones, no schedule, and Loop.sub(k, H) makes one of its Jacobi steps (VariableStep._sub) from base
 * step k over H: the gather of the components stepping (the continuous ones, the sampled ones due at
 * k), per stepping slave its inputs set and its doStep to k + H (a sampled one over its period, once
 * per instant: not again when it was stepped from k already), the outputs of the continuous slaves
 * and of the sampled ones whose period ends at k + H read, the refresh at k + H. The bookkeeping is
 * kept here too, also when a call fails: per slave the doSteps begun, the states saved and restored
 * (tallies()), and the base step each sampled slave was last stepped from. run() refuses such a
 * program, sub() any other. With rollback the program also has each slave's Get/Set/FreeFMUstate and
 * the master's Y/U buffers with three snapshot slots: save() and restore() are
 * VariableStep._save/_restore (the states held here, the buffers copied by memcpy), and attempt() one
 * attempt of its step doubling (coarse sub-step, restore, two halves). A status other than OK of a
 * state call goes to on_status (ops 3-5), i.e. the binding's own check of that call.
 *
 * A status other than fmi2OK calls the Python handler on_status(slave, op, j, status, t, h) at
 * the point where the Python path calls FMUSlave's own handlers (op 0: the j-th fmi2Set*, 1: the
 * j-th fmi2Get*, 2: fmi2DoStep). It logs a warning and returns True (the loop goes on exactly as
 * the Python path does), returns False for fmi2Discard with fmi2Terminated (the loop returns
 * TERMINATED), or raises (the exception leaves run() with Loop.k the base step that failed).
 * Calling back at that point, rather than returning to Python and resuming in the middle of a
 * step, keeps one code path for the statuses and needs no resumable state machine in C.
 *
 * The GIL is released while a base step runs (the gathers, the FMUs' fmi2 calls, the refresh:
 * no Python object is touched), as ctypes releases it around each call on the Python path: an
 * FMU may call its logger, or enter Python (pythonfmu), from this thread or from threads of its
 * own, and those take the GIL with PyGILState_Ensure; on_status takes it the same way. run()
 * returns at its bound (the caller keeps it to about a thousand base steps), when the
 * recorder's block is full, at a termination or a non-finite value, and it checks for signals
 * at every base step: it runs the Python signal handlers (PyErr_CheckSignals), then returns
 * STOPPED before the step when request_stop() was called (cosim.lifecycle's SIGINT, SIGTERM and
 * SIGHUP handlers call it), so an interrupted run ends between two whole base steps.
 *
 * The exit guard: set_exit_callback(f) registers (once, with on_exit) a C hook that, when the
 * process ends through exit() while f is set (an FMU's code calling exit() inside a call), takes
 * the GIL and calls f(status) so the master can say which component and call did it and keep its
 * results; Python's own exit never calls f (it is cleared when the run ends, and the hook does
 * nothing once the interpreter is finalized). busy_slave and busy_op tell which slave and which
 * fmi2 call the loop is in (-1 when none).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <structmember.h>
#include <math.h>
#include <stdint.h>
#include <string.h>
#include <signal.h>
#include <stdlib.h>
#include <stdbool.h>

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("fp-contract=off")      /* y * f + o rounded twice, as numpy does */
#endif

#define PROGRAM_VERSION 6

enum { OP_SET = 0, OP_GET = 1, OP_STEP = 2, OP_GET_STATE = 3, OP_SET_STATE = 4, OP_FREE_STATE = 5 };
enum { DONE = 0, BLOCK_FULL = 1, TERMINATED = 2, NONFINITE = 3, STOPPED = 4, LEFT_LIMITS = 5 };
enum { KIND_REAL = 0, KIND_INT32 = 1, KIND_INT64 = 2 };
/* the schedule of the program: Jacobi's phases, Gauss-Seidel's entries, or none (sub-steps: the
 * variable-step master calls sub() per Jacobi step of its own choosing) */
enum { MODE_JACOBI = 0, MODE_GAUSS_SEIDEL = 1, MODE_SUB = 2 };

typedef int (*set_fn)(void *, const unsigned int *, size_t, const void *);
typedef int (*get_fn)(void *, const unsigned int *, size_t, void *);
typedef int (*step_fn)(void *, double, double, int);
/* fmi2GetFMUstate / fmi2FreeFMUstate (and FMI 3.0's): (instance, state *); fmi2SetFMUstate: (instance, state) */
typedef int (*state_ptr_fn)(void *, void **);
typedef int (*state_fn)(void *, void *);
/* FMI 3.0: fmi3Set<Type>/fmi3Get<Type> with nValues, fmi3DoStep with its four output flags */
typedef int (*set3_fn)(void *, const unsigned int *, size_t, const void *, size_t);
typedef int (*get3_fn)(void *, const unsigned int *, size_t, void *, size_t);
typedef int (*step3_fn)(void *, double, double, bool, bool *, bool *, bool *, double *);

/* the FMI 3.0 types of a batch's block (cosim.fmi3_binding.DTYPES; Enumeration is Int64) */
enum { FT_F64 = 0, FT_F32, FT_I8, FT_U8, FT_I16, FT_U16, FT_I32, FT_U32, FT_I64, FT_U64, FT_BOOL, FT_NTYPES };
/* the master's buffer kinds (cosim.slave.KINDS: Real, Integer and Boolean, Int64, UInt64) */
enum { K_F64 = 0, K_I32 = 1, K_I64 = 2, K_U64 = 3 };

/* FMI 3.0: one master buffer's part of a batch: block[pos[a]] = buf[js[a]] (set) or back (get),
 * converted as numpy converts; checked: lo <= buf[js[a]] <= hi before a set (a narrower integer) */
typedef struct { int kind, checked; void *buf; const int64_t *js, *pos; Py_ssize_t n; int64_t lo, hi; } Part;
/* one fmi2Set/Get (FMI 2.0: buf is the master's buffer, nparts 0) or one fmi3Set/Get<Type> of
 * the whole arrays (buf the block of nvalues values of FMI 3.0 type, the parts scattered into it) */
typedef struct { void *fn; const unsigned int *vr; size_t n; void *buf; size_t nvalues; int type, nparts; Part *part; } Batch;
typedef struct {
    int fmi3;                          /* 0: FMI 2.0, 1: FMI 3.0 */
    void *comp; void *dostep;
    int nw, nr;
    Batch *w, *r;
    /* FMI 3.0: noSetFMUStatePriorToCurrentPoint, eventModeUsed, and the flags fmi3DoStep writes
     * (the slave's own ctypes objects, which its Python handler reads) */
    int no_set_prior, event_mode;
    bool *ev, *term, *early;
    double *last;
    /* MODE_SUB with the states in C: Get/Set/FreeFMUstate and the state saved last (NULL: none) */
    void *get_state, *set_state, *free_state, *state;
    /* a slave stepped by Python (a Model Exchange one: the master's solver): step(t, h) -> 0 terminated,
     * 1 done, 2 done with left limits at the step's end; get(), set(state), free(state) its states (MODE_SUB),
     * the state saved last (NULL: none); the base step its last step ended at with left limits (-1: none) */
    int py;
    PyObject *step_cb, *get_cb, *set_cb, *free_cb, *pystate;
    int64_t left_at;
} Slave;
/* MODE_SUB: one of the master's buffers (Y or U of a kind) and its copies in the snapshot slots */
#define NSLOTS 3
typedef struct { char *live; char *slot[NSLOTS]; size_t bytes; } Buffer;
typedef struct { int kind; const void *y; void *u; const int64_t *src; Py_ssize_t n; } Take;
typedef struct { double *u; const double *f, *o; Py_ssize_t n; } Transform;
typedef struct { int ntake, ntr; Take *take; Transform *tr; } Gather;
typedef struct { int slave, m; } Stepping;
typedef struct { int gather, nstep, nread; Stepping *step; int *read; } Phase;
typedef struct { int slave, m, gather; } Entry;
typedef struct { int slave, gather; double *u; Py_ssize_t n; } Due;
typedef struct { int ndue; Due *due; } Due_phase;
typedef struct { int kind; const void *p; } Cell;

typedef struct {
    PyObject_HEAD
    /* time */
    int ns;
    int64_t tn, hn;
    double t0, h, div;
    /* the system */
    int nslaves, ngathers;
    Slave *slaves;
    Gather *gathers;
    int gauss_seidel;        /* the mode: MODE_JACOBI, MODE_GAUSS_SEIDEL or MODE_SUB */
    int nphases;             /* Jacobi: period of the phase table; Gauss-Seidel: entries; sub: 0 */
    Phase *phases;
    Entry *entries;
    int nrefresh;            /* phases of the refresh table (0: no refresh) */
    Due_phase *refresh;
    int max_sweeps;
    double tol;
    double *scratch;         /* old inputs of one refreshed component */
    int nfinite;
    const double **finite;
    int ncols;               /* recorded values after the time column */
    Cell *cols;
    PyObject *on_status;
    PyObject *python;        /* the tuple of the slaves stepped by Python: None or (step, get, set, free) each */
    int npy, *pyslave;       /* their count and indices */
    int ready;               /* the program was read: run() may go */
    /* allocations */
    void **blocks;
    Py_ssize_t nblocks;
    /* results of the last run(), read by Python */
    long long k, rows, slave, sweeps, calls;
    int *sub_slave, *sub_read;   /* sub(): its steps and reads, nslaves each at most */
    int64_t *sub_end;
    /* MODE_SUB: the step multiple of each slave, the base step each sampled slave (multiple > 1) was
     * last stepped from (-1: never), the sampled slaves' count and the gather of each subset of them
     * (bit b: the b-th sampled slave in index order steps), the tallies per slave (doSteps begun, states
     * saved, states restored: 3 * nslaves) */
    int64_t *mult, *sampled_from;
    int nsampled;
    int *mask_gather;
    long long *tally;
    /* MODE_SUB, the FMU states and the snapshots in C (states: 0 when they stay Python's) */
    int states, nbuffers;
    Buffer *buffers;
    int *att_slave;              /* save(), restore(), attempt(): the slaves of the call (nslaves at most) */
    /* where the loop is, for the exit guard: slave and op of the fmi2 call in progress (-1: none) */
    long long busy_slave, busy_op;
} Loop;

static volatile sig_atomic_t stop_requested = 0;
static PyObject *exit_callback = NULL;
static int exit_hook_registered = 0;

/* ---- program reading ------------------------------------------------------------------------- */

typedef struct { const int64_t *p; Py_ssize_t n, i; } Reader;

static int next(Reader *r, int64_t *out) {
    if (r->i >= r->n) {
        PyErr_SetString(PyExc_ValueError, "cosim.native._loop: the program ends early");
        return -1;
    }
    *out = r->p[r->i++];
    return 0;
}

static int next_int(Reader *r, int *out, int64_t lo, int64_t hi, const char *what) {
    int64_t v;
    if (next(r, &v) < 0) return -1;
    if (v < lo || v > hi) {
        PyErr_Format(PyExc_ValueError, "cosim.native._loop: %s out of range: %lld", what, (long long)v);
        return -1;
    }
    *out = (int)v;
    return 0;
}

static int next_ptr(Reader *r, void **out) {
    int64_t v;
    if (next(r, &v) < 0) return -1;
    *out = (void *)(intptr_t)v;
    return 0;
}

static void *alloc(Loop *L, Py_ssize_t count, size_t size) {
    void *p, **grown;
    if (count <= 0) count = 1;
    p = PyMem_Calloc((size_t)count, size);
    grown = p ? PyMem_Realloc(L->blocks, (size_t)(L->nblocks + 1) * sizeof(void *)) : NULL;
    if (!grown) {
        PyMem_Free(p);
        PyErr_NoMemory();
        return NULL;
    }
    L->blocks = grown;
    L->blocks[L->nblocks++] = p;
    return p;
}

static int read_batches(Loop *L, Reader *r, Batch **out, int *count, int fmi3) {
    Batch *b;
    if (next_int(r, count, 0, fmi3 ? 16 : 3, "batches") < 0 || !(b = *out = alloc(L, *count, sizeof(Batch))))
        return -1;
    for (int j = 0; j < *count; j++) {
        int64_t n;
        if (next_ptr(r, &b[j].fn) < 0 || next_ptr(r, (void **)&b[j].vr) < 0 || next(r, &n) < 0
            || next_ptr(r, &b[j].buf) < 0)
            return -1;
        b[j].n = (size_t)n;
        if (!fmi3) continue;
        /* FMI 3.0: nvalues, type, nparts, (kind, buf, js, pos, n, checked, lo, hi) * nparts */
        if (next(r, &n) < 0 || next_int(r, &b[j].type, 0, FT_NTYPES - 1, "FMI 3.0 type") < 0
            || next_int(r, &b[j].nparts, 0, 4, "buffers of a batch") < 0
            || !(b[j].part = alloc(L, b[j].nparts, sizeof(Part))))
            return -1;
        b[j].nvalues = (size_t)n;
        for (int q = 0; q < b[j].nparts; q++) {
            Part *p = &b[j].part[q];
            if (next_int(r, &p->kind, 0, 3, "kind") < 0 || next_ptr(r, &p->buf) < 0 || next_ptr(r, (void **)&p->js) < 0
                || next_ptr(r, (void **)&p->pos) < 0 || next(r, &n) < 0 || next_int(r, &p->checked, 0, 1, "check") < 0
                || next(r, &p->lo) < 0 || next(r, &p->hi) < 0)
                return -1;
            p->n = (Py_ssize_t)n;
        }
    }
    return 0;
}

static int read_slaves(Loop *L, Reader *r) {
    if (!(L->slaves = alloc(L, L->nslaves, sizeof(Slave)))) return -1;
    for (int i = 0; i < L->nslaves; i++) {
        Slave *s = &L->slaves[i];
        int kind;
        if (next_int(r, &kind, 0, 3, "slave kind") < 0 || next_ptr(r, &s->comp) < 0) return -1;
        s->fmi3 = kind & 1;
        s->py = kind >> 1;
        s->left_at = -1;
        if (!s->py && next_ptr(r, &s->dostep) < 0) return -1;
        if (s->fmi3 && !s->py && (next_int(r, &s->no_set_prior, 0, 1, "noSetFMUStatePriorToCurrentPoint") < 0
                        || next_int(r, &s->event_mode, 0, 1, "eventModeUsed") < 0
                        || next_ptr(r, (void **)&s->ev) < 0 || next_ptr(r, (void **)&s->term) < 0
                        || next_ptr(r, (void **)&s->early) < 0 || next_ptr(r, (void **)&s->last) < 0))
            return -1;
        if (read_batches(L, r, &s->w, &s->nw, s->fmi3) < 0 || read_batches(L, r, &s->r, &s->nr, s->fmi3) < 0)
            return -1;
    }
    return 0;
}

static int read_gathers(Loop *L, Reader *r) {
    if (!(L->gathers = alloc(L, L->ngathers, sizeof(Gather)))) return -1;
    for (int g = 0; g < L->ngathers; g++) {
        Gather *G = &L->gathers[g];
        int64_t n;
        if (next_int(r, &G->ntake, 0, 1 << 20, "takes") < 0 || !(G->take = alloc(L, G->ntake, sizeof(Take))))
            return -1;
        for (int j = 0; j < G->ntake; j++) {
            Take *t = &G->take[j];
            if (next_int(r, &t->kind, 0, KIND_INT64, "kind") < 0 || next_ptr(r, (void **)&t->y) < 0
                || next_ptr(r, &t->u) < 0 || next_ptr(r, (void **)&t->src) < 0 || next(r, &n) < 0)
                return -1;
            t->n = (Py_ssize_t)n;
        }
        if (next_int(r, &G->ntr, 0, 1 << 20, "transformations") < 0
            || !(G->tr = alloc(L, G->ntr, sizeof(Transform))))
            return -1;
        for (int j = 0; j < G->ntr; j++) {
            Transform *t = &G->tr[j];
            if (next_ptr(r, (void **)&t->u) < 0 || next_ptr(r, (void **)&t->f) < 0
                || next_ptr(r, (void **)&t->o) < 0 || next(r, &n) < 0)
                return -1;
            t->n = (Py_ssize_t)n;
        }
    }
    return 0;
}

static int read_gather_id(Loop *L, Reader *r, int *g, int none_ok) {
    return next_int(r, g, none_ok ? -1 : 0, L->ngathers - 1, "gather");
}

static int read_jacobi(Loop *L, Reader *r) {
    if (!(L->phases = alloc(L, L->nphases, sizeof(Phase)))) return -1;
    for (int p = 0; p < L->nphases; p++) {
        Phase *P = &L->phases[p];
        if (read_gather_id(L, r, &P->gather, 1) < 0 || next_int(r, &P->nstep, 0, L->nslaves, "steps") < 0
            || !(P->step = alloc(L, P->nstep, sizeof(Stepping))))
            return -1;
        for (int j = 0; j < P->nstep; j++)
            if (next_int(r, &P->step[j].slave, 0, L->nslaves - 1, "slave") < 0
                || next_int(r, &P->step[j].m, 1, INT32_MAX, "multiple") < 0)
                return -1;
        if (next_int(r, &P->nread, 0, L->nslaves, "reads") < 0 || !(P->read = alloc(L, P->nread, sizeof(int))))
            return -1;
        for (int j = 0; j < P->nread; j++)
            if (next_int(r, &P->read[j], 0, L->nslaves - 1, "slave") < 0) return -1;
    }
    return 0;
}

static int read_gauss_seidel(Loop *L, Reader *r) {
    if (!(L->entries = alloc(L, L->nphases, sizeof(Entry)))) return -1;
    for (int j = 0; j < L->nphases; j++) {
        Entry *e = &L->entries[j];
        if (next_int(r, &e->slave, 0, L->nslaves - 1, "slave") < 0 || next_int(r, &e->m, 1, INT32_MAX, "multiple") < 0
            || read_gather_id(L, r, &e->gather, 0) < 0)
            return -1;
    }
    return 0;
}

static int read_refresh(Loop *L, Reader *r) {
    Py_ssize_t widest = 1;
    if (!(L->refresh = alloc(L, L->nrefresh, sizeof(Due_phase)))) return -1;
    for (int p = 0; p < L->nrefresh; p++) {
        Due_phase *R = &L->refresh[p];
        if (next_int(r, &R->ndue, 0, L->nslaves, "refreshed components") < 0
            || !(R->due = alloc(L, R->ndue, sizeof(Due))))
            return -1;
        for (int j = 0; j < R->ndue; j++) {
            Due *d = &R->due[j];
            int64_t n;
            if (next_int(r, &d->slave, 0, L->nslaves - 1, "slave") < 0 || read_gather_id(L, r, &d->gather, 0) < 0
                || next_ptr(r, (void **)&d->u) < 0 || next(r, &n) < 0)
                return -1;
            d->n = (Py_ssize_t)n;
            if (d->n > widest) widest = d->n;
        }
    }
    return (L->scratch = alloc(L, widest, sizeof(double))) ? 0 : -1;
}

static int read_cells(Loop *L, Reader *r) {
    if (next_int(r, &L->nfinite, 0, INT32_MAX, "checked outputs") < 0
        || !(L->finite = alloc(L, L->nfinite, sizeof(double *))))
        return -1;
    for (int j = 0; j < L->nfinite; j++)
        if (next_ptr(r, (void **)&L->finite[j]) < 0) return -1;
    if (next_int(r, &L->ncols, 0, INT32_MAX, "recorded columns") < 0 || !(L->cols = alloc(L, L->ncols, sizeof(Cell))))
        return -1;
    for (int j = 0; j < L->ncols; j++)
        if (next_int(r, &L->cols[j].kind, 0, 1, "kind") < 0 || next_ptr(r, (void **)&L->cols[j].p) < 0) return -1;
    return 0;
}

/* MODE_SUB: states (0: they stay Python's, 1: per slave get, set, free), then the buffers: nbuffers,
 * (live, slot 0, slot 1, slot 2, bytes) each */
static int read_states(Loop *L, Reader *r) {
    if (next_int(r, &L->states, 0, 1, "states") < 0) return -1;
    for (int i = 0; L->states && i < L->nslaves; i++) {
        Slave *s = &L->slaves[i];
        if (s->py) continue;          /* its Python state calls */
        if (next_ptr(r, &s->get_state) < 0 || next_ptr(r, &s->set_state) < 0 || next_ptr(r, &s->free_state) < 0)
            return -1;
        s->state = NULL;
    }
    if (next_int(r, &L->nbuffers, 0, INT32_MAX, "buffers") < 0
        || !(L->buffers = alloc(L, L->nbuffers, sizeof(Buffer))) || !(L->att_slave = alloc(L, L->nslaves, sizeof(int))))
        return -1;
    for (int j = 0; j < L->nbuffers; j++) {
        Buffer *b = &L->buffers[j];
        int64_t bytes;
        if (next_ptr(r, (void **)&b->live) < 0) return -1;
        for (int q = 0; q < NSLOTS; q++)
            if (next_ptr(r, (void **)&b->slot[q]) < 0) return -1;
        if (next(r, &bytes) < 0) return -1;
        if (bytes < 0) {
            PyErr_SetString(PyExc_ValueError, "cosim.native._loop: a buffer of negative size");
            return -1;
        }
        b->bytes = (size_t)bytes;
    }
    return 0;
}

/* MODE_SUB: per slave its step multiple, then nsampled and the gather of each of the 2^nsampled
 * subsets of the sampled slaves; the tallies and the sampled slaves' last instants start empty */
static int read_multiples(Loop *L, Reader *r) {
    int sampled = 0;
    if (!(L->mult = alloc(L, L->nslaves, sizeof(int64_t))) || !(L->sampled_from = alloc(L, L->nslaves, sizeof(int64_t)))
        || !(L->tally = alloc(L, 3 * (Py_ssize_t)L->nslaves, sizeof(long long))))
        return -1;
    for (int i = 0; i < L->nslaves; i++) {
        if (next(r, &L->mult[i]) < 0) return -1;
        if (L->mult[i] < 1 || L->mult[i] > INT32_MAX) {
            PyErr_SetString(PyExc_ValueError, "cosim.native._loop: a step multiple out of range");
            return -1;
        }
        sampled += L->mult[i] > 1;
        L->sampled_from[i] = -1;
    }
    if (sampled > 16) {
        PyErr_SetString(PyExc_ValueError, "cosim.native._loop: more than 16 sampled slaves");
        return -1;
    }
    if (next_int(r, &L->nsampled, sampled, sampled, "sampled slaves") < 0
        || !(L->mask_gather = alloc(L, (Py_ssize_t)1 << L->nsampled, sizeof(int))))
        return -1;
    for (int mask = 0; mask < 1 << L->nsampled; mask++)
        if (read_gather_id(L, r, &L->mask_gather[mask], 0) < 0) return -1;
    return 0;
}

/* header: version, ns, tn, hn, nslaves, ngathers, gauss_seidel, nphases, nrefresh, max_sweeps;
 * doubles: t0, h, div, tol */
static int read_program(Loop *L, Reader *r, const double *d) {
    int version;
    if (next_int(r, &version, PROGRAM_VERSION, PROGRAM_VERSION, "program version") < 0
        || next_int(r, &L->ns, 0, 1, "time mode") < 0 || next(r, &L->tn) < 0 || next(r, &L->hn) < 0
        || next_int(r, &L->nslaves, 0, INT32_MAX, "slaves") < 0
        || next_int(r, &L->ngathers, 0, INT32_MAX, "gathers") < 0
        || next_int(r, &L->gauss_seidel, MODE_JACOBI, MODE_SUB, "algorithm") < 0
        || next_int(r, &L->nphases, L->gauss_seidel == MODE_SUB ? 0 : 1, L->gauss_seidel == MODE_SUB ? 0 : INT32_MAX,
                    "phases") < 0
        || next_int(r, &L->nrefresh, 0, INT32_MAX, "refresh phases") < 0
        || next_int(r, &L->max_sweeps, 1, INT32_MAX, "sweeps") < 0)
        return -1;
    L->t0 = d[0];
    L->h = d[1];
    L->div = d[2];
    L->tol = d[3];
    if (read_slaves(L, r) < 0 || read_gathers(L, r) < 0) return -1;
    if (L->gauss_seidel == MODE_SUB) {
        if (!(L->sub_slave = alloc(L, 3 * (Py_ssize_t)L->nslaves, sizeof(int)))
            || !(L->sub_read = alloc(L, 3 * (Py_ssize_t)L->nslaves, sizeof(int)))
            || !(L->sub_end = alloc(L, 3 * (Py_ssize_t)L->nslaves, sizeof(int64_t))))
            return -1;
    } else if ((L->gauss_seidel ? read_gauss_seidel(L, r) : read_jacobi(L, r)) < 0)
        return -1;
    if (read_refresh(L, r) < 0 || read_cells(L, r) < 0) return -1;
    if (L->gauss_seidel == MODE_SUB && (read_states(L, r) < 0 || read_multiples(L, r) < 0)) return -1;
    if (r->i != r->n) {
        PyErr_SetString(PyExc_ValueError, "cosim.native._loop: the program has trailing data");
        return -1;
    }
    return 0;
}

/* ---- the step --------------------------------------------------------------------------------- */

static inline double time_of(const Loop *L, int64_t k) {
    if (L->ns) return (double)(L->tn + k * L->hn) / L->div;
    return (L->t0 + (double)k * L->h) / L->div;
}

/* 1 go on, 0 terminated (fmi2DoStep only), -1 the handler raised (its exception stays set in
 * this thread's state). Called without the GIL, from inside a base step.
 *
 * A slave of kind 2 or 3 (FMI 2.0, 3.0: cosim/native/python_slaves.py, a Model Exchange slave, which
 * the master's CVODE integrates) has no doStep: its inputs and outputs are set and read here by its
 * batches like any slave's, its step is a call of its Python step(t, h) (py_step) at the point where
 * a doStep would be, and in MODE_SUB its states are its Python get/set/free_state, held here as
 * Python objects. A step that reports left limits (an event at its end) makes run() return
 * LEFT_LIMITS at that base step when it is recorded, before the row: the execution then records the
 * rows before and after the event (cosim/observer/event_rows.py) and the NaN/Inf check, as the
 * Python loop does, and calls run() again. */
static int on_status(Loop *L, int slave, int op, int j, int status, double t, double h) {
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *r = PyObject_CallFunction(L->on_status, "iiiidd", slave, op, j, status, t, h);
    int go = -1;
    if (r) {
        go = PyObject_IsTrue(r);
        Py_DECREF(r);
    }
    PyGILState_Release(gil);
    return go;
}

/* ---- FMI 3.0 conversions: a part scattered into its block (set) or gathered from it (get), each
 * value converted by a C cast, which is what numpy's assignment between these dtypes does: exact
 * for the wider integer and float32 -> float64, round to nearest for float64 -> float32, != 0
 * for Boolean, modulo 2^n from Int64 (Enumeration) to the master's int32 */

#define SCATTER(DT, ST) do { DT *d = b->buf; const ST *v = p->buf; \
        for (Py_ssize_t a = 0; a < p->n; a++) d[p->pos[a]] = (DT)v[p->js[a]]; } while (0)
#define GATHER(DT, ST) do { const DT *d = b->buf; ST *v = p->buf; \
        for (Py_ssize_t a = 0; a < p->n; a++) v[p->js[a]] = (ST)d[p->pos[a]]; } while (0)
/* each FMI 3.0 type with the C type of its values, the master's kind and that kind's C type */
#define EACH_PAIR(X, ST_F64, ST_I32, ST_I64, ST_U64) \
    switch (b->type) { \
    case FT_F64: X(double, ST_F64); break;    case FT_F32: X(float, ST_F64); break; \
    case FT_I8: X(int8_t, ST_I32); break;     case FT_U8: X(uint8_t, ST_I32); break; \
    case FT_I16: X(int16_t, ST_I32); break;   case FT_U16: X(uint16_t, ST_I32); break; \
    case FT_I32: X(int32_t, ST_I32); break;   case FT_BOOL: X(bool, ST_I32); break; \
    case FT_U32: X(uint32_t, ST_I64); break; \
    case FT_I64: if (p->kind == K_I32) X(int64_t, ST_I32); else X(int64_t, ST_I64); break; \
    case FT_U64: X(uint64_t, ST_U64); break; \
    }

static void scatter(const Batch *b, const Part *p) { EACH_PAIR(SCATTER, double, int32_t, int64_t, uint64_t) }
static void gather3(const Batch *b, const Part *p) { EACH_PAIR(GATHER, double, int32_t, int64_t, uint64_t) }

/* 1 when the values of a checked part are within [lo, hi] (a narrower integer type: cosim.fmi3_binding
 * refuses the set, never wraps) */
static int in_range(const Part *p) {
    if (!p->checked) return 1;
    for (Py_ssize_t a = 0; a < p->n; a++) {
        int64_t v = p->kind == K_I32 ? ((const int32_t *)p->buf)[p->js[a]] : ((const int64_t *)p->buf)[p->js[a]];
        if (v < p->lo || v > p->hi) return 0;
    }
    return 1;
}

static int write_inputs(Loop *L, int i) {
    const Slave *s = &L->slaves[i];
    for (int j = 0; j < s->nw; j++) {
        const Batch *b = &s->w[j];
        int st;
        if (s->fmi3) {
            for (int q = 0; q < b->nparts; q++) {
                if (!in_range(&b->part[q])) {    /* the handler raises the slave's own error */
                    if (on_status(L, i, OP_SET, j, -1, 0.0, 0.0) >= 0) {
                        PyGILState_STATE gil = PyGILState_Ensure();
                        PyErr_SetString(PyExc_RuntimeError, "cosim.native._loop: an input out of its range was accepted");
                        PyGILState_Release(gil);
                    }
                    return -1;
                }
                scatter(b, &b->part[q]);
            }
        }
        L->busy_slave = i;
        L->busy_op = OP_SET;
        st = s->fmi3 ? ((set3_fn)b->fn)(s->comp, b->vr, b->n, b->buf, b->nvalues)
                     : ((set_fn)b->fn)(s->comp, b->vr, b->n, b->buf);
        if (st && on_status(L, i, OP_SET, j, st, 0.0, 0.0) < 0) return -1;
    }
    return 0;
}

static int read_outputs(Loop *L, int i) {
    const Slave *s = &L->slaves[i];
    for (int j = 0; j < s->nr; j++) {
        const Batch *b = &s->r[j];
        int st;
        L->busy_slave = i;
        L->busy_op = OP_GET;
        st = s->fmi3 ? ((get3_fn)b->fn)(s->comp, b->vr, b->n, b->buf, b->nvalues)
                     : ((get_fn)b->fn)(s->comp, b->vr, b->n, b->buf);
        if (st && on_status(L, i, OP_GET, j, st, 0.0, 0.0) < 0) return -1;
        for (int q = 0; q < b->nparts; q++) gather3(b, &b->part[q]);
    }
    return 0;
}

/* the value of a call of a Python callback of a slave, under the GIL: NULL when it raised (its
 * exception stays set in this thread's state); busy_slave is -1 meanwhile, so that the call in
 * progress is what the slave's own wrappers say (cosim.run_state.CALL), as on the Python path */
static PyObject *py_call(Loop *L, PyObject *f, PyObject *arg) {
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *r;
    L->busy_slave = L->busy_op = -1;
    r = arg ? PyObject_CallOneArg(f, arg) : PyObject_CallNoArgs(f);
    PyGILState_Release(gil);
    return r;
}

static void py_decref(PyObject *o) {
    PyGILState_STATE gil;
    if (!o) return;
    gil = PyGILState_Ensure();
    Py_DECREF(o);
    PyGILState_Release(gil);
}

/* a slave stepped by Python: step(t, h) from t by h [s] ending at base step end; 1 done, 0
 * terminated, -1 error; its left limits (code 2) noted at end */
static int py_step(Loop *L, Slave *s, double t, double h, int64_t end) {
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *r;
    long code = -1;
    L->busy_slave = L->busy_op = -1;
    s->left_at = -1;
    r = PyObject_CallFunction(s->step_cb, "dd", t, h);
    if (r) {
        code = PyLong_AsLong(r);
        Py_DECREF(r);
        if (code < 0 || code > 2) {
            if (!PyErr_Occurred())
                PyErr_Format(PyExc_RuntimeError, "cosim.native._loop: a slave's step returned %ld", code);
            code = -1;
        }
    }
    PyGILState_Release(gil);
    if (code == 2) s->left_at = end;
    return code < 0 ? -1 : code > 0;
}

/* 1 done, 0 terminated, -1 error. FMI 3.0: a status other than OK, terminateSimulation, an early
 * return or eventHandlingNeeded (of an FMU in event mode) goes to the slave's handler, which reads
 * the flags fmi3DoStep wrote (its own ctypes objects) and handles the event as the Python path does. */
static int do_step(Loop *L, int i, double t, double h, int64_t end) {
    Slave *s = &L->slaves[i];
    int st;
    if (s->py) return py_step(L, s, t, h, end);
    L->busy_slave = i;
    L->busy_op = OP_STEP;
    if (s->fmi3) {
        st = ((step3_fn)s->dostep)(s->comp, t, h, s->no_set_prior, s->ev, s->term, s->early, s->last);
        if (st == 0 && !*s->term && !*s->early && !(*s->ev && s->event_mode)) return 1;
    } else {
        st = ((step_fn)s->dostep)(s->comp, t, h, 1);
        if (st == 0) return 1;
    }
    return on_status(L, i, OP_STEP, 0, st, t, h);
}

static void gather(const Loop *L, int g) {
    const Gather *G = &L->gathers[g];
    for (int j = 0; j < G->ntake; j++) {
        const Take *t = &G->take[j];
        if (t->kind == KIND_REAL) {
            const double *y = t->y;
            double *u = t->u;
            for (Py_ssize_t a = 0; a < t->n; a++) u[a] = y[t->src[a]];
        } else if (t->kind == KIND_INT32) {
            const int32_t *y = t->y;
            int32_t *u = t->u;
            for (Py_ssize_t a = 0; a < t->n; a++) u[a] = y[t->src[a]];
        } else {                         /* int64 or uint64: the bits */
            const int64_t *y = t->y;
            int64_t *u = t->u;
            for (Py_ssize_t a = 0; a < t->n; a++) u[a] = y[t->src[a]];
        }
    }
    for (int j = 0; j < G->ntr; j++) {
        const Transform *t = &G->tr[j];
        for (Py_ssize_t a = 0; a < t->n; a++) t->u[a] = t->u[a] * t->f[a];
        for (Py_ssize_t a = 0; a < t->n; a++) t->u[a] = t->u[a] + t->o[a];
    }
}

/* _FeedthroughRefresh.__call__ at base step k1 */
static int refresh(Loop *L, int64_t k1) {
    const Due_phase *R = &L->refresh[k1 % L->nrefresh];
    if (!R->ndue) return 0;
    for (int sweep = 0; sweep < L->max_sweeps; sweep++) {
        int changed = 0;
        for (int j = 0; j < R->ndue; j++) {
            const Due *d = &R->due[j];
            int differs = 0;
            memcpy(L->scratch, d->u, (size_t)d->n * sizeof(double));
            gather(L, d->gather);
            for (Py_ssize_t a = 0; a < d->n; a++) {
                double old = L->scratch[a], now = d->u[a];
                if (fabs(now - old) > L->tol * (1.0 + fabs(old))) {
                    differs = 1;
                    break;
                }
            }
            if (!differs) continue;      /* its outputs were read with these inputs */
            changed = 1;
            if (write_inputs(L, d->slave) < 0 || read_outputs(L, d->slave) < 0) return -1;
            L->calls++;
        }
        L->sweeps++;
        if (!changed) return 0;
    }
    return 0;
}

/* Jacobi.step: 1 done, 0 terminated (L->slave), -1 error */
static int step_jacobi(Loop *L, int64_t k) {
    const Phase *P = &L->phases[k % L->nphases];
    double t = time_of(L, k);
    if (P->gather >= 0) gather(L, P->gather);
    for (int j = 0; j < P->nstep; j++) {
        int i = P->step[j].slave, r;
        if (write_inputs(L, i) < 0) return -1;
        r = do_step(L, i, t, time_of(L, k + P->step[j].m) - t, k + P->step[j].m);
        if (r <= 0) {
            L->slave = i;
            return r;
        }
    }
    for (int j = 0; j < P->nread; j++)
        if (read_outputs(L, P->read[j]) < 0) return -1;
    if (L->nrefresh && refresh(L, k + 1) < 0) return -1;
    return 1;
}

/* GaussSeidel.step: 1 done, 0 terminated (L->slave), -1 error */
static int step_gauss_seidel(Loop *L, int64_t k) {
    double t = time_of(L, k);
    for (int j = 0; j < L->nphases; j++) {
        const Entry *e = &L->entries[j];
        int r;
        if (k % e->m) continue;
        gather(L, e->gather);
        if (write_inputs(L, e->slave) < 0) return -1;
        r = do_step(L, e->slave, t, time_of(L, k + e->m) - t, k + e->m);
        if (r <= 0) {
            L->slave = e->slave;
            return r;
        }
        if ((e->m == 1 || !L->nrefresh) && read_outputs(L, e->slave) < 0) return -1;
    }
    if (L->nrefresh) {
        for (int j = 0; j < L->nphases; j++) {
            const Entry *e = &L->entries[j];
            if (e->m > 1 && (k + 1) % e->m == 0 && read_outputs(L, e->slave) < 0) return -1;
        }
        if (refresh(L, k + 1) < 0) return -1;
    }
    return 1;
}

/* VariableStep._sub's mechanics (MODE_SUB): from base step k the gather g, then per entry j of the
 * steps its inputs set and fmi2DoStep(t_k, t_{end[j]} - t_k), the outputs of the reading slaves read,
 * and the feedthrough refresh of base step refresh_k. 1 done, 0 terminated (L->slave), -1 error */
typedef struct { int g, nsteps, nreads; int *slave, *read; int64_t *end; int64_t refresh_k; } Sub;

/* the q-th sub-step's tables from base step k over H, what VariableStep._sub steps and reads: the
 * slaves in index order, a continuous one stepping to k + H and read, a sampled one due at k stepping
 * over its period unless it was stepped from k already, and read where its period ends at k + H */
static void build_sub(Loop *L, int q, int64_t k, int64_t H, Sub *S) {
    int mask = 0, b = 0;
    S->slave = L->sub_slave + (size_t)q * L->nslaves;
    S->read = L->sub_read + (size_t)q * L->nslaves;
    S->end = L->sub_end + (size_t)q * L->nslaves;
    S->nsteps = S->nreads = 0;
    S->refresh_k = k + H;
    for (int i = 0; i < L->nslaves; i++) {
        int64_t m = L->mult[i];
        if (m == 1) {
            S->slave[S->nsteps] = i;
            S->end[S->nsteps++] = k + H;
            S->read[S->nreads++] = i;
            continue;
        }
        if (k % m == 0) {
            mask |= 1 << b;
            if (L->sampled_from[i] != k) {
                S->slave[S->nsteps] = i;
                S->end[S->nsteps++] = k + m;
            }
        }
        if ((k + H) % m == 0) S->read[S->nreads++] = i;
        b++;
    }
    S->g = L->mask_gather[mask];
}

static int sub_step(Loop *L, int64_t k, Sub *S) {
    double t = time_of(L, k);
    gather(L, S->g);
    for (int j = 0; j < S->nsteps; j++) {
        int i = S->slave[j], r;
        if (write_inputs(L, i) < 0) return -1;
        L->tally[i]++;                      /* a doStep begun (its inputs set), as VariableStep._sub counts */
        r = do_step(L, i, t, time_of(L, S->end[j]) - t, S->end[j]);
        if (r <= 0) {
            L->slave = i;
            return r;
        }
        if (L->mult[i] > 1) L->sampled_from[i] = k;
    }
    for (int j = 0; j < S->nreads; j++)
        if (read_outputs(L, S->read[j]) < 0) return -1;
    if (L->nrefresh && refresh(L, S->refresh_k) < 0) return -1;
    return 1;
}

static int sub_mode(const Loop *L, const char *what) {
    if (L->ready && L->gauss_seidel == MODE_SUB) return 0;
    PyErr_Format(PyExc_RuntimeError, "%s() on a Loop whose program has a schedule of its own (or none)", what);
    return -1;
}

/* the ints of a tuple of slave indices into out[] (nslaves at most); the count, -1 on error */
static int tuple_slaves(Loop *L, PyObject *tup) {
    Py_ssize_t n = PyTuple_GET_SIZE(tup);
    if (n > L->nslaves) {
        PyErr_SetString(PyExc_ValueError, "a tuple of slaves is too long");
        return -1;
    }
    for (Py_ssize_t a = 0; a < n; a++) {
        long v = PyLong_AsLong(PyTuple_GET_ITEM(tup, a));
        if (v == -1 && PyErr_Occurred()) return -1;
        if (v < 0 || v >= L->nslaves) {
            PyErr_SetString(PyExc_ValueError, "a slave index out of range");
            return -1;
        }
        L->att_slave[a] = (int)v;
    }
    return (int)n;
}

/* k >= 0 and H >= lowest base steps with k + H and k + the longest period within int64 */
static int sub_bounds(const Loop *L, long long k, long long H, long long lowest, const char *what) {
    if (k >= 0 && H >= lowest && k <= INT64_MAX - H - INT32_MAX) return 0;
    PyErr_Format(PyExc_ValueError, "%s(k, H): bad base steps (%lld, %lld)", what, k, H);
    return -1;
}

static PyObject *Loop_sub(Loop *L, PyObject *args) {
    long long k, H;
    int r;
    Sub S;
    if (!PyArg_ParseTuple(args, "LL:sub", &k, &H) || sub_mode(L, "sub") < 0 || sub_bounds(L, k, H, 1, "sub") < 0)
        return NULL;
    build_sub(L, 0, k, H, &S);
    L->slave = -1;
    L->busy_slave = L->busy_op = -1;
    L->k = k;
    Py_BEGIN_ALLOW_THREADS
    r = sub_step(L, k, &S);
    Py_END_ALLOW_THREADS
    L->busy_slave = L->busy_op = -1;
    if (r < 0) return NULL;
    return PyLong_FromLongLong(r == 0 ? L->slave : -1);
}

/* ---- MODE_SUB with the states in C: VariableStep._save, _restore and one attempt of _double ---- */

/* the saved state of slave i replaced by its current one: the old one freed first, then
 * fmi2GetFMUstate, as VariableStep._save does (0, or -1 when a status handler raised) */
static int save_state(Loop *L, int i) {
    Slave *s = &L->slaves[i];
    void *state = NULL;
    int st;
    if (s->py) {                    /* its own free_state of the old one, then get_state, as _save */
        PyObject *old = s->pystate, *r;
        s->pystate = NULL;
        if (old) {
            r = py_call(L, s->free_cb, old);
            py_decref(old);
            if (!r) return -1;
            py_decref(r);
        }
        if (!(s->pystate = py_call(L, s->get_cb, NULL))) return -1;
        L->tally[L->nslaves + i]++;
        return 0;
    }
    L->busy_slave = i;
    if (s->state) {
        void *old = s->state;
        s->state = NULL;
        L->busy_op = OP_FREE_STATE;
        st = ((state_ptr_fn)s->free_state)(s->comp, &old);
        if (st && on_status(L, i, OP_FREE_STATE, 0, st, 0.0, 0.0) < 0) return -1;
    }
    L->busy_op = OP_GET_STATE;
    st = ((state_ptr_fn)s->get_state)(s->comp, &state);
    if (st && on_status(L, i, OP_GET_STATE, 0, st, 0.0, 0.0) < 0) return -1;
    s->state = state;
    L->tally[L->nslaves + i]++;
    return 0;
}

static int restore_state(Loop *L, int i) {
    Slave *s = &L->slaves[i];
    int st;
    if (s->py && s->pystate) {
        PyObject *r = py_call(L, s->set_cb, s->pystate);
        if (!r) return -1;
        py_decref(r);
        L->tally[2 * L->nslaves + i]++;
        return 0;
    }
    if (s->py ? !s->pystate : !s->state) {
        PyGILState_STATE gil = PyGILState_Ensure();
        PyErr_Format(PyExc_RuntimeError, "cosim.native._loop: slave %d has no saved state to restore", i);
        PyGILState_Release(gil);
        return -1;
    }
    L->busy_slave = i;
    L->busy_op = OP_SET_STATE;
    st = ((state_fn)s->set_state)(s->comp, s->state);
    if (st && on_status(L, i, OP_SET_STATE, 0, st, 0.0, 0.0) < 0) return -1;
    L->tally[2 * L->nslaves + i]++;
    return 0;
}

/* the master's buffers copied into snapshot slot q (VariableStep._outputs), or back (_restore_outputs) */
static void snap(Loop *L, int q) {
    for (int j = 0; j < L->nbuffers; j++) memcpy(L->buffers[j].slot[q], L->buffers[j].live, L->buffers[j].bytes);
}

static void recall(Loop *L, int q) {
    for (int j = 0; j < L->nbuffers; j++) memcpy(L->buffers[j].live, L->buffers[j].slot[q], L->buffers[j].bytes);
}

static int restore_all(Loop *L, int n, int slot) {
    for (int j = 0; j < n; j++)
        if (restore_state(L, L->att_slave[j]) < 0) return -1;
    if (slot >= 0) recall(L, slot);
    return 0;
}

static int parse_slaves_slot(Loop *L, PyObject *slaves, int slot, const char *what) {
    int n;
    if (sub_mode(L, what) < 0) return -1;
    if (!L->states) {
        PyErr_Format(PyExc_RuntimeError, "%s(): the program keeps the FMU states in Python", what);
        return -1;
    }
    if (slot < -1 || slot >= NSLOTS) {
        PyErr_Format(PyExc_ValueError, "%s(): no snapshot slot %d", what, slot);
        return -1;
    }
    if ((n = tuple_slaves(L, slaves)) < 0) return -1;
    L->busy_slave = L->busy_op = -1;
    return n;
}

static PyObject *Loop_save(Loop *L, PyObject *args) {
    PyObject *slaves;
    int slot, n, r = 0;
    if (!PyArg_ParseTuple(args, "O!i:save", &PyTuple_Type, &slaves, &slot)
        || (n = parse_slaves_slot(L, slaves, slot, "save")) < 0)
        return NULL;
    Py_BEGIN_ALLOW_THREADS
    for (int j = 0; j < n && r == 0; j++) r = save_state(L, L->att_slave[j]);
    if (r == 0 && slot >= 0) snap(L, slot);
    Py_END_ALLOW_THREADS
    L->busy_slave = L->busy_op = -1;
    if (r < 0) return NULL;
    Py_RETURN_NONE;
}

static PyObject *Loop_restore(Loop *L, PyObject *args) {
    PyObject *slaves;
    int slot, n, r;
    if (!PyArg_ParseTuple(args, "O!i:restore", &PyTuple_Type, &slaves, &slot)
        || (n = parse_slaves_slot(L, slaves, slot, "restore")) < 0)
        return NULL;
    Py_BEGIN_ALLOW_THREADS
    r = restore_all(L, n, slot);
    Py_END_ALLOW_THREADS
    L->busy_slave = L->busy_op = -1;
    if (r < 0) return NULL;
    Py_RETURN_NONE;
}

/* One attempt of step doubling (VariableStep._double's mechanics) from base step k over H: the coarse
 * sub-step, the buffers into slot 2, the states of the restored slaves set and the buffers of slot 0
 * recalled, the first half, the buffers into slot 1, the second half from k + H / 2. Each sub-step's
 * tables are made as it begins (a sampled slave the coarse step stepped from k is not stepped again). */
static int attempt(Loop *L, int64_t k, int64_t H, int nrestore) {
    int64_t h2 = H / 2;
    Sub S;
    int r;
    build_sub(L, 0, k, H, &S);
    if ((r = sub_step(L, k, &S)) <= 0) return r;
    snap(L, 2);
    if (restore_all(L, nrestore, 0) < 0) return -1;
    build_sub(L, 1, k, h2, &S);
    if ((r = sub_step(L, k, &S)) <= 0) return r;
    snap(L, 1);
    L->k = k + h2;
    build_sub(L, 2, k + h2, h2, &S);
    return sub_step(L, k + h2, &S);
}

static PyObject *Loop_attempt(Loop *L, PyObject *args) {
    long long k, H;
    int n, r;
    PyObject *slaves;
    if (!PyArg_ParseTuple(args, "LLO!:attempt", &k, &H, &PyTuple_Type, &slaves)
        || (n = parse_slaves_slot(L, slaves, 0, "attempt")) < 0 || sub_bounds(L, k, H, 2, "attempt") < 0)
        return NULL;
    L->slave = -1;
    L->k = k;
    Py_BEGIN_ALLOW_THREADS
    r = attempt(L, k, H, n);
    Py_END_ALLOW_THREADS
    L->busy_slave = L->busy_op = -1;
    if (r < 0) return NULL;
    return PyLong_FromLongLong(r == 0 ? L->slave : -1);
}

/* (doSteps begun, states saved, states restored), each a tuple with one count per slave */
static PyObject *Loop_tallies(Loop *L, PyObject *unused) {
    PyObject *out;
    if (sub_mode(L, "tallies") < 0 || !(out = PyTuple_New(3))) return NULL;
    for (int q = 0; q < 3; q++) {
        PyObject *row = PyTuple_New(L->nslaves);
        if (!row) {
            Py_DECREF(out);
            return NULL;
        }
        for (int i = 0; i < L->nslaves; i++) {
            PyObject *v = PyLong_FromLongLong(L->tally[q * L->nslaves + i]);
            if (!v) {
                Py_DECREF(row);
                Py_DECREF(out);
                return NULL;
            }
            PyTuple_SET_ITEM(row, i, v);
        }
        PyTuple_SET_ITEM(out, q, row);
    }
    return out;
}

/* A pending exception dropped if it is a cosim.errors.CosimError, as VariableStep.finish drops those
 * (the slave failed; it is freed next); any other stays pending: -1 (0: none pending, or dropped). */
static int drop_cosim_error(void) {
    static PyObject *cosim_error = NULL;
    PyObject *type, *value, *tb;
    if (!PyErr_Occurred()) return 0;
    PyErr_Fetch(&type, &value, &tb);
    if (!cosim_error) {
        PyObject *m = PyImport_ImportModule("cosim.errors");
        cosim_error = m ? PyObject_GetAttrString(m, "CosimError") : NULL;
        Py_XDECREF(m);
        if (!cosim_error) {            /* cannot tell: keep the slave's exception, not the import's */
            PyErr_Clear();
            PyErr_Restore(type, value, tb);
            return -1;
        }
    }
    if (PyErr_GivenExceptionMatches(type, cosim_error)) {
        Py_XDECREF(type);
        Py_XDECREF(value);
        Py_XDECREF(tb);
        return 0;
    }
    PyErr_Restore(type, value, tb);
    return -1;
}

/* every saved state freed (VariableStep.finish): a status other than OK goes to the handler, an
 * ME slave's free_state is its own; a CosimError of either is dropped (the slave failed; it is freed
 * next), any other exception is raised once every state is freed (the first one) */
static PyObject *Loop_free_states(Loop *L, PyObject *unused) {
    PyObject *ptype = NULL, *pvalue = NULL, *ptb = NULL;
    if (sub_mode(L, "free_states") < 0) return NULL;
    for (int i = 0; L->states && i < L->nslaves; i++) {
        Slave *s = &L->slaves[i];
        void *old = s->state;
        int st;
        if (s->py && s->pystate) {
            PyObject *state = s->pystate, *r;
            s->pystate = NULL;
            r = PyObject_CallOneArg(s->free_cb, state);
            Py_DECREF(state);
            Py_XDECREF(r);
        } else if (old) {
            s->state = NULL;
            Py_BEGIN_ALLOW_THREADS
            st = ((state_ptr_fn)s->free_state)(s->comp, &old);
            if (st) on_status(L, i, OP_FREE_STATE, 0, st, 0.0, 0.0);
            Py_END_ALLOW_THREADS
        } else {
            continue;
        }
        if (drop_cosim_error() < 0) {
            if (ptype) PyErr_Clear();        /* the first one is raised */
            else PyErr_Fetch(&ptype, &pvalue, &ptb);
        }
    }
    if (ptype) {
        PyErr_Restore(ptype, pvalue, ptb);
        return NULL;
    }
    Py_RETURN_NONE;
}

static void record_row(const Loop *L, double *row, int64_t k) {
    row[0] = time_of(L, k);
    for (int j = 0; j < L->ncols; j++) {
        const Cell *c = &L->cols[j];
        row[j + 1] = c->kind == KIND_REAL ? *(const double *)c->p : (double)*(const int32_t *)c->p;
    }
}

/* whether a slave stepped by Python ended its last step at base step k with left limits */
static int left_limits_at(const Loop *L, int64_t k) {
    for (int j = 0; j < L->npy; j++)
        if (L->slaves[L->pyslave[j]].left_at == k) return 1;
    return 0;
}

static int all_finite(const Loop *L) {
    for (int j = 0; j < L->nfinite; j++)
        if (!isfinite(*L->finite[j])) return 0;
    return 1;
}

/* ---- the Python type -------------------------------------------------------------------------- */

static PyObject *Loop_run(Loop *L, PyObject *args) {
    long long k, stop, end, every;
    int check;
    unsigned long long row_addr;
    Py_ssize_t free_rows;
    double *rows;
    if (!PyArg_ParseTuple(args, "LLLLpKn:run", &k, &stop, &end, &every, &check, &row_addr, &free_rows))
        return NULL;
    if (!L->ready || L->gauss_seidel == MODE_SUB) {
        PyErr_SetString(PyExc_RuntimeError, "run() on a Loop whose program was not read (or has no schedule)");
        return NULL;
    }
    if (k < 0 || every < 1 || free_rows < 1 || !row_addr || end > stop) {
        PyErr_SetString(PyExc_ValueError, "run(k, stop, end, every, check, row address, free rows): bad bounds");
        return NULL;
    }
    rows = (double *)(uintptr_t)row_addr;
    L->rows = 0;
    L->slave = -1;
    L->busy_slave = L->busy_op = -1;
    while (k < end) {
        int r;
        L->k = k;
        if (PyErr_CheckSignals() < 0) return NULL;
        if (stop_requested) return PyLong_FromLong(STOPPED);
        Py_BEGIN_ALLOW_THREADS
        r = L->gauss_seidel ? step_gauss_seidel(L, k) : step_jacobi(L, k);
        Py_END_ALLOW_THREADS
        L->busy_slave = L->busy_op = -1;
        if (r < 0) return NULL;
        if (r == 0) return PyLong_FromLong(TERMINATED);
        k++;
        L->k = k;
        if (k % every == 0 || k == stop) {
            if (left_limits_at(L, k)) return PyLong_FromLong(LEFT_LIMITS);
            record_row(L, rows + L->rows * (L->ncols + 1), k);
            L->rows++;
        }
        if (check && !all_finite(L)) return PyLong_FromLong(NONFINITE);
        if (L->rows == free_rows && k < end) return PyLong_FromLong(BLOCK_FULL);
    }
    return PyLong_FromLong(DONE);
}

/* ---- CVODE's right-hand side and root function of a Model Exchange FMU, in C ----------------------
 *
 * cosim/fmi/me_integrator.py gives CVODE these two functions (me_rhs, me_root: the addresses ME_RHS,
 * ME_ROOT of the module) instead of Python callbacks, with an MECallbacks as CVODE's user data: they make
 * the calls of Integrator.f and Integrator.g in their order (SetTime, SetContinuousStates,
 * GetDerivatives or GetEventIndicators, by the FMU's own function pointers, FMI 2.0 and 3.0 alike), so
 * the solver sees the same values, and no Python runs per evaluation. What is not OK goes to the
 * integrator's handler (a ctypes callback, which takes the GIL): a status other than OK (which 0-3: the
 * call; the handler logs a warning and returns 0, or keeps the error as Integrator.failure and returns
 * -1, which stops CVODE), a non-finite derivative (4) or event indicator (5) among the values (the
 * handler refuses it, or returns 0 when their sum merely overflowed). A stop signal: each evaluation
 * runs the Python signal handlers first (PyErr_CheckSignals, under the GIL: cosim.lifecycle's handler
 * calls request_stop) and returns -1 once a stop is requested, which the integrator turns into
 * StopSignal after the CVode call, as its Python callbacks do; an exception of a signal handler
 * itself (a KeyboardInterrupt outside a run) is kept for take_callback_error(). */

typedef int (*me_time_fn)(void *, double);
typedef int (*me_vec_fn)(void *, double *, size_t);
typedef double *(*array_fn)(void *);
typedef int (*me_handler_fn)(int64_t, int64_t, double, double *, int64_t);
/* the layout of cosim.fmi.me_integrator._CCallbacks (ctypes), field by field */
typedef struct {
    void *comp;
    me_time_fn set_time;
    me_vec_fn set_x, get_dx, get_z;
    array_fn array;              /* N_VGetArrayPointer of SUNDIALS */
    me_handler_fn handler;
    int64_t nx, nz, discrete;
} MECallbacks;

static PyObject *callback_error = NULL;     /* an exception of a signal handler, for take_callback_error() */

/* -1 when a stop is requested (or a signal handler raised), else 0 */
static int me_signals(void) {
    PyGILState_STATE gil = PyGILState_Ensure();
    int r = 0;
    if (PyErr_CheckSignals() < 0) {
        PyObject *type, *value, *tb;
        PyErr_Fetch(&type, &value, &tb);
        PyErr_NormalizeException(&type, &value, &tb);
        if (tb) PyException_SetTraceback(value, tb);
        Py_XDECREF(type);
        Py_XDECREF(tb);
        Py_XDECREF(callback_error);
        callback_error = value;
        r = -1;
    }
    PyGILState_Release(gil);
    return r || stop_requested ? -1 : 0;
}

static int me_finite(const MECallbacks *m, int which, double t, double *v, int64_t n) {
    double total = 0.0;
    for (int64_t a = 0; a < n; a++) total += v[a];
    if (total - total == 0.0) return 0;           /* as Integrator.f: the sum is finite */
    return m->handler(which, 0, t, v, n);
}

#define ME_CALL(which, call) do { int st_ = (call); \
        if (st_ && m->handler(which, st_, t, NULL, 0) < 0) return -1; } while (0)

static int me_rhs(double t, void *y, void *ydot, void *user_data) {
    const MECallbacks *m = user_data;
    double *dx = m->array(ydot);
    if (me_signals() < 0) return -1;
    ME_CALL(0, m->set_time(m->comp, t));
    if (m->discrete) {
        dx[0] = 0.0;
        return 0;
    }
    ME_CALL(1, m->set_x(m->comp, m->array(y), (size_t)m->nx));
    ME_CALL(2, m->get_dx(m->comp, dx, (size_t)m->nx));
    return me_finite(m, 4, t, dx, m->nx);
}

static int me_root(double t, void *y, double *gout, void *user_data) {
    const MECallbacks *m = user_data;
    if (me_signals() < 0) return -1;
    ME_CALL(0, m->set_time(m->comp, t));
    if (!m->discrete) ME_CALL(1, m->set_x(m->comp, m->array(y), (size_t)m->nx));
    ME_CALL(3, m->get_z(m->comp, gout, (size_t)m->nz));
    return me_finite(m, 5, t, gout, m->nz);
}

static PyObject *take_callback_error(PyObject *self, PyObject *unused) {
    PyObject *e = callback_error;
    (void)self;
    callback_error = NULL;
    if (!e) Py_RETURN_NONE;
    return e;
}

/* ---- stop requests and the exit guard ----------------------------------------------------------- */

static PyObject *request_stop(PyObject *self, PyObject *arg) {
    (void)self;
    stop_requested = PyObject_IsTrue(arg) ? 1 : 0;
    Py_RETURN_NONE;
}

static void exit_hook(int status, void *unused) {
    PyObject *cb = exit_callback;
    PyGILState_STATE gil;
    (void)unused;
    if (!cb || !Py_IsInitialized()) return;
    exit_callback = NULL;          /* once */
    gil = PyGILState_Ensure();
    PyObject *r = PyObject_CallFunction(cb, "i", status);
    if (!r) PyErr_Clear();
    Py_XDECREF(r);
    Py_DECREF(cb);
    PyGILState_Release(gil);
}

static PyObject *set_exit_callback(PyObject *self, PyObject *cb) {
    (void)self;
    if (cb != Py_None && !PyCallable_Check(cb)) {
        PyErr_SetString(PyExc_TypeError, "set_exit_callback(f): f must be callable or None");
        return NULL;
    }
    if (!exit_hook_registered) {
        if (on_exit(exit_hook, NULL) != 0) {
            PyErr_SetString(PyExc_RuntimeError, "on_exit() failed");
            return NULL;
        }
        exit_hook_registered = 1;
    }
    Py_XDECREF(exit_callback);
    exit_callback = cb == Py_None ? NULL : cb;
    Py_XINCREF(exit_callback);
    Py_RETURN_NONE;
}

/* the callbacks of the slaves stepped by Python: python is None (there are none) or a tuple with one
 * item per slave, None for one that C steps, (step, get_state, set_state, free_state) for one of
 * them (the state calls may be None when the program keeps no states) */
static int read_python(Loop *L, PyObject *python) {
    int n = 0;
    for (int i = 0; i < L->nslaves; i++) n += L->slaves[i].py;
    if (python == Py_None && n == 0) return 0;
    if (!PyTuple_Check(python) || PyTuple_GET_SIZE(python) != L->nslaves) {
        PyErr_SetString(PyExc_TypeError, "Loop(..., python): a tuple with an item per slave");
        return -1;
    }
    if (!(L->pyslave = alloc(L, n, sizeof(int)))) return -1;
    for (int i = 0; i < L->nslaves; i++) {
        Slave *s = &L->slaves[i];
        PyObject *cbs = PyTuple_GET_ITEM(python, i);
        if (!s->py) {
            if (cbs == Py_None) continue;
            PyErr_Format(PyExc_TypeError, "Loop(..., python): slave %d is stepped in C", i);
            return -1;
        }
        if (!PyTuple_Check(cbs) || PyTuple_GET_SIZE(cbs) != 4 || !PyCallable_Check(PyTuple_GET_ITEM(cbs, 0))
            || (L->states && !(PyCallable_Check(PyTuple_GET_ITEM(cbs, 1)) && PyCallable_Check(PyTuple_GET_ITEM(cbs, 2))
                               && PyCallable_Check(PyTuple_GET_ITEM(cbs, 3))))) {
            PyErr_Format(PyExc_TypeError, "Loop(..., python): slave %d needs (step, get, set, free)", i);
            return -1;
        }
        s->step_cb = PyTuple_GET_ITEM(cbs, 0);
        s->get_cb = PyTuple_GET_ITEM(cbs, 1);
        s->set_cb = PyTuple_GET_ITEM(cbs, 2);
        s->free_cb = PyTuple_GET_ITEM(cbs, 3);
        L->pyslave[L->npy++] = i;
    }
    Py_INCREF(python);
    L->python = python;             /* holds the callbacks */
    return 0;
}

static int Loop_init(Loop *L, PyObject *args, PyObject *kw) {
    static char *names[] = {"program", "doubles", "on_status", "python", NULL};
    PyObject *program, *doubles, *handler, *python = Py_None;
    Py_buffer pb, db;
    Reader r;
    int rc;
    if (L->nblocks) {
        PyErr_SetString(PyExc_TypeError, "a Loop is initialized once");
        return -1;
    }
    if (!PyArg_ParseTupleAndKeywords(args, kw, "OOO|O:Loop", names, &program, &doubles, &handler, &python))
        return -1;
    if (!PyCallable_Check(handler)) {
        PyErr_SetString(PyExc_TypeError, "on_status must be callable");
        return -1;
    }
    if (PyObject_GetBuffer(program, &pb, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return -1;
    if (PyObject_GetBuffer(doubles, &db, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
        PyBuffer_Release(&pb);
        return -1;
    }
    if (pb.itemsize != 8 || !pb.format || (strcmp(pb.format, "q") && strcmp(pb.format, "l"))
        || db.itemsize != 8 || !db.format || strcmp(db.format, "d") || db.len < 4 * 8) {
        PyErr_SetString(PyExc_TypeError, "Loop(program, doubles, on_status): an int64 and a float64 array");
        rc = -1;
    } else {
        r.p = pb.buf;
        r.n = pb.len / 8;
        r.i = 0;
        rc = read_program(L, &r, db.buf);
    }
    PyBuffer_Release(&pb);
    PyBuffer_Release(&db);
    if (rc == 0) rc = read_python(L, python);
    if (rc == 0) {
        Py_INCREF(handler);
        L->on_status = handler;
        L->ready = 1;
    }
    return rc;
}

static void Loop_dealloc(Loop *L) {
    for (int i = 0; L->slaves && i < L->nslaves; i++) Py_CLEAR(L->slaves[i].pystate);
    Py_XDECREF(L->python);
    for (Py_ssize_t j = 0; j < L->nblocks; j++) PyMem_Free(L->blocks[j]);
    PyMem_Free(L->blocks);
    Py_XDECREF(L->on_status);
    Py_TYPE(L)->tp_free((PyObject *)L);
}

static PyMethodDef Loop_methods[] = {
    {"run", (PyCFunction)Loop_run, METH_VARARGS,
     "run(k, stop, end, every, check, row_address, free_rows) -> code\n\n"
     "Advance from base step k toward end (<= stop). A row is written at every base step that is a\n"
     "multiple of every, and at stop, to row_address (free_rows rows of 1 + columns doubles); every\n"
     "Real output is checked for NaN/Inf after each step if check. Returns DONE (k reached end),\n"
     "BLOCK_FULL, TERMINATED (Loop.slave terminated in step Loop.k), NONFINITE (after step\n"
     "Loop.k - 1), LEFT_LIMITS (a slave stepped through Python had an event at base step Loop.k, to be\n"
     "recorded: its row not written, not checked) or STOPPED (request_stop(True) was called; step Loop.k not begun). Loop.k is the next base step (on an exception: the step that failed),\n"
     "Loop.rows the rows written."},
    {"sub", (PyCFunction)Loop_sub, METH_VARARGS,
     "sub(k, H) -> the slave that terminated, or -1\n\n"
     "One Jacobi step of the variable-step master from base step k over H base steps (a program without\n"
     "a schedule): the gather of the stepping slaves, per stepping slave its inputs set and its doStep\n"
     "(a sampled one's over its period, once per instant), the outputs read of the continuous slaves and\n"
     "of the sampled ones whose period ends at k + H, then the feedthrough refresh of base step k + H."},
    {"save", (PyCFunction)Loop_save, METH_VARARGS,
     "save(slaves, slot): per slave of the tuple its saved FMU state freed and its current one got,\n"
     "then (slot >= 0) the master's buffers copied into snapshot slot"},
    {"restore", (PyCFunction)Loop_restore, METH_VARARGS,
     "restore(slaves, slot): per slave its saved FMU state set, then (slot >= 0) the buffers of the slot\n"
     "copied back"},
    {"attempt", (PyCFunction)Loop_attempt, METH_VARARGS,
     "attempt(k, H, slaves) -> the slave that terminated, or -1\n\n"
     "One attempt of step doubling: sub(k, H), the buffers into slot 2, the slaves' states restored and\n"
     "slot 0 recalled, sub(k, H / 2), the buffers into slot 1, sub(k + H / 2, H / 2)."},
    {"tallies", (PyCFunction)Loop_tallies, METH_NOARGS,
     "tallies() -> (doSteps begun, states saved, states restored), each a tuple of one count per slave,\n"
     "since the Loop was made (also those of calls that failed)"},
    {"free_states", (PyCFunction)Loop_free_states, METH_NOARGS,
     "free_states(): every saved FMU state freed (CosimErrors dropped, any other raised after)"},
    {NULL, NULL, 0, NULL}};

static PyMemberDef Loop_members[] = {
    {"k", T_LONGLONG, offsetof(Loop, k), READONLY, "the base step reached (or the one that failed)"},
    {"rows", T_LONGLONG, offsetof(Loop, rows), READONLY, "rows written by the last run()"},
    {"slave", T_LONGLONG, offsetof(Loop, slave), READONLY, "the slave that terminated (-1: none)"},
    {"sweeps", T_LONGLONG, offsetof(Loop, sweeps), READONLY, "feedthrough refresh sweeps made"},
    {"calls", T_LONGLONG, offsetof(Loop, calls), READONLY, "components refreshed"},
    {"busy_slave", T_LONGLONG, offsetof(Loop, busy_slave), READONLY, "the slave in an fmi2 call (-1: none)"},
    {"busy_op", T_LONGLONG, offsetof(Loop, busy_op), READONLY, "that call: OP_SET, OP_GET, OP_STEP, OP_GET_STATE, OP_SET_STATE, OP_FREE_STATE (-1: none)"},
    {NULL, 0, 0, 0, NULL}};

static PyTypeObject LoopType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "cosim.native._loop.Loop",
    .tp_basicsize = sizeof(Loop),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Loop(program, doubles, on_status, python=None): the compiled stepping loop of one run "
              "(see cosim/native/plan.py; python: the callbacks of the slaves it steps through Python).",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Loop_init,
    .tp_dealloc = (destructor)Loop_dealloc,
    .tp_methods = Loop_methods,
    .tp_members = Loop_members,
};

static PyMethodDef module_methods[] = {
    {"take_callback_error", take_callback_error, METH_NOARGS,
     "take_callback_error() -> the exception a signal handler raised inside me_rhs/me_root (once), or None"},
    {"request_stop", request_stop, METH_O,
     "request_stop(flag): while flag is true, Loop.run returns STOPPED before its next base step"},
    {"set_exit_callback", set_exit_callback, METH_O,
     "set_exit_callback(f): call f(status) if the process ends through exit() while f is set\n"
     "(an FMU calling exit()); None clears it"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT,
    .m_methods = module_methods,
    .m_name = "_loop",
    .m_doc = "The compiled stepping loop of the co-simulation master (see cosim.native).",
    .m_size = -1,
};

PyMODINIT_FUNC PyInit__loop(void) {
    PyObject *m;
    if (PyType_Ready(&LoopType) < 0 || !(m = PyModule_Create(&module))) return NULL;
    Py_INCREF(&LoopType);
    if (PyModule_AddObject(m, "Loop", (PyObject *)&LoopType) < 0
        || PyModule_AddIntConstant(m, "PROGRAM_VERSION", PROGRAM_VERSION) < 0
        || PyModule_AddIntConstant(m, "DONE", DONE) < 0 || PyModule_AddIntConstant(m, "BLOCK_FULL", BLOCK_FULL) < 0
        || PyModule_AddIntConstant(m, "TERMINATED", TERMINATED) < 0
        || PyModule_AddIntConstant(m, "NONFINITE", NONFINITE) < 0
        || PyModule_AddIntConstant(m, "STOPPED", STOPPED) < 0
        || PyModule_AddIntConstant(m, "LEFT_LIMITS", LEFT_LIMITS) < 0
        || PyModule_AddObject(m, "ME_RHS", PyLong_FromVoidPtr((void *)me_rhs)) < 0
        || PyModule_AddObject(m, "ME_ROOT", PyLong_FromVoidPtr((void *)me_root)) < 0
        || PyModule_AddIntConstant(m, "OP_SET", OP_SET) < 0 || PyModule_AddIntConstant(m, "OP_GET", OP_GET) < 0
        || PyModule_AddIntConstant(m, "OP_STEP", OP_STEP) < 0
        || PyModule_AddIntConstant(m, "OP_GET_STATE", OP_GET_STATE) < 0
        || PyModule_AddIntConstant(m, "OP_SET_STATE", OP_SET_STATE) < 0
        || PyModule_AddIntConstant(m, "OP_FREE_STATE", OP_FREE_STATE) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
