/*
 * wc_runtime.c -- the generic part of a standalone component: blocks.stepper.Stepper in C (the
 * API of wc_component.h), for the model functions a generated <Component>_model.c defines
 * (wc_runtime.h). Included by that file (one translation unit per component); plain C99, libm.
 *
 * What is C here and where its Python original is:
 *   - the adaptive RODAS3 sub-steps: rodas3_integrate of blocks/native/rodas3.h (the same code
 *     the Python stepper's compiled loop runs), with the forward-difference Jacobian of
 *     Stepper._jacobian and the LU of rodas3.h;
 *   - event location (Stepper._locate, the Illinois search), events crossed by new inputs
 *     (Stepper._fire_crossed_by_inputs), the step loop and averages (Stepper.advance), the
 *     sampling bookkeeping (Stepper.sample, _is_multiple, the pre-sample memory);
 *   - the parameter range check (Parameter.check) and group application (ParameterGroup.apply).
 * Every formula in the Python code's floating-point operation order; messages formatted as the
 * Python path formats them.
 */

#define WC_MAX_SUBSTEPS 100000L   /* Stepper(max_substeps=100_000) */
#define WC_MAX_EVENTS 100         /* Stepper(max_events=100) */

/* ------------------------------------------------------------------ messages */

/* Python's repr of a float: the shortest decimal that reads back, in repr's layout. */
static void wc_repr(char *out, size_t n, double v)
{
    if (isnan(v)) { snprintf(out, n, "nan"); return; }
    if (isinf(v)) { snprintf(out, n, v > 0 ? "inf" : "-inf"); return; }
    char digits[40];
    int p;
    for (p = 1; p <= 17; p++) {
        snprintf(digits, sizeof digits, "%.*e", p - 1, v);
        if (strtod(digits, NULL) == v)
            break;
    }
    /* digits: [-]d.ddde[+-]XX */
    char mant[24];
    int k = 0, neg = digits[0] == '-';
    const char *s = digits + neg;
    for (; *s && *s != 'e'; s++)
        if (*s != '.')
            mant[k++] = *s;
    mant[k] = 0;
    int exp10 = atoi(s + 1);
    char buf[64];
    size_t b = 0;
    if (neg) buf[b++] = '-';
    if (exp10 >= -5 && exp10 < 16) {     /* repr: positional for 1e-5 <= |v| < 1e16 */
        if (exp10 < 0) {
            buf[b++] = '0'; buf[b++] = '.';
            for (int i = 0; i < -exp10 - 1; i++) buf[b++] = '0';
            for (int i = 0; i < k; i++) buf[b++] = mant[i];
        } else {
            for (int i = 0; i <= exp10; i++) buf[b++] = i < k ? mant[i] : '0';
            buf[b++] = '.';
            if (k > exp10 + 1)
                for (int i = exp10 + 1; i < k; i++) buf[b++] = mant[i];
            else
                buf[b++] = '0';
        }
        buf[b] = 0;
    } else {
        buf[b++] = mant[0];
        if (k > 1) {
            buf[b++] = '.';
            for (int i = 1; i < k; i++) buf[b++] = mant[i];
        }
        snprintf(buf + b, sizeof buf - b, "e%c%02d", exp10 < 0 ? '-' : '+', exp10 < 0 ? -exp10 : exp10);
    }
    snprintf(out, n, "%s", buf);
}

/* One field of a message: value v with Python format spec `spec` ("", "g", ".9g", "+d"). */
static void wc_format_field(char *out, size_t n, const char *spec, size_t len, double v)
{
    char fmt[16];
    if (len == 0 || len > 10) {
        wc_repr(out, n, v);
        return;
    }
    if (spec[len - 1] == 'd') {
        snprintf(fmt, sizeof fmt, "%%%.*sld", (int)(len - 1), spec);
        snprintf(out, n, fmt, (long)v);
        return;
    }
    if (isnan(v)) { snprintf(out, n, "nan"); return; }        /* printf would say -nan */
    if (isinf(v)) { snprintf(out, n, v > 0 ? "inf" : "-inf"); return; }
    snprintf(fmt, sizeof fmt, "%%%.*s", (int)len, spec);
    snprintf(out, n, fmt, v);
}

static int wc_errorf(char *msg, size_t n, const char *template_, int nargs, const double *args)
{
    size_t k = 0;
    if (msg == NULL || n == 0)
        return WC_ERROR;
    for (const char *s = template_; *s && k + 1 < n; ) {
        if (*s == '\001') {
            char *bar = strchr(s, '|');
            char *end = strchr(s, '\002');
            int i = atoi(s + 1);
            char field[64] = "?";
            if (bar != NULL && end != NULL && i >= 0 && i < nargs)
                wc_format_field(field, sizeof field, bar + 1, (size_t)(end - bar - 1), args[i]);
            for (const char *f = field; *f && k + 1 < n; f++)
                msg[k++] = *f;
            s = end != NULL ? end + 1 : s + strlen(s);
        } else {
            msg[k++] = *s++;
        }
    }
    msg[k] = 0;
    return WC_ERROR;
}

static int wc_fail(char *msg, size_t n, const char *text)
{
    if (msg != NULL && n > 0)
        snprintf(msg, n, "%s", text);
    return WC_ERROR;
}

/* ------------------------------------------------------------------ parameters */

/* Parameter.check of parameter group i's declarations on value v. */
static int wc_check(int i, double v, char *msg, size_t n)
{
    for (int k = 0; k < WC_NCHECK; k++) {
        const wcm_check *c = &wcm_checks[k];
        if (c->group != i)
            continue;
        char val[40], bound[40];
        if (!isfinite(v)) {
            wc_repr(val, sizeof val, v);
            snprintf(msg, n, "block '%s': parameter '%s' = %s is not finite", c->block, c->name, val);
            return WC_ERROR;
        }
        wc_format_field(val, sizeof val, "g", 1, v);
        if (c->has_min && v < c->min) {
            wc_format_field(bound, sizeof bound, "g", 1, c->min);
            snprintf(msg, n, "block '%s': parameter '%s' = %s %s is below its minimum %s %s", c->block, c->name,
                     val, c->unit, bound, c->unit);
            return WC_ERROR;
        }
        if (c->has_max && v > c->max) {
            wc_format_field(bound, sizeof bound, "g", 1, c->max);
            snprintf(msg, n, "block '%s': parameter '%s' = %s %s is above its maximum %s %s", c->block, c->name,
                     val, c->unit, bound, c->unit);
            return WC_ERROR;
        }
    }
    return WC_OK;
}

int wc_set_parameter(wc_instance *w, int i, double v, char *msg, size_t n)
{
    if (i < 0 || i >= WC_NP)
        return wc_fail(msg, n, "no such parameter");
    if (wc_check(i, v, msg, n) != WC_OK)
        return WC_ERROR;
    double p_old = w->p[i];
    double c_old[WC_DIM(WC_NC)];
    memcpy(c_old, w->c, sizeof c_old);
    w->p[i] = v;
    if (wcm_setup(w, msg, n) != WC_OK) {       /* ParameterGroup.apply's roll-back */
        w->p[i] = p_old;
        memcpy(w->c, c_old, sizeof c_old);
        return WC_ERROR;
    }
    return WC_OK;
}

double wc_get_parameter(const wc_instance *w, int i) { return w->p[i]; }
void wc_set_tolerance(wc_instance *w, double rtol) { w->rtol = rtol; }
double wc_get_tolerance(const wc_instance *w) { return w->rtol; }
void wc_set_input(wc_instance *w, int i, double v) { w->u[i] = v; }
double wc_get_input(const wc_instance *w, int i) { return w->u[i]; }
double wc_get_output(const wc_instance *w, int i) { return w->y[i]; }
double wc_time(const wc_instance *w) { return w->t; }
int wc_finished(const wc_instance *w) { return wcm_finished(w, w->t); }

double wc_sample_period(const wc_instance *w)
{
    return WC_NSAMPLED > 0 ? wcm_period(w, 0) : 0.0;
}

/* ------------------------------------------------------------------ lifecycle */

static int wc_outputs_now(wc_instance *w, double *y, char *msg, size_t n)
{
    return wcm_outputs(w, w->t, w->x, y, msg, n);
}

int wc_initialize(wc_instance *w, double t0, char *msg, size_t n)
{
    double y[WC_DIM(WC_NY)];
    if (wcm_initial(w, w->x, msg, n) != WC_OK)
        return WC_ERROR;
    w->t = t0;
    w->h_guess = 0.0;
    w->has_sampled_at = 0;
    w->has_pre = 0;
    if (wc_outputs_now(w, y, msg, n) != WC_OK)
        return WC_ERROR;
    for (int k = 0; k < WC_NAVG; k++)
        w->averages[k] = y[wcm_averaged_outputs[k]];
    if (WC_NE > 0 && wcm_system_indicators(w, w->t, w->x, w->g_last, msg, n) != WC_OK)
        return WC_ERROR;
    return WC_OK;
}

extern const wc_info WC_INFO;

void wc_reset(wc_instance *w)
{
    char msg[256];
    memset(w, 0, sizeof *w);
    for (int i = 0; i < WC_NP; i++)
        w->p[i] = WC_INFO.parameter_defaults[i];
    for (int i = 0; i < WC_NU; i++)
        w->u[i] = WC_INFO.input_starts[i];
    w->rtol = 1e-6;
    wcm_setup(w, msg, sizeof msg);
    wc_initialize(w, 0.0, msg, sizeof msg);
}

/* _is_multiple(t, period): round() is half-to-even, as nearbyint in the default rounding mode */
static int wc_is_multiple(double t, double period)
{
    double k = nearbyint(t / period);
    return fabs(t - k * period) <= 1e-9 * period;
}

/* Stepper.sample(t) */
static int wc_sample(wc_instance *w, double t, char *msg, size_t n)
{
    int due[WC_DIM(WC_NSAMPLED)], any = 0;
    for (int j = 0; j < WC_NSAMPLED; j++)
        any |= due[j] = wc_is_multiple(t, wcm_period(w, j));
    if (!any)
        return WC_OK;
    if (w->has_sampled_at && w->sampled_at == t) {
        memcpy(w->m, w->m_pre, sizeof w->m);
    } else {
        memcpy(w->m_pre, w->m, sizeof w->m);
        w->has_pre = 1;
        w->sampled_at = t;
        w->has_sampled_at = 1;
    }
    for (int j = 0; j < WC_NSAMPLED; j++)
        if (due[j] && wcm_sample(w, j, t, w->x, msg, n) != WC_OK)
            return WC_ERROR;
    return WC_OK;
}

int wc_refresh(wc_instance *w, char *msg, size_t n)
{
    if (wc_sample(w, w->t, msg, n) != WC_OK || wc_outputs_now(w, w->y, msg, n) != WC_OK)
        return WC_ERROR;
    for (int k = 0; k < WC_NAVG; k++)
        w->y[wcm_averaged_outputs[k]] = w->averages[k];
    return WC_OK;
}

#include "wc_stepper.c"
#include "wc_me.c"
