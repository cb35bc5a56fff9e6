/* adrc-cosim's FMI 2.0 co-simulation export layer for pythonfmu slaves.
 *
 * Built by cosim/export_layer.py into binaries/linux64/<modelIdentifier>.so of each FMU, in
 * place of pythonfmu's stock libpythonfmu-export.so. The slave (pythonfmu's Fmi2Slave
 * subclass in the FMU's resources) is loaded by the stock layer's contract, by the Python text
 * of slave_loader.py compiled into this library (SLAVE_LOADER_SOURCE, see slave_loader.inc).
 *
 * What differs from the stock layer:
 *  - Python is initialised only if the host has not done it, and never finalised: no worker
 *    thread, nothing runs at unload (the library is linked with -z nodelete, so dlclose keeps
 *    it mapped and a reload finds its state again).
 *  - Every call takes the GIL (PyGILState_Ensure/Release): any host thread may call.
 *  - The slave's methods are bound once per instance; a call builds no strings and looks up
 *    no method by name. fmi2GetReal/fmi2SetReal of a set of value references seen before
 *    read or write each variable by the access plan the guard (cosim/fmu_guard.py) gave for
 *    that set (the slave's attribute, a vector item or the variable's accessor), with no
 *    Python frame; a slave without the guard gets its generic get_real/set_real.
 *  - Every call returns its FMI 2.0 status: the state machine of FMI 2.0 co-simulation is
 *    tracked per instance, and a call not allowed in the current state, with an argument of
 *    the wrong type or causality, a NaN or infinite value, a bad step, or that raises in
 *    Python, returns fmi2Error with a message through the host's fmi2CallbackLogger; the
 *    instance is then in the error state, where only fmi2Terminate, fmi2Reset and
 *    fmi2FreeInstance are accepted.
 *  - An FMU state (fmi2GetFMUstate, and serialised) carries the instance's lifecycle state and
 *    last successful time with the slave's state: set into a fresh instance, of this process or
 *    another, it continues as the saved one would have (python_slave.h).
 *
 * What this layer and the FMI 3.0 one do alike is in python_runtime.h (Python, the loader, the
 * planned exchange) and python_slave.h (instantiation, binding, the lifecycle calls, the FMU
 * state); the FMI functions here check their arguments and state, then call it.
 *
 * The Python C-API is resolved at run time with dlsym, not linked: the symbols are taken from
 * the host when it has them (a Python host, or a C host with libpython preloaded), else the
 * libpython this library was built against (COSIM_LIBPYTHON) is loaded with RTLD_GLOBAL.
 * Linking -lpython3.x instead would load a second, uninitialised copy of Python into a host
 * whose python executable has libpython built in (a static interpreter), and leaving the
 * symbols undefined would make dlopen(RTLD_NOW) fail in a host without libpython. Hence no
 * Python.h here: only the few opaque types and functions of the stable C-API used below.
 */
#include "fmi2Functions.h"
#include "python_runtime.h"

static const char SLAVE_LOADER_SOURCE[] =
#include "slave_loader.inc"
    ;

static PyObject *g_load, *g_instantiate, *g_describe, *g_log_entry; /* slave_loader.py */

/* ------------------------------------------------------------------ instances */
enum { S_INSTANTIATED = 1, S_INIT = 2, S_STEP_COMPLETE = 4, S_STEP_FAILED = 8, S_TERMINATED = 16, S_ERROR = 32 };
enum { VT_NONE = 0, VT_REAL = 1, VT_INTEGER = 2, VT_BOOLEAN = 3, VT_STRING = 4 };
enum { SET_NEVER = 0, SET_ALWAYS = 1, SET_BEFORE_INIT_END = 2 };
/* the order of slave_loader.METHODS */
enum { M_SETUP, M_ENTER, M_EXIT, M_STEP, M_TERMINATE, M_GET_REAL, M_GET_INTEGER, M_GET_BOOLEAN,
       M_GET_STRING, M_SET_REAL, M_SET_INTEGER, M_SET_BOOLEAN, M_SET_STRING, M_GET_STATE,
       M_SET_STATE, M_STATE_TO_BYTES, M_STATE_FROM_BYTES, N_METHODS };
typedef struct {
    int state;
    int logging_on;
    char *name;
    fmi2CallbackFunctions cb;
    int can_state, can_serialize;
    PyObject *cls, *resources, *slave, *methods[N_METHODS], *table_obj, *names, *log_queue;
    PyObject *planner;          /* the guard's plan(vrs, setting) of this slave's Real sets (cosim/fmu_guard.py) */
    const unsigned char *table; /* per value reference: type * 4 + SET_*, 0xFF unknown */
    Py_ssize_t n_table;
    ExchangeCache gets, sets;  /* the planned sets of fmi2GetReal and fmi2SetReal */
    fmi2Real last_time;
    PyObject *h_obj;       /* the last step size as a Python float (a host's step rarely changes) */
    fmi2Real h_val;
    char *strings[64];     /* what the last fmi2GetString returned (kept until the next) */
    size_t n_strings;
} Instance;

#define STATE_MAGIC 0xC05135u /* of this layer's StateBox (python_runtime.h) */
/* the lifecycle states an FMU state may be taken in (fmi2GetFMUstate's mask below) */
#define STATE_MODES (S_INSTANTIATED | S_INIT | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED)
static const char CAN_GET_AND_SET[] = "canGetAndSetFMUstate", CAN_SERIALIZE[] = "canSerializeFMUstate";

/* ------------------------------------------------------------------ logging */
static void emit(fmi2CallbackLogger logger, fmi2ComponentEnvironment env, const char *name,
                 fmi2Status status, const char *category, const char *text) {
    /* the logger's message is a printf format: '%' must be doubled */
    size_t n = strlen(text), k = 0;
    char *escaped = malloc(2 * n + 1);
    if (!escaped) return;
    for (size_t i = 0; i < n; i++) {
        if (text[i] == '%') escaped[k++] = '%';
        escaped[k++] = text[i];
    }
    escaped[k] = 0;
    logger(env, name, status, category, escaped);
    free(escaped);
}

static void log_to(Instance *c, fmi2Status status, const char *fmt, ...) {
    char text[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    if (c->cb.logger && (status != fmi2OK || c->logging_on))
        emit(c->cb.logger, c->cb.componentEnvironment, c->name, status,
             status >= fmi2Error ? "logStatusError" : status == fmi2Warning ? "logStatusWarning" : "logAll", text);
}

static fmi2Status refuse(Instance *c, const char *fmt, ...) {
    char text[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    log_to(c, fmi2Error, "%s", text);
    c->state = S_ERROR;
    return fmi2Error;
}

/* the slave's queued log() messages, to the host's logger (GIL held) */
static void log_sink(void *instance, long status, const char *category, const char *text) {
    Instance *c = instance;
    if (c->cb.logger) emit(c->cb.logger, c->cb.componentEnvironment, c->name, (fmi2Status)status, category, text);
}

static void forward_logs(Instance *c) {
    py_forward_queue(c->log_queue, g_log_entry, c->logging_on, log_sink, c);
}

#define LAYER_STATUS fmi2Status
#define LAYER_OK fmi2OK
#define LAYER_ERROR fmi2Error
#include "python_slave.h" /* py_failed, call, the slave's lifecycle, set_values, the FMU state */

static const char *state_name(int state) {
    switch (state) {
    case S_INSTANTIATED: return "instantiated";
    case S_INIT: return "initialization mode";
    case S_STEP_COMPLETE: return "step complete";
    case S_STEP_FAILED: return "step failed";
    case S_TERMINATED: return "terminated";
    default: return "error";
    }
}

/* whether `call` is allowed now (else refused: logged, error state) */
static int allowed(Instance *c, int mask, const char *call) {
    if (c->state & mask) return 1;
    refuse(c, "%s: not allowed in state '%s'%s", call, state_name(c->state),
           c->state == S_ERROR ? " (after an earlier error only fmi2Terminate, fmi2Reset and fmi2FreeInstance are)" : "");
    return 0;
}

/* compile slave_loader.py once into a namespace of this library (GIL held) */
/* the loader's functions, bound once (GIL held) */
static const char *start_loader(void) {
    PyObject *ns = run_loader(SLAVE_LOADER_SOURCE, "<adrc-cosim slave_loader.py>");
    if (!ns) return "the slave loader did not start in the host's Python";
    g_load = py.PyDict_GetItemString(ns, "load");
    g_instantiate = py.PyDict_GetItemString(ns, "instantiate");
    g_describe = py.PyDict_GetItemString(ns, "describe");
    g_log_entry = py.PyDict_GetItemString(ns, "log_entry");
    return NULL; /* ns stays alive with its functions: this library is never unloaded */
}

/* ------------------------------------------------------------------ binding a slave */
static void unbind(Instance *c) {
    unbind_slave(c);
}

/* a new slave object of the class and its bound methods (GIL held); 0 on a Python error */
static int bind(Instance *c, int visible) {
    PyObject *got = bind_slave(c, visible, 3); /* (slave, methods, table, names, log_queue, planner) */
    int ok = got != NULL;
    py.Py_DecRef(got);
    return ok;
}

static void free_instance(Instance *c) {
    release_slave(c);
    for (size_t i = 0; i < c->n_strings; i++) free(c->strings[i]);
    free(c->name);
    free(c);
}

/* ------------------------------------------------------------------ inquiry and set-up */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    Instance *c = comp;
    (void)n; (void)categories;
    if (!c) return fmi2Error;
    c->logging_on = on != fmi2False;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (!functions || !functions->logger) return NULL; /* FMI 2.0: the logger is required */
    const char *name = instanceName ? instanceName : "";
    Instance *c = calloc(1, sizeof *c);
    if (!c || !(c->name = strdup(name))) { free(c); return NULL; }
    c->cb = *functions;
    c->logging_on = loggingOn != fmi2False;
    int args_ok = instanceName && instanceName[0] && fmuType == fmi2CoSimulation && guid && resourceLocation;
    return instantiate_slave(c, "fmi2Instantiate", args_ok ? NULL : "expected a non-empty instance name, fmi2CoSimulation, "
                             "a GUID and a resource location (this FMU is for co-simulation only)",
                             resourceLocation, guid, visible != fmi2False);
}

void fmi2FreeInstance(fmi2Component comp) {
    if (comp) free_instance(comp);
}

#define INSTANCE(comp, mask, fmi_name)                   \
    Instance *c = (Instance *)(comp);                    \
    if (!c) return fmi2Error;                            \
    if (!allowed(c, (mask), fmi_name)) return fmi2Error;

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    INSTANCE(comp, S_INSTANTIATED, "fmi2SetupExperiment")
    if (check_experiment(c, "fmi2SetupExperiment", toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime) != fmi2OK)
        return fmi2Error;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *t0 = py.PyFloat_FromDouble(startTime);
    PyObject *t1 = stopTimeDefined ? py.PyFloat_FromDouble(stopTime) : (py.Py_IncRef(py.none), py.none);
    PyObject *tol = toleranceDefined ? py.PyFloat_FromDouble(tolerance) : (py.Py_IncRef(py.none), py.none);
    PyObject *r = call(c, M_SETUP, "fmi2SetupExperiment", t0, t1, tol);
    py.Py_DecRef(t0); py.Py_DecRef(t1); py.Py_DecRef(tol); py.Py_DecRef(r);
    py.PyGILState_Release(gil);
    if (!r) return fmi2Error;
    c->last_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    INSTANCE(comp, S_INSTANTIATED, "fmi2EnterInitializationMode")
    return call_simple(c, M_ENTER, "fmi2EnterInitializationMode", S_INIT);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    INSTANCE(comp, S_INIT, "fmi2ExitInitializationMode")
    return call_simple(c, M_EXIT, "fmi2ExitInitializationMode", S_STEP_COMPLETE);
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    INSTANCE(comp, S_STEP_COMPLETE | S_STEP_FAILED | S_ERROR, "fmi2Terminate")
    return terminate_slave(c, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component comp) {
    INSTANCE(comp, S_INSTANTIATED | S_INIT | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR, "fmi2Reset")
    return reset_slave(c, "fmi2Reset");
}

/* ------------------------------------------------------------------ variables */
static const char *type_name(int t) {
    static const char *names[] = {"unknown", "Real", "Integer", "Boolean", "String"};
    return t >= 0 && t <= VT_STRING ? names[t] : "unknown";
}

/* the variable's name for a message (GIL held) */
static const char *var_name(Instance *c, fmi2ValueReference vr) {
    return py_name_at(c->names, vr);
}

/* refuse unless every value reference is a variable of type `vt` (and settable now, when `setting`) */
static fmi2Status check_vrs(Instance *c, const char *fmi_name, const fmi2ValueReference vr[], size_t n, int vt, int setting) {
    for (size_t i = 0; i < n; i++) {
        unsigned code = vr[i] < (fmi2ValueReference)c->n_table ? c->table[vr[i]] : 0xFFu;
        if (code == 0xFFu) return refuse(c, "%s: unknown value reference %u", fmi_name, vr[i]);
        if ((int)(code >> 2) != vt) {
            PyGILState_STATE gil = py.PyGILState_Ensure();
            fmi2Status s = refuse(c, "%s: %s (value reference %u) is a %s variable, not %s", fmi_name,
                                  var_name(c, vr[i]), vr[i], type_name((int)(code >> 2)), type_name(vt));
            py.PyGILState_Release(gil);
            return s;
        }
        int when = (int)(code & 3u);
        if (setting && when != SET_ALWAYS && !(when == SET_BEFORE_INIT_END && (c->state & (S_INSTANTIATED | S_INIT)))) {
            PyGILState_STATE gil = py.PyGILState_Ensure();
            fmi2Status s = when == SET_BEFORE_INIT_END
                ? refuse(c, "%s: %s (value reference %u) is a fixed parameter: set it before initialisation ends",
                         fmi_name, var_name(c, vr[i]), vr[i])
                : refuse(c, "%s: %s (value reference %u) is not an input or parameter", fmi_name, var_name(c, vr[i]), vr[i]);
            py.PyGILState_Release(gil);
            return s;
        }
    }
    return fmi2OK;
}

#define S_GET (S_INIT | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED)
#define S_SET (S_INSTANTIATED | S_INIT | S_STEP_COMPLETE)

/* the state and argument checks a get or set of `value` starts with (as FMI 3.0's CHECK_ARGS) */
#define CHECK_ARGS(mask, fmi_name, value, vt, setting)                                           \
    INSTANCE(comp, mask, fmi_name)                                                              \
    if (n == 0) return fmi2OK;                                                                  \
    if (!vr || !value) return refuse(c, "%s: NULL value reference or value array", fmi_name);  \
    if (check_vrs(c, fmi_name, vr, n, vt, setting) != fmi2OK) return fmi2Error;

/* the slave's generic get_real(vrs) into value[]; 0 on success, 1 on a wrong result (GIL held) */
static int read_generic(Instance *c, const Exchange *e, fmi2Real value[]) {
    PyObject *r = py.PyObject_CallFunctionObjArgs(c->methods[M_GET_REAL], e->vr_list, NULL);
    if (!r) return -1;
    int status = 0;
    if (py.PyList_Size(r) != (Py_ssize_t)e->n) {
        py.PyErr_Clear();
        status = 1;
    } else {
        for (size_t i = 0; i < e->n; i++) value[i] = py.PyFloat_AsDouble(py.PyList_GetItem(r, (Py_ssize_t)i));
        if (py.PyErr_Occurred()) status = -1;
    }
    py.Py_DecRef(r);
    return status;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    INSTANCE(comp, S_GET, "fmi2GetReal")
    if (n == 0) return fmi2OK;
    if (!vr || !value) return refuse(c, "fmi2GetReal: NULL value reference or value array");
    if (check_vrs(c, "fmi2GetReal", vr, n, VT_REAL, 0) != fmi2OK) {
        for (size_t i = 0; i < n; i++) value[i] = NAN;
        return fmi2Error;
    }
    PyGILState_STATE gil = py.PyGILState_Ensure();
    Exchange *e = py_exchange_of(c->planner, &c->gets, vr, n, 0);
    int got = !e ? -1 : e->access ? py_read_planned(e, value) : read_generic(c, e, value);
    fmi2Status status = fmi2OK;
    if (got < 0) status = py_failed(c, "fmi2GetReal");
    else if (got > 0) status = refuse(c, "fmi2GetReal: the slave returned not a list of %zu values", n);
    else forward_logs(c);
    py.PyGILState_Release(gil);
    return status;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    CHECK_ARGS(S_SET, "fmi2SetReal", value, VT_REAL, 1)
    for (size_t i = 0; i < n; i++)
        if (!isfinite(value[i])) {
            PyGILState_STATE gil = py.PyGILState_Ensure();
            fmi2Status s = refuse(c, "fmi2SetReal: %s (value reference %u): non-finite value %g",
                                  var_name(c, vr[i]), vr[i], value[i]);
            py.PyGILState_Release(gil);
            return s;
        }
    PyGILState_STATE gil = py.PyGILState_Ensure();
    Exchange *e = py_exchange_of(c->planner, &c->sets, vr, n, 1);
    int done = e != NULL;
    if (e && e->access) {
        done = py_write_planned(e, value) == 0;
    } else if (e) {
        PyObject *values = py.PyList_New((Py_ssize_t)n), *r = NULL;
        for (size_t i = 0; values && i < n; i++) py.PyList_SetItem(values, (Py_ssize_t)i, py.PyFloat_FromDouble(value[i]));
        r = values ? py.PyObject_CallFunctionObjArgs(c->methods[M_SET_REAL], e->vr_list, values, NULL) : NULL;
        done = r != NULL;
        py.Py_DecRef(values);
        py.Py_DecRef(r);
    }
    fmi2Status status = done ? fmi2OK : py_failed(c, "fmi2SetReal");
    if (status == fmi2OK) forward_logs(c);
    py.PyGILState_Release(gil);
    return status;
}

/* Integer, Boolean and String: the slave's generic get/set with lists (GIL held inside) */
static PyObject *get_values(Instance *c, int m, const char *fmi_name, const fmi2ValueReference vr[], size_t n) {
    PyObject *list = py_vr_list(vr, n);
    PyObject *r = list ? call(c, m, fmi_name, list, NULL, NULL) : NULL;
    py.Py_DecRef(list);
    if (r && py.PyList_Size(r) != (Py_ssize_t)n) {
        PyObject *as_list = py.PySequence_List(r);
        py.Py_DecRef(r);
        r = as_list;
        if (!r || py.PyList_Size(r) != (Py_ssize_t)n) {
            py.Py_DecRef(r);
            py.PyErr_Clear();
            refuse(c, "%s: the slave returned not %zu values", fmi_name, n);
            return NULL;
        }
    }
    return r;
}

static fmi2Status get_ints(fmi2Component comp, const fmi2ValueReference vr[], size_t n, int out[], int vt, int m, const char *fmi_name) {
    CHECK_ARGS(S_GET, fmi_name, out, vt, 0)
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *r = get_values(c, m, fmi_name, vr, n);
    fmi2Status status = r ? fmi2OK : fmi2Error;
    for (size_t i = 0; r && i < n; i++) {
        PyObject *item = py.PyList_GetItem(r, (Py_ssize_t)i);
        out[i] = vt == VT_BOOLEAN ? py.PyObject_IsTrue(item) == 1 : (int)py.PyLong_AsLong(item);
    }
    if (r && py.PyErr_Occurred()) status = py_failed(c, fmi_name);
    py.Py_DecRef(r);
    py.PyGILState_Release(gil);
    return status;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    return get_ints(c, vr, n, value, VT_INTEGER, M_GET_INTEGER, "fmi2GetInteger");
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    return get_ints(c, vr, n, value, VT_BOOLEAN, M_GET_BOOLEAN, "fmi2GetBoolean");
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    INSTANCE(comp, S_GET, "fmi2GetString")
    if (n == 0) return fmi2OK;
    if (!vr || !value) return refuse(c, "fmi2GetString: NULL value reference or value array");
    if (n > sizeof c->strings / sizeof c->strings[0])
        return refuse(c, "fmi2GetString: at most %zu values per call", sizeof c->strings / sizeof c->strings[0]);
    if (check_vrs(c, "fmi2GetString", vr, n, VT_STRING, 0) != fmi2OK) return fmi2Error;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *r = get_values(c, M_GET_STRING, "fmi2GetString", vr, n);
    fmi2Status status = r ? fmi2OK : fmi2Error;
    for (size_t i = 0; i < c->n_strings; i++) free(c->strings[i]);
    c->n_strings = 0;
    for (size_t i = 0; r && i < n; i++) {
        const char *s = py.PyUnicode_AsUTF8(py.PyList_GetItem(r, (Py_ssize_t)i));
        c->strings[c->n_strings++] = strdup(s ? s : "");
        value[i] = c->strings[i];
    }
    if (r && py.PyErr_Occurred()) status = py_failed(c, "fmi2GetString");
    py.Py_DecRef(r);
    py.PyGILState_Release(gil);
    return status;
}

static fmi2Status set_ints(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const int in[], int vt, int m, const char *fmi_name) {
    CHECK_ARGS(S_SET, fmi_name, in, vt, 1)
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *values = py.PyList_New((Py_ssize_t)n);
    for (size_t i = 0; values && i < n; i++)
        py.PyList_SetItem(values, (Py_ssize_t)i, vt == VT_BOOLEAN ? py.PyBool_FromLong(in[i] != fmi2False) : py.PyLong_FromLong(in[i]));
    fmi2Status status = set_values(c, m, fmi_name, vr, n, values);
    py.PyGILState_Release(gil);
    return status;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    return set_ints(c, vr, n, value, VT_INTEGER, M_SET_INTEGER, "fmi2SetInteger");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    return set_ints(c, vr, n, value, VT_BOOLEAN, M_SET_BOOLEAN, "fmi2SetBoolean");
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    CHECK_ARGS(S_SET, "fmi2SetString", value, VT_STRING, 1)
    for (size_t i = 0; i < n; i++)
        if (!value[i]) return refuse(c, "fmi2SetString: NULL string for value reference %u", vr[i]);
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *values = py.PyList_New((Py_ssize_t)n);
    for (size_t i = 0; values && i < n; i++) py.PyList_SetItem(values, (Py_ssize_t)i, py.PyUnicode_FromString(value[i]));
    fmi2Status status = set_values(c, M_SET_STRING, "fmi2SetString", vr, n, values);
    py.PyGILState_Release(gil);
    return status;
}

/* ------------------------------------------------------------------ stepping */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    INSTANCE(comp, S_STEP_COMPLETE, "fmi2DoStep")
    if (check_step(c, "fmi2DoStep", t, h) != fmi2OK) return fmi2Error;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *r = call_step(c, t, h);
    fmi2Status status;
    if (!r) {
        status = py_failed(c, "fmi2DoStep");
    } else {
        int done = py.PyObject_IsTrue(r);
        py.Py_DecRef(r);
        if (done < 0) status = py_failed(c, "fmi2DoStep");
        else if (done) { status = fmi2OK; c->last_time = t + h; }
        else { status = fmi2Discard; c->state = S_STEP_FAILED; }
        if (c->state != S_ERROR) forward_logs(c);
    }
    py.PyGILState_Release(gil);
    return status;
}

#define STATUS_MASK (S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED)

/* a status inquiry this layer has nothing for: fmi2Discard with a warning */
#define STATUS_NOT_PROVIDED(fn, T, what)                                              \
    fmi2Status fn(fmi2Component comp, const fmi2StatusKind s, T *value) {             \
        INSTANCE(comp, STATUS_MASK, #fn)                                               \
        (void)s; (void)value;                                                          \
        log_to(c, fmi2Warning, "%s: %s", #fn, what);                                   \
        return fmi2Discard;                                                            \
    }

/* fmi2OK when the host asks for `kind`, the one this inquiry has, with somewhere to put it; else
 * fmi2Discard with a warning */
static fmi2Status status_kind(Instance *c, fmi2StatusKind s, const void *value, fmi2StatusKind kind, const char *fmi_name,
                              const char *kind_name) {
    if (s == kind && value) return fmi2OK;
    log_to(c, fmi2Warning, "%s: only %s is provided", fmi_name, kind_name);
    return fmi2Discard;
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    INSTANCE(comp, 0, "fmi2CancelStep (no step is ever in progress: fmi2DoStep is synchronous)")
    return fmi2Error;
}

STATUS_NOT_PROVIDED(fmi2GetStatus, fmi2Status, "no status kind is provided (fmi2DoStep is synchronous)")

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    INSTANCE(comp, STATUS_MASK, "fmi2GetRealStatus")
    fmi2Status status = status_kind(c, s, value, fmi2LastSuccessfulTime, "fmi2GetRealStatus", "fmi2LastSuccessfulTime");
    if (status == fmi2OK) *value = c->last_time;
    return status;
}

STATUS_NOT_PROVIDED(fmi2GetIntegerStatus, fmi2Integer, "no integer status is provided")

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value) {
    INSTANCE(comp, STATUS_MASK, "fmi2GetBooleanStatus")
    fmi2Status status = status_kind(c, s, value, fmi2Terminated, "fmi2GetBooleanStatus", "fmi2Terminated");
    if (status == fmi2OK) *value = fmi2False; /* a slave never asks to end the simulation */
    return status;
}

STATUS_NOT_PROVIDED(fmi2GetStringStatus, fmi2String, "no string status is provided")

/* ------------------------------------------------------------------ not provided */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    INSTANCE(comp, S_GET, "fmi2GetDirectionalDerivative")
    return refuse(c, "fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative is false)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    INSTANCE(comp, S_SET, "fmi2SetRealInputDerivatives")
    return refuse(c, "fmi2SetRealInputDerivatives: not provided (canInterpolateInputs is false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    INSTANCE(comp, S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED, "fmi2GetRealOutputDerivatives")
    return refuse(c, "fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder is 0)");
}

/* ------------------------------------------------------------------ FMU state (python_slave.h)
 * FMI 2.0's co-simulation state table allows fmi2GetFMUstate and fmi2SetFMUstate in every state
 * from instantiated to terminated (never in stepInProgress, which this layer never is in). After
 * fmi2Error, FMI 2.0 (2.1.3) says a host "can try" to restart from a state taken before with
 * fmi2SetFMUstate; this layer keeps refusing it in the error state, as it always has, so that its
 * error state stays what every refusal there says (only fmi2Terminate, fmi2Reset and
 * fmi2FreeInstance, and fmi2FreeFMUstate, are accepted): a host restarts with fmi2Reset, then
 * fmi2SetFMUstate into the instantiated instance. In an allowed state, the instance
 * takes the lifecycle state the FMU state was taken in, whatever its own: a state of step complete
 * set into a fresh instance (instantiated) is stepped at once; a state of instantiated set into a
 * terminated instance makes it instantiated, to be initialised again; one taken after a step
 * that failed (stepFailed) is in stepFailed again. */
#define STATE_MASK STATE_MODES

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *s) {
    INSTANCE(comp, STATE_MASK, "fmi2GetFMUstate")
    return get_state(c, s, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate s) {
    INSTANCE(comp, STATE_MASK, "fmi2SetFMUstate")
    return set_state(c, s, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *s) {
    INSTANCE(comp, STATE_MASK | S_ERROR, "fmi2FreeFMUstate")
    return free_state(c, s, "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate s, size_t *size) {
    INSTANCE(comp, STATE_MASK, "fmi2SerializedFMUstateSize")
    return state_size(c, s, size, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate s, fmi2Byte out[], size_t size) {
    INSTANCE(comp, STATE_MASK, "fmi2SerializeFMUstate")
    return serialize_state(c, s, out, size, "fmi2SerializeFMUstate", "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte in[], size_t size, fmi2FMUstate *s) {
    INSTANCE(comp, STATE_MASK, "fmi2DeSerializeFMUstate")
    return deserialize_state(c, in, size, s, "fmi2DeSerializeFMUstate", "fmi2SerializeFMUstate");
}
