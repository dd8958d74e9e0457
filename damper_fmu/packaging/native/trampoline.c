/*
 * A pythonfmu FMU's binary (Linux; the ParticleDamper and the Structure FMU):
 * find a CPython at run time, then forward every fmi2 call to pythonfmu's
 * export library.
 *
 * pythonfmu's export library (shipped beside this file as NOPD_EXPORT_LIB)
 * uses only CPython's stable functions but leaves them unresolved: it works
 * inside a Python process, while a C or C++ importer would need LD_PRELOAD.
 * This trampoline has no dependency on any libpython. At the first
 * fmi2Instantiate it
 *   1. uses the interpreter already loaded in the process, if there is one
 *      (a Python importer such as fmpy: nothing else is loaded);
 *   2. otherwise loads, with RTLD_GLOBAL, the first CPython >= 3.9 it finds,
 *      in this order: the NOPD_PYTHON environment variable (a libpython or a
 *      python executable), the build interpreter if it still exists,
 *      `python3` on PATH (asked for its library and home), the standard
 *      sonames libpython3.13.so.1.0 ... libpython3.9.so.1.0; and sets the
 *      interpreter's home to that installation, so that the embedded
 *      interpreter never mixes one Python's library with another's standard
 *      library;
 *   3. loads the export library and looks up its fmi2 functions.
 * If no Python is found, fmi2Instantiate logs through the importer's logger
 * everything it tried and returns NULL; every other call returns fmi2Error.
 * It never aborts the importer.
 *
 * Compiled by damper_fmu/build.py with
 *   NOPD_BUILD_LIBPYTHON, NOPD_BUILD_HOME  the build interpreter ("" if none)
 *   NOPD_MODEL                             the model's name, for the messages
 *   NOPD_EXPORT_LIB                        the export library's file name
 *   NOPD_FINALIZE_OFFSET                   the address of the export library's
 *                                          finalizePythonInterpreter (0: none)
 * and a header (-include) that defines NOPD_HAVE_BOUNDS and the model
 * description's min/max of every settable Real and Integer (see "ranges").
 *
 * The ranges. An importer that sets a value outside the min/max of the
 * model description gets fmi2Error from fmi2SetReal or fmi2SetInteger, with
 * an error-level log message naming the variable, its value and the range.
 * The value is still passed on, so that the model's own check in
 * fmi2ExitInitializationMode fails as it always did (damper-model.md: for an
 * importer that carries on regardless), never silently with the old value.
 *
 * The FMU state. fmi2GetFMUstate ... fmi2DeSerializeFMUstate are forwarded with
 * the checks pythonfmu lacks (see "the FMU state" at the end).
 *
 * The exit of the importer. pythonfmu 0.7.0 keeps its interpreter state in
 * a static std::shared_ptr and resets it again in a destructor function,
 * finalizePythonInterpreter. At exit() the C++ static destructors run first
 * (they are exit handlers) and the destructor functions after them (_dl_fini),
 * so that reset reads and decrements a freed control block: a write into the
 * heap after free, which valgrind shows in every importer that instantiated the
 * FMU and which now and then aborts the process ("corrupted double-linked
 * list"). The export library is never unloaded (its C++ unique symbols make it
 * NODELETE), so this trampoline pins itself too and, from an exit handler
 * registered after the export library's static destructors (so it runs before
 * them), calls finalizePythonInterpreter first: the later static destructor
 * and the second reset then find an empty pointer. Unloading the FMU keeps
 * both libraries, and the interpreter the export library started, until exit:
 * a reloaded FMU uses them again.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <link.h>
#include <pthread.h>
#include <spawn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <wchar.h>

#ifndef NOPD_BUILD_LIBPYTHON
#define NOPD_BUILD_LIBPYTHON ""
#endif
#ifndef NOPD_BUILD_HOME
#define NOPD_BUILD_HOME ""
#endif
#ifndef NOPD_MODEL
#define NOPD_MODEL "ParticleDamper"
#endif
#ifndef NOPD_EXPORT_LIB
#define NOPD_EXPORT_LIB "libnopd_pythonfmu.so"
#endif
#ifndef NOPD_FINALIZE_OFFSET
#define NOPD_FINALIZE_OFFSET 0
#endif

#define EXPORT __attribute__((visibility("default")))
#define NOPD_PATH 4096

/* ---- FMI 2.0 types (as fmi2TypesPlatform.h and fmi2FunctionTypes.h define them) ---- */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum {
    fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated
} fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status,
                                   fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

/* ---- what was tried, for the log ---- */
static char g_tried[16384];

static void tried(const char *fmt, ...)
{
    size_t used = strlen(g_tried);
    if (used + 2 >= sizeof g_tried) return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(g_tried + used, sizeof g_tried - used - 1, fmt, ap);
    va_end(ap);
    strncat(g_tried, "; ", sizeof g_tried - strlen(g_tried) - 1);
}

/* ---- loading Python ---- */
typedef const char *(*version_fn)(void);
typedef void (*set_home_fn)(const wchar_t *);

static char g_python[NOPD_PATH];             /* the library in use, for the log */

static int is_file(const char *path) { struct stat st; return stat(path, &st) == 0 && S_ISREG(st.st_mode); }
static int is_dir(const char *path) { struct stat st; return stat(path, &st) == 0 && S_ISDIR(st.st_mode); }

/* "3.12.1 (main, ...)" -> 312; 0 if it cannot be read */
static int version_of(void *lib)
{
    version_fn get = (version_fn)dlsym(lib, "Py_GetVersion");
    int major = 0, minor = 0;
    if (get == NULL || sscanf(get(), "%d.%d", &major, &minor) != 2) return 0;
    return 100 * major + minor;
}

/* The installation prefix above a libpython: the nearest of its parent
 * folders that holds lib/pythonX.Y/os.py (the standard library). */
static int home_of(const char *libpath, int version, char *home, size_t size)
{
    char dir[NOPD_PATH], probe[NOPD_PATH + 64];
    snprintf(dir, sizeof dir, "%s", libpath);
    for (int up = 0; up < 4; ++up) {
        char *slash = strrchr(dir, '/');
        if (slash == NULL || slash == dir) return 0;
        *slash = '\0';
        snprintf(probe, sizeof probe, "%s/lib/python%d.%d/os.py", dir, version / 100,
                 version % 100);
        if (is_file(probe)) { snprintf(home, size, "%s", dir); return 1; }
    }
    return 0;
}

static void set_home(void *lib, const char *home)
{
    set_home_fn set = (set_home_fn)dlsym(lib, "Py_SetPythonHome");
    /* CPython may keep the pointer, beyond an unload of this library: heap, never freed */
    size_t n = strlen(home) + 1;
    wchar_t *wide = malloc(n * sizeof(wchar_t));
    if (set != NULL && wide != NULL && mbstowcs(wide, home, n) != (size_t)-1) {
        set(wide);
    } else {
        free(wide);
        setenv("PYTHONHOME", home, 1);    /* a Python without the legacy call */
    }
}

/* Load the libpython at `path` (global symbols), >= 3.9, and set its home
 * (`home`, or found from the library's location). 1 on success. */
static int try_library(const char *what, const char *path, const char *home)
{
    void *lib = dlopen(path, RTLD_NOW | RTLD_GLOBAL);
    if (lib == NULL) { tried("%s %s: %s", what, path, dlerror()); return 0; }
    int version = version_of(lib);
    if (version < 309) {
        tried("%s %s: CPython %d.%d, needs >= 3.9", what, path, version / 100, version % 100);
        dlclose(lib);
        return 0;
    }
    char found[NOPD_PATH] = "";
    struct link_map *map = NULL;
    if (dlinfo(lib, RTLD_DI_LINKMAP, &map) == 0 && map != NULL && map->l_name != NULL)
        snprintf(g_python, sizeof g_python, "%s", map->l_name);
    else
        snprintf(g_python, sizeof g_python, "%s", path);
    if (home == NULL || home[0] == '\0') {
        if (!home_of(g_python, version, found, sizeof found)) {
            tried("%s %s: no standard library found above it", what, g_python);
            dlclose(lib);   /* never initialised: unload it, so only one stays global */
            return 0;
        }
        home = found;
    }
    set_home(lib, home);
    return 1;
}

/* Ask a python executable for its shared library and home, then load it. */
static int try_executable(const char *what, const char *exe)
{
    static const char probe[] =
        "import sys\n"
        "try:\n"
        "    import sysconfig\n"
        "    v = sysconfig.get_config_var\n"
        "    lib = (v('LIBDIR') or '') + '/' + (v('INSTSONAME') or v('LDLIBRARY') or '')\n"
        "    shared = int(v('Py_ENABLE_SHARED') or 0)\n"
        "except Exception:\n"
        "    lib, shared = '', 0\n"
        "p = getattr(sys, 'base_prefix', sys.prefix)\n"
        "e = getattr(sys, 'base_exec_prefix', sys.exec_prefix)\n"
        "sys.stdout.write('%d\\n%d\\n%s\\n%s\\n' % (sys.version_info[0] * 100 +"
        " sys.version_info[1], shared, lib, p if p == e else p + ':' + e))\n";
    char *argv[] = {(char *)exe, "-I", "-S", "-c", (char *)probe, NULL};
    int out[2];
    if (pipe(out) != 0) { tried("%s %s: no pipe", what, exe); return 0; }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, out[1], 1);
    posix_spawn_file_actions_addclose(&actions, out[0]);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", 0, 0);
    extern char **environ;
    pid_t pid;
    int rc = posix_spawnp(&pid, exe, &actions, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    close(out[1]);
    if (rc != 0) { close(out[0]); tried("%s %s: cannot run it (%s)", what, exe, strerror(rc)); return 0; }
    char text[4 * NOPD_PATH] = "";
    size_t used = 0;
    ssize_t got;
    while (used + 1 < sizeof text && (got = read(out[0], text + used, sizeof text - used - 1)) > 0)
        used += (size_t)got;
    text[used] = '\0';
    close(out[0]);
    int status = 0;
    waitpid(pid, &status, 0);
    int version = 0, shared = 0;
    char lib[NOPD_PATH] = "", home[2 * NOPD_PATH + 2] = "";
    char *line2 = strchr(text, '\n'), *line3 = NULL, *line4 = NULL;
    if (line2) { line3 = strchr(line2 + 1, '\n'); }
    if (line3) { line4 = strchr(line3 + 1, '\n'); }
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || sscanf(text, "%d", &version) != 1
            || !line2 || !line3 || !line4) {
        tried("%s %s: did not answer as a Python", what, exe);
        return 0;
    }
    sscanf(line2 + 1, "%d", &shared);
    snprintf(lib, sizeof lib, "%.*s", (int)(line4 - line3 - 1), line3 + 1);
    snprintf(home, sizeof home, "%s", line4 + 1);
    home[strcspn(home, "\n")] = '\0';
    if (version < 309) {
        tried("%s %s: Python %d.%d, needs >= 3.9", what, exe, version / 100, version % 100);
        return 0;
    }
    if (!shared || !is_file(lib)) {
        tried("%s %s: Python %d.%d has no shared libpython (%s)", what, exe, version / 100,
              version % 100, lib);
        return 0;
    }
    return try_library(what, lib, home);
}

static int find_python(void)
{
    const char *chosen = getenv("NOPD_PYTHON");
    if (chosen != NULL && chosen[0] != '\0') {
        const char *base = strrchr(chosen, '/');
        base = base ? base + 1 : chosen;
        if (strncmp(base, "libpython", 9) == 0 ? try_library("NOPD_PYTHON", chosen, NULL)
                                               : try_executable("NOPD_PYTHON", chosen))
            return 1;
    } else {
        tried("NOPD_PYTHON: not set");
    }
    if (NOPD_BUILD_LIBPYTHON[0] != '\0' && is_file(NOPD_BUILD_LIBPYTHON)
            && is_dir(NOPD_BUILD_HOME)) {
        if (try_library("the build interpreter", NOPD_BUILD_LIBPYTHON, NOPD_BUILD_HOME))
            return 1;
    } else {
        tried("the build interpreter %s: gone", NOPD_BUILD_LIBPYTHON[0] ? NOPD_BUILD_LIBPYTHON
                                                                       : "(none)");
    }
    if (try_executable("python3 on PATH:", "python3")) return 1;
    char soname[64];
    for (int minor = 13; minor >= 9; --minor) {
        snprintf(soname, sizeof soname, "libpython3.%d.so.1.0", minor);
        if (try_library("soname", soname, NULL)) return 1;
    }
    return 0;
}

/* ---- ranges ---- */
#ifndef NOPD_HAVE_BOUNDS
typedef struct { fmi2ValueReference vr; double lo, hi; const char *name; } nopd_bound;
static const nopd_bound nopd_real_bounds[1] = {{0, 0.0, 0.0, NULL}};
static const nopd_bound nopd_integer_bounds[1] = {{0, 0.0, 0.0, NULL}};
#define NOPD_N_REAL 0
#define NOPD_N_INTEGER 0
#endif

static const nopd_bound *bound_of(const nopd_bound *table, size_t n, fmi2ValueReference vr)
{
    for (size_t i = 0; i < n; ++i)
        if (table[i].vr == vr) return &table[i];
    return NULL;
}

/* Each live instance's callbacks and name, for the range messages, and its relay:
 * the callbacks pythonfmu is given, whose logger passes every message on to the
 * importer's and notes a refused FMU state (see "the FMU state"). */
typedef struct {
    fmi2CallbackFunctions mine;            /* given to pythonfmu */
    const fmi2CallbackFunctions *theirs;   /* the importer's */
    volatile int refused;                  /* a state refusal logged in this call */
} nopd_relay;
typedef struct {
    fmi2Component c;
    const fmi2CallbackFunctions *f;
    nopd_relay *relay;
    char name[128];
} nopd_instance;
#define NOPD_INSTANCES 1024
static nopd_instance g_instances[NOPD_INSTANCES];
static pthread_mutex_t g_instances_lock = PTHREAD_MUTEX_INITIALIZER;

static void remember(fmi2Component c, const fmi2CallbackFunctions *f, nopd_relay *relay,
                     fmi2String name)
{
    pthread_mutex_lock(&g_instances_lock);
    for (size_t i = 0; i < NOPD_INSTANCES; ++i) {
        if (g_instances[i].c == NULL) {
            g_instances[i].c = c;
            g_instances[i].f = f;
            g_instances[i].relay = relay;
            snprintf(g_instances[i].name, sizeof g_instances[i].name, "%s", name ? name : "");
            break;
        }
    }
    pthread_mutex_unlock(&g_instances_lock);
}

/* Forgets c; returns its relay (to be freed once pythonfmu has let the instance go). */
static nopd_relay *forget(fmi2Component c)
{
    nopd_relay *relay = NULL;
    pthread_mutex_lock(&g_instances_lock);
    for (size_t i = 0; i < NOPD_INSTANCES; ++i)
        if (g_instances[i].c == c) {
            g_instances[i].c = NULL;
            relay = g_instances[i].relay;
            g_instances[i].relay = NULL;
        }
    pthread_mutex_unlock(&g_instances_lock);
    return relay;
}

static nopd_relay *relay_of(fmi2Component c)
{
    nopd_relay *relay = NULL;
    pthread_mutex_lock(&g_instances_lock);
    for (size_t i = 0; i < NOPD_INSTANCES; ++i)
        if (g_instances[i].c == c) relay = g_instances[i].relay;
    pthread_mutex_unlock(&g_instances_lock);
    return relay;
}

/* ``text`` with every '%' doubled into ``out`` (``size`` bytes, cut short to fit):
 * an importer's logger takes its message as a printf format. */
static void escape_percent(const char *text, char *out, size_t size)
{
    size_t j = 0;
    for (size_t i = 0; text[i] != '\0' && j + 2 < size; ++i) {
        if (text[i] == '%') out[j++] = '%';
        out[j++] = text[i];
    }
    out[j] = '\0';
}

/* The text the Python side logs when it refuses a state (component/state.py). */
#define NOPD_STATE_REFUSED "fmi2SetFMUstate"

/* pythonfmu's logger calls: formatted, then passed on to the importer's logger. */
static void relay_log(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                      fmi2String category, fmi2String message, ...)
{
    nopd_relay *relay = (nopd_relay *)env;
    char text[8192], escaped[2 * sizeof text];
    va_list ap;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message ? message : "", ap);
    va_end(ap);
    if (status == fmi2Error && strstr(text, NOPD_STATE_REFUSED) != NULL) relay->refused = 1;
    escape_percent(text, escaped, sizeof escaped);
    relay->theirs->logger(relay->theirs->componentEnvironment, name, status, category,
                          escaped);
}

static void log_for(fmi2Component c, fmi2Status status, const char *message);

/* fmi2OK, or fmi2Error (logged) if a value is outside its min/max or not a number. */
static fmi2Status check_range(fmi2Component c, const nopd_bound *table, size_t n_table,
                              const fmi2ValueReference v[], size_t n, const double x[],
                              int integer)
{
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < n && n_table > 0; ++i) {
        const nopd_bound *b = bound_of(table, n_table, v[i]);
        if (b == NULL || (x[i] >= b->lo && x[i] <= b->hi)) continue;
        char message[512];
        if (integer)
            snprintf(message, sizeof message, NOPD_MODEL " FMU: %s = %.0f: outside its range "
                     "[%.0f, %.0f] (the model description's min and max)", b->name, x[i],
                     b->lo, b->hi);
        else
            snprintf(message, sizeof message, NOPD_MODEL " FMU: %s = %.17g: outside its range "
                     "[%.17g, %.17g] (the model description's min and max)", b->name, x[i],
                     b->lo, b->hi);
        log_for(c, fmi2Error, message);
        status = fmi2Error;
    }
    return status;
}

/* ---- forwarding ---- */
#define NOPD_CHECKED(X) \
    X(fmi2SetReal, (fmi2Component c, const fmi2ValueReference v[], size_t n, const fmi2Real x[]), (c, v, n, x)) \
    X(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference v[], size_t n, const fmi2Integer x[]), (c, v, n, x))
#define NOPD_STATE(X) \
    X(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s)) \
    X(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate s), (c, s)) \
    X(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s)) \
    X(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t *n), (c, s, n)) \
    X(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n), (c, s, b, n)) \
    X(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s), (c, b, n, s))
#define NOPD_FORWARDED(X) \
    X(fmi2SetDebugLogging, (fmi2Component c, fmi2Boolean a, size_t n, const fmi2String b[]), (c, a, n, b)) \
    X(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real d, fmi2Boolean e, fmi2Real f), (c, a, b, d, e, f)) \
    X(fmi2EnterInitializationMode, (fmi2Component c), (c)) \
    X(fmi2ExitInitializationMode, (fmi2Component c), (c)) \
    X(fmi2Terminate, (fmi2Component c), (c)) \
    X(fmi2Reset, (fmi2Component c), (c)) \
    X(fmi2GetReal, (fmi2Component c, const fmi2ValueReference v[], size_t n, fmi2Real x[]), (c, v, n, x)) \
    X(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference v[], size_t n, fmi2Integer x[]), (c, v, n, x)) \
    X(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference v[], size_t n, fmi2Boolean x[]), (c, v, n, x)) \
    X(fmi2GetString, (fmi2Component c, const fmi2ValueReference v[], size_t n, fmi2String x[]), (c, v, n, x)) \
    X(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference v[], size_t n, const fmi2Boolean x[]), (c, v, n, x)) \
    X(fmi2SetString, (fmi2Component c, const fmi2ValueReference v[], size_t n, const fmi2String x[]), (c, v, n, x)) \
    X(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz, const fmi2Real dz[], fmi2Real du[]), (c, u, nu, z, nz, dz, du)) \
    X(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference v[], size_t n, const fmi2Integer o[], const fmi2Real x[]), (c, v, n, o, x)) \
    X(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference v[], size_t n, const fmi2Integer o[], fmi2Real x[]), (c, v, n, o, x)) \
    X(fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean b), (c, t, h, b)) \
    X(fmi2CancelStep, (fmi2Component c), (c)) \
    X(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *x), (c, k, x)) \
    X(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *x), (c, k, x)) \
    X(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *x), (c, k, x)) \
    X(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *x), (c, k, x)) \
    X(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *x), (c, k, x))

#define NOPD_POINTER(name, params, args) static fmi2Status (*p_##name) params;
NOPD_FORWARDED(NOPD_POINTER)
NOPD_CHECKED(NOPD_POINTER)
NOPD_STATE(NOPD_POINTER)
static fmi2Component (*p_fmi2Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                          const fmi2CallbackFunctions *, fmi2Boolean,
                                          fmi2Boolean);
static void (*p_fmi2FreeInstance)(fmi2Component);

static pthread_mutex_t g_lock = PTHREAD_MUTEX_INITIALIZER;
static int g_state;           /* 0 not tried, 1 ready, -1 failed */
static void *g_export;        /* the export library */
static char g_error[sizeof g_tried + 2 * NOPD_PATH];

/* At exit, before the export library's static destructors (see the top). */
static void nopd_at_exit(void)
{
    struct link_map *map = NULL;
    if (NOPD_FINALIZE_OFFSET == 0 || g_export == NULL
            || dlinfo(g_export, RTLD_DI_LINKMAP, &map) != 0 || map == NULL)
        return;
    ((void (*)(void))(map->l_addr + (ElfW(Addr))NOPD_FINALIZE_OFFSET))();
}

static int load(void)
{
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") != NULL) {
        Dl_info info;
        void *sym = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
        snprintf(g_python, sizeof g_python, "%s (already in this process)",
                 dladdr(sym, &info) && info.dli_fname ? info.dli_fname : "CPython");
    } else if (!find_python()) {
        snprintf(g_error, sizeof g_error,
                 NOPD_MODEL " FMU: no CPython >= 3.9 with a shared libpython found. Tried: "
                 "%sinstall one, or set NOPD_PYTHON to a libpython or a python executable",
                 g_tried);
        return -1;
    }
    Dl_info self;
    char path[NOPD_PATH];
    if (!dladdr((void *)&load, &self) || self.dli_fname == NULL) {
        snprintf(g_error, sizeof g_error, NOPD_MODEL " FMU: cannot locate its own binary");
        return -1;
    }
    snprintf(path, sizeof path, "%s", self.dli_fname);
    char *slash = strrchr(path, '/');
    snprintf(slash ? slash + 1 : path, sizeof path - (slash ? (size_t)(slash + 1 - path) : 0),
             "%s", NOPD_EXPORT_LIB);
    g_export = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (g_export == NULL) {
        snprintf(g_error, sizeof g_error, NOPD_MODEL " FMU: cannot load %s with %s: %s",
                 path, g_python, dlerror());
        return -1;
    }
#define NOPD_LOOKUP(name, params, args) *(void **)&p_##name = dlsym(g_export, #name);
    NOPD_FORWARDED(NOPD_LOOKUP)
    NOPD_CHECKED(NOPD_LOOKUP)
    NOPD_STATE(NOPD_LOOKUP)
    *(void **)&p_fmi2Instantiate = dlsym(g_export, "fmi2Instantiate");
    *(void **)&p_fmi2FreeInstance = dlsym(g_export, "fmi2FreeInstance");
    if (p_fmi2Instantiate == NULL || p_fmi2FreeInstance == NULL) {
        snprintf(g_error, sizeof g_error, NOPD_MODEL " FMU: %s has no fmi2Instantiate", path);
        return -1;
    }
    /* pinned, so that the exit handler below runs at exit only, never at an unload */
    if (dlopen(self.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE) != NULL)
        atexit(nopd_at_exit);
    return 1;
}

/* The importer's logger takes a printf format: a message with '%' is escaped. */
static void log_to(const fmi2CallbackFunctions *f, fmi2String name, fmi2Status status,
                   const char *message)
{
    if (f == NULL || f->logger == NULL) {
        if (status >= fmi2Error) fprintf(stderr, "%s\n", message);
        return;
    }
    static char escaped[2 * sizeof g_error];
    escape_percent(message, escaped, sizeof escaped);
    f->logger(f->componentEnvironment, name ? name : "", status,
              status >= fmi2Error ? "logStatusError" : "logAll", escaped);
}

/* ---- the exported fmi2 functions ---- */
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                     fmi2String resources, const fmi2CallbackFunctions *f,
                                     fmi2Boolean visible, fmi2Boolean logging)
{
    pthread_mutex_lock(&g_lock);
    if (g_state == 0) g_state = load();
    int state = g_state;
    pthread_mutex_unlock(&g_lock);
    if (state != 1) {
        log_to(f, name, fmi2Error, g_error);
        return NULL;
    }
    if (logging) {
        char message[NOPD_PATH + 64];
        snprintf(message, sizeof message, NOPD_MODEL " FMU: using Python %s", g_python);
        log_to(f, name, fmi2OK, message);
    }
    nopd_relay *relay = NULL;
    if (f != NULL && f->logger != NULL && (relay = calloc(1, sizeof *relay)) != NULL) {
        relay->theirs = f;
        relay->mine = *f;
        relay->mine.logger = relay_log;
        relay->mine.componentEnvironment = relay;
        relay->mine.stepFinished = NULL;     /* not asynchronous: never called */
    }
    fmi2Component c = p_fmi2Instantiate(name, type, guid, resources,
                                        relay != NULL ? &relay->mine : f, visible, logging);
    if (c != NULL) remember(c, f, relay, name);
    else free(relay);
    return c;
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    if (c == NULL) return;
    nopd_relay *relay = forget(c);
    if (p_fmi2FreeInstance != NULL) p_fmi2FreeInstance(c);
    free(relay);
}

static void log_for(fmi2Component c, fmi2Status status, const char *message)
{
    const fmi2CallbackFunctions *f = NULL;
    char name[128] = "";
    pthread_mutex_lock(&g_instances_lock);
    for (size_t i = 0; i < NOPD_INSTANCES; ++i) {
        if (g_instances[i].c == c) {
            f = g_instances[i].f;
            snprintf(name, sizeof name, "%s", g_instances[i].name);
            break;
        }
    }
    pthread_mutex_unlock(&g_instances_lock);
    log_to(f, name, status, message);
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference v[], size_t n,
                              const fmi2Real x[])
{
    if (p_fmi2SetReal == NULL) return fmi2Error;
    fmi2Status range = check_range(c, nopd_real_bounds, NOPD_N_REAL, v, n, x, 0);
    fmi2Status set = p_fmi2SetReal(c, v, n, x);      /* passed on: see "The ranges" */
    return set > range ? set : range;
}

EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference v[], size_t n,
                                 const fmi2Integer x[])
{
    if (p_fmi2SetInteger == NULL) return fmi2Error;
    fmi2Status range = fmi2OK;
    if (NOPD_N_INTEGER > 0) {
        for (size_t i = 0; i < n; ++i) {
            double value = (double)x[i];
            if (check_range(c, nopd_integer_bounds, NOPD_N_INTEGER, &v[i], 1, &value, 1)
                    != fmi2OK)
                range = fmi2Error;
        }
    }
    fmi2Status set = p_fmi2SetInteger(c, v, n, x);
    return set > range ? set : range;
}

#define NOPD_DEFINE(name, params, args) \
    EXPORT fmi2Status name params { return p_##name ? p_##name args : fmi2Error; }
NOPD_FORWARDED(NOPD_DEFINE)


/* ---- the FMU state (damper_fmu/component/state.py) ----
 * pythonfmu 0.7.0 reports any Python exception in these calls as fmi2Fatal, writes
 * a fresh state over a given one (FMI 2.0: a given *s is to be updated), copies
 * `n` bytes out of a serialized state whatever its length, and hands any bytes to
 * Python. Here a given state is freed before the new one is taken, the size is
 * checked, and bytes that do not begin with the state's magic and this model's
 * name are refused with fmi2Error before Python sees them. A state Python refuses
 * at fmi2SetFMUstate (another build's, truncated, damaged, naming a foreign
 * callable) raises there after an error-level message naming the call, with the
 * instance unchanged: the relay notes the message, and fmi2SetFMUstate returns
 * fmi2Error rather than pythonfmu's fmi2Fatal. */
#define NOPD_STATE_MAGIC "NOPD-FMU-STATE"      /* then a NUL, the model's name, a space */

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    if (p_fmi2GetFMUstate == NULL || p_fmi2FreeFMUstate == NULL || s == NULL) return fmi2Error;
    if (*s != NULL) {
        fmi2Status freed = p_fmi2FreeFMUstate(c, s);
        *s = NULL;
        if (freed > fmi2Warning) return freed;
    }
    return p_fmi2GetFMUstate(c, s);
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    if (p_fmi2SetFMUstate == NULL) return fmi2Error;
    if (s == NULL) {
        log_for(c, fmi2Error, NOPD_MODEL " FMU: fmi2SetFMUstate: the state is NULL (take one "
                "with fmi2GetFMUstate or fmi2DeSerializeFMUstate)");
        return fmi2Error;
    }
    nopd_relay *relay = relay_of(c);
    if (relay != NULL) relay->refused = 0;
    fmi2Status status = p_fmi2SetFMUstate(c, s);
    /* pythonfmu reports any exception as fmi2Fatal. A state the model refused
     * (logged as an error naming fmi2SetFMUstate) left the instance unchanged:
     * that is fmi2Error, and the master may go on with the instance. */
    if (status == fmi2Fatal && relay != NULL && relay->refused) return fmi2Error;
    return status;
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    if (p_fmi2FreeFMUstate == NULL) return fmi2Error;
    if (s == NULL || *s == NULL) return fmi2OK;          /* FMI 2.0: nothing to free */
    fmi2Status status = p_fmi2FreeFMUstate(c, s);
    *s = NULL;
    return status;
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{
    if (p_fmi2SerializedFMUstateSize == NULL || s == NULL || n == NULL) return fmi2Error;
    return p_fmi2SerializedFMUstateSize(c, s, n);
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{
    if (p_fmi2SerializeFMUstate == NULL || p_fmi2SerializedFMUstateSize == NULL || s == NULL
            || b == NULL)
        return fmi2Error;
    size_t needed = 0;
    fmi2Status status = p_fmi2SerializedFMUstateSize(c, s, &needed);
    if (status > fmi2Warning) return status;
    if (n < needed) {
        char message[256];
        snprintf(message, sizeof message, NOPD_MODEL " FMU: fmi2SerializeFMUstate: %zu bytes "
                 "given, the state needs %zu (fmi2SerializedFMUstateSize)", n, needed);
        log_for(c, fmi2Error, message);
        return fmi2Error;
    }
    return p_fmi2SerializeFMUstate(c, s, b, needed);
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                          fmi2FMUstate *s)
{
    if (p_fmi2DeSerializeFMUstate == NULL || s == NULL) return fmi2Error;
    static const char prefix[] = NOPD_STATE_MAGIC "\0" NOPD_MODEL " ";
    size_t need = sizeof prefix - 1;              /* the magic, its NUL, the name, the space */
    if (b == NULL || n < need || memcmp(b, prefix, need) != 0) {
        char message[256];
        snprintf(message, sizeof message, NOPD_MODEL " FMU: fmi2DeSerializeFMUstate: %zu "
                 "bytes that are not a serialized state of a " NOPD_MODEL " FMU", n);
        log_for(c, fmi2Error, message);
        return fmi2Error;
    }
    return p_fmi2DeSerializeFMUstate(c, b, n, s);
}
