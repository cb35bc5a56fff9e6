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
 *  - the value-reference list, a variable's name, the forwarding of the slave's log queue,
 *    the planned exchange of Float64/Real values (Exchange: one set of value references read
 *    or written in C by the slave's plan) and the FMU-state box (StateBox), which hold no FMI
 *    type (python_slave.h: what needs the layer's types).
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
static struct { PY_API(PY_DECLARE) PyObject *none, *true_, *false_; } py;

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
    if (!(py.true_ = dlsym(lib, "_Py_TrueStruct"))) return "the Python C-API lacks _Py_TrueStruct";
    if (!(py.false_ = dlsym(lib, "_Py_FalseStruct"))) return "the Python C-API lacks _Py_FalseStruct";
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

/* ------------------------------------------------------------------ the planned exchange */
/* A host exchanges the same few sets of value references every step. Each set is planned once
 * (an "exchange": the value references, their Python list, and the slave's plan of it); with a
 * plan, every value is read or written in C by the access the plan gives for its variable
 * (getattr(obj, key), obj[key] or obj()), with no Python frame and no list. The plan comes from
 * the layer's planner, `planner(vrs, setting)`: FMI 2.0 the guard's (cosim/fmu_guard.py), FMI 3.0
 * the loader's (slave_loader3.py); None, or no planner, is the slave's generic get/set. Value
 * references are unsigned int (fmi2ValueReference, and fmi3ValueReference's uint32_t). */
enum { A_ATTR = 0, A_ITEM = 1, A_CALL = 2 };

typedef struct {           /* how to reach one variable: getattr(obj, key), obj[key] or obj() */
    int kind;
    PyObject *obj, *key;   /* borrowed from Exchange.plan */
} Access;

typedef struct {           /* one set of value references a host exchanges */
    size_t n;
    unsigned int *vrs;
    PyObject *vr_list;     /* [vr, ...] for the slave's generic get/set */
    PyObject *plan;        /* the planner's tuple of (kind, obj, key) per variable, or NULL */
    Access *access;        /* the plan, unpacked (NULL: the generic path) */
} Exchange;

#define N_CACHE 4
typedef struct {           /* the last N_CACHE sets of one direction, replaced round-robin */
    Exchange slot[N_CACHE];
    int next;
} ExchangeCache;

static void py_clear_exchange(Exchange *e) {
    free(e->vrs);
    free(e->access);
    py.Py_DecRef(e->vr_list);
    py.Py_DecRef(e->plan);
    memset(e, 0, sizeof *e);
}

/* forget every planned set (GIL held): the plans hold the slave's objects */
static void py_clear_exchanges(ExchangeCache *cache) {
    for (int i = 0; i < N_CACHE; i++) py_clear_exchange(&cache->slot[i]);
    cache->next = 0;
}

/* the planner's plan of a set of n value references, unpacked; NULL for the generic path (GIL held) */
static Access *py_unpack_plan(PyObject *plan, size_t n) {
    if (!plan || plan == py.none || py.PyTuple_Size(plan) != (Py_ssize_t)n) return NULL;
    Access *a = calloc(n ? n : 1, sizeof *a);
    for (size_t i = 0; a && i < n; i++) {
        PyObject *item = py.PyTuple_GetItem(plan, (Py_ssize_t)i);
        a[i].kind = item ? (int)py.PyLong_AsLong(py.PyTuple_GetItem(item, 0)) : -1;
        a[i].obj = item ? py.PyTuple_GetItem(item, 1) : NULL;
        a[i].key = item ? py.PyTuple_GetItem(item, 2) : NULL;
        if (a[i].kind < A_ATTR || a[i].kind > A_CALL || !a[i].obj || !a[i].key) { free(a); a = NULL; }
    }
    py.PyErr_Clear();
    return a;
}

/* the cached exchange of this set of value references, planned on first use by `planner` (may be
 * NULL) (GIL held); NULL without memory (a Python error pending) */
static Exchange *py_exchange_of(PyObject *planner, ExchangeCache *cache, const unsigned int vr[], size_t n, int setting) {
    for (int i = 0; i < N_CACHE; i++) {
        Exchange *e = &cache->slot[i];
        if (e->n == n && e->vrs && memcmp(e->vrs, vr, n * sizeof *vr) == 0) return e;
    }
    Exchange *e = &cache->slot[cache->next];
    cache->next = (cache->next + 1) % N_CACHE;
    py_clear_exchange(e);
    PyObject *list = py_vr_list(vr, n);
    unsigned int *copy = malloc(n * sizeof *vr);
    if (!list || !copy) { py.Py_DecRef(list); free(copy); return NULL; }
    memcpy(copy, vr, n * sizeof *vr);
    PyObject *plan = NULL;
    if (planner) {
        PyObject *flag = py.PyBool_FromLong(setting);
        plan = py.PyObject_CallFunctionObjArgs(planner, list, flag, NULL);
        py.Py_DecRef(flag);
        if (!plan) py.PyErr_Clear(); /* the generic path then says what is wrong */
    }
    e->n = n; e->vrs = copy; e->vr_list = list;
    e->access = py_unpack_plan(plan, n);
    if (e->access) e->plan = plan; else py.Py_DecRef(plan);
    return e;
}

/* one variable's value by its access (a new reference, NULL on a Python error) */
static PyObject *py_read_access(const Access *a) {
    return a->kind == A_ATTR ? py.PyObject_GetAttr(a->obj, a->key)
         : a->kind == A_ITEM ? py.PyObject_GetItem(a->obj, a->key) : py.PyObject_CallNoArgs(a->obj);
}

/* set one variable by its access; 0 on success */
static int py_write_access(const Access *a, PyObject *v) {
    if (a->kind == A_ATTR) return py.PyObject_SetAttr(a->obj, a->key, v);
    if (a->kind == A_ITEM) return py.PyObject_SetItem(a->obj, a->key, v);
    PyObject *args[2] = {NULL, v};
    PyObject *r = py.PyObject_Vectorcall(a->obj, args + 1, 1 | PY_VECTORCALL_ARGUMENTS_OFFSET, NULL);
    py.Py_DecRef(r);
    return r ? 0 : -1;
}

/* the planned read of every variable into value[] (float(v) of each); 0, or -1 on a Python
 * error (pending) (GIL held) */
static int py_read_planned(const Exchange *e, double value[]) {
    for (size_t i = 0; i < e->n; i++) {
        PyObject *v = py_read_access(&e->access[i]);
        if (!v) return -1;
        value[i] = py.PyFloat_AsDouble(v);
        py.Py_DecRef(v);
        if (value[i] == -1.0 && py.PyErr_Occurred()) return -1;
    }
    return 0;
}

/* the planned write of value[] (as Python floats); 0, or -1 on a Python error (pending) (GIL held) */
static int py_write_planned(const Exchange *e, const double value[]) {
    for (size_t i = 0; i < e->n; i++) {
        PyObject *v = py.PyFloat_FromDouble(value[i]);
        int done = v && py_write_access(&e->access[i], v) == 0;
        py.Py_DecRef(v);
        if (!done) return -1;
    }
    return 0;
}

/* *obj: a Python float of x, made again only when x changed (a host's step size rarely does);
 * NULL without memory (GIL held) */
static PyObject *py_float_kept(PyObject **obj, double *kept, double x) {
    if (!*obj || x != *kept) {
        py.Py_DecRef(*obj);
        *obj = py.PyFloat_FromDouble(x);
        *kept = x;
    }
    return *obj;
}

/* an FMU state: the slave's state object, its bytes once serialised, and the instance's part of
 * it: the lifecycle state (mode) it was taken in and the end of the last successful step (time);
 * `magic` tells a state of this layer from anything else */
typedef struct { unsigned magic; int mode; double time; PyObject *state; PyObject *bytes; } StateBox;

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

/* put a new state (and its bytes, if known) taken in `mode` at `time` into *s, replacing one
 * already there (FMI 2.0 and 3.0 say so); takes both references (GIL held); 0, or -1 without a
 * state or memory */
static int py_store_box(void **s, unsigned magic, int mode, double time, PyObject *state, PyObject *bytes) {
    StateBox *b = state ? calloc(1, sizeof *b) : NULL;
    if (!b) {
        py.Py_DecRef(state);
        py.Py_DecRef(bytes);
        return -1;
    }
    if (py_box_of(*s, magic)) py_free_box(*s);
    b->magic = magic;
    b->mode = mode;
    b->time = time;
    b->state = state;
    b->bytes = bytes;
    *s = b;
    return 0;
}

#endif
