/*
 * shell_core.c -- fmu/component_slave.py and fmu/model_exchange.py over a generated component
 * (shell_core.h says what; the Python methods named below are the ones each function follows).
 */
#include "shell_core.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SH_MAGIC 0x31465753u      /* "SWF1": an FMU state of a standalone shell */
#define MODE_INSTANTIATED 0
#define MODE_INITIALIZATION 1
#define MODE_STEPPING 2
#define RANGE_MARGIN 1e-9         /* fmu/valid_range.py MARGIN */

/* the head of the FMU state: the shell's part of ComponentSlave._get_fmu_state */
typedef struct {
    uint32_t magic;
    uint32_t size;                /* of the whole state */
    uint32_t component_size;      /* WC_INFO.instance_size */
    int32_t needs_init, mode, rtol_bound;
    double t_start, rtol;
} sh_head;

struct sh_model {
    char name[256];
    sh_logger log;
    void *env;
    int dirty;                    /* ComponentSlave._dirty */
    unsigned char *state;         /* the FMU state: head, inputs, parameters, component */
    size_t state_size;
    sh_head *head;
    double *inputs, *parameters;
    wc_instance *w;
    double *outputs;              /* after the last refresh */
    unsigned char *warned;        /* outputs that left their range (not part of the state, as in Python) */
    double *scratch;              /* n_states + n_indicators */
    const sh_variable **by_vr;
    int *index;                   /* by value reference: the index in WC_INFO's tables */
    size_t n_vr;
    char message[2048];
};

static size_t align16(size_t n) { return (n + 15u) & ~(size_t)15u; }

void sh_repr(double v, char *out, size_t n) {
    if (isnan(v)) { snprintf(out, n, "nan"); return; }
    if (isinf(v)) { snprintf(out, n, v > 0 ? "inf" : "-inf"); return; }
    char buf[48];
    for (int p = 1; p <= 17; p++) {
        snprintf(buf, sizeof buf, "%.*e", p - 1, v);
        if (strtod(buf, NULL) == v) break;
    }
    const char *s = buf;
    int negative = *s == '-';
    if (negative) s++;
    char digits[24];
    int nd = 0;
    for (; *s && *s != 'e'; s++)
        if (*s >= '0' && *s <= '9') digits[nd++] = *s;
    int exponent = atoi(s + 1);
    while (nd > 1 && digits[nd - 1] == '0') nd--;
    digits[nd] = '\0';
    const char *sign = negative ? "-" : "";
    if (exponent < -4 || exponent >= 16) {
        snprintf(out, n, "%s%c%s%se%c%02d", sign, digits[0], nd > 1 ? "." : "", digits + 1, exponent < 0 ? '-' : '+',
                 abs(exponent));
    } else if (exponent >= 0) {
        char whole[24], frac[24];
        int k = 0;
        for (int i = 0; i <= exponent; i++) whole[k++] = i < nd ? digits[i] : '0';
        whole[k] = '\0';
        snprintf(frac, sizeof frac, "%s", nd > exponent + 1 ? digits + exponent + 1 : "0");
        snprintf(out, n, "%s%s.%s", sign, whole, frac);
    } else {
        char zeros[8] = "";
        for (int i = 0; i < -exponent - 1; i++) zeros[i] = '0';
        snprintf(out, n, "%s0.%s%s", sign, zeros, digits);
    }
}

static void say(sh_model *m, int status, const char *category, const char *fmt, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 4, 5)))
#endif
    ;
static void say(sh_model *m, int status, const char *category, const char *fmt, ...) {
    char text[4096];
    int k = snprintf(text, sizeof text, "%s: ", m->name);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text + k, sizeof text - (size_t)k, fmt, ap);
    va_end(ap);
    if (m->log) m->log(m->env, status, category, text);
}

static int find(const char *const *names, int n, const char *name) {
    for (int i = 0; i < n; i++)
        if (!strcmp(names[i], name)) return i;
    return -1;
}

/* ---------------------------------------------------------------- life cycle */
sh_model *sh_new(const char *instance_name, sh_logger log, void *env, char *err, size_t n) {
    const wc_info *I = &WC_INFO;
    size_t n_vr = 0;
    for (size_t i = 0; i < SH_TABLE.n_variables; i++)
        if (SH_TABLE.variables[i].vr + 1 > n_vr) n_vr = SH_TABLE.variables[i].vr + 1;
    sh_model *m = calloc(1, sizeof *m);
    if (!m) { snprintf(err, n, "out of memory"); return NULL; }
    snprintf(m->name, sizeof m->name, "%s", instance_name ? instance_name : "");
    m->log = log;
    m->env = env;
    m->n_vr = n_vr;
    size_t off_inputs = align16(sizeof(sh_head));
    size_t off_parameters = off_inputs + align16(sizeof(double) * (size_t)I->n_inputs);
    size_t off_component = off_parameters + align16(sizeof(double) * (size_t)I->n_parameters);
    m->state_size = off_component + align16(I->instance_size);
    m->state = malloc(m->state_size);   /* 16-byte aligned on the 64-bit platforms */
    m->outputs = calloc((size_t)I->n_outputs + 1, sizeof(double));
    m->warned = calloc((size_t)I->n_outputs + 1, 1);
    m->scratch = calloc((size_t)(I->n_states + I->n_indicators) + 1, sizeof(double));
    m->by_vr = calloc(n_vr + 1, sizeof *m->by_vr);
    m->index = calloc(n_vr + 1, sizeof *m->index);
    if (!m->state || !m->outputs || !m->warned || !m->scratch || !m->by_vr || !m->index) {
        sh_free(m);
        snprintf(err, n, "out of memory");
        return NULL;
    }
    memset(m->state, 0, m->state_size);
    m->head = (sh_head *)m->state;
    m->inputs = (double *)(m->state + off_inputs);
    m->parameters = (double *)(m->state + off_parameters);
    m->w = (wc_instance *)(m->state + off_component);
    for (size_t i = 0; i < SH_TABLE.n_variables; i++) {
        const sh_variable *v = &SH_TABLE.variables[i];
        int k = -1;
        switch (v->kind) {
            case SH_PARAMETER: k = find(I->parameter_names, I->n_parameters, v->model); break;
            case SH_INPUT: k = find(I->input_names, I->n_inputs, v->model); break;
            case SH_OUTPUT: k = find(I->output_names, I->n_outputs, v->model); break;
            case SH_STATE: case SH_DERIVATIVE: k = find(I->state_names, I->n_states, v->model); break;
            case SH_INDICATOR: k = v->index < I->n_indicators ? v->index : -1; break;
            default: k = 0;
        }
        if (k < 0) {
            snprintf(err, n, "the modelDescription's variable '%s' is not among the %s of the component %s "
                     "(its generated C code and the FMU's variables do not fit)", v->name,
                     v->kind == SH_PARAMETER ? "parameters" : v->kind == SH_INPUT ? "inputs"
                     : v->kind == SH_OUTPUT ? "outputs" : v->kind == SH_INDICATOR ? "event indicators" : "states",
                     I->name);
            sh_free(m);
            return NULL;
        }
        m->by_vr[v->vr] = v;
        m->index[v->vr] = k;
    }
    sh_reset(m);
    return m;
}

void sh_free(sh_model *m) {
    if (!m) return;
    free(m->state);
    free(m->outputs);
    free(m->warned);
    free(m->scratch);
    free(m->by_vr);
    free(m->index);
    free(m);
}

void sh_reset(sh_model *m) {
    const wc_info *I = &WC_INFO;
    sh_head *h = m->head;
    h->magic = SH_MAGIC;
    h->size = (uint32_t)m->state_size;
    h->component_size = (uint32_t)I->instance_size;
    h->needs_init = 1;
    h->mode = MODE_INSTANTIATED;
    h->rtol_bound = 0;
    h->t_start = 0.0;
    h->rtol = SH_TABLE.default_rtol;
    for (int i = 0; i < I->n_inputs; i++) m->inputs[i] = I->input_starts[i];
    for (int i = 0; i < I->n_parameters; i++) m->parameters[i] = I->parameter_defaults[i];
    wc_reset(m->w);
    if (I->n_states) wc_set_tolerance(m->w, h->rtol);
    memset(m->warned, 0, (size_t)I->n_outputs + 1);
    m->dirty = 1;
}

const sh_variable *sh_variable_of(const sh_model *m, unsigned int vr) {
    return vr < m->n_vr ? m->by_vr[vr] : NULL;
}

/* ComponentSlave._refresh */
static int refresh(sh_model *m) {
    const wc_info *I = &WC_INFO;
    m->message[0] = '\0';
    if (m->head->needs_init) {
        if (wc_initialize(m->w, m->head->t_start, m->message, sizeof m->message) != WC_OK) {
            say(m, SH_ERROR, "logStatusError", "%s", m->message);
            return SH_ERROR;
        }
        m->head->needs_init = 0;
        m->dirty = 1;
    }
    if (m->dirty) {
        if (wc_refresh(m->w, m->message, sizeof m->message) != WC_OK) {
            say(m, SH_ERROR, "logStatusError", "%s", m->message);
            return SH_ERROR;
        }
        for (int i = 0; i < I->n_outputs; i++) m->outputs[i] = wc_get_output(m->w, i);
        m->dirty = 0;
    }
    return SH_OK;
}

double sh_time(sh_model *m) { return m->head->needs_init ? m->head->t_start : wc_time(m->w); }
int sh_finished(sh_model *m) { return !m->head->needs_init && wc_finished(m->w); }

/* ---------------------------------------------------------------- values */
int sh_get_real(sh_model *m, const unsigned int vr[], size_t n, double value[]) {
    int refreshed = 0, status = SH_OK;
    for (size_t j = 0; j < n; j++) {
        const sh_variable *v = sh_variable_of(m, vr[j]);
        if (!v) {
            say(m, SH_ERROR, "logStatusError", "no Real variable with value reference %u", vr[j]);
            return SH_ERROR;
        }
        int k = m->index[vr[j]];
        if (v->kind == SH_OUTPUT || v->kind == SH_STATE || v->kind == SH_DERIVATIVE || v->kind == SH_TIME) {
            if (!refreshed && (status = refresh(m)) != SH_OK) return status;
            refreshed = 1;
        }
        switch (v->kind) {
            case SH_PARAMETER: value[j] = m->parameters[k]; break;
            case SH_TOLERANCE: value[j] = m->head->rtol; break;
            case SH_INPUT: value[j] = m->inputs[k]; break;
            case SH_OUTPUT: value[j] = m->outputs[k]; break;
            case SH_TIME: value[j] = wc_time(m->w); break;
            case SH_STATE:
                wc_me_get_states(m->w, m->scratch);
                value[j] = m->scratch[k];
                break;
            case SH_DERIVATIVE:
                if ((status = sh_me_derivatives(m, m->scratch)) != SH_OK) return status;
                value[j] = m->scratch[k];
                break;
            case SH_INDICATOR:
                if ((status = sh_me_indicators(m, m->scratch)) != SH_OK) return status;
                value[j] = m->scratch[k];
                break;
            default: value[j] = 0.0;
        }
    }
    return SH_OK;
}

/* check_rtol of fmu/tolerance.py: 1 when in range */
static int rtol_in_range(double v) { return SH_TABLE.rtol_min <= v && v <= SH_TABLE.rtol_max; }

int sh_set_real(sh_model *m, const char *call, const unsigned int vr[], size_t n, const double value[]) {
    int status = SH_OK;
    for (size_t j = 0; j < n; j++) {
        const sh_variable *v = sh_variable_of(m, vr[j]);
        char text[48], why[1536];      /* not `= ""`: that zeroes the 1.5 kB per value set, every step */
        why[0] = '\0';
        if (!v) {
            sh_repr(value[j], text, sizeof text);
            say(m, SH_ERROR, "logStatusError", "%s refused 'value reference %u' = %s: no Real variable with value "
                "reference %u", call, vr[j], text, vr[j]);
            status = SH_ERROR;
            continue;
        }
        int k = m->index[vr[j]];
        switch (v->kind) {
            case SH_INPUT:
                m->inputs[k] = value[j];
                if (isfinite(value[j])) wc_set_input(m->w, k, value[j]);   /* a NaN: refused at the next doStep */
                break;
            case SH_PARAMETER:
                if (m->head->mode == MODE_STEPPING && strcmp(v->variability, "tunable")) {
                    snprintf(why, sizeof why, "parameter '%s' is fixed: it cannot change after initialization",
                             v->name);
                } else if (wc_set_parameter(m->w, k, value[j], why, sizeof why) == WC_OK) {
                    m->parameters[k] = value[j];
                    why[0] = '\0';
                    if (m->head->mode != MODE_STEPPING) m->head->needs_init = 1;
                } else if (!why[0]) {
                    snprintf(why, sizeof why, "refused by the component");
                }
                break;
            case SH_TOLERANCE:
                if (!rtol_in_range(value[j])) {
                    char lo[32], hi[32];
                    sh_repr(value[j], text, sizeof text);
                    snprintf(lo, sizeof lo, "%g", SH_TABLE.rtol_min);
                    snprintf(hi, sizeof hi, "%g", SH_TABLE.rtol_max);
                    snprintf(why, sizeof why, "solver_relative_tolerance = %s is outside [%s, %s]", text, lo, hi);
                } else {
                    m->head->rtol = value[j];
                    m->head->rtol_bound = 1;
                    wc_set_tolerance(m->w, value[j]);
                }
                break;
            case SH_OUTPUT:
                snprintf(why, sizeof why, "'%s' is an output and cannot be set", v->name);
                break;
            default:
                snprintf(why, sizeof why, "'%s' is read-only", v->name);
        }
        if (why[0]) {       /* the value as Python's repr writes it, only for the message (strtod is slow) */
            sh_repr(value[j], text, sizeof text);
            say(m, SH_ERROR, "logStatusError", "%s refused '%s' = %s: %s", call, v->name, text, why);
            status = SH_ERROR;
        }
    }
    m->dirty = 1;
    return status;
}

/* ---------------------------------------------------------------- the experiment */
int sh_setup_experiment(sh_model *m, const char *call, int tolerance_defined, double tolerance, double start) {
    m->head->t_start = start;
    m->head->needs_init = 1;
    int status = SH_OK;
    if (tolerance_defined && WC_INFO.n_states && !m->head->rtol_bound) {   /* fmu/tolerance.py experiment_rtol */
        char text[48], lo[32], hi[32];
        sh_repr(tolerance, text, sizeof text);
        snprintf(lo, sizeof lo, "%g", SH_TABLE.rtol_min);
        snprintf(hi, sizeof hi, "%g", SH_TABLE.rtol_max);
        if (!(isfinite(tolerance) && tolerance > 0.0)) {
            say(m, SH_WARNING, "logStatusWarning", "%s: tolerance %s is not a positive number; the integrator keeps "
                "its relative tolerance", call, text);
            status = SH_WARNING;
        } else {
            double used = fmin(fmax(tolerance, SH_TABLE.rtol_min), SH_TABLE.rtol_max);
            if (used != tolerance) {
                say(m, SH_WARNING, "logStatusWarning", "%s: tolerance %s is outside [%s, %s]; the integrator uses %g",
                    call, text, lo, hi, used);
                status = SH_WARNING;
            }
            m->head->rtol = used;
            wc_set_tolerance(m->w, used);
        }
    }
    return status;
}

int sh_enter_initialization(sh_model *m) {
    m->head->mode = MODE_INITIALIZATION;
    m->head->needs_init = 1;
    return SH_OK;
}

int sh_exit_initialization(sh_model *m) {
    int status = refresh(m);
    if (status == SH_OK) m->head->mode = MODE_STEPPING;
    return status;
}

/* the names of the variables of kind whose values are not finite, joined by ", " as the Python code does */
static void bad_names(sh_model *m, int kind, const double *values, char *out, size_t n) {
    out[0] = '\0';
    int count = kind == SH_INPUT ? WC_INFO.n_inputs : kind == SH_OUTPUT ? WC_INFO.n_outputs : WC_INFO.n_states;
    int all_finite = 1;
    for (int i = 0; i < count; i++) all_finite &= isfinite(values[i]) != 0;
    if (all_finite) return;            /* the usual case: no name to look up */
    for (size_t i = 0; i < SH_TABLE.n_variables; i++) {
        const sh_variable *v = &SH_TABLE.variables[i];
        if (v->kind != kind || isfinite(values[m->index[v->vr]])) continue;
        size_t len = strlen(out);
        snprintf(out + len, n - len, "%s%s", len ? ", " : "", v->name);
    }
}

static int watch_ranges(sh_model *m) {
    int status = SH_OK;
    for (size_t i = 0; i < SH_TABLE.n_variables; i++) {
        const sh_variable *v = &SH_TABLE.variables[i];
        if (v->kind != SH_OUTPUT || (isnan(v->min) && isnan(v->max))) continue;
        int k = m->index[v->vr];
        double scale = 1.0;
        if (isfinite(v->min)) scale = fmax(scale, fabs(v->min));
        if (isfinite(v->max)) scale = fmax(scale, fabs(v->max));
        double lo = isnan(v->min) ? -INFINITY : v->min - RANGE_MARGIN * scale;
        double hi = isnan(v->max) ? INFINITY : v->max + RANGE_MARGIN * scale;
        double x = m->outputs[k];
        if (m->warned[k] || (lo <= x && x <= hi)) continue;
        m->warned[k] = 1;
        char slo[32], shi[32];
        if (isnan(v->min)) snprintf(slo, sizeof slo, "-inf"); else snprintf(slo, sizeof slo, "%g", v->min);
        if (isnan(v->max)) snprintf(shi, sizeof shi, "inf"); else snprintf(shi, sizeof shi, "%g", v->max);
        say(m, SH_WARNING, "logStatusWarning", "output '%s' = %.6g %s left its declared range [%s, %s] %s at t = %.9g "
            "s: the model is not valid there, and the results from here on are outside what it is made for",
            v->name, x, v->unit, slo, shi, v->unit, wc_time(m->w));
        status = SH_WARNING;
    }
    return status;
}

/* ComponentSlave.do_step */
int sh_do_step(sh_model *m, double t, double h, int *terminated) {
    char names[1024];
    *terminated = 0;
    if (m->head->needs_init && refresh(m) != SH_OK) return SH_ERROR;
    bad_names(m, SH_INPUT, m->inputs, names, sizeof names);
    if (names[0]) {
        say(m, SH_ERROR, "logStatusError", "input(s) %s not finite at t = %.9g s", names, t);
        return SH_ERROR;
    }
    double now = wc_time(m->w);
    if (fabs(t - now) > 1e-9 * fmax(1.0, h)) {
        say(m, SH_ERROR, "logStatusError", "doStep at t = %.12g s, but the FMU is at t = %.12g s", t, now);
        return SH_ERROR;
    }
    if (wc_finished(m->w)) {
        say(m, SH_OK, "logTerminated", "the model has finished at t = %.9g s", now);
        *terminated = 1;
        return SH_DISCARD;
    }
    m->message[0] = '\0';
    int rc = wc_do_step(m->w, h, m->message, sizeof m->message);
    m->dirty = 1;
    if (rc == WC_ERROR) {
        say(m, SH_ERROR, "logStatusError", "%s", m->message);
        return SH_ERROR;
    }
    if (refresh(m) != SH_OK) return SH_ERROR;
    bad_names(m, SH_OUTPUT, m->outputs, names, sizeof names);
    if (names[0]) {
        say(m, SH_ERROR, "logStatusError", "output(s) %s not finite after the step to t = %.9g s", names,
            wc_time(m->w));
        return SH_ERROR;
    }
    watch_ranges(m);       /* warnings logged; the step is fine (pythonfmu returns fmi2OK) */
    return SH_OK;
}

/* ---------------------------------------------------------------- Model Exchange */
size_t sh_n_states(const sh_model *m) { (void)m; return (size_t)WC_INFO.n_states; }
size_t sh_n_indicators(const sh_model *m) { (void)m; return (size_t)WC_INFO.n_indicators; }

int sh_me_set_time(sh_model *m, double t) {
    if (m->head->needs_init && refresh(m) != SH_OK) return SH_ERROR;
    wc_me_set_time(m->w, t);
    m->dirty = 1;
    return SH_OK;
}

int sh_me_set_states(sh_model *m, const double x[]) {
    if (m->head->needs_init && refresh(m) != SH_OK) return SH_ERROR;
    wc_me_set_states(m->w, x);
    m->dirty = 1;
    return SH_OK;
}

int sh_me_get_states(sh_model *m, double x[]) {
    if (refresh(m) != SH_OK) return SH_ERROR;
    wc_me_get_states(m->w, x);
    return SH_OK;
}

void sh_me_nominals(const sh_model *m, double x[]) {
    (void)m;
    for (int i = 0; i < WC_INFO.n_states; i++) x[i] = WC_INFO.state_nominals[i];
}

/* ModelExchangeSlave.derivatives: the inputs and the derivatives finite, else named */
int sh_me_derivatives(sh_model *m, double dx[]) {
    char names[1024];
    if (refresh(m) != SH_OK) return SH_ERROR;
    double t = wc_time(m->w);
    bad_names(m, SH_INPUT, m->inputs, names, sizeof names);
    if (names[0]) {
        say(m, SH_ERROR, "logStatusError", "input(s) %s not finite at t = %.9g s", names, t);
        return SH_ERROR;
    }
    m->message[0] = '\0';
    if (wc_me_derivatives(m->w, dx, m->message, sizeof m->message) != WC_OK) {
        say(m, SH_ERROR, "logStatusError", "%s", m->message);
        return SH_ERROR;
    }
    bad_names(m, SH_DERIVATIVE, dx, names, sizeof names);
    if (names[0]) {
        say(m, SH_ERROR, "logStatusError", "derivative(s) %s not finite at t = %.9g s", names, t);
        return SH_ERROR;
    }
    return SH_OK;
}

int sh_me_indicators(sh_model *m, double g[]) {
    if (refresh(m) != SH_OK) return SH_ERROR;
    m->message[0] = '\0';
    if (WC_INFO.n_indicators && wc_me_event_indicators(m->w, g, m->message, sizeof m->message) != WC_OK) {
        say(m, SH_ERROR, "logStatusError", "%s", m->message);
        return SH_ERROR;
    }
    return SH_OK;
}

int sh_me_enter_event_mode(sh_model *m) { return refresh(m); }

/* ModelExchangeSlave.new_discrete_states */
int sh_me_new_discrete_states(sh_model *m, int *terminate, int *values_changed) {
    *terminate = *values_changed = 0;
    if (refresh(m) != SH_OK) return SH_ERROR;
    int changed = 0;
    m->message[0] = '\0';
    if (WC_INFO.n_indicators && wc_me_handle_events(m->w, &changed, m->message, sizeof m->message) != WC_OK) {
        say(m, SH_ERROR, "logStatusError", "%s", m->message);
        return SH_ERROR;
    }
    if (changed) m->dirty = 1;
    *values_changed = changed;
    *terminate = wc_finished(m->w);
    return SH_OK;
}

/* ModelExchangeSlave.completed_step */
int sh_me_completed_step(sh_model *m, int *enter_event_mode, int *terminate) {
    *enter_event_mode = *terminate = 0;
    if (WC_INFO.n_indicators) {
        if (refresh(m) != SH_OK) return SH_ERROR;
        m->message[0] = '\0';
        if (wc_me_completed_step(m->w, enter_event_mode, m->message, sizeof m->message) != WC_OK) {
            say(m, SH_ERROR, "logStatusError", "%s", m->message);
            return SH_ERROR;
        }
    }
    *terminate = wc_finished(m->w);
    return SH_OK;
}

/* ---------------------------------------------------------------- FMU state */
size_t sh_state_size(const sh_model *m) { return m->state_size; }

void sh_state_save(const sh_model *m, void *state) { memcpy(state, m->state, m->state_size); }

int sh_state_valid(const sh_model *m, const void *state, size_t size) {
    sh_head head;
    if (!state || size != m->state_size) return 0;
    memcpy(&head, state, sizeof head);
    return head.magic == SH_MAGIC && head.size == m->state_size && head.component_size == WC_INFO.instance_size
           && head.mode >= MODE_INSTANTIATED && head.mode <= MODE_STEPPING;
}

int sh_state_restore(sh_model *m, const void *state, size_t size) {
    if (!sh_state_valid(m, state, size)) return 0;
    memcpy(m->state, state, size);
    m->dirty = 1;
    return 1;
}


/* ---------------------------------------------------------------- what both FMI shells share */
const char *sh_me_sizes(const void *values, size_t n, size_t expected, const char *what, char *why, size_t len) {
    if (n != expected) snprintf(why, len, "%zu values given, but the FMU has %zu %s", n, expected, what);
    else if (n && !values) snprintf(why, len, "the array of %zu %s is NULL", n, what);
    else return NULL;
    return why;
}

static sh_saved *saved_of(const sh_state_kind *k, void *s) {
    sh_saved *w = (sh_saved *)s;
    return w && w->magic == k->magic ? w : NULL;
}

static void put_le32(unsigned char *at, uint32_t v) {
    for (int i = 0; i < 4; i++) at[i] = (unsigned char)((v >> (8 * i)) & 0xffu);
}

static uint32_t get_le32(const unsigned char *at) {
    uint32_t v = 0;
    for (int i = 0; i < 4; i++) v |= (uint32_t)at[i] << (8 * i);
    return v;
}

static sh_saved *new_saved(const sh_model *m) {
    sh_saved *w = calloc(1, sizeof *w);
    if (w) w->data = malloc(sh_state_size(m));
    if (w && !w->data) {
        free(w);
        w = NULL;
    }
    return w;
}

const char *sh_saved_get(const sh_model *m, const sh_state_kind *k, void **slot, int state, int terminated,
                         char *why, size_t len) {
    if (!slot) {
        snprintf(why, len, "the %s pointer is NULL", k->word);
        return why;
    }
    sh_saved *w = saved_of(k, *slot);
    if (*slot && !w) {
        snprintf(why, len, "*%s is neither NULL nor an FMU state of this FMU", k->word);
        return why;
    }
    if (!w && !(w = new_saved(m))) return "out of memory";
    w->magic = k->magic;
    sh_state_save(m, w->data);
    w->state = state;
    w->terminated = terminated;
    *slot = w;
    return NULL;
}

const char *sh_saved_set(sh_model *m, const sh_state_kind *k, void *saved, int *state, int *terminated, char *why,
                         size_t len) {
    sh_saved *w = saved_of(k, saved);
    if (!w || !sh_state_restore(m, w->data, sh_state_size(m))) {
        snprintf(why, len, "the %s is not an FMU state of this FMU", k->word);
        return why;
    }
    *state = w->state;
    *terminated = w->terminated;
    return NULL;
}

const char *sh_saved_free(const sh_state_kind *k, void **slot, char *why, size_t len) {
    if (!slot || !*slot) return NULL;
    sh_saved *w = saved_of(k, *slot);
    if (!w) {
        snprintf(why, len, "the %s is not an FMU state of this FMU", k->word);
        return why;
    }
    free(w->data);
    w->magic = 0;
    free(w);
    *slot = NULL;
    return NULL;
}

const char *sh_saved_size(const sh_model *m, const sh_state_kind *k, void *saved, size_t *size) {
    if (!saved_of(k, saved) || !size) return "not an FMU state of this FMU, or size is NULL";
    *size = SH_STATE_HEADER + sh_state_size(m);
    return NULL;
}

const char *sh_saved_serialize(const sh_model *m, const sh_state_kind *k, void *saved, unsigned char *bytes,
                               size_t size) {
    sh_saved *w = saved_of(k, saved);
    if (!w || !bytes || size < SH_STATE_HEADER + sh_state_size(m))
        return "not an FMU state of this FMU, or the buffer is too small";
    put_le32(bytes, k->magic);
    put_le32(bytes + 4, (uint32_t)w->state);
    put_le32(bytes + 8, (uint32_t)w->terminated);
    memcpy(bytes + SH_STATE_HEADER, w->data, sh_state_size(m));
    return NULL;
}

const char *sh_saved_deserialize(const sh_model *m, const sh_state_kind *k, const unsigned char *bytes, size_t size,
                                 void **slot) {
    size_t n = sh_state_size(m);
    uint32_t state = bytes && size >= SH_STATE_HEADER ? get_le32(bytes + 4) : 0;
    if (!slot || !bytes || size != SH_STATE_HEADER + n || get_le32(bytes) != k->magic
        || !(state & (uint32_t)k->states) || (state & (state - 1)) || !sh_state_valid(m, bytes + SH_STATE_HEADER, n))
        return "the bytes are not an FMU state serialized by this FMU";
    sh_saved *w = new_saved(m);
    if (!w) return "out of memory";
    memcpy(w->data, bytes + SH_STATE_HEADER, n);
    w->magic = k->magic;
    w->state = (int32_t)state;
    w->terminated = get_le32(bytes + 8) != 0;
    *slot = w;
    return NULL;
}
