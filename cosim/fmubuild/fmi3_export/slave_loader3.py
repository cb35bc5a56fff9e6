"""Run inside the host's Python by adrc-cosim's FMI 3.0 export layer (``fmi3_python.c``).

Compiled into the layer's binary after the FMI 2.0 loader (``../fmi2_export/slave_loader.py``)
and executed in the same namespace, so it reuses that loader's ``resources_folder``,
``marker_keys``, ``model_description``, ``slave_class``, ``describe``, ``log_entry`` and
``LoadError`` (it must not start with ``from __future__``). It loads a pythonfmu3 slave by the contract of pythonfmu3's
stock layer (``PySlaveInstance.cpp`` of pythonfmu3 0.3.4):

1. ``resourcePath`` is the resources folder: FMI 3.0 passes a native path; a ``file:`` URI
   (which the stock layer also accepts, stripping ``file://``) is decoded;
2. the module named by the first line of ``resources/slavemodule.txt`` is imported with the
   resources folder first on ``sys.path``;
3. the slave class is the deepest subclass of a class named ``Fmi3Slave`` in that module
   (the FMI 2.0 layer's rule; the stock layer takes the first ``class X(... Fmi3Slave ...):``
   line of the script, which for adrc-cosim's build is the same class);
4. it is instantiated with the keyword arguments the stock layer passes: ``instance_name``,
   ``resources``, ``logger`` (the stock layer's C++ logger address, which Python cannot use:
   here 0) and ``visible``.

The instantiation token is checked against ``resources/cosim_export_layer.txt``
(``instantiationToken=``), else against ``../modelDescription.xml``.

The layer's fast path of fmi3GetFloat64/fmi3SetFloat64 (``python_runtime.h``: a set of value
references planned once, then read or written in C) asks :func:`plan3` how to reach each
scalar Float64 of a set: a vector or table element of the slave kit (``cosim_item``), an
attribute (pythonfmu3's default accessors), or the variable's own getter/setter. The plan
does what pythonfmu3's ``get_float64``/``set_float64`` do for those variables (the setter
gets the Python float; a value read is converted as ``PyFloat_AsDouble`` does, which takes
any number, as ``float()`` does, but not a string) without their per-call list and type
checks; arrays take the generic path.
"""
import os

#: variable type codes of the C layer (VT_* in fmi3_python.c), by pythonfmu3 class name
TYPES3 = {"Float64": 1, "Int32": 2, "Boolean": 3, "String": 4, "Int64": 5, "Enumeration": 5, "UInt64": 6}

#: the slave methods the FMI 3.0 layer binds, in the order of M_* in fmi3_python.c
METHODS3 = ("setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "do_step",
            "terminate", "get_float64", "get_int32", "get_int64", "get_boolean", "get_string",
            "set_float64", "set_int32", "set_int64", "set_boolean", "set_string", "_get_fmu_state",
            "_set_fmu_state", "_fmu_state_to_bytes", "_fmu_state_from_bytes")


def resources_path3(location):
    """The resources folder of FMI 3.0's ``resourcePath`` (a path, or a ``file:`` URI)."""
    path = resources_folder(location) if location.startswith("file:") else os.path.normpath(location)
    if not os.path.isdir(path):
        raise LoadError(f"resourcePath {location!r}: not a folder")
    return path


def model_description3(resources):
    """``(instantiationToken, canGetAndSetFMUState, canSerializeFMUState)`` of the FMU, from the
    marker written by adrc-cosim's build, else from ``../modelDescription.xml``
    (:func:`model_description` with FMI 3.0's attribute names)."""
    return model_description(resources, ("instantiationToken", "canGetAndSetFMUState", "canSerializeFMUState"))


def load3(location, token):
    """``(resources, slave class, can_get_set_state, can_serialize)``; checks the token first."""
    resources = resources_path3(location)
    md_token, can_state, can_serialize = model_description3(resources)
    if token != md_token:
        raise LoadError(f"instantiation token {token!r} is not this FMU's ({md_token!r})")
    return resources, slave_class(resources, "Fmi3Slave"), can_state, can_serialize


def _settable3(var):
    """When a variable may be set (the FMI 2.0 layer's _SET_* codes): inputs and tunable
    parameters always, fixed parameters before initialisation ends, nothing else."""
    causality = getattr(var.causality, "name", None)
    variability = getattr(var.variability, "name", None)  # None: pythonfmu3's default
    if causality == "input" or (causality == "parameter" and variability != "fixed"):
        return _SET_ALWAYS
    return _SET_BEFORE_INIT_END if causality == "parameter" else _SET_NEVER


def _variable_table3(slave):
    """``(table, sizes)``: one byte per value reference, type code * 4 + when settable (0xFF:
    no such variable), and the number of values of each (an array's element count)."""
    vrs = list(slave.vars)
    n = max(vrs) + 1 if vrs else 0
    table, sizes = bytearray(b"\xff" * n), [0] * n
    for vr, var in slave.vars.items():
        table[vr] = TYPES3.get(type(var).__name__, 15) * 4 + _settable3(var)
        sizes[vr] = int(var.size(slave.vars)) if hasattr(var, "size") else 1
    return bytes(table), tuple(sizes)


#: the layer's access kinds (A_* in python_runtime.h): getattr(obj, key), obj[key], obj()/obj(v)
_ATTR, _ITEM, _CALL = 0, 1, 2


def _default_accessor_codes(slave):
    """``(getter code, setter code)`` of the lambdas pythonfmu3's ``register_variable`` gives a
    scalar variable without its own accessors (``getattr(owner, var.local_name)`` and
    ``setattr(owner, var.local_name, v)``), found among the constants of that method of the
    slave's own ``Fmi3Slave`` (the copy bundled in the FMU); None where not found."""
    base = next((k for k in type(slave).__mro__ if k.__name__ == "Fmi3Slave"), None)
    code = getattr(getattr(base, "register_variable", None), "__code__", None)
    consts = [k for k in (code.co_consts if code else ()) if isinstance(k, type(code))]
    find = lambda names: next((k for k in consts if k.co_names == names), None)  # noqa: E731
    return find(("getattr", "local_name")), find(("setattr", "local_name"))


def _access3(var, setting, defaults):
    """How the layer reaches one scalar Float64 variable: ``(kind, obj, key)``, or None (the
    generic path). A variable that declares ``cosim_item = (container, key)`` (the slave kit's,
    whose accessors are exactly that subscript) is ``container[key]``; one with pythonfmu3's
    default accessor is the attribute of its owner; anything else its own getter or setter."""
    if type(var).__name__ != "Float64" or getattr(var, "dimensions", None):
        return None
    fn = var.setter if setting else var.getter
    if fn is None:
        return None
    item = getattr(var, "cosim_item", None)
    if item is not None:
        return (_ITEM, item[0], item[1])
    code = getattr(fn, "__code__", None)
    if code is not None and code is defaults[bool(setting)]:
        cells = dict(zip(code.co_freevars, (cell.cell_contents for cell in fn.__closure__)))
        if cells.get("var") is var:
            return (_ATTR, cells["owner"], var.local_name)
    return (_CALL, fn, None)


def plan3(slave, vrs, setting, defaults):
    """The layer's plan of one set of Float64 value references (``setting``: of a set, else of a
    get): a tuple of :func:`_access3` per variable, or None when any takes the generic path.
    The layer checks the types, causalities and values of every call itself (before the plan is
    used), so a plan is only how to reach the values."""
    out = []
    for vr in vrs:
        access = _access3(slave.vars[vr], setting, defaults) if vr in slave.vars else None
        if access is None:
            return None
        out.append(access)
    return tuple(out)


def instantiate3(cls, instance_name, resources, visible):
    """A new slave and what the layer binds once: ``(slave, methods, table, sizes, names, log
    queue, planner)`` (``methods``: the bound methods of :data:`METHODS3`, None where missing;
    ``planner(vrs, setting)``: :func:`plan3` of this slave)."""
    slave = cls(instance_name=instance_name, resources=resources, logger=0, visible=int(bool(visible)))
    methods = tuple(getattr(slave, name, None) for name in METHODS3)
    table, sizes = _variable_table3(slave)
    names = tuple(slave.vars[vr].name if vr in slave.vars else "?" for vr in range(len(table)))
    defaults = _default_accessor_codes(slave)
    return (slave, methods, table, sizes, names, slave._get_log_queue(),
            lambda vrs, setting: plan3(slave, vrs, setting, defaults))
