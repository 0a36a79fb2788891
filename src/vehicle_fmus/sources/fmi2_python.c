/*
 * FMI 2.0 co-simulation binary for the project's Python FMUs (every FMU built by build_fmu.py).
 *
 * A thin C layer: it finds or starts a Python interpreter, imports the FMU's packed runtime
 * (resources/<package>/fmi2_instance.py) and forwards every fmi2 call to it. The Python side owns
 * the FMI state machine, the value-reference and type checks, sub-stepping and the FMU state; this
 * file only marshals arguments and checks what Python cannot see: null and unknown pointers.
 *
 * Why not pythonfmu's binary (docs/fmus.md): it leaves the Python C API unresolved, so a plain C
 * host cannot load it (undefined symbol _Py_NoneStruct); it maps any Python exception to fmi2Fatal,
 * after which the host crashes; and it calls Py_Finalize when unloaded, which aborts processes at
 * exit. Here:
 *
 *  - No Python symbol is linked. The C API is looked up with dlsym when the first instance is
 *    made: in the host process if it already has Python (fmpy, libcosimpy), else in the libpython
 *    of a CPython this library finds (choose_python: VEHICLE_FMU_PYTHON, the recorded one, python3
 *    on PATH), opened with RTLD_GLOBAL so that extension modules (numpy, math in a shared-stdlib
 *    Python) find it. Only functions of Python's stable ABI are used.
 *  - The interpreter this library starts is never finalized (no destructor, no atexit hook).
 *  - Every status comes from the Python runtime, which never returns fmi2Fatal; a Python exception
 *    that escapes it anyway is logged and returned as fmi2Error.
 *  - A component or FMU-state pointer that this library did not hand out (or already freed) is
 *    answered with fmi2Error and never dereferenced: live ones are kept in a registry.
 *
 * The FMI 2.0 types are declared below as the standard's headers define them (fmi2TypesPlatform.h,
 * fmi2FunctionTypes.h) so that the build needs nothing but a C compiler.
 */

#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define EXPORT __attribute__((visibility("default")))

/* ---- FMI 2.0 types ------------------------------------------------------------------------- */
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
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocateMemory;
    fmi2CallbackFreeMemory freeMemory;
    fmi2StepFinished stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

/* ---- the Python C API, looked up at run time ------------------------------------------------ */
typedef struct _object PyObject;
typedef ssize_t Py_ssize_t;

static struct {
    int (*Py_IsInitialized)(void);
    void (*Py_InitializeEx)(int);
    void (*Py_SetPythonHome)(const wchar_t *);
    wchar_t *(*Py_DecodeLocale)(const char *, size_t *);
    const char *(*Py_GetVersion)(void);
    void *(*PyEval_SaveThread)(void);
    int (*PyGILState_Ensure)(void);
    void (*PyGILState_Release)(int);
    PyObject *(*PyImport_ImportModule)(const char *);
    PyObject *(*PyObject_GetAttrString)(PyObject *, const char *);
    PyObject *(*PyObject_CallObject)(PyObject *, PyObject *);
    PyObject *(*PyObject_Str)(PyObject *);
    PyObject *(*PyTuple_New)(Py_ssize_t);
    int (*PyTuple_SetItem)(PyObject *, Py_ssize_t, PyObject *);
    PyObject *(*PyTuple_GetItem)(PyObject *, Py_ssize_t);
    Py_ssize_t (*PyTuple_Size)(PyObject *);
    PyObject *(*PyList_GetItem)(PyObject *, Py_ssize_t);
    Py_ssize_t (*PyList_Size)(PyObject *);
    int (*PyList_Insert)(PyObject *, Py_ssize_t, PyObject *);
    int (*PySequence_Contains)(PyObject *, PyObject *);
    PyObject *(*PyLong_FromLong)(long);
    long (*PyLong_AsLong)(PyObject *);
    PyObject *(*PyFloat_FromDouble)(double);
    double (*PyFloat_AsDouble)(PyObject *);
    PyObject *(*PyBool_FromLong)(long);
    PyObject *(*PyUnicode_FromString)(const char *);
    PyObject *(*PyUnicode_DecodeFSDefault)(const char *);
    const char *(*PyUnicode_AsUTF8AndSize)(PyObject *, Py_ssize_t *);
    PyObject *(*PyBytes_FromStringAndSize)(const char *, Py_ssize_t);
    int (*PyBytes_AsStringAndSize)(PyObject *, char **, Py_ssize_t *);
    PyObject *(*PyErr_Occurred)(void);
    void (*PyErr_Fetch)(PyObject **, PyObject **, PyObject **);
    void (*PyErr_Clear)(void);
    PyObject *(*PySys_GetObject)(const char *);
    int (*PySys_SetObject)(const char *, PyObject *);
    void (*Py_IncRef)(PyObject *);
    void (*Py_DecRef)(PyObject *);
} py;

static pthread_mutex_t registry_lock = PTHREAD_MUTEX_INITIALIZER;
static int python_ready = 0;    /* the API is resolved and an interpreter runs */
static int python_started = 0;  /* this library started that interpreter (a C host) */
/* Set in sys by whichever of the project's FMU libraries started the interpreter: a second FMU
 * loaded into the same C host then knows it must add its recorded site-packages too. */
#define EMBEDDED_MARKER "_vehicle_estimator_fmu_embedded"
static char python_problem[1024] = "";

/* ---- components and FMU states --------------------------------------------------------------- */
#define COMPONENT_MAGIC 0x56454649u /* "VEFI" */
#define STATE_MAGIC 0x56455354u     /* "VEST" */
#define LOG_PENDING 0x100

typedef struct Component {
    unsigned magic;
    struct Component *next;
    char *instance_name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    PyObject *instance;
    PyObject *m_get_real, *m_get_integer, *m_get_boolean, *m_get_string;
    PyObject *m_set_real, *m_set_integer, *m_set_boolean, *m_do_step;
    char **strings; /* what the last fmi2GetString returned: valid until the next call */
    size_t n_strings;
    struct StateHandle *states;
} Component;

typedef struct StateHandle {
    unsigned magic;
    struct StateHandle *next;
    PyObject *state;
    PyObject *serialized; /* its bytes once serialised: fmi2SerializedFMUstateSize, then fmi2SerializeFMUstate */
} StateHandle;

/* Release what a state handle holds (the handle itself stays). */
static void release_state(StateHandle *h) {
    if (h->state) py.Py_DecRef(h->state);
    if (h->serialized) py.Py_DecRef(h->serialized);
    h->state = h->serialized = NULL;
}

static Component *components = NULL;

static Component *find_component(fmi2Component c) {
    Component *found = NULL;
    pthread_mutex_lock(&registry_lock);
    for (Component *k = components; k; k = k->next)
        if ((void *)k == c) { found = k; break; }
    pthread_mutex_unlock(&registry_lock);
    return (found && found->magic == COMPONENT_MAGIC) ? found : NULL;
}

static StateHandle *find_state(Component *k, fmi2FMUstate s) {
    for (StateHandle *h = k->states; h; h = h->next)
        if ((void *)h == s && h->magic == STATE_MAGIC) return h;
    return NULL;
}

/* The logger is variadic and printf-like: pass the message as the format, '%' doubled, so that a
 * host that formats and one that prints the format verbatim both show the text. */
static void log_text(Component *k, const char *name, fmi2CallbackLogger logger, fmi2ComponentEnvironment env,
                     fmi2Status status, const char *category, const char *text) {
    if (!logger) return;
    size_t n = strlen(text), extra = 0;
    for (size_t i = 0; i < n; i++) extra += text[i] == '%';
    char *escaped = malloc(n + extra + 1);
    if (!escaped) return;
    char *out = escaped;
    for (size_t i = 0; i < n; i++) {
        *out++ = text[i];
        if (text[i] == '%') *out++ = '%';
    }
    *out = 0;
    logger(env, name ? name : (k ? k->instance_name : "?"), status, category, escaped);
    free(escaped);
}

static void log_component(Component *k, fmi2Status status, const char *text) {
    log_text(k, k->instance_name, k->logger, k->environment, status,
             status >= fmi2Error ? "logStatusError" : "logAll", text);
}

/* Text of the pending Python exception (cleared); caller holds the GIL. */
static void python_error_text(char *buffer, size_t size, const char *context) {
    PyObject *type = NULL, *value = NULL, *traceback = NULL;
    py.PyErr_Fetch(&type, &value, &traceback);
    const char *detail = "unknown error";
    PyObject *text = value ? py.PyObject_Str(value) : (type ? py.PyObject_Str(type) : NULL);
    Py_ssize_t length = 0;
    if (text) {
        const char *utf8 = py.PyUnicode_AsUTF8AndSize(text, &length);
        if (utf8) detail = utf8;
    }
    snprintf(buffer, size, "%s: %s", context, detail);
    if (text) py.Py_DecRef(text);
    if (type) py.Py_DecRef(type);
    if (value) py.Py_DecRef(value);
    if (traceback) py.Py_DecRef(traceback);
    py.PyErr_Clear();
}

/* Forward the runtime's queued log messages to the host; caller holds the GIL. */
static void drain_log(Component *k) {
    PyObject *take = py.PyObject_GetAttrString(k->instance, "take_log");
    PyObject *messages = take ? py.PyObject_CallObject(take, NULL) : NULL;
    if (take) py.Py_DecRef(take);
    if (!messages) {
        py.PyErr_Clear();
        return;
    }
    Py_ssize_t n = py.PyTuple_Size(messages);
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *item = py.PyTuple_GetItem(messages, i);
        if (!item || py.PyTuple_Size(item) != 3) continue;
        long status = py.PyLong_AsLong(py.PyTuple_GetItem(item, 0));
        const char *category = py.PyUnicode_AsUTF8AndSize(py.PyTuple_GetItem(item, 1), NULL);
        const char *text = py.PyUnicode_AsUTF8AndSize(py.PyTuple_GetItem(item, 2), NULL);
        if (category && text)
            log_text(k, k->instance_name, k->logger, k->environment, (fmi2Status)status, category, text);
    }
    py.PyErr_Clear();
    py.Py_DecRef(messages);
}

/* Call ``method(*args)`` (steals args); the result is (status, payload) or a bare status.
 * Returns the FMI status, *payload a new reference or NULL. Caller holds the GIL. */
static fmi2Status call_runtime(Component *k, PyObject *method, PyObject *args, PyObject **payload) {
    if (payload) *payload = NULL;
    if (!args) {
        char text[512];
        python_error_text(text, sizeof text, "argument conversion failed");
        log_component(k, fmi2Error, text);
        return fmi2Error;
    }
    PyObject *result = py.PyObject_CallObject(method, args);
    py.Py_DecRef(args);
    if (!result) {
        char text[1024];
        python_error_text(text, sizeof text, "internal error in the FMU's runtime");
        log_component(k, fmi2Error, text);
        return fmi2Error;
    }
    long code;
    if (py.PyTuple_Size(result) == 2) {
        code = py.PyLong_AsLong(py.PyTuple_GetItem(result, 0));
        if (payload) {
            *payload = py.PyTuple_GetItem(result, 1);
            py.Py_IncRef(*payload);
        }
    } else {
        py.PyErr_Clear(); /* not a tuple */
        code = py.PyLong_AsLong(result);
    }
    py.Py_DecRef(result);
    if (py.PyErr_Occurred()) {
        py.PyErr_Clear();
        code = fmi2Error;
    }
    if (code & LOG_PENDING) drain_log(k);
    code &= 0xff;
    if (code < fmi2OK || code > fmi2Error) code = fmi2Error; /* never fmi2Fatal */
    return (fmi2Status)code;
}

static PyObject *bytes_of(const void *data, size_t size) {
    return py.PyBytes_FromStringAndSize((const char *)data, (Py_ssize_t)size);
}

/* A 1- or 2-tuple of new references (NULL items allowed: the tuple is then NULL). */
static PyObject *args_of(int n, PyObject *a, PyObject *b) {
    if (!a || (n == 2 && !b)) {
        if (a) py.Py_DecRef(a);
        if (b) py.Py_DecRef(b);
        return NULL;
    }
    PyObject *t = py.PyTuple_New(n);
    py.PyTuple_SetItem(t, 0, a);
    if (n == 2) py.PyTuple_SetItem(t, 1, b);
    return t;
}

/* ---- finding and starting Python ------------------------------------------------------------- */
static void *python_symbol(void *library, const char *name) {
    void *symbol = library ? dlsym(library, name) : NULL;
    return symbol ? symbol : dlsym(RTLD_DEFAULT, name);
}

#define RESOLVE(name)                                                                   \
    do {                                                                                \
        *(void **)(&py.name) = python_symbol(library, #name);                           \
        if (!py.name) {                                                                 \
            snprintf(python_problem, sizeof python_problem, "Python API %s not found", #name); \
            return -1;                                                                  \
        }                                                                               \
    } while (0)

static int resolve_python_api(void *library) {
    RESOLVE(Py_IsInitialized); RESOLVE(Py_InitializeEx); RESOLVE(PyEval_SaveThread);
    RESOLVE(PyGILState_Ensure); RESOLVE(PyGILState_Release); RESOLVE(PyImport_ImportModule);
    RESOLVE(PyObject_GetAttrString); RESOLVE(PyObject_CallObject); RESOLVE(PyObject_Str);
    RESOLVE(PyTuple_New); RESOLVE(PyTuple_SetItem); RESOLVE(PyTuple_GetItem); RESOLVE(PyTuple_Size);
    RESOLVE(PyList_GetItem); RESOLVE(PyList_Size); RESOLVE(PyList_Insert); RESOLVE(PySequence_Contains);
    RESOLVE(PyLong_FromLong); RESOLVE(PyLong_AsLong); RESOLVE(PyFloat_FromDouble); RESOLVE(PyFloat_AsDouble);
    RESOLVE(PyBool_FromLong); RESOLVE(PyUnicode_FromString); RESOLVE(PyUnicode_DecodeFSDefault);
    RESOLVE(PyUnicode_AsUTF8AndSize); RESOLVE(PyBytes_FromStringAndSize); RESOLVE(PyBytes_AsStringAndSize);
    RESOLVE(PyErr_Occurred); RESOLVE(PyErr_Fetch); RESOLVE(PyErr_Clear); RESOLVE(PySys_GetObject); RESOLVE(PySys_SetObject);
    RESOLVE(Py_IncRef); RESOLVE(Py_DecRef);
    /* optional: pins the standard library to the Python the FMU was built with */
    *(void **)(&py.Py_SetPythonHome) = python_symbol(library, "Py_SetPythonHome");
    *(void **)(&py.Py_DecodeLocale) = python_symbol(library, "Py_DecodeLocale");
    *(void **)(&py.Py_GetVersion) = python_symbol(library, "Py_GetVersion");
    return 0;
}

typedef struct {
    char package[256];
    char slave[256];
    char libpython[PATH_MAX];
    char python_home[PATH_MAX];
    char python_version[16];   /* major.minor of the recorded Python */
    char python_path[8][PATH_MAX];
    int n_python_path;
    char requires[256];        /* third-party modules the FMU imports, comma separated */
    char resources[PATH_MAX];
} Entry;

/* resources/fmu_entry.txt beside this library's binaries/<platform>/ folder (key=value lines). */
static int read_entry(Entry *entry, char *problem, size_t size) {
    memset(entry, 0, sizeof *entry);
    Dl_info info;
    if (!dladdr((void *)&read_entry, &info) || !info.dli_fname) {
        snprintf(problem, size, "cannot locate the FMU's binary");
        return -1;
    }
    char path[PATH_MAX];
    if (!realpath(info.dli_fname, path)) snprintf(path, sizeof path, "%s", info.dli_fname);
    for (int up = 0; up < 3; up++) { /* .../binaries/linux64/X.so -> ... */
        char *slash = strrchr(path, '/');
        if (!slash) { snprintf(problem, size, "unexpected binary path %s", info.dli_fname); return -1; }
        *slash = 0;
    }
    snprintf(entry->resources, sizeof entry->resources, "%s/resources", path);
    char file[PATH_MAX + 32];
    snprintf(file, sizeof file, "%s/fmu_entry.txt", entry->resources);
    FILE *f = fopen(file, "r");
    if (!f) { snprintf(problem, size, "cannot read %s", file); return -1; }
    char line[PATH_MAX + 64];
    while (fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = 0;
        char *eq = strchr(line, '=');
        if (!eq) continue;
        *eq = 0;
        const char *key = line, *value = eq + 1;
        if (!strcmp(key, "package")) snprintf(entry->package, sizeof entry->package, "%s", value);
        else if (!strcmp(key, "slave")) snprintf(entry->slave, sizeof entry->slave, "%s", value);
        else if (!strcmp(key, "libpython")) snprintf(entry->libpython, sizeof entry->libpython, "%s", value);
        else if (!strcmp(key, "python_home")) snprintf(entry->python_home, sizeof entry->python_home, "%s", value);
        else if (!strcmp(key, "python_version"))
            snprintf(entry->python_version, sizeof entry->python_version, "%s", value);
        else if (!strcmp(key, "requires")) snprintf(entry->requires, sizeof entry->requires, "%s", value);
        else if (!strcmp(key, "python_path") && entry->n_python_path < 8)
            snprintf(entry->python_path[entry->n_python_path++], PATH_MAX, "%s", value);
    }
    fclose(f);
    if (!entry->package[0] || !entry->slave[0]) { snprintf(problem, size, "%s is incomplete", file); return -1; }
    return 0;
}

static void add_to_sys_path(const char *folder, int front) {
    PyObject *path = py.PySys_GetObject("path"); /* borrowed */
    PyObject *item = py.PyUnicode_DecodeFSDefault(folder);
    if (path && item && py.PySequence_Contains(path, item) == 0)
        py.PyList_Insert(path, front ? 0 : py.PyList_Size(path), item);
    if (item) py.Py_DecRef(item);
    py.PyErr_Clear();
}

static int is_file(const char *path) {
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

static int is_folder(const char *path) {
    struct stat st;
    return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

/* The oldest CPython the FMUs' Python code runs on. */
#define PYTHON_MIN_MAJOR 3
#define PYTHON_MIN_MINOR 10
#define PYTHON_ENVIRONMENT_VARIABLE "VEHICLE_FMU_PYTHON"
#define QUERY_TIMEOUT_MS 20000
#define MAX_PATHS 32

/* A CPython this library can embed: its shared library, its home (sys.base_prefix) and the folders
 * of its sys.path (a virtual environment's site-packages among them: an embedded interpreter knows
 * only its home, not the environment an executable belongs to). */
typedef struct {
    char libpython[PATH_MAX];
    char home[PATH_MAX];
    char paths[MAX_PATHS][PATH_MAX];
    int n_paths;
    int major, minor;
    char origin[PATH_MAX + 64];
} PythonChoice;

static PythonChoice chosen;            /* the Python this library started (registry_lock) */
static char python_choice[PATH_MAX * 2 + 256] = ""; /* what was chosen, for the log */

static int version_supported(int major, int minor) {
    return major > PYTHON_MIN_MAJOR || (major == PYTHON_MIN_MAJOR && minor >= PYTHON_MIN_MINOR);
}

/* Run argv (searched on PATH when argv[0] has no '/') with stdin and stderr on /dev/null and
 * collect its standard output in out. A program that does not finish within QUERY_TIMEOUT_MS is
 * killed. 0: it ran; -1: it could not be started; -2: killed. */
static int capture_output(char *const argv[], char *out, size_t size) {
    extern char **environ;
    int fds[2];
    out[0] = 0;
    if (pipe2(fds, O_CLOEXEC) != 0) return -1;
    for (int i = 0; i < 2; i++) /* the host may have closed 0-2: keep the pipe clear of them */
        if (fds[i] <= 2) {
            int moved = fcntl(fds[i], F_DUPFD_CLOEXEC, 3);
            close(fds[i]);
            fds[i] = moved;
        }
    if (fds[0] < 0 || fds[1] < 0) {
        if (fds[0] >= 0) close(fds[0]);
        if (fds[1] >= 0) close(fds[1]);
        return -1;
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, fds[1], 1);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    pid_t pid;
    int spawned = posix_spawnp(&pid, argv[0], &actions, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    close(fds[1]);
    if (spawned != 0) {
        close(fds[0]);
        return -1;
    }
    size_t used = 0;
    int killed = 0;
    struct timespec start, now;
    clock_gettime(CLOCK_MONOTONIC, &start);
    for (;;) {
        clock_gettime(CLOCK_MONOTONIC, &now);
        long elapsed = (now.tv_sec - start.tv_sec) * 1000L + (now.tv_nsec - start.tv_nsec) / 1000000L;
        if (elapsed >= QUERY_TIMEOUT_MS) { killed = 1; break; }
        struct pollfd ready = {fds[0], POLLIN, 0};
        int r = poll(&ready, 1, (int)(QUERY_TIMEOUT_MS - elapsed));
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) { killed = 1; break; }
        char chunk[4096];
        ssize_t got = read(fds[0], chunk, sizeof chunk);
        if (got < 0 && errno == EINTR) continue;
        if (got <= 0) break;
        size_t take = (size_t)got < size - 1 - used ? (size_t)got : size - 1 - used;
        memcpy(out + used, chunk, take);
        used += take;
    }
    close(fds[0]);
    out[used] = 0;
    if (killed) kill(pid, SIGKILL);
    int status;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {} /* ECHILD when the host ignores SIGCHLD */
    return killed ? -2 : 0;
}

/* Printed by the Python asked about: its version, shared library (empty when it has none), home,
 * sys.path, and which of the modules named as arguments it cannot import. */
static const char QUERY_SCRIPT[] =
    "import os, sys, sysconfig, importlib.util as u\n"
    "print('version=%d.%d' % sys.version_info[:2])\n"
    "d, n = sysconfig.get_config_var('LIBDIR') or '', sysconfig.get_config_var('INSTSONAME') or ''\n"
    "shared = sysconfig.get_config_var('Py_ENABLE_SHARED') and n and os.path.isfile(os.path.join(d, n))\n"
    "print('libpython=' + (os.path.join(d, n) if shared else ''))\n"
    "print('home=' + sys.base_prefix)\n"
    "[print('path=' + p) for p in sys.path if p and os.path.isdir(p)]\n"
    "[print('missing=' + m) for m in sys.argv[1:] if u.find_spec(m) is None]\n";

/* Ask the Python executable `program` where its parts are. 0 and `choice` filled when it can be
 * embedded and imports every module in entry->requires; else -1 with the reason in why. */
static int query_python(const char *program, const Entry *entry, PythonChoice *choice, char *why, size_t size) {
    char requires[256];
    snprintf(requires, sizeof requires, "%s", entry->requires);
    char *argv[20] = {(char *)program, "-I", "-c", (char *)QUERY_SCRIPT};
    int argc = 4;
    for (char *m = strtok(requires, ","); m && argc < 19; m = strtok(NULL, ",")) argv[argc++] = m;
    argv[argc] = NULL;
    static char output[MAX_PATHS * 512 + 8192];
    int ran = capture_output(argv, output, sizeof output);
    if (ran == -1) { snprintf(why, size, "cannot be run"); return -1; }
    if (ran == -2) { snprintf(why, size, "did not answer within %d s", QUERY_TIMEOUT_MS / 1000); return -1; }
    memset(choice, 0, sizeof *choice);
    char missing[256] = "";
    int have_version = 0;
    for (char *line = strtok(output, "\n"); line; line = strtok(NULL, "\n")) {
        char *eq = strchr(line, '=');
        if (!eq) continue;
        *eq = 0;
        const char *value = eq + 1;
        if (!strcmp(line, "version")) have_version = sscanf(value, "%d.%d", &choice->major, &choice->minor) == 2;
        else if (!strcmp(line, "libpython")) snprintf(choice->libpython, sizeof choice->libpython, "%s", value);
        else if (!strcmp(line, "home")) snprintf(choice->home, sizeof choice->home, "%s", value);
        else if (!strcmp(line, "path") && choice->n_paths < MAX_PATHS)
            snprintf(choice->paths[choice->n_paths++], PATH_MAX, "%s", value);
        else if (!strcmp(line, "missing"))
            snprintf(missing + strlen(missing), sizeof missing - strlen(missing), "%s%s", missing[0] ? ", " : "", value);
    }
    if (!have_version) { snprintf(why, size, "is not a working Python"); return -1; }
    if (!version_supported(choice->major, choice->minor)) {
        snprintf(why, size, "is Python %d.%d, older than %d.%d", choice->major, choice->minor,
                 PYTHON_MIN_MAJOR, PYTHON_MIN_MINOR);
        return -1;
    }
    if (!choice->libpython[0]) {
        snprintf(why, size, "is Python %d.%d without a shared libpython (built without --enable-shared)",
                 choice->major, choice->minor);
        return -1;
    }
    if (missing[0]) {
        snprintf(why, size, "is Python %d.%d without %s", choice->major, choice->minor, missing);
        return -1;
    }
    return 0;
}

/* Does `home` hold the standard library of Python major.minor (the modules initialisation imports:
 * encodings, os, site, as files or in the zipped library)? 0: yes; -1: no, the missing file in
 * `missing`. */
static int home_has_stdlib(const char *home, int major, int minor, char *missing, size_t size) {
    char path[PATH_MAX + 64];
    snprintf(path, sizeof path, "%s/lib/python%d%d.zip", home, major, minor);
    if (is_file(path)) return 0;
    static const char *needed[] = {"encodings/__init__.py", "os.py", "site.py"};
    for (size_t i = 0; i < sizeof needed / sizeof needed[0]; i++) {
        snprintf(path, sizeof path, "%s/lib/python%d.%d/%s", home, major, minor, needed[i]);
        if (!is_file(path)) {
            snprintf(missing, size, "%s", path);
            return -1;
        }
    }
    return 0;
}

/* The Python recorded when the FMU was built, if it is still where it was and has the modules the
 * FMU imports in its recorded folders. */
static int recorded_python(const Entry *entry, PythonChoice *choice, char *why, size_t size) {
    memset(choice, 0, sizeof *choice);
    if (!entry->libpython[0]) { snprintf(why, size, "none recorded"); return -1; }
    if (!is_file(entry->libpython)) { snprintf(why, size, "%s is not there", entry->libpython); return -1; }
    if (sscanf(entry->python_version, "%d.%d", &choice->major, &choice->minor) != 2 ||
        !version_supported(choice->major, choice->minor)) {
        snprintf(why, size, "its version '%s' is not supported", entry->python_version);
        return -1;
    }
    char missing[PATH_MAX + 64];
    if (home_has_stdlib(entry->python_home, choice->major, choice->minor, missing, sizeof missing) != 0) {
        snprintf(why, size, "%s has no standard library (%s is missing)", entry->python_home, missing);
        return -1;
    }
    char requires[256];
    snprintf(requires, sizeof requires, "%s", entry->requires);
    for (char *m = strtok(requires, ","); m; m = strtok(NULL, ",")) {
        int found = 0;
        for (int i = 0; i < entry->n_python_path && !found; i++) {
            char path[PATH_MAX + 300];
            snprintf(path, sizeof path, "%s/%s", entry->python_path[i], m);
            found = is_folder(path);
        }
        if (!found) { snprintf(why, size, "%s is not in its recorded folders", m); return -1; }
    }
    snprintf(choice->libpython, sizeof choice->libpython, "%s", entry->libpython);
    snprintf(choice->home, sizeof choice->home, "%s", entry->python_home);
    for (int i = 0; i < entry->n_python_path && i < MAX_PATHS; i++)
        snprintf(choice->paths[choice->n_paths++], PATH_MAX, "%s", entry->python_path[i]);
    return 0;
}

/* A C host has no Python: find one to embed, in this order, and say which (python_choice) or why
 * none would do (python_problem):
 *   1. the executable named by the environment variable VEHICLE_FMU_PYTHON (an error if unusable:
 *      the user asked for it);
 *   2. the Python the FMU was built with, where it was recorded;
 *   3. python3, then python3.14 ... python3.10, on PATH.
 * Usable means CPython 3.10 or newer with a shared libpython that imports the FMU's third-party
 * modules. An FMU parameter cannot name the Python: parameters are set after fmi2Instantiate, and
 * the interpreter must run before the FMU's variables exist. */
static int choose_python(const Entry *entry) {
    char why[PATH_MAX + 256];
    const char *named = getenv(PYTHON_ENVIRONMENT_VARIABLE);
    char needs[300] = "";
    for (const char *c = entry->requires; *c && strlen(needs) < sizeof needs - 3; c++)
        strncat(needs, *c == ',' ? ", " : (char[]){*c, 0}, sizeof needs - strlen(needs) - 1);
    if (!needs[0]) snprintf(needs, sizeof needs, "no third-party module");
    if (named && named[0]) {
        if (query_python(named, entry, &chosen, why, sizeof why) != 0) {
            snprintf(python_problem, sizeof python_problem,
                     "%s=%s %s; it must name a CPython %d.%d or newer with a shared libpython that imports %s "
                     "(see documentation/externalDependencies.txt)", PYTHON_ENVIRONMENT_VARIABLE, named, why,
                     PYTHON_MIN_MAJOR, PYTHON_MIN_MINOR, needs);
            return -1;
        }
        snprintf(chosen.origin, sizeof chosen.origin, "%s=%s", PYTHON_ENVIRONMENT_VARIABLE, named);
        return 0;
    }
    char tried[2048];
    if (recorded_python(entry, &chosen, why, sizeof why) == 0) {
        snprintf(chosen.origin, sizeof chosen.origin, "the Python recorded when the FMU was built");
        return 0;
    }
    snprintf(tried, sizeof tried, "recorded Python: %s", why);
    static const char *names[] = {"python3", "python3.14", "python3.13", "python3.12", "python3.11", "python3.10"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        if (query_python(names[i], entry, &chosen, why, sizeof why) == 0) {
            snprintf(chosen.origin, sizeof chosen.origin, "%s on PATH", names[i]);
            return 0;
        }
        if (strcmp(why, "cannot be run") != 0 || i == 0)
            snprintf(tried + strlen(tried), sizeof tried - strlen(tried), "; %s %s", names[i], why);
    }
    snprintf(python_problem, sizeof python_problem,
             "no usable Python found (CPython %d.%d or newer with a shared libpython that imports %s): %s. "
             "Set %s to such a Python's executable (see documentation/externalDependencies.txt)",
             PYTHON_MIN_MAJOR, PYTHON_MIN_MINOR, needs, tried, PYTHON_ENVIRONMENT_VARIABLE);
    return -1;
}

/* Py_InitializeEx ends the whole process when it cannot import the standard library (a Python
   home that was moved, deleted or is not a Python at all), so no status would ever reach the
   host. Check first that the home the interpreter will use (PYTHONHOME, else the chosen one) holds
   the standard library of the loaded libpython's version. 0: usable, -1: not, with python_problem set. */
static int python_home_usable(const char *chosen_home) {
    const char *setting = getenv("PYTHONHOME");
    const char *origin = "the PYTHONHOME environment variable";
    if (!setting || !setting[0]) {
        setting = chosen_home;
        origin = chosen.origin;
    }
    if (!setting[0] || !py.Py_GetVersion) return 0; /* Python's own search: its built-in prefix */
    char home[PATH_MAX];
    snprintf(home, sizeof home, "%s", setting);
    home[strcspn(home, ":")] = 0; /* PYTHONHOME may be prefix:exec_prefix */
    int major = 0, minor = 0;
    if (sscanf(py.Py_GetVersion(), "%d.%d", &major, &minor) != 2) return 0;
    char missing[PATH_MAX + 64];
    if (home_has_stdlib(home, major, minor, missing, sizeof missing) != 0) {
        snprintf(python_problem, sizeof python_problem,
                 "the Python home %s (from %s) holds no standard library of Python %d.%d (%s is missing): "
                 "Python was not started; install that Python there, or set PYTHONHOME to one "
                 "(see documentation/externalDependencies.txt)", home, origin, major, minor, missing);
        return -1;
    }
    return 0;
}

/* Resolve the API and make sure an interpreter runs; with registry_lock held. */
static int ensure_python(const Entry *entry) {
    if (python_ready) return 0;
    void *library = NULL;
    int host_has_python = dlsym(RTLD_DEFAULT, "Py_IsInitialized") != NULL;
    if (!host_has_python) { /* a C or C++ tool */
        if (choose_python(entry) != 0) return -1;
        library = dlopen(chosen.libpython, RTLD_NOW | RTLD_GLOBAL);
        if (!library) {
            snprintf(python_problem, sizeof python_problem, "cannot load %s (%s): %s (see documentation/"
                     "externalDependencies.txt)", chosen.libpython, chosen.origin, dlerror());
            return -1;
        }
    }
    if (resolve_python_api(library) != 0) return -1;
    int major = 0, minor = 0;
    if (py.Py_GetVersion && sscanf(py.Py_GetVersion(), "%d.%d", &major, &minor) == 2 &&
        !version_supported(major, minor)) {
        snprintf(python_problem, sizeof python_problem, "the %s Python %d.%d is older than %d.%d",
                 host_has_python ? "host's" : "loaded", major, minor, PYTHON_MIN_MAJOR, PYTHON_MIN_MINOR);
        return -1;
    }
    if (!py.Py_IsInitialized()) {
        if (python_home_usable(chosen.home) != 0) return -1;
        if (chosen.home[0] && !getenv("PYTHONHOME")) {
            static wchar_t *home = NULL; /* must outlive the interpreter */
            if (py.Py_SetPythonHome && py.Py_DecodeLocale) {
                home = py.Py_DecodeLocale(chosen.home, NULL);
                if (home) py.Py_SetPythonHome(home);
            } else {
                setenv("PYTHONHOME", chosen.home, 1); /* a Python without Py_SetPythonHome */
            }
        }
        py.Py_InitializeEx(0); /* 0: leave the host's signal handlers alone */
        python_started = 1;
        char version[64];
        snprintf(version, sizeof version, "%s", py.Py_GetVersion ? py.Py_GetVersion() : "?");
        version[strcspn(version, " ")] = 0;
        snprintf(python_choice, sizeof python_choice, "embedded Python %s (%s), home %s, from %s", version,
                 chosen.libpython,
                 chosen.home, chosen.origin[0] ? chosen.origin : "the libpython already in the host");
        py.PyEval_SaveThread(); /* release the GIL: every call below takes it with PyGILState */
    } else {
        snprintf(python_choice, sizeof python_choice, "the Python already running in the host (%s)",
                 py.Py_GetVersion ? py.Py_GetVersion() : "?");
    }
    python_ready = 1;
    return 0;
}

/* ---- instantiation --------------------------------------------------------------------------- */
static PyObject *method_of(PyObject *instance, const char *name) {
    PyObject *m = py.PyObject_GetAttrString(instance, name);
    if (!m) py.PyErr_Clear();
    return m;
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                     fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    fmi2CallbackLogger logger = functions ? functions->logger : NULL;
    fmi2ComponentEnvironment env = functions ? functions->componentEnvironment : NULL;
    const char *name = (instanceName && instanceName[0]) ? instanceName : NULL;
    char problem[2048] = "";
    if (!name) snprintf(problem, sizeof problem, "fmi2Instantiate: an instance name is required");
    else if (fmuType != fmi2CoSimulation)
        snprintf(problem, sizeof problem, "fmi2Instantiate: this FMU supports co-simulation only");
    else if (!fmuGUID) snprintf(problem, sizeof problem, "fmi2Instantiate: no GUID given");
    if (problem[0]) {
        log_text(NULL, name ? name : "?", logger, env, fmi2Error, "logStatusError", problem);
        return NULL;
    }
    Entry entry;
    if (read_entry(&entry, problem, sizeof problem) != 0) {
        log_text(NULL, name, logger, env, fmi2Error, "logStatusError", problem);
        return NULL;
    }
    pthread_mutex_lock(&registry_lock);
    int ok = ensure_python(&entry);
    pthread_mutex_unlock(&registry_lock);
    if (ok != 0) {
        snprintf(problem, sizeof problem, "fmi2Instantiate: %s", python_problem);
        log_text(NULL, name, logger, env, fmi2Error, "logStatusError", problem);
        return NULL;
    }
    if (loggingOn && python_choice[0]) log_text(NULL, name, logger, env, fmi2OK, "logAll", python_choice);
    Component *k = calloc(1, sizeof *k);
    if (!k) return NULL;
    k->magic = COMPONENT_MAGIC;
    k->instance_name = strdup(name);
    k->logger = logger;
    k->environment = env;

    int gil = py.PyGILState_Ensure();
    if (python_started) {
        PyObject *flag = py.PyBool_FromLong(1);
        py.PySys_SetObject(EMBEDDED_MARKER, flag);
        py.Py_DecRef(flag);
    }
    add_to_sys_path(entry.resources, 1);
    if (python_started) /* the environment of the Python this library chose (its site-packages) */
        for (int i = 0; i < chosen.n_paths; i++) add_to_sys_path(chosen.paths[i], 0);
    /* Embedded by this or another of the project's FMUs: this FMU's recorded package folders too,
       when they belong to the running Python's version (compiled modules are version-specific). */
    char running[64] = "";
    if (py.Py_GetVersion) {
        int major = 0, minor = 0;
        if (sscanf(py.Py_GetVersion(), "%d.%d", &major, &minor) == 2) snprintf(running, sizeof running, "%d.%d", major, minor);
    }
    if ((python_started || py.PySys_GetObject(EMBEDDED_MARKER)) && !strcmp(running, entry.python_version))
        for (int i = 0; i < entry.n_python_path; i++) add_to_sys_path(entry.python_path[i], 0);
    char module_name[300];
    snprintf(module_name, sizeof module_name, "%s.fmi2_instance", entry.package);
    PyObject *module = py.PyImport_ImportModule(module_name);
    PyObject *factory = module ? py.PyObject_GetAttrString(module, "instantiate") : NULL;
    PyObject *instance = NULL;
    if (factory) {
        PyObject *args = py.PyTuple_New(6);
        py.PyTuple_SetItem(args, 0, py.PyUnicode_FromString(entry.slave));
        py.PyTuple_SetItem(args, 1, py.PyUnicode_FromString(name));
        py.PyTuple_SetItem(args, 2, py.PyUnicode_FromString(fmuGUID));
        py.PyTuple_SetItem(args, 3, py.PyUnicode_FromString(fmuResourceLocation ? fmuResourceLocation : ""));
        py.PyTuple_SetItem(args, 4, py.PyBool_FromLong(visible));
        py.PyTuple_SetItem(args, 5, py.PyBool_FromLong(loggingOn));
        instance = py.PyObject_CallObject(factory, args);
        py.Py_DecRef(args);
    }
    if (!instance) python_error_text(problem, sizeof problem, "fmi2Instantiate: cannot start the FMU's Python runtime");
    if (module) py.Py_DecRef(module);
    if (factory) py.Py_DecRef(factory);
    if (instance) {
        k->instance = instance;
        k->m_get_real = method_of(instance, "get_real");
        k->m_get_integer = method_of(instance, "get_integer");
        k->m_get_boolean = method_of(instance, "get_boolean");
        k->m_get_string = method_of(instance, "get_string");
        k->m_set_real = method_of(instance, "set_real");
        k->m_set_integer = method_of(instance, "set_integer");
        k->m_set_boolean = method_of(instance, "set_boolean");
        k->m_do_step = method_of(instance, "do_step");
        /* the runtime refuses a wrong GUID or an unusable resource location: it says so here */
        PyObject *failed = method_of(instance, "instantiation_problem");
        fmi2Status status = failed ? call_runtime(k, failed, py.PyTuple_New(0), NULL) : fmi2Error;
        if (failed) py.Py_DecRef(failed);
        if (status != fmi2OK || !k->m_do_step) {
            py.Py_DecRef(instance);
            k->instance = NULL;
            snprintf(problem, sizeof problem, "fmi2Instantiate: instance %s not created", name);
        }
    }
    py.PyGILState_Release(gil);
    if (!k->instance) {
        log_text(NULL, name, logger, env, fmi2Error, "logStatusError", problem);
        free(k->instance_name);
        free(k);
        return NULL;
    }
    pthread_mutex_lock(&registry_lock);
    k->next = components;
    components = k;
    pthread_mutex_unlock(&registry_lock);
    return k;
}

static void free_strings(Component *k) {
    for (size_t i = 0; i < k->n_strings; i++) free(k->strings[i]);
    free(k->strings);
    k->strings = NULL;
    k->n_strings = 0;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
    pthread_mutex_lock(&registry_lock);
    Component **link = &components;
    while (*link && (void *)*link != c) link = &(*link)->next;
    Component *k = *link;
    if (k) *link = k->next;
    pthread_mutex_unlock(&registry_lock);
    if (!k || k->magic != COMPONENT_MAGIC) return; /* unknown or already freed: nothing to do */
    int gil = py.PyGILState_Ensure();
    PyObject *release = method_of(k->instance, "free_instance");
    if (release) {
        call_runtime(k, release, py.PyTuple_New(0), NULL);
        py.Py_DecRef(release);
    }
    PyObject **methods[] = {&k->m_get_real, &k->m_get_integer, &k->m_get_boolean, &k->m_get_string,
                            &k->m_set_real, &k->m_set_integer, &k->m_set_boolean, &k->m_do_step, &k->instance};
    for (size_t i = 0; i < sizeof methods / sizeof *methods; i++)
        if (*methods[i]) { py.Py_DecRef(*methods[i]); *methods[i] = NULL; }
    for (StateHandle *h = k->states, *next; h; h = next) {
        next = h->next;
        release_state(h);
        h->magic = 0;
        free(h);
    }
    py.PyGILState_Release(gil);
    free_strings(k);
    k->magic = 0;
    free(k->instance_name);
    free(k);
}

/* ---- the common pattern: look the component up, take the GIL, call the runtime -------------- */
#define ENTER(c)                                   \
    Component *k = find_component(c);              \
    if (!k) return fmi2Error;                      \
    int gil = py.PyGILState_Ensure();              \
    fmi2Status status
#define LEAVE()                                    \
    {                                              \
        py.PyGILState_Release(gil);                \
        return status;                             \
    }

/* Refuse a call whose arguments C can already see are wrong (the runtime records the error). */
static fmi2Status refuse(Component *k, const char *function, const char *reason) {
    char text[512];
    snprintf(text, sizeof text, "%s: %s", function, reason);
    PyObject *m = method_of(k->instance, "refuse");
    if (!m) { log_component(k, fmi2Error, text); return fmi2Error; }
    fmi2Status status = call_runtime(k, m, args_of(1, py.PyUnicode_FromString(text), NULL), NULL);
    py.Py_DecRef(m);
    return status;
}

/* Call a runtime method by name with a tuple of arguments (stolen). */
static fmi2Status call_named(Component *k, const char *name, PyObject *args, PyObject **payload) {
    PyObject *m = method_of(k->instance, name);
    if (!m) {
        if (args) py.Py_DecRef(args);
        return refuse(k, name, "not implemented by the runtime");
    }
    fmi2Status status = call_runtime(k, m, args, payload);
    py.Py_DecRef(m);
    return status;
}

#define MAX_VALUE_REFERENCES 1000000u

#define CHECK_ARRAYS(function, vr, nvr, value)                                                  \
    if (nvr > MAX_VALUE_REFERENCES) { status = refuse(k, function, "too many value references"); LEAVE(); } \
    if (nvr > 0 && (!vr || !value)) { status = refuse(k, function, "null array"); LEAVE(); }

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                                      const fmi2String categories[]) {
    ENTER(c);
    if (nCategories > 0 && !categories) { status = refuse(k, "fmi2SetDebugLogging", "null category array"); LEAVE(); }
    if (nCategories > 1000) { status = refuse(k, "fmi2SetDebugLogging", "too many categories"); LEAVE(); }
    PyObject *names = py.PyTuple_New((Py_ssize_t)nCategories);
    for (size_t i = 0; names && i < nCategories; i++)
        py.PyTuple_SetItem(names, (Py_ssize_t)i, py.PyUnicode_FromString(categories[i] ? categories[i] : ""));
    status = call_named(k, "set_debug_logging", args_of(2, py.PyBool_FromLong(loggingOn), names), NULL);
    LEAVE();
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                      fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    ENTER(c);
    PyObject *args = py.PyTuple_New(5);
    py.PyTuple_SetItem(args, 0, py.PyBool_FromLong(toleranceDefined));
    py.PyTuple_SetItem(args, 1, py.PyFloat_FromDouble(tolerance));
    py.PyTuple_SetItem(args, 2, py.PyFloat_FromDouble(startTime));
    py.PyTuple_SetItem(args, 3, py.PyBool_FromLong(stopTimeDefined));
    py.PyTuple_SetItem(args, 4, py.PyFloat_FromDouble(stopTime));
    status = call_named(k, "setup_experiment", args, NULL);
    LEAVE();
}

#define SIMPLE_CALL(fmi_name, method)                    \
    EXPORT fmi2Status fmi_name(fmi2Component c) {        \
        ENTER(c);                                        \
        status = call_named(k, method, py.PyTuple_New(0), NULL); \
        LEAVE();                                         \
    }

SIMPLE_CALL(fmi2EnterInitializationMode, "enter_initialization_mode")
SIMPLE_CALL(fmi2ExitInitializationMode, "exit_initialization_mode")
SIMPLE_CALL(fmi2Terminate, "terminate")
SIMPLE_CALL(fmi2Reset, "reset")
SIMPLE_CALL(fmi2CancelStep, "cancel_step")

/* ---- get and set: value references and values travel as packed bytes ------------------------- */
#define GET_NUMERIC(fmi_name, ctype, method)                                                      \
    EXPORT fmi2Status fmi_name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, ctype value[]) { \
        ENTER(c);                                                                                 \
        CHECK_ARRAYS(#fmi_name, vr, nvr, value);                                                  \
        PyObject *payload = NULL;                                                                 \
        status = call_runtime(k, k->method, args_of(1, bytes_of(vr, nvr * sizeof *vr), NULL), &payload); \
        if (status <= fmi2Warning) {                                                              \
            char *data = NULL;                                                                    \
            Py_ssize_t size = 0;                                                                  \
            if (!payload || py.PyBytes_AsStringAndSize(payload, &data, &size) != 0 ||             \
                (size_t)size != nvr * sizeof(ctype)) {                                            \
                py.PyErr_Clear();                                                                 \
                status = refuse(k, #fmi_name, "the runtime returned a malformed value buffer");   \
            } else if (size) {                                                                    \
                memcpy(value, data, (size_t)size);                                                \
            }                                                                                     \
        }                                                                                         \
        if (payload) py.Py_DecRef(payload);                                                       \
        LEAVE();                                                                                  \
    }

GET_NUMERIC(fmi2GetReal, fmi2Real, m_get_real)
GET_NUMERIC(fmi2GetInteger, fmi2Integer, m_get_integer)
GET_NUMERIC(fmi2GetBoolean, fmi2Boolean, m_get_boolean)

#define SET_NUMERIC(fmi_name, ctype, method)                                                      \
    EXPORT fmi2Status fmi_name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const ctype value[]) { \
        ENTER(c);                                                                                 \
        CHECK_ARRAYS(#fmi_name, vr, nvr, value);                                                  \
        status = call_runtime(k, k->method, args_of(2, bytes_of(vr, nvr * sizeof *vr),            \
                                                    bytes_of(value, nvr * sizeof(ctype))), NULL); \
        LEAVE();                                                                                  \
    }

SET_NUMERIC(fmi2SetReal, fmi2Real, m_set_real)
SET_NUMERIC(fmi2SetInteger, fmi2Integer, m_set_integer)
SET_NUMERIC(fmi2SetBoolean, fmi2Boolean, m_set_boolean)

EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    ENTER(c);
    CHECK_ARRAYS("fmi2GetString", vr, nvr, value);
    PyObject *payload = NULL;
    status = call_runtime(k, k->m_get_string, args_of(1, bytes_of(vr, nvr * sizeof *vr), NULL), &payload);
    if (status <= fmi2Warning) {
        if (!payload || py.PyTuple_Size(payload) != (Py_ssize_t)nvr) {
            py.PyErr_Clear();
            status = refuse(k, "fmi2GetString", "the runtime returned a malformed string list");
        } else {
            free_strings(k);
            k->strings = calloc(nvr ? nvr : 1, sizeof *k->strings);
            k->n_strings = nvr;
            for (size_t i = 0; i < nvr; i++) {
                const char *text = py.PyUnicode_AsUTF8AndSize(py.PyTuple_GetItem(payload, (Py_ssize_t)i), NULL);
                k->strings[i] = strdup(text ? text : "");
                value[i] = k->strings[i];
            }
            py.PyErr_Clear();
        }
    }
    if (payload) py.Py_DecRef(payload);
    LEAVE();
}

EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    ENTER(c);
    CHECK_ARRAYS("fmi2SetString", vr, nvr, value);
    PyObject *texts = py.PyTuple_New((Py_ssize_t)nvr);
    for (size_t i = 0; texts && i < nvr; i++) {
        if (!value[i]) {
            py.Py_DecRef(texts);
            status = refuse(k, "fmi2SetString", "null string");
            LEAVE();
        }
        PyObject *text = py.PyUnicode_FromString(value[i]);
        if (!text) { /* not UTF-8 */
            py.PyErr_Clear();
            py.Py_DecRef(texts);
            status = refuse(k, "fmi2SetString", "a string that is not valid UTF-8");
            LEAVE();
        }
        py.PyTuple_SetItem(texts, (Py_ssize_t)i, text);
    }
    status = call_named(k, "set_string", args_of(2, bytes_of(vr, nvr * sizeof *vr), texts), NULL);
    LEAVE();
}

/* ---- stepping ---------------------------------------------------------------------------------- */
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                             fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    ENTER(c);
    PyObject *args = py.PyTuple_New(3);
    py.PyTuple_SetItem(args, 0, py.PyFloat_FromDouble(currentCommunicationPoint));
    py.PyTuple_SetItem(args, 1, py.PyFloat_FromDouble(communicationStepSize));
    py.PyTuple_SetItem(args, 2, py.PyBool_FromLong(noSetFMUStatePriorToCurrentPoint));
    status = call_runtime(k, k->m_do_step, args, NULL);
    LEAVE();
}

#define STATUS_QUERY(fmi_name, ctype, convert)                                                     \
    EXPORT fmi2Status fmi_name(fmi2Component c, const fmi2StatusKind s, ctype *value) {            \
        ENTER(c);                                                                                  \
        if (!value) { status = refuse(k, #fmi_name, "null value pointer"); LEAVE(); }              \
        PyObject *payload = NULL;                                                                  \
        status = call_named(k, "get_status", args_of(2, py.PyUnicode_FromString(#ctype), py.PyLong_FromLong(s)), \
                            &payload);                                                             \
        if (status <= fmi2Warning && payload) { convert; }                                         \
        py.PyErr_Clear();                                                                          \
        if (payload) py.Py_DecRef(payload);                                                        \
        LEAVE();                                                                                   \
    }

STATUS_QUERY(fmi2GetStatus, fmi2Status, *value = (fmi2Status)py.PyLong_AsLong(payload))
STATUS_QUERY(fmi2GetRealStatus, fmi2Real, *value = py.PyFloat_AsDouble(payload))
STATUS_QUERY(fmi2GetIntegerStatus, fmi2Integer, *value = (fmi2Integer)py.PyLong_AsLong(payload))
STATUS_QUERY(fmi2GetBooleanStatus, fmi2Boolean, *value = (fmi2Boolean)py.PyLong_AsLong(payload))

EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    ENTER(c);
    (void)s;
    if (value) *value = "";
    status = call_named(k, "get_status", args_of(2, py.PyUnicode_FromString("fmi2String"), py.PyLong_FromLong(s)),
                        NULL);
    LEAVE();
}

/* ---- capabilities this FMU declares false: refused with a message ------------------------------ */
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                               size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                               const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    ENTER(c);
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    status = refuse(k, "fmi2GetDirectionalDerivative", "not provided (providesDirectionalDerivative=false)");
    LEAVE();
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                              const fmi2Integer order[], const fmi2Real value[]) {
    ENTER(c);
    (void)vr; (void)nvr; (void)order; (void)value;
    status = refuse(k, "fmi2SetRealInputDerivatives", "not supported (canInterpolateInputs=false)");
    LEAVE();
}

EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                               const fmi2Integer order[], fmi2Real value[]) {
    ENTER(c);
    (void)vr; (void)nvr; (void)order; (void)value;
    status = refuse(k, "fmi2GetRealOutputDerivatives", "not supported (maxOutputDerivativeOrder=0)");
    LEAVE();
}

/* ---- FMU state ------------------------------------------------------------------------------- */
static fmi2Status new_state(Component *k, PyObject *state, fmi2FMUstate *handle) {
    StateHandle *h = calloc(1, sizeof *h);
    if (!h) {
        py.Py_DecRef(state);
        return refuse(k, "fmi2GetFMUstate", "out of memory");
    }
    h->magic = STATE_MAGIC;
    h->state = state;
    h->next = k->states;
    k->states = h;
    *handle = h;
    return fmi2OK;
}

/* Keep ``state`` (a new reference, or NULL) in *handle after a runtime call that returned
 * ``status``: overwrite the handle's state if it is one of ours (FMI 2.0), else make a handle. */
static fmi2Status keep_state(Component *k, fmi2FMUstate *handle, PyObject *state, fmi2Status status) {
    if (status > fmi2Warning || !state) {
        if (state) py.Py_DecRef(state);
        return status;
    }
    StateHandle *existing = *handle ? find_state(k, *handle) : NULL;
    if (existing) {
        release_state(existing);
        existing->state = state;
        return status;
    }
    fmi2Status made = new_state(k, state, handle);
    return made != fmi2OK ? made : status;
}

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER(c);
    if (!FMUstate) { status = refuse(k, "fmi2GetFMUstate", "null state pointer"); LEAVE(); }
    PyObject *payload = NULL;
    status = call_named(k, "get_fmu_state", py.PyTuple_New(0), &payload);
    status = keep_state(k, FMUstate, payload, status);
    LEAVE();
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ENTER(c);
    StateHandle *h = FMUstate ? find_state(k, FMUstate) : NULL;
    if (!h) { status = refuse(k, "fmi2SetFMUstate", "not a state of this instance"); LEAVE(); }
    py.Py_IncRef(h->state);
    status = call_named(k, "set_fmu_state", args_of(1, h->state, NULL), NULL);
    LEAVE();
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER(c);
    status = fmi2OK;
    if (!FMUstate || !*FMUstate) LEAVE(); /* FMI 2.0: freeing a NULL state is a no-op */
    StateHandle **link = &k->states;
    while (*link && (void *)*link != *FMUstate) link = &(*link)->next;
    if (!*link) { status = refuse(k, "fmi2FreeFMUstate", "not a state of this instance"); LEAVE(); }
    StateHandle *h = *link;
    *link = h->next;
    release_state(h);
    h->magic = 0;
    free(h);
    *FMUstate = NULL;
    LEAVE();
}

/* The serialised bytes of state handle ``FMUstate`` (made once, then kept by the handle: a host
 * asks for the size and then the bytes). *data stays valid while the handle's state is unchanged. */
static fmi2Status serialized(Component *k, const char *function, fmi2FMUstate FMUstate, char **data,
                             Py_ssize_t *size) {
    StateHandle *h = FMUstate ? find_state(k, FMUstate) : NULL;
    if (!h) return refuse(k, function, "not a state of this instance");
    fmi2Status status = fmi2OK;
    if (!h->serialized) {
        py.Py_IncRef(h->state);
        status = call_named(k, "serialize_fmu_state", args_of(1, h->state, NULL), &h->serialized);
        if (status > fmi2Warning && h->serialized) {
            py.Py_DecRef(h->serialized);
            h->serialized = NULL;
        }
        if (status > fmi2Warning) return status;
    }
    if (!h->serialized || py.PyBytes_AsStringAndSize(h->serialized, data, size) != 0) {
        py.PyErr_Clear();
        return refuse(k, function, "the runtime returned no bytes");
    }
    return status;
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    ENTER(c);
    if (!size) { status = refuse(k, "fmi2SerializedFMUstateSize", "null size pointer"); LEAVE(); }
    char *data = NULL;
    Py_ssize_t length = 0;
    status = serialized(k, "fmi2SerializedFMUstateSize", FMUstate, &data, &length);
    if (status <= fmi2Warning) *size = (size_t)length;
    LEAVE();
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                        size_t size) {
    ENTER(c);
    if (!serializedState) { status = refuse(k, "fmi2SerializeFMUstate", "null buffer"); LEAVE(); }
    char *data = NULL;
    Py_ssize_t length = 0;
    status = serialized(k, "fmi2SerializeFMUstate", FMUstate, &data, &length);
    if (status <= fmi2Warning) {
        if ((size_t)length > size) status = refuse(k, "fmi2SerializeFMUstate", "buffer smaller than fmi2SerializedFMUstateSize");
        else memcpy(serializedState, data, (size_t)length);
    }
    LEAVE();
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                          fmi2FMUstate *FMUstate) {
    ENTER(c);
    if (!FMUstate || (size > 0 && !serializedState) || size > (size_t)PTRDIFF_MAX) {
        status = refuse(k, "fmi2DeSerializeFMUstate", "null or oversized argument");
        LEAVE();
    }
    PyObject *state = NULL;
    status = call_named(k, "deserialize_fmu_state", args_of(1, bytes_of(serializedState, size), NULL), &state);
    status = keep_state(k, FMUstate, state, status);
    LEAVE();
}
