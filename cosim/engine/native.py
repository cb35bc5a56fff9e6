"""The master's per-step exchange in C: one ctypes call per base step.

Each base step the master makes, per component, an ``fmi2SetReal``, an ``fmi2DoStep`` and
an ``fmi2GetReal``; from Python every one is a ctypes call (about 0.25 us each, even
without argument conversion) plus the loop glue between them. ``native_step.c`` (next to
this module) does the same sequence for all components in one call, with exactly the
semantics of the Python loop in :mod:`cosim.engine.steppers` (Gauss–Seidel or Jacobi, multi-rate,
status and finite checks), and the Python loop keeps the events, the recording, the stop
request and the fault reports.

An FMI 3.0 component (:mod:`cosim.engine.fmi3`) is stepped in the same call, FMI 2.0 and FMI 3.0
components mixed, when it exchanges scalar Float64 variables only
(:func:`scalar_float64_exchange`): its ``fmi3SetFloat64``, ``fmi3DoStep`` and
``fmi3GetFloat64`` are called with ``nValues`` equal to the number of value references,
and ``fmi3DoStep``'s out-arguments land in its :class:`Fmi3Step`. A step that returns
``terminateSimulation`` true with a status of at most Warning comes back, after its
outputs were read, as the step's code with the status ``cosim.engine.faults.ENDED`` and
``Fmi3Step.ended`` set, which the master reads as the FMU ending the run with that step's
outputs as its last row (as its Python loop reads :mod:`cosim.engine.fmi3`'s ``do_step``). An FMI 3.0 component with a connected or recorded Float64 array element, or any
Int32, Enumeration, Boolean or String exchange, sends the run to the Python loop.

The C file is compiled on first use with the system C compiler (``cc``, or ``$CC``) into
a per-user cache (``$XDG_CACHE_HOME/adrc-cosim`` when that is an absolute path, else
``~/.cache/adrc-cosim``: the rule of :func:`cosim.locations.xdg_dir`), keyed by
the source's hash, and written atomically, so parallel workers may race safely. Without a
compiler, or with ``COSIM_NATIVE=0`` in the environment, the master uses its Python loop:
the results are bit-identical either way (tested).
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

from ..locations import LocationError, xdg_dir

_SOURCE = Path(__file__).with_name("native_step.c")
_LIB = None  # the loaded library, False once it proved unavailable


class NativeComp(ctypes.Structure):
    """One component as ``cosim_step`` sees it (``cosim_comp`` in native_step.c); ``fmi3``
    is NULL for an FMI 2.0 component, else the address of its :class:`Fmi3Step`."""

    _fields_ = [("c", ctypes.c_void_p), ("do_step", ctypes.c_void_p), ("get_real", ctypes.c_void_p),
                ("set_real", ctypes.c_void_p), ("in_vrs", ctypes.c_void_p), ("n_in", ctypes.c_size_t),
                ("in_vals", ctypes.c_void_p), ("copy_src", ctypes.c_void_p), ("copy_dst", ctypes.c_void_p),
                ("n_copies", ctypes.c_size_t), ("out_vrs", ctypes.c_void_p), ("n_out", ctypes.c_size_t),
                ("out_vals", ctypes.c_void_p), ("h", ctypes.c_double), ("ratio", ctypes.c_long),
                ("copy_scale", ctypes.c_void_p), ("copy_offset", ctypes.c_void_p), ("fmi3", ctypes.c_void_p)]


class Fmi3Step(ctypes.Structure):
    """``fmi3DoStep``'s out-arguments for one FMI 3.0 component (``cosim_fmi3_step``), and
    ``ended``: set when a step returned ``terminateSimulation`` true with a status of at
    most Warning (``cosim_step`` then reports it as the step's code with the status
    ``ENDED``, its outputs read)."""

    _fields_ = [("event_handling_needed", ctypes.c_bool), ("terminate_simulation", ctypes.c_bool),
                ("early_return", ctypes.c_bool), ("last_successful_time", ctypes.c_double),
                ("ended", ctypes.c_int)]


#: the FMI 3.0 functions ``cosim_step`` calls, in the order of :class:`NativeComp`'s fields
FMI3_CALLS = ("fmi3DoStep", "fmi3GetFloat64", "fmi3SetFloat64")


def scalar_float64_exchange(inst):
    """Whether the compiled helper may step the FMI 3.0 instance ``inst`` (a
    :class:`cosim.engine.fmi3.Fmi3Component`, after the master wired it).

    True when everything it exchanges each step is a scalar Float64 variable: then one
    ``fmi3SetFloat64`` on its connected inputs and one ``fmi3GetFloat64`` on the outputs
    anybody reads, on their value references as wired (``in_names``, ``out_names``), are its
    whole exchange. False when it has an Int32, Enumeration, Boolean or String exchange
    (``typed``) or a connected or recorded element of a Float64 array (``element``: the
    instance moves whole arrays, in Python); such a run steps in the Python loop.
    """
    variables = inst.comp.variables
    return inst.typed is None and all(variables[n].type == "Real" and not variables[n].element
                                      for n in (*inst.in_names, *inst.out_names))


def fmi3_functions(dll):
    """The C addresses of :data:`FMI3_CALLS` in a loaded FMI 3.0 library (ctypes ``CDLL``)."""
    return tuple(function_address(getattr(dll, name)) for name in FMI3_CALLS)


def cache_dir():
    """``<user cache>/adrc-cosim``, by the rule of :func:`cosim.locations.xdg_dir`.

    A relative ``$XDG_CACHE_HOME`` is ignored (it would put the helper under the working
    directory). Raises :class:`~cosim.locations.LocationError` when the home folder is
    needed and not absolute; :func:`step_function` then uses the Python loop.
    """
    return xdg_dir("XDG_CACHE_HOME", ".cache") / "adrc-cosim"


def library_path():
    """Where the compiled helper for this source, platform and Python is cached."""
    digest = hashlib.sha256(_SOURCE.read_bytes()).hexdigest()[:16]
    plat = sysconfig.get_platform().replace("-", "_").replace(".", "_")
    return cache_dir() / f"native_step-{digest}-{plat}-{sys.implementation.cache_tag}.so"


def _compile(target):
    from ..toolchain import c_compiler

    cc = c_compiler()
    if not cc:
        return False
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=target.stem + ".", suffix=".so", dir=target.parent)
    os.close(fd)
    try:
        # no -ffast-math: the finite checks must see NaN and infinity
        done = subprocess.run([*cc, "-O2", "-shared", "-fPIC", "-o", tmp, str(_SOURCE)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=120)
        if done.returncode != 0:
            return False
        os.replace(tmp, target)
        return True
    except (OSError, subprocess.SubprocessError):
        return False
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def step_function():
    """``cosim_step`` of the compiled helper, or None when it is unavailable or disabled.

    Signature: ``cosim_step(comps, n, t, j, jacobi, buf, status) -> code`` (see
    native_step.c); pass ctypes objects of exactly those C types (``NativeComp`` array,
    ``c_size_t``, ``c_double``, ``c_long``, ``c_int``, the buffer, ``byref(c_int)``).
    Called through ``ctypes.PyDLL``: the GIL stays held, as pythonfmu FMUs need it anyway.
    """
    global _LIB
    if os.environ.get("COSIM_NATIVE", "1") == "0":
        return None
    if _LIB is None:
        _LIB = False
        try:
            target = library_path()
            lib = None
            if target.exists():
                try:
                    lib = ctypes.PyDLL(str(target))
                except OSError:  # a damaged cache entry: build it again
                    lib = None
            if lib is None and _compile(target):
                lib = ctypes.PyDLL(str(target))
            if lib is not None:
                fn = lib.cosim_step
                fn.restype = ctypes.c_long  # no argtypes: the master passes ready ctypes objects
                _LIB = fn
        except (OSError, AttributeError, LocationError):  # no usable cache folder: Python loop
            _LIB = False
    return _LIB or None


def function_address(fn):
    """The C address of a ctypes function object."""
    return ctypes.cast(fn, ctypes.c_void_p).value
