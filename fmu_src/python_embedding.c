/*
 * Finding and starting a CPython for the project's FMU binary; see python_embedding.h.
 *
 * A C host has no Python: this file chooses one (choose_python), checks that its home holds a
 * standard library before starting it (Py_InitializeEx ends the process otherwise), starts it
 * once and never finalizes it. In a Python host (fmpy, libcosimpy) it only resolves the running
 * interpreter's API.
 */
#define _GNU_SOURCE
#include "python_embedding.h"

#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

PythonApi py;

static pthread_mutex_t start_lock = PTHREAD_MUTEX_INITIALIZER;
static int python_ready = 0;    /* the API is resolved and an interpreter runs */
static int python_started = 0;  /* this library started that interpreter (a C host) */
/* Set in sys by whichever of the project's FMU libraries started the interpreter: a second FMU
 * loaded into the same C host then knows it must add its recorded site-packages too. */
#define EMBEDDED_MARKER "_vehicle_estimator_fmu_embedded"
static char python_problem[1024] = "";

/* Text of the pending Python exception (cleared); caller holds the GIL. */
void python_error_text(char *buffer, size_t size, const char *context) {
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


/* resources/fmu_entry.txt beside this library's binaries/<platform>/ folder (key=value lines). */
int fmu_entry_read(FmuEntry *entry, char *problem, size_t size) {
    memset(entry, 0, sizeof *entry);
    Dl_info info;
    if (!dladdr((void *)&fmu_entry_read, &info) || !info.dli_fname) {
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
        else if (!strcmp(key, "python_path") && entry->n_python_path < FMU_ENTRY_PATHS)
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

static PythonChoice chosen;            /* the Python this library started (start_lock) */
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
static int query_python(const char *program, const FmuEntry *entry, PythonChoice *choice, char *why, size_t size) {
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
static int recorded_python(const FmuEntry *entry, PythonChoice *choice, char *why, size_t size) {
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
static int choose_python(const FmuEntry *entry) {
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

/* Resolve the API and make sure an interpreter runs; with start_lock held. */
static int ensure_python(const FmuEntry *entry) {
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

int python_start(const FmuEntry *entry, char *problem, size_t size) {
    pthread_mutex_lock(&start_lock);
    int ok = ensure_python(entry);
    if (ok != 0) snprintf(problem, size, "%s", python_problem);
    pthread_mutex_unlock(&start_lock);
    return ok;
}

const char *python_choice_text(void) { return python_choice; }

void python_prepare_path(const FmuEntry *entry) {
    if (python_started) {
        PyObject *flag = py.PyBool_FromLong(1);
        py.PySys_SetObject(EMBEDDED_MARKER, flag);
        py.Py_DecRef(flag);
    }
    add_to_sys_path(entry->resources, 1);
    if (python_started) /* the environment of the Python this library chose (its site-packages) */
        for (int i = 0; i < chosen.n_paths; i++) add_to_sys_path(chosen.paths[i], 0);
    /* Embedded by this or another of the project's FMUs: this FMU's recorded package folders too,
       when they belong to the running Python's version (compiled modules are version-specific). */
    char running[64] = "";
    if (py.Py_GetVersion) {
        int major = 0, minor = 0;
        if (sscanf(py.Py_GetVersion(), "%d.%d", &major, &minor) == 2) snprintf(running, sizeof running, "%d.%d", major, minor);
    }
    if ((python_started || py.PySys_GetObject(EMBEDDED_MARKER)) && !strcmp(running, entry->python_version))
        for (int i = 0; i < entry->n_python_path; i++) add_to_sys_path(entry->python_path[i], 0);
}
