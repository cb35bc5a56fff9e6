"""The one place where an FMI status (or a non-finite value) becomes a fault.

A status worse than Warning stops the run with a :class:`~cosim.errors.RunFault` naming
component, variable, time, step and the FMU's last error message; Discard from a step that
the FMU says ended the simulation (FMI 2.0: ``fmi2Terminated``, not believed from a
PythonFMU FMU, which says so after every failed step; FMI 3.0: ``terminateSimulation``)
is a normal end, :class:`SimulationEnded`. An FMI 3.0 step that returns
``terminateSimulation`` with a status of at most Warning comes back as :data:`ENDED`
(no FMI status): its outputs at ``lastSuccessfulTime`` are read and the run keeps them as
its last row (:attr:`SimulationEnded.kept_time`, :func:`cosim.engine.run` reads them). Pending (an asynchronous step) is refused.
"""
from __future__ import annotations

from ..errors import RunFault, SimulationEnded

#: FMI status names by code (the same in both editions)
STATUS_NAMES = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}
_DISCARD, _PENDING = 2, 5
#: not an FMI status: the step ended the simulation and its outputs are kept (FMI 3.0's
#: ``terminateSimulation``; the compiled helper reports it alike, ``native_step.c``)
ENDED = 6


def fault_detail(inst, call, status, logger):
    """``"<FMI function> returned <status>: <the FMU's last error>"``; ``call`` a neutral name
    (``do_step``, ``get_real``, ``set_real``: the adapter names its function) or any text."""
    call = inst.call_names.get(call, call)
    msg = logger.last_error(inst.name)
    detail = f"{call} returned {STATUS_NAMES.get(status, status)}"
    return f"{detail}: {msg}" if msg else detail


def call_failed(inst, call, status, t, j, logger, variable=None):
    """Raise the :class:`RunFault` of ``call`` returning ``status`` at ``t`` (base step ``j``)."""
    raise RunFault(inst.name, variable, t, j, fault_detail(inst, call, status, logger))


def guard(inst, call, fn, t, logger, *, variable=None, step=0):
    """``fn()``, or the :class:`RunFault` of its exception (fmpy raises on a bad status and
    puts it in ``exc.status``; anything else counts as Error)."""
    try:
        res = fn()
    except Exception as exc:
        status = getattr(exc, "status", 3)
        raise RunFault(inst.name, variable, t, step, fault_detail(inst, call, status, logger)) from None
    return res


def load_failed(comp, exc, t, logger):
    """The :class:`RunFault` of ``comp``'s FMU that could not be loaded or instantiated
    (``exc``: what fmpy raised): one line naming the component and the loader's reason,
    the dynamic loader's error for a binary that does not load (``undefined symbol: ...``,
    a missing library), else the FMU's last logged error (``wrong guid``) or fmpy's
    message."""
    loader = exc.__context__ if isinstance(exc.__context__, OSError) else exc if isinstance(exc, OSError) else None
    if loader is not None:
        text = str(loader)
        path, sep, reason = text.partition(".so: ")
        binary = f"binaries/{path.rsplit('/binaries/', 1)[-1]}.so" if sep and "/binaries/" in path else "its binary"
        detail = f"the FMU's binary {binary} does not load: {reason if sep else text}"
    else:
        msg = logger.last_error(comp.name)
        detail = f"the FMU could not be instantiated: {msg or exc}"
    return RunFault(comp.name, None, t, 0, " ".join(detail.split()))


def step_failed(inst, status, t, j, logger):
    """A step returned ``status`` > Warning: raise :class:`SimulationEnded` for a Discard of
    a step that ended the simulation, or for :data:`ENDED` (the run then reads the outputs
    at ``lastSuccessfulTime``: see the module docstring), else the :class:`RunFault`."""
    if status == ENDED:
        last = inst.last_successful_time()
        raise SimulationEnded(f"{inst.name} ended the simulation at t = {last:.6g} s ({inst.end_signal}) in the "
                              f"step from t = {t:.6g} s; its outputs there are the last row", last, inst)
    if status == _DISCARD and inst.ended_simulation() and not logger.ended_with_error(inst.name):
        last = inst.last_successful_time()
        when = f" at t = {last:.6g} s" if last is not None else ""
        raise SimulationEnded(f"{inst.name} ended the simulation{when} ({inst.end_signal}) in the step "
                              f"from t = {t:.6g} s")
    detail = fault_detail(inst, "do_step", status, logger)
    if status == _PENDING:
        detail += " (an asynchronous step, which this master does not support)"
    raise RunFault(inst.name, None, t, j, detail)


def check_finite(inst, t, j):
    """Raise the RunFault naming the first non-finite Real output of ``inst`` (its block's
    first ``n_out``; the others are typed values, a 64-bit integer's bits among them)."""
    for name, v in zip(inst.out_names[:inst.n_out], inst.out_vals):
        if v - v != 0.0:
            raise RunFault(inst.name, name, t, j, f"non-finite value {v!r}")


def typed_status(inst, result, t, j, logger):
    """Raise the RunFault for a failed typed get/set (``result``: 0 or ``(status, call)``)."""
    if result:
        status, call = result
        call_failed(inst, call, status, t, j, logger)


def native_fault(code, status, instances, t, j, logger, fmi3_steps=()):
    """Raise the RunFault (or :class:`SimulationEnded`) for a nonzero ``cosim_step`` code
    (``4 * (component + 1) + kind``), as the Python loop would; ``fmi3_steps``: per component
    its :class:`~cosim.engine.native.Fmi3Step` or None."""
    inst = instances[code // 4 - 1]
    kind = code % 4
    if kind == 0:
        check_finite(inst, t + inst.h, j)
    if kind == 2:
        out = fmi3_steps[code // 4 - 1] if fmi3_steps else None
        if out is not None and out.ended:  # terminateSimulation, as the FMI 3.0 do_step reports it
            inst.terminated = True
            inst.ended_at = out.last_successful_time
        step_failed(inst, status, t, j, logger)
    call = {1: "set_real", 2: "do_step", 3: "get_real"}.get(kind, "cosim_step")
    raise RunFault(inst.name, None, t + inst.h if kind == 3 else t, j, fault_detail(inst, call, status, logger))
