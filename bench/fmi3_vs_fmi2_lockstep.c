/*
 * The "c" harness of bench/fmi3_vs_fmi2.py: an FMI 2.0 FMU and its FMI 3.0 twin stepped in
 * lockstep from C, so no Python of the harness is timed. Both instances are made and
 * initialized by the caller (FMPy); per communication point k = 0..n: set the inputs at t_k,
 * get the outputs, doStep(t_k, h) unless k = n; one FMU's calls, then the other's (the order
 * alternates with k), each FMU's calls timed with CLOCK_MONOTONIC.
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <time.h>

typedef int (*Set2)(void *, const uint32_t[], size_t, const double[]);
typedef int (*Get2)(void *, const uint32_t[], size_t, double[]);
typedef int (*Step2)(void *, double, double, int);
typedef int (*Set3)(void *, const uint32_t[], size_t, const double[], size_t);
typedef int (*Get3)(void *, const uint32_t[], size_t, double[], size_t);
typedef int (*Step3)(void *, double, double, bool, bool *, bool *, bool *, double *);

/* one FMU: its instance and its set/get/doStep functions of Float64 (Real) values */
typedef struct {
    void *instance;
    void *set, *get, *step;
} Lane;

static int64_t now_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (int64_t)t.tv_sec * 1000000000 + t.tv_nsec;
}

/* the calls of point k of the FMU of FMI version `version`; the first status that is not OK */
static int point(const Lane *lane, int version, const uint32_t in_vr[], size_t n_in, const double u[],
                 const uint32_t out_vr[], size_t n_out, double y[], long k, long n, double h) {
    int status;
    if (version == 2) {
        if ((status = ((Set2)lane->set)(lane->instance, in_vr, n_in, u))) return status;
        if ((status = ((Get2)lane->get)(lane->instance, out_vr, n_out, y))) return status;
        return k < n ? ((Step2)lane->step)(lane->instance, k * h, h, 1) : 0;
    }
    bool event, terminate, early;
    double last;
    if ((status = ((Set3)lane->set)(lane->instance, in_vr, n_in, u, n_in))) return status;
    if ((status = ((Get3)lane->get)(lane->instance, out_vr, n_out, y, n_out))) return status;
    return k < n ? ((Step3)lane->step)(lane->instance, k * h, h, true, &event, &terminate, &early, &last) : 0;
}

/* inputs [n + 1][n_in] row by row; outputs into y2, y3 [n + 1][n_out]; spent_ns[0], [1]: the
 * FMI 2.0 and the FMI 3.0 FMU's time. Returns 0, or 1 + the point k at which a call of the
 * FMU of version *failed_version returned *failed_status. */
long lockstep(const Lane *fmi2, const Lane *fmi3, const uint32_t in_vr[], size_t n_in, const uint32_t out_vr[],
              size_t n_out, const double inputs[], long n, double h, double y2[], double y3[], int64_t spent_ns[2],
              int *failed_version, int *failed_status) {
    spent_ns[0] = spent_ns[1] = 0;
    for (long k = 0; k <= n; k++) {
        for (int i = 0; i < 2; i++) {
            int version = (k + i) % 2 == 0 ? 2 : 3;
            const Lane *lane = version == 2 ? fmi2 : fmi3;
            double *y = (version == 2 ? y2 : y3) + k * n_out;
            int64_t t0 = now_ns();
            int status = point(lane, version, in_vr, n_in, inputs + k * n_in, out_vr, n_out, y, k, n, h);
            spent_ns[version - 2] += now_ns() - t0;
            if (status) {
                *failed_version = version;
                *failed_status = status;
                return k + 1;
            }
        }
    }
    return 0;
}
