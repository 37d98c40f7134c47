/* Array ports sized by the structural parameter n (at most 8):
 *     y[i] = scale u[i],   table[0][i] = u[i], table[1][i] = y[i] (2 x n, row major),   sum = sum_i y[i]. */
#include <stdint.h>
#include <stdbool.h>
#define MODEL_TOKEN "{f3a1c2d4-1e5b-4c7a-9d8e-0a1b2c3d4e02}"
#define MAX_N 8
typedef struct { uint64_t n; double scale, u[MAX_N], y[MAX_N], table[2 * MAX_N], sum; } Model;
#include "cfmu3.h"

static const Var VARS[] = {
    TIME_VAR,
    SCALAR(1, T_UINT64, K_STRUCTURAL, n),
    SCALAR(2, T_FLOAT64, K_PARAMETER, scale),
    SIZED(3, T_FLOAT64, K_INPUT, u, 1, n, MAX_N),
    SIZED(4, T_FLOAT64, K_OUTPUT, y, 1, n, MAX_N),
    SIZED(5, T_FLOAT64, K_OUTPUT, table, 2, n, 2 * MAX_N),
    SCALAR(6, T_FLOAT64, K_OUTPUT, sum),
};
static const Var *model_vars(size_t *n) { *n = sizeof VARS / sizeof VARS[0]; return VARS; }
static void model_defaults(Model *m) {
    m->n = 3; m->scale = 2.0;
    for (int i = 0; i < MAX_N; i++) m->u[i] = i + 1.0;
}
static void model_calculate(Instance *x) {
    Model *m = &x->d.m;
    size_t n = m->n <= MAX_N ? m->n : MAX_N;
    m->sum = 0.0;
    for (size_t i = 0; i < n; i++) {
        m->y[i] = m->scale * m->u[i];
        m->table[i] = m->u[i];
        m->table[n + i] = m->y[i];
        m->sum += m->y[i];
    }
}
static void model_step(Instance *x, double t, double h, bool *event) { (void)x; (void)t; (void)h; (void)event; }
static void model_event(Instance *x) { (void)x; }
