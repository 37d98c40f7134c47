/*
 * shell_core.h -- what the FMI 2.0 and FMI 3.0 shells of a standalone FMU share: the semantics of
 * fmu/component_slave.py (and fmu/model_exchange.py) over one generated component
 * (wc_component.h), call for call, so that a standalone FMU computes what the pythonfmu FMU of the
 * same component computes.
 *
 *  - values: inputs and parameters are kept here as set (a NaN input is taken and refused at the
 *    next doStep, naming it, as the Python slave does); outputs are the component's after a
 *    refresh (ComponentSlave._refresh: initialize when needed, then sample and evaluate when an
 *    input, a parameter, the time or the states changed);
 *  - a refused value (out of range, solver_relative_tolerance outside its range) is logged with
 *    status Error naming the variable and not applied; the call returns Error;
 *  - doStep: inputs finite, the FMU at the step's start, not finished (else Discard and the
 *    terminated flag), the component's step, outputs finite, the declared output ranges watched
 *    (a warning the first time an output leaves its range, fmu/valid_range.py);
 *  - the integrator's relative tolerance as fmu/tolerance.py says;
 *  - the FMU state is one block of plain data (sh_state_*): the shell's flags, the inputs and
 *    parameters as set, and the component instance (memcpy).
 *
 * Statuses are the FMI 2.0 / 3.0 codes (the same numbers): 0 OK, 1 Warning, 2 Discard,
 * 3 Error, 4 Fatal. Times in s, values in the units of their variables.
 */
#ifndef SHELL_CORE_H
#define SHELL_CORE_H
#include <stddef.h>
#include <stdint.h>

#include "log_categories.h"
#include "wc_component.h"

enum { SH_OK = 0, SH_WARNING = 1, SH_DISCARD = 2, SH_ERROR = 3, SH_FATAL = 4 };

/* what a variable of the modelDescription is to the component */
enum { SH_PARAMETER, SH_TOLERANCE, SH_INPUT, SH_OUTPUT, SH_STATE, SH_DERIVATIVE, SH_TIME, SH_INDICATOR };

typedef struct {
    unsigned int vr;              /* its value reference */
    int kind;                     /* SH_* above */
    const char *name;             /* its FMI name */
    const char *model;            /* its name in WC_INFO (parameters, inputs, outputs, states); NULL: none */
    int index;                    /* SH_INDICATOR: the indicator's index */
    const char *causality, *variability;
    double min, max;              /* declared range (NaN: open) */
    const char *unit;
} sh_variable;

typedef struct {
    const char *model_identifier;
    const char *token;            /* FMI 2.0 guid / FMI 3.0 instantiationToken */
    int fmi_version;              /* 2 or 3 */
    int model_exchange, co_simulation;   /* the interfaces of the modelDescription */
    size_t n_variables;
    const sh_variable *variables;
    double default_rtol;          /* solver_relative_tolerance's start */
    double rtol_min, rtol_max;    /* its range (fmu/tolerance.py RANGE) */
} sh_table;

extern const sh_table SH_TABLE;   /* written by fmu/standalone/sources.py for each FMU */

typedef void (*sh_logger)(void *env, int status, const char *category, const char *message);

typedef struct sh_model sh_model;

/* NULL (with err) when the table and the component do not fit (a name missing, ...) */
sh_model *sh_new(const char *instance_name, sh_logger log, void *env, char *err, size_t n);
void sh_free(sh_model *m);
void sh_reset(sh_model *m);                 /* as a new instance */
const sh_variable *sh_variable_of(const sh_model *m, unsigned int vr);   /* NULL: none */

int sh_get_real(sh_model *m, const unsigned int vr[], size_t n, double value[]);
int sh_set_real(sh_model *m, const char *call, const unsigned int vr[], size_t n, const double value[]);
int sh_setup_experiment(sh_model *m, const char *call, int tolerance_defined, double tolerance, double start);
int sh_enter_initialization(sh_model *m);
int sh_exit_initialization(sh_model *m);
/* status; *terminated set when the model has finished (Discard) */
int sh_do_step(sh_model *m, double t, double h, int *terminated);
int sh_finished(sh_model *m);
double sh_time(sh_model *m);

/* Model Exchange (fmu/model_exchange.py) */
size_t sh_n_states(const sh_model *m);
size_t sh_n_indicators(const sh_model *m);
int sh_me_set_time(sh_model *m, double t);
int sh_me_set_states(sh_model *m, const double x[]);
int sh_me_get_states(sh_model *m, double x[]);
void sh_me_nominals(const sh_model *m, double x[]);
int sh_me_derivatives(sh_model *m, double dx[]);
int sh_me_indicators(sh_model *m, double g[]);
int sh_me_enter_event_mode(sh_model *m);
int sh_me_new_discrete_states(sh_model *m, int *terminate, int *values_changed);
int sh_me_completed_step(sh_model *m, int *enter_event_mode, int *terminate);

/* FMU state: sh_state_size bytes of plain data */
size_t sh_state_size(const sh_model *m);
void sh_state_save(const sh_model *m, void *state);
int sh_state_valid(const sh_model *m, const void *state, size_t size);    /* 1: a state of this FMU */
int sh_state_restore(sh_model *m, const void *state, size_t size);   /* 0: not a state of this FMU */

/* the shortest text that reads back as v, as Python's repr(float) writes it */
void sh_repr(double v, char *out, size_t n);

/* ---- what the FMI 2.0 and FMI 3.0 shells share (fmi2_shell.c, fmi3_shell.c) --------------------
 * Each call below returns NULL when it is done, else why the FMI call is refused: the shell logs
 * "<instance>: <call> refused: <why>" and returns Error (the texts are the same in both versions
 * but for the name of the FMU state, sh_state_kind.word). */

/* the host's debug logging: log_categories.h (shared with the pythonfmu front ends) */

/* Model Exchange: n values given where the FMU has `expected` `what` (continuous states, ...) */
const char *sh_me_sizes(const void *values, size_t n, size_t expected, const char *what, char *why, size_t len);

/* The FMU state of a shell: the instance's FMI state and terminated flag with the block of
 * sh_state_save; serialized: SH_STATE_HEADER bytes (magic, state, terminated: little-endian
 * int32), then the block. */
#define SH_STATE_HEADER 12
typedef struct {
    uint32_t magic;               /* of the version's states ("FMS1", "FMS3"), 0 once freed */
    int32_t state, terminated;
    void *data;                   /* sh_state_size bytes */
} sh_saved;
typedef struct {
    uint32_t magic;
    const char *word;             /* the version's name of it: "FMUstate" (2.0), "FMUState" (3.0) */
    int states;                   /* the instance states one may hold (one bit each) */
} sh_state_kind;
/* *slot: NULL (a new state) or one to overwrite */
const char *sh_saved_get(const sh_model *m, const sh_state_kind *k, void **slot, int state, int terminated,
                         char *why, size_t len);
/* the instance's FMI state and terminated flag set from it */
const char *sh_saved_set(sh_model *m, const sh_state_kind *k, void *saved, int *state, int *terminated, char *why,
                         size_t len);
const char *sh_saved_free(const sh_state_kind *k, void **slot, char *why, size_t len);
const char *sh_saved_size(const sh_model *m, const sh_state_kind *k, void *saved, size_t *size);
const char *sh_saved_serialize(const sh_model *m, const sh_state_kind *k, void *saved, unsigned char *bytes,
                               size_t size);
const char *sh_saved_deserialize(const sh_model *m, const sh_state_kind *k, const unsigned char *bytes, size_t size,
                                 void **slot);

#endif
