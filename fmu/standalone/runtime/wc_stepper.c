/*
 * wc_stepper.c -- Stepper.advance and its sub-step loop for a generated model (part of the
 * translation unit of wc_runtime.c, which includes it). See wc_runtime.c.
 */

/* the scratch arrays of one step, carved from w->scratch */
typedef struct {
    Rodas3Work work;
    double *A, *yp, *fp, *y_full, *y_hi, *g_a, *g_b, *g_c;
} wc_scratch;

static void wc_scratch_init(wc_instance *w, wc_scratch *s)
{
    double *b = w->scratch;
    rodas3_work_init(&s->work, b, WC_NX, WC_NYQ, WC_NE);
    b += RODAS3_WORK_DOUBLES(WC_NX, WC_NYQ, WC_NE);
    s->A = b; b += WC_NX * WC_NX;
    s->yp = b; b += WC_NYQ;
    s->fp = b; b += WC_NYQ;
    s->y_full = b; b += WC_NYQ;
    s->y_hi = b; b += WC_NYQ;
    s->g_a = b; b += WC_NE;
    s->g_b = b; b += WC_NE;
    s->g_c = b;
}

/* ---- the Rodas3Model of the generated model: context = the instance */
typedef struct {
    wc_instance *w;
    wc_scratch *s;
    const double *B;       /* the quadrature rows of the factored Jacobian */
    double g;              /* h/2 of the factored matrix */
    const double *J;       /* the factored Jacobian and step (a model's own solver) */
    double h;
} wc_ctx;

static int wc_cb_rhs(void *ctx, double t, const double *y, double *f)
{
    wc_instance *w = ((wc_ctx *)ctx)->w;
    return wcm_rhs(w, t, y, f, w->err, sizeof w->err) == WC_OK ? 0 : -1;
}

static int wc_cb_indicators(void *ctx, double t, const double *y, double *g)
{
    wc_instance *w = ((wc_ctx *)ctx)->w;
    return wcm_indicators(w, t, y, g, w->err, sizeof w->err) == WC_OK ? 0 : -1;
}

/* Stepper._jacobian by forward differences (as blocks/native/stepper.c's driver_jacobian) */
static int wc_cb_jacobian(void *ctx, double t, const double *y, const double *f0, double *J, Counts *counts)
{
    wc_ctx *c = ctx;
#if WC_ANALYTIC_JACOBIAN       /* the kernel's analytic Jacobian (Stepper._jacobian) */
    (void)f0;
    (void)counts;
    return wcm_jacobian(c->w, t, y, J, c->w->err, sizeof c->w->err) == WC_OK ? 0 : -1;
#endif
    wc_scratch *s = c->s;
    memcpy(s->yp, y, sizeof(double) * WC_NYQ);
    for (int j = 0; j < WC_NX; j++) {
        double yj = y[j];
        double dy = 1.49e-8 * py_max(fabs(yj), WC_INFO.state_nominals[j]);
        s->yp[j] = yj + dy;
        double step = s->yp[j] - yj;
        if (step == 0.0) {
            snprintf(c->w->err, sizeof c->w->err, "float division by zero");
            return -1;
        }
        double inv = 1.0 / step;
        counts->rhs++;
        if (wc_cb_rhs(ctx, t, s->yp, s->fp) < 0)
            return -1;
        for (int i = 0; i < WC_NYQ; i++)
            J[(size_t)i * WC_NX + j] = (s->fp[i] - f0[i]) * inv;
        s->yp[j] = yj;
    }
    return 0;
}

static void wc_cb_factor(void *ctx, const double *J, double h)
{
    wc_ctx *c = ctx;
    c->J = J;
    c->h = h;
    if (WC_OWN_SOLVER)         /* the kernel's solver(J, h) works on J and h themselves */
        return;
    rodas3_lu_factor(WC_NX, J, h, c->s->A, c->w->perm);
    c->B = J + (size_t)WC_NX * WC_NX;
    c->g = 0.5 * h;
}

static void wc_cb_solve(void *ctx, const double *r, double *k)
{
    const wc_ctx *c = ctx;
#if WC_OWN_SOLVER
    wcm_solve(c->w, c->J, c->h, r, k, c->w->err, sizeof c->w->err);
    return;
#endif
    rodas3_lu_solve(WC_NX, WC_NYQ, c->s->A, c->w->perm, c->B, c->g, r, k);
}

/* a model error from inside the loop as the step's message */
static int wc_loop_error(wc_instance *w, char *msg, size_t n)
{
    return wc_fail(msg, n, w->err[0] ? w->err : "float division by zero");
}

/* FlatSystem.handle_event(t, x, k) in place on the first WC_NX values of y */
static int wc_handle_event(wc_instance *w, int k, double t, double *y, char *msg, size_t n)
{
    double xn[WC_DIM(WC_NX)];
    if (wcm_event(w, k, t, y, xn, msg, n) != WC_OK)
        return WC_ERROR;
    memcpy(y, xn, sizeof(double) * WC_NX);
    return WC_OK;
}

/* Stepper._fire_crossed_by_inputs */
static int wc_fire_crossed_by_inputs(wc_instance *w, wc_scratch *s, char *msg, size_t n)
{
    if (WC_NE == 0)
        return WC_OK;
    double *before = s->g_a, *now = s->g_b;
    memcpy(before, w->g_last, sizeof(double) * WC_NE);
    for (int it = 0; it < WC_MAX_EVENTS; it++) {
        if (wcm_indicators(w, w->t, w->x, now, msg, n) != WC_OK)
            return WC_ERROR;
        int crossed = -1;
        for (int i = 0; i < WC_NE && crossed < 0; i++)
            if (before[i] > 0.0 && 0.0 >= now[i])
                crossed = i;
        if (crossed < 0)
            return WC_OK;
        if (wc_handle_event(w, crossed, w->t, w->x, msg, n) != WC_OK)
            return WC_ERROR;
        before[crossed] = 0.0;
    }
    double a[1] = {w->t};
    char tmpl[128];
    snprintf(tmpl, sizeof tmpl, "more than %d events at t = \001" "0|.9g\002 s: the model chatters", WC_MAX_EVENTS);
    return wc_errorf(msg, n, tmpl, 1, a);
}

/* Stepper._locate after the sub-step (t, x, h) crossed: the earliest crossing's fraction theta,
 * state (into y_e) and index. f0, J and the full step's y are in the loop's work arrays. */
static int wc_locate(wc_instance *w, wc_scratch *s, const Rodas3Model *md, double t, const double *x, double h,
                     const double *g0, const double *g1, double *theta_out, double *y_e, int *i_e)
{
    Rodas3Work *wk = &s->work;
    Counts counts = {0, 0, 0, 0};
    int have = 0;
    double best = 0.0;
    memcpy(s->y_full, wk->y_new, sizeof(double) * WC_NYQ);
    for (int i = 0; i < WC_NE; i++) {
        if (!(g0[i] > 0.0 && 0.0 >= g1[i]))
            continue;
        double lo = 0.0, g_lo = g0[i], hi = 1.0;
        memcpy(s->y_hi, s->y_full, sizeof(double) * WC_NYQ);
        if (md->indicators(md->ctx, t + h, s->y_hi, s->g_c) < 0)
            return -1;
        double g_hi = s->g_c[i];
        int side = 0;
        for (int it = 0; it < 60; it++) {
            if ((hi - lo) * h <= 1e-13)
                break;
            double theta = g_hi != g_lo ? hi - g_hi * (hi - lo) / (g_hi - g_lo) : 0.5 * (lo + hi);
            if (!(lo < theta && theta < hi))
                theta = 0.5 * (lo + hi);
            md->factor(md->ctx, wk->J, theta * h);
            if (rodas3_step(md, wk, t, x, theta * h, &counts) < 0)
                return -1;
            if (md->indicators(md->ctx, t + theta * h, wk->y_new, s->g_c) < 0)
                return -1;
            double g_th = s->g_c[i];
            if (g_th > 0.0) {
                lo = theta;
                g_lo = g_th;
                if (side == -1)
                    g_hi *= 0.5;
                side = -1;
            } else {
                hi = theta;
                g_hi = g_th;
                memcpy(s->y_hi, wk->y_new, sizeof(double) * WC_NYQ);
                if (side == 1)
                    g_lo *= 0.5;
                side = 1;
            }
        }
        if (!have || hi < best) {
            have = 1;
            best = hi;
            memcpy(y_e, s->y_hi, sizeof(double) * WC_NYQ);
            *i_e = i;
        }
    }
    *theta_out = best;
    return 0;
}

/* Stepper._integrate (compiled loop + the Python loop's one sub-step at an event): from *t
 * toward t_end on y; *event = the located event's index, or -1 at t_end. */
static int wc_integrate(wc_instance *w, wc_scratch *s, double *t, double *y, double t_end, int *event,
                        char *msg, size_t n)
{
    wc_ctx ctx = {w, s, NULL, 0.0, NULL, 0.0};
    Rodas3Model md = {WC_NX, WC_NYQ, WC_NE, &ctx, wc_cb_rhs, wc_cb_jacobian, wc_cb_factor, wc_cb_solve,
                      WC_NE > 0 ? wc_cb_indicators : NULL};
    Counts counts = {0, 0, 0, 0};
    double h = 0.0;
    w->err[0] = 0;
    int status = rodas3_integrate(&md, &s->work, t, y, t_end, &w->h_guess, &h, w->rtol, wcm_atol,
                                  WC_MAX_SUBSTEPS, &counts);
    *event = -1;
    if (status == RODAS3_DONE) {
        *t = t_end;
        return WC_OK;
    }
    if (status == RODAS3_ERROR)
        return wc_loop_error(w, msg, n);
    if (status == RODAS3_UNDERFLOW) {
        double a[2] = {*t, h};
        return wc_errorf(msg, n, "step size underflow at t = \001" "0|.9g\002 s (sub-step \001" "1|.3g\002 s)", 2, a);
    }
    if (status == RODAS3_TOO_MANY || (status == RODAS3_EVENT && counts.substeps + 1 > WC_MAX_SUBSTEPS)) {
        double a[1] = {*t};
        char tmpl[128];
        snprintf(tmpl, sizeof tmpl, "more than %ld sub-steps in one step at t = \001" "0|.9g\002 s", WC_MAX_SUBSTEPS);
        return wc_errorf(msg, n, tmpl, 1, a);
    }
    /* RODAS3_EVENT: the sub-step from (*t, y) of size h crosses; it is the one the Python loop
     * takes (same f0, J, h: the same accepted step, whose y_new the work arrays hold) */
    double theta;
    double y_e[WC_DIM(WC_NYQ)];
    if (wc_locate(w, s, &md, *t, y, h, s->work.g0, s->work.g1, &theta, y_e, event) < 0)
        return wc_loop_error(w, msg, n);
    *t = *t + theta * h;
    memcpy(y, y_e, sizeof(double) * WC_NYQ);
    return WC_OK;
}

int wc_do_step(wc_instance *w, double h, char *msg, size_t n)
{
    wc_scratch s;
    wc_scratch_init(w, &s);
    if (!(h > 0.0 && isfinite(h))) {
        double a[1] = {h};
        return wc_errorf(msg, n, "step size \001" "0|\002 must be positive and finite", 1, a);
    }
    double t0 = w->t, t_end = w->t + h;
    for (int j = 0; j < WC_NSAMPLED; j++) {
        double period = wcm_period(w, j);
        double k_next = floor(t0 / period + 1e-9) + 1.0;
        if (k_next * period < t_end - 1e-9 * period) {
            double a[4] = {period, t0, t_end, k_next * period};
            char tmpl[320];
            snprintf(tmpl, sizeof tmpl, "block '%s' samples every \001" "0|g\002 s: the step [\001" "1|.9g\002, "
                     "\001" "2|.9g\002] s contains the sample instant \001" "3|.9g\002 s; use a step that divides "
                     "the period", wcm_sampled_paths[j]);
            return wc_errorf(msg, n, tmpl, 4, a);
        }
    }
    if (wc_sample(w, t0, msg, n) != WC_OK || wc_fire_crossed_by_inputs(w, &s, msg, n) != WC_OK)
        return WC_ERROR;
    double t = t0;
    double y[WC_DIM(WC_NYQ)];
    if (WC_NX == 0) {
        double sig[WC_DIM(WC_NY)];
        if (wcm_outputs(w, t0, w->x, sig, msg, n) != WC_OK)
            return WC_ERROR;
        for (int k = 0; k < WC_NAVG; k++)
            y[k] = sig[wcm_averaged_outputs[k]] * h;
        t = t_end;
    } else {
        memcpy(y, w->x, sizeof(double) * WC_NX);
        for (int k = 0; k < WC_NAVG; k++)
            y[WC_NX + k] = 0.0;
    }
    int n_events = 0;
    while (t < t_end - 1e-15 * py_max(1.0, fabs(t_end))) {
        int event;
        if (wc_integrate(w, &s, &t, y, t_end, &event, msg, n) != WC_OK)
            return WC_ERROR;
        if (event >= 0) {
            n_events++;
            if (n_events > WC_MAX_EVENTS) {
                double a[1] = {t};
                char tmpl[320];
                snprintf(tmpl, sizeof tmpl, "more than %d events in one step at t = \001" "0|.9g\002 s (last: %s): "
                         "the model chatters", WC_MAX_EVENTS, wcm_event_names[event]);
                return wc_errorf(msg, n, tmpl, 1, a);
            }
            if (wc_handle_event(w, event, t, y, msg, n) != WC_OK)
                return WC_ERROR;
        }
    }
    w->t = t_end;
    memcpy(w->x, y, sizeof(double) * WC_NX);
    for (int k = 0; k < WC_NAVG; k++)
        w->averages[k] = y[WC_NX + k] / h;
    if (WC_NE > 0 && wcm_indicators(w, w->t, w->x, w->g_last, msg, n) != WC_OK)
        return WC_ERROR;
    return WC_OK;
}
