"""The FMI 2.0 adapter of :class:`~cosim.engine.component.Component`, on fmpy's ``FMU2Slave``.

Status codes (FMI 2.0): Warning is accepted (the FMU's messages are kept); Discard with
``fmi2Terminated`` true ends the run normally (:mod:`cosim.engine.faults`); Discard
without it, Error and Fatal are faults; Pending (an asynchronous step) is refused.
Integer and Enumeration (an Integer in FMI 2.0) values travel as ``fmi2Integer``, Boolean
as ``fmi2Boolean``, String as ``fmi2String`` (:class:`Fmi2TypedExchange`).
"""
from __future__ import annotations

import ctypes

from .component import Component
from .exchange import TypedExchange, bound_function, gil_holding_library
from .modeldesc import fmu_facts

#: FMI 2.0 functions by variable type (an Enumeration is an Integer)
TYPED_CALLS = {"Integer": ("fmi2GetInteger", "fmi2SetInteger", ctypes.c_int),
               "Enumeration": ("fmi2GetInteger", "fmi2SetInteger", ctypes.c_int),
               "Boolean": ("fmi2GetBoolean", "fmi2SetBoolean", ctypes.c_int),
               "String": ("fmi2GetString", "fmi2SetString", ctypes.c_char_p)}

_FMI2_TERMINATED = 3  # fmi2StatusKind fmi2Terminated
_FMI2_LAST_SUCCESSFUL_TIME = 2  # fmi2StatusKind fmi2LastSuccessfulTime


class Fmi2TypedExchange(TypedExchange):
    """The typed exchange with FMI 2.0's ``fmi2{Get,Set}{Integer,Boolean,String}``: one call
    per type and direction, on the value references of the variables exchanged."""

    def _group(self, pairs):
        by_call = {}
        for var, pos in pairs:
            by_call.setdefault(TYPED_CALLS[var.type], []).append((var.value_reference, pos))
        return by_call

    def outputs(self, pairs, view):
        """Read ``(variable, position in view)`` pairs into ``view`` after each step."""
        self.out_view = view
        for (get, _, ctype), items in self._group(pairs).items():
            kind = {"fmi2GetBoolean": "boolean", "fmi2GetString": "string"}.get(get, "integer")
            self.reads.append((*self.bound(get, items, ctype), [p for _, p in items], get, kind))

    def inputs(self, pairs, buf_view):
        """Set ``(variable, buffer slot)`` pairs from the exchange buffer before each step."""
        self.buf_view = buf_view
        for (_, set_, ctype), items in self._group(pairs).items():
            self.writes.append((*self.bound(set_, items, ctype), [s for _, s in items], set_,
                                "string" if set_ == "fmi2SetString" else "integer"))


class Fmi2Component(Component):
    """An FMI 2.0 co-simulation instance."""

    edition = "2.0"
    call_names = {"do_step": "fmi2DoStep", "get_real": "fmi2GetReal", "set_real": "fmi2SetReal"}
    end_signal = "fmi2DoStep returned Discard with fmi2Terminated"

    def __init__(self, comp, unzip_dir, logger):
        from fmpy.fmi2 import FMU2Slave

        self.fmu = FMU2Slave(guid=comp.guid, unzipDirectory=unzip_dir,
                             modelIdentifier=comp.model_identifier, instanceName=comp.name)
        self.fmu.instantiate(callbacks=logger.callbacks, loggingOn=True)
        self.dll = self.fmu.dll
        self.handle = self.fmu.component
        # PythonFMU's fmi2Terminated is true after every failed step: not believed
        self.trusts_terminated = not fmu_facts(comp.fmu_path)["pythonfmu"]
        self.bind(comp)

    def exchange_functions(self):
        """``fmi2DoStep``, ``fmi2GetReal``, ``fmi2SetReal`` through ``ctypes.PyDLL`` (the GIL
        kept: :func:`~cosim.engine.exchange.gil_holding_library`)."""
        lib = gil_holding_library(self.dll)
        return tuple(bound_function(lib, name) for name in ("fmi2DoStep", "fmi2GetReal", "fmi2SetReal"))

    def native_functions(self, function_address):
        """The C addresses of the three exchange functions, for the compiled helper."""
        return tuple(function_address(fn) for fn in (self.do_step, self.get_real, self.set_real))

    def typed_exchange(self, strings):
        return Fmi2TypedExchange(self, strings)

    def setup_experiment(self, start, stop):
        self.fmu.setupExperiment(startTime=start, stopTime=stop)

    def enter_initialisation(self):
        self.fmu.enterInitializationMode()

    def exit_initialisation(self):
        self.fmu.exitInitializationMode()

    def get_value(self, var):
        """Read one variable of any type (initialisation)."""
        vr = [var.value_reference]
        if var.type == "Real":
            return self.fmu.getReal(vr)[0]
        if var.type in ("Integer", "Enumeration"):
            return self.fmu.getInteger(vr)[0]
        if var.type == "Boolean":
            return self.fmu.getBoolean(vr)[0]
        return (self.fmu.getString(vr)[0] or b"").decode("utf-8", "replace")

    def set_value(self, var, value):
        """Set a parameter or input of any type (initialisation and events)."""
        vr = [var.value_reference]
        if var.type == "Real":
            self.fmu.setReal(vr, [float(value)])
        elif var.type in ("Integer", "Enumeration"):  # an Enumeration is an Integer in FMI 2
            self.fmu.setInteger(vr, [int(value)])
        elif var.type == "Boolean":
            self.fmu.setBoolean(vr, [bool(value)])
        else:
            self.fmu.setString(vr, [str(value)])

    def terminate(self):
        return self.fmu.terminate()

    def reset(self):
        return self.fmu.reset()

    def free(self):
        self.fmu.fmi2FreeInstance(self.fmu.component)  # never dlclose: see cosim.engine.pool

    def get_state(self):
        return self.fmu.getFMUstate()

    def set_state(self, state):
        self.fmu.setFMUstate(state)

    def free_state(self, state):
        self.fmu.freeFMUstate(state)

    def ended_simulation(self):
        """``fmi2GetBooleanStatus(fmi2Terminated)`` (False if the FMU cannot say, and for a
        PythonFMU FMU, whose Discard is always a fault)."""
        if not self.trusts_terminated:
            return False
        value = ctypes.c_int(0)
        try:
            fn = self.dll.fmi2GetBooleanStatus
            fn.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(ctypes.c_int)]
            fn.restype = ctypes.c_int
            return fn(self.handle, _FMI2_TERMINATED, ctypes.byref(value)) == 0 and bool(value.value)
        except (AttributeError, OSError):
            return False

    def last_successful_time(self):
        """``fmi2GetRealStatus(fmi2LastSuccessfulTime)``, or None."""
        value = ctypes.c_double(0.0)
        try:
            fn = self.dll.fmi2GetRealStatus
            fn.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(ctypes.c_double)]
            fn.restype = ctypes.c_int
            ok = fn(self.handle, _FMI2_LAST_SUCCESSFUL_TIME, ctypes.byref(value)) == 0
            return value.value if ok else None
        except (AttributeError, OSError):
            return None
