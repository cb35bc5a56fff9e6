"""The exception guard that the build appends to each FMU's bundled copy of pythonfmu.

pythonfmu 0.7.0 turns a Python exception in any FMI callback into ``fmi2Fatal`` and, on the
way, corrupts the embedded interpreter: the host process crashes later (seen as a
segmentation fault in the garbage collector, e.g. after an ``fmi2SetReal`` with an unknown
value reference). A tool that control engineers put inside their own simulators must never
crash, so no exception may reach pythonfmu's C++ layer.

The build appends the guard to the slave script inside the FMU and applies it to the slave
class there, so it works whichever copy of pythonfmu the host process has imported (a host
that imported pythonfmu itself, e.g. to build FMUs, does not use the FMU's bundled copy).
It wraps every callback of the class:

* an exception is logged through the FMI logger with status ``fmi2Error`` and remembered;
* ``do_step`` then returns False (``fmi2Discard``) with that message, at this call and at
  every later one, so the host learns of the fault at its next step;
* a getter returns NaN values of the right count (the master's NaN check names them);
* ``do_step`` with a zero, negative or non-finite step size is refused the same way;
* a setter is refused (an error, as above) for an unknown value reference, a variable
  that is not an input or parameter, a fixed parameter after initialisation, or a
  non-finite Real value.

It also gives every slave the fast path of the per-step exchange: pythonfmu's generic
``get_real``/``set_real`` look up and type-check every variable and call one lambda per
value on every call. Here each set of value references a host exchanges is compiled once
per instance into one function that reads or writes the values directly: a variable with
pythonfmu's default accessors as the slave's attribute, a vector element that declares
``var.cosim_item = (container, index)`` (our slaves' ``_vector`` helpers) as
``container[index]``, anything else through its own getter or setter. A call with a value
reference that is unknown, not Real or not settable, or with a non-finite value, takes the
checked generic path, which refuses the whole call with a message.

With pythonfmu's stock binary (the build's fallback without a C compiler), which cannot
return ``fmi2Error`` from a setter without raising, a bad ``fmi2SetReal`` itself returns OK
and the error surfaces at the next ``fmi2DoStep``.

With adrc-cosim's export layer (:mod:`cosim.fmubuild.export_layer`, the build's default) nothing is
deferred: the layer calls ``_cosim_layer_bindings(slave)`` once per instance, which marks
the instance so that ``_cosim_fail`` re-raises (the layer returns ``fmi2Error`` on the
call itself, with the exception's text), binds ``do_step`` unwrapped (the layer checks
the FMI state and the step itself), and gives the layer the access plan of each set of
value references (``_cosim_layer_access``: attribute, vector item or accessor per
variable), by which it reads and writes the values in C. The checks, the deferral and the
compiled functions above remain for the stock binary.
"""
from __future__ import annotations

from pathlib import Path

#: the guard's code, appended to each FMU's slave script: :mod:`cosim.fmubuild.guard_code`
#: without its two comment lines
GUARD_SOURCE = "".join((Path(__file__).with_name("guard_code.py").read_text().splitlines(keepends=True))[2:])


def guard_source(class_name):
    """The text appended to a slave script: the guard and its application to the class."""
    return GUARD_SOURCE + f"\n\n_cosim_guard_class({class_name})\n"
