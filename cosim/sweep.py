"""Parameter sweeps: many runs of one or more scenarios, dispatched with dask.distributed.

A sweep file (TOML)::

    [sweep]
    name = "auv_hover_omega_o"                     # a file name: letters, digits, _.+-
    description = "Hover error against the LESO bandwidth"
    metrics = ["error_leso_on", "estimate_s"]      # metric names of the scenario(s)
    mode = "grid"                                  # "grid" (cartesian product) or "zip"

    [sweep.series]                                 # one line per series in the plots
    leso = "../auv/hover.toml"                     # scenario paths, relative to this file

    [[parameters]]
    target = "controller.omega_o"                  # component.variable (vectors: every element)
    values = [0.5, 1.0, 1.5, 2.0, 3.0]             # or
    # linspace = [start, stop, num]                #    num values from start to stop
    # random = { low = 0.5, high = 3.0, count = 8, seed = 1 }   # seeded uniform samples

    [[parameters]]                                 # optional: one more axis
    target = "plant.noise_seed"
    values = [1, 2, 3]

Everything is checked at load, before any run: the name and metric names (they become
file names), every target (a parameter, or an input no connection drives, of every
series' scenario), the type of the values, distinct values and targets, equal lengths for
``mode = "zip"``, and the size: at most :data:`MAX_RUNS` runs (series times the product
of the axis lengths, or times the common length for ``zip``), refused before the values
are generated.

Each run is (series, one value per parameter). Its id is a hash of what determines its
result: the bytes of the scenario file, the sha256 of every FMU the scenario's components
use, the series label and the values; its files go to ``OUT/runs/<id>/`` (as for
``cosim run``, plus ``sweep_run.json``). A run whose ``sweep_run.json`` says it completed
is skipped when the sweep is run again, so editing the scenario or rebuilding an FMU
redoes the runs it affects, and nothing else. A failed run is recorded with its error and
does not stop the sweep. At the end ``OUT/summary.csv`` (one row per run: id, series, the
values, the metrics, ``run_status``, ``run_error``), ``OUT/sweep.json`` (the counts of
completed, failed and interrupted runs) and ``OUT/<metric>.png`` (the metric against the
first parameter, one line per series and value of the other parameters) are written.

Runs go to a ``dask.distributed`` cluster: a ``LocalCluster`` of ``workers`` processes
(one thread each; at most one per core, see :func:`cap_workers`) by default, or the
scheduler at ``scheduler`` (``dask scheduler`` on one machine, ``dask worker
tcp://HOST:8786`` on each of the others; every worker needs this project installed and the
FMUs built). Each worker process loads an FMU once and reuses its instances across runs
(see ``cosim.master``). At most a few runs per worker thread are submitted at a time
(:data:`IN_FLIGHT_PER_THREAD`), so a sweep of a million runs costs no more memory on the
scheduler than one of a hundred.

Interrupting (SIGINT or SIGTERM to the sweep's process, or Ctrl-C to its process group)
stops the submission, cancels the runs in flight and shuts the cluster down; the worker
processes of a ``LocalCluster`` ignore SIGINT, so they print nothing. Every run whose
folder then holds a completed ``sweep_run.json`` counts as completed, the others as
interrupted; the summary is written with ``completed: false`` and
:class:`SweepInterrupted` is raised. A rerun does only what is missing.
"""
from __future__ import annotations

import contextlib
import csv
import hashlib
import itertools
import json
import math
import os
import queue
import re
import signal
import stat
import sys
import threading
import time
from concurrent.futures import CancelledError
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import CosimError, SweepInterrupted, SweepOptionError
from .outdir import OutputFolder
from .results import clean_json, write_json

_SWEEP_KEYS = {"name", "description", "metrics", "mode", "series"}
_PARAM_KEYS = {"target", "values", "linspace", "random"}
#: the most runs of one sweep (series times the product of the axis lengths)
MAX_RUNS = 1_000_000
#: hex digits of a run id (64 bits: no collision among MAX_RUNS runs in practice)
RUN_ID_CHARS = 16
#: columns of summary.csv that a metric name must not shadow
_SUMMARY_COLUMNS = ("run_id", "series", "run_status", "run_error")
#: runs submitted at a time per worker thread (and at least MIN_IN_FLIGHT)
IN_FLIGHT_PER_THREAD = 4
MIN_IN_FLIGHT = 8
#: how often the number of worker threads (and so the runs in flight) is looked up again
_REFRESH_IN_FLIGHT_S = 5.0
#: seconds to wait for a scheduler given with --scheduler
SCHEDULER_TIMEOUT_S = 5
#: seconds a LocalCluster is given to shut down
_CLOSE_TIMEOUT_S = 2
#: addresses accepted for --scheduler: SCHEME://HOST:PORT (HOST a name, IPv4 or [IPv6])
_SCHEDULER_RE = re.compile(r"^(tcp|tls|ws|wss)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9_.-]*):(\d{1,5})$")


@dataclass(frozen=True)
class Axis:
    """One swept parameter and its values."""

    target: str
    values: tuple


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep."""

    run_id: str
    series: str
    scenario: Path
    values: dict = field(hash=False)


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file: see the module docstring.

    ``series_keys`` maps each series label to the digest of its content (scenario bytes
    and FMUs), ``scenario_digests`` to the sha256 of its scenario file.
    """

    path: Path
    name: str
    description: str
    series: dict
    axes: tuple
    metrics: tuple
    mode: str
    series_keys: dict = field(default_factory=dict, hash=False)
    scenario_digests: dict = field(default_factory=dict, hash=False)

    def combinations(self):
        """The value tuples, one per run of a series, in a fixed order."""
        if self.mode == "zip":
            return zip(*(a.values for a in self.axes))
        return itertools.product(*(a.values for a in self.axes))

    def runs(self):
        """Every run, in a fixed order."""
        out = []
        for label, scenario in self.series.items():
            content = self.series_keys[label]
            for combo in self.combinations():
                values = {a.target: v for a, v in zip(self.axes, combo)}
                out.append(RunSpec(run_id(content, label, values), label, scenario, values))
        return out


def run_id(content_key, label, values):
    """The id of a run: a hash of its series' content key, its label and its values."""
    key = json.dumps([content_key, label, values], sort_keys=True)
    return hashlib.sha256(key.encode()).hexdigest()[:RUN_ID_CHARS]


# --- content digests ------------------------------------------------------------------

_FILE_DIGESTS = {}


def file_digest(path):
    """The sha256 (hex) of a file, cached per (path, mtime_ns, size) in this process."""
    path = Path(path).resolve()
    st = os.stat(path)
    key = (str(path), st.st_mtime_ns, st.st_size)
    if key not in _FILE_DIGESTS:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        _FILE_DIGESTS[key] = h.hexdigest()
    return _FILE_DIGESTS[key]


def content_key(scenario_bytes, scenario):
    """What a run's result depends on, besides its values: the scenario file's bytes and
    every FMU its components use (sha256 of each ``.fmu``)."""
    doc = {"scenario": hashlib.sha256(scenario_bytes).hexdigest(),
           "fmus": {c.name: file_digest(c.fmu_path) for c in scenario.components}}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


# --- loading --------------------------------------------------------------------------

def _axis_length_limit(n_series, lengths, mode):
    """The most values the next axis may have so that the sweep stays within MAX_RUNS."""
    if mode == "zip":
        return MAX_RUNS // n_series, f"{n_series} series"
    others = " x ".join(str(n) for n in lengths)
    return (MAX_RUNS // (n_series * math.prod(lengths)),
            f"{n_series} series" + (f" x {others} values of the axes before" if lengths else ""))


def _check_count(n, limit, why, key, chk):
    if n > limit:
        chk.fail(key, f"expected at most {limit} values (a sweep has at most {MAX_RUNS} runs: "
                      f"{why} x this axis), got {n}")


def _axis_values(p, key, chk, limit, why):
    """The values of one ``[[parameters]]`` table, refused before they are generated when
    there would be more than ``limit`` of them."""
    given = [k for k in ("values", "linspace", "random") if k in p]
    if len(given) != 1:
        chk.fail(key, "expected exactly one of values, linspace, random")
    kind = given[0]
    if kind == "values":
        vals = p["values"]
        if not isinstance(vals, list) or not vals:
            chk.fail(f"{key}.values", "expected a non-empty list")
        _check_count(len(vals), limit, why, f"{key}.values", chk)
        for j, v in enumerate(vals):
            if isinstance(v, (dict, list)):
                chk.fail(f"{key}.values[{j}]", f"expected a number, boolean or string, got {v!r}")
        return tuple(vals)
    if kind == "linspace":
        ls = p["linspace"]
        if not (isinstance(ls, list) and len(ls) == 3):
            chk.fail(f"{key}.linspace", "expected [start, stop, num]")
        a, b = chk.number(ls[0], f"{key}.linspace"), chk.number(ls[1], f"{key}.linspace")
        n = chk.integer(ls[2], f"{key}.linspace", minimum=1)
        _check_count(n, limit, why, f"{key}.linspace", chk)
        return tuple(float(v) for v in np.linspace(a, b, n))
    r = chk.table(p["random"], f"{key}.random")
    chk.keys(r, {"low", "high", "count", "seed"}, f"{key}.random", required=("low", "high", "count", "seed"))
    lo, hi = chk.number(r["low"], f"{key}.random.low"), chk.number(r["high"], f"{key}.random.high")
    if hi <= lo:
        chk.fail(f"{key}.random.high", f"expected high > low ({lo:g}), got {hi:g}")
    n = chk.integer(r["count"], f"{key}.random.count", minimum=1)
    _check_count(n, limit, why, f"{key}.random.count", chk)
    seed = chk.integer(r["seed"], f"{key}.random.seed", minimum=0)
    return tuple(float(v) for v in np.random.default_rng(seed).uniform(lo, hi, n))


def _check_distinct(axes, mode, kinds, chk):
    """Two equal runs in one series would share an id: refuse repeated values or targets."""
    seen = {}
    for i, a in enumerate(axes):
        if a.target in seen:
            chk.fail(f"parameters[{i}].target", f"expected each target once, '{a.target}' is also "
                                                f"parameters[{seen[a.target]}].target")
        seen[a.target] = i
    if mode == "zip":
        if len({len(a.values) for a in axes}) > 1:
            chk.fail("parameters", "expected the same number of values on every axis for mode = zip, "
                                   f"got {', '.join(str(len(a.values)) for a in axes)}")
        first = {}
        for j, combo in enumerate(zip(*(a.values for a in axes))):
            if combo in first:
                chk.fail("parameters", f"expected distinct runs for mode = zip, values number "
                                       f"{first[combo] + 1} and {j + 1} are the same: {list(combo)}")
            first[combo] = j
        return
    for i, a in enumerate(axes):
        first = {}
        for j, v in enumerate(a.values):
            if v in first:
                where = f"parameters[{i}].{kinds[i]}" + (f"[{j}]" if kinds[i] == "values" else "")
                chk.fail(where, f"expected distinct values, {v!r} is also value number {first[v] + 1}")
            first[v] = j


def _sweep_header(sw, path, chk):
    """name, description, mode and metrics of the ``[sweep]`` table."""
    name = chk.path_name(sw.get("name", path.stem), "sweep.name")
    description = chk.string(sw.get("description", ""), "sweep.description")
    mode = chk.string(sw.get("mode", "grid"), "sweep.mode")
    if mode not in ("grid", "zip"):
        chk.fail("sweep.mode", f"expected grid or zip, got {mode!r}")
    metrics = tuple(chk.string_list(sw["metrics"], "sweep.metrics"))
    if not metrics:
        chk.fail("sweep.metrics", "expected at least one metric name")
    for i, m in enumerate(metrics):
        chk.path_name(m, f"sweep.metrics[{i}]")  # <metric>.png
        if m in metrics[:i]:
            chk.fail(f"sweep.metrics[{i}]", f"expected distinct metric names, {m!r} is listed twice")
        if m in _SUMMARY_COLUMNS:
            chk.fail(f"sweep.metrics[{i}]", f"expected a name other than the summary.csv columns "
                                            f"{', '.join(_SUMMARY_COLUMNS)}, got {m!r}")
    return name, description, mode, metrics


def _series_paths(table, path, chk):
    """label -> scenario path; every path must name a regular file."""
    series = {}
    for label, rel in chk.table(table, "sweep.series").items():
        key = f"sweep.series.{label}"
        p = Path(chk.string(rel, key))
        p = p if p.is_absolute() else (path.parent / p)
        try:
            st = os.stat(p)
        except (OSError, ValueError):
            chk.fail(key, f"scenario file not found: {p}")
        if not stat.S_ISREG(st.st_mode):
            chk.fail(key, f"expected a scenario file, {p} is not a regular file")
        series[label] = p
    if not series:
        chk.fail("sweep.series", "expected at least one scenario")
    return series


def _axes(params, n_series, mode, chk):
    """The axes of the ``[[parameters]]`` tables and the key their values came from."""
    if not isinstance(params, list) or not params:
        chk.fail("parameters", "expected an array of tables [[parameters]]")
    axes, kinds = [], []
    for i, p in enumerate(params):
        key = f"parameters[{i}]"
        chk.table(p, key)
        chk.keys(p, _PARAM_KEYS, key, required=("target",))
        target = chk.string(p["target"], f"{key}.target")
        limit, why = _axis_length_limit(n_series, [len(a.values) for a in axes], mode)
        axes.append(Axis(target, _axis_values(p, key, chk, limit, why)))
        kinds.append(next(k for k in ("values", "linspace", "random") if k in p))
    return axes, kinds


def _check_target(scn, axis, key, chk):
    """The target is a parameter, or an input that no connection drives, of ``scn``."""
    from .scenario import _split_ref

    comps = {c.name: (None, c.variables) for c in scn.components}
    comp, elems = _split_ref(axis.target, comps, chk, key)
    driven = {(c.dst, c.dst_var): f"{c.src}.{c.src_var}" for c in scn.connections}
    for el in elems:
        var = comps[comp][1][el]
        if var.causality not in ("parameter", "input"):
            chk.fail(key, f"expected a parameter or an input of {scn.path.name}, "
                          f"'{comp}.{el}' is {var.causality}")
        if (comp, el) in driven:
            chk.fail(key, f"expected a parameter or an unconnected input of {scn.path.name}, "
                          f"'{comp}.{el}' is driven by {driven[(comp, el)]} (sweeping it has no effect)")


def _representatives(values):
    """Indices of values whose check stands for all: the first of each type (and of the
    non-finite floats), the smallest and the largest number."""
    picked = {}
    for j, v in enumerate(values):
        kind = (type(v), isinstance(v, float) and not math.isfinite(v))
        picked.setdefault(kind, j)
    numbers = [j for j, v in enumerate(values) if isinstance(v, (int, float)) and not isinstance(v, bool)
               and math.isfinite(v)]
    if numbers:
        picked["min"] = min(numbers, key=lambda j: values[j])
        picked["max"] = max(numbers, key=lambda j: values[j])
    return sorted(set(picked.values()))


def _check_values(scn, axis, key, chk):
    """Every value of ``axis`` has the target's type (checked on representatives)."""
    from .errors import ScenarioError
    from .scenario import with_values

    for j in _representatives(axis.values):
        where = f"{key}[{j}]" if key.endswith(".values") else key
        try:
            with_values(scn, {axis.target: axis.values[j]}, source=chk.path, key=where)
        except ScenarioError as exc:
            chk.fail(where, f"{exc.expected} (for {axis.target})")


def _check_series(scn_path, metrics, axes, kinds, chk, fmu_dir):
    """Load one series' scenario, check the metrics and axes against it.

    Returns
    -------
    (str, str)
        The sha256 of the scenario file and the series' content key.
    """
    from .scenario import _Checker, load_scenario, read_input_file

    raw = read_input_file(scn_path, _Checker(scn_path), "scenario")
    scn = load_scenario(scn_path, fmu_dir=fmu_dir)
    known = {m["name"] for m in scn.metrics}
    for m in metrics:
        if m not in known:
            chk.fail("sweep.metrics", f"metric '{m}' is not computed by {scn_path.name} "
                                      f"(it has: {', '.join(sorted(known)) or 'no [[metrics]]'})")
    for i, (a, kind) in enumerate(zip(axes, kinds)):
        _check_target(scn, a, f"parameters[{i}].target", chk)
        _check_values(scn, a, f"parameters[{i}].{kind}", chk)
    return hashlib.sha256(raw).hexdigest(), content_key(raw, scn)


def load_sweep(path, *, fmu_dir=None):
    """Read and check a sweep file; every run's scenario, target and values are checked too.

    Raises
    ------
    ScenarioError
        On the first problem, naming the file and the key.
    """
    from .scenario import _Checker, parse_toml, read_input_file

    path = Path(path)
    chk = _Checker(path)
    doc = parse_toml(read_input_file(path, chk, "sweep"), chk)
    chk.keys(doc, {"sweep", "parameters"}, "", required=("sweep", "parameters"))
    sw = chk.table(doc["sweep"], "sweep")
    chk.keys(sw, _SWEEP_KEYS, "sweep", required=("series", "metrics"))
    name, description, mode, metrics = _sweep_header(sw, path, chk)
    series = _series_paths(sw["series"], path, chk)
    axes, kinds = _axes(doc["parameters"], len(series), mode, chk)
    _check_distinct(axes, mode, kinds, chk)
    keys, digests = {}, {}
    for label, scn_path in series.items():
        digests[label], keys[label] = _check_series(scn_path, metrics, axes, kinds, chk, fmu_dir)
    return Sweep(path, name, description, series, tuple(axes), metrics, mode, keys, digests)


# --- one run, on a worker -------------------------------------------------------------

_SCENARIO_CACHE = {}
def _scenario_for(scenario_path, fmu_dir, scenario_sha256):
    """The scenario, read once per worker process and content (a long-lived worker of a
    remote cluster sees the edited file, not its cached copy).

    Raises
    ------
    CosimError
        The file's content is not the one the sweep was loaded with.
    """
    from .scenario import load_scenario

    key = (str(scenario_path), str(fmu_dir), scenario_sha256)
    if key not in _SCENARIO_CACHE:
        if scenario_sha256 is not None:
            with open(scenario_path, "rb") as f:
                if hashlib.sha256(f.read()).hexdigest() != scenario_sha256:
                    raise CosimError(f"{scenario_path}: the scenario file changed since the sweep "
                                     "was loaded (or differs on this worker); run the sweep again")
        _SCENARIO_CACHE[key] = load_scenario(scenario_path, fmu_dir=fmu_dir)
    return _SCENARIO_CACHE[key]


def run_one(scenario_path, values, out_dir, fmu_dir=None, scenario_sha256=None):
    """Run one sweep point; returns a JSON-able record (never raises for a run's fault).

    Used as the dask task: the scenario is read once per worker process and content.

    Parameters
    ----------
    scenario_sha256 : str, optional
        The sha256 of the scenario file the sweep was loaded with; a different file is a
        failed run.
    """
    from .master import run
    from .scenario import with_values

    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    record = {"status": "failed", "metrics": {}, "error": None, "wall_s": None}
    try:
        scn = with_values(_scenario_for(scenario_path, fmu_dir, scenario_sha256), values)
        res = run(scn, out_dir=out_dir, figures=False, keep_signals=False)
        record.update(status="completed", metrics=clean_json(res.metrics))
    except CosimError as exc:
        record["error"] = str(exc)
    except Exception as exc:  # a bug must not stop the sweep: record it
        record["error"] = f"{type(exc).__name__}: {exc}"
    record["wall_s"] = round(time.perf_counter() - t0, 4)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_json(out_dir / "sweep_run.json", {**record, "values": values, "scenario": str(scenario_path)})
    return record


def _done(run_dir):
    """The record of a run completed on disk (``sweep_run.json`` says so), else None."""
    try:
        rec = json.loads((Path(run_dir) / "sweep_run.json").read_text())
    except (OSError, ValueError):
        return None
    return rec if isinstance(rec, dict) and rec.get("status") == "completed" else None


def _interrupted(why="sweep interrupted before this run finished"):
    return {"status": "interrupted", "metrics": {}, "wall_s": None, "error": why}


class _Progress:
    def __init__(self, total, enabled):
        self.total, self.done = total, 0
        self.enabled = enabled and sys.stderr.isatty()

    def tick(self):
        self.done += 1
        if self.enabled:
            bar = "#" * int(30 * self.done / max(1, self.total))
            sys.stderr.write(f"\r[{bar:<30}] {self.done}/{self.total} runs")
            sys.stderr.flush()

    def close(self):
        if self.enabled:
            sys.stderr.write("\n")


# --- options --------------------------------------------------------------------------

def core_count():
    """The cores this process may run on (its CPU affinity, else ``os.cpu_count()``)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def check_workers(workers):
    """``workers`` if it is a positive integer, else a :class:`SweepOptionError`."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise SweepOptionError(f"--workers: expected a positive integer, got {workers!r}")
    return workers


def parse_workers(text):
    """``--workers`` as typed on the command line: a positive integer (one-line error else)."""
    try:
        workers = int(text, 10)
    except (TypeError, ValueError):
        raise SweepOptionError(f"--workers: expected a positive integer, got {text!r}") from None
    return check_workers(workers)


def cap_workers(workers, scheduler=None, cores=None):
    """The worker processes to start on this machine, and a note when that is fewer.

    A ``LocalCluster`` gets at most one worker per core (more only add memory: each
    worker is a process with the FMUs loaded); with ``scheduler`` nothing is started here
    and ``workers`` is returned unchanged.

    Returns
    -------
    (int, str or None)
    """
    workers = check_workers(workers)
    if scheduler:
        return workers, None
    cores = cores or core_count()
    if workers <= cores:
        return workers, None
    return cores, (f"--workers {workers} capped at {cores} (the number of cores); "
                   "use --scheduler for more")


def check_scheduler(address):
    """``address`` if it has the form ``SCHEME://HOST:PORT`` (tcp, tls, ws, wss), else a
    :class:`SweepOptionError`; None stays None."""
    if address is None:
        return None
    m = _SCHEDULER_RE.fullmatch(address) if isinstance(address, str) else None
    if m is None or not 1 <= int(m.group(3)) <= 65535:
        raise SweepOptionError(f"--scheduler: expected an address tcp://HOST:PORT (or tls://, ws://, "
                               f"wss://), got {address!r}")
    return address


def prepare_out_dir(out_dir):
    """Check ``out_dir`` and ``out_dir/runs``: a path that is not a folder is bad input."""
    out_dir = Path(out_dir)
    for p in (out_dir, out_dir / "runs"):
        try:
            is_file = p.exists() and not p.is_dir()
        except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the path
            raise SweepOptionError(f"--out: expected a folder, cannot use {str(p)!r} ({exc})") from None
        if is_file:
            raise SweepOptionError(f"--out: expected a folder, {p} is a file")
    return out_dir


def summary_files(sweep):
    """The files a sweep writes at the top of its folder (its runs go to ``runs/<id>/``)."""
    return ["summary.csv", "sweep.json", *[f"{m}.png" for m in sweep.metrics]]


# --- the cluster ----------------------------------------------------------------------

@contextlib.contextmanager
def _sigint_ignored_in_children():
    """SIGINT ignored while the worker processes are spawned: they inherit ``SIG_IGN``
    (Python keeps an ignored SIGINT at start-up, and the ``asyncio.Runner`` of a dask worker
    process only replaces Python's default handler), so Ctrl-C at the terminal stops only
    the sweep's own process (where the nannies live), which shuts the workers down. A
    SIGINT to this process is lost for these moments (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _start_local_cluster(workers):
    from dask.distributed import LocalCluster

    try:
        with _sigint_ignored_in_children():
            return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                dashboard_address=":0", silence_logs=50)  # ":0": a free port (None meant 8787)
    except Exception as exc:
        raise CosimError(f"cannot start a dask LocalCluster of {workers} workers: "
                         f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}") from None


def _connect(scheduler, workers):
    """(client, cluster): a client of the scheduler at ``scheduler`` (cluster None), or of a
    new ``LocalCluster`` of ``workers`` processes."""
    from dask.distributed import Client

    if not scheduler:
        cluster = _start_local_cluster(workers)
        try:
            return Client(cluster), cluster
        except Exception as exc:
            _close_cluster(None, cluster)
            raise CosimError(f"cannot connect to the dask LocalCluster: {type(exc).__name__}: {exc}") from None
    try:
        return Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S}s"), None
    except ValueError as exc:  # an address dask cannot parse
        raise SweepOptionError(f"--scheduler: expected a dask scheduler address, got {scheduler!r} "
                               f"({str(exc).splitlines()[0]})") from None
    except Exception as exc:
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise CosimError(f"--scheduler: cannot connect to {scheduler} within {SCHEDULER_TIMEOUT_S} s "
                         f"({detail})") from None


def _close_cluster(client, cluster):
    """Close the client and the LocalCluster (if any), then kill a worker process that
    outlived the close (one busy in a long run): after this nothing writes into the sweep's
    folder, so the counts read from disk are final. Errors while closing are ignored."""
    import psutil  # a dependency of distributed

    if client is not None:
        with contextlib.suppress(Exception):
            client.close()
    if cluster is None:
        return
    procs = []
    with contextlib.suppress(Exception):
        procs = [psutil.Process(w.pid) for w in list(cluster.workers.values()) if w.pid]
    with contextlib.suppress(Exception):
        cluster.close(timeout=_CLOSE_TIMEOUT_S)
    for proc in procs:  # psutil checks the pid was not reused
        with contextlib.suppress(psutil.Error):
            proc.kill()
    with contextlib.suppress(Exception):
        psutil.wait_procs(procs, timeout=_CLOSE_TIMEOUT_S)


def _in_flight_limit(client):
    try:
        threads = sum(client.nthreads().values())
    except Exception:
        threads = 0
    return max(MIN_IN_FLIGHT, IN_FLIGHT_PER_THREAD * threads)


class _StopSignals:
    """While a sweep runs: SIGINT and SIGTERM record a stop request and wake the collector,
    instead of raising ``KeyboardInterrupt`` somewhere in dask's client (main thread only;
    the previous handlers are restored on exit)."""

    def __init__(self, wake):
        self.signum = None
        self._wake = wake
        self._old = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for s in (signal.SIGINT, signal.SIGTERM):
                self._old[s] = signal.signal(s, self._handle)
        return self

    def _handle(self, signum, frame):
        if self.signum is None:
            self.signum = signum
            self._wake()

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)
        return False

    @property
    def requested(self):
        return self.signum is not None


class _LostScheduler(Exception):
    """dask cancelled a run the sweep did not cancel: the scheduler connection is gone."""


_WAKE = object()


class _Collector:
    """Submit the runs a few at a time, collect their records, stop on request."""

    def __init__(self, sweep, todo, out_dir, fmu_dir, records, bar):
        self.client, self.sweep, self.out_dir, self.fmu_dir = None, sweep, out_dir, fmu_dir
        self.records, self.bar = records, bar
        self.pending = iter(todo)
        self.exhausted = not todo
        self.in_flight = {}
        self.done = queue.SimpleQueue()  # finished futures (and _WAKE), put from other threads

    def wake(self):
        """Wake the collector (callable from a signal handler: SimpleQueue.put is reentrant)."""
        self.done.put(_WAKE)

    def _submit_one(self):
        r = next(self.pending, None)
        if r is None:
            self.exhausted = True
            return False
        fut = self.client.submit(run_one, str(r.scenario), r.values, str(self.out_dir / "runs" / r.run_id),
                                 self.fmu_dir, self.sweep.scenario_digests.get(r.series),
                                 key=f"run-{r.run_id}", pure=False)
        self.in_flight[fut] = r
        fut.add_done_callback(self.done.put)
        return True

    def _fill(self, limit):
        while len(self.in_flight) < limit and self._submit_one():
            pass

    def _record(self, fut):
        """The run's record; raises :class:`_LostScheduler` for a run dask cancelled."""
        if fut.status == "cancelled":
            raise _LostScheduler(f"dask cancelled run {fut.key} (the connection to the scheduler was lost?)")
        try:
            return fut.result()
        except CancelledError:
            raise _LostScheduler(f"dask cancelled run {fut.key} (the connection to the scheduler was lost?)") \
                from None
        except Exception as exc:  # a worker died twice, or the task could not run
            return {"status": "failed", "metrics": {}, "wall_s": None,
                    "error": f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"}

    def run(self, client, stop):
        """Collect every run on ``client``, or stop early when ``stop.requested`` (runs in
        flight are cancelled); True if every run was collected.

        Raises
        ------
        _LostScheduler
            dask cancelled a run itself.
        """
        self.client = client
        limit, refreshed = _in_flight_limit(client), time.monotonic()
        if not stop.requested:
            self._fill(limit)
        try:
            while self.in_flight and not stop.requested:
                try:
                    fut = self.done.get(timeout=1.0)
                except queue.Empty:
                    continue
                if fut is _WAKE or fut not in self.in_flight or stop.requested:
                    continue
                r = self.in_flight.pop(fut)
                self.records[r.run_id] = self._record(fut)
                self.bar.tick()
                if time.monotonic() - refreshed > _REFRESH_IN_FLIGHT_S:
                    limit, refreshed = _in_flight_limit(self.client), time.monotonic()
                self._fill(limit)
        finally:
            if self.in_flight:
                with contextlib.suppress(Exception):
                    self.client.cancel(list(self.in_flight), force=True)
        return self.exhausted and not self.in_flight


# --- the sweep ------------------------------------------------------------------------

def status_counts(rows):
    """``{"completed": n, "failed": n, "interrupted": n}`` of summary rows."""
    counts = {"completed": 0, "failed": 0, "interrupted": 0}
    for r in rows:
        counts[r["run_status"] if r["run_status"] in counts else "failed"] += 1
    return counts


def _from_disk(runs, out_dir, records):
    """Every run whose folder holds a completed ``sweep_run.json`` is completed (also one
    whose result dask could not deliver); a run without a record is interrupted. After an
    interruption the workers are gone by now, so this is what a rerun will find."""
    for r in runs:
        rec = records.get(r.run_id)
        if rec is None or rec.get("status") != "completed":
            records[r.run_id] = _done(out_dir / "runs" / r.run_id) or rec or _interrupted()


def run_sweep(sweep, out_dir, *, workers=1, scheduler=None, fmu_dir=None, progress=False, log=None):
    """Run every point of ``sweep`` not yet complete under ``out_dir``; write the summary.

    Parameters
    ----------
    sweep : Sweep or path
    workers : int
        Worker processes of the ``LocalCluster`` (ignored with ``scheduler``); at most
        one per core (:func:`cap_workers`) and one per run to do.
    scheduler : str, optional
        Address of a running dask scheduler, e.g. ``tcp://10.0.0.5:8786``.
    log : callable, optional
        Called with a one-line note (e.g. when ``workers`` is capped).

    Returns
    -------
    list of dict
        The summary rows (as in ``summary.csv``).

    Raises
    ------
    SweepOptionError
        A bad ``workers``, ``scheduler`` or ``out_dir`` (exit code 2).
    CosimError
        No connection to the scheduler, or it was lost (exit code 1).
    SweepInterrupted
        SIGINT or SIGTERM stopped the sweep; the summary is written.
    """
    from .build import default_fmu_dir

    workers, note = cap_workers(workers, check_scheduler(scheduler))
    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, fmu_dir=fmu_dir)
    out_dir = prepare_out_dir(out_dir)
    # the folder is locked for the sweep and its summary staged; the runs go straight to
    # OUT/runs/<id>/ (each a run folder of its own), where a rerun finds them
    with OutputFolder(out_dir, kind="sweep", expected=summary_files(sweep)) as folder:
        return _run_sweep(sweep, folder, workers, note, scheduler,
                          str(Path(fmu_dir or default_fmu_dir()).resolve()), progress, log)


def _run_sweep(sweep, folder, workers, note, scheduler, fmu_dir, progress, log):
    """:func:`run_sweep` once its arguments are checked and its :class:`OutputFolder` is
    locked: runs under ``folder.path``, summary into ``folder.staging``."""
    out_dir = folder.path
    runs = sweep.runs()
    records = {}
    for r in runs:
        rec = _done(out_dir / "runs" / r.run_id)
        if rec is not None:
            records[r.run_id] = {**rec, "skipped": True}
    todo = [r for r in runs if r.run_id not in records]
    bar = _Progress(len(runs), progress)
    for _ in records:
        bar.tick()
    used = None if scheduler else min(workers, len(todo))
    if note and log is not None and todo:
        log(note)
    collector = _Collector(sweep, todo, out_dir, fmu_dir, records, bar)
    # dask's log lines stay off stderr until the cluster is shut down (also while the
    # summary is written and the cluster closes in the background)
    with _StopSignals(collector.wake) as stop, _quiet_dask_logging():
        closer, lost = _run_on_cluster(collector, scheduler, used, stop) if todo else (None, None)
        interrupted = stop.requested  # a signal from here on does not stop the summary
        bar.close()
        _from_disk(runs, out_dir, records)
        rows = _summary_rows(sweep, runs, records)
        _write_summary(sweep, folder.staging, rows, completed=not interrupted and lost is None,
                       workers=used, scheduler=scheduler)
        if closer is not None:
            closer.join()
    if lost is not None:
        c = status_counts(rows)
        raise CosimError(f"sweep stopped: {lost}; {c['completed']} of {len(rows)} runs completed, "
                         "a rerun does the rest")
    if interrupted:
        raise SweepInterrupted(rows)
    return rows


def _run_on_cluster(collector, scheduler, workers, stop):
    """Collect the runs on a new LocalCluster of ``workers`` or on ``scheduler``.

    Returns
    -------
    (threading.Thread, str or None)
        The thread that shuts the cluster down (already joined unless every run was
        collected: the summary may then be written meanwhile), and why dask gave up on
        the runs, if it did.
    """
    from .plots import preload_in_background

    preload_in_background()  # the summary plots need it; the main process waits anyway
    client, cluster = _connect(scheduler, workers)
    finished, lost = False, None
    try:
        finished = collector.run(client, stop)
    except _LostScheduler as exc:
        lost = str(exc)
    finally:
        closer = threading.Thread(target=_close_cluster, args=(client, cluster), daemon=True)
        closer.start()
        if not finished:  # the counts come from disk: the workers must be gone first
            closer.join()
    return closer, lost


@contextlib.contextmanager
def _quiet_dask_logging():
    """dask's log records (with tracebacks, e.g. when the scheduler goes away) kept off
    stderr while the sweep runs: what matters is reported in one line by the sweep."""
    import logging

    import distributed  # noqa: F401 - sets up dask's loggers and handlers

    quieted = []
    loggers = [logging.getLogger(name) for name in list(logging.root.manager.loggerDict)
               if name == "distributed" or name.startswith("distributed.")]
    for logger in loggers:
        for handler in logger.handlers:
            if isinstance(handler, logging.StreamHandler) and handler.level < logging.CRITICAL:
                quieted.append((handler, handler.level))
                handler.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for handler, level in quieted:
            handler.setLevel(level)


def _summary_rows(sweep, runs, records):
    rows = []
    for r in runs:
        rec = records[r.run_id]
        row = {"run_id": r.run_id, "series": r.series}
        for a in sweep.axes:
            row[a.target] = r.values[a.target]
        for m in sweep.metrics:
            row[m] = rec.get("metrics", {}).get(m)
        row["run_status"] = rec.get("status")
        row["run_error"] = rec.get("error") or ""
        rows.append(row)
    return rows


def _write_summary(sweep, out_dir, rows, completed=True, workers=None, scheduler=None):
    out_dir.mkdir(parents=True, exist_ok=True)
    cols = list(rows[0]) if rows else []
    tmp = out_dir / "summary.csv.tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for row in rows:
            w.writerow({k: ("" if v is None else (json.dumps(v) if isinstance(v, list) else v))
                        for k, v in row.items()})
    tmp.replace(out_dir / "summary.csv")
    counts = status_counts(rows)
    write_json(out_dir / "sweep.json", {"name": sweep.name, "file": str(sweep.path),
                                        "runs": len(rows), "completed": completed,
                                        "completed_runs": counts["completed"],
                                        "failed": counts["failed"],
                                        "interrupted": counts["interrupted"],
                                        "workers": workers, "scheduler": scheduler})
    if completed:
        plot_summary(sweep, rows, out_dir)


def plot_summary(sweep, rows, out_dir):
    """``<metric>.png`` for each metric: against the first parameter, a line per series
    (and per element, for a metric whose value is a list); log scale when all values > 0."""
    from .plots import quiet_drawing

    with quiet_drawing():
        return _plot_summary(sweep, rows, out_dir)


def _plot_summary(sweep, rows, out_dir):
    from .plots import _mpl

    plt = _mpl()
    x_axis = sweep.axes[0].target
    others = [a.target for a in sweep.axes[1:]]
    xpos, ticks = _x_positions([r[x_axis] for r in rows])
    paths = []
    for m in sweep.metrics:
        fig, ax = plt.subplots(figsize=(7, 3.6))
        groups = {}
        for r in rows:
            label = r["series"] + "".join(f", {o}={r[o]}" for o in others)
            groups.setdefault(label, []).append(r)
        for label, rs in groups.items():
            width = max((len(r[m]) for r in rs if isinstance(r[m], list)), default=0)
            parts = [(None, label)] if width == 0 else [(i, f"{label} [{i + 1}]") for i in range(width)]
            for i, lab in parts:
                pts = sorted((xpos(r[x_axis]), r[m] if i is None else r[m][i]) for r in rs
                             if (isinstance(r[m], (int, float)) if i is None else isinstance(r[m], list)))
                if pts:
                    ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=lab)
        if ticks:
            ax.set_xticks(list(ticks.values()), list(ticks))
        ax.set_xlabel(x_axis)
        ax.set_ylabel(m)
        ys = [y for line in ax.get_lines() for y in line.get_ydata()]
        if ys and min(ys) > 0 and max(ys) / min(ys) > 100:
            ax.set_yscale("log")
        ax.set_title(f"{sweep.name}: {m}", fontsize=10)
        ax.grid(True, linewidth=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        p = Path(out_dir) / f"{m}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


def _x_positions(values):
    """How to place the first parameter's values on the x axis: numbers (and booleans) as
    they are, anything else (strings) in order of appearance, with tick labels.

    Returns
    -------
    (callable, dict)
        value -> x, and the tick labels {label: x} (empty for numbers).
    """
    if all(isinstance(v, (int, float)) for v in values):
        return float, {}
    ticks = {label: i for i, label in enumerate(dict.fromkeys(str(v) for v in values))}
    return (lambda v: ticks[str(v)]), ticks
