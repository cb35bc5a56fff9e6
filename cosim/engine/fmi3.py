r"""The FMI 3.0 adapter of :class:`~cosim.engine.component.Component`, on fmpy's ``FMU3Slave``.

A scenario picks the edition per component (``fmi = "3.0"``, :mod:`cosim.engine.scenario`); its
variables come from :mod:`cosim.engine.modeldesc` (:func:`~cosim.engine.modeldesc.elements`:
an array of fixed shape as its elements, ``element = (index, size)``).

* The exchange functions keep the neutral argument lists of
  :class:`~cosim.engine.component.Component` and call ``fmi3DoStep``, ``fmi3GetFloat64``
  and ``fmi3SetFloat64`` (which take the value count and the step's out-flags too).
  ``fmi3DoStep`` with ``terminateSimulation`` true (and a status of at most Warning) ends
  the run after that step: ``do_step`` then returns :data:`~cosim.engine.faults.ENDED`,
  :meth:`Fmi3Component.ended_simulation` is true and the run keeps the step's outputs,
  read at :meth:`~Fmi3Component.last_successful_time`, as its last row.
* Per type and direction the instance makes one call for all the arrays and scalars it
  exchanges, whole arrays (:class:`WholeArrays`, ``nValues`` the sum of their sizes), and
  moves each element to or from its place: for the values :math:`v` of the call and the
  elements :math:`x_k` the master exchanges,

  .. math:: x_k = v_{o(a_k) + i_k} \ \text{(get)}, \qquad v_{o(a_k) + i_k} = x_k \ \text{(set)},

  with :math:`a_k` the array of element :math:`k`, :math:`i_k` its 0-based row-major index
  and :math:`o(a)` the position of array :math:`a` in the call (:func:`array_reader`,
  :func:`array_writer`). A set whose arrays are not all wholly exchanged reads them first,
  so the other elements keep their values (Strings copied at once: the FMU's memory is not
  handed back to it).
* The compiled step helper of :mod:`cosim.engine.native` calls its ``fmi3DoStep``,
  ``fmi3GetFloat64`` and ``fmi3SetFloat64`` itself when it exchanges scalar Float64
  variables only (:attr:`Fmi3Component.native_step`).
"""
from __future__ import annotations

import ctypes
from typing import NamedTuple

from . import native
from .component import Component
from .exchange import TypedExchange, bound_function, gil_holding_library
from .faults import ENDED

#: per master type: FMI 3.0 get and set functions, C value type, how a value enters the
#: buffer (:class:`~cosim.engine.exchange.TypedExchange`: a 64-bit integer as its bits; a
#: Binary's C values are pointers, its calls wrapped by :func:`binary_reader`)
TYPED_CALLS = {"Integer": ("fmi3GetInt32", "fmi3SetInt32", ctypes.c_int32, "integer"),
               "Enumeration": ("fmi3GetInt64", "fmi3SetInt64", ctypes.c_int64, "integer"),
               "Boolean": ("fmi3GetBoolean", "fmi3SetBoolean", ctypes.c_bool, "boolean"),
               "String": ("fmi3GetString", "fmi3SetString", ctypes.c_char_p, "string"),
               "Float32": ("fmi3GetFloat32", "fmi3SetFloat32", ctypes.c_float, "float"),
               "Int8": ("fmi3GetInt8", "fmi3SetInt8", ctypes.c_int8, "integer"),
               "UInt8": ("fmi3GetUInt8", "fmi3SetUInt8", ctypes.c_uint8, "integer"),
               "Int16": ("fmi3GetInt16", "fmi3SetInt16", ctypes.c_int16, "integer"),
               "UInt16": ("fmi3GetUInt16", "fmi3SetUInt16", ctypes.c_uint16, "integer"),
               "UInt32": ("fmi3GetUInt32", "fmi3SetUInt32", ctypes.c_uint32, "integer"),
               "Int64": ("fmi3GetInt64", "fmi3SetInt64", ctypes.c_int64, "bits"),
               "UInt64": ("fmi3GetUInt64", "fmi3SetUInt64", ctypes.c_uint64, "bits"),
               "Binary": ("fmi3GetBinary", "fmi3SetBinary", ctypes.c_void_p, "binary")}

#: fmpy's FMU3Slave getter and setter per master type, and the Python type of a value
SCALAR_CALLS = {"Real": ("getFloat64", "setFloat64", float), "Integer": ("getInt32", "setInt32", int),
                "Enumeration": ("getInt64", "setInt64", int), "Boolean": ("getBoolean", "setBoolean", bool),
                "String": ("getString", "setString", str), "Float32": ("getFloat32", "setFloat32", float),
                "Int8": ("getInt8", "setInt8", int), "UInt8": ("getUInt8", "setUInt8", int),
                "Int16": ("getInt16", "setInt16", int), "UInt16": ("getUInt16", "setUInt16", int),
                "UInt32": ("getUInt32", "setUInt32", int), "Int64": ("getInt64", "setInt64", int),
                "UInt64": ("getUInt64", "setUInt64", int), "Binary": ("getBinary", "setBinary", bytes)}


class WholeArrays(NamedTuple):
    """One FMI 3.0 get or set of whole arrays (and scalars) that stands for a call on some of
    their elements: the value references once each, the values of them all, and per element
    ``(position in values, position in the element call)``."""

    vrs: object  # c_uint array
    nvr: object  # c_size_t
    values: object  # ctype array of every value of the arrays
    nvalues: object  # c_size_t
    pairs: tuple  # (position in values, position in the element call)
    complete: bool  # every value has an element in the call (a set needs no read first)


def whole_arrays(variables, ctype):
    """The :class:`WholeArrays` of ``variables`` (one type, scalars and array elements in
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
    return WholeArrays((ctypes.c_uint * len(vrs))(*vrs), ctypes.c_size_t(len(vrs)), (ctype * total)(),
                       ctypes.c_size_t(total), pairs, len({s for s, _ in pairs}) == total)


def array_reader(get, plan, dest=None):
    """A get ``(c, vrs, n, vals)`` of array elements: one ``get`` of the whole arrays, each
    element copied into ``vals[k]`` (or ``dest[k]``)."""
    vrs, nvr, values, nvalues, pairs, _ = plan

    def read(c, _vrs, _n, vals):
        st = get(c, vrs, nvr, values, nvalues)
        out = vals if dest is None else dest
        for s, k in pairs:
            out[k] = values[s]
        return st

    return read


def array_writer(get, set_, plan, source=None, string=False):
    """A set ``(c, vrs, n, vals)`` of array elements: one ``set_`` of the whole arrays with
    each element from ``vals[k]`` (or ``source[k]``). Arrays not wholly in the call are read
    first with ``get``, so their other elements keep their values (Strings copied at once:
    the FMU's own memory is not handed back to it)."""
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


def with_count(fn):
    """An FMI 3.0 get/set function called with the neutral arguments (the value count added)."""
    return lambda c, vrs, n, values: fn(c, vrs, n, values, n)


def binary_reader(get, count):
    """``fmi3GetBinary`` as a neutral get ``(c, vrs, n, vals)`` of ``count`` scalars whose
    ``vals`` is a list: each value's bytes copied into ``vals[k]`` at once (the FMU's
    memory is valid until its next call only; a NULL pointer reads as no bytes)."""
    sizes, pointers = (ctypes.c_size_t * count)(), (ctypes.c_void_p * count)()

    def read(c, vrs, n, vals):
        st = get(c, vrs, n, sizes, pointers, n)
        if st < 2:
            for k in range(count):
                vals[k] = ctypes.string_at(pointers[k], sizes[k]) if pointers[k] else b""
        return st

    return read


def binary_writer(set_, count):
    """``fmi3SetBinary`` as a neutral set ``(c, vrs, n, vals)`` of ``count`` scalars from
    the ``bytes`` in the list ``vals`` (the FMU copies them during the call)."""
    sizes, pointers = (ctypes.c_size_t * count)(), (ctypes.c_char_p * count)()

    def write(c, vrs, n, vals):
        for k in range(count):
            sizes[k], pointers[k] = len(vals[k]), vals[k]
        return set_(c, vrs, n, sizes, pointers, n)

    return write


class Fmi3TypedExchange(TypedExchange):
    """The typed exchange with FMI 3.0's functions of every type but Float64 (an Enumeration
    through Int64, a Boolean as a C ``bool``, a Binary through :func:`binary_reader` and
    :func:`binary_writer`), scalars and array elements: one get and one set per type for
    all of them (whole arrays, :func:`array_reader`, :func:`array_writer`)."""

    def _group(self, pairs):
        by_call = {}
        for var, pos in pairs:
            by_call.setdefault(TYPED_CALLS[var.type], []).append((var, pos))
        return by_call

    def _call(self, calls, items, setting):
        """``(fn, vrs, n, vals)`` of one typed get (or set) of ``items`` with the neutral
        arguments, as :meth:`read` and :meth:`write` call it."""
        get, set_, ctype, kind = calls
        refs = [(v.value_reference, p) for v, p in items]
        fn, vrs, n, vals = self.bound(set_ if setting else get, refs, ctype)
        if kind == "binary":  # scalars only (the scenario refuses a Binary array)
            wrap = binary_writer if setting else binary_reader
            return wrap(fn, len(items)), vrs, n, [b""] * len(items)
        plan = whole_arrays([v for v, _ in items], ctype)
        if plan is None:
            return with_count(fn), vrs, n, vals
        if setting:
            return array_writer(bound_function(self.lib, get), fn, plan, string=kind == "string"), vrs, n, vals
        return array_reader(fn, plan), vrs, n, vals

    def outputs(self, pairs, view):
        self.out_view = view
        for calls, items in self._group(pairs).items():
            self.reads.append((*self._call(calls, items, False), [p for _, p in items], calls[0], calls[3]))

    def inputs(self, pairs, buf_view):
        self.buf_view = buf_view
        for calls, items in self._group(pairs).items():
            self.writes.append((*self._call(calls, items, True), [s for _, s in items], calls[1], calls[3]))


class Fmi3Component(Component):
    """An FMI 3.0 co-simulation instance."""

    edition = "3.0"
    call_names = {"do_step": "fmi3DoStep", "get_real": "fmi3GetFloat64", "set_real": "fmi3SetFloat64"}
    end_signal = "fmi3DoStep returned terminateSimulation"

    def __init__(self, comp, unzip_dir, logger):
        from fmpy.fmi3 import FMU3Slave

        fmu3 = FMU3Slave(guid=comp.guid, unzipDirectory=unzip_dir, modelIdentifier=comp.model_identifier,
                         instanceName=comp.name)
        name = comp.name.encode("utf-8")
        log = logger.log
        fmu3.instantiate(loggingOn=True,
                         logMessage=lambda env, status, category, message: log(env, name, status, category, message))
        self.fmu = fmu3
        self.dll = fmu3.dll
        self.handle = fmu3.component
        self.times = (0.0, None)
        self.terminated = False
        self.bind(comp)

    @property
    def native_step(self):
        """The compiled step helper may step it: :func:`cosim.engine.native.scalar_float64_exchange`."""
        return native.scalar_float64_exchange(self)

    def native_functions(self, function_address):
        """The C addresses of ``fmi3DoStep``, ``fmi3GetFloat64``, ``fmi3SetFloat64``."""
        return native.fmi3_functions(self.dll)

    def native_step_record(self):
        """A new :class:`~cosim.engine.native.Fmi3Step` for ``fmi3DoStep``'s out-arguments."""
        return native.Fmi3Step()

    def bind(self, comp):
        self._step_flags = [ctypes.c_bool(False) for _ in range(3)] + [ctypes.c_double(0.0)]
        super().bind(comp)
        self.terminated = False
        self.ended_at = None

    def exchange_functions(self):
        """``do_step``, ``get_real``, ``set_real`` with the neutral arguments."""
        lib = gil_holding_library(self.dll)
        step, get, set_ = (bound_function(lib, name) for name in ("fmi3DoStep", "fmi3GetFloat64", "fmi3SetFloat64"))
        terminate, last_time = self._step_flags[1], self._step_flags[3]
        refs = [ctypes.byref(x) for x in self._step_flags]
        keep = ctypes.c_bool(True)

        def do_step(c, t_arg, h_arg, _flag):
            st = step(c, t_arg, h_arg, keep, *refs)
            if terminate.value and st < 2:
                self.terminated = True
                self.ended_at = last_time.value
                return ENDED
            return st

        self._get_f64, self._set_f64 = get, set_
        return do_step, with_count(get), with_count(set_)

    def typed_exchange(self, strings):
        return Fmi3TypedExchange(self, strings)

    def set_outputs(self, names, buf, offset, *, pending=False):
        super().set_outputs(names, buf, offset, pending=pending)
        variables = self.comp.variables
        plan = whole_arrays([variables[n] for n in self.out_names[:self.n_out]], ctypes.c_double)
        if plan is not None:  # whole arrays read, each element copied to its place
            self.get_real = array_reader(self._get_f64, plan, self.out_view)

    def set_inputs(self, names, slots, buf, conversions=None):
        super().set_inputs(names, slots, buf, conversions)
        plan = whole_arrays([self.comp.variables[n] for n in self.in_names], ctypes.c_double)
        if plan is not None:  # whole arrays set; those not wholly connected read first
            self.set_real = array_writer(self._get_f64, self._set_f64, plan, self.in_view)

    def setup_experiment(self, start, stop):
        """Kept for :meth:`enter_initialisation` (FMI 3.0 passes the times there); the
        structural parameters the scenario sets are set now, in Configuration Mode."""
        self.times = (start, stop)
        structural = [(self.comp.variables[n], v) for n, v in self.comp.parameters.items()
                      if self.comp.variables[n].causality == "structuralParameter"]
        if structural:
            self.fmu.enterConfigurationMode()
            for var, value in structural:
                getattr(self.fmu, SCALAR_CALLS[var.type][1])([var.value_reference], [value])
            self.fmu.exitConfigurationMode()

    def enter_initialisation(self):
        start, stop = self.times
        self.fmu.enterInitializationMode(startTime=start, stopTime=stop)

    def exit_initialisation(self):
        self.fmu.exitInitializationMode()

    def get_value(self, var):
        """Read one variable of any type, or one array element (initialisation)."""
        get = getattr(self.fmu, SCALAR_CALLS[var.type][0])
        index, size = var.element or (0, 1)
        return get([var.value_reference], size)[index]

    def set_value(self, var, value):
        """Set a parameter or input of any type, or one array element (the others kept:
        the array is read, changed and set; initialisation and events). A structural
        parameter was set in Configuration Mode (:meth:`setup_experiment`)."""
        if var.causality == "structuralParameter":
            return
        get, set_, convert = SCALAR_CALLS[var.type]
        if not var.element:
            getattr(self.fmu, set_)([var.value_reference], [convert(value)])
            return
        index, size = var.element
        values = list(getattr(self.fmu, get)([var.value_reference], size))
        values[index] = convert(value)
        getattr(self.fmu, set_)([var.value_reference], values)

    def terminate(self):
        return self.fmu.fmi3Terminate(self.handle)

    def reset(self):
        return self.fmu.fmi3Reset(self.handle)

    def free(self):
        self.fmu.fmi3FreeInstance(self.handle)  # never dlclose: see cosim.engine.pool

    def get_state(self):
        return self.fmu.getFMUState()

    def set_state(self, state):
        self.fmu.setFMUState(state)

    def free_state(self, state):
        self.fmu.freeFMUState(state)

    def ended_simulation(self):
        """True after a step that returned ``terminateSimulation``."""
        return self.terminated

    def last_successful_time(self):
        """``lastSuccessfulTime`` of the step that ended the simulation (None before one)."""
        return self.ended_at if self.terminated else None
