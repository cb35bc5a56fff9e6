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
is reused (not run again) when the sweep is run again, so editing the scenario or
rebuilding an FMU redoes the runs it affects, and nothing else. A failed run is recorded
with its error and does not stop the sweep. At the end ``OUT/summary.csv`` (one row per
run: id, series, the values, the metrics, ``run_status``, ``run_error``), ``OUT/sweep.json``
(the counts, read from the run folders, and what happened: runs reused, workers lost and
refused) and ``OUT/<metric>.png`` (the metric against the first parameter, one line per
series and value of the other parameters; for at most :data:`PLOT_MAX_RUNS` runs) are
written.

Runs go to a ``dask.distributed`` cluster: a ``LocalCluster`` of ``workers`` processes
(one thread each; at most one per core, see :func:`cap_workers`) by default, or the
scheduler at ``scheduler`` (``dask scheduler`` on one machine, ``dask worker
tcp://HOST:8786`` on each of the others). The machines share nothing but the scheduler
(:mod:`cosim.sweep.worker`): every path is resolved here, a run's inputs travel with it
(the scenario as loaded here, the FMUs' bytes scattered once per sha256 and cached by each
worker in its own folder), its results come back and are written here under ``OUT``. A
worker needs this project's cosim (the same version and sources: each new worker is
checked with ``client.run`` before it gets a run, and refused in one line otherwise); the
scheduler needs only dask (a run's task is ``operator.call`` of ``run_point`` found by
name on the worker). The run list is generated as it is consumed, and at most a few runs
per usable worker thread are in flight (:data:`IN_FLIGHT_PER_THREAD`); nothing is kept
per run in memory, so a sweep of a million runs starts at once and costs no more memory
than one of a hundred. When no worker can take runs for
:attr:`SweepSettings.worker_wait_s` (none connected, all refused, all lost) the sweep
stops with one line; so does a lost scheduler. The counts then come from the run folders.

Interrupting (SIGINT or SIGTERM to the sweep's process, or Ctrl-C to its process group)
stops the submission, cancels the runs in flight and shuts the cluster down; the worker
processes of a ``LocalCluster`` ignore SIGINT, so they print nothing. Every run whose
folder then holds a completed ``sweep_run.json`` counts as completed, the others as
interrupted; the summary is written with ``completed: false`` and
:class:`SweepInterrupted` is raised. A rerun does only what is missing.
"""
from __future__ import annotations

import collections
import contextlib
import csv
import dataclasses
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

from ..digests import file_sha256
from ..errors import CosimError, SweepInterrupted, SweepOptionError
from ..outputs.outdir import OutputFolder
from ..outputs.results import write_json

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
    and FMUs), ``scenario_digests`` to the sha256 of its scenario file, ``scenarios`` to
    the scenario as loaded (what a worker runs) and ``fmu_sha256`` to ``{component:
    sha256 of its FMU}``.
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
    scenarios: dict = field(default_factory=dict, hash=False, repr=False)
    fmu_sha256: dict = field(default_factory=dict, hash=False)

    @property
    def n_runs(self):
        """The number of runs (series times the axis lengths' product, or their common
        length for ``zip``), without listing them."""
        lengths = [len(a.values) for a in self.axes]
        per_series = (lengths[0] if lengths else 0) if self.mode == "zip" else math.prod(lengths)
        return len(self.series) * per_series

    def combinations(self):
        """The value tuples, one per run of a series, in a fixed order."""
        if self.mode == "zip":
            return zip(*(a.values for a in self.axes))
        return itertools.product(*(a.values for a in self.axes))

    def runs(self):
        """Every run, in a fixed order: an iterator (a million runs are never listed)."""
        for label, scenario in self.series.items():
            content = self.series_keys[label]
            for combo in self.combinations():
                values = {a.target: v for a, v in zip(self.axes, combo)}
                yield RunSpec(run_id(content, label, values), label, scenario, values)


def run_id(content_key, label, values):
    """The id of a run: a hash of its series' content key, its label and its values."""
    key = json.dumps([content_key, label, values], sort_keys=True)
    return hashlib.sha256(key.encode()).hexdigest()[:RUN_ID_CHARS]


# --- content digests ------------------------------------------------------------------



def content_key(scenario_bytes, scenario):
    """What a run's result depends on, besides its values: the scenario file's bytes and
    every FMU its components use (sha256 of each ``.fmu``)."""
    doc = {"scenario": hashlib.sha256(scenario_bytes).hexdigest(),
           "fmus": {c.name: file_sha256(c.fmu_path) for c in scenario.components}}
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
        series[label] = Path(os.path.abspath(p))  # resolved at the client: no worker reads it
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
    from ..engine.scenario import _split_ref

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
    from ..errors import ScenarioError
    from ..engine.scenario import with_values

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
    (str, str, Scenario)
        The sha256 of the scenario file, the series' content key and the scenario.
    """
    from ..engine.scenario import InputChecker, load_scenario, read_input_file

    raw = read_input_file(scn_path, InputChecker(scn_path), "scenario")
    scn = load_scenario(scn_path, fmu_dir=fmu_dir)
    known = {m["name"] for m in scn.metrics}
    for m in metrics:
        if m not in known:
            chk.fail("sweep.metrics", f"metric '{m}' is not computed by {scn_path.name} "
                                      f"(it has: {', '.join(sorted(known)) or 'no [[metrics]]'})")
    for i, (a, kind) in enumerate(zip(axes, kinds)):
        _check_target(scn, a, f"parameters[{i}].target", chk)
        _check_values(scn, a, f"parameters[{i}].{kind}", chk)
    return hashlib.sha256(raw).hexdigest(), content_key(raw, scn), scn


def load_sweep(path, *, fmu_dir=None):
    """Read and check a sweep file; every run's scenario, target and values are checked too.

    Raises
    ------
    ScenarioError
        On the first problem, naming the file and the key.
    """
    from ..engine.scenario import InputChecker, parse_toml, read_input_file

    path = Path(path)
    chk = InputChecker(path)
    doc = parse_toml(read_input_file(path, chk, "sweep"), chk)
    chk.keys(doc, {"sweep", "parameters"}, "", required=("sweep", "parameters"))
    sw = chk.table(doc["sweep"], "sweep")
    chk.keys(sw, _SWEEP_KEYS, "sweep", required=("series", "metrics"))
    name, description, mode, metrics = _sweep_header(sw, path, chk)
    series = _series_paths(sw["series"], path, chk)
    axes, kinds = _axes(doc["parameters"], len(series), mode, chk)
    _check_distinct(axes, mode, kinds, chk)
    keys, digests, scenarios = {}, {}, {}
    for label, scn_path in series.items():
        digests[label], keys[label], scenarios[label] = _check_series(scn_path, metrics, axes, kinds, chk,
                                                                      fmu_dir)
    fmus = {label: {c.name: file_sha256(c.fmu_path) for c in scn.components} for label, scn in scenarios.items()}
    return Sweep(path, name, description, series, tuple(axes), metrics, mode, keys, digests, scenarios, fmus)


# --- runs on disk ---------------------------------------------------------------------

#: a file name a worker may send back for a run folder
_PLAIN_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.+-]*$")


def _disk_record(run_dir):
    """The record in ``run_dir/sweep_run.json`` (a dict), or None."""
    try:
        rec = json.loads((Path(run_dir) / "sweep_run.json").read_text())
    except (OSError, ValueError):
        return None
    return rec if isinstance(rec, dict) else None


def _done(run_dir):
    """The record of a run completed on disk (``sweep_run.json`` says so), else None."""
    rec = _disk_record(run_dir)
    return rec if rec is not None and rec.get("status") == "completed" else None


def _not_run(why="the sweep stopped before this run finished"):
    return {"status": "interrupted", "metrics": {}, "wall_s": None, "error": why}


def _client_run_info(data, scenario):
    """``run.json`` as the worker wrote it, with the client's paths of the scenario and the
    FMUs (the worker ran copies of them, by content: ``fmu_sha256`` says which)."""
    info = json.loads(data)
    info["scenario"] = str(Path(scenario.path).resolve())
    info["fmus"] = {c.name: str(Path(c.fmu_path).resolve()) for c in scenario.components}
    return info


def store_run(out_dir, run, scenario, record):
    """Write a run's record and the files its worker sent back into ``OUT/runs/<id>/``
    (through an :class:`~cosim.outputs.outdir.OutputFolder`: a rerun replaces only cosim's files);
    ``sweep_run.json`` is written last: it marks the run as done.

    Returns
    -------
    dict
        The record as written (without the files).
    """
    files = record.pop("files", None) or {}
    bad = [n for n in files if not _PLAIN_NAME.fullmatch(n)]
    if bad:
        files = {}
        record = {**record, "status": "failed", "error": f"the worker sent a file named {bad[0]!r}"}
    doc = {**record, "values": run.values, "scenario": str(scenario.path)}
    with OutputFolder(out_dir / "runs" / run.run_id, expected=[*files, "sweep_run.json"], kind="run") as folder:
        for name, data in files.items():
            if name == "run.json":
                write_json(folder.staging / name, _client_run_info(data, scenario))
            else:
                (folder.staging / name).write_bytes(data)
        write_json(folder.staging / "sweep_run.json", doc)
    return doc


@dataclass
class SweepTally:
    """What happened in one sweep, said on the terminal and in ``sweep.json``.

    Attributes
    ----------
    runs : int
        Runs of the sweep.
    reused : int
        Runs completed by an earlier sweep into the same folder, not run again.
    completed, failed : int
        Runs completed, and failed, by this sweep.
    lost_workers : list of str
        Workers that left the cluster while they could take runs (crashed, killed).
    refused_workers : dict
        ``{address: why}``: workers never given a run (no cosim, or another cosim).
    """

    runs: int
    reused: int = 0
    completed: int = 0
    failed: int = 0
    lost_workers: list = field(default_factory=list)
    refused_workers: dict = field(default_factory=dict)

    def as_json(self):
        return {"reused": self.reused, "completed_now": self.completed, "failed_now": self.failed,
                "lost_workers": list(self.lost_workers), "refused_workers": dict(self.refused_workers)}


class _Progress:
    """The sweep's bar on a terminal or in a notebook (:func:`cosim.progress.count_bar`):
    runs done out of all, elapsed and ETA, after the counts of reused and failed runs and
    lost workers; silent otherwise."""

    def __init__(self, tally, enabled):
        from ..progress import count_bar

        self.tally = tally
        self.bar = count_bar(tally.runs, "sweep", enabled=enabled)

    def tick(self, force=False):
        t = self.tally
        counts = [f"{n} {what}" for n, what in ((t.reused, "reused"), (t.failed, "failed"),
                                                 (len(t.lost_workers), "workers lost")) if n]
        self.bar.describe("sweep" + (f" ({', '.join(counts)})" if counts else ""))
        self.bar.update(t.reused + t.completed + t.failed)

    def close(self):
        self.tick(force=True)
        self.bar.close()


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


def parse_seconds(text, option):
    """A positive number of seconds as typed for ``option`` (one-line error else)."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise SweepOptionError(f"{option}: expected a positive number of seconds, got {text!r}")
    return value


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


def _close_cluster(client, cluster, stopped=False):
    """Close the client and the LocalCluster (if any), then kill a worker process that
    outlived the close (one busy in a long run). A ``stopped`` sweep kills its LocalCluster's
    worker processes first: their runs in progress would never be stored (the client writes
    the results), and they write only to their own cache. Errors while closing are ignored."""
    import psutil  # a dependency of distributed

    if client is not None:
        with contextlib.suppress(Exception):
            client.close()
    if cluster is None:
        return
    procs = []
    with contextlib.suppress(Exception):
        procs = [psutil.Process(w.pid) for w in list(cluster.workers.values()) if w.pid]
    for proc in procs if stopped else ():
        with contextlib.suppress(psutil.Error):
            proc.kill()
    with contextlib.suppress(Exception):
        cluster.close(timeout=_CLOSE_TIMEOUT_S)
    for proc in procs:  # psutil checks the pid was not reused
        with contextlib.suppress(psutil.Error):
            proc.kill()
    with contextlib.suppress(Exception):
        psutil.wait_procs(procs, timeout=_CLOSE_TIMEOUT_S)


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


class _NoWorkers(Exception):
    """No worker could take runs for :attr:`SweepSettings.worker_wait_s`."""


_WAKE = object()
#: the dask task of a run, named so that the scheduler needs nothing of cosim to read it
_RUN_POINT = "cosim.sweep.worker:run_point"


def _refusal(answer, mine):
    """Why a worker whose :func:`~cosim.reproduction.reuse.engine_fingerprint` is ``answer`` (or the
    exception it raised) cannot take runs of this client, or None when it can."""
    if isinstance(answer, BaseException):
        detail = str(answer).splitlines()[0] if str(answer) else type(answer).__name__
        wrapped = re.fullmatch(r"(\w+)\((['\"])(.*)\2\)", detail)  # dask's Exception('Error("text")')
        if wrapped:
            detail = f"{wrapped[1]}: {wrapped[3]}"
        return f"it cannot load cosim ({detail}): install this project's version there"
    if not isinstance(answer, dict) or "sources" not in answer:
        return f"it answered {answer!r} instead of its cosim version"
    if answer != mine:
        return (f"it runs cosim {answer.get('version')} with sources {str(answer['sources'])[:12]}, "
                f"this client cosim {mine['version']} with sources {mine['sources'][:12]}")
    return None


class _WorkerPool:
    """The workers a sweep gives runs to: those running the client's cosim.

    Each new worker runs :func:`cosim.reproduction.reuse.engine_fingerprint` (``client.run``, which the
    scheduler passes on without reading it); one without cosim, or with another cosim, is
    refused in one line and never given a run. A worker that leaves the cluster is lost
    (one line); its runs go to the others (dask reruns them).
    """

    def __init__(self, client, tally, log):
        self.client, self.tally, self.log = client, tally, log
        self.fingerprint = _engine_fingerprint()
        self.accepted = {}  # address -> threads
        self.seen = set()

    def refresh(self):
        """Look at the cluster's workers again; True when the usable ones changed."""
        current = self.client.nthreads()
        changed = False
        for addr in [a for a in self.accepted if a not in current]:
            del self.accepted[addr]
            self.tally.lost_workers.append(addr)
            self._say(f"lost worker {addr} (it left the cluster); its runs go to the other workers")
            changed = True
        new = [a for a in current if a not in self.seen]
        if new:
            changed |= self._check(new, current)
        return changed

    def _check(self, new, current):
        try:
            answers = self.client.run(_engine_fingerprint, workers=new, on_error="return")
        except Exception:  # a worker left while asked: the others are asked on the next refresh
            return False
        accepted = False
        for addr in new:
            if addr not in answers:
                continue
            self.seen.add(addr)
            why = _refusal(answers[addr], self.fingerprint)
            if why is None:
                self.accepted[addr] = current[addr]
                accepted = True
            else:
                self.tally.refused_workers[addr] = why
                self._say(f"refused worker {addr}: {why}")
        return accepted

    def _say(self, line):
        if self.log is not None:
            self.log(line)

    @property
    def usable(self):
        return sorted(self.accepted)

    @property
    def threads(self):
        return sum(self.accepted.values())

    def no_worker_reason(self, waited):
        connected = len(self.seen)
        return (f"no worker can take runs ({connected} connected, {len(self.tally.refused_workers)} refused, "
                f"{len(self.tally.lost_workers)} lost, none usable for {waited:g} s)")


def _engine_fingerprint():
    from ..digests import engine_fingerprint

    return engine_fingerprint()


class _Shipped:
    """Each series' inputs scattered to the usable workers, once per content: its
    :class:`~cosim.sweep.worker.SeriesInput` and each FMU's bytes (key
    ``cosim-fmu-<sha256>``); scattered again when dask lost them (their worker died)."""

    def __init__(self, client, sweep):
        self.client, self.sweep = client, sweep
        self.series, self.fmus = {}, {}

    def args(self, label, workers):
        """(series future, FMU futures in the order of ``SeriesInput.digests``)."""
        series = series_input(self.sweep, label)
        for c in self.sweep.scenarios[label].components:
            sha = series.fmu_sha256[c.name]
            if sha not in self.fmus or self.fmus[sha].status != "finished":
                self.fmus[sha] = self._scatter(f"cosim-fmu-{sha}", _fmu_bytes(c.fmu_path, sha), workers)
        fut = self.series.get(label)
        if fut is None or fut.status != "finished":
            key = f"cosim-series-{self.sweep.series_keys[label][:RUN_ID_CHARS]}-{label}"
            fut = self.series[label] = self._scatter(key, series, workers)
        return fut, [self.fmus[sha] for sha in series.digests]

    def lost(self):
        """True when dask lost one of the scattered inputs."""
        return any(f.status != "finished" for f in [*self.series.values(), *self.fmus.values()])

    def _scatter(self, key, data, workers):
        return self.client.scatter({key: data}, workers=workers, hash=False)[key]


def series_input(sweep, label):
    """The :class:`~cosim.sweep.worker.SeriesInput` a worker gets for the series ``label``:
    the scenario as loaded, with no path of the client in it (the scenario is named by its
    file name, each FMU by its sha256; the worker puts its cached copy there)."""
    from .worker import SeriesInput

    scn, shas = sweep.scenarios[label], sweep.fmu_sha256[label]
    comps = tuple(dataclasses.replace(c, fmu_path=Path(f"{shas[c.name]}.fmu")) for c in scn.components)
    return SeriesInput(dataclasses.replace(scn, path=Path(scn.path.name), components=comps), shas)


def _fmu_bytes(path, sha256):
    """The bytes of the FMU at ``path``, which must still have the digest the sweep was
    loaded with."""
    data = Path(path).read_bytes()
    if hashlib.sha256(data).hexdigest() != sha256:
        raise CosimError(f"{path}: the FMU changed since the sweep was loaded; run the sweep again")
    return data


def _run_task(series, fmus, values, fingerprint, key, workers):
    """The delayed task of one run: ``run_point`` found by name on the worker
    (``pkgutil.resolve_name``), so that the graph the scheduler reads holds only the
    standard library's functions and data."""
    import operator
    import pkgutil

    from dask import delayed

    name = "cosim-run-point-" + hashlib.sha256(" ".join(workers).encode()).hexdigest()[:12]
    fn = delayed(pkgutil.resolve_name, pure=True)(_RUN_POINT, dask_key_name=name)
    return delayed(operator.call, pure=False)(fn, series, fmus, values, fingerprint, dask_key_name=key)


class _Collector:
    """Submit the runs a bounded window at a time, store each result as it comes, stop on
    request, on a lost scheduler, or when no worker can take runs."""

    #: resubmissions of a run whose inputs dask lost
    MAX_RESUBMITS = 3

    def __init__(self, sweep, pending, out_dir, tally, bar, settings):
        self.client, self.sweep, self.out_dir = None, sweep, out_dir
        self.tally, self.bar, self.settings = tally, bar, settings
        self.pending = pending
        self.exhausted = False
        self.in_flight = {}  # future -> (RunSpec, workers, attempt)
        self.retry = collections.deque()  # (RunSpec, attempt) whose submission failed
        self.stale = False  # a submission failed: look at the workers again at once
        self.done = queue.SimpleQueue()  # finished futures (and _WAKE), put from other threads
        self.pool = self.shipped = None

    def wake(self):
        """Wake the collector (callable from a signal handler: SimpleQueue.put is reentrant)."""
        self.done.put(_WAKE)

    def _submit(self, r, attempt=0):
        ws = self.pool.usable
        series, fmus = self.shipped.args(r.series, ws)
        task = _run_task(series, fmus, r.values, self.pool.fingerprint, f"run-{r.run_id}-{attempt}", ws)
        fut = self.client.compute(task, workers=ws, allow_other_workers=False)
        self.in_flight[fut] = (r, frozenset(ws), attempt)
        fut.add_done_callback(self.done.put)

    def _try_submit(self, r, attempt=0):
        """Submit ``r``; False (and ``r`` kept for later) when dask refused it, e.g. because a
        worker left between the last look at the cluster and this submission."""
        try:
            self._submit(r, attempt)
            return True
        except CosimError:
            raise
        except Exception:
            self.retry.appendleft((r, attempt))
            self.stale = True
            return False

    def _fill(self):
        limit = max(MIN_IN_FLIGHT, IN_FLIGHT_PER_THREAD * self.pool.threads)
        while len(self.in_flight) < limit and not self.stale:
            if self.retry:
                r, attempt = self.retry.popleft()
            else:
                r, attempt = next(self.pending, None), 0
                if r is None:
                    self.exhausted = True
                    return
            self._try_submit(r, attempt)

    @property
    def finished(self):
        return self.exhausted and not self.in_flight and not self.retry

    def _refresh(self):
        """Workers joined, left or were refused: runs bound to workers that are all gone
        are submitted again to the usable ones."""
        try:
            changed = self.pool.refresh()
        except Exception as exc:
            raise _LostScheduler(f"lost the scheduler ({type(exc).__name__})") from None
        usable = set(self.pool.usable)
        if changed and usable:
            for fut, (r, ws, attempt) in list(self.in_flight.items()):
                if not ws & usable:
                    del self.in_flight[fut]
                    fut.cancel()
                    self.retry.append((r, attempt + 1))

    def _inputs_lost(self, settle_s=2.0):
        """True when dask lost a scattered input of the runs. The cancelled run can reach the
        client before the input's own status does (all workers killed at once: measured
        both orders), so it is looked at again for up to ``settle_s``."""
        deadline = time.monotonic() + settle_s
        while not self.shipped.lost():
            if time.monotonic() > deadline or self.client.status != "running":
                return False
            time.sleep(0.05)
        return True

    def _cancelled(self, fut, r, attempt):
        """A run dask cancelled: run again when a worker holding its inputs died (they are
        shipped again), else the scheduler is gone (:class:`_LostScheduler`)."""
        if self.client.status == "running" and attempt < self.MAX_RESUBMITS and self._inputs_lost():
            self.retry.append((r, attempt + 1))
            return
        raise _LostScheduler(f"lost the scheduler (dask cancelled run {fut.key})")

    def _collect(self, fut):
        r, _, attempt = self.in_flight.pop(fut)
        if fut.status == "cancelled" or fut.status == "lost":
            self._cancelled(fut, r, attempt)
            return
        try:
            record = fut.result()
        except CancelledError:  # cancelled after the status above was read
            self._cancelled(fut, r, attempt)
            return
        except Exception as exc:  # a worker died with it too often, or the task could not run
            if self.client.status != "running" or type(exc).__name__ in ("CommClosedError", "FutureCancelledError"):
                # not the run's fault: the scheduler went away with it (the run is not run)
                raise _LostScheduler(f"lost the scheduler ({type(exc).__name__} for run {fut.key})") from None
            record = {"status": "failed", "metrics": {}, "wall_s": None,
                      "error": f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"}
        try:
            doc = store_run(self.out_dir, r, self.sweep.scenarios[r.series], record)
        except CosimError as exc:
            doc = {"status": "failed"}
            self.pool._say(f"run {r.run_id}: cannot store its results: {exc}")
        if doc.get("status") == "completed":
            self.tally.completed += 1
        else:
            self.tally.failed += 1
        self.bar.tick()

    def run(self, client, stop):
        """Collect every run on ``client``, or stop early when ``stop.requested`` (runs in
        flight are cancelled); True if every run was collected.

        Raises
        ------
        _LostScheduler
            The scheduler is gone.
        _NoWorkers
            No worker could take runs for ``settings.worker_wait_s``.
        """
        self.client = client
        self.pool = _WorkerPool(client, self.tally, self.settings.log)
        self.shipped = _Shipped(client, self.sweep)
        refreshed, idle_since = -math.inf, time.monotonic()
        try:
            while not stop.requested and not self.finished:
                now = time.monotonic()
                if self.stale or now - refreshed >= self.settings.refresh_s:
                    self._refresh()
                    refreshed, self.stale = now, False
                if self.pool.usable:
                    idle_since = None
                    self._fill()
                elif idle_since is None:
                    idle_since = now
                elif now - idle_since > self.settings.worker_wait_s:
                    raise _NoWorkers(self.pool.no_worker_reason(self.settings.worker_wait_s))
                try:
                    fut = self.done.get(timeout=0.2)
                except queue.Empty:
                    continue
                if fut is not _WAKE and fut in self.in_flight and not stop.requested:
                    self._collect(fut)
        finally:
            if self.in_flight:
                with contextlib.suppress(Exception):
                    self.client.cancel(list(self.in_flight), force=True)
        return self.finished


# --- the sweep ------------------------------------------------------------------------

@dataclass(frozen=True)
class SweepSettings:
    """How a sweep uses its cluster.

    Attributes
    ----------
    worker_wait_s : float
        Seconds the sweep waits while no worker can take runs (none connected yet, all
        refused, all lost) before it stops with exit code 1.
    refresh_s : float
        How often the cluster's workers are looked at (joined, left).
    log : callable, optional
        Called with a one-line note (a refused or lost worker, capped ``workers``).
    """

    worker_wait_s: float = 20.0
    refresh_s: float = 1.0
    log: object = None


def status_counts(rows):
    """``{"completed": n, "failed": n, "interrupted": n}`` of summary rows."""
    counts = {"completed": 0, "failed": 0, "interrupted": 0}
    for r in rows:
        counts[r["run_status"] if r["run_status"] in counts else "failed"] += 1
    return counts


class SweepRows:
    """The summary rows of a sweep (as in ``summary.csv``), read from its run folders
    each time they are iterated: a sweep of a million runs does not hold them.

    Attributes
    ----------
    tally : SweepTally
        What happened in the sweep.
    counts : dict
        :func:`status_counts` from disk, as written to ``sweep.json``.
    """

    def __init__(self, sweep, out_dir, tally, counts=None):
        self.sweep, self.out_dir, self.tally, self.counts = sweep, Path(out_dir), tally, counts

    def __len__(self):
        return self.sweep.n_runs

    def __iter__(self):
        for r in self.sweep.runs():
            yield _summary_row(self.sweep, r, _disk_record(self.out_dir / "runs" / r.run_id) or _not_run())


def _summary_row(sweep, r, rec):
    row = {"run_id": r.run_id, "series": r.series}
    for a in sweep.axes:
        row[a.target] = r.values[a.target]
    metrics = rec.get("metrics") if isinstance(rec.get("metrics"), dict) else {}
    for m in sweep.metrics:
        row[m] = metrics.get(m)
    row["run_status"] = rec.get("status")
    row["run_error"] = rec.get("error") or ""
    return row


def _pending(sweep, out_dir, tally, bar):
    """The runs not completed on disk, in order; the others are counted as reused."""
    for r in sweep.runs():
        if _done(out_dir / "runs" / r.run_id) is not None:
            tally.reused += 1
            bar.tick()
        else:
            yield r


def run_sweep(sweep, out_dir, *, workers=1, scheduler=None, fmu_dir=None, progress=False, log=None,
              settings=None):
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
        Called with a one-line note (capped ``workers``, a refused or lost worker).
    settings : SweepSettings, optional

    Returns
    -------
    SweepRows
        The summary rows (as in ``summary.csv``), with the tally and the counts.

    Raises
    ------
    SweepOptionError
        A bad ``workers``, ``scheduler`` or ``out_dir`` (exit code 2).
    CosimError
        No connection to the scheduler, or it was lost, or no worker could take runs
        (exit code 1); the summary is written.
    SweepInterrupted
        SIGINT or SIGTERM stopped the sweep; the summary is written.
    """
    workers, note = cap_workers(workers, check_scheduler(scheduler))
    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, fmu_dir=fmu_dir)
    settings = settings or SweepSettings()
    if log is not None and settings.log is None:
        settings = dataclasses.replace(settings, log=log)
    out_dir = prepare_out_dir(Path(os.path.abspath(out_dir)))  # resolved at the client
    # the folder is locked for the sweep and its summary staged; the client writes each
    # run into OUT/runs/<id>/ (a run folder of its own), where a rerun finds it
    with OutputFolder(out_dir, kind="sweep", expected=summary_files(sweep)) as folder:
        return _run_sweep(sweep, folder, workers, note, scheduler, progress, settings)


def _run_sweep(sweep, folder, workers, note, scheduler, progress, settings):
    """:func:`run_sweep` once its arguments are checked and its :class:`OutputFolder` is
    locked: runs under ``folder.path``, summary into ``folder.staging``."""
    out_dir = folder.path
    tally = SweepTally(sweep.n_runs)
    bar = _Progress(tally, progress)
    pending = _pending(sweep, out_dir, tally, bar)
    first = next(pending, None)
    used = None if scheduler else (workers if first is not None else 0)
    if note and settings.log is not None and first is not None:
        settings.log(note)
    collector = _Collector(sweep, itertools.chain([first], pending), out_dir, tally, bar, settings)
    # dask's log lines stay off stderr until the cluster is shut down (also while the
    # summary is written and the cluster closes in the background)
    with _StopSignals(collector.wake) as stop, _quiet_dask_logging():
        closer, stopped = _run_on_cluster(collector, scheduler, used, stop) if first else (None, None)
        interrupted = stop.requested  # a signal from here on does not stop the summary
        bar.close()
        rows = SweepRows(sweep, out_dir, tally)
        rows.counts = _write_summary(sweep, folder.staging, rows, completed=not interrupted and stopped is None,
                                     workers=used, scheduler=scheduler, tally=tally, log=settings.log)
        if closer is not None:
            closer.join()
    if stopped is not None:
        c = rows.counts
        raise CosimError(f"sweep stopped: {stopped}; {c['completed']} of {len(rows)} runs completed "
                         f"({tally.reused} reused), {c['failed']} failed, {c['interrupted']} not run; "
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
        collected: the summary may then be written meanwhile), and why the sweep stopped
        early (lost scheduler, no worker), if it did.
    """
    from ..outputs.plots import preload_in_background

    preload_in_background()  # the summary plots need it; the main process waits anyway
    client, cluster = _connect(scheduler, workers)
    finished, stopped = False, None
    try:
        finished = collector.run(client, stop)
    except (_LostScheduler, _NoWorkers, CosimError) as exc:  # CosimError: an FMU changed meanwhile
        stopped = str(exc)
    except Exception as exc:  # dask failed in a way not foreseen: stop, keep what is on disk
        stopped = f"dask failed ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})"
    finally:
        closer = threading.Thread(target=_close_cluster, args=(client, cluster, not finished), daemon=True)
        closer.start()
        if not finished:
            closer.join()
    return closer, stopped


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


#: the most runs plotted into <metric>.png (a sweep's summary.csv holds them all)
PLOT_MAX_RUNS = 10_000


def _write_summary(sweep, out_dir, rows, completed=True, workers=None, scheduler=None, tally=None, log=None):
    """``summary.csv`` streamed from ``rows``, ``sweep.json`` with the counts (from disk)
    and what happened, and the plots (up to :data:`PLOT_MAX_RUNS` runs); the counts."""
    out_dir.mkdir(parents=True, exist_ok=True)
    counts = {"completed": 0, "failed": 0, "interrupted": 0}
    plotted = [] if completed and len(rows) <= PLOT_MAX_RUNS else None
    tmp = out_dir / "summary.csv.tmp"
    with open(tmp, "w", newline="") as f:
        w = None
        for row in rows:
            if w is None:
                w = csv.DictWriter(f, fieldnames=list(row))
                w.writeheader()
            w.writerow({k: ("" if v is None else (json.dumps(v) if isinstance(v, list) else v))
                        for k, v in row.items()})
            counts[row["run_status"] if row["run_status"] in counts else "failed"] += 1
            if plotted is not None:
                plotted.append(row)
    tmp.replace(out_dir / "summary.csv")
    doc = {"name": sweep.name, "file": str(sweep.path), "runs": len(rows), "completed": completed,
           "completed_runs": counts["completed"], "failed": counts["failed"],
           "interrupted": counts["interrupted"], "workers": workers, "scheduler": scheduler,
           **(tally.as_json() if tally is not None else {}),
           "plots": plotted is not None}
    write_json(out_dir / "sweep.json", doc)
    if plotted is not None:
        plot_summary(sweep, plotted, out_dir)
    elif completed and log is not None:
        log(f"{len(rows)} runs: no plots (at most {PLOT_MAX_RUNS}); summary.csv has every run")
    return counts


def plot_summary(sweep, rows, out_dir):
    """``<metric>.png`` for each metric: against the first parameter, a line per series
    (and per element, for a metric whose value is a list); log scale when all values > 0."""
    from ..outputs.plots import quiet_drawing

    with quiet_drawing():
        return _plot_summary(sweep, rows, out_dir)


def _plot_summary(sweep, rows, out_dir):
    from ..outputs.plots import _mpl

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
