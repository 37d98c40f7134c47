/*
 * wc_me.c -- the Model Exchange calls of wc_component.h (fmu/model_exchange.py's
 * ModelExchangeSlave: set_time, set_states, derivatives, indicators, new_discrete_states,
 * completed_step) for a generated model; part of the translation unit of wc_runtime.c.
 */

void wc_me_set_time(wc_instance *w, double t) { w->t = t; }
void wc_me_get_states(const wc_instance *w, double *x) { memcpy(x, w->x, sizeof(double) * WC_NX); }
void wc_me_set_states(wc_instance *w, const double *x) { memcpy(w->x, x, sizeof(double) * WC_NX); }

int wc_me_derivatives(wc_instance *w, double *dx, char *msg, size_t n)
{
    return wcm_derivatives(w, w->t, w->x, dx, msg, n);
}

int wc_me_event_indicators(wc_instance *w, double *g, char *msg, size_t n)
{
    return WC_NE > 0 ? wcm_system_indicators(w, w->t, w->x, g, msg, n) : WC_OK;
}

int wc_me_handle_events(wc_instance *w, int *states_changed, char *msg, size_t n)
{
    double before[WC_DIM(WC_NE)], now[WC_DIM(WC_NE)];
    *states_changed = 0;
    if (WC_NE == 0)
        return WC_OK;
    memcpy(before, w->g_last, sizeof before);
    int it;
    for (it = 0; it < WC_MAX_EVENTS; it++) {
        if (wcm_system_indicators(w, w->t, w->x, now, msg, n) != WC_OK)
            return WC_ERROR;
        int crossed = -1;
        for (int i = 0; i < WC_NE && crossed < 0; i++)
            if (before[i] > 0.0 && 0.0 >= now[i])
                crossed = i;
        if (crossed < 0)
            break;
        if (wc_handle_event(w, crossed, w->t, w->x, msg, n) != WC_OK)
            return WC_ERROR;
        before[crossed] = 0.0;
        *states_changed = 1;
    }
    if (it == WC_MAX_EVENTS) {
        double a[1] = {w->t};
        char tmpl[128];
        snprintf(tmpl, sizeof tmpl, "more than %d events at t = \001" "0|.9g\002 s: the model chatters", WC_MAX_EVENTS);
        return wc_errorf(msg, n, tmpl, 1, a);
    }
    return wcm_system_indicators(w, w->t, w->x, w->g_last, msg, n);
}

int wc_me_completed_step(wc_instance *w, int *enter_event_mode, char *msg, size_t n)
{
    double g[WC_DIM(WC_NE)];
    *enter_event_mode = 0;
    if (WC_NE == 0)
        return WC_OK;
    if (wcm_system_indicators(w, w->t, w->x, g, msg, n) != WC_OK)
        return WC_ERROR;
    for (int i = 0; i < WC_NE; i++)
        if (w->g_last[i] > 0.0 && 0.0 >= g[i]) {
            *enter_event_mode = 1;       /* keep the reference: the event sees it */
            return WC_OK;
        }
    memcpy(w->g_last, g, sizeof g);
    return WC_OK;
}
