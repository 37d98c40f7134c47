/*
 * log_categories.h -- the host's debug logging of one FMU instance (fmi2SetDebugLogging,
 * fmi3SetDebugLogging): whether it is on and for which categories (none given: every one;
 * "logAll": every one), at most LOG_MAX_CATEGORIES names of up to 63 characters (further ones are
 * dropped, NULL names skipped). One copy for the pythonfmu front ends (fmu/shim/fmi2_front.c,
 * fmu/fmi3/front/fmi3_front.c) and the standalone shells (fmu/standalone/shell/shell_core.h),
 * which ship it in their sources.
 */
#ifndef LOG_CATEGORIES_H
#define LOG_CATEGORIES_H
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#define LOG_MAX_CATEGORIES 16

typedef struct {
    int on;                       /* the host's loggingOn */
    size_t n;                     /* 0: every category */
    char names[LOG_MAX_CATEGORIES][64];
} log_categories;

static inline void log_categories_set(log_categories *l, int on, size_t n, const char *const names[]) {
    l->on = on ? 1 : 0;
    l->n = 0;
    for (size_t i = 0; i < n && names; i++) {
        if (!names[i]) continue;
        if (l->n == LOG_MAX_CATEGORIES) break;
        snprintf(l->names[l->n++], sizeof l->names[0], "%s", names[i]);
    }
}

/* 1: a message of `category` goes to the host (below Error; Error and Fatal always go) */
static inline int log_category_enabled(const log_categories *l, const char *category) {
    if (!l->on) return 0;
    if (l->n == 0) return 1;
    for (size_t i = 0; i < l->n; i++)
        if (!strcmp(l->names[i], category) || !strcmp(l->names[i], "logAll")) return 1;
    return 0;
}

#endif
