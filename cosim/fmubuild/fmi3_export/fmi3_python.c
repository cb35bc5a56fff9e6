/* adrc-cosim's FMI 3.0 co-simulation export layer for pythonfmu3 slaves.
 *
 * Built by cosim/export_layer.py into binaries/x86_64-linux/<modelIdentifier>.so of each FMI 3.0
 * edition, in place of pythonfmu3's stock libpythonfmu-export.so. The slave (pythonfmu3's
 * Fmi3Slave subclass in the FMU's resources) is loaded by the stock layer's contract, by the
 * Python text of ../fmi2_export/slave_loader.py followed by slave_loader3.py, compiled into this
 * library (SLAVE_LOADER_SOURCE).
 *
 * Shared with the FMI 2.0 layer (../fmi2_export/python_runtime.h): the Python C-API resolved at
 * run time, Python started only if the host has not, never finalised, the GIL taken on every
 * call, the loader run once; and (../fmi2_export/python_slave.h) instantiation, binding, the
 * lifecycle calls and the FMU-state functions, which this file's FMI functions wrap. What
 * differs from pythonfmu3's stock layer:
 *  - no worker thread and nothing at unload (linked with -z nodelete);
 *  - the FMI 3.0 co-simulation state machine is tracked per instance (Instantiated,
 *    InitializationMode, StepMode, Terminated, and the error and fatal states); a call not
 *    allowed in the current state, a value reference that is unknown, of another type or not
 *    settable now, a value count (nValues) that does not match the variables' sizes, a NaN or
 *    infinite Float64, a bad step, or a Python exception returns fmi3Error with a message
 *    through the host's logMessage callback, and the instance is in the error state: there
 *    only the fmi3Get functions (for diagnostics), the FMU-state functions, fmi3Terminate
 *    (accepted, the slave is not called), fmi3Reset and fmi3FreeInstance are accepted;
 *  - a slave's do_step result (pythonfmu3's Fmi3StepResult, or a bool) is the status of
 *    fmi3DoStep, with its terminateSimulation; earlyReturn and eventHandlingNeeded are false,
 *    lastSuccessfulTime is the end of the step (its start after a step that did not succeed);
 *    a status Fatal from the slave, or Python finalised by the host, is the fatal state;
 *  - fmi3GetFloat64/fmi3SetFloat64 of a set of scalar Float64 value references seen before read
 *    or write each variable by the plan the loader gave for that set (slave_loader3.plan3: the
 *    slave kit's subscript, pythonfmu3's default attribute, or the variable's own accessor),
 *    in C with no Python list and no frame of pythonfmu3's generic get/set (the planned
 *    exchange of ../fmi2_export/python_runtime.h, which the FMI 2.0 layer uses with the
 *    guard's plans); every check above comes first, on every call; a set with an array, or
 *    a variable without a plan, takes the generic path; fmi3DoStep keeps its step size as a
 *    Python float while it does not change and reads a bool result without attribute lookups;
 *  - fmi3EnterInitializationMode calls the slave's setup_experiment(startTime) first (the
 *    stock layer never calls it);
 *  - FMU state only where the model description allows it (canGetAndSetFMUState,
 *    canSerializeFMUState), the state carrying the instance's lifecycle state and last
 *    successful time, so that a fresh instance (of this process or another) continues from it;
 *  - model exchange, scheduled execution, event mode, clocks, configuration mode, derivatives
 *    and the types no pythonfmu3 slave has are refused with fmi3Error and a log line;
 *    fmi3InstantiateModelExchange and fmi3InstantiateScheduledExecution return NULL.
 */
#include "fmi3Functions.h"
#include "python_runtime.h"

static const char SLAVE_LOADER_SOURCE[] =
#include "slave_loader.inc"
#include "slave_loader3.inc"
    ;

/* the loader's functions (slave_loader.py, slave_loader3.py) and two attribute names */
static PyObject *g_load, *g_instantiate, *g_describe, *g_log_entry, *g_status_attr, *g_terminate_attr;

/* ------------------------------------------------------------------ instances */
enum { S_INSTANTIATED = 1, S_INIT = 2, S_STEP = 4, S_TERMINATED = 8, S_ERROR = 16, S_FATAL = 32 };
#define S_LIVE (S_INSTANTIATED | S_INIT | S_STEP | S_TERMINATED)
#define S_GET (S_INIT | S_STEP | S_TERMINATED | S_ERROR) /* in the error state: for diagnostics */
#define S_SET (S_INSTANTIATED | S_INIT | S_STEP)
/* the type codes of slave_loader3.TYPES3; VT_OTHER: a type this layer does not exchange */
enum { VT_NONE = 0, VT_FLOAT64 = 1, VT_INT32 = 2, VT_BOOLEAN = 3, VT_STRING = 4, VT_INT64 = 5, VT_UINT64 = 6,
       VT_FLOAT32 = 7, VT_INT8 = 8, VT_UINT8 = 9, VT_INT16 = 10, VT_UINT16 = 11, VT_UINT32 = 12, VT_BINARY = 13,
       VT_OTHER = 15 };
enum { SET_NEVER = 0, SET_ALWAYS = 1, SET_BEFORE_INIT_END = 2 };
/* the order of slave_loader3.METHODS3 */
enum { M_SETUP, M_ENTER, M_EXIT, M_STEP, M_TERMINATE, M_GET_FLOAT64, M_GET_INT32, M_GET_INT64, M_GET_BOOLEAN,
       M_GET_STRING, M_SET_FLOAT64, M_SET_INT32, M_SET_INT64, M_SET_BOOLEAN, M_SET_STRING, M_GET_STATE,
       M_SET_STATE, M_STATE_TO_BYTES, M_STATE_FROM_BYTES, N_METHODS };

typedef struct {
    int state;
    int logging_on;
    char *name;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logger; /* may be NULL: then nothing is logged */
    int can_state, can_serialize;
    PyObject *cls, *resources, *slave, *methods[N_METHODS], *table_obj, *names, *log_queue;
    PyObject *planner;             /* the loader's plan(vrs, setting) of this slave's Float64 sets */
    const unsigned char *table;    /* per value reference: type * 4 + SET_*, 0xFF unknown */
    size_t *sizes;                 /* per value reference: its number of values */
    Py_ssize_t n_table;
    ExchangeCache gets, sets;      /* the planned sets of fmi3GetFloat64 and fmi3SetFloat64 */
    fmi3Float64 last_time;
    PyObject *h_obj;               /* the last step size as a Python float (a host's step rarely changes) */
    fmi3Float64 h_val;
    char **strings;                /* what the last fmi3GetString returned (kept until the next) */
    size_t n_strings;
} Instance;

#define STATE_MAGIC 0xC05136u /* of this layer's StateBox (python_runtime.h) */
/* the lifecycle states a serialised FMU state may be taken in (not the error state: its state is
 * for diagnostics in this process) */
#define STATE_MODES S_LIVE
static const char CAN_GET_AND_SET[] = "canGetAndSetFMUState", CAN_SERIALIZE[] = "canSerializeFMUState";

/* ------------------------------------------------------------------ logging */
static const char *category_of(fmi3Status status) {
    switch (status) {
    case fmi3OK: return "logAll";
    case fmi3Warning: return "logStatusWarning";
    case fmi3Discard: return "logStatusDiscard";
    case fmi3Error: return "logStatusError";
    default: return "logStatusFatal";
    }
}

static void log_to(Instance *c, fmi3Status status, const char *fmt, ...) {
    if (!c->logger || (status == fmi3OK && !c->logging_on)) return;
    char text[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    c->logger(c->env, status, category_of(status), text); /* FMI 3.0: the message is not a format */
}

/* log `text` as an error and enter the error state (never leaving the fatal state) */
static fmi3Status refuse(Instance *c, const char *fmt, ...) {
    char text[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    log_to(c, fmi3Error, "%s", text);
    if (c->state != S_FATAL) c->state = S_ERROR;
    return fmi3Error;
}

/* the slave's queued log() messages, to the host's logger (GIL held) */
static void log_sink(void *instance, long status, const char *category, const char *text) {
    Instance *c = instance;
    if (c->logger) c->logger(c->env, (fmi3Status)status, category, text);
}

static void forward_logs(Instance *c) {
    py_forward_queue(c->log_queue, g_log_entry, c->logging_on, log_sink, c);
}

#define LAYER_STATUS fmi3Status
#define LAYER_OK fmi3OK
#define LAYER_ERROR fmi3Error
#include "python_slave.h" /* py_failed, call, the slave's lifecycle, set_values, the FMU state */

static const char *state_name(int state) {
    switch (state) {
    case S_INSTANTIATED: return "Instantiated";
    case S_INIT: return "Initialization Mode";
    case S_STEP: return "Step Mode";
    case S_TERMINATED: return "Terminated";
    case S_ERROR: return "error";
    default: return "fatal";
    }
}

/* fmi3OK when `call` may run now; else fmi3Error (refused: logged, error state), or fmi3Fatal
 * when the host has finalised Python under the instance */
static fmi3Status check_call(Instance *c, int mask, const char *call) {
    if (!(c->state & mask)) {
        const char *why = c->state == S_FATAL ? " (after a fatal error only fmi3FreeInstance is)"
                        : c->state == S_ERROR ? " (after an error only fmi3Get*, the FMU-state functions, "
                                                "fmi3Terminate, fmi3Reset and fmi3FreeInstance are)" : "";
        return refuse(c, "%s: not allowed in state '%s'%s", call, state_name(c->state), why);
    }
    if (!py.Py_IsInitialized()) {
        c->state = S_FATAL;
        log_to(c, fmi3Fatal, "%s: the host has finalised Python", call);
        return fmi3Fatal;
    }
    return fmi3OK;
}

#define INSTANCE(comp, mask, fmi_name)                                   \
    Instance *c = (Instance *)(comp);                                    \
    if (!c) return fmi3Error;                                            \
    { fmi3Status s_ = check_call(c, (mask), fmi_name); if (s_ != fmi3OK) return s_; }

/* ------------------------------------------------------------------ start-up and binding */
static const char *start_loader(void) {
    PyObject *ns = run_loader(SLAVE_LOADER_SOURCE, "<adrc-cosim slave_loader.py + slave_loader3.py>");
    if (!ns) return "the slave loader did not start in the host's Python";
    g_load = py.PyDict_GetItemString(ns, "load3");
    g_instantiate = py.PyDict_GetItemString(ns, "instantiate3");
    g_describe = py.PyDict_GetItemString(ns, "describe");
    g_log_entry = py.PyDict_GetItemString(ns, "log_entry");
    g_status_attr = py.PyUnicode_FromString("status");
    g_terminate_attr = py.PyUnicode_FromString("terminateSimulation");
    if (!g_load || !g_instantiate || !g_describe || !g_log_entry || !g_status_attr || !g_terminate_attr)
        return "the slave loader lacks a function";
    return NULL; /* ns stays alive with its functions: this library is never unloaded */
}

static void unbind(Instance *c) {
    unbind_slave(c);
    free(c->sizes);
    c->sizes = NULL;
}

/* the sizes tuple of instantiate3 into c->sizes (GIL held); 0 on a wrong tuple */
static int unpack_sizes(Instance *c, PyObject *sizes) {
    if (!sizes || py.PyTuple_Size(sizes) != c->n_table) return 0;
    c->sizes = calloc(c->n_table ? (size_t)c->n_table : 1, sizeof *c->sizes);
    for (Py_ssize_t i = 0; c->sizes && i < c->n_table; i++) {
        long n = py.PyLong_AsLong(py.PyTuple_GetItem(sizes, i));
        if (n < 0) return 0;
        c->sizes[i] = (size_t)n;
    }
    return c->sizes != NULL;
}

/* a new slave object of the class and its bound methods (GIL held); 0 on a Python error */
static int bind(Instance *c, int visible) {
    PyObject *got = bind_slave(c, visible, 4); /* (slave, methods, table, sizes, names, log_queue, planner) */
    int ok = got && unpack_sizes(c, py.PyTuple_GetItem(got, 3));
    py.Py_DecRef(got);
    return ok;
}

static void free_strings(Instance *c) {
    for (size_t i = 0; i < c->n_strings; i++) free(c->strings[i]);
    free(c->strings);
    c->strings = NULL;
    c->n_strings = 0;
}

static void free_instance(Instance *c) {
    release_slave(c);
    free(c->sizes);
    free_strings(c);
    free(c->name);
    free(c);
}

/* ------------------------------------------------------------------ inquiry, instantiation */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance comp, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[]) {
    Instance *c = comp;
    (void)nCategories; (void)categories;
    if (!c) return fmi3Error;
    c->logging_on = loggingOn;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                         fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    /* event mode is never needed (no event ever asked for), no early return, no intermediate update */
    (void)eventModeUsed; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    Instance *c = calloc(1, sizeof *c);
    if (!c || !(c->name = strdup(instanceName ? instanceName : ""))) { free(c); return NULL; }
    c->env = instanceEnvironment;
    c->logger = logMessage;
    c->logging_on = loggingOn;
    int args_ok = instanceName && instanceName[0] && instantiationToken && resourcePath;
    return instantiate_slave(c, "fmi3InstantiateCoSimulation", args_ok ? NULL : "expected a non-empty instance name, "
                             "an instantiation token and a resource path", resourcePath, instantiationToken, visible);
}

/* an interface this FMU does not have: NULL, with a message when there is a logger */
static void not_instantiated(const char *call, fmi3InstanceEnvironment env, fmi3LogMessageCallback logger) {
    if (logger)
        logger(env, fmi3Error, "logStatusError", call[0] ? call : "?");
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                          fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    not_instantiated("fmi3InstantiateModelExchange: this FMU is for co-simulation only", instanceEnvironment, logMessage);
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                               fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    not_instantiated("fmi3InstantiateScheduledExecution: this FMU is for co-simulation only", instanceEnvironment, logMessage);
    return NULL;
}

void fmi3FreeInstance(fmi3Instance comp) {
    if (comp) free_instance(comp);
}

/* ------------------------------------------------------------------ the lifecycle */
fmi3Status fmi3EnterInitializationMode(fmi3Instance comp, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    INSTANCE(comp, S_INSTANTIATED, "fmi3EnterInitializationMode")
    if (check_experiment(c, "fmi3EnterInitializationMode", toleranceDefined, tolerance, startTime, stopTimeDefined,
                         stopTime) != fmi3OK)
        return fmi3Error;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *t0 = py.PyFloat_FromDouble(startTime);
    PyObject *r = t0 ? call(c, M_SETUP, "fmi3EnterInitializationMode (setup_experiment)", t0, NULL, NULL) : NULL;
    py.Py_DecRef(t0);
    py.Py_DecRef(r);
    py.PyGILState_Release(gil);
    if (!r) return fmi3Error;
    fmi3Status s = call_simple(c, M_ENTER, "fmi3EnterInitializationMode", S_INIT);
    if (s == fmi3OK) c->last_time = startTime;
    return s;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance comp) {
    INSTANCE(comp, S_INIT, "fmi3ExitInitializationMode")
    return call_simple(c, M_EXIT, "fmi3ExitInitializationMode", S_STEP); /* no event mode: straight into Step Mode */
}

fmi3Status fmi3Terminate(fmi3Instance comp) {
    INSTANCE(comp, S_STEP | S_ERROR, "fmi3Terminate")
    return terminate_slave(c, "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance comp) {
    INSTANCE(comp, S_LIVE | S_ERROR, "fmi3Reset")
    return reset_slave(c, "fmi3Reset");
}

/* ------------------------------------------------------------------ variables */
static const char *type_name(int t) {
    static const char *names[] = {"unknown", "Float64", "Int32", "Boolean", "String", "Int64", "UInt64", "Float32",
                                  "Int8", "UInt8", "Int16", "UInt16", "UInt32", "Binary"};
    return t >= 0 && t <= VT_BINARY ? names[t] : "unsupported";
}

/* the variable's name for a message (GIL held) */
static const char *var_name(Instance *c, fmi3ValueReference vr) {
    return py_name_at(c->names, vr);
}

/* refuse about one variable, by name (takes the GIL for the name) */
static fmi3Status refuse_var(Instance *c, const char *fmi_name, fmi3ValueReference vr, const char *what, const char *detail) {
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi3Status s = refuse(c, "%s: %s (value reference %u) %s%s", fmi_name, var_name(c, vr), vr, what, detail);
    py.PyGILState_Release(gil);
    return s;
}

/* refuse unless every value reference is a variable of type `vt` (settable now, when
 * `setting`) and their values are nValues in all */
static fmi3Status check_vrs(Instance *c, const char *fmi_name, const fmi3ValueReference vr[], size_t nvr,
                            size_t nValues, int vt, int setting) {
    size_t total = 0;
    for (size_t i = 0; i < nvr; i++) {
        unsigned code = vr[i] < (fmi3ValueReference)c->n_table ? c->table[vr[i]] : 0xFFu;
        if (code == 0xFFu) return refuse(c, "%s: unknown value reference %u", fmi_name, vr[i]);
        if ((int)(code >> 2) != vt) {
            char detail[64];
            snprintf(detail, sizeof detail, "%s, not %s", type_name((int)(code >> 2)), type_name(vt));
            return refuse_var(c, fmi_name, vr[i], "is a variable of type ", detail);
        }
        int when = (int)(code & 3u);
        if (setting && when != SET_ALWAYS && !(when == SET_BEFORE_INIT_END && (c->state & (S_INSTANTIATED | S_INIT))))
            return when == SET_BEFORE_INIT_END
                ? refuse_var(c, fmi_name, vr[i], "is a fixed parameter: set it before initialisation ends", "")
                : refuse_var(c, fmi_name, vr[i], "is not an input or parameter", "");
        total += c->sizes[vr[i]];
    }
    if (total != nValues)
        return refuse(c, "%s: nValues = %zu does not match the %zu values of the %zu value references",
                      fmi_name, nValues, total, nvr);
    return fmi3OK;
}

/* the slave's get_<type>(vrs) as a list of nValues items, or NULL after a refusal (GIL held) */
static PyObject *get_values(Instance *c, int m, const char *fmi_name, const fmi3ValueReference vr[], size_t nvr, size_t nValues) {
    PyObject *list = py_vr_list(vr, nvr);
    PyObject *r = list ? call(c, m, fmi_name, list, NULL, NULL) : NULL;
    py.Py_DecRef(list);
    if (!r) return NULL;
    PyObject *as_list = py.PySequence_List(r);
    py.Py_DecRef(r);
    if (!as_list || py.PyList_Size(as_list) != (Py_ssize_t)nValues) {
        py.Py_DecRef(as_list);
        py.PyErr_Clear();
        refuse(c, "%s: the slave returned not %zu values", fmi_name, nValues);
        return NULL;
    }
    return as_list;
}

/* the state and argument checks every get and set starts with; fmi3OK to go on */
#define CHECK_ARGS(mask, fmi_name, vt, setting)                                                       \
    INSTANCE(comp, mask, fmi_name)                                                                   \
    if (nvr == 0 && nValues == 0) return fmi3OK;                                                     \
    if (!vr || !values) return refuse(c, "%s: NULL value reference or value array", fmi_name);      \
    if (check_vrs(c, fmi_name, vr, nvr, nValues, vt, setting) != fmi3OK) return fmi3Error;

/* the slave's generic get_<type>(vrs) into values[] (GIL held): `convert(item)` per value, then
 * `bad` tells a conversion error; the messages name the FMI function `fn` */
#define GET_GENERIC(gen, fn, T, m, convert, bad)                                                       \
    static fmi3Status gen(Instance *c, const fmi3ValueReference vr[], size_t nvr, T values[], size_t nValues) { \
        PyObject *r = get_values(c, m, #fn, vr, nvr, nValues);                                       \
        fmi3Status status = r ? fmi3OK : fmi3Error;                                                  \
        for (size_t i = 0; r && i < nValues; i++) {                                                  \
            PyObject *item = py.PyList_GetItem(r, (Py_ssize_t)i);                                    \
            values[i] = (T)(convert(item));                                                          \
            if (bad) { status = py.PyErr_Occurred() ? py_failed(c, #fn)                              \
                                : refuse(c, "%s: value %zu is out of the type's range", #fn, i); break; } \
        }                                                                                            \
        py.Py_DecRef(r);                                                                             \
        return status;                                                                               \
    }

/* get of a numeric type, always by the slave's generic get_<type> */
#define GET_NUMBERS(fn, gen, T, vt, m, convert, bad)                                                   \
    GET_GENERIC(gen, fn, T, m, convert, bad)                                                         \
    fmi3Status fn(fmi3Instance comp, const fmi3ValueReference vr[], size_t nvr, T values[], size_t nValues) { \
        CHECK_ARGS(S_GET, #fn, vt, 0)                                                                \
        PyGILState_STATE gil = py.PyGILState_Ensure();                                               \
        fmi3Status status = gen(c, vr, nvr, values, nValues);                                        \
        py.PyGILState_Release(gil);                                                                  \
        return status;                                                                               \
    }

static int in_int32(long long v) { return v >= INT32_MIN && v <= INT32_MAX; }

GET_NUMBERS(fmi3GetInt64, get_int64_generic, fmi3Int64, VT_INT64, M_GET_INT64, py.PyLong_AsLongLong,
            values[i] == -1 && py.PyErr_Occurred())
GET_NUMBERS(fmi3GetBoolean, get_boolean_generic, fmi3Boolean, VT_BOOLEAN, M_GET_BOOLEAN, 1 == py.PyObject_IsTrue,
            py.PyErr_Occurred())
GET_GENERIC(get_float64_generic, fmi3GetFloat64, fmi3Float64, M_GET_FLOAT64, py.PyFloat_AsDouble,
            values[i] == -1.0 && py.PyErr_Occurred())

/* the planned exchange of this Float64 set (python_runtime.h), or NULL for the slave's generic
 * get/set: a set with an array variable (nValues != nvr) is never planned (GIL held) */
static Exchange *planned(Instance *c, ExchangeCache *cache, const fmi3ValueReference vr[], size_t nvr, size_t nValues,
                         int setting) {
    if (!c->planner || nValues != nvr) return NULL;
    Exchange *e = py_exchange_of(c->planner, cache, vr, nvr, setting);
    if (!e) py.PyErr_Clear(); /* no memory for the plan: the generic path */
    return e && e->access ? e : NULL;
}

/* the status of a planned read or write (`done` 0 or -1 with a Python error pending) (GIL held) */
static fmi3Status planned_status(Instance *c, int done, const char *fmi_name) {
    if (done != 0) return py_failed(c, fmi_name);
    forward_logs(c);
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance comp, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[], size_t nValues) {
    CHECK_ARGS(S_GET, "fmi3GetFloat64", VT_FLOAT64, 0)
    PyGILState_STATE gil = py.PyGILState_Ensure();
    Exchange *e = planned(c, &c->gets, vr, nvr, nValues, 0);
    fmi3Status status = e ? planned_status(c, py_read_planned(e, values), "fmi3GetFloat64")
                          : get_float64_generic(c, vr, nvr, values, nValues);
    py.PyGILState_Release(gil);
    return status;
}

fmi3Status fmi3GetInt32(fmi3Instance comp, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 values[], size_t nValues) {
    CHECK_ARGS(S_GET, "fmi3GetInt32", VT_INT32, 0)
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *r = get_values(c, M_GET_INT32, "fmi3GetInt32", vr, nvr, nValues);
    fmi3Status status = r ? fmi3OK : fmi3Error;
    for (size_t i = 0; r && i < nValues; i++) {
        long long v = py.PyLong_AsLongLong(py.PyList_GetItem(r, (Py_ssize_t)i));
        if (v == -1 && py.PyErr_Occurred()) { status = py_failed(c, "fmi3GetInt32"); break; }
        if (!in_int32(v)) { status = refuse(c, "fmi3GetInt32: value %zu (%lld) is out of the Int32 range", i, v); break; }
        values[i] = (fmi3Int32)v;
    }
    py.Py_DecRef(r);
    py.PyGILState_Release(gil);
    return status;
}

fmi3Status fmi3GetString(fmi3Instance comp, const fmi3ValueReference vr[], size_t nvr, fmi3String values[], size_t nValues) {
    CHECK_ARGS(S_GET, "fmi3GetString", VT_STRING, 0)
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *r = get_values(c, M_GET_STRING, "fmi3GetString", vr, nvr, nValues);
    fmi3Status status = r ? fmi3OK : fmi3Error;
    free_strings(c);
    if (r && !(c->strings = calloc(nValues, sizeof *c->strings))) status = refuse(c, "fmi3GetString: out of memory");
    for (size_t i = 0; status == fmi3OK && i < nValues; i++) {
        const char *s = py.PyUnicode_AsUTF8(py.PyList_GetItem(r, (Py_ssize_t)i));
        if (!s) { status = py_failed(c, "fmi3GetString"); break; }
        c->strings[c->n_strings++] = strdup(s);
        values[i] = c->strings[i];
    }
    py.Py_DecRef(r);
    py.PyGILState_Release(gil);
    return status;
}

/* set of a numeric type: each value made a Python object by `make` */
#define SET_NUMBERS(fn, T, vt, m, make)                                                                \
    fmi3Status fn(fmi3Instance comp, const fmi3ValueReference vr[], size_t nvr, const T values[], size_t nValues) { \
        CHECK_ARGS(S_SET, #fn, vt, 1)                                                                \
        PyGILState_STATE gil = py.PyGILState_Ensure();                                               \
        PyObject *list = py.PyList_New((Py_ssize_t)nValues);                                         \
        for (size_t i = 0; list && i < nValues; i++) py.PyList_SetItem(list, (Py_ssize_t)i, make(values[i])); \
        fmi3Status status = set_values(c, m, #fn, vr, nvr, list);                                    \
        py.PyGILState_Release(gil);                                                                  \
        return status;                                                                               \
    }

static PyObject *int32_object(fmi3Int32 v) { return py.PyLong_FromLong((long)v); }
static PyObject *bool_object(fmi3Boolean v) { return py.PyBool_FromLong(v ? 1 : 0); }

SET_NUMBERS(fmi3SetInt32, fmi3Int32, VT_INT32, M_SET_INT32, int32_object)
SET_NUMBERS(fmi3SetInt64, fmi3Int64, VT_INT64, M_SET_INT64, py.PyLong_FromLongLong)
SET_NUMBERS(fmi3SetBoolean, fmi3Boolean, VT_BOOLEAN, M_SET_BOOLEAN, bool_object)

/* the value (and its variable) of the first non-finite Float64, for the refusal */
static fmi3Status refuse_non_finite(Instance *c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[], size_t k) {
    size_t at = 0, i = 0;
    while (i < nvr && at + c->sizes[vr[i]] <= k) at += c->sizes[vr[i++]];
    char detail[64];
    snprintf(detail, sizeof detail, "%g", values[k]);
    return refuse_var(c, "fmi3SetFloat64", vr[i < nvr ? i : nvr - 1], "got the non-finite value ", detail);
}

fmi3Status fmi3SetFloat64(fmi3Instance comp, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[], size_t nValues) {
    CHECK_ARGS(S_SET, "fmi3SetFloat64", VT_FLOAT64, 1)
    for (size_t k = 0; k < nValues; k++)
        if (!isfinite(values[k])) return refuse_non_finite(c, vr, nvr, values, k);
    PyGILState_STATE gil = py.PyGILState_Ensure();
    Exchange *e = planned(c, &c->sets, vr, nvr, nValues, 1);
    fmi3Status status;
    if (e) {
        status = planned_status(c, py_write_planned(e, values), "fmi3SetFloat64");
    } else {
        PyObject *list = py.PyList_New((Py_ssize_t)nValues);
        for (size_t i = 0; list && i < nValues; i++) py.PyList_SetItem(list, (Py_ssize_t)i, py.PyFloat_FromDouble(values[i]));
        status = set_values(c, M_SET_FLOAT64, "fmi3SetFloat64", vr, nvr, list);
    }
    py.PyGILState_Release(gil);
    return status;
}

fmi3Status fmi3SetString(fmi3Instance comp, const fmi3ValueReference vr[], size_t nvr, const fmi3String values[], size_t nValues) {
    CHECK_ARGS(S_SET, "fmi3SetString", VT_STRING, 1)
    for (size_t i = 0; i < nValues; i++)
        if (!values[i]) return refuse(c, "fmi3SetString: NULL string at %zu", i);
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *list = py.PyList_New((Py_ssize_t)nValues);
    for (size_t i = 0; list && i < nValues; i++) py.PyList_SetItem(list, (Py_ssize_t)i, py.PyUnicode_FromString(values[i]));
    fmi3Status status = py.PyErr_Occurred() ? (py.Py_DecRef(list), py_failed(c, "fmi3SetString"))
                                            : set_values(c, M_SET_STRING, "fmi3SetString", vr, nvr, list);
    py.PyGILState_Release(gil);
    return status;
}

/* a type no pythonfmu3 slave of this layer exchanges: refused for any value reference (none is
 * of that type, or the layer does not provide it) */
#define GET_SET_UNPROVIDED(get, set, T, vt)                                                            \
    fmi3Status get(fmi3Instance comp, const fmi3ValueReference vr[], size_t nvr, T values[], size_t nValues) { \
        CHECK_ARGS(S_GET, #get, vt, 0)                                                               \
        return refuse(c, "%s: not provided by this export layer", #get);                             \
    }                                                                                                \
    fmi3Status set(fmi3Instance comp, const fmi3ValueReference vr[], size_t nvr, const T values[], size_t nValues) { \
        CHECK_ARGS(S_SET, #set, vt, 1)                                                               \
        return refuse(c, "%s: not provided by this export layer", #set);                             \
    }

GET_SET_UNPROVIDED(fmi3GetFloat32, fmi3SetFloat32, fmi3Float32, VT_FLOAT32)
GET_SET_UNPROVIDED(fmi3GetInt8, fmi3SetInt8, fmi3Int8, VT_INT8)
GET_SET_UNPROVIDED(fmi3GetUInt8, fmi3SetUInt8, fmi3UInt8, VT_UINT8)
GET_SET_UNPROVIDED(fmi3GetInt16, fmi3SetInt16, fmi3Int16, VT_INT16)
GET_SET_UNPROVIDED(fmi3GetUInt16, fmi3SetUInt16, fmi3UInt16, VT_UINT16)
GET_SET_UNPROVIDED(fmi3GetUInt32, fmi3SetUInt32, fmi3UInt32, VT_UINT32)
GET_SET_UNPROVIDED(fmi3GetUInt64, fmi3SetUInt64, fmi3UInt64, VT_UINT64)

fmi3Status fmi3GetBinary(fmi3Instance comp, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    CHECK_ARGS(S_GET, "fmi3GetBinary", VT_BINARY, 0)
    return refuse(c, "fmi3GetBinary: not provided by this export layer");
}

fmi3Status fmi3SetBinary(fmi3Instance comp, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    CHECK_ARGS(S_SET, "fmi3SetBinary", VT_BINARY, 1)
    return refuse(c, "fmi3SetBinary: not provided by this export layer");
}

/* ------------------------------------------------------------------ stepping */
/* the status of a slave's do_step result: Fmi3StepResult's status (terminateSimulation into
 * *terminate), or a bool (True OK, False Discard); -1 on a Python error (GIL held) */
static int step_status(PyObject *r, fmi3Boolean *terminate) {
    if (r == py.true_ || r == py.false_) return r == py.true_ ? fmi3OK : fmi3Discard; /* no attribute looked up */
    PyObject *status = py.PyObject_GetAttr(r, g_status_attr);
    if (!status) {
        py.PyErr_Clear();
        int done = py.PyObject_IsTrue(r);
        return done < 0 ? -1 : done ? fmi3OK : fmi3Discard;
    }
    long s = py.PyLong_AsLong(status);
    py.Py_DecRef(status);
    if (s == -1 && py.PyErr_Occurred()) return -1;
    PyObject *t = py.PyObject_GetAttr(r, g_terminate_attr);
    if (t) {
        int yes = py.PyObject_IsTrue(t);
        py.Py_DecRef(t);
        if (yes < 0) return -1;
        *terminate = yes == 1;
    } else {
        py.PyErr_Clear();
    }
    return s < fmi3OK || s > fmi3Fatal ? fmi3Error : (int)s;
}

fmi3Status fmi3DoStep(fmi3Instance comp, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    INSTANCE(comp, S_STEP, "fmi3DoStep")
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return refuse(c, "fmi3DoStep: NULL output argument");
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = fmi3False;
    *lastSuccessfulTime = c->last_time;
    if (check_step(c, "fmi3DoStep", t, h) != fmi3OK) return fmi3Error;
    if (!c->methods[M_STEP]) return refuse(c, "fmi3DoStep: the slave has no do_step");
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *r = call_step(c, t, h);
    fmi3Status status;
    int s = r ? step_status(r, terminateSimulation) : -1;
    py.Py_DecRef(r);
    if (s < 0) {
        status = py_failed(c, "fmi3DoStep");
    } else {
        status = (fmi3Status)s;
        forward_logs(c);
        if (status <= fmi3Warning) c->last_time = t + h;
        if (status == fmi3Error) refuse(c, "fmi3DoStep: the slave's step returned Error");
        if (status == fmi3Fatal) { c->state = S_FATAL; log_to(c, fmi3Fatal, "fmi3DoStep: the slave's step returned Fatal"); }
    }
    *lastSuccessfulTime = c->last_time;
    py.PyGILState_Release(gil);
    return status;
}

/* a call this FMU does not provide (the model description says so): fmi3Error with a line */
#define REFUSED(fn, mask, why, ...)                                                                   \
    fmi3Status fn(fmi3Instance comp, __VA_ARGS__) {                                                  \
        INSTANCE(comp, mask, #fn)                                                                    \
        return refuse(c, "%s: %s", #fn, why);                                                        \
    }
#define REFUSED0(fn, mask, why)                                                                       \
    fmi3Status fn(fmi3Instance comp) {                                                               \
        INSTANCE(comp, mask, #fn)                                                                    \
        return refuse(c, "%s: %s", #fn, why);                                                        \
    }

#define CS_ONLY "not provided: this FMU is for co-simulation only"
#define NO_EVENTS "not provided: this FMU has no Event Mode (hasEventMode is false)"
#define NO_CLOCKS "not provided: this FMU has no clocks"

REFUSED0(fmi3EnterEventMode, S_LIVE, NO_EVENTS)
REFUSED0(fmi3EnterStepMode, S_LIVE, NO_EVENTS)
REFUSED0(fmi3EvaluateDiscreteStates, S_LIVE, NO_EVENTS)
REFUSED(fmi3UpdateDiscreteStates, S_LIVE, NO_EVENTS, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *d, fmi3Boolean *e,
        fmi3Boolean *f, fmi3Float64 *g)
REFUSED0(fmi3EnterConfigurationMode, S_LIVE, "not provided: this FMU has no structural parameters")
REFUSED0(fmi3ExitConfigurationMode, S_LIVE, "not provided: this FMU has no structural parameters")
REFUSED(fmi3GetClock, S_LIVE, NO_CLOCKS, const fmi3ValueReference vr[], size_t n, fmi3Clock values[])
REFUSED(fmi3SetClock, S_LIVE, NO_CLOCKS, const fmi3ValueReference vr[], size_t n, const fmi3Clock values[])
REFUSED(fmi3GetIntervalDecimal, S_LIVE, NO_CLOCKS, const fmi3ValueReference vr[], size_t n, fmi3Float64 a[],
        fmi3IntervalQualifier q[])
REFUSED(fmi3GetIntervalFraction, S_LIVE, NO_CLOCKS, const fmi3ValueReference vr[], size_t n, fmi3UInt64 a[],
        fmi3UInt64 b[], fmi3IntervalQualifier q[])
REFUSED(fmi3GetShiftDecimal, S_LIVE, NO_CLOCKS, const fmi3ValueReference vr[], size_t n, fmi3Float64 a[])
REFUSED(fmi3GetShiftFraction, S_LIVE, NO_CLOCKS, const fmi3ValueReference vr[], size_t n, fmi3UInt64 a[], fmi3UInt64 b[])
REFUSED(fmi3SetIntervalDecimal, S_LIVE, NO_CLOCKS, const fmi3ValueReference vr[], size_t n, const fmi3Float64 a[])
REFUSED(fmi3SetIntervalFraction, S_LIVE, NO_CLOCKS, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 a[],
        const fmi3UInt64 b[])
REFUSED(fmi3SetShiftDecimal, S_LIVE, NO_CLOCKS, const fmi3ValueReference vr[], size_t n, const fmi3Float64 a[])
REFUSED(fmi3SetShiftFraction, S_LIVE, NO_CLOCKS, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 a[],
        const fmi3UInt64 b[])
REFUSED(fmi3ActivateModelPartition, S_LIVE, NO_CLOCKS, fmi3ValueReference clock, fmi3Float64 t)
REFUSED(fmi3GetNumberOfVariableDependencies, S_LIVE, "not provided: the dependencies are in the model description",
        fmi3ValueReference vr, size_t *n)
REFUSED(fmi3GetVariableDependencies, S_LIVE, "not provided: the dependencies are in the model description",
        fmi3ValueReference vr, size_t a[], fmi3ValueReference b[], size_t d[], fmi3DependencyKind k[], size_t n)
REFUSED(fmi3GetDirectionalDerivative, S_LIVE, "not provided (providesDirectionalDerivatives is false)",
        const fmi3ValueReference u[], size_t nu, const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[], size_t ns,
        fmi3Float64 v[], size_t nv)
REFUSED(fmi3GetAdjointDerivative, S_LIVE, "not provided (providesAdjointDerivatives is false)",
        const fmi3ValueReference u[], size_t nu, const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[], size_t ns,
        fmi3Float64 v[], size_t nv)
REFUSED(fmi3GetOutputDerivatives, S_LIVE, "not provided (maxOutputDerivativeOrder is 0)",
        const fmi3ValueReference vr[], size_t n, const fmi3Int32 orders[], fmi3Float64 values[], size_t nv)
REFUSED0(fmi3EnterContinuousTimeMode, S_LIVE, CS_ONLY)
REFUSED(fmi3CompletedIntegratorStep, S_LIVE, CS_ONLY, fmi3Boolean a, fmi3Boolean *b, fmi3Boolean *d)
REFUSED(fmi3SetTime, S_LIVE, CS_ONLY, fmi3Float64 t)
REFUSED(fmi3SetContinuousStates, S_LIVE, CS_ONLY, const fmi3Float64 x[], size_t n)
REFUSED(fmi3GetContinuousStateDerivatives, S_LIVE, CS_ONLY, fmi3Float64 x[], size_t n)
REFUSED(fmi3GetEventIndicators, S_LIVE, CS_ONLY, fmi3Float64 x[], size_t n)
REFUSED(fmi3GetContinuousStates, S_LIVE, CS_ONLY, fmi3Float64 x[], size_t n)
REFUSED(fmi3GetNominalsOfContinuousStates, S_LIVE, CS_ONLY, fmi3Float64 x[], size_t n)
REFUSED(fmi3GetNumberOfEventIndicators, S_LIVE, CS_ONLY, size_t *n)
REFUSED(fmi3GetNumberOfContinuousStates, S_LIVE, CS_ONLY, size_t *n)

/* ------------------------------------------------------------------ FMU state (python_slave.h)
 * FMI 3.0 allows the FMU-state functions in Instantiated, Initialization Mode, Step Mode and
 * Terminated, and after fmi3Error ("it is possible to restore a previously retrieved FMU state by
 * calling fmi3SetFMUState"); not after fmi3Fatal, where only fmi3FreeInstance is. The instance
 * then takes the lifecycle state the FMU state was taken in, whatever its own: a state of Step
 * Mode set into a fresh instance (Instantiated) is stepped at once, one of Instantiated set into a
 * Terminated instance makes it Instantiated, and one taken in the error state leaves the instance
 * in it (such a state cannot be serialised into another instance: STATE_MODES). */
#define STATE_MASK (S_LIVE | S_ERROR)

fmi3Status fmi3GetFMUState(fmi3Instance comp, fmi3FMUState *s) {
    INSTANCE(comp, STATE_MASK, "fmi3GetFMUState")
    return get_state(c, s, "fmi3GetFMUState");
}

fmi3Status fmi3SetFMUState(fmi3Instance comp, fmi3FMUState s) {
    INSTANCE(comp, STATE_MASK, "fmi3SetFMUState")
    return set_state(c, s, "fmi3SetFMUState");
}

fmi3Status fmi3FreeFMUState(fmi3Instance comp, fmi3FMUState *s) {
    INSTANCE(comp, STATE_MASK, "fmi3FreeFMUState")
    return free_state(c, s, "fmi3FreeFMUState");
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance comp, fmi3FMUState s, size_t *size) {
    INSTANCE(comp, STATE_MASK, "fmi3SerializedFMUStateSize")
    return state_size(c, s, size, "fmi3SerializedFMUStateSize");
}

fmi3Status fmi3SerializeFMUState(fmi3Instance comp, fmi3FMUState s, fmi3Byte out[], size_t size) {
    INSTANCE(comp, STATE_MASK, "fmi3SerializeFMUState")
    return serialize_state(c, s, out, size, "fmi3SerializeFMUState", "fmi3SerializedFMUStateSize");
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance comp, const fmi3Byte in[], size_t size, fmi3FMUState *s) {
    INSTANCE(comp, STATE_MASK, "fmi3DeserializeFMUState")
    return deserialize_state(c, in, size, s, "fmi3DeserializeFMUState", "fmi3SerializeFMUState");
}
