/*
 * python_loader.h -- what the FMI 2.0 and the FMI 3.0 C front ends share (fmu/shim/fmi2_front.c,
 * fmu/fmi3/front/fmi3_front.c): reading the record of the Python the FMU was built with, finding
 * and loading libpython, the search for the packages, and the exit-time order of the wrapped
 * library. Included once by each front end (after its ENV_FILE and FMI names, before its own
 * resources_dir, which it declares first).
 */
#ifndef WETCLUTCH_PYTHON_LOADER_H
#define WETCLUTCH_PYTHON_LOADER_H

/* ------------------------------------------------------------------ the Python C API used */
typedef struct {
    int (*Py_IsInitialized)(void);
    const char *(*Py_GetVersion)(void);
    void (*Py_InitializeEx)(int);
    void (*Py_SetPythonHome)(const wchar_t *);          /* deprecated in 3.11, still there */
    wchar_t *(*Py_DecodeLocale)(const char *, size_t *);
    int (*PyRun_SimpleStringFlags)(const char *, void *);
    void *(*PyEval_SaveThread)(void);
    void *(*PySys_GetObject)(const char *);
    const char *(*PyUnicode_AsUTF8)(void *);
    /* PEP 741 (Python 3.14+): used once Py_SetPythonHome is gone (announced for 3.15) */
    void *(*PyInitConfig_Create)(void);
    void (*PyInitConfig_Free)(void *);
    int (*PyInitConfig_SetStr)(void *, const char *, const char *);
    int (*PyInitConfig_SetInt)(void *, const char *, long long);
    int (*PyInitConfig_GetError)(void *, const char **);
    int (*Py_InitializeFromInitConfig)(void *);
} PyApi;

/* ------------------------------------------------------------------ process-wide state */
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static int ready;                  /* the interpreter and the wrapped library are usable */
static int broken;                 /* an interpreter was initialized here but is unusable */
static char failure[8192];         /* why not, once broken */
static char info[4096];            /* what the front end did (fmuShimInfo, debug log) */
static wchar_t *home_w;            /* kept alive: Py_SetPythonHome keeps the pointer */
static void *main_tstate;          /* never restored: the interpreter is never finalized */

typedef struct {
    char libpython[PATH_MAX];
    char home[2 * PATH_MAX + 2];
    char version[16];              /* "3.11" */
    char sitedirs[16384];          /* ':'-separated */
    char require[512];             /* ','-separated module names */
    int found;
} Record;

/* ------------------------------------------------------------------ small helpers */
static void append(char *buf, size_t size, const char *fmt, ...) {
    size_t n = strlen(buf);
    if (n + 1 >= size) return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf + n, size - n, fmt, ap);
    va_end(ap);
}

static int is_file(const char *path) {
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

/* the directory of this library (binaries/<platform>) and the model identifier (its stem) */
static int own_location(char *dir, size_t dir_size, char *stem, size_t stem_size) {
    Dl_info dl;
    if (!dladdr((void *)&own_location, &dl) || !dl.dli_fname) return 0;
    char path[PATH_MAX];
    if (!realpath(dl.dli_fname, path)) snprintf(path, sizeof path, "%s", dl.dli_fname);
    char *slash = strrchr(path, '/');
    const char *base = slash ? slash + 1 : path;
    snprintf(stem, stem_size, "%s", base);
    char *dot = strstr(stem, ".so");
    if (dot) *dot = '\0';
    if (slash) { *slash = '\0'; snprintf(dir, dir_size, "%s", path); }
    else snprintf(dir, dir_size, ".");
    return 1;
}


static void read_record(Record *rec, const char *resources, char *searched, size_t searched_size) {
    memset(rec, 0, sizeof *rec);
    char path[PATH_MAX + 64];
    snprintf(path, sizeof path, "%s/" ENV_FILE, resources);
    FILE *f = fopen(path, "r");
    if (!f) {
        append(searched, searched_size, "  - the build record %s: %s\n", path, "cannot be read");
        return;
    }
    rec->found = 1;
    char line[PATH_MAX + 64];
    while (fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = '\0';
        if (line[0] == '#' || !strchr(line, '=')) continue;
        char *value = strchr(line, '=');
        *value++ = '\0';
        if (!strcmp(line, "libpython")) snprintf(rec->libpython, sizeof rec->libpython, "%s", value);
        else if (!strcmp(line, "home")) snprintf(rec->home, sizeof rec->home, "%s", value);
        else if (!strcmp(line, "version")) snprintf(rec->version, sizeof rec->version, "%s", value);
        else if (!strcmp(line, "require")) snprintf(rec->require, sizeof rec->require, "%s", value);
        else if (!strcmp(line, "sitedir") && value[0]) {
            if (rec->sitedirs[0]) append(rec->sitedirs, sizeof rec->sitedirs, ":");
            append(rec->sitedirs, sizeof rec->sitedirs, "%s", value);
        }
    }
    fclose(f);
}

static int resolve_api(void *handle, PyApi *api) {
    memset(api, 0, sizeof *api);
#define SYM(name) *(void **)(&api->name) = dlsym(handle, #name)
    SYM(Py_IsInitialized); SYM(Py_GetVersion); SYM(Py_InitializeEx); SYM(Py_SetPythonHome);
    SYM(Py_DecodeLocale); SYM(PyRun_SimpleStringFlags); SYM(PyEval_SaveThread);
    SYM(PySys_GetObject); SYM(PyUnicode_AsUTF8);
    SYM(PyInitConfig_Create); SYM(PyInitConfig_Free); SYM(PyInitConfig_SetStr);
    SYM(PyInitConfig_SetInt); SYM(PyInitConfig_GetError); SYM(Py_InitializeFromInitConfig);
#undef SYM
    return api->Py_IsInitialized && api->Py_GetVersion && api->Py_InitializeEx &&
           api->Py_DecodeLocale && api->PyRun_SimpleStringFlags && api->PyEval_SaveThread &&
           api->PySys_GetObject && api->PyUnicode_AsUTF8;
}

/* "3.11" from Py_GetVersion() ("3.11.7 (main, ...) [GCC ...]"); minor or -1 */
static int version_of(const PyApi *api, char *out, size_t size) {
    int major = 0, minor = -1;
    if (sscanf(api->Py_GetVersion(), "%d.%d", &major, &minor) != 2 || major != 3) return -1;
    snprintf(out, size, "%d.%d", major, minor);
    return minor;
}

/* try one libpython; on success *handle and *api are set */
static int try_library(const char *name, void **handle, PyApi *api, char *searched, size_t size) {
    void *h = dlopen(name, RTLD_NOW | RTLD_GLOBAL);
    if (!h) {
        const char *err = dlerror();
        append(searched, size, "  - %s: %s\n", name, err ? err : "cannot be loaded");
        return 0;
    }
    char ver[16];
    if (!resolve_api(h, api)) {
        append(searched, size, "  - %s: not a libpython (Python C API symbols missing)\n", name);
        dlclose(h);
        return 0;
    }
    int minor = version_of(api, ver, sizeof ver);
    if (minor < MIN_MINOR) {
        append(searched, size, "  - %s: Python %s is too old (3.%d or newer is needed)\n", name,
               api->Py_GetVersion(), MIN_MINOR);
        dlclose(h);
        return 0;
    }
    *handle = h;
    return 1;
}

/* a prefix (home) above a libpython: <prefix>/lib/python3.X/os.py */
static int home_above(const char *lib, const char *ver, char *home, size_t size) {
    char path[PATH_MAX];
    if (!realpath(lib, path)) return 0;
    for (int up = 0; up < 4; up++) {
        char *slash = strrchr(path, '/');
        if (!slash || slash == path) break;
        *slash = '\0';
        char probe[PATH_MAX + 64];
        snprintf(probe, sizeof probe, "%s/lib/python%s/os.py", path, ver);
        if (is_file(probe)) { snprintf(home, size, "%s", path); return 1; }
    }
    return 0;
}

/* the file a loaded library came from (for a soname found by the loader) */
static void loaded_path(void *symbol, char *out, size_t size) {
    Dl_info dl;
    if (symbol && dladdr(symbol, &dl) && dl.dli_fname) snprintf(out, size, "%s", dl.dli_fname);
}

static int find_library(const Record *rec, void **handle, PyApi *api, char *lib_used, size_t lib_size,
                        char *searched, size_t size) {
    const char *env = getenv(ENV_LIBPYTHON);
    if (env && env[0]) {
        append(searched, size, "  - $" ENV_LIBPYTHON " = %s (when it is set nothing else is tried)\n", env);
        if (try_library(env, handle, api, searched, size)) { snprintf(lib_used, lib_size, "%s", env); return 1; }
        return 0;
    }
    append(searched, size, "  - $" ENV_LIBPYTHON ": not set\n");
    if (rec->libpython[0]) {
        if (try_library(rec->libpython, handle, api, searched, size)) {
            snprintf(lib_used, lib_size, "%s", rec->libpython);
            return 1;
        }
    } else if (rec->found) {
        append(searched, size, "  - the build record names no shared libpython (the building Python "
                               "was statically linked)\n");
    }
    /* sonames through the dynamic loader: the recorded version first */
    char soname[64];
    if (rec->version[0]) {
        snprintf(soname, sizeof soname, "libpython%s.so.1.0", rec->version);
        if (try_library(soname, handle, api, searched, size)) {
            loaded_path((void *)api->Py_GetVersion, lib_used, lib_size);
            return 1;
        }
    }
    for (int minor = 14; minor >= MIN_MINOR; minor--) {
        char ver[16];
        snprintf(ver, sizeof ver, "3.%d", minor);
        if (!strcmp(ver, rec->version)) continue;
        snprintf(soname, sizeof soname, "libpython%s.so.1.0", ver);
        if (try_library(soname, handle, api, searched, size)) {
            loaded_path((void *)api->Py_GetVersion, lib_used, lib_size);
            return 1;
        }
    }
    /* next to the python3 executables on PATH */
    const char *path_env = getenv("PATH");
    char *paths = strdup(path_env ? path_env : "");
    int any_python = 0;
    for (char *save = NULL, *d = strtok_r(paths, ":", &save); d; d = strtok_r(NULL, ":", &save)) {
        const char *names[] = {"python3", "python3.14", "python3.13", "python3.12", "python3.11"};
        for (size_t i = 0; i < sizeof names / sizeof *names; i++) {
            char exe[PATH_MAX + 32], real[PATH_MAX];
            snprintf(exe, sizeof exe, "%s/%s", d, names[i]);
            if (!is_file(exe) || access(exe, X_OK) || !realpath(exe, real)) continue;
            char *slash = strrchr(real, '/');
            if (!slash) continue;
            *slash = '\0';               /* <prefix>/bin */
            slash = strrchr(real, '/');
            if (!slash) continue;
            *slash = '\0';               /* <prefix> */
            int found_lib = 0;
            for (int minor = 14; minor >= MIN_MINOR; minor--) {
                char lib[PATH_MAX + 64];
                snprintf(lib, sizeof lib, "%s/lib/libpython3.%d.so.1.0", real, minor);
                if (!is_file(lib)) continue;
                found_lib = 1;
                any_python = 1;
                if (try_library(lib, handle, api, searched, size)) {
                    snprintf(lib_used, lib_size, "%s", lib);
                    free(paths);
                    return 1;
                }
            }
            if (!found_lib) {
                any_python = 1;
                append(searched, size, "  - %s (prefix %s): no lib/libpython3.X.so.1.0 beside it "
                                       "(a statically linked Python?)\n", exe, real);
            }
        }
    }
    free(paths);
    if (!any_python) append(searched, size, "  - python3 on PATH: none found\n");
    return 0;
}

/* bytes literal b'\x..\x..' of a string: safe to embed in Python source */
static void py_bytes(char *out, size_t size, const char *s) {
    append(out, size, "b'");
    for (const unsigned char *p = (const unsigned char *)s; *p; p++) append(out, size, "\\x%02x", *p);
    append(out, size, "'");
}

static void add_dirs(char *script, size_t size, const char *dirs) {
    char *copy = strdup(dirs ? dirs : "");
    for (char *save = NULL, *d = strtok_r(copy, ":", &save); d; d = strtok_r(NULL, ":", &save)) {
        py_bytes(script, size, d);
        append(script, size, ", ");
    }
    free(copy);
}

static const char SETUP_HEAD[] =
    "def _fmu_front_end_setup(dirs, required):\n"
    "    import os, site, sys\n"
    "    before = list(sys.path)\n"
    "    for d in dirs:\n"
    "        if os.path.isdir(d) and d not in sys.path:\n"
    "            site.addsitedir(d)\n"
    "    added = [p for p in sys.path if p not in before]\n"
    "    kept = [p for p in sys.path if p in before]\n"
    "    at = next((i for i, p in enumerate(kept)\n"
    "               if os.path.basename(p.rstrip('/')) in ('site-packages', 'dist-packages')), len(kept))\n"
    "    sys.path[:] = kept[:at] + added + kept[at:]\n"
    "    for name in required:\n"
    "        try:\n"
    "            __import__(name)\n"
    "        except BaseException as exc:\n"
    "            return f'{name} does not import: {type(exc).__name__}: {exc}; sys.path = {sys.path}'\n"
    "    return ''\n"
    "import sys as _fmu_sys\n"
    "import os as _fmu_os\n"
    "_fmu_sys._fmu_front_end_status = 'setup failed'\n"
    "_fmu_sys._fmu_front_end_status = _fmu_front_end_setup(\n"
    "    [_fmu_os.fsdecode(b) for b in (";

static const char SETUP_TAIL[] =
    "del _fmu_front_end_setup, _fmu_sys, _fmu_os\n";

/* initialize the interpreter of *api; 0 with failure[] set when it is not usable */
static int initialize(const PyApi *api, const Record *rec, const char *lib, const char *ver) {
    char home[sizeof rec->home] = "", why_home[256] = "";
    const char *env_home = getenv(ENV_HOME);
    if (env_home && env_home[0]) {
        snprintf(home, sizeof home, "%s", env_home);
        snprintf(why_home, sizeof why_home, "$" ENV_HOME);
    } else if (rec->home[0] && rec->libpython[0] && !strcmp(lib, rec->libpython)) {
        snprintf(home, sizeof home, "%s", rec->home);
        snprintf(why_home, sizeof why_home, "the build record");
    } else if (home_above(lib, ver, home, sizeof home)) {
        snprintf(why_home, sizeof why_home, "found above %s", lib);
    }
    /* a wrong home makes Py_Initialize abort the process: check the standard library first */
    char prefix[sizeof home], probe[sizeof home + 64];
    snprintf(prefix, sizeof prefix, "%s", home);
    char *colon = strchr(prefix, ':');
    if (colon) *colon = '\0';
    snprintf(probe, sizeof probe, "%s/lib/python%s/os.py", prefix, ver);
    if (!home[0] || !is_file(probe)) {
        if (home[0])
            snprintf(failure, sizeof failure,
                     "the Python %s library %s was loaded, but its standard library is not at %s "
                     "(home %s from %s); set $" ENV_HOME " to that Python's prefix (the directory "
                     "holding lib/python%s/)", ver, lib, probe, home, why_home, ver);
        else
            snprintf(failure, sizeof failure,
                     "the Python %s library %s was loaded, but no home is recorded for it and no "
                     "lib/python%s/os.py was found above it; set $" ENV_HOME " to that Python's "
                     "prefix", ver, lib, ver);
        return 0;
    }

    int recorded_matches = rec->version[0] && !strcmp(rec->version, ver);
    if (!api->Py_SetPythonHome && api->Py_InitializeFromInitConfig && api->PyInitConfig_Create) {
        void *config = api->PyInitConfig_Create();
        if (!config || api->PyInitConfig_SetStr(config, "home", home) < 0 ||
            api->PyInitConfig_SetInt(config, "install_signal_handlers", 0) < 0 ||
            api->Py_InitializeFromInitConfig(config) < 0) {
            const char *err = "unknown error";
            if (config && api->PyInitConfig_GetError) api->PyInitConfig_GetError(config, &err);
            snprintf(failure, sizeof failure, "Python %s (%s) failed to initialize with home %s: %s",
                     ver, lib, home, err);
            if (config) api->PyInitConfig_Free(config);
            return 0;
        }
        api->PyInitConfig_Free(config);
    } else {
        if (api->Py_SetPythonHome) {
            home_w = api->Py_DecodeLocale(home, NULL);
            if (home_w) api->Py_SetPythonHome(home_w);
        }
        api->Py_InitializeEx(0);
    }

    static char script[65536];
    script[0] = '\0';
    append(script, sizeof script, "%s", SETUP_HEAD);
    add_dirs(script, sizeof script, getenv(ENV_PATH));
    if (recorded_matches) add_dirs(script, sizeof script, rec->sitedirs);
    append(script, sizeof script, ")],\n    [");
    char *req = strdup(rec->found ? rec->require : "numpy,scipy");
    for (char *save = NULL, *m = strtok_r(req, ",", &save); m; m = strtok_r(NULL, ",", &save)) {
        py_bytes(script, sizeof script, m);
        append(script, sizeof script, ".decode(), ");
    }
    free(req);
    append(script, sizeof script, "])\n%s", SETUP_TAIL);

    int rc = api->PyRun_SimpleStringFlags(script, NULL);
    const char *status = NULL;
    void *obj = api->PySys_GetObject("_fmu_front_end_status");
    if (obj) status = api->PyUnicode_AsUTF8(obj);
    int ok = rc == 0 && status && !status[0];
    if (!ok)
        snprintf(failure, sizeof failure, "Python %s (%s, home %s) was initialized but is not usable: %s",
                 ver, lib, home, status && status[0] ? status : "the setup script failed (see stderr)");
    append(info, sizeof info, "initialized Python %s from %s, home %s (%s)%s%s", ver, lib, home,
           why_home, recorded_matches ? ", recorded site directories added" : "",
           recorded_matches ? "" : ", recorded site directories skipped (other Python version)");
    main_tstate = api->PyEval_SaveThread();  /* release the GIL; never finalized */
    return ok;
}

/* pythonfmu 0.7 and pythonfmu3 0.3 keep their interpreter state in a static shared_ptr that two
 * exit-time routines release: its C++ destructor (an exit handler) and finalizePythonInterpreter (a
 * library destructor, run later by _dl_fini), which then releases the freed block again and
 * corrupts the heap of a host that exits without dlclose. Calling finalizePythonInterpreter
 * first (an exit handler registered after the library's, so it runs before it) empties the
 * shared_ptr, and both later releases see nothing. It does not finalize an interpreter
 * that the library did not initialize (and with these front ends it never does). */
static void (*inner_finalize)(void);
static void release_inner_state(void) {
    if (inner_finalize) inner_finalize();
}


/* Loading the wrapped library and making Python ready. The includer defines LOADER_LIBRARY (its
 * name in messages), LOADER_INNER (its file name suffix), LOADER_PLATFORM (its folder under
 * binaries/), LOADER_CALLS (the prefix of the calls forwarded to it) and LOADER_RESOLVE_INNER
 * (statements resolving `inner` from `inner_handle`, with `path`, `err` and `size` in scope, that
 * return 0 on a missing function), and has inner_handle, inner_finalize, release_inner_state,
 * info, failure, lock, ready, broken, append and read_variables. */
static int load_inner(const char *resources, char *err, size_t size) {
    char dir[PATH_MAX], stem[256], path[2 * PATH_MAX + 300];
    if (!own_location(dir, sizeof dir, stem, sizeof stem)) {
        snprintf(err, size, "cannot locate the FMU's own library (dladdr failed)");
        return 0;
    }
    snprintf(path, sizeof path, "%s/%s" LOADER_INNER, dir, stem);
    if (!is_file(path)) /* a host that copied our library alone: the one in the FMU */
        snprintf(path, sizeof path, "%s/../binaries/" LOADER_PLATFORM "/%s" LOADER_INNER, resources, stem);
    inner_handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!inner_handle) {
        const char *e = dlerror();
        snprintf(err, size, "cannot load " LOADER_LIBRARY "'s library %s: %s", path, e ? e : "unknown error");
        return 0;
    }
    LOADER_RESOLVE_INNER
    *(void **)(&inner_finalize) = dlsym(inner_handle, "finalizePythonInterpreter");
    if (inner_finalize) atexit(release_inner_state);
    append(info, sizeof info, "; " LOADER_CALLS " calls go to %s", path);
    return 1;
}

/* make Python and the wrapped library usable; 0 with failure[] set when not */
static int ensure_ready(const char *resource_uri) {
    pthread_mutex_lock(&lock);
    if (ready || broken) goto done;
    info[0] = '\0';
    failure[0] = '\0';
    char searched[8192] = "";
    Record rec;
    char resources[PATH_MAX + 64];
    resources_dir(resource_uri, resources, sizeof resources);
    read_record(&rec, resources, searched, sizeof searched);
    PyApi api;
    char ver[16] = "?";
    int usable = 0;

    void *running = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (running && resolve_api(RTLD_DEFAULT, &api)) {
        version_of(&api, ver, sizeof ver);
        if (api.Py_IsInitialized()) {
            snprintf(info, sizeof info, "reusing the running Python %s interpreter of the process", ver);
            usable = 1;
        } else {
            /* the process links a libpython but has not initialized it: initialize that one */
            char lib[PATH_MAX] = "the process's libpython";
            loaded_path((void *)api.Py_GetVersion, lib, sizeof lib);
            usable = initialize(&api, &rec, lib, ver);
            if (!usable) broken = 1;
        }
    } else {
        void *handle = NULL;
        char lib[PATH_MAX] = "";
        if (find_library(&rec, &handle, &api, lib, sizeof lib, searched, sizeof searched)) {
            version_of(&api, ver, sizeof ver);
            if (api.Py_IsInitialized()) {
                snprintf(info, sizeof info, "reusing the running Python %s interpreter of %s", ver, lib);
                usable = 1;
            } else {
                usable = initialize(&api, &rec, lib, ver);
                if (!usable) broken = 1;
            }
        } else {
            snprintf(failure, sizeof failure,
                     "no usable Python found. This FMU runs its model in Python (3.%d or newer, with a "
                     "shared libpython and numpy/scipy). Searched:\n%s"
                     "Install a Python with a shared libpython (e.g. Debian: apt-get install libpython3.11, "
                     "or a Python built with --enable-shared) or set $" ENV_LIBPYTHON " to the path of "
                     "libpython3.X.so.1.0 (and $" ENV_HOME " / $" ENV_PATH " if needed).",
                     MIN_MINOR, searched);
        }
    }
    if (usable) {
        char err[PATH_MAX + 512];
        if (load_inner(resources, err, sizeof err)) {
            read_variables(resources);
            ready = 1;
        }
        else { snprintf(failure, sizeof failure, "%s", err); broken = 1; }
    }
done:
    pthread_mutex_unlock(&lock);
    return ready;
}

#endif /* WETCLUTCH_PYTHON_LOADER_H */
