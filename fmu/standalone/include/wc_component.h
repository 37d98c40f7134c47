/*
 * wc_component.h -- the contract between a generated standalone component (blocks -> C, produced
 * by `python -m blocks.codegen <Component> OUTDIR`, branch std-gen) and the FMI shells that wrap
 * it (branch std-fmu). Owned by std-gen; std-fmu asks for changes in
 * /work/wt/shared/wc_component-requests.md.
 *
 * Files of one component (all plain C99, libm only, no Python, no globals that change, no
 * allocation): <Component>_model.c (generated: the equations, WC_INFO) + the shared runtime
 * wc_runtime.c, wc_runtime.h, rodas3.h (blocks/native/rodas3.h: the RODAS3 sub-step loop) and
 * this header. Every non-API symbol is static or prefixed wc_ / wcm_, so a shell, the model and
 * the runtime link into one binary. Compile with floating-point contraction off
 * (-ffp-contract=off; rodas3.h also switches it off by pragma) and without -ffast-math.
 *
 * The calls mirror blocks.stepper.Stepper and blocks.system.FlatSystem one for one, so a shell
 * that reproduces fmu/component_slave.py call for call computes what the pythonfmu FMU computes
 * (bit for bit on x86-64). All values are SI doubles in the units of the variables; indices are
 * positions in the WC_INFO tables, not FMI value references (a shell maps them by name).
 *
 * Instance = plain data: allocate WC_INFO.instance_size bytes (malloc/calloc alignment), call
 * wc_reset; memcpy of the whole block is the complete FMU state (get/set/serialize).
 */
#ifndef WC_COMPONENT_H
#define WC_COMPONENT_H
#include <stddef.h>

#define WC_OK 0
#define WC_ERROR 1        /* msg holds one line naming the variable / block at fault (the Python
                             path's exception message); the instance is as before the call where
                             the Python path leaves it so (a refused parameter), else unusable
                             until wc_set_state/wc_reset (a failed step) */

typedef struct {
    const char *name;                     /* "Vehicle" (the FMU's model name) */
    int n_parameters, n_inputs, n_outputs, n_states, n_indicators;
    /* parameters: the FMI parameters of the pythonfmu FMU (fmu.variables.parameter_groups:
     * the nominal-set key, else the block's parameter name), in its order, without
     * solver_relative_tolerance (the shell's, see wc_set_tolerance) */
    const char *const *parameter_names;
    const char *const *parameter_units;   /* blocks.units names ("N.m", "1") */
    const double *parameter_defaults;     /* the nominal set (blocks/data/nominal.toml) */
    const double *parameter_min, *parameter_max;   /* merged declared range; -INF/+INF: none */
    const int *parameter_tunable;         /* 1: may change while stepping */
    /* inputs: FlatSystem.external_inputs (the FMI input names), in its order */
    const char *const *input_names;
    const char *const *input_units;
    const double *input_starts;           /* their start values (the port defaults, else 0) */
    /* outputs: the component's outputs (the FMI output names), in declaration order */
    const char *const *output_names;
    const char *const *output_units;
    const int *output_averaged;           /* 1: mean over the step just taken (Stepper averaged) */
    /* states: FlatSystem.state_names() (full, "<root>.state.<name>") */
    const char *const *state_names;
    const char *const *state_units;
    const double *state_nominals;         /* Stepper._scale (= ModelExchangeSlave.nominals()) */
    double sample_period;                 /* 0: no sampled block; else the default period [s] (the
                                             current one: wc_sample_period) */
    size_t instance_size;                 /* bytes of a wc_instance */
} wc_info;

extern const wc_info WC_INFO;

typedef struct wc_instance wc_instance;   /* opaque, plain data (no pointers inside) */

/* ---- lifecycle ---------------------------------------------------------------------------- */
/* Parameters to their defaults (Block.setup run), inputs to their starts, rtol 1e-6, time 0,
 * the state and memory of Stepper.initialize(0). Never fails with the nominal set. */
void wc_reset(wc_instance *w);
/* ComponentSlave._set_parameter minus the fixed-while-stepping rule (the shell's): the value
 * range-checked (Parameter.check) on every block of the group, then applied like
 * ParameterGroup.apply (Block.set_parameter: derived constants recomputed by setup, the whole
 * group rolled back when a block refuses; states, memory and time kept). WC_ERROR: msg is the
 * ParameterError/BlockError message, e.g. "block 'Vehicle': parameter 'vehicle_mass' = -1 kg is
 * below its minimum 1 kg", and nothing changed. */
int    wc_set_parameter(wc_instance *w, int i, double v, char *msg, size_t n);
double wc_get_parameter(const wc_instance *w, int i);
void   wc_set_tolerance(wc_instance *w, double rtol);   /* Stepper.rtol (the shell checks range) */
double wc_get_tolerance(const wc_instance *w);
/* Stepper.initialize(t0): memory to the blocks' initial memory, states to initial_state(),
 * h_guess 0, no instant sampled yet, averages and indicator reference at t0. No sample. */
int    wc_initialize(wc_instance *w, double t0, char *msg, size_t n);
void   wc_set_input(wc_instance *w, int i, double v);     /* flat.signals[slot] = v, no check */
double wc_get_input(const wc_instance *w, int i);
/* Stepper.sample(wc_time) (the blocks due at this instant, again from the pre-sample memory
 * if sampled there already) and then Stepper.outputs() into the instance: ComponentSlave's
 * refresh when dirty. wc_get_output only reads what the last wc_refresh computed. */
int    wc_refresh(wc_instance *w, char *msg, size_t n);
double wc_get_output(const wc_instance *w, int i);
double wc_time(const wc_instance *w);
double wc_sample_period(const wc_instance *w);          /* the current period, 0: none */
int    wc_finished(const wc_instance *w);               /* FlatSystem.finished(wc_time) */

/* ---- Co-Simulation ------------------------------------------------------------------------ */
/* Stepper.advance(h): the sample at the step start, events crossed by the inputs, RODAS3
 * sub-steps with located and handled events, step averages. WC_ERROR with the Python path's
 * StepperError/BlockError message: a step that contains a sample instant, step-size underflow,
 * too many sub-steps or events, a tie-up. Outputs are not refreshed (call wc_refresh). */
int    wc_do_step(wc_instance *w, double h, char *msg, size_t n);

/* ---- Model Exchange (continuous components: no sampled block, no averaged output) --------- */
void   wc_me_set_time(wc_instance *w, double t);                 /* stepper.t = t */
void   wc_me_get_states(const wc_instance *w, double *x);        /* stepper.x */
void   wc_me_set_states(wc_instance *w, const double *x);
/* FlatSystem.derivatives(t, x) (no input check: the shell's); WC_ERROR: a block raised */
int    wc_me_derivatives(wc_instance *w, double *dx, char *msg, size_t n);
int    wc_me_event_indicators(wc_instance *w, double *g, char *msg, size_t n);
/* ModelExchangeSlave.new_discrete_states after the shell's refresh: every indicator crossed
 * since the reference (g_last) handled, g_last updated; *states_changed as there */
int    wc_me_handle_events(wc_instance *w, int *states_changed, char *msg, size_t n);
/* ModelExchangeSlave.completed_step's indicator part: *enter_event_mode = 1 when an
 * indicator crossed (reference kept), else the reference becomes the current indicators */
int    wc_me_completed_step(wc_instance *w, int *enter_event_mode, char *msg, size_t n);

#endif
