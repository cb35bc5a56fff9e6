"""Parameter sweeps: many runs of one or more scenarios, dispatched with dask.distributed.

A sweep file (TOML)::

    [sweep]
    name = "auv_hover_omega_o"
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

Each run is (series, one value per parameter); its id is a hash of the scenario file, the
series and the values, and its files go to ``OUT/runs/<id>/`` (as for ``cosim run``, plus
``sweep_run.json``). A run whose ``sweep_run.json`` says it completed is skipped when the
sweep is run again. A failed run is recorded with its error and does not stop the sweep.
At the end ``OUT/summary.csv`` (one row per run: id, series, the values, the metrics,
``run_status``, ``run_error``) and ``OUT/<metric>.png`` (the metric
against the first parameter, one line per series and value of the other parameters) are
written.

Runs go to a ``dask.distributed`` cluster: a ``LocalCluster`` of ``workers`` processes
(one thread each) by default, or the scheduler at ``scheduler`` (``dask scheduler`` on
one machine, ``dask worker tcp://HOST:8786`` on each of the others; every worker needs
this project installed and the FMUs built). Each worker process loads an FMU once and
reuses its instances across runs (see ``cosim.master``).
"""
from __future__ import annotations

import csv
import hashlib
import itertools
import json
import os
import sys
import threading
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import CosimError
from .results import clean_json, write_json

_SWEEP_KEYS = {"name", "description", "metrics", "mode", "series"}
_PARAM_KEYS = {"target", "values", "linspace", "random"}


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
    """A validated sweep file: see the module docstring."""

    path: Path
    name: str
    description: str
    series: dict
    axes: tuple
    metrics: tuple
    mode: str

    def runs(self):
        """Every run, in a fixed order."""
        if self.mode == "zip":
            combos = list(zip(*(a.values for a in self.axes)))
        else:
            combos = list(itertools.product(*(a.values for a in self.axes)))
        out = []
        for label, scenario in self.series.items():
            for combo in combos:
                values = {a.target: v for a, v in zip(self.axes, combo)}
                key = json.dumps([str(scenario.resolve()), label, values], sort_keys=True)
                out.append(RunSpec(hashlib.sha256(key.encode()).hexdigest()[:12], label, scenario, values))
        return out


def _axis_values(p, key, chk):
    given = [k for k in ("values", "linspace", "random") if k in p]
    if len(given) != 1:
        chk.fail(key, "expected exactly one of values, linspace, random")
    kind = given[0]
    if kind == "values":
        vals = p["values"]
        if not isinstance(vals, list) or not vals:
            chk.fail(f"{key}.values", "expected a non-empty list")
        for v in vals:
            if isinstance(v, (dict, list)):
                chk.fail(f"{key}.values", f"expected numbers or booleans, got {v!r}")
        return tuple(vals)
    if kind == "linspace":
        ls = p["linspace"]
        if not (isinstance(ls, list) and len(ls) == 3):
            chk.fail(f"{key}.linspace", "expected [start, stop, num]")
        a, b = chk.number(ls[0], f"{key}.linspace"), chk.number(ls[1], f"{key}.linspace")
        n = chk.integer(ls[2], f"{key}.linspace", minimum=1)
        return tuple(float(v) for v in np.linspace(a, b, n))
    r = chk.table(p["random"], f"{key}.random")
    chk.keys(r, {"low", "high", "count", "seed"}, f"{key}.random", required=("low", "high", "count", "seed"))
    lo, hi = chk.number(r["low"], f"{key}.random.low"), chk.number(r["high"], f"{key}.random.high")
    if hi <= lo:
        chk.fail(f"{key}.random.high", f"expected high > low ({lo:g}), got {hi:g}")
    n = chk.integer(r["count"], f"{key}.random.count", minimum=1)
    seed = chk.integer(r["seed"], f"{key}.random.seed", minimum=0)
    return tuple(float(v) for v in np.random.default_rng(seed).uniform(lo, hi, n))


def load_sweep(path, *, fmu_dir=None):
    """Read and check a sweep file; every run's scenario and values are checked too.

    Raises
    ------
    ScenarioError
        On the first problem, naming the file and the key.
    """
    from .scenario import _Checker, load_scenario, read_input_file, with_values

    path = Path(path)
    chk = _Checker(path)
    raw = read_input_file(path, chk, "sweep")
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        chk.fail("", f"malformed TOML: {exc}")
    chk.keys(doc, {"sweep", "parameters"}, "", required=("sweep", "parameters"))
    sw = chk.table(doc["sweep"], "sweep")
    chk.keys(sw, _SWEEP_KEYS, "sweep", required=("series", "metrics"))
    name = chk.string(sw.get("name", path.stem), "sweep.name")
    description = chk.string(sw.get("description", ""), "sweep.description")
    mode = chk.string(sw.get("mode", "grid"), "sweep.mode")
    if mode not in ("grid", "zip"):
        chk.fail("sweep.mode", f"expected grid or zip, got {mode!r}")
    metrics = tuple(chk.string_list(sw["metrics"], "sweep.metrics"))
    if not metrics:
        chk.fail("sweep.metrics", "expected at least one metric name")
    series = {}
    for label, rel in chk.table(sw["series"], "sweep.series").items():
        p = Path(chk.string(rel, f"sweep.series.{label}"))
        series[label] = p if p.is_absolute() else (path.parent / p)
    if not series:
        chk.fail("sweep.series", "expected at least one scenario")
    if not isinstance(doc["parameters"], list) or not doc["parameters"]:
        chk.fail("parameters", "expected an array of tables [[parameters]]")
    axes = []
    for i, p in enumerate(doc["parameters"]):
        key = f"parameters[{i}]"
        chk.table(p, key)
        chk.keys(p, _PARAM_KEYS, key, required=("target",))
        axes.append(Axis(chk.string(p["target"], f"{key}.target"), _axis_values(p, key, chk)))
    if mode == "zip" and len({len(a.values) for a in axes}) > 1:
        chk.fail("parameters", "expected the same number of values on every axis for mode = zip")
    for label, scn_path in series.items():
        if not scn_path.is_file():
            chk.fail(f"sweep.series.{label}", f"scenario file not found: {scn_path}")
        scn = load_scenario(scn_path, fmu_dir=fmu_dir)
        known = {m["name"] for m in scn.metrics}
        for m in metrics:
            if m not in known:
                chk.fail("sweep.metrics", f"metric '{m}' is not computed by {scn_path.name} "
                                          f"(it has: {', '.join(sorted(known))})")
        for i, a in enumerate(axes):
            for v in a.values:
                with_values(scn, {a.target: v}, source=path, key=f"parameters[{i}].target")
    return Sweep(path, name, description, series, tuple(axes), metrics, mode)


_SCENARIO_CACHE = {}
_EXIT_GUARD = []


def _exit_without_finalising():  # pragma: no cover - runs at process exit
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def _guard_worker_exit():
    """pythonfmu FMUs stepped from a thread other than the main one corrupt the heap when
    the interpreter finalises (seen as "free(): corrupted unsorted chunks" at exit; the
    results are not affected). dask runs tasks in worker threads, so a worker process that
    ran an FMU leaves through ``os._exit`` once its own shutdown is done."""
    import atexit
    import threading

    if not _EXIT_GUARD and threading.current_thread() is not threading.main_thread():
        atexit.register(_exit_without_finalising)
        _EXIT_GUARD.append(True)


def run_one(scenario_path, values, out_dir, fmu_dir=None):
    """Run one sweep point; returns a JSON-able record (never raises for a run's fault).

    Used as the dask task: the scenario is read once per worker process and cached.
    """
    from .master import run
    from .scenario import load_scenario, with_values

    _guard_worker_exit()
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    record = {"status": "failed", "metrics": {}, "error": None, "wall_s": None}
    try:
        key = (str(scenario_path), str(fmu_dir))
        if key not in _SCENARIO_CACHE:
            _SCENARIO_CACHE[key] = load_scenario(scenario_path, fmu_dir=fmu_dir)
        scn = with_values(_SCENARIO_CACHE[key], values)
        res = run(scn, out_dir=out_dir, figures=False)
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
    try:
        rec = json.loads((Path(run_dir) / "sweep_run.json").read_text())
    except (OSError, ValueError):
        return None
    return rec if rec.get("status") == "completed" else None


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


def run_sweep(sweep, out_dir, *, workers=1, scheduler=None, fmu_dir=None, progress=False):
    """Run every point of ``sweep`` not yet complete under ``out_dir``; write the summary.

    Parameters
    ----------
    sweep : Sweep or path
    workers : int
        Worker processes of the ``LocalCluster`` (ignored with ``scheduler``).
    scheduler : str, optional
        Address of a running dask scheduler, e.g. ``tcp://10.0.0.5:8786``.

    Returns
    -------
    list of dict
        The summary rows (as in ``summary.csv``).
    """
    from .build import default_fmu_dir

    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, fmu_dir=fmu_dir)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise CosimError(f"--workers: expected a positive integer, got {workers!r}")
    fmu_dir = str(Path(fmu_dir or default_fmu_dir()).resolve())
    out_dir = Path(out_dir)
    runs = sweep.runs()
    records = {}
    todo = []
    for r in runs:
        rec = _done(out_dir / "runs" / r.run_id)
        if rec is not None:
            records[r.run_id] = {**rec, "skipped": True}
        else:
            todo.append(r)
    bar = _Progress(len(runs), progress)
    for _ in records:
        bar.tick()
    closer = None
    if todo:
        from dask.distributed import Client, LocalCluster, as_completed

        from .plots import preload_in_background

        preload_in_background()  # the summary plots need it; the main process waits anyway
        cluster = None
        try:
            if scheduler:
                client = Client(scheduler, timeout="20s")
            else:
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=50)
                client = Client(cluster)
        except (OSError, TimeoutError) as exc:
            raise CosimError(f"--scheduler: cannot connect to {scheduler}: {exc}") from None
        collected = False
        try:
            futures = {client.submit(run_one, str(r.scenario), r.values, str(out_dir / "runs" / r.run_id),
                                     fmu_dir, key=f"run-{r.run_id}", pure=False): r for r in todo}
            for fut in as_completed(futures):
                r = futures[fut]
                try:
                    records[r.run_id] = fut.result()
                except Exception as exc:  # a worker died twice, or the task could not run
                    records[r.run_id] = {"status": "failed", "metrics": {}, "wall_s": None,
                                         "error": f"{type(exc).__name__}: {exc}"}
                bar.tick()
            collected = True
        except KeyboardInterrupt:
            # SIGINT/SIGTERM: what is done is on disk (one folder per finished run); the summary
            # says which runs are missing, and a rerun does only those
            bar.close()
            for r in runs:
                if r.run_id not in records:  # finished on a worker but not yet collected?
                    records[r.run_id] = _done(out_dir / "runs" / r.run_id) or {
                        "status": "interrupted", "metrics": {}, "wall_s": None,
                        "error": "sweep interrupted before this run finished"}
            _write_summary(sweep, out_dir, _summary_rows(sweep, runs, records), completed=False)
            raise
        finally:
            # shut the cluster down while the summary is written (or first, when leaving
            # with an exception)
            closer = threading.Thread(target=_close_cluster, args=(client, cluster), daemon=True)
            closer.start()
            if not collected:
                closer.join()
    bar.close()
    rows = _summary_rows(sweep, runs, records)
    _write_summary(sweep, out_dir, rows)
    if closer is not None:
        closer.join()
    return rows


def _close_cluster(client, cluster):
    client.close()
    if cluster is not None:
        cluster.close(timeout=2)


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


def _write_summary(sweep, out_dir, rows, completed=True):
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
    write_json(out_dir / "sweep.json", {"name": sweep.name, "file": str(sweep.path),
                                        "runs": len(rows), "completed": completed,
                                        "failed": sum(r["run_status"] != "completed" for r in rows)})
    if completed:
        plot_summary(sweep, rows, out_dir)


def plot_summary(sweep, rows, out_dir):
    """``<metric>.png`` for each metric: against the first parameter, a line per series
    (and per element, for a metric whose value is a list); log scale when all values > 0."""
    from .plots import _mpl

    plt = _mpl()
    x_axis = sweep.axes[0].target
    others = [a.target for a in sweep.axes[1:]]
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
                pts = sorted((float(r[x_axis]), r[m] if i is None else r[m][i]) for r in rs
                             if (isinstance(r[m], (int, float)) if i is None else isinstance(r[m], list)))
                if pts:
                    ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=lab)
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
