/*
 * Finding, starting and reaching a CPython from the FMUs' binary (python_embedding.c).
 *
 * The binary links no Python. Its C API is looked up with dlsym when the first instance is made:
 * in the host process if it already runs Python (fmpy, libcosimpy), else in the libpython of a
 * CPython found by python_start (VEHICLE_FMU_PYTHON, the Python recorded at build time, python3 on
 * PATH), opened with RTLD_GLOBAL so that extension modules find it. Only functions of Python's
 * stable ABI are used, and the interpreter started here is never finalized.
 */
#ifndef PYTHON_EMBEDDING_H
#define PYTHON_EMBEDDING_H

#include <limits.h>
#include <stddef.h>
#include <sys/types.h>
#include <wchar.h>

typedef struct _object PyObject;
typedef ssize_t Py_ssize_t;

/* The Python C API functions the binary calls, resolved by python_start. */
typedef struct {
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
} PythonApi;

extern PythonApi py;

#define FMU_ENTRY_PATHS 8

/* resources/fmu_entry.txt, written by the build: the FMU's packed package and slave class, the
 * Python it was built with and the third-party modules it imports. */
typedef struct {
    char package[256];
    char slave[256];
    char libpython[PATH_MAX];
    char python_home[PATH_MAX];
    char python_version[16];   /* major.minor of the recorded Python */
    char python_path[FMU_ENTRY_PATHS][PATH_MAX];
    int n_python_path;
    char requires[256];        /* third-party modules the FMU imports, comma separated */
    char resources[PATH_MAX];
} FmuEntry;

/* Read the entry file beside this binary's binaries/<platform>/ folder. 0, or -1 with the reason. */
int fmu_entry_read(FmuEntry *entry, char *problem, size_t size);

/* Resolve the API and make sure an interpreter runs (thread-safe, once per process). 0, or -1
 * with the reason in problem. */
int python_start(const FmuEntry *entry, char *problem, size_t size);

/* Which Python python_start chose and why, for the log ("" before it ran). */
const char *python_choice_text(void);

/* Put the FMU's resources folder first on sys.path and, where this binary (or another of the
 * project's FMU binaries) embedded the interpreter, the chosen Python's and the FMU's recorded
 * package folders after it. Caller holds the GIL. */
void python_prepare_path(const FmuEntry *entry);

/* The pending Python exception's text after "context: " (the exception is cleared); caller holds
 * the GIL. */
void python_error_text(char *buffer, size_t size, const char *context);

#endif
