"""``cosim reproduce``: run the paper scenarios, measure every claim, write the report.

The papers are found, not named: every public module of :mod:`cosim.reproduction.papers` is one
paper, its name the module's. A paper module exports ``CLAIMS``
(:class:`cosim.reproduction.claims.Claim`), ``MEASURED`` (:class:`cosim.reproduction.claims.Measured`, optional),
``REPORT_SCENARIOS`` (optional: keys of the scenarios its report section shows besides
those of its rows) and ``report_section(out_dir, results, metrics)`` (optional; it gets
the runs of its rows and of its ``REPORT_SCENARIOS``).

The output directory gets ``reproduction.json`` (``{"metadata": {...}, "rows": [...]}``:
the metadata -- cosim version, source commit where known, UTC time, the sha256 of every
FMU the runs used -- kept apart from the rows, one object per claim: ``id``,
``statement``, ``source``, ``paper``, ``measured``, ``unit``, ``rule``, ``kind``,
``status``, ``holds``, ``scenario``, ``note``; :func:`rows_of` reads the rows of either
layout), ``measured.json`` (the numbers with no paper value), ``report.md`` (opening with
the line ``reproduced N, differs M, calibrated K, implied I, not comparable L``, then the
claims table with its notes below it, the measured table, the papers' sections and
figures) and one sub-directory per scenario with its run files.

Safety: the reproduction is staged and published as a whole
(:class:`cosim.outputs.outdir.OutputFolder` with ``whole=True``). When it does not finish (a run
faults, Ctrl-C or SIGTERM, a figure or file cannot be written, a user's file is in the
way) nothing of the previous reproduction in the folder is replaced; what was computed
(the runs finished or stopped so far, the figures drawn) is set aside whole in
``partial-<UTC time>/`` beside it, and :class:`ReproductionStopped` (or, for an
interruption, :class:`ReproductionInterrupted`) says where on one line. A later
reproduction reuses the finished runs of those folders too.

Speed: every run, a row's or a ``REPORT_SCENARIOS`` one, whose inputs have not changed
since the previous reproduction in the same folder is not run again but reused
(:mod:`cosim.reproduction.reuse`); the others run in ``workers`` processes (longest first), and each
paper's report section is drawn in a worker as soon as that paper's runs are done.
"""
from __future__ import annotations

import importlib
import pkgutil
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context
from pathlib import Path
from types import SimpleNamespace

from .claims import count_line
from ..errors import CosimError, OptionError, ReproductionInterrupted, ReproductionStopped
from ..locations import scenario_root
from ..outputs.outdir import describe_os_error, read_owned
from ..progress import count_bar
from .papers._sections import fmt as _fmt
from ..outputs.results import clean_json, write_json
from .reuse import run_files

#: the shipped scenarios (a source checkout's ``scenarios/`` or the installed package data)
SCENARIO_ROOT = scenario_root()
_PAPERS_DIR = Path(__file__).parent / "papers"


def paper_names():
    """The papers' names, sorted: the public modules of ``cosim/reproduction/papers/`` (found without
    importing them)."""
    return tuple(sorted(i.name for i in pkgutil.iter_modules([str(_PAPERS_DIR)]) if not i.name.startswith("_")))


#: the papers found at import (for the CLI's ``--only`` choices)
PAPERS = paper_names()


def paper_module(paper):
    """The module ``cosim.reproduction.papers.<paper>``; ``None`` if there is no such paper."""
    name = f"{__package__}.papers.{paper}"
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name != name:
            raise
    return None


def claims_for(paper):
    """The claims of one paper; [] if it has none."""
    mod = paper_module(paper)
    return list(getattr(mod, "CLAIMS", ())) if mod else []


def measured_for(paper):
    """The 'measured, no paper value' rows of one paper; [] if none."""
    mod = paper_module(paper)
    return list(getattr(mod, "MEASURED", ())) if mod else []


def _scenario_keys(papers):
    """Scenario keys (``"auv/hover"``) of the selected papers' rows and their
    ``REPORT_SCENARIOS``, in order, each once."""
    keys = []
    for p in papers:
        mod = paper_module(p)
        rows = [*getattr(mod, "CLAIMS", ()), *getattr(mod, "MEASURED", ())]
        for key in [*(r.scenario.removesuffix(".toml") for r in rows), *getattr(mod, "REPORT_SCENARIOS", ())]:
            if key not in keys:
                keys.append(key)
    return keys


def _check_workers(workers):
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise OptionError(f"--workers: expected a positive integer, got {workers!r}")


def _where_line(partial, out_dir, had_finished):
    kept = (f"the finished reproduction in {out_dir} is unchanged" if had_finished
            else f"{out_dir} holds no finished reproduction")
    return f"the results so far are in {partial}; {kept}"


def _has_finished_reproduction(out_dir):
    kind, owned = read_owned(out_dir)
    return kind == "reproduce" and "report.md" in owned


def reproduce(out_dir, *, only=None, fmu_dir=None, progress=False, sweeps=False, workers=2):
    """Run the scenarios of the selected papers and write the reproduction files.

    Parameters
    ----------
    workers : int
        Processes for the scenario runs, the report sections and the sweeps (1: all in
        this process).

    Returns
    -------
    list of dict
        The rows of ``reproduction.json``.

    Raises
    ------
    ReproductionStopped
        A run faulted or a file could not be written; the previous reproduction in
        ``out_dir`` is unchanged, what was computed is in its ``partial`` folder.
    ReproductionInterrupted
        The same for SIGINT (or the CLI's SIGTERM).
    """
    from ..outputs.outdir import OutputFolder
    from ..engine.scenario import load_scenario

    out_dir = Path(out_dir)
    papers = list(dict.fromkeys(only or PAPERS))  # --only auv --only auv: once
    _check_workers(workers)
    claims = [c for p in papers for c in claims_for(p)]
    if not claims:
        raise CosimError(f"--only: no claims are implemented yet for {', '.join(papers)}")
    measured_rows = [m for p in papers for m in measured_for(p)]
    keys = _scenario_keys(papers)
    loaded = {k: load_scenario(SCENARIO_ROOT / f"{k}.toml", fmu_dir=fmu_dir) for k in keys}
    # the runs, figures and report are staged and published together, or set aside whole
    # (cosim.outputs.outdir); the sweeps go straight to OUT/sweeps/<name>, where a rerun skips
    # their finished runs
    expected = ["reproduction.json", "measured.json", "report.md"] + [
        f"{k}/{name}" for k, scn in loaded.items() for name in run_files(scn)]
    had_finished = _has_finished_reproduction(out_dir)
    folder = OutputFolder(out_dir, expected=expected, kind="reproduce", whole=True)
    try:
        with folder:
            stage = folder.staging
            results, sections = _run_papers(papers, loaded, stage, workers, progress, out_dir)
            metrics = {k: r.metrics for k, r in results.items()}
            rows = claim_rows(claims, metrics)
            measured = measured_rows_of(measured_rows, metrics)
            write_json(stage / "reproduction.json", {"metadata": run_metadata(loaded), "rows": rows})
            write_json(stage / "measured.json", measured)
            extra = _sweep_sections(folder.path, papers, fmu_dir, workers, progress) if sweeps else []
            _write_report(stage, rows, measured, [sections[p] for p in papers], extra)
    except KeyboardInterrupt:
        if folder.set_aside is None:
            raise
        raise ReproductionInterrupted(folder.set_aside, _where_line(folder.set_aside, out_dir, had_finished)) \
            from None
    except (CosimError, OSError) as exc:
        if folder.set_aside is None:
            raise
        raise ReproductionStopped(exc, folder.set_aside, _where_line(folder.set_aside, out_dir, had_finished)) \
            from exc
    return rows


# --- running -------------------------------------------------------------------------------

def _run_one(key, scenario, stage, key_digest, progress=False):
    """Run one scenario into ``stage/key`` and save what a later reproduction reuses."""
    from ..engine.run import run
    from .reuse import save

    res = run(scenario, out_dir=Path(stage) / key, progress=progress)
    if res.completed:
        save(res, Path(stage) / key, key_digest)
    return key, res


def _section(paper, stage, results):
    mod = paper_module(paper)
    if mod is None or not hasattr(mod, "report_section"):
        return paper, []
    from ..outputs.plots import quiet_drawing

    with quiet_drawing():
        return paper, list(mod.report_section(Path(stage), results, {k: r.metrics for k, r in results.items()}))


def _cost(key, scenario, out_dir):
    """A run's expected cost: its wall time in the previous reproduction in ``out_dir``
    (its ``run.json``, only read), else its number of base steps over 1e4."""
    import json

    try:
        return float(json.loads((Path(out_dir) / key / "run.json").read_text())["wall_time_s"])
    except (OSError, ValueError, KeyError, TypeError):
        return (scenario.stop - scenario.start) / scenario.base_step / 1e4


def _paper_of(key):
    return key.split("/", 1)[0]


class _Failed:
    """An error of one job (a run or a report section), as the parent re-raises it.

    Sent from a worker as its class, ``args`` and attributes: an exception's own pickling
    calls its ``__init__`` with ``args`` only, which fails for
    :class:`~cosim.errors.RunFault` and loses the pool (``BrokenProcessPool``); a plain
    ``OSError`` (its path is not in ``args``) becomes the one-line
    :class:`~cosim.outputs.outdir.OutputError`. The partial
    :class:`~cosim.outputs.results.RunResult` of a fault is not sent: its files are in the stage.
    """

    def __init__(self, exc, job):
        if isinstance(exc, OSError) and not isinstance(exc, CosimError):  # errno, path: not in args
            from ..outputs.outdir import OutputError

            exc = OutputError(describe_os_error(exc))
        self.cls, self.args, self.job = type(exc), exc.args, job
        self.state = {k: v for k, v in vars(exc).items() if k != "result"}

    def exception(self):
        exc = self.cls.__new__(self.cls)
        exc.args = self.args
        exc.__dict__.update(self.state)
        exc.reproduce_job = self.job
        return exc


def _job_name(fn, name):
    return f"scenarios/{name}.toml" if fn is _run_one else f"the report section of paper {name}"


def _job(fn, name, *args):
    """``fn(name, *args)``: its ``(name, value)``, or a :class:`_Failed` for an error a user
    can meet (a fault, a file-system error, an interruption)."""
    try:
        return fn(name, *args)
    except (CosimError, OSError, KeyboardInterrupt) as exc:
        return _Failed(exc, _job_name(fn, name))


def _value(outcome):
    """A job's ``(name, value)``; its error raised in this process."""
    if isinstance(outcome, _Failed):
        raise outcome.exception()
    return outcome


def _worker_signals():
    """Signals in a pool worker (its initializer): SIGINT and SIGTERM stop the run it is
    stepping between two steps (:func:`cosim.engine.stop.request_stop`; the run keeps its rows
    and raises ``KeyboardInterrupt``); otherwise SIGINT is left to the parent, which stops
    the reproduction, and SIGTERM ends the worker (the pool's own way to stop a worker)."""
    import os
    import signal

    from ..engine.stop import request_stop, stepping

    def on_signal(signum, frame):
        if stepping():
            request_stop(signum)
        elif signum == signal.SIGTERM:
            os._exit(128 + signum)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)


#: seconds the parent waits for the jobs in flight after a failure before ending the workers
DRAIN_TIMEOUT = 30.0


class _SignalsIgnored:
    """SIGINT and SIGTERM ignored in this process for a short while (main thread only: a
    mask would not do, Python runs its handlers in the main thread whichever thread the
    signal reached)."""

    def __enter__(self):
        import signal
        import threading

        self.old = {}
        if threading.current_thread() is threading.main_thread():
            self.old = {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *exc):
        import signal

        for s, handler in self.old.items():
            signal.signal(s, handler)
        return False


def _drain(pool, running, interrupted):
    """After a failure: let the jobs in flight end (told to stop first on an interruption;
    their files are then whole in the stage), at most :data:`DRAIN_TIMEOUT` seconds, more
    Ctrl-C ignored meanwhile; then kill the workers still busy (ours: the pool's)."""
    import os
    import signal

    workers = list((getattr(pool, "_processes", None) or {}).values())  # CPython's: no public list
    with _SignalsIgnored():
        if interrupted:
            for proc in workers:
                try:
                    os.kill(proc.pid, signal.SIGINT)
                except (ProcessLookupError, TypeError):
                    pass
        _, late = wait(running, timeout=DRAIN_TIMEOUT)
        for proc in workers if late else ():
            proc.kill()


def _outcome(fut):
    """A finished future's outcome; a worker that died (killed, out of memory, a crash in
    an FMU) is a :class:`_Failed` like any other error."""
    from concurrent.futures.process import BrokenProcessPool

    try:
        return fut.result()
    except BrokenProcessPool:
        return _Failed(CosimError("a worker process ended abruptly (killed, out of memory, or a crash "
                                  "inside an FMU)"), "cosim reproduce")


def _run_papers(papers, loaded, stage, workers, progress, out_dir):
    """Run every scenario and draw every paper's section; ``(results, {paper: lines})``.

    In ``workers`` processes (1: all in this process), at most ``workers`` jobs in flight;
    the runs go in :func:`_run_order`, and a paper's section (it gets the results of the
    scenarios under ``scenarios/<paper>/``) goes ahead of the remaining runs as soon as
    that paper's runs are done. The first error stops the reproduction: no new job
    starts, the jobs in flight end, the error is raised.
    """
    from ..outputs.outdir import partial_folders
    from .reuse import digest, reuse_first

    digests = {k: digest(s) for k, s in loaded.items()}
    sources = [out_dir, *partial_folders(out_dir)]
    results = {k: r for k, r in ((k, reuse_first(s, k, digests[k], sources, Path(stage) / k))
                                 for k, s in loaded.items()) if r is not None}
    todo = {k: s for k, s in loaded.items() if k not in results}
    with count_bar(len(loaded), "reproduce", enabled=progress and bool(todo), initial=len(results)) as bar:
        if workers == 1:
            for k, s in todo.items():
                results.update([_value(_job(_run_one, k, s, stage, digests[k]))])
                bar.update(len(results))
            sections = dict(_value(_job(_section, p, stage, _of_paper(results, p))) for p in papers)
            return {k: results[k] for k in loaded}, sections
        pending = {p: {k for k in todo if _paper_of(k) == p} for p in papers}
        queue = [(_section, p, stage, _of_paper(results, p)) for p in papers if not pending[p]]
        queue += [(_run_one, k, todo[k], stage, digests[k]) for k in _run_order(todo, papers, out_dir)]
        sections = _run_queue(queue, pending, results, loaded, stage, workers, bar)
    return {k: results[k] for k in loaded}, sections


def _run_order(todo, papers, out_dir):
    """The keys of the runs to do, paper by paper, the papers with the most runs first and
    each paper's runs longest first (:func:`_cost`).

    A paper's section is drawn when its last run is done; in this order it overlaps the
    next paper's runs, and what is left at the very end is the few short runs and the
    section of the paper with the fewest runs (a global longest-first order left the
    runs of paper A, short by their step count, and its 0.7 s section for last, one
    worker idle meanwhile).
    """
    by_paper = {p: sorted((k for k in todo if _paper_of(k) == p), key=lambda k: -_cost(k, todo[k], out_dir))
                for p in papers}
    return [k for p in sorted(papers, key=lambda p: -len(by_paper[p])) for k in by_paper[p]]


def _run_queue(queue, pending, results, loaded, stage, workers, bar):
    """Run the jobs of ``queue`` in a pool of ``workers`` processes (see
    :func:`_run_papers`); the runs' results go into ``results`` (and their count to
    ``bar``, a :class:`cosim.progress.Bar`); returns the sections."""
    sections, running = {}, set()
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("fork"), initializer=_worker_signals)
    try:
        while queue or running:
            while queue and len(running) < workers:
                running.add(pool.submit(_job, *queue.pop(0)))
            done, running = wait(running, return_when=FIRST_COMPLETED)
            for fut in done:
                name, value = _value(_outcome(fut))
                if name not in loaded:
                    sections[name] = value
                    continue
                results[name] = value
                bar.update(len(results))
                left = pending.get(_paper_of(name), set())
                left.discard(name)
                if not left and _paper_of(name) in pending:
                    p = _paper_of(name)
                    del pending[p]
                    queue.insert(0, (_section, p, stage, _of_paper(results, p)))
    except BaseException as exc:
        _drain(pool, running, isinstance(exc, KeyboardInterrupt))
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    return sections


def _of_paper(results, paper):
    return {k: r for k, r in results.items() if _paper_of(k) == paper}


# --- rows ----------------------------------------------------------------------------------

def rows_of(reproduction):
    """The claim rows of a parsed ``reproduction.json``: its ``rows`` (a bare list, the
    layout before the metadata, is its own rows)."""
    return reproduction["rows"] if isinstance(reproduction, dict) else reproduction


def _source_commit():
    """``git rev-parse HEAD`` of the source tree this module is in; ``None`` when it is not a
    git checkout (an installed package) or git is missing."""
    import subprocess

    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                             text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def _sha256(path):
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def run_metadata(loaded):
    """What a reproduction ran on: cosim version, source commit, UTC time, FMU hashes."""
    from datetime import datetime, timezone
    from importlib.metadata import PackageNotFoundError, version

    try:
        cosim_version = version("adrc-cosim")
    except PackageNotFoundError:
        cosim_version = None
    fmus = {}
    for scn in loaded.values():
        for comp in scn.components:
            fmus.setdefault(comp.fmu_path.name, _sha256(comp.fmu_path))
    return {"cosim_version": cosim_version, "commit": _source_commit(),
            "utc_time": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "fmu_sha256": dict(sorted(fmus.items()))}


def claim_rows(claims, metrics):
    """The rows of ``reproduction.json`` for ``claims`` on ``{scenario_key: metrics}``."""
    rows, values = [], {}
    for c in claims:
        value = clean_json(c.measure(metrics))
        ok = bool(c.holds(value, SimpleNamespace(claims=values, metrics=metrics)))
        values[c.id] = value
        status = c.status(ok)
        note = c.method
        if status == "differs":
            note += " Differs: " + (c.why_not or f"measured {_fmt(value)} against the rule {c.rule}.")
        elif status == "not comparable":
            note += " Not comparable: " + c.not_comparable
        elif status == "calibrated":
            note += " Calibrated: a model parameter was set from this number" + (
                f"; {c.why_not}" if c.why_not else ".")
        elif status == "implied":
            note += " Implied (follows without the simulation): " + c.implied_by
        if c.rule_changed:
            note += " Rule changed after its value was seen: " + c.rule_changed
        rows.append({"id": c.id, "statement": c.statement, "source": c.source, "paper": c.paper,
                     "measured": value, "unit": c.unit, "rule": c.rule, "kind": c.kind, "status": status,
                     "holds": ok, "scenario": f"scenarios/{c.scenario}", "note": note.strip()})
    return rows


def measured_rows_of(measured, metrics):
    """The rows of ``measured.json``: numbers the papers do not state."""
    return [{"id": m.id, "what": m.what, "measured": clean_json(m.measure(metrics)), "unit": m.unit,
             "scenario": f"scenarios/{m.scenario}", "method": m.method} for m in measured]


# --- the report ----------------------------------------------------------------------------

def _cell(text):
    return " ".join(str(text).split()).replace("|", "\\|")


def _sweep_sections(out_dir, papers, fmu_dir, workers, progress):
    """Run the shipped sweeps of the selected papers; their 'beyond the paper' sections."""
    from ..sweep.sweeps import load_sweep, run_sweep

    lines = []
    for path in sorted((SCENARIO_ROOT / "sweeps").glob("*.toml")):
        sweep = load_sweep(path, fmu_dir=fmu_dir)
        if not any(p.parent.name in papers for p in sweep.series.values()):
            continue
        rel = Path("sweeps") / sweep.name
        rows = run_sweep(sweep, out_dir / rel, workers=workers, fmu_dir=fmu_dir, progress=progress)
        lines += [f"## Beyond the paper: {sweep.description or sweep.name}", "",
                  f"Sweep `scenarios/sweeps/{path.name}`, {len(rows)} runs "
                  f"({sum(r['run_status'] != 'completed' for r in rows)} failed); "
                  f"summary in `{rel}/summary.csv`.", ""]
        cols = ["series", *[a.target for a in sweep.axes], *sweep.metrics]
        lines += ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        for r in rows:
            lines.append("| " + " | ".join(_fmt(r.get(c)) for c in cols) + " |")
        lines.append("")
        lines += [f"![{m}]({rel}/{m}.png)" for m in sweep.metrics] + [""]
    return lines


def _claims_table(rows):
    """The claims table (short cells) and, below it, one numbered note per row: the
    statement, the method and the reasons, which would make the cells paragraphs."""
    lines = ["| # | id | source | paper | measured | unit | rule | kind | status |",
             "|---|---|---|---|---|---|---|---|---|"]
    notes = ["", "Notes (one per row: the paper's statement, how it is measured, and why a row "
             "differs, is implied, calibrated or not comparable):", ""]
    for i, r in enumerate(rows, 1):
        status = r["status"] if r["status"] == "reproduced" else f"**{r['status']}**"
        lines.append(f"| {i} | `{r['id']}` | {_cell(r['source']) or '-'} | {_cell(_fmt(r['paper']))} | "
                     f"{_cell(_fmt(r['measured']))} | {r['unit']} | {_cell(r['rule'])} | "
                     f"{r.get('kind') or '-'} | {status} |")
        said = f"\u201c{' '.join(str(r['statement']).split())}\u201d " if r["statement"] else ""
        notes.append(f"{i}. `{r['id']}`: {said}{' '.join(r['note'].split())}")
    return lines + notes + [""]


def _measured_table(measured):
    if not measured:
        return []
    lines = ["## Measured, no paper value", "",
             "Numbers the papers do not state: not claims, nothing to reproduce.", "",
             "| # | id | what | measured | unit |", "|---|---|---|---|---|"]
    notes = ["", "How each is measured:", ""]
    for i, m in enumerate(measured, 1):
        lines.append(f"| {i} | `{m['id']}` | {_cell(m['what'])} | {_cell(_fmt(m['measured']))} | {m['unit']} |")
        notes.append(f"{i}. `{m['id']}`: {' '.join(m['method'].split())}")
    return lines + notes + [""]


def _write_report(out_dir, rows, measured, sections, extra=()):
    lines = [count_line(r["status"] for r in rows), "",
             "# Reproduction report", "",
             "Every claim of the papers that the project checks (the project's claims files: "
             "`cosim/reproduction/papers/*.py`), measured by `cosim reproduce`. Status: **reproduced** (the rule "
             "holds), **differs** (it does not; the note gives the reason, checked by a re-run), "
             "**calibrated** (a model parameter was set from this very number), **implied** (the value "
             "follows from the paper's own design without the simulation; the note names what it is "
             "derived from), **not comparable**. Kind: **numeric** (within the paper's one declared "
             "relative tolerance of its number, or of its bound), **qualitative** (a numeric rule "
             "declared before the value was computed; a rule changed after its value was seen says so "
             "in the note), **ranking** (an order or ratio, a row of its own).",
             "Plant parameters the papers omit were fixed before the controllers were compared. "
             "Where our plant is a stand-in (paper B) the paper's tuning procedure was applied on it, "
             "declared before it ran: that is the primary reading; the paper's gains are the literal "
             "reading.", ""]
    lines += _claims_table(rows) + _measured_table(measured)
    for section in sections:
        lines += section
    lines += list(extra)
    (Path(out_dir) / "report.md").write_text("\n".join(lines) + "\n")
