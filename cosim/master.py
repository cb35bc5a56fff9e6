"""The co-simulation master: fixed base step, multi-rate, Gauss–Seidel or Jacobi.

Semantics
---------
The base step is ``T`` and base step ``j`` starts at ``t_j = t0 + j*T`` (a product,
never an accumulated sum). A component with communication step ``h_i = r_i*T`` steps at
every ``j`` with ``j mod r_i = 0``, over ``[t_j, t_j + h_i]``.

Outputs: after ``fmi2DoStep(t_k, h_i)`` a component's outputs describe ``t_k + h_i``. Its
**published** outputs at ``t_j`` are those of its last communication point ``<= t_j``
(for a component in mid-step: the outputs it had when its current step began); its
**latest** outputs are those of its last step.

At each ``t_j`` the master, in this order,

1. applies the events due at ``j`` (set an unconnected input or a tunable parameter);
2. records one row (every ``decimation``-th step, the last step, and the step at which an
   interrupted run stops): the time and every recorded output as **published** at
   ``t_j``, so a row describes ``t_j`` whatever the components' rates;
3. steps the due components:

   * **Gauss–Seidel** (default): one after the other in the scenario's order, each first
     receiving the **latest** outputs of its sources (for a source stepped earlier at
     ``t_j``, its outputs at the end of that step). A sampled controller stepped before its
     plant reads ``y(t_j)`` and its output ``u_j`` drives the plant over ``[t_j, t_{j+1}]``.
   * **Jacobi**: every due component receives its sources' outputs **published** at
     ``t_j``, then all step; a controller's output reaches the plant one communication step
     later. With communication steps of which one divides the other this is libcosim's
     rule, row for row (``tests/integration/test_multirate_ssp.py``); when neither
     divides the other libcosim passes an output only every ``lcm(r_src, r_dst)`` base
     steps, so its destination may see an older value than here.

Initialisation: every instance gets its experiment, Initialisation Mode and start values;
then each connected input is set from its source's initial output, in the order of the
FMUs' ModelStructure dependencies (a direct feed-through chain is resolved from its
start; a loop of direct feed-through is refused naming it, :func:`initialisation_order`);
then every instance leaves Initialisation Mode.

Status codes (FMI 2.0): Warning is accepted (the FMU's messages are kept); Discard with
``fmi2Terminated`` true ends the run normally at ``t_j`` (``run.json``: ``ended_by``);
Discard without it, Error and Fatal are faults; Pending (an asynchronous step) is refused.

Types: Integer, Enumeration (an Integer in FMI 2.0) and Boolean values travel through the
exchange buffer as doubles (exact), a String as its index in the run's
:class:`StringTable` (copied out of the FMU's memory at the ``fmi2GetString`` that returns
it); such runs step in the Python loop.

Phases: :func:`_run` opens the outputs, instantiates and wires the components
(:func:`_prepare`: the buffer, the recorder, the stepper chosen once), initialises them
and runs :func:`_step_loop`, whose body is ``events.apply``, ``recorder.sample`` and
``stepper.step`` (:class:`_NativeStepper`, :class:`_GaussSeidel` or :class:`_Jacobi`).

Fast path: value references are resolved once into ctypes arrays; per component and
step there is one ``fmi2SetReal`` (connected inputs), one ``fmi2DoStep`` and one
``fmi2GetReal`` (the outputs anybody reads), called directly on the FMU's shared library.
All outputs live in one exchange buffer that ``fmi2GetReal`` writes in place and that
inputs are set from (without a copy when they are one contiguous run); a recorded row is
one ``memmove`` of the buffer into a preallocated numpy block that is flushed to
``signals.csv``. The calls of one base step are made by a small compiled helper
(:mod:`cosim.native`) when a C compiler is available, else by the Python loop; both give
the same bits.

Faults: a status worse than ``fmi2Warning`` or a non-finite output stops the run with a
:class:`~cosim.errors.RunFault` naming component, variable, time and step; the rows
recorded up to then are on disk and ``run.json`` says ``"completed": false``.
"""
from __future__ import annotations

import atexit
import ctypes
import functools
import os
import shutil
import tempfile
import time as _time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import metrics as _metrics
from . import native as _native
from .errors import CosimError, RunFault, ScenarioError
from .outdir import OutputError, OutputFolder, describe_os_error
from .progress import percent_bar
from .realtime import RealTimeOverrun, SlackWriter, WallClockPacer
from .results import RESULT_FILES, RunResult, SignalWriter, clean_json, structured, versions, write_json
from .scenario import COUPLINGS, load_scenario

_STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}
_BLOCK = 2048  # rows per flush of signals.csv


class _Logger:
    """Collects FMU log messages; keeps the last ones per instance for fault reports."""

    def __init__(self):
        from fmpy.fmi2 import (
            calloc,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            free,
        )

        self.messages = {}
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # No fmpy logger proxy: it keeps one Python logger per process (the last one
        # registered anywhere gets every FMU's messages). pythonfmu passes the whole message
        # as the format string, so nothing needs formatting here.
        self.callbacks = cb

    def _log(self, env, instance_name, status, category, message):
        name = instance_name.decode("utf-8", "replace") if instance_name else "?"
        text = message.decode("utf-8", "replace").replace("%%", "%") if message else ""
        lst = self.messages.setdefault(name, [])
        lst.append((status, text.strip()))
        del lst[:-20]

    def warnings(self, names):
        """``{instance: [message, ...]}`` of the Warning-status messages kept (the last 20
        messages per instance are kept)."""
        out = {}
        for name in names:
            texts = [" ".join(text.split()) for status, text in self.messages.get(name, []) if status == 1 and text]
            if texts:
                out[name] = texts
        return out

    def ended_with_error(self, name):
        """True when the instance's last message has status Error or Fatal: a Discard with
        ``fmi2Terminated`` is then a fault, not a normal end (pythonfmu reports every failed
        ``do_step`` as Discard with Terminated true, after logging the error)."""
        msgs = self.messages.get(name)
        return bool(msgs) and msgs[-1][0] >= 3

    def last_error(self, name):
        for status, text in reversed(self.messages.get(name, [])):
            if status >= 2 and text:
                return " ".join(text.split())
        return None


#: reuse instances across runs in one process (fmi2Reset) instead of instantiating anew
REUSE_INSTANCES = os.environ.get("COSIM_REUSE_INSTANCES", "1") != "0"
#: step with the compiled helper of :mod:`cosim.native` when it is available (else Python)
NATIVE = True
_LOGGER = None
_POOL = {}  # (fmu content key, instance name) -> [free instances, reset and ready]


def _logger():
    global _LOGGER
    if _LOGGER is None:
        _LOGGER = _Logger()
    return _LOGGER


def _acquire(comp, unzip_dir):
    """An instance of ``comp``'s FMU: a pooled one after ``fmi2Reset`` or a new one.

    Reusing an instance (``fmi2Reset`` makes pythonfmu build a fresh slave object) costs
    about 0.9 ms against 4.9 ms for a new instantiation (measured on the AUV plant), which
    matters for sweeps of many short runs.
    """
    free = _POOL.get((unzip_dir, comp.name)) if REUSE_INSTANCES else None
    if free:
        inst = free.pop()
        inst.bind(comp)
        return inst
    if getattr(comp, "fmi", "2.0") == "3.0":  # chosen once per component: cosim/fmi3.py
        from .fmi3 import Fmi3Instance

        return Fmi3Instance(comp, unzip_dir)
    return _Instance(comp, unzip_dir)


def _free_pool():
    """Free every pooled instance while the interpreter is still whole (at exit)."""
    for free in _POOL.values():
        for inst in free:
            try:
                inst.fmu.fmi2FreeInstance(inst.fmu.component)
            except Exception:
                pass
    _POOL.clear()


atexit.register(_free_pool)


def _release(inst, unzip_dir, healthy):
    """Back to the pool (terminate + reset) after a clean run, else free the instance."""
    try:
        if healthy and inst.fmu.terminate() == 0 and inst.fmu.reset() == 0:
            _POOL.setdefault((unzip_dir, inst.name), []).append(inst)
            return
    except Exception:
        pass
    try:
        inst.fmu.fmi2FreeInstance(inst.fmu.component)  # never dlclose: see _extract
    except Exception:
        pass


def _exchange_functions(dll):
    """``fmi2DoStep``, ``fmi2GetReal``, ``fmi2SetReal`` of a loaded FMU library, bound for
    the per-step exchange.

    * Through ``ctypes.PyDLL``, so the GIL is kept: fmpy loads the library as a
      ``ctypes.CDLL``, whose calls release the GIL, and a pythonfmu FMU then takes it back
      at once (``PyGILState_Ensure``) and gives it up on return, two hand-overs per call
      and three calls per component and step. For a compiled FMU keeping the GIL only
      means other Python threads wait during the call (the master is single-threaded).
    * Without ``argtypes``: the master passes only ctypes objects it made for exactly
      these parameters (``c_void_p`` instance, ``c_uint``/``c_double`` arrays,
      ``c_size_t`` counts, ``c_double`` times, ``c_int`` flag), so no per-call argument
      conversion is needed.

    Measured: 1.34 -> 0.95 us per fmi2GetReal call; the paper-B run (4 FMUs) 69.4 ->
    65.6 us per base step from the GIL alone.
    """
    lib = ctypes.PyDLL(getattr(dll, "_name", "fmu"), handle=dll._handle)
    out = []
    for name in ("fmi2DoStep", "fmi2GetReal", "fmi2SetReal"):
        fn = getattr(lib, name)
        fn.restype = ctypes.c_int
        out.append(fn)
    return out


_TRUE = ctypes.c_int(1)  # noSetFMUStatePriorToCurrentCommunicationPoint

#: FMI 2.0 functions by variable type (an Enumeration is an Integer)
_TYPED_CALLS = {"Integer": ("fmi2GetInteger", "fmi2SetInteger", ctypes.c_int),
                "Enumeration": ("fmi2GetInteger", "fmi2SetInteger", ctypes.c_int),
                "Boolean": ("fmi2GetBoolean", "fmi2SetBoolean", ctypes.c_int),
                "String": ("fmi2GetString", "fmi2SetString", ctypes.c_char_p)}


class StringTable:
    """The String values of one run, each kept once: the exchange buffer carries a String
    as its index here (a double), so recording, holding and both couplings move it as they
    move any value, and the run's rows are decoded to text only when written.

    ``values[k]`` is the text of index ``k``; :meth:`index` adds a text seen for the first
    time. A run's table only grows (a few distinct texts in any sensible run).
    """

    def __init__(self):
        self.values = []
        self._index = {}

    def index(self, text):
        """The index of ``text`` (added if new), as a float for the exchange buffer."""
        k = self._index.get(text)
        if k is None:
            k = self._index[text] = len(self.values)
            self.values.append(text)
        return float(k)

    def text(self, value):
        """The text a buffer value stands for."""
        return self.values[int(value)]


class _TypedExchange:
    """The per-step exchange of one instance's Integer, Enumeration, Boolean and String
    variables.

    Their values travel through the same exchange buffer of doubles as the Real ones (a
    32-bit integer and a Boolean 0/1 are exact in a double; a String is its index in the
    run's :class:`StringTable`), so recording and the couplings treat every type alike; one
    ``fmi2Get{Integer,Boolean,String}`` per type after each step, one ``fmi2Set...`` per
    type before it. A String an FMU returns is its memory only until its next call: it is
    copied (``bytes``) and decoded in the same statement. Runs with such variables step in
    the Python loop (the compiled helper moves Reals only).
    """

    def __init__(self, inst, strings):
        self.inst = inst
        self.strings = strings
        lib = ctypes.PyDLL(getattr(inst.fmu.dll, "_name", "fmu"), handle=inst.fmu.dll._handle)
        self.lib = lib
        self.reads, self.writes = [], []

    def _group(self, pairs):
        by_call = {}
        for var, pos in pairs:
            by_call.setdefault(_TYPED_CALLS[var.type], []).append((var.value_reference, pos))
        return by_call

    def _bound(self, name, items, ctype):
        fn = getattr(self.lib, name)
        fn.restype = ctypes.c_int
        n = len(items)
        return fn, (ctypes.c_uint * n)(*[vr for vr, _ in items]), ctypes.c_size_t(n), (ctype * n)()

    def outputs(self, pairs, view):
        """Read ``(variable, position in view)`` pairs into ``view`` after each step."""
        self.out_view = view
        for (get, _, ctype), items in self._group(pairs).items():
            kind = {"fmi2GetBoolean": "boolean", "fmi2GetString": "string"}.get(get, "integer")
            self.reads.append((*self._bound(get, items, ctype), [p for _, p in items], get, kind))

    def inputs(self, pairs, buf_view):
        """Set ``(variable, buffer slot)`` pairs from the exchange buffer before each step."""
        self.buf_view = buf_view
        for (_, set_, ctype), items in self._group(pairs).items():
            self.writes.append((*self._bound(set_, items, ctype), [s for _, s in items], set_,
                                set_ == "fmi2SetString"))

    def read(self):
        """After a step (and after initialisation): 0, or ``(status, call)`` of a failed read."""
        c, view = self.inst.c, self.out_view
        for fn, vrs, n, vals, positions, name, kind in self.reads:
            st = fn(c, vrs, n, vals)
            if st > 1:
                return st, name
            if kind == "integer":
                for k, p in enumerate(positions):
                    view[p] = vals[k]
            elif kind == "boolean":
                for k, p in enumerate(positions):
                    view[p] = 1.0 if vals[k] else 0.0
            else:  # vals[k] copies the FMU's bytes (a NULL pointer reads as "")
                index = self.strings.index
                for k, p in enumerate(positions):
                    view[p] = index((vals[k] or b"").decode("utf-8", "replace"))
        return 0

    def write(self):
        """Before a step: 0, or ``(status, call)`` of a failed set."""
        c, view = self.inst.c, self.buf_view
        for fn, vrs, n, vals, slots, name, string in self.writes:
            if string:
                text = self.strings.text
                for k, s in enumerate(slots):
                    vals[k] = text(view[s]).encode("utf-8")
            else:
                for k, s in enumerate(slots):
                    vals[k] = int(view[s])
            st = fn(c, vrs, n, vals)
            if st > 1:
                return st, name
        return 0


def _doubles(arr):
    """A flat memoryview of doubles on a ctypes array: iterating and indexing it is several
    times faster than the ctypes array itself (``sum`` of 15 values: 0.27 against 1.7 us)."""
    return memoryview(arr).cast("B").cast("d")


class _Instance:
    """One instantiated component and its preallocated exchange buffers."""

    #: the compiled step helper may step it (an FMI 3.0 one: :attr:`cosim.fmi3.Fmi3Instance.native_step`)
    native_step = True
    #: the FMI function a fault names, by the FMI 2.0 name the master uses
    call_names = {}

    def __init__(self, comp, unzip_dir):
        from fmpy.fmi2 import FMU2Slave

        self.fmu = FMU2Slave(guid=comp.guid, unzipDirectory=unzip_dir,
                             modelIdentifier=comp.model_identifier, instanceName=comp.name)
        self.fmu.instantiate(callbacks=_logger().callbacks, loggingOn=True)
        self.bind(comp)

    def bind(self, comp):
        """Attach the component's settings (for a new or a reused instance)."""
        self.comp = comp
        self.name = comp.name
        self.ratio = comp.ratio
        self.h = comp.step
        self.c = ctypes.c_void_p(self.fmu.component)
        self.h_arg = ctypes.c_double(self.h)
        self.do_step, self.get_real, self.set_real = self._exchange()
        self.out_names = []
        self.in_names = []
        self.n_in = self.n_out = 0
        self.in_copies = self.in_scaled = ()
        self.typed = None  # the Integer/Enumeration/Boolean/String exchange, if any
        self.strings = None  # the run's StringTable (set by _wire)

    def _exchange(self):
        """``do_step``, ``get_real``, ``set_real`` for the per-step exchange."""
        return _exchange_functions(self.fmu.dll)

    def set_outputs(self, names, buf, offset, *, pending=False):
        """Read ``names`` with one fmi2GetReal into ``buf[offset:offset + len(names)]``, or,
        with ``pending``, into a private array that :meth:`publish` copies into the buffer
        when the component's step has ended (Jacobi, multi-rate: see :func:`run`)."""
        self.out_names = list(names)
        variables = self.comp.variables
        n_real = sum(variables[v].type == "Real" for v in names)
        assert all(variables[v].type == "Real" for v in names[:n_real]), "Real outputs first"
        n = len(names)  # the block: the Real outputs, then the Integer/Enumeration/Boolean ones
        self.n_out = n_real
        self.n_block = n
        self.out_off = offset
        self.n_out_arg = ctypes.c_size_t(n_real)
        self.out_vrs = (ctypes.c_uint * n_real)(*[variables[v].value_reference for v in names[:n_real]])
        self.block_addr = ctypes.addressof(buf) + offset * 8  # this component's block of the buffer
        self.out_vals = (ctypes.c_double * n)() if pending else (ctypes.c_double * n).from_buffer(buf, offset * 8)
        self.out_view = _doubles(self.out_vals)
        self.pending = pending
        self.held = (ctypes.c_double * n)()  # outputs at the last communication point (recording)
        typed_out = [(variables[v], k) for k, v in enumerate(names) if k >= n_real]
        if typed_out:
            self._typed().outputs(typed_out, self.out_view)

    def _typed(self):
        if self.typed is None:
            self.typed = _TypedExchange(self, self.strings)
        return self.typed

    def publish(self):
        """Pending outputs into the exchange buffer (the step that made them has ended)."""
        ctypes.memmove(self.block_addr, ctypes.addressof(self.out_vals), 8 * self.n_block)

    def hold(self):
        """Keep the outputs at this communication point for the rows recorded mid-step."""
        ctypes.memmove(ctypes.addressof(self.held), self.block_addr, 8 * self.n_block)

    def set_inputs(self, names, slots, buf, conversions=None):
        """Set ``names`` with one fmi2SetReal from ``buf[slots]``: straight from the buffer
        when the slots are one contiguous run (no copy), else through a private array.
        Integer, Enumeration and Boolean inputs are set by :class:`_TypedExchange`.

        ``conversions`` (one ``(scale, offset)`` per input, or ``None``): a connection's
        declared unit conversion, ``input = scale * output + offset``.
        """
        variables = self.comp.variables
        typed = [(variables[v], s) for v, s in zip(names, slots) if variables[v].type != "Real"]
        if typed:
            self._typed().inputs(typed, _doubles(buf))
            keep = [k for k, v in enumerate(names) if variables[v].type == "Real"]
            names = [names[k] for k in keep]
            slots = [slots[k] for k in keep]
            conversions = [conversions[k] for k in keep] if conversions else None
        self.in_names = list(names)
        n = len(names)
        self.n_in = n
        self.n_in_arg = ctypes.c_size_t(n)
        self.in_vrs = (ctypes.c_uint * n)(*[self.comp.variables[v].value_reference for v in names])
        conversions = conversions or [(1.0, 0.0)] * n
        self.in_scaled = tuple((k, s, a, b) for k, (s, (a, b)) in enumerate(zip(slots, conversions))
                               if (a, b) != (1.0, 0.0))
        if n and not self.in_scaled and list(slots) == list(range(slots[0], slots[0] + n)):
            self.in_vals = (ctypes.c_double * n).from_buffer(buf, slots[0] * 8)
            self.in_copies = ()
        else:
            self.in_vals = (ctypes.c_double * n)()
            scaled = {k for k, *_ in self.in_scaled}
            self.in_copies = tuple((k, s) for k, s in enumerate(slots) if k not in scaled)
        self.in_view = _doubles(self.in_vals)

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


_EXTRACTED = {}
_EXTRACT_ROOT = None


def remove_extracted():
    """Remove this process's extracted FMU folders (at exit, registered with ``atexit``). The
    libraries stay mapped: on POSIX a loaded shared library outlives its file."""
    if _EXTRACT_ROOT is not None:
        shutil.rmtree(_EXTRACT_ROOT, ignore_errors=True)


def _extract(fmu_path):
    """Extract an FMU once per process and content; later runs reuse the folder.

    A pythonfmu FMU's shared library must stay loaded for the life of the process: the
    Python objects it creates outlive ``fmi2FreeInstance``, and unloading the library
    (fmpy's ``freeInstance`` calls ``dlclose``) makes the garbage collector crash later.
    So instances are freed with ``fmi2FreeInstance`` only, and each FMU content is
    extracted (and its library loaded) once.
    """
    global _EXTRACT_ROOT
    from .archive import safe_extract

    st = Path(fmu_path).stat()
    key = (str(Path(fmu_path).resolve()), st.st_mtime_ns, st.st_size)
    if key not in _EXTRACTED:
        if _EXTRACT_ROOT is None:
            _EXTRACT_ROOT = Path(tempfile.mkdtemp(prefix="cosim_fmus_"))
            atexit.register(remove_extracted)
        # the process id in the name: a forked worker (cosim reproduce's) inherits this root
        # and this table, and two siblings extracting the same FMU must not replace each
        # other's folder (safe_extract replaces an existing target) while one uses it
        target = _EXTRACT_ROOT / f"{os.getpid()}_{len(_EXTRACTED)}_{Path(fmu_path).stem}"
        _EXTRACTED[key] = str(safe_extract(fmu_path, target))
    return _EXTRACTED[key]


def _seeds(scenario):
    out = {}
    for c in scenario.components:
        for name, var in c.variables.items():
            if "seed" in name.lower() and var.causality == "parameter":
                value = c.parameters.get(name, var.start)
                out[f"{c.name}.{name}"] = int(value) if var.type == "Integer" else value
    return out


_STOP = []  # non-empty: a stop was requested (signal); checked once per base step
_STEPPING = []  # non-empty while a run is stepping


def stepping():
    """True while a run is stepping (signals then only request a stop)."""
    return bool(_STEPPING)


def request_stop(signum=None, frame=None):
    """Ask the running master to stop after the current step (a signal handler).

    A ``KeyboardInterrupt`` raised by Python's default SIGINT handler could land inside an
    FMU's Python code and from there reach pythonfmu's C++ layer, which must never see an
    exception; so while a run is stepping, SIGINT (and, from the CLI, SIGTERM) only set this
    flag and the master stops between two steps, keeping the results so far.
    """
    now = _time.monotonic()
    if _STOP and FORCE_STOP_ON_SECOND_SIGNAL and now - _STOP[0][1] > FORCE_STOP_AFTER:
        os.write(2, b"cosim: stopped at once (a second interrupt while a component was stepping); "
                    b"the rows flushed so far are in the output folder's .cosim-staging-* folder\n")
        os._exit(130)
    _STOP.append((signum, now))


#: a second SIGINT/SIGTERM more than :data:`FORCE_STOP_AFTER` seconds after the first, while
#: the stop is still pending, ends the process at once (the CLI sets this: a component stuck
#: in one step cannot be stopped between steps); repeated signals within that time count once
FORCE_STOP_ON_SECOND_SIGNAL = False
FORCE_STOP_AFTER = 1.0


class _StopOnSignal:
    """Route SIGINT to :func:`request_stop` for the duration of a run (main thread only)."""

    def __enter__(self):
        import signal
        import threading

        _STEPPING.append(True)
        self.old = None
        if threading.current_thread() is threading.main_thread():
            self.old = signal.getsignal(signal.SIGINT)
            if self.old is signal.default_int_handler:
                signal.signal(signal.SIGINT, request_stop)
            else:
                self.old = None
        return self

    def __exit__(self, *exc):
        import signal

        _STEPPING.clear()
        _STOP.clear()  # asked for after the last step: the results are whole
        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)
        return False


def run(scenario, *, out_dir=None, coupling=None, progress=False, figures=True, fmu_dir=None,
        keep_signals=True, size_check=True, real_time=None, set=None):  # noqa: A002 - the documented keyword
    """Run a scenario.

    Parameters
    ----------
    scenario : Scenario or path
        A scenario from :func:`cosim.load_scenario`, or the path of a scenario file.
    out_dir : path, optional
        Where ``signals.csv``, ``metrics.json``, ``run.json`` and the figures go; nothing
        is written when omitted. The folder is the user's: it is locked for the run, the
        files are written into a staging folder inside it and moved into place when the
        run ends (also after a fault), and only files an earlier cosim run wrote there are
        ever replaced (see :mod:`cosim.outdir`).
    coupling : {"gauss-seidel", "jacobi"}, optional
        Overrides the scenario's coupling.
    progress : bool
        Show a progress bar (percent, elapsed, ETA) when stderr is a terminal or in a
        notebook (:mod:`cosim.progress`).
    figures : bool
        Write the scenario's figures (needs ``out_dir``).
    keep_signals : bool
        Keep every recorded signal in memory for :attr:`RunResult.signals`. When false,
        only the time and the signals the metrics and figures use are kept (the rest are
        in ``signals.csv``).
    size_check : bool
        Refuse a run whose recording would not fit in the free memory or, with
        ``out_dir``, on the free disk (:func:`check_size`).
    real_time : cosim.realtime.RealTimeSettings, optional
        Pace each base step to the wall clock (hardware in the loop,
        :class:`~cosim.realtime.WallClockPacer`); ``run.json`` then records the jitter, the
        overruns and the worst lateness under ``real_time``. With ``strict`` the first
        overrun stops the run as a fault.
    set : dict, optional
        Overrides ``{"component.variable": value}`` of parameters and unconnected input
        starts, checked as the scenario's values (:func:`cosim.scenario.with_values`);
        ``run.json`` records them under ``overrides``.

    Returns
    -------
    RunResult

    Raises
    ------
    RunFault
        On a fault; its ``result`` attribute holds the partial :class:`RunResult`.
    SizeError
        When the recording would exceed the free disk or memory.
    """
    if not hasattr(scenario, "components"):
        scenario = load_scenario(scenario, fmu_dir=fmu_dir, set=set)
    elif set:
        from .scenario import with_values

        scenario = with_values(scenario, set, key="set")
    coupling = coupling or scenario.coupling
    if coupling not in COUPLINGS:
        raise CosimError(f"--coupling: expected one of {', '.join(COUPLINGS)}, got {coupling!r}")
    kept_names = None if keep_signals else signals_used(scenario)
    unzipped = {c.name: _extract(c.fmu_path) for c in scenario.components}  # before any output
    init_order = initialisation_order(scenario)  # a feed-through loop: refused before any output
    # from here until the files are in place, SIGINT (and the CLI's SIGTERM) only request a
    # stop: the run stops between two steps, and a request while the results are written
    # leaves them whole
    with _StopOnSignal():
        if out_dir is None:
            if size_check:
                check_size(scenario, None, kept_names)
            return _run(scenario, coupling, unzipped, init_order, None, progress, figures, kept_names, real_time)
        return _run_into(scenario, coupling, unzipped, init_order, out_dir, progress, figures, kept_names,
                         size_check, real_time)


def _run_into(scenario, coupling, unzipped, init_order, out_dir, progress, figures, kept_names, size_check,
              real_time):
    """:func:`_run` through an :class:`~cosim.outdir.OutputFolder` at ``out_dir``."""
    expected = list(RESULT_FILES) + ([f"{f['name']}.png" for f in scenario.figures] if figures else [])
    with OutputFolder(out_dir, expected=expected, kind="run") as folder:
        if size_check:
            check_size(scenario, folder.path, kept_names)
        result = None
        try:
            result = _run(scenario, coupling, unzipped, init_order, folder.staging, progress, figures, kept_names,
                          real_time)
        except RunFault as exc:
            result = exc.result
            raise
        finally:
            if result is not None:
                result.out_dir = folder.path
    return result


def signals_used(scenario):
    """The recorded signals the scenario's metrics and figures name (vectors expanded)."""
    recorded = [f"{c}.{v}" for c, v in scenario.record]
    names = set()

    def visit(value):
        if isinstance(value, str):
            names.update(r for r in recorded if r == value or r.startswith(value + "["))
        elif isinstance(value, dict):
            for v in value.values():
                visit(v)
        elif isinstance(value, (list, tuple)):
            for v in value:
                visit(v)

    visit(list(scenario.metrics))
    visit(list(scenario.figures))
    return [r for r in recorded if r in names]


#: bytes per value of ``signals.csv`` (``repr`` of a double: up to 24 characters and a comma)
CSV_BYTES_PER_VALUE = 25


class SizeError(ScenarioError):
    """A run's recording would not fit in the free disk or memory."""


def _free_memory():
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover
        return None


def check_size(scenario, out_dir, kept_names=None):
    """Refuse a run whose recording exceeds the free disk (``signals.csv`` in ``out_dir``)
    or the free memory (the rows kept for the result).

    The recording has ``rows = n_steps // decimation + 2`` rows of ``1 + len(record)``
    values; ``signals.csv`` takes about :data:`CSV_BYTES_PER_VALUE` bytes a value, the rows
    kept in memory 8 bytes a value (``kept_names``: the kept signals, ``None`` for all).

    Raises
    ------
    SizeError
        Naming the numbers and how to override (``--no-size-check``, ``size_check=False``).
    """
    rows = scenario.n_steps // scenario.decimation + 2
    cols = 1 + len(scenario.record)
    kept = cols if kept_names is None else 1 + len(kept_names)
    hint = ("record less (recording.decimation, recording.signals) or a shorter run, "
            "or override with --no-size-check")
    if out_dir is not None:
        free = shutil.disk_usage(out_dir).free
        need = rows * cols * CSV_BYTES_PER_VALUE
        if need > free:
            raise SizeError(scenario.path, "experiment",
                            f"the run records {rows:.4g} rows x {cols} signals, about {need / 1e9:.4g} GB "
                            f"of signals.csv, more than the {free / 1e9:.4g} GB free in {out_dir}; {hint}")
    free = _free_memory()
    need = rows * kept * 8
    if free is not None and need > free:
        raise SizeError(scenario.path, "experiment",
                        f"the run keeps {rows:.4g} rows x {kept} signals in memory, about "
                        f"{need / 1e9:.4g} GB, more than the {free / 1e9:.4g} GB of free memory; {hint}")


#: ``run.json`` of a run that has not ended (stays so if the process is killed or the disk fills)
_NOT_ENDED = "the run did not end (the process was killed, or run.json could not be rewritten)"


def _columns(scenario):
    """The recorded columns: names (time first), units and FMI types by name."""
    names = ["time"] + [f"{c}.{v}" for c, v in scenario.record]
    units, types = {"time": "s"}, {}
    for c, v in scenario.record:
        var = scenario.component(c).variables[v]
        units[f"{c}.{v}"] = var.unit or ""
        types[f"{c}.{v}"] = var.type
    return names, units, types


def _export_layers(scenario):
    """Per component, the FMI export layer of its FMU's Linux binary (``adrc-cosim <version>``,
    ``pythonfmu stock``, or None for an FMU that is not pythonfmu's): see :mod:`cosim.export_layer`."""
    from .export_layer import layer_of_fmu

    return {c.name: layer_of_fmu(c.fmu_path) for c in scenario.components}


def _run_info(scenario, coupling, types):
    """``run.json`` as written when the run begins (it says the run did not end);
    ``types``: the recorded columns' FMI types (``signal_types``, read by
    :func:`cosim.results.read_signals`)."""
    return {
        "scenario": str(Path(scenario.path).resolve()),
        "name": scenario.name,
        "coupling": coupling,
        "start": scenario.start,
        "stop": scenario.stop,
        "base_step": scenario.base_step,
        "steps": scenario.n_steps,
        "fmus": {c.name: str(Path(c.fmu_path).resolve()) for c in scenario.components},
        "export_layer": _export_layers(scenario),
        "seeds": _seeds(scenario),
        "versions": versions(),
        "completed": False,
        "steps_done": 0,
        "wall_time_s": None,
        "error": _NOT_ENDED,
        "signal_types": {"time": "Real", **types},
        "overrides": dict(scenario.overrides),
    }


def _run(scenario, coupling, unzipped, init_order, out_dir, progress, figures, kept_names, real_time=None):
    """Run ``scenario`` (its FMUs extracted in ``unzipped``) writing into ``out_dir`` (a
    staging folder, or ``None``): open the outputs, instantiate and wire, initialise,
    step (:func:`_step_loop`), then close and finish, whatever stopped the run."""
    logger = _logger()
    for c in scenario.components:
        logger.messages.pop(c.name, None)
    wall0 = _time.perf_counter()
    strings = StringTable()
    names, units, types = _columns(scenario)
    mem_names = names if kept_names is None else ["time", *kept_names]
    run_info = _run_info(scenario, coupling, types)
    writer = _open_outputs(out_dir, run_info, names, units, types, strings)
    recorder = _Recorder(scenario.n_steps // scenario.decimation + 2, names, kept_names, writer)
    clock = _Clock(scenario)
    instances = []
    fault = pacer = None
    try:
        for comp in scenario.components:
            instances.append(_acquire(comp, unzipped[comp.name]))
        stepper, multirate = _prepare(instances, scenario, coupling, strings, recorder, clock, logger)
        _initialise(instances, scenario, init_order, logger)
        run_info["native_step"] = isinstance(stepper, _NativeStepper)
        events = _EventQueue(scenario.events, instances, logger)
        pacer = None if real_time is None else WallClockPacer(real_time, scenario.start)
        _step_loop(clock, events, multirate, recorder, stepper if pacer is None else _Paced(stepper, pacer, recorder),
                   percent_bar(scenario.n_steps, scenario.name, enabled=progress))
    except _Terminated as end:  # an FMU ended the simulation: a normal end at t_j
        run_info["ended_by"] = str(end)
        run_info["end_time"] = clock.time(clock.j)
    except RunFault as exc:
        fault = exc
    except OSError as exc:  # signals.csv: disk full, file system gone
        fault = OutputError(describe_os_error(exc))
    except KeyboardInterrupt:
        _STOP.clear()  # consumed: the interruption propagates from here
        fault = KeyboardInterrupt()
    finally:
        if pacer is not None:
            run_info["real_time"] = pacer.summary()
        for inst in instances:
            _release(inst, unzipped[inst.name], healthy=fault is None)
        fault = recorder.close(fault)
    error = None if fault is None else "interrupted" if isinstance(fault, KeyboardInterrupt) else str(fault)
    result = RunResult(scenario=scenario, coupling=coupling, signals=structured(mem_names, recorder.data(), types,
                                                                                strings.values),
                       units={n: units[n] for n in mem_names}, completed=fault is None, steps_done=clock.j,
                       wall_time=_time.perf_counter() - wall0, error=error, out_dir=out_dir)
    return _finish(result, run_info, fault, logger, out_dir, figures)


def _open_outputs(out_dir, run_info, names, units, types, strings):
    """``run.json`` (saying the run did not end) and the ``signals.csv`` writer, or None
    without an output folder."""
    if out_dir is None:
        return None
    try:
        write_json(out_dir / "run.json", run_info)
        return SignalWriter(out_dir / "signals.csv", names, units, types, strings.values)
    except OSError as exc:
        raise OutputError(describe_os_error(exc)) from None


def _prepare(instances, scenario, coupling, strings, recorder, clock, logger):
    """Wire the instances to one exchange buffer (:func:`_wire`) and choose, once, how
    the run steps: ``(stepper, (publishers, holders))``. The compiled helper moves Reals
    only: a run with other types steps in Python, and so does one with an FMI 3.0
    component that exchanges more than scalar Float64 values (its ``native_step``)."""
    jacobi = coupling == "jacobi"
    buf, rec_cols = _wire(instances, scenario, jacobi=jacobi, strings=strings)
    publishers, holders = _multirate_plan(instances)
    recorder.bind(buf, rec_cols, holders)
    native = _native.step_function() if NATIVE and not any(i.typed for i in instances) \
        and all(i.native_step for i in instances) else None
    if native:
        stepper = _NativeStepper(native, instances, jacobi, buf, clock.t_arg, logger)
    else:
        stepper = (_Jacobi if jacobi else _GaussSeidel)(instances, buf, clock.t_arg, logger)
    return stepper, (publishers, holders)


class _Paced:
    """A stepper whose every step is released at its wall-clock deadline (real-time runs);
    the other runs never see it. The recorder's blocks are written to ``signals.csv`` in the
    slack before a deadline (:class:`~cosim.realtime.SlackWriter`), not in one go between two
    steps. A strict pacer's overrun stops the run as a fault."""

    def __init__(self, stepper, pacer, recorder):
        self._step, self._release = stepper.step, pacer.release
        self._idle = None
        if recorder.writer is not None:  # flush hands it a copy of its rows (fancy indexing)
            recorder.writer = SlackWriter(recorder.writer)
            self._idle = recorder.writer.write_some

    def step(self, j, t):
        try:
            self._release(t, self._idle)
        except RealTimeOverrun as exc:
            raise RunFault("real time", None, t, j, str(exc)) from None
        self._step(j, t)


class _Clock:
    """The base steps of a run: ``t_j = t0 + j*T`` (a product, never a sum), the
    ``ctypes`` time the FMU calls take, and ``j``, where the run is (set when the step loop
    ends, however it ends)."""

    def __init__(self, scenario):
        self.t0, self.base, self.n_steps = scenario.start, scenario.base_step, scenario.n_steps
        self.decimation = scenario.decimation
        self.t_arg = ctypes.c_double(self.t0)
        self.j = 0

    def time(self, j):
        return self.t0 + j * self.base


def _step_loop(clock, events, multirate, recorder, stepper, bar):
    """The base steps ``j = 0..n``: at each ``t_j`` apply the events due, publish the
    pending outputs of the slow components whose step has ended (Jacobi), record a row
    (every ``decimation``-th step, the last one, and where a stop request ends the run),
    keep the slow components' outputs at their communication points (Gauss-Seidel), and
    step the due components (see the module docstring)."""
    t0, base, dec, n_steps, t_arg = clock.t0, clock.base, clock.decimation, clock.n_steps, clock.t_arg
    publishers, holders = multirate
    next_ev = events.next
    sample, step = recorder.sample, stepper.step
    show = bar.enabled
    stop = _STOP
    j = 0
    try:
        for j in range(n_steps + 1):
            t = t0 + j * base
            t_arg.value = t
            if next_ev == j:
                next_ev = events.apply(j, t)
            if publishers:
                for ratio, publish in publishers:
                    if j % ratio == 0:
                        publish()
            if j % dec == 0 or j == n_steps or stop:
                sample(j, t)
            if j == n_steps:
                break
            if stop:  # after recording t_j: an interrupted run's last row is where it stopped
                raise KeyboardInterrupt
            if holders:
                for ratio, hold, *_ in holders:
                    if j % ratio == 0:
                        hold()
            step(j, t)
            if show:
                bar.update(j)
    finally:
        bar.close()
        clock.j = j


class _EventQueue:
    """The scenario's events (sorted by base step) and the next one due."""

    def __init__(self, events, instances, logger):
        self.events = events
        self.by_name = {i.name: i for i in instances}
        self.logger = logger
        self.i = 0
        self.next = events[0].step if events else -1

    def apply(self, j, t):
        """Set every event due at base step ``j``; the next event's step (-1: none)."""
        events = self.events
        while 0 <= self.next <= j:
            ev = events[self.i]
            inst = self.by_name[ev.component]
            _guard(inst, f"event set {ev.variable}",
                   lambda: inst.set_value(inst.comp.variables[ev.variable], ev.value), t, self.logger,
                   variable=ev.variable, step=j)
            self.i += 1
            self.next = events[self.i].step if self.i < len(events) else -1
        return self.next


class _Recorder:
    """The recorded rows: a preallocated block of exchange-buffer rows (one ``memmove``
    per row), written to ``signals.csv`` and kept in memory (the kept columns) when full.
    A component in mid-step shows the outputs it held at its last communication point."""

    def __init__(self, n_rows, names, kept_names, writer):
        self.block = min(_BLOCK, n_rows)
        self.names, self.kept_names, self.writer = names, kept_names, writer
        self.width = len(names) if kept_names is None else 1 + len(kept_names)
        self.kept = []  # flushed blocks (the kept columns), for the returned result
        self.r = 0  # rows in the current block
        self.rows = None

    def bind(self, buf, rec_cols, holders):
        """Record from ``buf``: ``rec_cols`` are the recorded signals' slots (time first)."""
        self.rec_cols = rec_cols
        self.mem_cols = rec_cols if self.kept_names is None else \
            [rec_cols[0]] + [rec_cols[self.names.index(n)] for n in self.kept_names]
        self.width = len(self.mem_cols)
        self.rows = np.empty((self.block, len(buf)))
        self.row_bytes = 8 * len(buf)
        self.rows_addr = self.rows.ctypes.data
        self.buf_addr = ctypes.addressof(buf)
        self.view = _doubles(buf)
        self.holders = tuple((ratio, held, off, nbytes) for ratio, _, held, off, nbytes in holders)

    def sample(self, j, t):
        """Row ``t_j``: the time and the buffer, mid-step components patched with their
        held outputs; a full block is flushed."""
        self.view[0] = t
        at = self.rows_addr + self.r * self.row_bytes
        _memmove(at, self.buf_addr, self.row_bytes)
        for ratio, held, off, nbytes in self.holders:
            if j % ratio:  # in mid-step: its outputs at its last communication point
                _memmove(at + off, held, nbytes)
        self.r += 1
        if self.r == self.block:
            self.flush()

    def flush(self):
        r, self.r = self.r, 0
        if r:
            rows = self.rows[:r]
            self.kept.append(rows[:, self.mem_cols])
            if self.writer:
                self.writer.write(rows[:, self.rec_cols])

    def close(self, fault):
        """Flush the last rows and close ``signals.csv``; returns the run's fault (an
        :class:`OutputError` if writing failed and nothing worse happened before)."""
        try:
            try:
                self.flush()
            finally:
                if self.writer:
                    self.writer.close()
        except OSError as exc:
            if fault is None or isinstance(fault, KeyboardInterrupt):
                return OutputError(describe_os_error(exc))
        return fault

    def data(self):
        """The kept rows (2-D)."""
        return np.concatenate(self.kept) if self.kept else np.empty((0, self.width))


_memmove = ctypes.memmove


class _NativeStepper:
    """One base step by the compiled helper (:mod:`cosim.native`): every due component's
    set, step and get in one C call."""

    def __init__(self, native, instances, jacobi, buf, t_arg, logger):
        self.comps, self._keep, self.fmi3_steps = _native_plan(instances)
        self.j_arg = ctypes.c_long(0)
        self.status = ctypes.c_int(0)
        self._args = (self.comps, ctypes.c_size_t(len(instances)), t_arg, self.j_arg, ctypes.c_int(jacobi), buf,
                      ctypes.byref(self.status))
        self._native = native
        self.instances, self.logger = instances, logger

    def step(self, j, t):
        self.j_arg.value = j
        code = self._native(*self._args)
        if code:
            _native_fault(code, self.status.value, self.instances, t, j, self.logger, self.fmi3_steps)


class _GaussSeidel:
    """One base step in Python: the due components one after the other, each set from the
    latest outputs of its sources, stepped, read (:func:`_advance`)."""

    def __init__(self, instances, buf, t_arg, logger):
        self.plan = _python_plan(instances)
        self.view = _doubles(buf)
        self.t_arg, self.logger = t_arg, logger
        # ``step(j, t)``: one C-level partial, no method layer on the per-step path
        self.step = functools.partial(_advance, self.plan, self.view, t_arg, logger, True)


def _advance(steps, view, t_arg, logger, set_inputs, j, t):
    """Step the components of ``steps`` (:class:`_PlanEntry`) due at base step ``j``: set
    their inputs from ``view`` (with ``set_inputs``; Jacobi sets them before), step, read."""
    for ratio, inst, c, set_real, in_vrs, n_in, n_in_arg, in_vals, in_view, copies, do_step, h, h_arg, \
            get_real, out_vrs, n_out, n_out_arg, out_vals, out_view, scaled, typed in steps:
        if ratio != 1 and j % ratio:
            continue
        if set_inputs:
            if typed is not None and typed.writes:
                _typed_status(inst, typed.write(), t, j, logger)
            if n_in:
                for k, i in copies:
                    in_view[k] = view[i]
                for k, i, a, b in scaled:
                    in_view[k] = a * view[i] + b
                st = set_real(c, in_vrs, n_in_arg, in_vals)
                if st > 1:
                    raise RunFault(inst.name, None, t, j, _fault_detail(inst, "fmi2SetReal", st, logger))
        st = do_step(c, t_arg, h_arg, _TRUE)
        if st > 1:
            _step_failed(inst, st, t, j, logger)
        if n_out:
            st = get_real(c, out_vrs, n_out_arg, out_vals)
            if st > 1:
                raise RunFault(inst.name, None, t + h, j, _fault_detail(inst, "fmi2GetReal", st, logger))
            s = sum(out_view)
            if s - s != 0.0:
                _check_finite(inst, t + h, j)
        if typed is not None and typed.reads:
            _typed_status(inst, typed.read(), t + h, j, logger)


class _Jacobi:
    """One base step in Python: every due component set from its sources' outputs
    published at ``t_j``, then all stepped and read (:func:`_advance`)."""

    def __init__(self, instances, buf, t_arg, logger):
        self.plan = _python_plan(instances)
        self.view = _doubles(buf)
        self.t_arg, self.logger = t_arg, logger

    def step(self, j, t):
        view, logger = self.view, self.logger
        due = [e for e in self.plan if j % e.ratio == 0]
        for e in due:
            if e.n_in:
                in_view = e.in_view
                for k, i in e.copies:
                    in_view[k] = view[i]
                for k, i, a, b in e.scaled:
                    in_view[k] = a * view[i] + b
            if e.typed is not None and e.typed.writes:
                _typed_status(e.inst, e.typed.write(), t, j, logger)
            if e.n_in:
                st = e.set_real(e.c, e.in_vrs, e.n_in_arg, e.in_vals)
                if st > 1:
                    raise RunFault(e.inst.name, None, t, j, _fault_detail(e.inst, "fmi2SetReal", st, logger))
        _advance(due, view, self.t_arg, logger, False, j, t)


def _finish(result, run_info, fault, logger, out_dir, figures):
    """Metrics, the final ``run.json`` and the files; raise the run's fault, else return."""
    scenario = result.scenario
    result.ended_by = run_info.get("ended_by")
    if fault is None:
        result.metrics, metric_errors = _compute_metrics(scenario, result.signals)
        if metric_errors:
            run_info["metric_errors"] = metric_errors
            result.metric_reasons = metric_errors
    run_info.update(completed=result.completed, steps_done=result.steps_done,
                    wall_time_s=round(result.wall_time, 4), error=result.error)
    warnings = logger.warnings([c.name for c in scenario.components])
    if warnings:
        run_info["fmu_warnings"] = warnings
    if out_dir is not None:
        fault = _write_results(result, run_info, out_dir, figures, fault)
    if isinstance(fault, RunFault):
        fault.result = result
        raise fault
    if isinstance(fault, OutputError):
        raise fault
    if isinstance(fault, KeyboardInterrupt):
        raise KeyboardInterrupt
    return result


def _compute_metrics(scenario, signals):
    """The scenario's metrics; a metric the data do not allow (e.g. a value outside what its
    kind accepts) is ``None``, with its reason in the second dict (``run.json``'s
    ``metric_errors``), instead of losing the run to a traceback."""
    values, errors = {}, {}
    if any(signals.dtype[n] != np.float64 for n in signals.dtype.names):
        # Integer and Boolean columns in float64 (squares and |x| of int32 would overflow);
        # String columns left out (no metric takes one: refused at load)
        numeric = [n for n in signals.dtype.names if signals.dtype[n].kind != "U"]
        as_float = np.empty(len(signals), dtype=[(n, "f8") for n in numeric])
        for n in numeric:
            as_float[n] = signals[n]
        signals = as_float
    for m in scenario.metrics:
        try:
            values[m["name"]] = _metrics.compute(m, signals)
        except (ValueError, TypeError, ArithmeticError, IndexError, KeyError) as exc:
            values[m["name"]] = None
            errors[m["name"]] = f"{type(exc).__name__}: {exc}"
        if m["name"] not in errors and clean_json(values[m["name"]]) is None:  # null: say why
            errors[m["name"]] = _metrics.null_reason(m, signals, values[m["name"]])
    return values, errors


def _write_results(result, run_info, out_dir, figures, fault):
    """``metrics.json``, the figures and the final ``run.json``; returns the fault (an
    :class:`OutputError` when writing fails, recorded in ``run.json`` if it can be)."""
    try:
        if fault is None:
            write_json(out_dir / "metrics.json", clean_json(result.metrics))
            if figures and result.scenario.figures:
                from .plots import scenario_figures

                scenario_figures(result, out_dir)
        write_json(out_dir / "run.json", run_info)
    except OSError as exc:
        error = describe_os_error(exc)
        result.completed, result.error = False, error
        run_info.update(completed=False, error=error)
        try:
            write_json(out_dir / "run.json", run_info)
        except OSError:
            pass  # run.json keeps its "did not end" error
        return OutputError(error)
    return fault


def _initialise(instances, scenario, order, logger):
    """Initialisation Mode for every instance: experiment, start values, then the connected
    inputs in dependency ``order`` (:func:`initialisation_order`), so that an input of a
    direct feed-through chain sees its source's initial output; then the outputs."""
    t0 = scenario.start
    by_name = {i.name: i for i in instances}
    for inst in instances:
        f = inst.fmu
        _guard(inst, "setupExperiment", lambda: f.setupExperiment(startTime=t0, stopTime=scenario.stop), t0, logger)
        _guard(inst, "enterInitializationMode", f.enterInitializationMode, t0, logger)
        for name, value in {**inst.comp.parameters, **inst.comp.inputs}.items():
            _guard(inst, f"set {name}", lambda n=name, v=value: inst.set_value(inst.comp.variables[n], v),
                   t0, logger, variable=name)
    for con in order:
        src, dst = by_name[con.src], by_name[con.dst]
        value = _guard(src, f"get {con.src_var}", lambda: src.get_value(src.comp.variables[con.src_var]),
                       t0, logger, variable=con.src_var)
        scale, offset = _conversion(con)
        if (scale, offset) != (1.0, 0.0):
            value = scale * value + offset
        _guard(dst, f"set {con.dst_var}", lambda: dst.set_value(dst.comp.variables[con.dst_var], value),
               t0, logger, variable=con.dst_var)
    for inst in instances:
        _guard(inst, "exitInitializationMode", inst.fmu.exitInitializationMode, t0, logger)
        _get_outputs(inst, t0, 0, logger)


_FACTS = {}


def _fmu_facts(comp):
    """What the master needs from an FMU's modelDescription beyond the scenario's variables,
    read once per FMU file:

    ``dependencies``
        ``{output: tuple of inputs it depends on directly}`` (ModelStructure; an output
        without a ``dependencies`` attribute depends on every input, as FMI 2.0 says);
    ``pythonfmu``
        True for an FMU generated by PythonFMU, whose ``fmi2GetBooleanStatus(fmi2Terminated)``
        is true after every failed step: its Discard is always a fault.
    """
    from fmpy import read_model_description

    st = Path(comp.fmu_path).stat()
    key = (str(comp.fmu_path), st.st_mtime_ns, st.st_size)
    if key not in _FACTS:
        md = read_model_description(str(comp.fmu_path), validate=False)
        inputs = tuple(v.name for v in md.modelVariables if v.causality == "input")
        deps = {}
        for unknown in md.outputs:
            if unknown.dependencies is None:
                deps[unknown.variable.name] = inputs
            else:
                deps[unknown.variable.name] = tuple(d.name for d in unknown.dependencies if d.causality == "input")
        if str(md.fmiVersion) == "3.0":  # arrays by their elements, as the scenario names them
            from .fmi3 import element_dependencies

            deps = element_dependencies(md, deps)
        _FACTS[key] = {"dependencies": deps,
                       "pythonfmu": (md.generationTool or "").startswith("PythonFMU")}
    return _FACTS[key]


def initialisation_order(scenario):
    """The connections in the order their values are passed in Initialisation Mode.

    A connection ``s.y -> d.u`` comes after every connection into an input of ``s`` that
    ``y`` depends on directly (its ModelStructure ``dependencies``).

    Raises
    ------
    ScenarioError
        A loop of direct feed-through (an algebraic loop), named connection by connection.
    """
    deps = {c.name: _fmu_facts(c)["dependencies"] for c in scenario.components}
    into = {}  # (component, input) -> connection
    for con in scenario.connections:
        into[(con.dst, con.dst_var)] = con
    before = {}
    for con in scenario.connections:
        needs = deps[con.src].get(con.src_var, ())
        before[con] = [into[(con.src, u)] for u in needs if (con.src, u) in into]
    order, state = [], {}

    def visit(con, path):
        if state.get(con) == "done":
            return
        if state.get(con) == "active":
            loop = path[path.index(con):] + [con]
            chain = " -> ".join(f"{c.src}.{c.src_var}" for c in loop)
            raise ScenarioError(scenario.path, "connections",
                                f"expected no loop of direct feed-through, got {chain} (each output "
                                "depends directly on the input the next one drives; outputs whose FMU "
                                "declares no dependencies depend on every input)")
        state[con] = "active"
        for c in before[con]:
            visit(c, path + [con])
        state[con] = "done"
        order.append(con)

    for con in scenario.connections:
        visit(con, [])
    return order


def _fault_detail(inst, call, status, logger):
    call = getattr(inst, "call_names", {}).get(call, call)  # an FMI 3.0 instance names its own calls
    msg = logger.last_error(inst.name)
    detail = f"{call} returned {_STATUS.get(status, status)}"
    return f"{detail}: {msg}" if msg else detail


def _guard(inst, call, fn, t, logger, *, variable=None, step=0):
    try:
        res = fn()
    except Exception as exc:
        status = getattr(exc, "status", 3)
        raise RunFault(inst.name, variable, t, step, _fault_detail(inst, call, status, logger)) from None
    return res


def _wire(instances, scenario, jacobi=False, strings=None):
    """Lay out one exchange buffer and connect every instance to it.

    ``buf[0]`` is the time; then each instance's outputs that anybody reads, in one block
    per instance (its fmi2GetReal writes there). A destination whose inputs all come from
    one source gets them as a contiguous run in that source's block, so its fmi2SetReal
    reads straight from the buffer; other inputs are copied slot by slot. Returns the
    buffer and the buffer columns of the recorded signals (time first). String values are
    indices in ``strings`` (:class:`StringTable`).
    """
    by_name = {i.name: i for i in instances}
    for inst in instances:
        inst.strings = strings
    needed = {i.name: [] for i in instances}
    runs = {}  # destination -> (source, start index in the source's list)

    def real(comp, var):
        return by_name[comp].comp.variables[var].type == "Real"

    for inst in instances:
        cons = [con for con in scenario.connections if con.dst == inst.name]
        srcs = {con.src for con in cons}
        if len(srcs) == 1 and not any(_conversion(con) != (1.0, 0.0) for con in cons) \
                and all(real(con.src, con.src_var) for con in cons):
            src = srcs.pop()
            want = [con.src_var for con in cons]
            have = needed[src]
            start = next((k for k in range(len(have) - len(want) + 1) if have[k:k + len(want)] == want), None)
            if start is None:
                start = len(have)
                have.extend(want)  # a variable may then be read twice: FMI allows it
            runs[inst.name] = (src, start)
    for con in scenario.connections:
        if con.src_var not in needed[con.src]:
            needed[con.src].append(con.src_var)
    for c, v in scenario.record:
        if v not in needed[c]:
            needed[c].append(v)
    for name, have in needed.items():  # each block: the Real outputs, then the others
        have.sort(key=lambda v, name=name: not real(name, v))  # stable: runs stay contiguous
    for dst, (src, _) in list(runs.items()):
        want = [con.src_var for con in scenario.connections if con.dst == dst]
        have = needed[src]
        runs[dst] = (src, next(k for k in range(len(have) - len(want) + 1) if have[k:k + len(want)] == want))
    buf = (ctypes.c_double * (1 + sum(len(v) for v in needed.values())))()
    offset = 1
    for inst in instances:
        inst.set_outputs(needed[inst.name], buf, offset, pending=jacobi and inst.ratio > 1)
        offset += inst.n_block
    for inst in instances:
        cons = [con for con in scenario.connections if con.dst == inst.name]
        if inst.name in runs:
            src, start = runs[inst.name]
            slots = [by_name[src].out_off + start + k for k in range(len(cons))]
        else:
            slots = [by_name[con.src].out_off + needed[con.src].index(con.src_var) for con in cons]
        inst.set_inputs([con.dst_var for con in cons], slots, buf, [_conversion(con) for con in cons])
    rec_cols = [0] + [by_name[c].out_off + needed[c].index(v) for c, v in scenario.record]
    return buf, rec_cols


class _PlanEntry(NamedTuple):
    """Everything one step of one component in the Python loop needs, bound once (it
    unpacks as fast as a tuple)."""

    ratio: int
    inst: object
    c: object  # the fmi2Component
    set_real: object
    in_vrs: object
    n_in: int
    n_in_arg: object
    in_vals: object
    in_view: object
    copies: tuple  # (input position, buffer slot)
    do_step: object
    h: float
    h_arg: object
    get_real: object
    out_vrs: object
    n_out: int
    n_out_arg: object
    out_vals: object
    out_view: object
    scaled: tuple  # (input position, buffer slot, scale, offset)
    typed: object  # the _TypedExchange, or None


def _python_plan(instances):
    """Per component, a :class:`_PlanEntry`."""
    return [_PlanEntry(i.ratio, i, i.c, i.set_real, i.in_vrs if i.n_in else None, i.n_in,
                       i.n_in_arg if i.n_in else None, i.in_vals if i.n_in else None, i.in_view, i.in_copies,
                       i.do_step, i.h, i.h_arg, i.get_real, i.out_vrs if i.n_out else None, i.n_out,
                       i.n_out_arg if i.n_out else None, i.out_vals if i.n_out else None, i.out_view,
                       i.in_scaled, i.typed)
            for i in instances]


def _multirate_plan(instances):
    """(publishers, holders) of the components slower than the base step (see :func:`run`):
    under Jacobi their pending outputs are published when their step has ended; under
    Gauss-Seidel their outputs are held at each communication point for the rows recorded
    in mid-step. Both empty in a single-rate run."""
    publishers = tuple((i.ratio, i.publish) for i in instances if i.ratio > 1 and i.n_block and i.pending)
    holders = tuple((i.ratio, i.hold, ctypes.addressof(i.held), 8 * i.out_off, 8 * i.n_block)
                    for i in instances if i.ratio > 1 and i.n_block and not i.pending)
    return publishers, holders


def _conversion(con):
    """A connection's declared unit conversion ``(scale, offset)``."""
    return (float(getattr(con, "scale", 1.0)), float(getattr(con, "offset", 0.0)))


def _native_plan(instances):
    """The components as :class:`~cosim.native.NativeComp` records for ``cosim_step``, the
    arrays they point into (which must live as long as the records) and per component its
    :class:`~cosim.native.Fmi3Step` (None for an FMI 2.0 one)."""
    comps = (_native.NativeComp * len(instances))()
    keep = []
    fmi3_steps = [None] * len(instances)
    addr = ctypes.addressof
    for k, (rec, i) in enumerate(zip(comps, instances)):
        rec.c = i.c.value
        if getattr(i.comp, "fmi", "2.0") == "3.0":  # fmi3DoStep's out-arguments in its own record
            fmi3_steps[k] = _native.Fmi3Step()
            rec.fmi3 = addr(fmi3_steps[k])
            rec.do_step, rec.get_real, rec.set_real = _native.fmi3_functions(i.fmu.dll)
        else:
            rec.do_step = _native.function_address(i.do_step)
            rec.get_real = _native.function_address(i.get_real)
            rec.set_real = _native.function_address(i.set_real)
        rec.n_in, rec.n_out, rec.h, rec.ratio = i.n_in, i.n_out, i.h, i.ratio
        if i.n_in:
            rec.in_vrs, rec.in_vals = addr(i.in_vrs), addr(i.in_vals)
        copies = [(k, s, 1.0, 0.0) for k, s in i.in_copies] + list(i.in_scaled)
        if copies:
            n = len(copies)
            src = (ctypes.c_size_t * n)(*[s for _, s, _, _ in copies])
            dst = (ctypes.c_size_t * n)(*[k for k, _, _, _ in copies])
            keep += [src, dst]
            rec.copy_src, rec.copy_dst, rec.n_copies = addr(src), addr(dst), n
            if i.in_scaled:
                scale = (ctypes.c_double * n)(*[a for _, _, a, _ in copies])
                offset = (ctypes.c_double * n)(*[b for _, _, _, b in copies])
                keep += [scale, offset]
                rec.copy_scale, rec.copy_offset = addr(scale), addr(offset)
        if i.n_out:
            rec.out_vrs, rec.out_vals = addr(i.out_vrs), addr(i.out_vals)
    return comps, keep, fmi3_steps


class _Terminated(Exception):
    """An FMU ended the simulation itself (``fmi2Discard`` and ``fmi2Terminated`` true)."""


def _step_failed(inst, status, t, j, logger):
    """``fmi2DoStep`` returned ``status`` > Warning: raise :class:`_Terminated` for a
    Discard with ``fmi2Terminated`` (a normal end; PythonFMU's FMI 2.0 ``fmi2Terminated``
    is not believed, see :func:`_fmu_facts`) or an FMI 3.0 step with ``terminateSimulation``
    (``inst.terminated``, any FMU), else the :class:`RunFault`."""
    fmi3_end = getattr(inst, "terminated", False)
    if status == 2 and (fmi3_end or not _fmu_facts(inst.comp)["pythonfmu"] and _terminated(inst)) \
            and not logger.ended_with_error(inst.name):
        last = _last_successful_time(inst)
        when = f" at t = {last:.6g} s" if last is not None else ""
        how = "fmi3DoStep returned terminateSimulation" if fmi3_end else \
            "fmi2DoStep returned Discard with fmi2Terminated"
        raise _Terminated(f"{inst.name} ended the simulation{when} ({how}) in the step from t = {t:.6g} s")
    detail = _fault_detail(inst, "fmi2DoStep", status, logger)
    if status == 5:
        detail += " (an asynchronous step, which this master does not support)"
    raise RunFault(inst.name, None, t, j, detail)


def _terminated(inst):
    """``fmi2GetBooleanStatus(fmi2Terminated)`` of the instance (False if it cannot say);
    an FMI 3.0 instance's ``terminateSimulation`` (:mod:`cosim.fmi3`)."""
    if getattr(inst, "terminated", False):
        return True
    value = ctypes.c_int(0)
    try:
        fn = inst.fmu.dll.fmi2GetBooleanStatus
        fn.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(ctypes.c_int)]
        fn.restype = ctypes.c_int
        return fn(inst.fmu.component, 3, ctypes.byref(value)) == 0 and bool(value.value)  # 3: fmi2Terminated
    except (AttributeError, OSError):
        return False


def _last_successful_time(inst):
    """``fmi2GetRealStatus(fmi2LastSuccessfulTime)``, or None."""
    value = ctypes.c_double(0.0)
    try:
        fn = inst.fmu.dll.fmi2GetRealStatus
        fn.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(ctypes.c_double)]
        fn.restype = ctypes.c_int
        return value.value if fn(inst.fmu.component, 2, ctypes.byref(value)) == 0 else None  # 2: LastSuccessfulTime
    except (AttributeError, OSError):
        return None


def _native_fault(code, status, instances, t, j, logger, fmi3_steps=()):
    """Raise the RunFault (or :class:`_Terminated`) for a nonzero ``cosim_step`` code, as
    the Python loop would; ``fmi3_steps`` from :func:`_native_plan`."""
    inst = instances[code // 4 - 1]
    kind = code % 4
    if kind == 0:
        _check_finite(inst, t + inst.h, j)
    if kind == 2:
        out = fmi3_steps[code // 4 - 1] if fmi3_steps else None
        if out is not None and out.ended:  # terminateSimulation, as cosim.fmi3's do_step reports it
            inst.terminated = True
        _step_failed(inst, status, t, j, logger)
    call = {1: "fmi2SetReal", 2: "fmi2DoStep", 3: "fmi2GetReal"}.get(kind, "cosim_step")
    raise RunFault(inst.name, None, t + inst.h if kind == 3 else t, j, _fault_detail(inst, call, status, logger))


def _check_finite(inst, t, j):
    """Raise the RunFault naming the first non-finite output of ``inst``."""
    for name, v in zip(inst.out_names, inst.out_vals):
        if v - v != 0.0:
            raise RunFault(inst.name, name, t, j, f"non-finite value {v!r}")


def _typed_status(inst, result, t, j, logger):
    """Raise the RunFault for a failed typed get/set (``result`` from :class:`_TypedExchange`)."""
    if result:
        status, call = result
        raise RunFault(inst.name, None, t, j, _fault_detail(inst, call, status, logger))


def _get_outputs(inst, t, j, logger):
    if inst.typed is not None and inst.typed.reads:
        _typed_status(inst, inst.typed.read(), t, j, logger)
    vals = inst.out_vals
    st = inst.get_real(inst.c, inst.out_vrs, inst.n_out_arg, vals)
    if st > 1:
        raise RunFault(inst.name, None, t, j, _fault_detail(inst, "fmi2GetReal", st, logger))
    s = sum(inst.out_view)
    if s - s != 0.0:
        _check_finite(inst, t, j)
