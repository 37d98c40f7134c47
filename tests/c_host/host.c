/*
 * A minimal FMI 2.0 Co-Simulation and Model Exchange host in C (no Python anywhere): dlopen,
 * fmi2Instantiate, setup/enter/exit initialization, set, doStep, get, free, and the Model
 * Exchange calls. Used by tests/fmu/test_c_host.py, and built for other platforms by
 * tests/platform_hosts.py (portable.h: the library calls and binaries/ folder of each).
 *
 *     host <extracted fmu dir> <modelIdentifier> <guid>  < commands
 *
 * Commands, one a line (S is an instance slot 0..7):
 *     inst S NAME LOGGINGON      fmi2Instantiate          -> "inst S ok" / "inst S null"
 *     setup S T0                 fmi2SetupExperiment(no tolerance, no stop time)
 *     enter S | exit S | term S  fmi2Enter/ExitInitializationMode, fmi2Terminate
 *     set S VR VALUE [VR VALUE]  fmi2SetReal (VALUE as strtod reads it: nan, inf allowed)
 *     step S T H                 fmi2DoStep
 *     get S VR [VR ...]          fmi2GetReal              -> "get S v1 v2 ..." (%.17g)
 *     free S                     fmi2FreeInstance
 *     rss                        -> "rss <VmRSS in kB>"
 * Model Exchange (the functions are looked up when first used):
 *     mein S NAME LOGGINGON      fmi2Instantiate(fmi2ModelExchange)  -> "inst S ok" / "inst S null"
 *     time S T                   fmi2SetTime
 *     states S X [X ...]         fmi2SetContinuousStates
 *     der S N | xget S N | ind S N   fmi2GetDerivatives, fmi2GetContinuousStates,
 *                                fmi2GetEventIndicators of N values -> "der S v1 ..." (and so on)
 *     event S | cont S           fmi2EnterEventMode, fmi2EnterContinuousTimeMode
 *     nds S                      fmi2NewDiscreteStates -> "nds S needed terminate nominals values timeDefined time"
 *     cis S                      fmi2CompletedIntegratorStep -> "cis S enterEventMode terminate"
 * A call that returns a status other than fmi2OK prints "status CMD S CODE".
 * Log messages print as "log INSTANCE STATUS CATEGORY MESSAGE".
 */
#define _GNU_SOURCE
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "portable.h"

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef int fmi2Status;
typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

static fmi2Component (*Instantiate)(fmi2String, int, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                    fmi2Boolean, fmi2Boolean);
static void (*FreeInstance)(fmi2Component);
static fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
static fmi2Status (*EnterInit)(fmi2Component);
static fmi2Status (*ExitInit)(fmi2Component);
static fmi2Status (*Terminate)(fmi2Component);
static fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
static fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
static fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef struct {
    fmi2Boolean newDiscreteStatesNeeded, terminateSimulation, nominalsOfContinuousStatesChanged,
        valuesOfContinuousStatesChanged, nextEventTimeDefined;
    fmi2Real nextEventTime;
} fmi2EventInfo;
static void *library;

static const char *environment_tag = "host-environment";

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    char text[8192];
    va_list ap;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message, ap);
    va_end(ap);
    for (char *p = text; *p; p++)
        if (*p == '\n') *p = ' ';
    printf("log %s %d %s %s%s\n", instance ? instance : "?", status, category ? category : "(null)", text,
           env == (void *)environment_tag ? "" : " [wrong componentEnvironment]");
    fflush(stdout);
}

static void *resolve(void *lib, const char *name) {
    void *f = lib_symbol(lib, name);
    if (!f) {
        fprintf(stderr, "host: the FMU does not export %s\n", name);
        exit(2);
    }
    return f;
}

static long rss_kb(void) {
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    long kb = -1;
    while (f && fgets(line, sizeof line, f))
        if (!strncmp(line, "VmRSS:", 6)) kb = strtol(line + 6, NULL, 10);
    if (f) fclose(f);
    return kb;
}

static void report(const char *cmd, int slot, fmi2Status status) {
    if (status != 0) printf("status %s %d %d\n", cmd, slot, status);
}

/* print "CMD S v1 v2 ..." of n values read by f (NaN after a status other than fmi2OK) */
static void get_array(const char *cmd, int s, fmi2Component c, const char *function, char **save) {
    fmi2Status (*f)(fmi2Component, fmi2Real *, size_t) = resolve(library, function);
    size_t n = strtoul(strtok_r(NULL, " \t\r\n", save), NULL, 10);
    fmi2Real value[512];
    if (n > 512) n = 512;
    fmi2Status status = f(c, value, n);
    report(cmd, s, status);
    printf("%s %d", cmd, s);
    for (size_t i = 0; i < n; i++) printf(" %.17g", status == 0 ? value[i] : 0.0 / 0.0);
    printf("\n");
}

/* the Model Exchange commands; 0 when cmd is none of them */
static int model_exchange(const char *cmd, int s, fmi2Component c, char **save) {
    if (!strcmp(cmd, "time")) {
        fmi2Status (*f)(fmi2Component, fmi2Real) = resolve(library, "fmi2SetTime");
        report(cmd, s, f(c, strtod(strtok_r(NULL, " \t\r\n", save), NULL)));
    } else if (!strcmp(cmd, "states")) {
        fmi2Status (*f)(fmi2Component, const fmi2Real *, size_t) = resolve(library, "fmi2SetContinuousStates");
        fmi2Real x[512];
        size_t n = 0;
        char *a;
        while (n < 512 && (a = strtok_r(NULL, " \t\r\n", save))) x[n++] = strtod(a, NULL);
        report(cmd, s, f(c, x, n));
    } else if (!strcmp(cmd, "der")) {
        get_array(cmd, s, c, "fmi2GetDerivatives", save);
    } else if (!strcmp(cmd, "xget")) {
        get_array(cmd, s, c, "fmi2GetContinuousStates", save);
    } else if (!strcmp(cmd, "ind")) {
        get_array(cmd, s, c, "fmi2GetEventIndicators", save);
    } else if (!strcmp(cmd, "event") || !strcmp(cmd, "cont")) {
        fmi2Status (*f)(fmi2Component) =
            resolve(library, cmd[0] == 'e' ? "fmi2EnterEventMode" : "fmi2EnterContinuousTimeMode");
        report(cmd, s, f(c));
    } else if (!strcmp(cmd, "nds")) {
        fmi2Status (*f)(fmi2Component, fmi2EventInfo *) = resolve(library, "fmi2NewDiscreteStates");
        fmi2EventInfo info = {0};
        report(cmd, s, f(c, &info));
        printf("nds %d %d %d %d %d %d %.17g\n", s, info.newDiscreteStatesNeeded, info.terminateSimulation,
               info.nominalsOfContinuousStatesChanged, info.valuesOfContinuousStatesChanged,
               info.nextEventTimeDefined, info.nextEventTime);
    } else if (!strcmp(cmd, "cis")) {
        fmi2Status (*f)(fmi2Component, fmi2Boolean, fmi2Boolean *, fmi2Boolean *) =
            resolve(library, "fmi2CompletedIntegratorStep");
        fmi2Boolean enter = -1, terminate = -1;
        report(cmd, s, f(c, 1, &enter, &terminate));
        printf("cis %d %d %d\n", s, enter, terminate);
    } else {
        return 0;
    }
    return 1;
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: host <extracted fmu dir> <modelIdentifier> <guid> < commands\n");
        return 2;
    }
    const char *dir = argv[1], *ident = argv[2], *guid = argv[3];
    char path[4096], resources[4096];
    snprintf(path, sizeof path, "%s/binaries/" FMI2_PLATFORM "/%s" FMU_SUFFIX, dir, ident);
    snprintf(resources, sizeof resources, "file://%s/resources", dir);
    void *lib = library = lib_open(path);
    if (!lib) {
        fprintf(stderr, "host: loading %s failed: %s\n", path, lib_error());
        return 2;
    }
    *(void **)&Instantiate = resolve(lib, "fmi2Instantiate");
    *(void **)&FreeInstance = resolve(lib, "fmi2FreeInstance");
    *(void **)&SetupExperiment = resolve(lib, "fmi2SetupExperiment");
    *(void **)&EnterInit = resolve(lib, "fmi2EnterInitializationMode");
    *(void **)&ExitInit = resolve(lib, "fmi2ExitInitializationMode");
    *(void **)&Terminate = resolve(lib, "fmi2Terminate");
    *(void **)&SetReal = resolve(lib, "fmi2SetReal");
    *(void **)&GetReal = resolve(lib, "fmi2GetReal");
    *(void **)&DoStep = resolve(lib, "fmi2DoStep");

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, (void *)environment_tag};
    fmi2Component slots[8] = {0};
    static char line[1 << 16];
    while (fgets(line, sizeof line, stdin)) {
        char *save = NULL, *cmd = strtok_r(line, " \t\r\n", &save);
        if (!cmd || cmd[0] == '#') continue;
        if (!strcmp(cmd, "rss")) {
            printf("rss %ld\n", rss_kb());
            continue;
        }
        char *arg = strtok_r(NULL, " \t\r\n", &save);
        int s = arg ? atoi(arg) : -1;
        if (s < 0 || s > 7) {
            fprintf(stderr, "host: bad slot in '%s'\n", cmd);
            return 2;
        }
        if (!strcmp(cmd, "inst") || !strcmp(cmd, "mein")) {
            char *name = strtok_r(NULL, " \t\r\n", &save);
            char *logging = strtok_r(NULL, " \t\r\n", &save);
            slots[s] = Instantiate(name ? name : "instance", cmd[0] == 'm' ? 0 /* fmi2ModelExchange */
                                                                            : 1 /* fmi2CoSimulation */,
                                   guid, resources, &callbacks, 0, logging ? atoi(logging) : 0);
            printf("inst %d %s\n", s, slots[s] ? "ok" : "null");
        } else if (!slots[s]) {
            printf("status %s %d no-instance\n", cmd, s);
        } else if (!strcmp(cmd, "setup")) {
            report(cmd, s, SetupExperiment(slots[s], 0, 0.0, strtod(strtok_r(NULL, " ", &save), NULL), 0, 0.0));
        } else if (!strcmp(cmd, "enter")) {
            report(cmd, s, EnterInit(slots[s]));
        } else if (!strcmp(cmd, "exit")) {
            report(cmd, s, ExitInit(slots[s]));
        } else if (!strcmp(cmd, "term")) {
            report(cmd, s, Terminate(slots[s]));
        } else if (!strcmp(cmd, "set")) {
            fmi2ValueReference vr[512];
            fmi2Real value[512];
            size_t n = 0;
            char *a, *b;
            while (n < 512 && (a = strtok_r(NULL, " \t\r\n", &save)) && (b = strtok_r(NULL, " \t\r\n", &save))) {
                vr[n] = (fmi2ValueReference)strtoul(a, NULL, 10);
                value[n++] = strtod(b, NULL);
            }
            report(cmd, s, SetReal(slots[s], vr, n, value));
        } else if (!strcmp(cmd, "step")) {
            double t = strtod(strtok_r(NULL, " \t\r\n", &save), NULL);
            double h = strtod(strtok_r(NULL, " \t\r\n", &save), NULL);
            report(cmd, s, DoStep(slots[s], t, h, 1));
        } else if (!strcmp(cmd, "get")) {
            fmi2ValueReference vr[512];
            fmi2Real value[512];
            size_t n = 0;
            char *a;
            while (n < 512 && (a = strtok_r(NULL, " \t\r\n", &save))) vr[n++] = (fmi2ValueReference)strtoul(a, NULL, 10);
            fmi2Status status = GetReal(slots[s], vr, n, value);
            report(cmd, s, status);
            printf("get %d", s);
            for (size_t i = 0; i < n; i++) printf(" %.17g", status == 0 ? value[i] : 0.0 / 0.0);
            printf("\n");
        } else if (!strcmp(cmd, "free")) {
            FreeInstance(slots[s]);
            slots[s] = NULL;
        } else if (!model_exchange(cmd, s, slots[s], &save)) {
            fprintf(stderr, "host: unknown command '%s'\n", cmd);
            return 2;
        }
        fflush(stdout);
    }
    return 0;
}
