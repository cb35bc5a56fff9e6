"""Running a scenario: the co-simulation master, fixed base step, multi-rate, Gauss–Seidel or Jacobi.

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
start; a loop of direct feed-through is refused naming it, :func:`~cosim.engine.initialise.initialisation_order`);
then every instance leaves Initialisation Mode.

Status codes: Warning is accepted (the FMU's messages are kept); a Discard of a step that
ended the simulation (FMI 2.0: ``fmi2Terminated`` true; FMI 3.0: ``terminateSimulation``)
ends the run normally at ``t_j`` (``run.json``: ``ended_by``); Discard without it, Error
and Fatal are faults; Pending (an asynchronous step) is refused (:mod:`cosim.engine.faults`).

Components: the master knows one edition-neutral component
(:class:`cosim.engine.component.Component`), with one adapter per FMI edition
(:mod:`cosim.engine.fmi2`, :mod:`cosim.engine.fmi3`).

Types: Integer, Enumeration (an Integer in FMI 2.0) and Boolean values travel through the
exchange buffer as doubles (exact), a String as its index in the run's
:class:`~cosim.engine.exchange.StringTable` (copied out of the FMU's memory at the ``fmi2GetString`` that returns
it); such runs step in the Python loop.

Phases: :func:`run` opens the outputs, instantiates (:class:`~cosim.engine.pool.InstancePool`)
and wires the components (:mod:`cosim.engine.wiring`: the buffer, the
:class:`~cosim.outputs.results.Recorder`, the stepper chosen once), initialises them
(:mod:`cosim.engine.initialise`) and runs :func:`cosim.engine.loop.step_loop`, whose body
is ``events.apply``, ``recorder.sample`` and ``stepper.step``
(:mod:`cosim.engine.steppers`). How it steps (compiled helper or Python loop, reused
instances) is a :class:`~cosim.engine.options.RunOptions`.

Fast path: value references are resolved once into ctypes arrays; per component and
step there is one ``fmi2SetReal`` (connected inputs), one ``fmi2DoStep`` and one
``fmi2GetReal`` (the outputs anybody reads), called directly on the FMU's shared library.
All outputs live in one exchange buffer that ``fmi2GetReal`` writes in place and that
inputs are set from (without a copy when they are one contiguous run); a recorded row is
one ``memmove`` of the buffer into a preallocated numpy block that is flushed to
``signals.csv``. The calls of one base step are made by a small compiled helper
(:mod:`cosim.engine.native`) when a C compiler is available, else by the Python loop; both give
the same bits.

Faults: a status worse than ``fmi2Warning`` or a non-finite output stops the run with a
:class:`~cosim.errors.RunFault` naming component, variable, time and step; the rows
recorded up to then are on disk and ``run.json`` says ``"completed": false``.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from ..outputs import metrics
from ..errors import CosimError, OutputError, RunFault, SimulationEnded, describe_os_error
from ..outputs.outdir import OutputFolder
from ..progress import percent_bar
from .realtime import WallClockPacer
from ..outputs.results import (
    RESULT_FILES,
    Recorder,
    RunResult,
    SignalWriter,
    clean_json,
    structured,
    versions,
    write_json,
)
from .scenario import COUPLINGS, load_scenario
from .exchange import StringTable
from .faults import load_failed
from .initialise import initialisation_order, initialise, read_outputs
from .logger import shared_logger
from .loop import Clock, EventQueue, step_loop
from .options import RunOptions
from .pool import shared_pool
from .sizing import check_size, signals_used
from .steppers import NativeStepper, Paced, choose_stepper
from .stop import stop_control
from .wiring import multirate_plan, wire

#: ``run.json`` of a run that has not ended (stays so if the process is killed or the disk fills)
NOT_ENDED = "the run did not end (the process was killed, or run.json could not be rewritten)"


def run(scenario, *, out_dir=None, coupling=None, progress=False, figures=True, fmu_dir=None,
        keep_signals=True, size_check=True, real_time=None, options=None, pool=None,
        set=None):  # noqa: A002 - the documented keyword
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
        ever replaced (see :mod:`cosim.outputs.outdir`).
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
        ``out_dir``, on the free disk (:func:`~cosim.engine.sizing.check_size`).
    real_time : cosim.engine.realtime.RealTimeSettings, optional
        Pace each base step to the wall clock (hardware in the loop,
        :class:`~cosim.engine.realtime.WallClockPacer`); ``run.json`` then records the jitter, the
        overruns and the worst lateness under ``real_time``. With ``strict`` the first
        overrun stops the run as a fault.
    options : RunOptions, optional
        How to step and whether to reuse instances (default:
        :meth:`RunOptions.from_environment`); never changes a value.
    pool : cosim.engine.pool.InstancePool, optional
        Where instances come from and go back to (default: the process's
        :func:`~cosim.engine.pool.shared_pool`).
    set : dict, optional
        Overrides ``{"component.variable": value}`` of parameters and unconnected input
        starts, checked as the scenario's values (:func:`cosim.engine.scenario.with_values`);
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
    options = RunOptions.from_environment() if options is None else options
    pool = shared_pool() if pool is None else pool
    kept_names = None if keep_signals else signals_used(scenario)
    unzipped = {c.name: pool.extract(c.fmu_path) for c in scenario.components}  # before any output
    init_order = initialisation_order(scenario)  # a feed-through loop: refused before any output
    plan = _RunPlan(scenario, coupling, unzipped, init_order, progress, figures, kept_names, real_time,
                    options, pool)
    # from here until the files are in place, SIGINT (and the CLI's SIGTERM) only request a
    # stop: the run stops between two steps, and a request while the results are written
    # leaves them whole
    with stop_control().during_run():
        if out_dir is None:
            if size_check:
                check_size(scenario, None, kept_names)
            return _run(plan, None)
        return _run_into(plan, out_dir, size_check)


class _RunPlan:
    """What one run was asked to do, decided before anything is written."""

    def __init__(self, scenario, coupling, unzipped, init_order, progress, figures, kept_names, real_time,
                 options, pool):
        self.scenario, self.coupling, self.unzipped, self.init_order = scenario, coupling, unzipped, init_order
        self.progress, self.figures, self.kept_names, self.real_time = progress, figures, kept_names, real_time
        self.options, self.pool = options, pool


def _run_into(plan, out_dir, size_check):
    """:func:`_run` through an :class:`~cosim.outputs.outdir.OutputFolder` at ``out_dir``."""
    scenario = plan.scenario
    expected = list(RESULT_FILES) + ([f"{f['name']}.png" for f in scenario.figures] if plan.figures else [])
    with OutputFolder(out_dir, expected=expected, kind="run") as folder:
        if size_check:
            check_size(scenario, folder.path, plan.kept_names)
        result = None
        try:
            result = _run(plan, folder.staging)
        except RunFault as exc:
            result = exc.result
            raise
        finally:
            if result is not None:
                result.out_dir = folder.path
    return result


def _seeds(scenario):
    out = {}
    for c in scenario.components:
        for name, var in c.variables.items():
            if "seed" in name.lower() and var.causality == "parameter":
                value = c.parameters.get(name, var.start)
                out[f"{c.name}.{name}"] = int(value) if var.type == "Integer" else value
    return out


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
    ``pythonfmu stock``, or None for an FMU that is not pythonfmu's): see :mod:`cosim.fmubuild.export_layer`."""
    from ..fmubuild.export_layer import layer_of_fmu

    return {c.name: layer_of_fmu(c.fmu_path) for c in scenario.components}


def _run_info(scenario, coupling, types):
    """``run.json`` as written when the run begins (it says the run did not end);
    ``types``: the recorded columns' FMI types (``signal_types``, read by
    :func:`cosim.outputs.results.read_signals`); ``fmu_sha256`` and ``cosim`` say what ran."""
    from ..digests import engine_fingerprint, file_sha256

    return {
        "scenario": str(Path(scenario.path).resolve()),
        "name": scenario.name,
        "coupling": coupling,
        "start": scenario.start,
        "stop": scenario.stop,
        "base_step": scenario.base_step,
        "steps": scenario.n_steps,
        "fmus": {c.name: str(Path(c.fmu_path).resolve()) for c in scenario.components},
        "fmu_sha256": {c.name: file_sha256(c.fmu_path) for c in scenario.components},
        "cosim": engine_fingerprint(),
        "export_layer": _export_layers(scenario),
        "seeds": _seeds(scenario),
        "versions": versions(),
        "completed": False,
        "steps_done": 0,
        "wall_time_s": None,
        "error": NOT_ENDED,
        "signal_types": {"time": "Real", **types},
        "overrides": dict(scenario.overrides),
    }


def _run(plan, out_dir):
    """Run the plan writing into ``out_dir`` (a staging folder, or ``None``): open the
    outputs, instantiate and wire, initialise, step (:func:`~cosim.engine.loop.step_loop`),
    then close and finish, whatever stopped the run."""
    scenario, coupling, options, pool = plan.scenario, plan.coupling, plan.options, plan.pool
    logger = shared_logger()
    for c in scenario.components:
        logger.forget(c.name)
    wall0 = time.perf_counter()
    strings = StringTable()
    names, units, types = _columns(scenario)
    mem_names = names if plan.kept_names is None else ["time", *plan.kept_names]
    run_info = _run_info(scenario, coupling, types)
    writer = _open_outputs(out_dir, run_info, names, units, types, strings)
    recorder = Recorder(scenario.n_steps // scenario.decimation + 2, names, plan.kept_names, writer,
                        block_rows=options.block_rows)
    clock = Clock(scenario)
    instances = []
    fault = pacer = None
    requests = stop_control().requests
    try:
        for comp in scenario.components:
            instances.append(_acquire(pool, comp, plan.unzipped[comp.name], logger, options, scenario.start))
        stepper, multirate = _prepare(instances, scenario, coupling, strings, recorder, clock, logger, options)
        initialise(instances, scenario, plan.init_order, logger)
        run_info["native_step"] = isinstance(stepper, NativeStepper)
        events = EventQueue(scenario.events, instances, logger)
        pacer = None if plan.real_time is None else WallClockPacer(
            plan.real_time, scenario.start, stop_requested=lambda: bool(stop_control().requests))
        step_loop(clock, events, multirate, recorder, stepper if pacer is None else Paced(stepper, pacer, recorder),
                  percent_bar(scenario.n_steps, scenario.name, enabled=plan.progress), requests)
    except SimulationEnded as end:  # an FMU ended the simulation: a normal end at t_j
        run_info["ended_by"] = str(end)
        run_info["end_time"] = clock.time(clock.j)
        if end.kept_time is not None:  # its step's outputs are the last row
            fault = _keep_ended_step(end, recorder, clock, logger)
            run_info["end_time"] = end.kept_time
    except RunFault as exc:
        fault = exc
    except OSError as exc:  # signals.csv: disk full, file system gone
        fault = OutputError(describe_os_error(exc))
    except KeyboardInterrupt:
        requests.clear()  # consumed: the interruption propagates from here
        fault = KeyboardInterrupt()
    finally:
        if pacer is not None:
            run_info["real_time"] = pacer.summary()
        for inst in instances:
            pool.release(inst, plan.unzipped[inst.name], healthy=fault is None)
        fault = recorder.close(fault)
    error = None if fault is None else "interrupted" if isinstance(fault, KeyboardInterrupt) else str(fault)
    result = RunResult(scenario=scenario, coupling=coupling, signals=structured(mem_names, recorder.data(), types,
                                                                                strings.values),
                       units={n: units[n] for n in mem_names}, completed=fault is None, steps_done=clock.j,
                       wall_time=time.perf_counter() - wall0, error=error, out_dir=out_dir)
    return _finish(result, run_info, fault, logger, out_dir, plan.figures)


def _acquire(pool, comp, unzip_dir, logger, options, t0):
    """An instance of ``comp`` from the pool; a binary that does not load, or an
    instantiation that fails, is the one-line :class:`RunFault` of
    :func:`~cosim.engine.faults.load_failed`."""
    cwd = os.getcwd()
    try:
        return pool.acquire(comp, unzip_dir, logger, reuse=options.reuse_instances)
    except Exception as exc:  # fmpy raises Exception for both
        os.chdir(cwd)  # fmpy leaves the process in the binary's folder when the load fails
        raise load_failed(comp, exc, t0, logger) from None


def _keep_ended_step(end, recorder, clock, logger):
    """The last row of a run an FMI 3.0 step ended (``terminateSimulation``): the ending
    component's outputs read at ``lastSuccessfulTime`` and recorded at that time (the
    other components as they are: under Gauss-Seidel those before it have made the step,
    those after it have not). The step counts as done. Returns the fault of the read, if
    any (None)."""
    inst = end.component
    try:
        read_outputs(inst, end.kept_time, clock.j, logger)
        if inst.pending:  # Jacobi's private block: the row reads the buffer
            inst.publish()
        clock.j += 1
        recorder.sample(clock.j, end.kept_time)
    except RunFault as exc:
        return exc
    except OSError as exc:  # signals.csv
        return OutputError(describe_os_error(exc))
    return None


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


def _prepare(instances, scenario, coupling, strings, recorder, clock, logger, options):
    """Wire the instances to one exchange buffer (:func:`~cosim.engine.wiring.wire`) and
    choose, once, how the run steps: ``(stepper, (publishers, holders))``. The compiled
    helper moves Reals only: a run with other types steps in Python, and so does one with a
    component that exchanges more than scalar Real values (its ``native_step``)."""
    jacobi = coupling == "jacobi"
    buf, rec_cols = wire(instances, scenario, jacobi=jacobi, strings=strings)
    publishers, holders = multirate_plan(instances)
    recorder.bind(buf, rec_cols, holders)
    stepper = choose_stepper(instances, buf, clock.t_arg, logger, jacobi=jacobi, native_allowed=options.native)
    return stepper, (publishers, holders)


def _finish(result, run_info, fault, logger, out_dir, figures):
    """Metrics, the final ``run.json`` and the files; raise the run's fault, else return."""
    scenario = result.scenario
    result.ended_by = run_info.get("ended_by")
    if fault is None:
        result.metrics, metric_errors = compute_metrics(scenario, result.signals)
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


def compute_metrics(scenario, signals):
    """The scenario's metrics; a metric the data do not allow (e.g. a value outside what its
    kind accepts) is ``None``, with its reason in the second dict (``run.json``'s
    ``metric_errors``), instead of losing the run to a traceback."""
    values, errors = {}, {}
    if any(signals.dtype[n] != np.float64 for n in signals.dtype.names):
        # Integer and Boolean columns in float64 (squares and |x| of int32 would overflow);
        # String and Binary columns left out (no metric takes one: refused at load)
        numeric = [n for n in signals.dtype.names if signals.dtype[n].kind not in "UO"]
        as_float = np.empty(len(signals), dtype=[(n, "f8") for n in numeric])
        for n in numeric:
            as_float[n] = signals[n]
        signals = as_float
    for m in scenario.metrics:
        try:
            values[m["name"]] = metrics.compute(m, signals)
        except (ValueError, TypeError, ArithmeticError, IndexError, KeyError) as exc:
            values[m["name"]] = None
            errors[m["name"]] = f"{type(exc).__name__}: {exc}"
        if m["name"] not in errors and clean_json(values[m["name"]]) is None:  # null: say why
            errors[m["name"]] = metrics.null_reason(m, signals, values[m["name"]])
    return values, errors


def _write_results(result, run_info, out_dir, figures, fault):
    """``metrics.json``, the figures and the final ``run.json``; returns the fault (an
    :class:`OutputError` when writing fails, recorded in ``run.json`` if it can be)."""
    try:
        if fault is None:
            write_json(out_dir / "metrics.json", clean_json(result.metrics))
            if figures and result.scenario.figures:
                from ..outputs.plots import scenario_figures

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
