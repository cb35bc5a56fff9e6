"""The ``cosim`` command line: a thin layer over the Python API.

Every error a user can cause is printed as one line ``cosim: error: ...`` with exit
code 2 (bad input) or 1 (a fault in a run); never a traceback.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import CosimError, OptionError, StdoutError



class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``cosim VERB: error: ... (see cosim VERB --help)``."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _path(text):
    """A path argument: not empty (``Path("")`` would silently mean the working folder)."""
    if not text:
        raise argparse.ArgumentTypeError("expected a path, got an empty string")
    return Path(text)


def _path_text(text):
    """A path argument kept as written (a trailing ``/`` says the user meant a folder)."""
    _path(text)
    return text


def _parser():
    p = _Parser(
        prog="cosim",
        description="Build, validate and run the ADRC co-simulation FMUs and reproduce the papers.",
    )
    p.add_argument("--version", action="version", version=f"cosim (adrc-cosim) {_version()}")
    sub = p.add_subparsers(dest="verb", metavar="VERB", parser_class=_Parser)
    sub.required = True

    def quiet(sp):
        sp.add_argument("--quiet", action="store_true",
                        help="no progress bar (it is shown only on a terminal or in a notebook anyway)")

    def fmu_dir(sp):
        sp.add_argument("--fmu-dir", type=_path, default=None,
                        help="where the FMUs are built and looked up (default: see cosim.locations; "
                             "$COSIM_FMU_DIR)")

    b = sub.add_parser("build", help="build every FMU, FMI 2.0 and 3.0 (only what changed or is damaged), "
                                     "or your own slave files",
                       description="Without FILE: build every controller and plant slave into an FMU; "
                                   "FMUs whose sources did not change are kept. With FILE.py (or a folder "
                                   "of them): build your own pythonfmu Fmi2Slave or slave-kit file into "
                                   "<Class>.fmu next to it (or into --out), with units from its UNITS "
                                   "mapping (see docs/own_plant.md).")
    b.add_argument("files", nargs="*", type=_path, metavar="FILE",
                   help="your slave file(s) FILE.py, or folders of them")
    b.add_argument("--out", type=_path, default=None,
                   help="with FILE: the folder for <Class>.fmu (default: the file's own folder)")
    b.add_argument("--fmi3", action="store_true",
                   help="with FILE: also build the FMI 3.0 edition into <folder>/fmi3/<Class>.fmu")
    b.add_argument("--force", action="store_true",
                   help="rebuild every FMU; with FILE: replace a <Class>.fmu the build did not write")
    fmu_dir(b)

    v = sub.add_parser("validate", help="run fmpy's validation on every FMU, FMI 2.0 and FMI 3.0",
                       description="Build stale FMUs, then run fmpy.validation.validate_fmu on each; "
                                   "exit code 1 if any has a problem.")
    fmu_dir(v)

    r = sub.add_parser("run", help="run one scenario file",
                       description="Run a TOML scenario; writes signals.csv, metrics.json, run.json "
                                   "and the scenario's figures into --out.")
    r.add_argument("scenario", type=_path, help="the scenario TOML file")
    r.add_argument("--out", type=_path, default=None,
                   help="output directory (default <results>/<name>: see cosim.locations)")
    r.add_argument("--coupling", choices=("gauss-seidel", "jacobi"), default=None,
                   help="coupling scheme (default: the scenario's, else gauss-seidel)")
    r.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    r.add_argument("--no-size-check", action="store_true",
                   help="run even if the recording looks larger than the free disk or memory")
    r.add_argument("--real-time", action="store_true",
                   help="pace each base step to the wall clock (hardware in the loop); run.json records "
                        "the jitter, the overruns and the worst lateness")
    r.add_argument("--speed", type=float, default=None,
                   help="with --real-time: simulated seconds per wall second (default 1)")
    r.add_argument("--strict", action="store_true", help="with --real-time: stop at the first overrun")
    r.add_argument("--priority", type=int, default=None,
                   help="with --real-time: run under SCHED_FIFO at this priority (1-99; needs root or "
                        "CAP_SYS_NICE), so other processes cannot delay the steps")
    r.add_argument("--set", dest="overrides", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="override a parameter or an unconnected input's start value, checked as the "
                        "scenario's values (repeatable); VALUE is TOML: 2.5, true, \"text\", a vector "
                        "[1, 2, 3]; run.json records the overrides")
    quiet(r)
    fmu_dir(r)

    e = sub.add_parser("export-ssp", help="export a scenario as an SSP 1.0 archive",
                       description="Write SCENARIO as an SSP 1.0 archive: SystemStructure.ssd (schema-"
                                   "checked), the FMUs under resources/, parameter bindings, connections, "
                                   "the default experiment; timed events become a Schedule component.")
    e.add_argument("scenario", type=_path, help="the scenario TOML file")
    e.add_argument("--out", type=_path_text, required=True, help="the .ssp file to write (not a folder or a link)")
    fmu_dir(e)

    sw = sub.add_parser("sweep", help="run a parameter sweep on dask (LocalCluster or a scheduler)",
                        description="Run every point of a sweep file on a dask LocalCluster of --workers "
                                    "processes, or on the scheduler at --scheduler; runs already complete "
                                    "in --out are skipped (a run is keyed by the content of its scenario and "
                                    "FMUs and its values); writes summary.csv, sweep.json and one plot per "
                                    "metric. Ctrl-C stops it: what finished is kept, a rerun does the rest.")
    sw.add_argument("sweep", type=_path, help="the sweep TOML file")
    sw.add_argument("--out", type=_path, default=None,
                    help="output directory (default <results>/sweeps/<name>: see cosim.locations)")
    sw.add_argument("--workers", default="2", metavar="N",  # checked by the sweep: a one-line error
                    help="worker processes of the LocalCluster (default 2; at most the number of cores)")
    sw.add_argument("--scheduler", default=None,
                    help="address of a running dask scheduler, tcp://HOST:PORT (e.g. tcp://10.0.0.5:8786); "
                         "its workers need this project's cosim, nothing else of the client's")
    sw.add_argument("--worker-wait", default="20", metavar="S",
                    help="seconds to wait while no worker can take runs before stopping (default 20)")
    quiet(sw)
    fmu_dir(sw)

    rp = sub.add_parser("reproduce", help="measure every paper claim; write reproduction.json and report.md",
                        description="Run the paper scenarios, check each claim of the papers (cosim/reproduction/papers/) and write "
                                    "reproduction.json, measured.json, report.md and the figures into --out.")
    rp.add_argument("--out", type=_path, default=None,
                    help="output directory (default <results>/reproduction: see cosim.locations)")
    from .reproduction.report import paper_names

    rp.add_argument("--only", choices=paper_names(), action="append", default=None,
                    help="only this paper's claims (repeatable)")
    rp.add_argument("--sweeps", action="store_true",
                    help="also run the shipped sweeps (scenarios/sweeps/) and add them as "
                         "'beyond the paper' sections")
    rp.add_argument("--workers", type=int, default=2,
                    help="processes for the runs, the report sections and the sweeps (default 2)")
    quiet(rp)
    fmu_dir(rp)
    return p


def _version():
    from . import __version__

    return __version__


def parse_overrides(texts):
    """``{"comp.var": value}`` of the ``--set COMP.VAR=VALUE`` arguments: VALUE read as a
    TOML value (``2.5``, ``true``, ``"text"``, ``[1, 2, 3]``), a bare word as text (the
    scenario's check then says which type the variable takes).

    Raises
    ------
    OptionError
        An argument without ``=`` or a name, or one variable given twice.
    """
    import tomllib

    out = {}
    for text in texts:
        ref, eq, value = text.partition("=")
        ref = ref.strip()
        if not eq or "." not in ref or not ref.split(".", 1)[1]:
            raise OptionError(f"--set: expected COMP.VAR=VALUE (e.g. controller.omega_c=12.0), got {text!r}")
        if ref in out:
            raise OptionError(f"--set: {ref} is given twice")
        try:
            out[ref] = tomllib.loads(f"v = {value.strip()}")["v"]
        except (tomllib.TOMLDecodeError, ValueError, RecursionError):
            if value.strip().startswith(("[", "{", '"', "'")):
                raise OptionError(f"--set {ref}: cannot read the value {value.strip()!r} (expected a TOML "
                                  f"value: a number, true/false, \"text\" or [1, 2, 3])") from None
            out[ref] = value.strip()
    return out


#: the FMU editions ``cosim build`` and ``cosim validate`` build: FMI 2.0 and FMI 3.0
EDITIONS = ("2.0", "3.0")


def _build(fmu_dir, editions=("2.0",)):
    from .fmubuild.build import build_all

    build_all(fmu_dir, log=lambda m: print(m, file=sys.stderr), editions=editions)


def _fmu_dir_built(args):
    """Build what is missing or stale into ``--fmu-dir`` (or the default); return it. A
    scenario whose components all name ``.fmu`` files or users' ``.py`` slave files builds nothing
    (a ``.py`` is built by the scenario loader, :func:`cosim.fmubuild.user_build.cached_fmu`); the FMI 3.0 editions
    are built when a component asks for one (``fmi = "3.0"``)."""
    from .fmubuild.build import default_fmu_dir

    fmu_dir = args.fmu_dir or default_fmu_dir()
    scenario_path = getattr(args, "scenario", None)
    comps = _scenario_components(scenario_path)
    if comps is None or not all(isinstance(c, dict) and str(c.get("fmu", "")).endswith((".fmu", ".py"))
                                for c in comps):
        asks_fmi3 = any(isinstance(c, dict) and c.get("fmi") == "3.0" for c in comps or ())
        _build(fmu_dir, EDITIONS if asks_fmi3 else ("2.0",))
    return fmu_dir


def _scenario_components(scenario_path):
    """The component tables of the scenario file, read as the scenario loader reads it (a
    regular file of bounded size: never ``/dev/zero`` into memory); None when there is no
    scenario argument or the file does not read (the build then runs, and loading the file
    says what is wrong)."""
    if scenario_path is None:
        return None
    from .errors import ScenarioError
    from .engine.scenario import InputChecker, parse_toml, read_input_file

    try:
        chk = InputChecker(scenario_path)
        comps = parse_toml(read_input_file(scenario_path, chk), chk)["components"]
        return list(comps.values())
    except (ScenarioError, KeyError, AttributeError, TypeError):
        return None


def _build_user_files(args):
    """``cosim build FILE.py ...``: a user's slave files (:mod:`cosim.fmubuild.user_build`)."""
    from .fmubuild.user_build import build_user_files

    if args.fmu_dir is not None:
        raise OptionError("--fmu-dir is for the shipped slaves; with FILE use --out")
    for path in build_user_files(args.files, out=args.out, fmi3=args.fmi3, force=args.force,
                                 log=lambda m: print(m, file=sys.stderr)):
        print(f"built: {path}")
    return 0


def _real_time(args):
    """The run's :class:`~cosim.engine.realtime.RealTimeSettings`, or None (no --real-time)."""
    if not args.real_time:
        if args.speed is not None or args.strict or args.priority is not None:
            raise OptionError("--speed, --strict and --priority need --real-time")
        return None
    from .engine.realtime import RealTimeSettings

    return RealTimeSettings(speed=1.0 if args.speed is None else args.speed, strict=args.strict,
                            priority=args.priority)


def _real_time_line(out):
    """One line on how well a real-time run kept up, from its run.json."""
    import json

    rt = json.loads((Path(out) / "run.json").read_text())["real_time"]
    jitter = f"jitter p50 {rt['jitter_p50_s'] * 1e3:.3f} ms, p99 {rt['jitter_p99_s'] * 1e3:.3f} ms, " \
             f"max {rt['jitter_max_s'] * 1e3:.3f} ms"
    if rt.get("late_wakeups"):  # the OS scheduler, not the run, took that time
        jitter += f"; woken late by the OS {rt['late_wakeups']} times"
    if rt["kept_up"]:
        return f"real time (speed {rt['speed']:g}): kept up at every step; {jitter}"
    knock_on = f", {rt['overruns_knock_on']} only because the step before was released late" \
        if rt.get("overruns_knock_on") else ""
    return (f"real time (speed {rt['speed']:g}): FELL BEHIND at {rt['overruns']} of {rt['steps']} steps "
            f"(worst lateness {rt['worst_lateness_s'] * 1e3:.3f} ms{knock_on}); {jitter}")


def _main(args):
    if args.verb == "build" and args.files:
        return _build_user_files(args)
    if args.verb == "build":
        from .fmubuild.build import BuildInterrupted, build_all

        if args.out is not None or args.fmi3:
            raise OptionError("--out and --fmi3 need FILE (your slave file); the shipped slaves are "
                              "always built in both editions into --fmu-dir")

        try:
            results = build_all(args.fmu_dir, force=args.force, log=lambda m: print(m, file=sys.stderr),
                                editions=EDITIONS)
        except BuildInterrupted as exc:  # what is kept: every FMU finished, recorded
            print(f"cosim: {exc}", file=sys.stderr)
            return 130
        for name, path, rebuilt in results:
            print(f"{'built' if rebuilt else 'up to date'}: {path}")
        return 0
    if args.verb == "validate":
        from .fmubuild.build import BuildInterrupted, build_all, validate_all

        try:
            build_all(args.fmu_dir, log=lambda m: print(m, file=sys.stderr), editions=EDITIONS)
            report = validate_all(args.fmu_dir)
        except BuildInterrupted as exc:
            print(f"cosim: {exc}", file=sys.stderr)
            return 130
        except KeyboardInterrupt:
            print("cosim: validation interrupted; no FMU was changed", file=sys.stderr)
            return 130
        bad = 0
        for path, problems in report.items():
            print(f"{path}: {'OK' if not problems else f'{len(problems)} problem(s)'}")
            for pr in problems:
                print(f"  - {pr}")
            bad += bool(problems)
        return 1 if bad else 0
    if args.verb == "run":
        from .engine.run import run
        from .engine.scenario import load_scenario

        from .locations import default_results_dir

        real_time = _real_time(args)
        _check_shipped_path(args.scenario)
        overrides = parse_overrides(args.overrides)
        scenario = load_scenario(args.scenario, fmu_dir=_fmu_dir_built(args))
        if overrides:
            from .engine.scenario import with_values

            scenario = with_values(scenario, overrides, key="--set")
        if real_time is not None and real_time.priority is not None:
            from .engine.realtime import use_fifo

            use_fifo(real_time.priority)  # after the build: only the run is real-time
        out = args.out or _default_run_folder(default_results_dir(), scenario)
        result = run(scenario, out_dir=out, coupling=args.coupling, progress=not (real_time or args.quiet),
                     figures=not args.no_figures, keep_signals=False,
                     size_check=not args.no_size_check, real_time=real_time)
        ended = f" ({result.ended_by})" if result.ended_by else ""
        print(f"{scenario.name}: {result.steps_done} steps in {result.wall_time:.2f} s{ended} -> {out}")
        if real_time:
            print(_real_time_line(out))
        for k, v in result.metrics.items():  # a metric without a value: one line with its reason
            why = result.metric_reasons.get(k)
            print(f"  {k} = {v}" if why is None else f"  {k} = null: {why}")
        return 0
    if args.verb == "export-ssp":
        from .engine.scenario import load_scenario
        from .interop.ssp import export_ssp, fmpy_note

        _check_shipped_path(args.scenario)
        scenario = load_scenario(args.scenario, fmu_dir=_fmu_dir_built(args))
        print(export_ssp(scenario, args.out, fmu_dir=args.fmu_dir))
        note = fmpy_note(scenario)
        if note:
            print(note)
        return 0
    if args.verb == "sweep":
        from .locations import default_results_dir
        from .sweep.sweeps import (
            SweepInterrupted,
            SweepSettings,
            check_scheduler,
            load_sweep,
            parse_seconds,
            parse_workers,
            run_sweep,
            status_counts,
        )

        workers = parse_workers(args.workers)
        settings = SweepSettings(worker_wait_s=parse_seconds(args.worker_wait, "--worker-wait"),
                                 log=lambda note: print(f"cosim: note: {note}", file=sys.stderr, flush=True))
        check_scheduler(args.scheduler)
        _build(args.fmu_dir)
        sweep = load_sweep(args.sweep, fmu_dir=args.fmu_dir)
        out = args.out or default_results_dir() / "sweeps" / sweep.name

        def summary_line(rows):
            c = rows.counts or status_counts(rows)
            t = rows.tally
            return (f"{sweep.name}: {len(rows)} runs: {c['completed']} completed ({t.reused} reused), "
                    f"{c['failed']} failed, {c['interrupted']} interrupted; {len(t.lost_workers)} workers lost, "
                    f"{len(t.refused_workers)} refused -> {out / 'summary.csv'}")

        try:
            rows = run_sweep(sweep, out, workers=workers, scheduler=args.scheduler,
                             fmu_dir=args.fmu_dir, progress=not args.quiet, settings=settings)
        except SweepInterrupted as exc:
            print(summary_line(exc.rows), flush=True)
            raise
        print(summary_line(rows))
        if rows.counts["failed"]:
            print(f"cosim: error: {rows.counts['failed']} of {len(rows)} runs failed (their errors are in "
                  f"{out / 'summary.csv'})", file=sys.stderr)
            return 1
        return 0
    if args.verb == "reproduce":
        from .reproduction.report import reproduce

        from .locations import default_results_dir

        out = args.out or default_results_dir() / "reproduction"
        claims = reproduce(out, only=args.only, fmu_dir=_fmu_dir_built(args), progress=not args.quiet,
                           sweeps=args.sweeps, workers=args.workers)
        from .reproduction.claims import count_line

        statuses = [c["status"] for c in claims]
        print(f"{statuses.count('reproduced')} of {len(claims)} claims reproduced ({count_line(statuses)}) "
              f"-> {out / 'report.md'}")
        return 0
    raise AssertionError(args.verb)  # pragma: no cover


def _check_shipped_path(given):
    """A scenario path that does not exist but names a shipped scenario (the manual's
    ``scenarios/auv/hover.toml`` typed outside a checkout) is refused with the place where
    the shipped scenarios are."""
    from .locations import scenario_root

    path = Path(given)
    if path.exists() or path.is_absolute() or not path.parts or path.parts[0] != "scenarios":
        return
    shipped = scenario_root().joinpath(*path.parts[1:])
    if shipped.is_file():
        raise OptionError(f"{given}: no such file here; the shipped scenarios are in "
                          f"{scenario_root()}: give {shipped}")


def _default_run_folder(results, scenario):
    """``results/<experiment.name>``, refused when it holds the run of another scenario file
    with the same ``experiment.name`` (its results would be replaced silently)."""
    import json

    from .errors import ScenarioError

    folder = Path(results) / scenario.name
    try:
        earlier = json.loads((folder / "run.json").read_text(encoding="utf-8")).get("scenario")
    except (OSError, ValueError, AttributeError):
        return folder
    mine = str(Path(scenario.path).resolve())
    if isinstance(earlier, str) and earlier != mine:
        raise ScenarioError(scenario.path, "experiment.name",
                            f"a name no other scenario's results use: {folder} holds the results "
                            f"of {earlier}, whose experiment is also '{scenario.name}' (give --out "
                            f"DIR, or rename one of the experiments)")
    return folder


def _sigterm_as_interrupt():
    """SIGTERM stops a run like Ctrl-C: results so far flushed, ``run.json`` incomplete.

    While a run steps, SIGINT and SIGTERM only request a stop (:func:`cosim.engine.stop.request_stop`)
    and the master stops between two steps, so no exception lands inside an FMU; outside a
    run they raise ``KeyboardInterrupt`` as usual.
    """
    import signal
    import threading

    from .engine.stop import request_stop, stepping

    def handler(signum, frame):
        if stepping():
            request_stop(signum)
        else:
            raise KeyboardInterrupt

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, handler)


#: what an interruption keeps, by verb
_INTERRUPTED = {
    "build": "cosim: build interrupted; the FMUs built so far are kept, the rest are built next time",
    "validate": "cosim: validation interrupted",
    "export-ssp": "cosim: export interrupted; nothing was written",
}


class _GuardedStdout:
    """``sys.stdout`` for the duration of :func:`main`: a failing write or flush becomes a
    :class:`StdoutError` (one line naming standard output) instead of a bare ``OSError``."""

    def __init__(self, stream):
        self._stream = stream

    def _call(self, name, *args):
        if self._stream is None:  # started with standard output closed (`>&-`): as print() does
            return len(args[0]) if name == "write" else None
        try:
            return getattr(self._stream, name)(*args)
        except OSError as exc:
            raise StdoutError(f"cannot write to standard output ({exc.strerror or exc}); "
                              "the results are on disk") from None

    def write(self, text):
        return self._call("write", text)

    def flush(self):
        return self._call("flush")

    def __getattr__(self, name):
        return getattr(self._stream, name)


def _interrupted_message(verb, exc=None):
    """What an interruption of ``verb`` kept: the folders it published, or nothing; for
    ``reproduce``, where the results so far were set aside (the exception says)."""
    from .outputs.outdir import PUBLISHED

    if verb == "reproduce":
        from .reproduction.report import ReproductionInterrupted

        if isinstance(exc, ReproductionInterrupted):
            return f"cosim: {exc}"
        return "cosim: interrupted before any result was written"
    if verb in _INTERRUPTED:
        return _INTERRUPTED[verb]
    if not PUBLISHED:
        return "cosim: interrupted before any result was written"
    return f"cosim: interrupted; the results so far are in {PUBLISHED[-1]}, marked incomplete"


def _check_path_arguments(args):
    """Path arguments with a NUL byte are bad input (exit code 2), refused before any work.

    A leading ``~`` is the home folder, also where the shell did not expand it
    (``--out=~/runs``: a shell expands ``~`` only at the start of a word).
    """
    import os

    from .outputs.outdir import check_path

    for name in ("scenario", "sweep", "out", "fmu_dir"):
        value = getattr(args, name, None)
        if value is not None:
            check_path(value, "--" + name.replace("_", "-") if name in ("out", "fmu_dir") else name.upper())
            if str(value).startswith("~"):
                setattr(args, name, type(value)(os.path.expanduser(str(value))))


def main(argv=None):
    """Entry point of the ``cosim`` console script; returns the exit code.

    0 success; 1 a fault in a run or a file-system error; 2 bad input (a file, key or
    argument); 130 interrupted. Every error is one line on stderr, never a traceback.
    """
    args = _parser().parse_args(argv)
    _sigterm_as_interrupt()
    stdout, sys.stdout = sys.stdout, _GuardedStdout(sys.stdout)
    code = 1
    try:
        code = _main_guarded(args)
        sys.stdout.flush()
    except StdoutError as exc:
        if code == 0:
            print(f"cosim: error: {exc}", file=sys.stderr)
            code = 1
    finally:
        sys.stdout = stdout
    return code


def _main_guarded(args):
    from .outputs.outdir import OutputError, describe_os_error

    try:
        try:
            _check_path_arguments(args)
        except OutputError as exc:  # a NUL byte in an argument: bad input
            print(f"cosim: error: {exc}", file=sys.stderr)
            return 2
        return _main(args)
    except CosimError as exc:
        print(f"cosim: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except OSError as exc:  # a file system error no layer below named more precisely
        print(f"cosim: error: {describe_os_error(exc)}", file=sys.stderr)
        return 1
    except MemoryError:
        print("cosim: error: out of memory (the process's memory or address-space limit is too "
              "small for this work: see 'ulimit -v')", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        print(_interrupted_message(args.verb, exc), file=sys.stderr)
        return 130


def console():  # pragma: no cover - the process exits here
    """The ``cosim`` console script: :func:`main`, then exit with its code.

    The process ends normally (the FMUs' export layer never finalises Python and leaves
    nothing to tear down at exit). A second Ctrl-C while a component is stuck in one step
    ends the process at once (:attr:`cosim.engine.stop.StopControl.force_on_second_signal`).
    """
    import os

    # one BLAS thread per process, set before numpy loads: the FMUs' matrices are at most
    # 10 x 10, and a sweep's parallelism is its processes. Under an address-space limit
    # (`ulimit -v`) OpenBLAS's thread pool cannot be allocated and the second copy of it
    # (scipy's) spun at import, ignoring SIGTERM; with one thread it loads.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    try:
        from .engine.stop import stop_control

        stop_control().force_on_second_signal = True
        code = main()
    except KeyboardInterrupt:  # before main's own handler (while importing)
        print("cosim: interrupted before anything was written", file=sys.stderr)
        code = 130
    import signal

    for sig in (signal.SIGINT, signal.SIGTERM):  # leaving: one more Ctrl-C changes nothing
        signal.signal(sig, signal.SIG_IGN)
    try:
        if sys.stdout is not None:  # None: started with standard output closed
            sys.stdout.flush()
    except OSError as exc:
        if code == 0:
            print(f"cosim: error: cannot write to standard output ({exc.strerror or exc}); "
                  "the results are on disk", file=sys.stderr)
            code = 1
    sys.stderr.flush()
    sys.exit(code if isinstance(code, int) else 1)


if __name__ == "__main__":  # pragma: no cover
    console()
