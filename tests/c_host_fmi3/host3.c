/*
 * A minimal FMI 3.0 Co-Simulation host in C (no Python anywhere): dlopen, instantiate,
 * initialization, set, doStep, get, FMU state, free. Used by tests/fmu/test_fmu_fmi3.py, and built
 * for other platforms by tests/platform_hosts.py (../c_host/portable.h).
 *
 *     host3 <extracted fmu dir> <modelIdentifier> <instantiationToken>  < commands
 *
 * Commands, one a line:
 *     inst NAME              fmi3InstantiateCoSimulation (logging on) -> "inst ok" / "inst null"
 *     enter T0               fmi3EnterInitializationMode(no tolerance, start T0, no stop time)
 *     exit | term | free     fmi3ExitInitializationMode, fmi3Terminate, fmi3FreeInstance
 *     set VR VALUE [...]     fmi3SetFloat64
 *     get VR [...]           fmi3GetFloat64                      -> "get v1 v2 ..." (%.17g)
 *     step T H               fmi3DoStep                          -> "step TERMINATE LAST" when terminated
 *     save                   fmi3GetFMUState, serialized and freed -> "save <bytes>"
 *     restore                the saved bytes deserialized and set  (fmi3DeserializeFMUState, fmi3SetFMUState)
 * A call that returns a status other than fmi3OK prints "status CMD CODE".
 * Log messages print as "log STATUS CATEGORY MESSAGE".
 */
#define _GNU_SOURCE
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../c_host/portable.h"

typedef void *Instance;
typedef int Status;
typedef void (*Logger)(void *, Status, const char *, const char *);
typedef Instance (*InstantiateF)(const char *, const char *, const char *, bool, bool, bool, bool,
                                 const uint32_t[], size_t, void *, Logger, void *);
typedef Status (*EnterInitF)(Instance, bool, double, double, bool, double);
typedef Status (*PlainF)(Instance);
typedef void (*FreeF)(Instance);
typedef Status (*SetF)(Instance, const uint32_t[], size_t, const double[], size_t);
typedef Status (*GetF)(Instance, const uint32_t[], size_t, double[], size_t);
typedef Status (*StepF)(Instance, double, double, bool, bool *, bool *, bool *, double *);
typedef Status (*GetStateF)(Instance, void **);
typedef Status (*SetStateF)(Instance, void *);
typedef Status (*StateSizeF)(Instance, void *, size_t *);
typedef Status (*SerializeF)(Instance, void *, uint8_t[], size_t);
typedef Status (*DeserializeF)(Instance, const uint8_t[], size_t, void **);

static void logger(void *env, Status status, const char *category, const char *message) {
    (void)env;
    printf("log %d %s %s\n", status, category ? category : "", message ? message : "");
}

static void *need(void *lib, const char *name) {
    void *f = lib_symbol(lib, name);
    if (!f) { fprintf(stderr, "missing %s\n", name); exit(3); }
    return f;
}

int main(int argc, char **argv) {
    if (argc != 4) { fprintf(stderr, "usage: host3 DIR ID TOKEN\n"); return 2; }
    char path[4096], resources[4096];
    snprintf(path, sizeof path, "%s/binaries/" FMI3_PLATFORM "/%s" FMU_SUFFIX, argv[1], argv[2]);
    snprintf(resources, sizeof resources, "%s/resources/", argv[1]);
    void *lib = lib_open(path);
    if (!lib) { fprintf(stderr, "loading %s: %s\n", path, lib_error()); return 3; }
    InstantiateF instantiate = (InstantiateF)need(lib, "fmi3InstantiateCoSimulation");
    EnterInitF enter = (EnterInitF)need(lib, "fmi3EnterInitializationMode");
    PlainF exit_init = (PlainF)need(lib, "fmi3ExitInitializationMode"), term = (PlainF)need(lib, "fmi3Terminate");
    FreeF free_instance = (FreeF)need(lib, "fmi3FreeInstance");
    SetF set = (SetF)need(lib, "fmi3SetFloat64");
    GetF get = (GetF)need(lib, "fmi3GetFloat64");
    StepF step = (StepF)need(lib, "fmi3DoStep");
    GetStateF get_state = (GetStateF)need(lib, "fmi3GetFMUState");
    SetStateF set_state = (SetStateF)need(lib, "fmi3SetFMUState");
    GetStateF free_state = (GetStateF)need(lib, "fmi3FreeFMUState");
    StateSizeF state_size = (StateSizeF)need(lib, "fmi3SerializedFMUStateSize");
    SerializeF serialize = (SerializeF)need(lib, "fmi3SerializeFMUState");
    DeserializeF deserialize = (DeserializeF)need(lib, "fmi3DeserializeFMUState");

    Instance c = NULL;
    uint8_t *saved = NULL;
    size_t saved_size = 0;
    static char line[1 << 16];
    while (fgets(line, sizeof line, stdin)) {
        char cmd[32];
        int used = 0;
        if (sscanf(line, "%31s%n", cmd, &used) != 1) continue;
        char *rest = line + used;
        Status s = 0;
        if (!strcmp(cmd, "inst")) {
            char name[256] = "host3";
            sscanf(rest, "%255s", name);
            c = instantiate(name, argv[3], resources, false, true, false, false, NULL, 0, NULL, logger, NULL);
            printf("inst %s\n", c ? "ok" : "null");
            if (!c) break;
            continue;
        } else if (!strcmp(cmd, "enter")) {
            s = enter(c, false, 0.0, strtod(rest, NULL), false, 0.0);
        } else if (!strcmp(cmd, "exit")) {
            s = exit_init(c);
        } else if (!strcmp(cmd, "term")) {
            s = term(c);
        } else if (!strcmp(cmd, "free")) {
            free_instance(c);
            c = NULL;
            continue;
        } else if (!strcmp(cmd, "set") || !strcmp(cmd, "get")) {
            uint32_t vr[512];
            double v[512];
            size_t n = 0;
            char *p = rest, *end;
            while (n < 512) {
                unsigned long r = strtoul(p, &end, 10);
                if (end == p) break;
                vr[n] = (uint32_t)r;
                p = end;
                if (cmd[0] == 's') { v[n] = strtod(p, &end); p = end; }
                n++;
            }
            if (cmd[0] == 's') s = set(c, vr, n, v, n);
            else {
                s = get(c, vr, n, v, n);
                printf("get");
                for (size_t i = 0; i < n; i++) printf(" %.17g", v[i]);
                printf("\n");
            }
        } else if (!strcmp(cmd, "step")) {
            char *end;
            double t = strtod(rest, &end), h = strtod(end, NULL), last = -1.0;
            bool event = true, terminate = true, early = true;
            s = step(c, t, h, true, &event, &terminate, &early, &last);
            if (terminate || event || early) printf("step %d %d %d %.17g\n", terminate, event, early, last);
        } else if (!strcmp(cmd, "save")) {
            void *state = NULL;
            s = get_state(c, &state);
            if (!s) s = state_size(c, state, &saved_size);
            free(saved);
            saved = malloc(saved_size ? saved_size : 1);
            if (!s) s = serialize(c, state, saved, saved_size);
            free_state(c, &state);
            printf("save %zu\n", saved_size);
        } else if (!strcmp(cmd, "restore")) {
            void *state = NULL;
            s = deserialize(c, saved, saved_size, &state);
            if (!s) s = set_state(c, state);
            free_state(c, &state);
        } else {
            fprintf(stderr, "unknown command %s\n", cmd);
            return 2;
        }
        if (s) printf("status %s %d\n", cmd, s);
        fflush(stdout);
    }
    free(saved);
    if (c) free_instance(c);
    return 0;
}
