/* adrc-cosim's export layers for pythonfmu slaves: the part FMI 2.0 and FMI 3.0 share.
 *
 * Included once by each layer (fmi2_python.c here, ../fmi3_export/fmi3_python.c), so each
 * library has its own copy of these static functions and state:
 *  - the Python C-API, resolved at run time with dlsym (see fmi2_python.c's header for why it is
 *    not linked): from the host when it has Python, else from the libpython of the build
 *    (COSIM_LIBPYTHON), loaded with RTLD_GLOBAL;
 *  - Python's start-up: initialised only if the host has not done it (its home the build's
 *    unless PYTHONHOME says), the GIL released at once (every call takes it with
 *    PyGILState_Ensure), never finalised;
 *  - the slave loader (Python text compiled into the library) run once in a namespace of its
 *    own, under one lock (ensure_ready);
 *  - the text of a Python exception, by the loader's describe() (py_error_text);
 *  - the value-reference list, a variable's name, the forwarding of the slave's log queue and
 *    the FMU-state box (StateBox), which hold no FMI type (python_slave.h: what needs the
 *    layer's types).
 * A layer defines its own instances, state machine and logging (the FMI 2.0 and FMI 3.0
 * logger callbacks differ) on top.
 */
#ifndef COSIM_PYTHON_RUNTIME_H
#define COSIM_PYTHON_RUNTIME_H

#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <wchar.h>

#ifndef COSIM_LIBPYTHON
#define COSIM_LIBPYTHON ""
#endif
#ifndef COSIM_PYTHONHOME
#define COSIM_PYTHONHOME ""
#endif
#ifndef COSIM_LAYER_VERSION
#define COSIM_LAYER_VERSION "adrc-cosim"
#endif

/* the version of this layer, also in resources/cosim_export_layer.txt of the FMU */
__attribute__((visibility("default"))) const char cosim_export_layer_version[] = COSIM_LAYER_VERSION;

/* ------------------------------------------------------------------ the Python C-API */
typedef struct _object PyObject;
typedef ssize_t Py_ssize_t;
typedef int PyGILState_STATE;
#define PY_FILE_INPUT 257
/* the callee may use args[-1] (a bound method puts self there: no argument tuple is made) */
#define PY_VECTORCALL_ARGUMENTS_OFFSET ((size_t)1 << (8 * sizeof(size_t) - 1))

#define PY_API(X)                                                                         \
    X(int, Py_IsInitialized, (void))                                                      \
    X(void, Py_InitializeEx, (int))                                                       \
    X(void, Py_SetPythonHome, (const wchar_t *))                                          \
    X(wchar_t *, Py_DecodeLocale, (const char *, size_t *))                               \
    X(void *, PyEval_SaveThread, (void))                                                  \
    X(PyGILState_STATE, PyGILState_Ensure, (void))                                        \
    X(void, PyGILState_Release, (PyGILState_STATE))                                       \
    X(void, Py_IncRef, (PyObject *))                                                      \
    X(void, Py_DecRef, (PyObject *))                                                      \
    X(PyObject *, Py_CompileStringExFlags, (const char *, const char *, int, void *, int)) \
    X(PyObject *, PyEval_EvalCode, (PyObject *, PyObject *, PyObject *))                  \
    X(PyObject *, PyDict_New, (void))                                                     \
    X(int, PyDict_SetItemString, (PyObject *, const char *, PyObject *))                  \
    X(PyObject *, PyDict_GetItemString, (PyObject *, const char *))                       \
    X(PyObject *, PyObject_CallFunctionObjArgs, (PyObject *, ...))                        \
    X(PyObject *, PyObject_Vectorcall, (PyObject *, PyObject *const *, size_t, PyObject *)) \
    X(PyObject *, PyObject_CallNoArgs, (PyObject *))                                      \
    X(PyObject *, PyObject_GetAttr, (PyObject *, PyObject *))                             \
    X(int, PyObject_SetAttr, (PyObject *, PyObject *, PyObject *))                        \
    X(PyObject *, PyObject_GetItem, (PyObject *, PyObject *))                             \
    X(int, PyObject_SetItem, (PyObject *, PyObject *, PyObject *))                        \
    X(int, PyObject_IsTrue, (PyObject *))                                                 \
    X(PyObject *, PyFloat_FromDouble, (double))                                           \
    X(double, PyFloat_AsDouble, (PyObject *))                                             \
    X(PyObject *, PyLong_FromLong, (long))                                                \
    X(PyObject *, PyLong_FromLongLong, (long long))                                       \
    X(long long, PyLong_AsLongLong, (PyObject *))                                         \
    X(long, PyLong_AsLong, (PyObject *))                                                  \
    X(PyObject *, PyBool_FromLong, (long))                                                \
    X(PyObject *, PyUnicode_FromString, (const char *))                                   \
    X(const char *, PyUnicode_AsUTF8, (PyObject *))                                       \
    X(PyObject *, PyList_New, (Py_ssize_t))                                               \
    X(int, PyList_SetItem, (PyObject *, Py_ssize_t, PyObject *))                          \
    X(PyObject *, PyList_GetItem, (PyObject *, Py_ssize_t))                               \
    X(Py_ssize_t, PyList_Size, (PyObject *))                                              \
    X(int, PyList_SetSlice, (PyObject *, Py_ssize_t, Py_ssize_t, PyObject *))             \
    X(PyObject *, PySequence_List, (PyObject *))                                          \
    X(PyObject *, PyTuple_GetItem, (PyObject *, Py_ssize_t))                              \
    X(Py_ssize_t, PyTuple_Size, (PyObject *))                                             \
    X(PyObject *, PyBytes_FromStringAndSize, (const char *, Py_ssize_t))                  \
    X(int, PyBytes_AsStringAndSize, (PyObject *, char **, Py_ssize_t *))                  \
    X(PyObject *, PyErr_Occurred, (void))                                                 \
    X(void, PyErr_Fetch, (PyObject **, PyObject **, PyObject **))                         \
    X(void, PyErr_Clear, (void))

#define PY_DECLARE(ret, name, args) ret(*name) args;
static struct { PY_API(PY_DECLARE) PyObject *none; } py;

static pthread_mutex_t g_init_lock = PTHREAD_MUTEX_INITIALIZER;
static int g_ready;           /* the API is resolved and Python runs */

/* ------------------------------------------------------------------ start-up */
static const char *resolve_api(void) {
    void *lib = RTLD_DEFAULT;
    if (!dlsym(RTLD_DEFAULT, "Py_IsInitialized")) {
        /* a host without Python: the libpython this layer was built against */
        if (!COSIM_LIBPYTHON[0] || !(lib = dlopen(COSIM_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL)))
            return "the host has no Python and the libpython of the build (" COSIM_LIBPYTHON ") cannot be loaded";
    }
#define PY_RESOLVE(ret, name, args) \
    if (!(*(void **)&py.name = dlsym(lib, #name))) return "the Python C-API lacks " #name;
    PY_API(PY_RESOLVE)
    if (!(py.none = dlsym(lib, "_Py_NoneStruct"))) return "the Python C-API lacks _Py_NoneStruct";
    return NULL;
}

static const char *start_python(void) {
    const char *problem = resolve_api();
    if (problem) return problem;
    if (!py.Py_IsInitialized()) {
        /* this layer's libpython: its standard library is the build's unless PYTHONHOME says */
        if (!getenv("PYTHONHOME") && COSIM_PYTHONHOME[0]) {
            static wchar_t *home;
            if (!home) home = py.Py_DecodeLocale(COSIM_PYTHONHOME, NULL);
            if (home) py.Py_SetPythonHome(home);
        }
        py.Py_InitializeEx(0);
        py.PyEval_SaveThread(); /* release the GIL: every call takes it with PyGILState_Ensure */
    }
    return NULL;
}


/* run the loader's Python text once in a namespace of its own (GIL held); the namespace (a new
 * reference, kept for good: the library is never unloaded) or NULL */
static PyObject *run_loader(const char *source, const char *filename) {
    PyObject *code = py.Py_CompileStringExFlags(source, filename, PY_FILE_INPUT, NULL, -1);
    PyObject *ns = py.PyDict_New(), *name = py.PyUnicode_FromString("adrc_cosim_slave_loader"), *done = NULL;
    if (code && ns && name && py.PyDict_SetItemString(ns, "__name__", name) == 0)
        done = py.PyEval_EvalCode(code, ns, ns);
    py.Py_DecRef(code);
    py.Py_DecRef(name);
    py.Py_DecRef(done);
    if (!done) { py.PyErr_Clear(); py.Py_DecRef(ns); return NULL; }
    return ns;
}

/* Python started and the layer's loader bound, once per library (`bind_loader` runs with the
 * GIL held); NULL, or why not */
static const char *ensure_ready(const char *(*bind_loader)(void)) {
    const char *problem = NULL;
    pthread_mutex_lock(&g_init_lock);
    if (!g_ready) {
        problem = start_python();
        if (!problem) {
            PyGILState_STATE gil = py.PyGILState_Ensure();
            problem = bind_loader();
            py.PyGILState_Release(gil);
        }
        g_ready = problem == NULL;
    }
    pthread_mutex_unlock(&g_init_lock);
    return problem;
}

/* the pending Python exception as one line by the loader's describe(type, value), cleared
 * (GIL held); a new reference or NULL */
static PyObject *py_error_text(PyObject *describe) {
    PyObject *type, *value, *tb;
    py.PyErr_Fetch(&type, &value, &tb);
    PyObject *text = py.PyObject_CallFunctionObjArgs(describe, type ? type : py.none, value ? value : py.none, NULL);
    py.PyErr_Clear();
    py.Py_DecRef(type);
    py.Py_DecRef(value);
    py.Py_DecRef(tb);
    return text;
}

/* ------------------------------------------------------------------ helpers of both layers */
/* value references as a Python list (GIL held) */
static PyObject *py_vr_list(const unsigned int vr[], size_t n) {
    PyObject *list = py.PyList_New((Py_ssize_t)n);
    for (size_t i = 0; list && i < n; i++) py.PyList_SetItem(list, (Py_ssize_t)i, py.PyLong_FromLong((long)vr[i]));
    return list;
}

/* item `vr` of the loader's tuple of variable names, for a message (GIL held) */
static const char *py_name_at(PyObject *names, unsigned int vr) {
    PyObject *n = py.PyTuple_GetItem(names, (Py_ssize_t)vr);
    const char *s = n ? py.PyUnicode_AsUTF8(n) : NULL;
    if (!s) py.PyErr_Clear();
    return s ? s : "?";
}

/* a layer's way to hand one slave message to the host's logger */
typedef void (*py_log_sink)(void *instance, long status, const char *category, const char *text);

/* the slave's queued log() messages, each turned into (status, category, text) by the loader's
 * log_entry and handed to `sink` (unless its status is OK and logging is off), then the queue
 * emptied (GIL held) */
static void py_forward_queue(PyObject *queue, PyObject *log_entry, int logging_on, py_log_sink sink, void *instance) {
    if (!queue) return;
    Py_ssize_t n = py.PyList_Size(queue);
    if (n <= 0) {
        if (n < 0) py.PyErr_Clear();
        return;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *entry = py.PyObject_CallFunctionObjArgs(log_entry, py.PyList_GetItem(queue, i), NULL);
        if (!entry) { py.PyErr_Clear(); continue; }
        long status = py.PyLong_AsLong(py.PyTuple_GetItem(entry, 0));
        const char *category = py.PyUnicode_AsUTF8(py.PyTuple_GetItem(entry, 1));
        const char *text = py.PyUnicode_AsUTF8(py.PyTuple_GetItem(entry, 2));
        if (category && text && (status != 0 || logging_on)) sink(instance, status, category, text);
        py.PyErr_Clear();
        py.Py_DecRef(entry);
    }
    py.PyList_SetSlice(queue, 0, n, NULL);
    py.PyErr_Clear();
}

/* an FMU state: the slave's state object, its bytes once serialised, and (FMI 3.0) the mode it
 * was taken in; `magic` tells a state of this layer from anything else */
typedef struct { unsigned magic; int mode; PyObject *state; PyObject *bytes; } StateBox;

static StateBox *py_box_of(void *s, unsigned magic) {
    StateBox *b = s;
    return b && b->magic == magic ? b : NULL;
}

static void py_free_box(StateBox *b) {
    b->magic = 0;
    py.Py_DecRef(b->state);
    py.Py_DecRef(b->bytes);
    free(b);
}

/* put a new state (and its bytes, if known) into *s, replacing one already there (FMI 2.0 and
 * 3.0 say so); takes both references (GIL held); 0, or -1 without a state or memory */
static int py_store_box(void **s, unsigned magic, int mode, PyObject *state, PyObject *bytes) {
    StateBox *b = state ? calloc(1, sizeof *b) : NULL;
    if (!b) {
        py.Py_DecRef(state);
        py.Py_DecRef(bytes);
        return -1;
    }
    if (py_box_of(*s, magic)) py_free_box(*s);
    b->magic = magic;
    b->mode = mode;
    b->state = state;
    b->bytes = bytes;
    *s = b;
    return 0;
}

#endif
