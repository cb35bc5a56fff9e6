/* adrc-cosim's export layers for pythonfmu slaves: the calls of a bound slave both layers make
 * the same way (a part of python_runtime.h that needs the layer's own types).
 *
 * Included by fmi2_python.c and ../fmi3_export/fmi3_python.c after they have defined:
 *  - LAYER_STATUS, LAYER_OK, LAYER_ERROR: their FMI status type and its OK and Error values;
 *  - Instance, with `PyObject *methods[]` (the bound slave methods, NULL where missing), the
 *    fields resources, cls, can_state and can_serialize (set by load_slave), slave, table_obj,
 *    names, log_queue, planner, h_obj, table, n_table, gets and sets (set by bind_slave), state,
 *    last_time (the end of the last successful step) and name;
 *  - the states S_INSTANTIATED, S_TERMINATED and S_ERROR;
 *  - the method indices M_STEP, M_TERMINATE, M_GET_STATE, M_SET_STATE, M_STATE_TO_BYTES,
 *    M_STATE_FROM_BYTES and N_METHODS, and g_describe, g_load and g_instantiate (the loader's
 *    describe(), load() and instantiate());
 *  - the FMU state's STATE_MAGIC, STATE_MODES (the states a serialised FMU state may have been
 *    taken in) and the names of the model description's capabilities CAN_GET_AND_SET and
 *    CAN_SERIALIZE (their spelling differs);
 *  - log_to(Instance *, status, fmt, ...), refuse(Instance *, fmt, ...) (log an error, enter the
 *    error state) and forward_logs();
 *  and define bind(Instance *, int visible) (a new slave object and its bound methods, by
 *  bind_slave), unbind(Instance *), free_instance(Instance *) and start_loader() (the loader's
 *  functions bound, for ensure_ready).
 * The layer's FMI functions check their instance and its state, then call these.
 */
#ifndef COSIM_PYTHON_SLAVE_H
#define COSIM_PYTHON_SLAVE_H

/* a Python exception raised in `call`: logged with its text, the instance in error (GIL held) */
static LAYER_STATUS py_failed(Instance *c, const char *call) {
    PyObject *text = py_error_text(g_describe);
    const char *s = text ? py.PyUnicode_AsUTF8(text) : NULL;
    py.PyErr_Clear();
    forward_logs(c);
    refuse(c, "%s: %s", call, s ? s : "a Python exception (its text could not be read)");
    py.Py_DecRef(text);
    return LAYER_ERROR;
}

/* call one bound method with up to three arguments (NULL-terminated), logs forwarded (GIL held);
 * returns the result (a new reference) or NULL after py_failed */
static PyObject *call(Instance *c, int m, const char *fmi_name, PyObject *a, PyObject *b, PyObject *d) {
    if (!c->methods[m]) {
        refuse(c, "%s: the slave has no method for it", fmi_name);
        return NULL;
    }
    PyObject *r = py.PyObject_CallFunctionObjArgs(c->methods[m], a, b, d, NULL);
    if (!r) { py_failed(c, fmi_name); return NULL; }
    forward_logs(c);
    return r;
}

/* a method without a result that matters: its status, and on OK the state `next` */
static LAYER_STATUS call_simple(Instance *c, int m, const char *fmi_name, int next) {
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *r = call(c, m, fmi_name, NULL, NULL, NULL);
    py.Py_DecRef(r);
    py.PyGILState_Release(gil);
    if (!r) return LAYER_ERROR;
    c->state = next;
    return LAYER_OK;
}

static int bind(Instance *c, int visible);
static void unbind(Instance *c);
static void free_instance(Instance *c);
static const char *start_loader(void);

/* ------------------------------------------------------------------ instances */
/* the loader's load(where, token): the slave's class and resources, the FMU-state capabilities,
 * then a slave bound (GIL held); 0 on a Python error (pending) */
static int load_slave(Instance *c, const char *where, const char *token, int visible) {
    PyObject *w = py.PyUnicode_FromString(where), *t = py.PyUnicode_FromString(token);
    PyObject *loaded = w && t ? py.PyObject_CallFunctionObjArgs(g_load, w, t, NULL) : NULL;
    py.Py_DecRef(w);
    py.Py_DecRef(t);
    if (!loaded) return 0;
    c->resources = py.PyTuple_GetItem(loaded, 0);
    c->cls = py.PyTuple_GetItem(loaded, 1);
    c->can_state = py.PyObject_IsTrue(py.PyTuple_GetItem(loaded, 2)) == 1;
    c->can_serialize = py.PyObject_IsTrue(py.PyTuple_GetItem(loaded, 3)) == 1;
    py.Py_IncRef(c->resources);
    py.Py_IncRef(c->cls);
    py.Py_DecRef(loaded);
    return bind(c, visible);
}

/* the instantiation of a new instance `c` (its name, logger and logging set) once the layer has
 * checked its arguments (`bad_args`: what is wrong with them, or NULL): Python ready and the
 * slave loaded; `c` in the Instantiated state, or NULL (`c` freed, the reason logged) */
static Instance *instantiate_slave(Instance *c, const char *fmi_name, const char *bad_args, const char *where,
                                   const char *token, int visible) {
    const char *problem = bad_args ? bad_args : ensure_ready(start_loader);
    if (problem) {
        log_to(c, LAYER_ERROR, "%s: %s", fmi_name, problem);
        free_instance(c);
        return NULL;
    }
    PyGILState_STATE gil = py.PyGILState_Ensure();
    if (!load_slave(c, where, token, visible)) {
        c->state = S_INSTANTIATED; /* for the message only */
        py_failed(c, fmi_name);
        py.PyGILState_Release(gil);
        free_instance(c);
        return NULL;
    }
    forward_logs(c);
    py.PyGILState_Release(gil);
    c->state = S_INSTANTIATED;
    return c;
}

/* a new slave object of the class and its bound methods, by the loader's instantiate(cls, name,
 * resources, visible): (slave, methods, table, ..., names, log_queue, planner), the names at
 * `at_names` (GIL held); that tuple (a new reference: the layer may read more of it), or NULL
 * on a Python error or a wrong tuple */
static PyObject *bind_slave(Instance *c, int visible, Py_ssize_t at_names) {
    PyObject *name = py.PyUnicode_FromString(c->name);
    PyObject *vis = py.PyBool_FromLong(visible);
    PyObject *got = name && vis ? py.PyObject_CallFunctionObjArgs(g_instantiate, c->cls, name, c->resources, vis, NULL) : NULL;
    py.Py_DecRef(name);
    py.Py_DecRef(vis);
    if (!got) return NULL;
    PyObject *methods = py.PyTuple_GetItem(got, 1);
    c->slave = py.PyTuple_GetItem(got, 0);
    c->table_obj = py.PyTuple_GetItem(got, 2);
    c->names = py.PyTuple_GetItem(got, at_names);
    c->log_queue = py.PyTuple_GetItem(got, at_names + 1);
    c->planner = py.PyTuple_GetItem(got, at_names + 2);
    if (!methods || !c->slave || !c->table_obj || !c->names || !c->log_queue || !c->planner ||
        py.PyTuple_Size(methods) != N_METHODS) {
        c->slave = c->table_obj = c->names = c->log_queue = c->planner = NULL;
        py.Py_DecRef(got);
        return NULL;
    }
    py.Py_IncRef(c->slave); py.Py_IncRef(c->table_obj); py.Py_IncRef(c->names); py.Py_IncRef(c->log_queue);
    if (c->planner == py.none) c->planner = NULL; else py.Py_IncRef(c->planner);
    for (int i = 0; i < N_METHODS; i++) {
        PyObject *m = py.PyTuple_GetItem(methods, i);
        c->methods[i] = m && m != py.none ? m : NULL;
        py.Py_IncRef(c->methods[i]);
    }
    char *bytes;
    if (py.PyBytes_AsStringAndSize(c->table_obj, &bytes, &c->n_table) != 0) {
        py.Py_DecRef(got);
        return NULL;
    }
    c->table = (const unsigned char *)bytes;
    return got;
}

/* drop what bind_slave took (GIL held) */
static void unbind_slave(Instance *c) {
    py_clear_exchanges(&c->gets);
    py_clear_exchanges(&c->sets);
    for (int i = 0; i < N_METHODS; i++) { py.Py_DecRef(c->methods[i]); c->methods[i] = NULL; }
    py.Py_DecRef(c->slave); py.Py_DecRef(c->table_obj); py.Py_DecRef(c->names); py.Py_DecRef(c->log_queue);
    py.Py_DecRef(c->planner); py.Py_DecRef(c->h_obj);
    c->slave = c->table_obj = c->names = c->log_queue = c->planner = c->h_obj = NULL;
    c->table = NULL;
    c->n_table = 0;
}

/* the instance's Python objects released, unless the host finalised Python (an instance freed
 * at its exit): then they are gone */
static void release_slave(Instance *c) {
    if ((c->slave || c->cls) && py.Py_IsInitialized && py.Py_IsInitialized()) {
        PyGILState_STATE gil = py.PyGILState_Ensure();
        unbind(c);
        py.Py_DecRef(c->cls);
        py.Py_DecRef(c->resources);
        py.PyGILState_Release(gil);
    }
}

/* ------------------------------------------------------------------ the lifecycle */
/* the experiment's times checked: LAYER_OK, or refused naming `fmi_name` */
static LAYER_STATUS check_experiment(Instance *c, const char *fmi_name, int tolerance_defined, double tolerance,
                                     double start, int stop_defined, double stop) {
    if (!isfinite(start) || (stop_defined && !(stop >= start && isfinite(stop))) ||
        (tolerance_defined && !(tolerance > 0 && isfinite(tolerance))))
        return refuse(c, "%s: expected a finite start time, a stop time not before it "
                         "and a positive tolerance, got start %g, stop %g, tolerance %g", fmi_name, start, stop, tolerance);
    return LAYER_OK;
}

/* fmi2Terminate, fmi3Terminate: accepted in the error state without calling the slave again */
static LAYER_STATUS terminate_slave(Instance *c, const char *fmi_name) {
    if (c->state == S_ERROR) return LAYER_OK;
    return call_simple(c, M_TERMINATE, fmi_name, S_TERMINATED);
}

/* fmi2Reset, fmi3Reset: a new slave object, the instance Instantiated again */
static LAYER_STATUS reset_slave(Instance *c, const char *fmi_name) {
    PyGILState_STATE gil = py.PyGILState_Ensure();
    unbind(c);
    int ok = bind(c, 0);
    if (ok) forward_logs(c);
    else py_failed(c, fmi_name);
    py.PyGILState_Release(gil);
    if (!ok) return LAYER_ERROR;
    c->state = S_INSTANTIATED;
    return LAYER_OK;
}

/* the step's time and size checked: LAYER_OK, or refused naming `fmi_name` */
static LAYER_STATUS check_step(Instance *c, const char *fmi_name, double t, double h) {
    if (!(h > 0.0) || !isfinite(h) || !isfinite(t))
        return refuse(c, "%s: expected a finite time and a positive finite step, got t = %g, h = %g", fmi_name, t, h);
    return LAYER_OK;
}

/* the slave's do_step(t, h), its step size a Python float kept while it does not change; the
 * result (a new reference) or NULL on a Python error (GIL held) */
static PyObject *call_step(Instance *c, double t, double h) {
    PyObject *args[3] = {NULL, py.PyFloat_FromDouble(t), py_float_kept(&c->h_obj, &c->h_val, h)};
    PyObject *r = args[1] && args[2]
        ? py.PyObject_Vectorcall(c->methods[M_STEP], args + 1, 2 | PY_VECTORCALL_ARGUMENTS_OFFSET, NULL) : NULL;
    py.Py_DecRef(args[1]);
    return r;
}

/* ------------------------------------------------------------------ generic set */
/* the slave's generic set method `m`(vrs, values); takes `values` (GIL held) */
static LAYER_STATUS set_values(Instance *c, int m, const char *fmi_name, const unsigned int vr[], size_t nvr, PyObject *values) {
    PyObject *list = py_vr_list(vr, nvr);
    PyObject *r = list && values ? call(c, m, fmi_name, list, values, NULL) : NULL;
    LAYER_STATUS status = r ? LAYER_OK : c->state == S_ERROR ? LAYER_ERROR : py_failed(c, fmi_name);
    py.Py_DecRef(list);
    py.Py_DecRef(values);
    py.Py_DecRef(r);
    return status;
}

/* ------------------------------------------------------------------ FMU state
 * An FMU state is the whole continuation of an instance, as in the Modelica Reference FMUs: the
 * slave's state (its variables, its model, its start time: controllers_fmu/slavekit/lifecycle.py)
 * and the instance's own part, its lifecycle state (Instantiated, Initialization Mode, Step
 * Mode/step complete, ...) and the end of its last successful step (lastSuccessfulTime). So a
 * state set into a fresh instance, even of another process, continues as the saved one would
 * have: fmi2SetFMUstate/fmi3SetFMUState put the instance into the lifecycle state the FMU state
 * was taken in. The rest of an instance is not carried: the planned sets of value references and
 * the step size's Python float are caches rebuilt on demand, the logging switch and the
 * callbacks belong to the host, the strings of the last fmi2GetString/fmi3GetString to that call.
 * Where the set is allowed is each layer's mask (python_slave.h does not check it): a set refused
 * there is refused as any call not allowed (fmi2Error/fmi3Error, error state) and the FMU state
 * is not applied.
 *
 * Serialised: STATE_HEAD bytes, then the slave's (its JSON): the lifecycle state (one byte,
 * one of STATE_MODES), then the last successful time (8 bytes, the IEEE 754 double in the
 * byte order of the machine; a serialised state is for the same binary, as FMI says). */
#define STATE_HEAD ((size_t)9)
/* the box behind a state the host passed, or NULL (refused: not a state of this FMU) */
static StateBox *box_of(Instance *c, void *s, const char *fmi_name) {
    StateBox *b = py_box_of(s, STATE_MAGIC);
    if (!b) refuse(c, "%s: not an FMU state of this FMU", fmi_name);
    return b;
}

/* refused unless the model description has the capability `flag` (`have` is its value) */
static int provided(Instance *c, int have, const char *flag, const char *fmi_name) {
    if (!have) refuse(c, "%s: not provided (%s is false)", fmi_name, flag);
    return have;
}

/* put a new state taken in `mode` at `time` (and its bytes, if known) into *s, replacing one
 * already there (FMI 2.0 and 3.0 say so); takes both references (GIL held) */
static LAYER_STATUS store_box(void **s, int mode, double time, PyObject *state, PyObject *bytes) {
    return py_store_box(s, STATE_MAGIC, mode, time, state, bytes) == 0 ? LAYER_OK : LAYER_ERROR;
}

/* the state's bytes, made once per state, as *data and *n (GIL held) */
static LAYER_STATUS state_data(Instance *c, StateBox *b, const char *fmi_name, char **data, Py_ssize_t *n) {
    if (!b->bytes) b->bytes = call(c, M_STATE_TO_BYTES, fmi_name, b->state, NULL, NULL);
    if (!b->bytes) return LAYER_ERROR;
    return py.PyBytes_AsStringAndSize(b->bytes, data, n) == 0 ? LAYER_OK : py_failed(c, fmi_name);
}

/* fmi2GetFMUstate, fmi3GetFMUState: the slave's state into *s, with the instance's lifecycle
 * state and last successful time now */
static LAYER_STATUS get_state(Instance *c, void **s, const char *fmi_name) {
    if (!provided(c, c->can_state, CAN_GET_AND_SET, fmi_name)) return LAYER_ERROR;
    if (!s) return refuse(c, "%s: NULL state pointer", fmi_name);
    int mode = c->state;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *state = call(c, M_GET_STATE, fmi_name, NULL, NULL, NULL);
    LAYER_STATUS status = state ? store_box(s, mode, c->last_time, state, NULL) : LAYER_ERROR;
    py.PyGILState_Release(gil);
    return status;
}

/* fmi2SetFMUstate, fmi3SetFMUState (the layer has checked that the call is allowed now): the
 * slave's state set from s, then the instance in the lifecycle state s was taken in, with its
 * last successful time; refused if s is not a state of this FMU, an error if the slave fails */
static LAYER_STATUS set_state(Instance *c, void *s, const char *fmi_name) {
    if (!provided(c, c->can_state, CAN_GET_AND_SET, fmi_name)) return LAYER_ERROR;
    StateBox *b = box_of(c, s, fmi_name);
    if (!b) return LAYER_ERROR;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *r = call(c, M_SET_STATE, fmi_name, b->state, NULL, NULL);
    py.Py_DecRef(r);
    py.PyGILState_Release(gil);
    if (!r) return LAYER_ERROR;
    c->state = b->mode;
    c->last_time = b->time;
    return LAYER_OK;
}

/* fmi2FreeFMUstate, fmi3FreeFMUState: *s freed (its objects only while Python runs), *s NULL */
static LAYER_STATUS free_state(Instance *c, void **s, const char *fmi_name) {
    if (!s || !*s) return LAYER_OK;
    StateBox *b = box_of(c, *s, fmi_name);
    if (!b) return LAYER_ERROR;
    if (py.Py_IsInitialized()) {
        PyGILState_STATE gil = py.PyGILState_Ensure();
        py_free_box(b);
        py.PyGILState_Release(gil);
    }
    *s = NULL;
    return LAYER_OK;
}

/* fmi2SerializedFMUstateSize, fmi3SerializedFMUStateSize: STATE_HEAD bytes and the slave's */
static LAYER_STATUS state_size(Instance *c, void *s, size_t *size, const char *fmi_name) {
    if (!provided(c, c->can_serialize, CAN_SERIALIZE, fmi_name)) return LAYER_ERROR;
    StateBox *b = box_of(c, s, fmi_name);
    if (!b || !size) return b ? refuse(c, "%s: NULL size pointer", fmi_name) : LAYER_ERROR;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    char *data;
    Py_ssize_t n = 0;
    LAYER_STATUS status = state_data(c, b, fmi_name, &data, &n);
    py.PyGILState_Release(gil);
    if (status == LAYER_OK) *size = (size_t)n + STATE_HEAD;
    return status;
}

/* fmi2SerializeFMUstate, fmi3SerializeFMUState: into out[size], first the STATE_HEAD bytes of the
 * instance's part (see above), then the slave's bytes; `size_fn` names the size call */
static LAYER_STATUS serialize_state(Instance *c, void *s, void *out, size_t size, const char *fmi_name, const char *size_fn) {
    if (!provided(c, c->can_serialize, CAN_SERIALIZE, fmi_name)) return LAYER_ERROR;
    StateBox *b = box_of(c, s, fmi_name);
    if (!b) return LAYER_ERROR;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    char *data;
    Py_ssize_t n = 0;
    LAYER_STATUS status = state_data(c, b, fmi_name, &data, &n);
    Py_ssize_t total = n + (Py_ssize_t)STATE_HEAD;
    if (status == LAYER_OK && (!out || size < (size_t)total)) {
        status = refuse(c, "%s: the buffer of %zu bytes is smaller than the %zd of the state (%s)", fmi_name, size, total, size_fn);
    } else if (status == LAYER_OK) {
        unsigned char *bytes = out;
        bytes[0] = (unsigned char)b->mode;
        memcpy(bytes + 1, &b->time, sizeof b->time);
        memcpy(bytes + STATE_HEAD, data, (size_t)n);
    }
    py.PyGILState_Release(gil);
    return status;
}

/* whether in[size] starts with the instance's part of a serialised state: a lifecycle state of
 * STATE_MODES (exactly one) and a finite time */
static int state_head_ok(const unsigned char *in, size_t size) {
    double time;
    if (!in || size < STATE_HEAD || !(in[0] & STATE_MODES) || (in[0] & (in[0] - 1))) return 0;
    memcpy(&time, in + 1, sizeof time);
    return isfinite(time);
}

/* fmi2DeSerializeFMUstate, fmi3DeserializeFMUState: a new state in *s from in[size] (the bytes of
 * `serialize_fn`): taken in the lifecycle state and at the time of its head (see above), the rest
 * the slave's */
static LAYER_STATUS deserialize_state(Instance *c, const void *in, size_t size, void **s, const char *fmi_name,
                                      const char *serialize_fn) {
    if (!provided(c, c->can_serialize, CAN_SERIALIZE, fmi_name)) return LAYER_ERROR;
    if (!s || !state_head_ok(in, size))
        return refuse(c, "%s: expected the bytes of %s and a state pointer", fmi_name, serialize_fn);
    const unsigned char *head = in;
    int mode = head[0];
    double time;
    memcpy(&time, head + 1, sizeof time);
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *bytes = py.PyBytes_FromStringAndSize((const char *)in + STATE_HEAD, (Py_ssize_t)(size - STATE_HEAD));
    PyObject *state = bytes ? call(c, M_STATE_FROM_BYTES, fmi_name, bytes, NULL, NULL) : NULL;
    LAYER_STATUS status = state ? store_box(s, mode, time, state, bytes) : (py.Py_DecRef(bytes), LAYER_ERROR);
    py.PyGILState_Release(gil);
    return status;
}

#endif
