/* adrc-cosim's export layers for pythonfmu slaves: the calls of a bound slave both layers make
 * the same way (a part of python_runtime.h that needs the layer's own types).
 *
 * Included by fmi2_python.c and ../fmi3_export/fmi3_python.c after they have defined:
 *  - LAYER_STATUS, LAYER_OK, LAYER_ERROR: their FMI status type and its OK and Error values;
 *  - Instance, with `PyObject *methods[]` (the bound slave methods, NULL where missing);
 *  - its fields resources, cls, can_state and can_serialize (set by load_slave);
 *  - M_STATE_TO_BYTES (the index of _fmu_state_to_bytes in methods), g_describe and g_load (the
 *    loader's describe() and load());
 *  - refuse(Instance *, fmt, ...) (log an error, enter the error state) and forward_logs();
 *  and define bind(Instance *, int visible) (a new slave object and its bound methods).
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

/* a method without a result that matters: its status */
static LAYER_STATUS call_simple(Instance *c, int m, const char *fmi_name) {
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *r = call(c, m, fmi_name, NULL, NULL, NULL);
    py.Py_DecRef(r);
    py.PyGILState_Release(gil);
    return r ? LAYER_OK : LAYER_ERROR;
}

static int bind(Instance *c, int visible);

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

/* the state's bytes, made once per state, as *data and *n (GIL held) */
static LAYER_STATUS state_data(Instance *c, StateBox *b, const char *fmi_name, char **data, Py_ssize_t *n) {
    if (!b->bytes) b->bytes = call(c, M_STATE_TO_BYTES, fmi_name, b->state, NULL, NULL);
    if (!b->bytes) return LAYER_ERROR;
    return py.PyBytes_AsStringAndSize(b->bytes, data, n) == 0 ? LAYER_OK : py_failed(c, fmi_name);
}

#endif
