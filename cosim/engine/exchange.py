"""The per-step value exchange shared by both FMI editions: the exchange buffer's views, the
run's :class:`StringTable` and the base of the typed (non-Real) exchange.

Every value a run moves lives in one buffer of doubles: a Real as itself, a Float32, an
integer of at most 32 bits and a Boolean exactly (0/1), a 64-bit integer as its own 64 bits
in the double's place (:func:`integer_bits`: a double holds integers exactly up to 2^53
only; never computed with, only copied), a String or a Binary as its index in the run's
:class:`StringTable`. So recording, holding and both couplings move every type alike, and
:mod:`cosim.outputs.results` decodes each column by its type.
"""
from __future__ import annotations

import ctypes


def doubles(arr):
    """A flat memoryview of doubles on a ctypes array: iterating and indexing it is several
    times faster than the ctypes array itself (``sum`` of 15 values: 0.27 against 1.7 us)."""
    return memoryview(arr).cast("B").cast("d")


def integer_bits(view, signed):
    """A view of the same memory as the doubles ``view`` whose items are 64-bit integers
    (``signed``: Int64, else UInt64): an item set through it holds the integer's bits."""
    return view.cast("B").cast("q" if signed else "Q")


def gil_holding_library(dll):
    """The FMU's loaded library as a ``ctypes.PyDLL`` (its calls keep the GIL).

    fmpy loads the library as a ``ctypes.CDLL``, whose calls release the GIL, and a
    pythonfmu FMU then takes it back at once (``PyGILState_Ensure``) and gives it up on
    return, two hand-overs per call. For a compiled FMU keeping the GIL only means other
    Python threads wait during the call (the master is single-threaded). Measured: 1.34 ->
    0.95 us per fmi2GetReal call; the paper-B run (4 FMUs) 69.4 -> 65.6 us per base step.
    """
    return ctypes.PyDLL(getattr(dll, "_name", "fmu"), handle=dll._handle)


def bound_function(lib, name):
    """``lib.name`` returning a C int, without ``argtypes``: the master passes only ctypes
    objects it made for exactly these parameters, so no per-call conversion is needed."""
    fn = getattr(lib, name)
    fn.restype = ctypes.c_int
    return fn


class StringTable:
    """The String (and FMI 3.0 Binary) values of one run, each kept once: the exchange
    buffer carries such a value as its index here (a double), so recording, holding and
    both couplings move it as they move any value, and the run's rows are decoded only when
    written (a text as itself, ``bytes`` as hex).

    ``values[k]`` is the text (or bytes) of index ``k``; :meth:`index` adds one seen for
    the first time. A run's table only grows (a few distinct values in any sensible run).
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


class TypedExchange:
    """The per-step exchange of one component's non-Real variables through the exchange
    buffer (an edition's adapter says which FMI functions: :meth:`outputs` and
    :meth:`inputs` fill :attr:`reads` and :attr:`writes`).

    One get per type after each step, one set per type before it, each
    ``fn(c, vrs, n, vals)``, and per call how its values enter the buffer (``kind``):
    ``integer`` (a C integer, a Float32 or a Boolean set from ``int``), ``float`` (a
    Float32, set as it is), ``boolean`` (0/1), ``bits`` (a 64-bit integer,
    :func:`integer_bits`), ``string`` or ``binary`` (an index in the run's
    :class:`StringTable`; a Binary call's ``vals`` is a list of ``bytes``). A String an
    FMU returns is its memory only until its next call: it is copied (``bytes``) and
    decoded in the same statement. Runs with such variables step in the Python loop (the
    compiled helper moves Reals only).
    """

    def __init__(self, inst, strings):
        self.inst = inst
        self.strings = strings
        self.lib = gil_holding_library(inst.dll)
        self.reads, self.writes = [], []

    def bound(self, name, items, ctype):
        """``(fn, vrs, n, vals)`` of the call ``name`` on ``(value reference, position)`` items."""
        fn = bound_function(self.lib, name)
        n = len(items)
        return fn, (ctypes.c_uint * n)(*[vr for vr, _ in items]), ctypes.c_size_t(n), (ctype * n)()

    def outputs(self, pairs, view):  # pragma: no cover - each edition's adapter defines it
        """Read ``(variable, position in view)`` pairs into ``view`` after each step."""
        raise NotImplementedError

    def inputs(self, pairs, buf_view):  # pragma: no cover - each edition's adapter defines it
        """Set ``(variable, buffer slot)`` pairs from the exchange buffer before each step."""
        raise NotImplementedError

    def read(self):
        """After a step (and after initialisation): 0, or ``(status, call)`` of a failed read."""
        c, view = self.inst.c, self.out_view
        for fn, vrs, n, vals, positions, name, kind in self.reads:
            st = fn(c, vrs, n, vals)
            if st > 1:
                return st, name
            if kind == "integer" or kind == "float" or kind == "bits":
                dest = view if kind != "bits" else integer_bits(view, "UInt64" not in name)
                for k, p in enumerate(positions):
                    dest[p] = vals[k]
            elif kind == "boolean":
                for k, p in enumerate(positions):
                    view[p] = 1.0 if vals[k] else 0.0
            elif kind == "binary":  # vals[k]: bytes copied by the call's wrapper
                index = self.strings.index
                for k, p in enumerate(positions):
                    view[p] = index(vals[k])
            else:  # vals[k] copies the FMU's bytes (a NULL pointer reads as "")
                index = self.strings.index
                for k, p in enumerate(positions):
                    view[p] = index((vals[k] or b"").decode("utf-8", "replace"))
        return 0

    def write(self):
        """Before a step: 0, or ``(status, call)`` of a failed set."""
        c, view = self.inst.c, self.buf_view
        for fn, vrs, n, vals, slots, name, kind in self.writes:
            if kind == "string":
                text = self.strings.text
                for k, s in enumerate(slots):
                    vals[k] = text(view[s]).encode("utf-8")
            elif kind == "binary":
                text = self.strings.text
                for k, s in enumerate(slots):
                    vals[k] = text(view[s])
            elif kind == "float" or kind == "bits":
                source = view if kind != "bits" else integer_bits(view, "UInt64" not in name)
                for k, s in enumerate(slots):
                    vals[k] = source[s]
            else:
                for k, s in enumerate(slots):
                    vals[k] = int(view[s])
            st = fn(c, vrs, n, vals)
            if st > 1:
                return st, name
        return 0
