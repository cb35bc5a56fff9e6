"""FMI 3.0 co-simulation FMUs in the master: the scenario's view of their variables and an
instance that offers the master the calls it makes on an FMI 2.0 instance.

A scenario picks the edition per component (``fmi = "3.0"`` in ``[components.X]``, see
:mod:`cosim.scenario`). Everything FMI 3.0 is decided once per component, here:

* :func:`variable_type` maps an FMI 3.0 variable type onto the type names the master
  uses (``Float64`` -> ``Real``, ``Int32`` -> ``Integer``, ``Boolean``, ``String``,
  ``Enumeration``); any other type, and an array variable (one with ``<Dimension>``), is
  refused by the scenario with one line (arrays are not exchanged yet: the master's
  exchange moves one value per value reference);
* :class:`Fmi3Instance` is the master's ``_Instance`` on fmpy's ``FMU3Slave``: its
  ``do_step``, ``get_real`` and ``set_real`` take the FMI 2.0 call's arguments
  ``(c, t, h, flag)`` and ``(c, vrs, n, values)`` and call ``fmi3DoStep``,
  ``fmi3GetFloat64`` and ``fmi3SetFloat64`` (which take the value count and the step's
  out-flags too); its ``fmu`` answers the FMI 2.0 lifecycle calls the master makes
  (``setupExperiment``, ``enterInitializationMode``, ``fmi2FreeInstance``...). The
  Integer/Enumeration/Boolean/String exchange is :class:`Fmi3TypedExchange`.

So an FMI 2.0 run's per-step loop is the same code as before (no edition test in it),
and an FMI 3.0 component steps in the Python loop (the compiled step helper of
:mod:`cosim.native` calls FMI 2.0 functions; ``native_step = False``).

``fmi3DoStep`` with ``terminateSimulation`` true (and a status of at most Warning) is the
FMI 3.0 form of FMI 2.0's Discard with ``fmi2Terminated``: ``do_step`` then returns
Discard and :attr:`Fmi3Instance.terminated` is set, which the master reads as the FMU
ending the run.
"""
from __future__ import annotations

import ctypes

from .master import _Instance, _logger, _TypedExchange

#: FMI 3.0 variable types the master exchanges, as the master's type names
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


def variable_type(v):
    """The master's type name of an fmpy FMI 3.0 model variable, or None if not exchanged."""
    return TYPES.get(v.type)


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
    Boolean (a C ``bool``) and String functions."""

    def _group(self, pairs):
        by_call = {}
        for var, pos in pairs:
            by_call.setdefault(_CALLS[var.type], []).append((var.value_reference, pos))
        return by_call

    def _bound(self, name, items, ctype):
        fn, vrs, n, values = super()._bound(name, items, ctype)
        return _with_count(fn), vrs, n, values

    def outputs(self, pairs, view):
        self.out_view = view
        for (get, _, ctype, kind), items in self._group(pairs).items():
            self.reads.append((*self._bound(get, items, ctype), [p for _, p in items], get, kind))

    def inputs(self, pairs, buf_view):
        self.buf_view = buf_view
        for (_, set_, ctype, kind), items in self._group(pairs).items():
            self.writes.append((*self._bound(set_, items, ctype), [s for _, s in items], set_,
                                kind == "string"))


class Fmi3Instance(_Instance):
    """An FMI 3.0 co-simulation component with the interface of the master's FMI 2.0 instance."""

    native_step = False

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

        return do_step, _with_count(get), _with_count(set_)

    def _typed(self):
        if self.typed is None:
            self.typed = Fmi3TypedExchange(self, self.strings)
        return self.typed

    def get_value(self, var):
        """Read one variable of any type (initialisation)."""
        get = getattr(self.fmu.fmu3, _SCALAR_CALLS[var.type][0])
        return get([var.value_reference])[0]

    def set_value(self, var, value):
        """Set a parameter or input of any type (initialisation and events)."""
        _, set_, convert = _SCALAR_CALLS[var.type]
        getattr(self.fmu.fmu3, set_)([var.value_reference], [convert(value)])
