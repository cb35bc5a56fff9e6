"""Run inside the host's Python by adrc-cosim's FMI 2.0 export layer (``fmi2_python.c``).

This text is compiled into the layer's binary (it is not imported from the installed
project: an FMU needs only Python from its host) and executed once per loaded library in a
namespace of its own. It loads a pythonfmu slave exactly by the contract of pythonfmu's
stock layer (``PySlaveInstance.cpp``):

1. ``fmuResourceLocation`` (a ``file:`` URI, percent-decoded) is the resources folder;
2. the module named by the first line of ``resources/slavemodule.txt`` is imported with
   the resources folder first on ``sys.path``;
3. the slave class is the class defined in that module that derives from a class named
   ``Fmi2Slave`` with the longest method resolution order (pythonfmu's builder's rule,
   ``get_model_class``: a slave may derive from ``Fmi2Slave`` through a base class of its
   own, such as the slave kit's ``ModelSlave``);
4. it is instantiated with the keyword arguments ``instance_name``, ``resources`` and
   ``visible`` (what pythonfmu 0.7.0's ``Fmi2Slave.__init__`` reads).

It imports only the standard library, and never the name ``pythonfmu``: the variable types
and causalities are read from the slave's ``vars`` (by class and enum *names*), so a slave
bundling pythonfmu under a private name loads the same way.
"""
import importlib
import os
import sys
import xml.etree.ElementTree as ET
from urllib.parse import unquote, urlparse

#: variable type codes of the C layer (VT_* in fmi2_python.c)
_TYPES = {"Real": 1, "Integer": 2, "Boolean": 3, "String": 4}

#: when a variable may be set (SET_* in fmi2_python.c): never, always, before initialisation ends
_SET_NEVER, _SET_ALWAYS, _SET_BEFORE_INIT_END = 0, 1, 2

#: the slave methods the layer binds, in the order of M_* in fmi2_python.c
METHODS = ("setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "do_step",
           "terminate", "get_real", "get_integer", "get_boolean", "get_string", "set_real",
           "set_integer", "set_boolean", "set_string", "_get_fmu_state", "_set_fmu_state",
           "_fmu_state_to_bytes", "_fmu_state_from_bytes")


class LoadError(Exception):
    """The FMU cannot be instantiated (the message is logged by the layer)."""


def resources_folder(uri):
    """The local folder of a ``file:`` URI (``file:///a%20b/resources`` -> ``/a b/resources``)."""
    parts = urlparse(uri)
    if parts.scheme != "file":
        raise LoadError(f"fmuResourceLocation {uri!r}: expected a file: URI")
    path = unquote(parts.path)
    if parts.netloc not in ("", "localhost"):
        path = f"//{parts.netloc}{path}"
    return os.path.normpath(path)


def marker_keys(resources):
    """The ``key=value`` lines of ``resources/cosim_export_layer.txt`` as a dict, or None
    without that file."""
    marker = os.path.join(resources, "cosim_export_layer.txt")
    if not os.path.isfile(marker):
        return None
    with open(marker, encoding="utf-8") as f:
        return dict(line.strip().split("=", 1) for line in f if "=" in line)


def model_description(resources, names=("guid", "canGetAndSetFMUstate", "canSerializeFMUstate")):
    """``(guid, canGetAndSetFMUstate, canSerializeFMUstate)`` of the FMU (``names``: the three
    attributes' names, FMI 3.0's ``instantiationToken``, ``canGetAndSetFMUState``,
    ``canSerializeFMUState`` for the FMI 3.0 layer).

    Read from ``resources/cosim_export_layer.txt`` (written by adrc-cosim's build: a host may
    extract only ``binaries/`` and ``resources/``) if it names the token, else from
    ``../modelDescription.xml``.
    """
    token, get_set, serialize = names
    keys = marker_keys(resources)
    if keys is not None and token in keys:
        return keys[token], keys.get(get_set) == "true", keys.get(serialize) == "true"
    path = os.path.join(os.path.dirname(resources), "modelDescription.xml")
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise LoadError(f"{path}: cannot read the model description ({exc})") from None
    cs = root.find("CoSimulation")
    if cs is None:
        raise LoadError(f"{path}: no <CoSimulation> element")
    return root.get(token), cs.get(get_set) == "true", cs.get(serialize) == "true"


def slave_class(resources, base="Fmi2Slave"):
    """The slave class, found by pythonfmu's contract (see the module docstring): the deepest
    subclass of a class named ``base`` (``Fmi3Slave`` for the FMI 3.0 layer)."""
    listing = os.path.join(resources, "slavemodule.txt")
    try:
        with open(listing, encoding="utf-8") as f:
            name = f.readline().strip()
    except OSError as exc:
        raise LoadError(f"{listing}: {exc.strerror}") from None
    if resources not in sys.path:
        sys.path.insert(0, resources)
    module = importlib.import_module(name)
    depth = {cls: len(cls.__mro__) for cls in vars(module).values()
             if isinstance(cls, type) and cls.__module__ == module.__name__
             and any(parent.__name__ == base for parent in cls.__mro__[1:])}
    deepest = [cls for cls, n in depth.items() if n == max(depth.values(), default=0)]
    if len(deepest) != 1:
        found = ", ".join(sorted(c.__name__ for c in deepest)) or "none"
        raise LoadError(f"module {name}: expected one deepest {base} subclass (pythonfmu's rule), "
                        f"found {found}")
    return deepest[0]


def load(uri, guid):
    """``(resources, slave class, can_get_set_state, can_serialize)``; checks the GUID first."""
    resources = resources_folder(uri)
    md_guid, can_state, can_serialize = model_description(resources)
    if guid != md_guid:
        raise LoadError(f"GUID {guid!r} is not this FMU's ({md_guid!r})")
    return resources, slave_class(resources), can_state, can_serialize


def _variable_table(slave):
    """One byte per value reference: type code * 4 + when settable (0xFF: no such variable)."""
    vrs = list(slave.vars)
    table = bytearray(b"\xff" * (max(vrs) + 1 if vrs else 0))
    for vr, var in slave.vars.items():
        causality = getattr(var.causality, "name", None)
        variability = getattr(var.variability, "name", None)  # None: pythonfmu's default
        if causality == "input" or (causality == "parameter" and variability != "fixed"):
            settable = _SET_ALWAYS
        elif causality == "parameter":
            settable = _SET_BEFORE_INIT_END
        else:
            settable = _SET_NEVER
        table[vr] = _TYPES.get(type(var).__name__, 0) * 4 + settable
    return bytes(table)


def instantiate(cls, instance_name, resources, visible):
    """A new slave and what the layer binds once: ``(slave, methods, table, names, log queue,
    exchange)``.

    ``methods`` are the bound methods of :data:`METHODS` (None where missing), ``table`` is
    :func:`_variable_table`, ``names`` the variable names by value reference (for messages).
    A module that
    defines ``_cosim_layer_bindings(slave)`` (adrc-cosim's guard) may replace some of them
    and give ``exchange(vrs, setting)``, which compiles the fast get/set of one set of value
    references (None when that set cannot take it).
    """
    slave = cls(instance_name=instance_name, resources=resources, visible=bool(visible))
    module = sys.modules.get(cls.__module__)
    hook = getattr(module, "_cosim_layer_bindings", None)
    layer = hook(slave) if hook is not None else {}
    methods = tuple(layer.get(name) or getattr(slave, name, None) for name in METHODS)
    table = _variable_table(slave)
    names = tuple(slave.vars[vr].name if vr in slave.vars else "?" for vr in range(len(table)))
    return slave, methods, table, names, slave._get_log_queue(), layer.get("exchange")


def describe(exc_type, exc):
    """One line for an exception: ``TypeName: message``."""
    text = " ".join(str(exc).split()) if exc is not None else ""
    return f"{getattr(exc_type, '__name__', 'Exception')}: {text}" if text else getattr(
        exc_type, "__name__", "Exception")


def log_entry(msg):
    """``(status, category, text)`` of one of the slave's queued ``LogMsg``."""
    return int(msg.status), str(msg.category or "logAll"), str(msg.msg)
