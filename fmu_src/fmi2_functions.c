/*
 * FMI 2.0 co-simulation functions of the project's Python FMUs (every FMU built by build_fmu.py).
 *
 * Thin: each fmi2 function looks its component up, takes the GIL, forwards the call to the FMU's
 * packed Python runtime (resources/<package>/fmi2_instance.py) and returns the runtime's status.
 * The Python side owns the FMI state machine, the value-reference and type checks, sub-stepping
 * and the FMU state; this file marshals arguments and checks what Python cannot see: null and
 * unknown pointers. The signatures are the standard's: fmi2Functions.h (fmi2_headers/) declares
 * every function this file defines, so the compiler checks each one. Finding and starting the
 * interpreter is python_embedding.c.
 *
 * Why not pythonfmu's binary (docs/fmus.md): it leaves the Python C API unresolved, so a plain C
 * host cannot load it (undefined symbol _Py_NoneStruct); it maps any Python exception to fmi2Fatal,
 * after which the host crashes; and it calls Py_Finalize when unloaded, which aborts processes at
 * exit. Here:
 *
 *  - Every status comes from the Python runtime, which never returns fmi2Fatal; a Python exception
 *    that escapes it anyway is logged and returned as fmi2Error.
 *  - A component or FMU-state pointer that this library did not hand out (or already freed) is
 *    answered with fmi2Error and never dereferenced: live ones are kept in a registry.
 */
#include "fmi2Functions.h"

#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "python_embedding.h"

static pthread_mutex_t registry_lock = PTHREAD_MUTEX_INITIALIZER;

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

/* ---- instantiation --------------------------------------------------------------------------- */
static PyObject *method_of(PyObject *instance, const char *name) {
    PyObject *m = py.PyObject_GetAttrString(instance, name);
    if (!m) py.PyErr_Clear();
    return m;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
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
    FmuEntry entry;
    if (fmu_entry_read(&entry, problem, sizeof problem) != 0) {
        log_text(NULL, name, logger, env, fmi2Error, "logStatusError", problem);
        return NULL;
    }
    char why[1024];
    if (python_start(&entry, why, sizeof why) != 0) {
        snprintf(problem, sizeof problem, "fmi2Instantiate: %s", why);
        log_text(NULL, name, logger, env, fmi2Error, "logStatusError", problem);
        return NULL;
    }
    if (loggingOn && python_choice_text()[0]) log_text(NULL, name, logger, env, fmi2OK, "logAll", python_choice_text());
    Component *k = calloc(1, sizeof *k);
    if (!k) return NULL;
    k->magic = COMPONENT_MAGIC;
    k->instance_name = strdup(name);
    k->logger = logger;
    k->environment = env;

    int gil = py.PyGILState_Ensure();
    python_prepare_path(&entry);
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

void fmi2FreeInstance(fmi2Component c) {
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

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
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

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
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
    fmi2Status fmi_name(fmi2Component c) {        \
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
    fmi2Status fmi_name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, ctype value[]) { \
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
    fmi2Status fmi_name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const ctype value[]) { \
        ENTER(c);                                                                                 \
        CHECK_ARRAYS(#fmi_name, vr, nvr, value);                                                  \
        status = call_runtime(k, k->method, args_of(2, bytes_of(vr, nvr * sizeof *vr),            \
                                                    bytes_of(value, nvr * sizeof(ctype))), NULL); \
        LEAVE();                                                                                  \
    }

SET_NUMERIC(fmi2SetReal, fmi2Real, m_set_real)
SET_NUMERIC(fmi2SetInteger, fmi2Integer, m_set_integer)
SET_NUMERIC(fmi2SetBoolean, fmi2Boolean, m_set_boolean)

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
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

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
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
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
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
    fmi2Status fmi_name(fmi2Component c, const fmi2StatusKind s, ctype *value) {            \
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

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    ENTER(c);
    (void)s;
    if (value) *value = "";
    status = call_named(k, "get_status", args_of(2, py.PyUnicode_FromString("fmi2String"), py.PyLong_FromLong(s)),
                        NULL);
    LEAVE();
}

/* ---- capabilities this FMU declares false: refused with a message ------------------------------ */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                               size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                               const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    ENTER(c);
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    status = refuse(k, "fmi2GetDirectionalDerivative", "not provided (providesDirectionalDerivative=false)");
    LEAVE();
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                              const fmi2Integer order[], const fmi2Real value[]) {
    ENTER(c);
    (void)vr; (void)nvr; (void)order; (void)value;
    status = refuse(k, "fmi2SetRealInputDerivatives", "not supported (canInterpolateInputs=false)");
    LEAVE();
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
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

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER(c);
    if (!FMUstate) { status = refuse(k, "fmi2GetFMUstate", "null state pointer"); LEAVE(); }
    PyObject *payload = NULL;
    status = call_named(k, "get_fmu_state", py.PyTuple_New(0), &payload);
    status = keep_state(k, FMUstate, payload, status);
    LEAVE();
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ENTER(c);
    StateHandle *h = FMUstate ? find_state(k, FMUstate) : NULL;
    if (!h) { status = refuse(k, "fmi2SetFMUstate", "not a state of this instance"); LEAVE(); }
    py.Py_IncRef(h->state);
    status = call_named(k, "set_fmu_state", args_of(1, h->state, NULL), NULL);
    LEAVE();
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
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

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    ENTER(c);
    if (!size) { status = refuse(k, "fmi2SerializedFMUstateSize", "null size pointer"); LEAVE(); }
    char *data = NULL;
    Py_ssize_t length = 0;
    status = serialized(k, "fmi2SerializedFMUstateSize", FMUstate, &data, &length);
    if (status <= fmi2Warning) *size = (size_t)length;
    LEAVE();
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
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

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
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
