/*
 * value_cache.h -- the value cache that the FMI 2.0 and the FMI 3.0 C front ends share
 * (fmu/shim/fmi2_front.c, fmu/fmi3/front/fmi3_front.c); the model's side is fmu/value_cache.py
 * (FrontEndCache). Included once by each front end, after its Instance type, which has the
 * members `struct Cache *cache` (the value cache, when the model attached one),
 * `char cache_note[256]` (why there is none) and `char cache_info[512]` (the answer of
 * fmuFrontEndCacheInfo), and after its EXPORT macro.
 *
 * A call that reaches the model costs a few microseconds (pythonfmu's C++ layer, the GIL,
 * the adapter in Python), while a master sets inputs and reads outputs far more often than
 * they change (the feedthrough refresh reads the outputs again after setting inputs until
 * they agree). So the front end keeps the model's inputs and outputs (not its parameters:
 * their setters check and log) in memory it shares with the model's adapter:
 *
 *  - a set of Float64 values (fmi2SetReal, fmi3SetFloat64) of cached inputs only, while the
 *    cache is valid, is served here: a value bitwise equal to the stored one changes nothing;
 *    another is stored, the inputs are marked pending (the model has not seen them) and
 *    exactly the outputs that depend directly on that input (the ModelStructure dependencies
 *    given at attach) go stale.
 *  - a get (fmi2GetReal, fmi3GetFloat64) of cached variables, while the cache is valid and
 *    none of the requested outputs is stale, is served here.
 *  - every other call goes to the model, and the cache is invalid from then on (a step, a
 *    parameter, an FMU state restored, ...). The adapter takes the pending inputs at the
 *    start of each of its entry points and at their end writes back its inputs and, when
 *    they are up to date, its outputs (else all outputs go stale): it "pushed". After the
 *    call the cache is valid again if and only if the adapter pushed during it, so a model
 *    that raised, or a Python entry point that does not push, leaves it invalid and the calls
 *    go to the model, as without a cache, until one pushes. Pending inputs survive such calls
 *    until an entry point takes them.
 *
 * Attach: while the front end's instantiation and reset (pythonfmu and pythonfmu3 then build
 * a new Python object) run the model's constructor, `creating` names the instance being made.
 * The constructor runs on the calling thread, hence thread-local. The adapter opens this
 * library by its path in the FMU (RTLD_NOLOAD: the loader returns the handle already loaded;
 * it closes it again at once) and calls fmuFrontEndCacheAttach with its variable table.
 * Without a front end, in a host that copied this library elsewhere, or with
 * $FMU_VALUE_CACHE=0, nothing attaches and every call goes to the model as before.
 * fmuFrontEndCacheInfo reports the counters.
 *
 * An FMI instance is never called from two threads at once, and the adapter runs only
 * inside the calls forwarded here: the shared memory needs no locking.
 */
#ifndef WETCLUTCH_VALUE_CACHE_H
#define WETCLUTCH_VALUE_CACHE_H

#define CACHE_ABI 1                /* layout of Shared: the adapter passes the one it was written for */
#define CACHE_ENV "FMU_VALUE_CACHE"
#define CACHE_MAX_VR (1u << 20)    /* bounds the vr -> slot table */

typedef struct {                   /* shared with fmu/value_cache.py (FrontEndCache): keep in step */
    int32_t abi;                   /* CACHE_ABI */
    int32_t pending;               /* front end: inputs stored that the model has not taken; adapter: 0 once taken */
    int32_t pushed;                /* front end: 0 before a call; adapter: 1 when it wrote its values back */
    int32_t outputs_fresh;         /* adapter: the outputs among them are up to date */
    double values[];               /* one per cached variable, in the order given at attach */
} Shared;

typedef struct Cache {
    Shared *shared;
    size_t n;                      /* cached variables (slots) */
    size_t n_inputs;
    size_t n_vr;                   /* length of slot_of */
    int32_t *slot_of;              /* value reference -> slot; -1: not cached */
    unsigned char *is_input;       /* per slot */
    unsigned char *stale;          /* per slot: an output whose inputs changed since the model's push */
    size_t *dep_start;             /* per slot, n + 1: input s makes dep_outputs[dep_start[s]..dep_start[s+1]) stale */
    int32_t *dep_outputs;
    int valid;                     /* the values are the model's, but for pending inputs and stale outputs */
    unsigned long long set_served, set_forwarded, get_served, get_forwarded;
} Cache;

static __thread Instance *creating;   /* the instance whose model is being constructed */

static void cache_free(Cache *k) {
    if (!k) return;
    free(k->shared);
    free(k->slot_of);
    free(k->is_input);
    free(k->stale);
    free(k->dep_start);
    free(k->dep_outputs);
    free(k);
}

static void cache_detach(Instance *c, const char *why) {
    cache_free(c->cache);
    c->cache = NULL;
    snprintf(c->cache_note, sizeof c->cache_note, "%s", why);
}

static int cache_slot(const Cache *k, uint32_t vr) { return vr < k->n_vr ? k->slot_of[vr] : -1; }

/* the table the adapter gives: n variables (vrs, is_input), n_deps pairs deps[2d] = output
 * slot, deps[2d + 1] = input slot it depends on directly; NULL with why[] when unusable */
static Cache *cache_new(size_t n, const uint32_t vrs[], const int32_t is_input[], size_t n_deps,
                        const int32_t deps[], char *why, size_t size) {
    if ((n && (!vrs || !is_input)) || (n_deps && !deps)) {
        snprintf(why, size, "the variable table given at attach is incomplete");
        return NULL;
    }
    size_t n_vr = 0;
    for (size_t i = 0; i < n; i++) {
        if (vrs[i] >= CACHE_MAX_VR) {
            snprintf(why, size, "value reference %u is too large for the cache", vrs[i]);
            return NULL;
        }
        if (vrs[i] + 1 > n_vr) n_vr = vrs[i] + 1;
    }
    for (size_t d = 0; d < n_deps; d++) {
        int32_t out = deps[2 * d], in = deps[2 * d + 1];
        if (out < 0 || in < 0 || (size_t)out >= n || (size_t)in >= n || is_input[out] || !is_input[in]) {
            snprintf(why, size, "dependency %zu (slot %d on slot %d) is not an output on an input", d, out, in);
            return NULL;
        }
    }
    Cache *k = calloc(1, sizeof *k);
    if (!k) goto out_of_memory;
    k->shared = calloc(1, sizeof(Shared) + n * sizeof(double));
    k->slot_of = malloc((n_vr ? n_vr : 1) * sizeof *k->slot_of);
    k->is_input = calloc(n ? n : 1, 1);
    k->stale = calloc(n ? n : 1, 1);
    k->dep_start = calloc(n + 1, sizeof *k->dep_start);
    k->dep_outputs = malloc((n_deps ? n_deps : 1) * sizeof *k->dep_outputs);
    if (!k->shared || !k->slot_of || !k->is_input || !k->stale || !k->dep_start || !k->dep_outputs) goto out_of_memory;
    k->n = n;
    k->n_vr = n_vr;
    k->shared->abi = CACHE_ABI;
    for (size_t v = 0; v < n_vr; v++) k->slot_of[v] = -1;
    for (size_t i = 0; i < n; i++) {
        if (k->slot_of[vrs[i]] >= 0) {
            snprintf(why, size, "value reference %u is given twice", vrs[i]);
            cache_free(k);
            return NULL;
        }
        k->slot_of[vrs[i]] = (int32_t)i;
        k->is_input[i] = is_input[i] != 0;
        k->n_inputs += k->is_input[i];
        k->stale[i] = !k->is_input[i];    /* no output is known until the model pushes */
    }
    size_t at = 0;                         /* the pairs grouped by input (tables are small) */
    for (size_t s = 0; s < n; s++) {
        k->dep_start[s] = at;
        for (size_t d = 0; d < n_deps; d++)
            if ((size_t)deps[2 * d + 1] == s) k->dep_outputs[at++] = deps[2 * d];
    }
    k->dep_start[n] = at;
    return k;
out_of_memory:
    cache_free(k);
    snprintf(why, size, "out of memory");
    return NULL;
}

/* before a call goes to the model: nothing here is known to be the model's any more */
static void cache_forwarding(Cache *k) {
    if (!k) return;
    k->valid = 0;
    k->shared->pushed = 0;
}

/* after it: valid again if the model pushed its values during the call */
static void cache_returned(Cache *k) {
    if (!k || !k->shared->pushed) return;
    int stale = !k->shared->outputs_fresh;
    for (size_t s = 0; s < k->n; s++) k->stale[s] = stale && !k->is_input[s];
    k->valid = 1;
}

/* fmi2SetReal/fmi3SetFloat64 of cached inputs only, while valid: served here (1) */
static int cache_set(Cache *k, const uint32_t vr[], size_t nvr, const double value[]) {
    if (!k) return 0;
    int servable = k->valid && (!nvr || (vr && value));
    for (size_t i = 0; servable && i < nvr; i++) {
        int s = cache_slot(k, vr[i]);
        servable = s >= 0 && k->is_input[s];
    }
    if (!servable) {
        k->set_forwarded++;
        return 0;
    }
    for (size_t i = 0; i < nvr; i++) {
        int s = cache_slot(k, vr[i]);
        double *stored = &k->shared->values[s];
        /* bitwise: -0.0 after 0.0, or another NaN, is a change the model must see */
        if (!memcmp(stored, &value[i], sizeof *stored)) continue;
        *stored = value[i];
        k->shared->pending = 1;
        for (size_t d = k->dep_start[s]; d < k->dep_start[s + 1]; d++) k->stale[k->dep_outputs[d]] = 1;
    }
    k->set_served++;
    return 1;
}

/* fmi2GetReal/fmi3GetFloat64 of cached variables, none a stale output, while valid: served here (1) */
static int cache_get(Cache *k, const uint32_t vr[], size_t nvr, double value[]) {
    if (!k) return 0;
    int servable = k->valid && (!nvr || (vr && value));
    for (size_t i = 0; servable && i < nvr; i++) {
        int s = cache_slot(k, vr[i]);
        servable = s >= 0 && !k->stale[s];
    }
    if (!servable) {   /* checked first: a forwarded call leaves value[] to the model alone */
        k->get_forwarded++;
        return 0;
    }
    for (size_t i = 0; i < nvr; i++) value[i] = k->shared->values[cache_slot(k, vr[i])];
    k->get_served++;
    return 1;
}

/* Called by the model's adapter while its constructor runs inside the instantiation or the
 * reset of this library (not an FMI function): the shared memory (struct Shared), or
 * NULL when no instance is being made here, the cache is switched off, or the table is
 * unusable (the reason is in fmuFrontEndCacheInfo). */
EXPORT void *fmuFrontEndCacheAttach(int32_t abi, size_t n, const uint32_t vrs[], const int32_t is_input[],
                                    size_t n_deps, const int32_t deps[]) {
    Instance *c = creating;
    if (!c) return NULL;
    creating = NULL;                       /* one attach per construction */
    const char *env = getenv(CACHE_ENV);
    if (env && !strcmp(env, "0")) {
        cache_detach(c, "switched off by $" CACHE_ENV "=0");
        return NULL;
    }
    if (abi != CACHE_ABI) {
        char why[128];
        snprintf(why, sizeof why, "the model's adapter expects cache layout %d, this front end has %d", abi, CACHE_ABI);
        cache_detach(c, why);
        return NULL;
    }
    char why[256] = "";
    Cache *k = cache_new(n, vrs, is_input, n_deps, deps, why, sizeof why);
    if (!k) {
        cache_detach(c, why);
        return NULL;
    }
    cache_free(c->cache);
    c->cache = k;
    c->cache_note[0] = '\0';
    return k->shared;
}

/* the value cache of an instance, as "key=value ..." (diagnostics and tests; not an FMI
 * function): attached=1 with variables, inputs, valid, pending, stale (outputs) and the
 * counters of the set and get calls of Float64 (Real) values served here and forwarded to the model; or
 * attached=0 and, last, reason=... */
EXPORT const char *fmuFrontEndCacheInfo(void *instance) {
    Instance *c = (Instance *)instance;
    if (!c) return "attached=0 reason=no instance";
    const Cache *k = c->cache;
    if (!k) {
        snprintf(c->cache_info, sizeof c->cache_info, "attached=0 reason=%s",
                 c->cache_note[0] ? c->cache_note
                                  : "the model attached no value cache (not this project's adapter, or it "
                                    "could not open this library by its path in the FMU)");
        return c->cache_info;
    }
    size_t stale = 0;
    for (size_t s = 0; s < k->n; s++) stale += k->stale[s];
    snprintf(c->cache_info, sizeof c->cache_info,
             "attached=1 variables=%zu inputs=%zu valid=%d pending=%d stale=%zu set_served=%llu "
             "set_forwarded=%llu get_served=%llu get_forwarded=%llu",
             k->n, k->n_inputs, k->valid, k->shared->pending, stale, k->set_served, k->set_forwarded,
             k->get_served, k->get_forwarded);
    return c->cache_info;
}

#endif /* WETCLUTCH_VALUE_CACHE_H */
