r"""FMI 3.0 co-simulation FMUs in the master: the scenario's view of their variables and an
instance that offers the master the calls it makes on an FMI 2.0 instance.

A scenario picks the edition per component (``fmi = "3.0"`` in ``[components.X]``, see
:mod:`cosim.scenario`). Everything FMI 3.0 is decided once per component, here:

* :data:`TYPES` maps an FMI 3.0 variable type onto the type names the master
  uses (``Float64`` -> ``Real``, ``Int32`` -> ``Integer``, ``Boolean``, ``String``,
  ``Enumeration``); any other type is refused by the scenario with one line;
* :func:`elements` turns an array of fixed shape of any of these types into its elements
  ``a[1]``, ``a[2]``, ... (row-major ``m[1,1]``, ``m[1,2]``, ...), each a scenario variable
  of its own (``element = (index, size)``; a String array's starts are its ``<Start>``
  elements, :func:`string_array_starts`): parameters, inputs, events, connections and
  recording name elements as they name scalars (a whole array by its name, its elements
  in row-major order). Per type and direction the instance makes one call for all the
  arrays and scalars it exchanges, whole arrays (:class:`_WholeArrays`, ``nValues`` the
  sum of their sizes), and moves each element to or from its place: for the values
  :math:`v` of the call and the elements :math:`x_k` the master exchanges,

  .. math:: x_k = v_{o(a_k) + i_k} \ \text{(get)}, \qquad v_{o(a_k) + i_k} = x_k \ \text{(set)},

  with :math:`a_k` the array of element :math:`k`, :math:`i_k` its 0-based row-major index
  and :math:`o(a)` the position of array :math:`a` in the call (:func:`_reader`,
  :func:`_writer`). A set whose arrays are not all wholly exchanged reads them first, so
  the other elements keep their values (Strings copied at once: the FMU's memory is not
  handed back to it). An array whose size is a structural parameter is refused by the
  scenario with one line naming it;
* :class:`Fmi3Instance` is the master's ``_Instance`` on fmpy's ``FMU3Slave``: its
  ``do_step``, ``get_real`` and ``set_real`` take the FMI 2.0 call's arguments
  ``(c, t, h, flag)`` and ``(c, vrs, n, values)`` and call ``fmi3DoStep``,
  ``fmi3GetFloat64`` and ``fmi3SetFloat64`` (which take the value count and the step's
  out-flags too); its ``fmu`` answers the FMI 2.0 lifecycle calls the master makes
  (``setupExperiment``, ``enterInitializationMode``, ``fmi2FreeInstance``...). The
  Integer/Enumeration/Boolean/String exchange is :class:`Fmi3TypedExchange`.

So an FMI 2.0 run's per-step loop is the same code as before (no edition test in it).
The compiled step helper of :mod:`cosim.native` calls an FMI 3.0 component's
``fmi3DoStep``, ``fmi3GetFloat64`` and ``fmi3SetFloat64`` itself when it exchanges scalar
Float64 variables only (:attr:`Fmi3Instance.native_step`); otherwise the run steps in the
Python loop.

``fmi3DoStep`` with ``terminateSimulation`` true (and a status of at most Warning) is the
FMI 3.0 form of FMI 2.0's Discard with ``fmi2Terminated``: ``do_step`` then returns
Discard and :attr:`Fmi3Instance.terminated` is set, which the master reads as the FMU
ending the run.
"""
from __future__ import annotations

import ctypes
from typing import NamedTuple

from .master import _Instance, _logger, _TypedExchange
from .native import scalar_float64_exchange

#: FMI 3.0 variable types the master exchanges (scalars and arrays of fixed size), as the
#: master's type names
TYPES = {"Float64": "Real", "Int32": "Integer", "Enumeration": "Enumeration", "Boolean": "Boolean",
         "String": "String"}

#: per master type: FMI 3.0 get and set functions, C value type, how a value enters the buffer
_CALLS = {"Integer": ("fmi3GetInt32", "fmi3SetInt32", ctypes.c_int32, "integer"),
          "Enumeration": ("fmi3GetInt64", "fmi3SetInt64", ctypes.c_int64, "integer"),
          "Boolean": ("fmi3GetBoolean", "fmi3SetBoolean", ctypes.c_bool, "boolean"),
          "String": ("fmi3GetString", "fmi3SetString", ctypes.c_char_p, "string")}

#: fmpy's FMU3Slave getter and setter per master type
_SCALAR_CALLS = {"Real": ("getFloat64", "setFloat64", float), "Integer": ("getInt32", "setInt32", int),
                 "Enumeration": ("getInt64", "setInt64", int), "Boolean": ("getBoolean", "setBoolean", bool),
                 "String": ("getString", "setString", str)}


def elements(v, starts=None):
    """``[(name, start, element)]`` of an fmpy FMI 3.0 model variable: a scalar as itself
    (``element = ()``), an array of fixed shape as its elements ``name[i]`` / ``name[i,j]``
    (row-major, 1-based) with ``element = (0-based index, size)`` and the start values its
    ``start`` lists (or ``starts``: a String array's, :func:`string_array_starts`); None for
    an array whose size is a structural parameter."""
    dims = getattr(v, "dimensions", None) or []
    if not dims:
        return [(v.name, v.start, ())]
    if any(d.start is None for d in dims):
        return None
    shape = [int(d.start) for d in dims]
    size = 1
    for n in shape:
        size *= n
    if starts is None:
        starts = str(v.start).split() if v.start is not None else []
    starts = starts if len(starts) == size else [None] * size
    out = []
    for k in range(size):
        idx, rest = [], k
        for n in reversed(shape):
            idx.append(rest % n + 1)
            rest //= n
        out.append((f"{v.name}[{','.join(map(str, reversed(idx)))}]", starts[k], (k, size)))
    return out


def string_array_starts(fmu_path):
    """``{name: [start of each element]}`` of the String arrays of an FMI 3.0 FMU, from the
    ``<Start value=...>`` elements of its modelDescription.xml (fmpy keeps the first only;
    a String may hold spaces, so the values are not one list in an attribute)."""
    import xml.etree.ElementTree as ET
    import zipfile

    with zipfile.ZipFile(fmu_path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    return {v.get("name"): [s.get("value") for s in v.findall("Start")]
            for v in root.iter("String") if v.find("Dimension") is not None}


def element_dependencies(md, deps):
    """``deps`` (output -> inputs it depends on directly, by variable name) with every array
    named by its elements, as the scenario names them (:func:`elements`)."""
    names = {v.name: [n for n, _, _ in (elements(v) or [(v.name, None, ())])] for v in md.modelVariables}
    return {e: tuple(x for u in ins for x in names.get(u, [u])) for out, ins in deps.items()
            for e in names.get(out, [out])}


class _WholeArrays(NamedTuple):
    """One FMI 3.0 get or set of whole arrays (and scalars) that stands for a call on some of
    their elements: the value references once each, the values of them all, and per element
    ``(position in values, position in the call's own values)``."""

    vrs: object  # c_uint array
    nvr: object  # c_size_t
    values: object  # ctype array of every value of the arrays
    nvalues: object  # c_size_t
    pairs: tuple  # (position in values, position in the element call)
    complete: bool  # every value has an element in the call (a set needs no read first)


def _whole_arrays(variables, ctype):
    """The :class:`_WholeArrays` of ``variables`` (one type, scalars and array elements in
    the order of the call), or None when none of them is an array element."""
    if not any(v.element for v in variables):
        return None
    offsets, vrs, total = {}, [], 0
    for v in variables:
        if v.value_reference not in offsets:
            offsets[v.value_reference] = total
            vrs.append(v.value_reference)
            total += v.element[1] if v.element else 1
    pairs = tuple((offsets[v.value_reference] + (v.element or (0,))[0], k) for k, v in enumerate(variables))
    return _WholeArrays((ctypes.c_uint * len(vrs))(*vrs), ctypes.c_size_t(len(vrs)), (ctype * total)(),
                        ctypes.c_size_t(total), pairs, len({s for s, _ in pairs}) == total)


def _reader(get, plan, dest=None):
    """An FMI 2.0-style get ``(c, vrs, n, vals)`` of array elements: one ``get`` of the whole
    arrays, each element copied into ``vals[k]`` (or ``dest[k]``)."""
    vrs, nvr, values, nvalues, pairs, _ = plan

    def read(c, _vrs, _n, vals):
        st = get(c, vrs, nvr, values, nvalues)
        out = vals if dest is None else dest
        for s, k in pairs:
            out[k] = values[s]
        return st

    return read


def _writer(get, set_, plan, source=None, string=False):
    """An FMI 2.0-style set ``(c, vrs, n, vals)`` of array elements: one ``set_`` of the whole
    arrays with each element from ``vals[k]`` (or ``source[k]``). Arrays not wholly in the
    call are read first with ``get``, so their other elements keep their values (Strings
    copied at once: the FMU's own memory is not handed back to it)."""
    vrs, nvr, values, nvalues, pairs, complete = plan
    everything = range(len(values))

    def write(c, _vrs, _n, vals):
        if not complete:
            st = get(c, vrs, nvr, values, nvalues)
            if st > 1:
                return st
            if string:
                for i in everything:
                    values[i] = values[i]  # bytes of our own, kept by the array
        src = vals if source is None else source
        for s, k in pairs:
            values[s] = src[k]
        return set_(c, vrs, nvr, values, nvalues)

    return write


def _with_count(fn):
    """An FMI 3.0 get/set function called with FMI 2.0's arguments (the value count added)."""
    return lambda c, vrs, n, values: fn(c, vrs, n, values, n)


class _Fmi2Lifecycle:
    """The FMI 2.0 lifecycle calls the master makes, on fmpy's ``FMU3Slave``."""

    def __init__(self, fmu3):
        self.fmu3 = fmu3
        self.dll = fmu3.dll
        self.component = fmu3.component
        self.times = (0.0, None)

    def setupExperiment(self, startTime=0.0, stopTime=None, **_):
        self.times = (startTime, stopTime)

    def enterInitializationMode(self):
        start, stop = self.times
        self.fmu3.enterInitializationMode(startTime=start, stopTime=stop)

    def exitInitializationMode(self):
        self.fmu3.exitInitializationMode()

    def terminate(self):
        return self.fmu3.fmi3Terminate(self.fmu3.component)

    def reset(self):
        return self.fmu3.fmi3Reset(self.fmu3.component)

    def fmi2FreeInstance(self, component):
        self.fmu3.fmi3FreeInstance(component)

    def __getattr__(self, name):  # getFloat64, setInt32, ... (get_value, set_value)
        return getattr(self.fmu3, name)


class Fmi3TypedExchange(_TypedExchange):
    """:class:`cosim.master._TypedExchange` with FMI 3.0's Int32, Int64 (Enumeration),
    Boolean (a C ``bool``) and String functions, scalars and array elements: one get and one
    set per type for all of them (whole arrays, :func:`_reader`, :func:`_writer`)."""

    def _group(self, pairs):
        by_call = {}
        for var, pos in pairs:
            by_call.setdefault(_CALLS[var.type], []).append((var, pos))
        return by_call

    def _function(self, name):
        fn = getattr(self.lib, name)
        fn.restype = ctypes.c_int
        return fn

    def _call(self, calls, items, setting):
        """``(fn, vrs, n, vals)`` of one typed get (or set) of ``items`` with FMI 2.0's
        arguments, as :meth:`read` and :meth:`write` call it."""
        get, set_, ctype, kind = calls
        refs = [(v.value_reference, p) for v, p in items]
        fn, vrs, n, vals = super()._bound(set_ if setting else get, refs, ctype)
        plan = _whole_arrays([v for v, _ in items], ctype)
        if plan is None:
            return _with_count(fn), vrs, n, vals
        if setting:
            return _writer(self._function(get), fn, plan, string=kind == "string"), vrs, n, vals
        return _reader(fn, plan), vrs, n, vals

    def outputs(self, pairs, view):
        self.out_view = view
        for calls, items in self._group(pairs).items():
            self.reads.append((*self._call(calls, items, False), [p for _, p in items], calls[0], calls[3]))

    def inputs(self, pairs, buf_view):
        self.buf_view = buf_view
        for calls, items in self._group(pairs).items():
            self.writes.append((*self._call(calls, items, True), [s for _, s in items], calls[1],
                                calls[3] == "string"))


class Fmi3Instance(_Instance):
    """An FMI 3.0 co-simulation component with the interface of the master's FMI 2.0 instance."""

    call_names = {"fmi2DoStep": "fmi3DoStep", "fmi2GetReal": "fmi3GetFloat64", "fmi2SetReal": "fmi3SetFloat64"}

    def __init__(self, comp, unzip_dir):
        from fmpy.fmi3 import FMU3Slave

        fmu3 = FMU3Slave(guid=comp.guid, unzipDirectory=unzip_dir, modelIdentifier=comp.model_identifier,
                         instanceName=comp.name)
        name = comp.name.encode("utf-8")
        log = _logger()._log
        fmu3.instantiate(loggingOn=True,
                         logMessage=lambda env, status, category, message: log(env, name, status, category, message))
        self.fmu = _Fmi2Lifecycle(fmu3)
        self.terminated = False
        self.bind(comp)

    @property
    def native_step(self):
        """The compiled step helper may step it: :func:`cosim.native.scalar_float64_exchange`."""
        return scalar_float64_exchange(self)

    def bind(self, comp):
        self._step_flags = [ctypes.c_bool(False) for _ in range(3)] + [ctypes.c_double(0.0)]
        super().bind(comp)
        self.terminated = False

    def _exchange(self):
        """``do_step``, ``get_real``, ``set_real`` with the FMI 2.0 calls' arguments."""
        lib = ctypes.PyDLL(getattr(self.fmu.dll, "_name", "fmu"), handle=self.fmu.dll._handle)
        step, get, set_ = lib.fmi3DoStep, lib.fmi3GetFloat64, lib.fmi3SetFloat64
        for fn in (step, get, set_):
            fn.restype = ctypes.c_int
        terminate = self._step_flags[1]
        refs = [ctypes.byref(x) for x in self._step_flags]
        keep = ctypes.c_bool(True)

        def do_step(c, t_arg, h_arg, _flag):
            st = step(c, t_arg, h_arg, keep, *refs)
            if terminate.value and st < 2:
                self.terminated = True
                return 2
            return st

        self._get_f64, self._set_f64 = get, set_
        return do_step, _with_count(get), _with_count(set_)

    def set_outputs(self, names, buf, offset, *, pending=False):
        super().set_outputs(names, buf, offset, pending=pending)
        variables = self.comp.variables
        plan = _whole_arrays([variables[n] for n in self.out_names[:self.n_out]], ctypes.c_double)
        if plan is not None:  # whole arrays read, each element copied to its place
            self.get_real = _reader(self._get_f64, plan, self.out_view)

    def set_inputs(self, names, slots, buf, conversions=None):
        super().set_inputs(names, slots, buf, conversions)
        plan = _whole_arrays([self.comp.variables[n] for n in self.in_names], ctypes.c_double)
        if plan is not None:  # whole arrays set; those not wholly connected read first
            self.set_real = _writer(self._get_f64, self._set_f64, plan, self.in_view)

    def _typed(self):
        if self.typed is None:
            self.typed = Fmi3TypedExchange(self, self.strings)
        return self.typed

    def get_value(self, var):
        """Read one variable of any type, or one array element (initialisation)."""
        get = getattr(self.fmu.fmu3, _SCALAR_CALLS[var.type][0])
        index, size = var.element or (0, 1)
        return get([var.value_reference], size)[index]

    def set_value(self, var, value):
        """Set a parameter or input of any type, or one array element (the others kept:
        the array is read, changed and set; initialisation and events)."""
        get, set_, convert = _SCALAR_CALLS[var.type]
        if not var.element:
            getattr(self.fmu.fmu3, set_)([var.value_reference], [convert(value)])
            return
        index, size = var.element
        values = list(getattr(self.fmu.fmu3, get)([var.value_reference], size))
        values[index] = convert(value)
        getattr(self.fmu.fmu3, set_)([var.value_reference], values)
