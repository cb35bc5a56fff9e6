"""One base step of a run: the due components' set, step and get.

Three steppers with one verb, ``step(j, t)``: :class:`NativeStepper` (the compiled helper
of :mod:`cosim.engine.native`, every due component in one C call), :class:`GaussSeidel` and
:class:`Jacobi` (the Python loop); :class:`Paced` wraps any of them for real-time runs. The
compiled helper and the Python loop give the same bits.

* **Gauss–Seidel**: the due components one after the other in the scenario's order, each
  first receiving the **latest** outputs of its sources.
* **Jacobi**: every due component receives its sources' outputs **published** at ``t_j``,
  then all step.

Per component and step: one ``set_real`` (connected inputs), one ``do_step`` and one
``get_real`` (the outputs anybody reads), bound once (:class:`PlanEntry`).
"""
from __future__ import annotations

import ctypes
import functools
from typing import NamedTuple

from . import native
from ..errors import RunFault
from .realtime import RealTimeOverrun, SlackWriter
from .exchange import doubles
from .faults import call_failed, check_finite, native_fault, step_failed, typed_status

_TRUE = ctypes.c_int(1)  # noSetFMUStatePriorToCurrentCommunicationPoint


class PlanEntry(NamedTuple):
    """Everything one step of one component in the Python loop needs, bound once (it
    unpacks as fast as a tuple)."""

    ratio: int
    inst: object
    c: object  # the instance handle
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
    typed: object  # the TypedExchange, or None


def python_plan(instances):
    """Per component, a :class:`PlanEntry`."""
    return [PlanEntry(i.ratio, i, i.c, i.set_real, i.in_vrs if i.n_in else None, i.n_in,
                      i.n_in_arg if i.n_in else None, i.in_vals if i.n_in else None, i.in_view, i.in_copies,
                      i.do_step, i.h, i.h_arg, i.get_real, i.out_vrs if i.n_out else None, i.n_out,
                      i.n_out_arg if i.n_out else None, i.out_vals if i.n_out else None, i.out_view,
                      i.in_scaled, i.typed)
            for i in instances]


def native_plan(instances):
    """The components as :class:`~cosim.engine.native.NativeComp` records for ``cosim_step``, the
    arrays they point into (which must live as long as the records) and per component its
    :class:`~cosim.engine.native.Fmi3Step` (None for an FMI 2.0 one)."""
    comps = (native.NativeComp * len(instances))()
    keep = []
    fmi3_steps = [None] * len(instances)
    addr = ctypes.addressof
    for k, (rec, i) in enumerate(zip(comps, instances)):
        rec.c = i.c.value
        fmi3_steps[k] = i.native_step_record()
        if fmi3_steps[k] is not None:  # fmi3DoStep's out-arguments in its own record
            rec.fmi3 = addr(fmi3_steps[k])
        rec.do_step, rec.get_real, rec.set_real = i.native_functions(native.function_address)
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


class NativeStepper:
    """One base step by the compiled helper (:mod:`cosim.engine.native`): every due component's
    set, step and get in one C call."""

    def __init__(self, step_function, instances, jacobi, buf, t_arg, logger):
        self.comps, self._keep, self.fmi3_steps = native_plan(instances)
        self.j_arg = ctypes.c_long(0)
        self.status = ctypes.c_int(0)
        self._args = (self.comps, ctypes.c_size_t(len(instances)), t_arg, self.j_arg, ctypes.c_int(jacobi), buf,
                      ctypes.byref(self.status))
        self._native = step_function
        self.instances, self.logger = instances, logger

    def step(self, j, t):
        self.j_arg.value = j
        code = self._native(*self._args)
        if code:
            native_fault(code, self.status.value, self.instances, t, j, self.logger, self.fmi3_steps)


class GaussSeidel:
    """One base step in Python: the due components one after the other, each set from the
    latest outputs of its sources, stepped, read (:func:`advance`)."""

    def __init__(self, instances, buf, t_arg, logger):
        self.plan = python_plan(instances)
        self.view = doubles(buf)
        self.t_arg, self.logger = t_arg, logger
        # ``step(j, t)``: one C-level partial, no method layer on the per-step path
        self.step = functools.partial(advance, self.plan, self.view, t_arg, logger, True)


def advance(steps, view, t_arg, logger, set_inputs, j, t):
    """Step the components of ``steps`` (:class:`PlanEntry`) due at base step ``j``: set
    their inputs from ``view`` (with ``set_inputs``; Jacobi sets them before), step, read."""
    for ratio, inst, c, set_real, in_vrs, n_in, n_in_arg, in_vals, in_view, copies, do_step, h, h_arg, \
            get_real, out_vrs, n_out, n_out_arg, out_vals, out_view, scaled, typed in steps:
        if ratio != 1 and j % ratio:
            continue
        if set_inputs:
            if typed is not None and typed.writes:
                typed_status(inst, typed.write(), t, j, logger)
            if n_in:
                for k, i in copies:
                    in_view[k] = view[i]
                for k, i, a, b in scaled:
                    in_view[k] = a * view[i] + b
                st = set_real(c, in_vrs, n_in_arg, in_vals)
                if st > 1:
                    call_failed(inst, "set_real", st, t, j, logger)
        st = do_step(c, t_arg, h_arg, _TRUE)
        if st > 1:
            step_failed(inst, st, t, j, logger)
        if n_out:
            st = get_real(c, out_vrs, n_out_arg, out_vals)
            if st > 1:
                call_failed(inst, "get_real", st, t + h, j, logger)
            s = sum(out_view)
            if s - s != 0.0:
                check_finite(inst, t + h, j)
        if typed is not None and typed.reads:
            typed_status(inst, typed.read(), t + h, j, logger)


class Jacobi:
    """One base step in Python: every due component set from its sources' outputs
    published at ``t_j``, then all stepped and read (:func:`advance`)."""

    def __init__(self, instances, buf, t_arg, logger):
        self.plan = python_plan(instances)
        self.view = doubles(buf)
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
                typed_status(e.inst, e.typed.write(), t, j, logger)
            if e.n_in:
                st = e.set_real(e.c, e.in_vrs, e.n_in_arg, e.in_vals)
                if st > 1:
                    call_failed(e.inst, "set_real", st, t, j, logger)
        advance(due, view, self.t_arg, logger, False, j, t)


class Paced:
    """A stepper whose every step is released at its wall-clock deadline (real-time runs);
    the other runs never see it. The recorder's blocks are written to ``signals.csv`` in the
    slack before a deadline (:class:`~cosim.engine.realtime.SlackWriter`), not in one go between two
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


def choose_stepper(instances, buf, t_arg, logger, *, jacobi, native_allowed):
    """The stepper of a run, chosen once: the compiled helper when allowed, available and
    every component's exchange is Real only (:attr:`Component.native_step`), else the
    Python loop of the coupling."""
    step_function = native.step_function() if native_allowed and not any(i.typed for i in instances) \
        and all(i.native_step for i in instances) else None
    if step_function:
        return NativeStepper(step_function, instances, jacobi, buf, t_arg, logger)
    return (Jacobi if jacobi else GaussSeidel)(instances, buf, t_arg, logger)
