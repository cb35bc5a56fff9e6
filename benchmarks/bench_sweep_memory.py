"""Memory of a sweep's client and of its worker against the number of runs.

A trivial scenario (the MassSpringDamper FMU alone, 5 steps of 1 ms, one metric) swept
over ``plant.F_d`` on a LocalCluster of one worker. For each size (default 1e3, 1e4, 1e5
runs) it prints the client's resident memory after loading the sweep and at its peak
during the sweep, the worker's after the first 200 runs and at the end, and the time to
the first stored run; ``--max-seconds`` stops each sweep (as Ctrl-C does) after that
long and reports what it reached. ``--start 1000000`` only loads a sweep of a million runs and times
how long it takes until its first run is stored (then stops it).

    python benchmarks/bench_sweep_memory.py [--sizes 1000 10000 100000] [--fmu-dir build/fmus]

Prints numbers; asserts nothing.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path

import psutil

SCENARIO = """
[experiment]
name = "trivial"
start = 0.0
stop = 0.005
base_step = 0.001

[components.plant]
fmu = "MassSpringDamper"
step = 0.001

[recording]
signals = ["plant.x"]

[[metrics]]
name = "x_peak"
kind = "max_abs"
signals = ["plant.x"]
window = [0.0, 0.005]
"""

SWEEP = """
[sweep]
name = "memory"
metrics = ["x_peak"]

[sweep.series]
trivial = "trivial.toml"

[[parameters]]
target = "plant.F_d"
linspace = [0.0, 1.0, {n}]
"""


def _rss_mb(proc):
    try:
        return proc.memory_info().rss / 1e6
    except psutil.Error:
        return float("nan")


class Sampler(threading.Thread):
    """Samples the client's and its worker processes' memory, and the runs stored."""

    def __init__(self, runs_dir):
        super().__init__(daemon=True)
        self.me, self.runs_dir = psutil.Process(), runs_dir
        self.client_peak, self.worker_early, self.worker_last = 0.0, None, None
        self.first_run_s, self.t0, self.stop_flag, self.last_n = None, time.monotonic(), False, 0

    def stored(self):
        try:
            return sum(1 for _ in os.scandir(self.runs_dir))
        except OSError:
            return 0

    def run(self):
        while not self.stop_flag:
            self.client_peak = max(self.client_peak, _rss_mb(self.me))
            kids = self.me.children(recursive=True)
            worker = max((_rss_mb(k) for k in kids), default=None)
            n = self.stored()
            if n and self.first_run_s is None:
                self.first_run_s = time.monotonic() - self.t0
            if worker is not None and n > self.last_n:  # the worker, while it stores runs
                if self.worker_early is None and n >= 200:
                    self.worker_early = worker
                self.worker_last, self.last_n = worker, n
            time.sleep(0.5)


def _interrupt_when(condition):
    def watch():
        while not condition():
            time.sleep(0.05)
        os.kill(os.getpid(), signal.SIGINT)  # the sweep stops as on Ctrl-C, its summary written
    threading.Thread(target=watch, daemon=True).start()


def measure(n, fmu_dir, stop_after_first=False, max_seconds=None):
    from cosim.sweep.sweeps import SweepInterrupted, load_sweep, run_sweep

    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        tmp = Path(tmp)
        (tmp / "trivial.toml").write_text(SCENARIO)
        (tmp / "sw.toml").write_text(SWEEP.format(n=n))
        t0 = time.monotonic()
        sweep = load_sweep(tmp / "sw.toml", fmu_dir=fmu_dir)
        load_s = time.monotonic() - t0
        after_load = _rss_mb(psutil.Process())
        sampler = Sampler(tmp / "out" / "runs")
        sampler.start()
        t1 = time.monotonic()
        if stop_after_first:
            _interrupt_when(lambda: sampler.first_run_s is not None)
        elif max_seconds:
            _interrupt_when(lambda: time.monotonic() - t1 > max_seconds)
        try:
            rows = run_sweep(sweep, tmp / "out", workers=1, fmu_dir=fmu_dir)
            done = rows.counts["completed"]
        except SweepInterrupted as exc:
            done = exc.rows.counts["completed"]
        wall = time.monotonic() - t1
        sampler.stop_flag = True
        sampler.join()
        return {"runs": n, "load_s": load_s, "client_after_load_mb": after_load,
                "client_peak_mb": sampler.client_peak, "worker_at_200_mb": sampler.worker_early,
                "worker_end_mb": sampler.worker_last, "first_run_s": sampler.first_run_s,
                "wall_s": wall, "completed": done}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    ap.add_argument("--start", type=int, default=None, help="only time the start of a sweep of this many runs")
    ap.add_argument("--max-seconds", type=float, default=None,
                    help="stop a sweep after this long (Ctrl-C) and report what it reached")
    ap.add_argument("--fmu-dir", default=None)
    args = ap.parse_args(argv)
    from cosim.fmubuild.build import build_all, default_fmu_dir

    fmu_dir = Path(args.fmu_dir or default_fmu_dir())
    build_all(fmu_dir)
    cols = ["runs", "load_s", "first_run_s", "wall_s", "completed", "client_after_load_mb", "client_peak_mb",
            "worker_at_200_mb", "worker_end_mb"]
    print(" ".join(f"{c:>20}" for c in cols))
    for n in ([args.start] if args.start else args.sizes):
        m = measure(n, fmu_dir, stop_after_first=bool(args.start), max_seconds=args.max_seconds)
        print(" ".join(f"{m[c]:>20.3f}" if isinstance(m[c], float) else f"{m[c]!s:>20}" for c in cols), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
