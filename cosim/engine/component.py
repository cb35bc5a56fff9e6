"""The edition-neutral component: what the master asks of one FMU instance, whatever its
FMI edition (as libcosim's ``slave``; :mod:`cosim.engine.fmi2` and
:mod:`cosim.engine.fmi3` are the sibling adapters).

Lifecycle: an adapter instantiates in its constructor (:func:`cosim.engine.pool.instantiate`
picks the adapter from the component's edition), then :meth:`Component.bind` attaches a scenario
component (also to a pooled instance), :meth:`~Component.setup_experiment`,
:meth:`~Component.enter_initialisation`, :meth:`~Component.set_value` /
:meth:`~Component.get_value`, :meth:`~Component.exit_initialisation`, the steps, then
:meth:`~Component.terminate` and :meth:`~Component.reset` (back to the pool) or
:meth:`~Component.free`. FMU state: :meth:`~Component.get_state`,
:meth:`~Component.set_state`, :meth:`~Component.free_state`.

The per-step exchange is bound once at wiring (:meth:`Component.set_outputs`,
:meth:`Component.set_inputs`): three C functions with FMI 2.0's argument lists,
``do_step(c, t, h, flag)``, ``get_real(c, vrs, n, values)`` and
``set_real(c, vrs, n, values)`` (each adapter makes its own edition's calls behind them),
the Real values in one exchange buffer of doubles that ``get_real`` writes in place and
that inputs are set from (without a copy when they are one contiguous run). Faults name
the adapter's own FMI functions (:attr:`Component.call_names`).
"""
from __future__ import annotations

import ctypes

from .exchange import doubles


class Component:
    """One instantiated component and its preallocated exchange buffers (an FMI edition's
    adapter subclasses it; the master never tests the edition)."""

    #: the FMI edition of the adapter
    edition = None
    #: the compiled step helper may step it
    native_step = True
    #: the FMI function a fault names, by the neutral name (``do_step``, ``get_real``, ...)
    call_names = {}
    #: how the FMU says a step ended the simulation (in the run's ``ended_by``)
    end_signal = None

    # -- lifecycle: each adapter -------------------------------------------------------
    def exchange_functions(self):  # pragma: no cover - each adapter defines it
        """``(do_step, get_real, set_real)`` for the per-step exchange."""
        raise NotImplementedError

    def native_functions(self, function_address):  # pragma: no cover
        """The C addresses of ``(do_step, get_real, set_real)`` for the compiled helper."""
        raise NotImplementedError

    def typed_exchange(self, strings):  # pragma: no cover
        """The adapter's :class:`~cosim.engine.exchange.TypedExchange` for this instance."""
        raise NotImplementedError

    def setup_experiment(self, start, stop):  # pragma: no cover
        """The experiment's start and stop time (before Initialisation Mode)."""
        raise NotImplementedError

    def enter_initialisation(self):  # pragma: no cover
        raise NotImplementedError

    def exit_initialisation(self):  # pragma: no cover
        raise NotImplementedError

    def get_value(self, var):  # pragma: no cover
        """Read one variable of any type (initialisation)."""
        raise NotImplementedError

    def set_value(self, var, value):  # pragma: no cover
        """Set a parameter or input of any type (initialisation and events)."""
        raise NotImplementedError

    def terminate(self):  # pragma: no cover
        """Terminate the simulation; the FMI status."""
        raise NotImplementedError

    def reset(self):  # pragma: no cover
        """Reset to the instantiated state (for reuse); the FMI status."""
        raise NotImplementedError

    def free(self):  # pragma: no cover
        """Free the instance (never unload the library: :class:`~cosim.engine.pool.FmuFolders`)."""
        raise NotImplementedError

    def get_state(self):  # pragma: no cover
        """A handle of the FMU state (the FMU must advertise the capability)."""
        raise NotImplementedError

    def set_state(self, state):  # pragma: no cover
        raise NotImplementedError

    def free_state(self, state):  # pragma: no cover
        raise NotImplementedError

    def native_step_record(self):
        """The record the compiled helper writes a step's out-arguments into (FMI 3.0's
        :class:`~cosim.engine.native.Fmi3Step`), or None."""
        return None

    def ended_simulation(self):
        """True when the FMU said its last step ended the simulation (FMI 2.0:
        ``fmi2Terminated``, FMI 3.0: ``terminateSimulation``)."""
        return False

    def last_successful_time(self):
        """The end of the FMU's last successful step, or None when it cannot say."""
        return None

    # -- wiring: the same for every edition ---------------------------------------------
    def bind(self, comp):
        """Attach the component's settings (for a new or a reused instance)."""
        self.comp = comp
        self.name = comp.name
        self.ratio = comp.ratio
        self.h = comp.step
        self.c = ctypes.c_void_p(self.handle)
        self.h_arg = ctypes.c_double(self.h)
        self.do_step, self.get_real, self.set_real = self.exchange_functions()
        self.out_names = []
        self.in_names = []
        self.n_in = self.n_out = 0
        self.in_copies = self.in_scaled = ()
        self.typed = None  # the Integer/Enumeration/Boolean/String exchange, if any
        self.strings = None  # the run's StringTable (set by the wiring)

    def set_outputs(self, names, buf, offset, *, pending=False):
        """Read ``names`` with one ``get_real`` into ``buf[offset:offset + len(names)]``, or,
        with ``pending``, into a private array that :meth:`publish` copies into the buffer
        when the component's step has ended (Jacobi, multi-rate)."""
        self.out_names = list(names)
        variables = self.comp.variables
        n_real = sum(variables[v].type == "Real" for v in names)
        if not all(variables[v].type == "Real" for v in names[:n_real]):
            raise ValueError(f"{self.name}: the Real outputs must come first in its block")
        n = len(names)  # the block: the Real outputs, then the Integer/Enumeration/Boolean ones
        self.n_out = n_real
        self.n_block = n
        self.out_off = offset
        self.n_out_arg = ctypes.c_size_t(n_real)
        self.out_vrs = (ctypes.c_uint * n_real)(*[variables[v].value_reference for v in names[:n_real]])
        self.block_addr = ctypes.addressof(buf) + offset * 8  # this component's block of the buffer
        self.out_vals = (ctypes.c_double * n)() if pending else (ctypes.c_double * n).from_buffer(buf, offset * 8)
        self.out_view = doubles(self.out_vals)
        self.pending = pending
        self.held = (ctypes.c_double * n)()  # outputs at the last communication point (recording)
        typed_out = [(variables[v], k) for k, v in enumerate(names) if k >= n_real]
        if typed_out:
            self._typed_exchange().outputs(typed_out, self.out_view)

    def _typed_exchange(self):
        if self.typed is None:
            self.typed = self.typed_exchange(self.strings)
        return self.typed

    def publish(self):
        """Pending outputs into the exchange buffer (the step that made them has ended)."""
        ctypes.memmove(self.block_addr, ctypes.addressof(self.out_vals), 8 * self.n_block)

    def hold(self):
        """Keep the outputs at this communication point for the rows recorded mid-step."""
        ctypes.memmove(ctypes.addressof(self.held), self.block_addr, 8 * self.n_block)

    def set_inputs(self, names, slots, buf, conversions=None):
        """Set ``names`` with one ``set_real`` from ``buf[slots]``: straight from the buffer
        when the slots are one contiguous run (no copy), else through a private array.
        Integer, Enumeration, Boolean and String inputs are set by the typed exchange.

        ``conversions`` (one ``(scale, offset)`` per input, or ``None``): a connection's
        declared unit conversion, ``input = scale * output + offset``.
        """
        variables = self.comp.variables
        typed = [(variables[v], s) for v, s in zip(names, slots) if variables[v].type != "Real"]
        if typed:
            self._typed_exchange().inputs(typed, doubles(buf))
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
        self.in_view = doubles(self.in_vals)

