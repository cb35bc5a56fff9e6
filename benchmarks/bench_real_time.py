"""A real-time AUV hover run (hardware-in-the-loop pacing): jitter p50/p99/max, overruns, lateness.

    python benchmarks/bench_real_time.py [--stop 60] [--speed 1] [--repeat N] [--phases]
        [--block ROWS] [--spin S] [--cpu K] [--gc-off] [--python-stepper]

Runs scenarios/auv/hover.toml for --stop simulated seconds paced to the wall clock (base step
10 ms) and prints run.json's ``real_time`` record with the machine's load average before and
after, which the jitter depends on.

``--phases`` times, in this script only (the run's own per-step path is not changed), what
happened between two releases ``j-1`` and ``j``: ``stepper.step`` (per component with
``--python-stepper``), ``events.apply``, ``recorder.sample`` and, apart, the recorder's
flush, the rows written to ``signals.csv`` in the slack before the release, the pacer's sleep (asked and got), the thread's voluntary and
involuntary context switches and minor/major page faults (``getrusage(RUSAGE_THREAD)``), and
prints each overrun with its phases: the interval before release ``j`` is
``e_{j-1} + work_j`` (the previous release's lateness plus the work since), and an overrun
is that exceeding the base step.

One factor at a time, to test a cause: ``--block`` rows per flush of ``signals.csv``
(larger than the run: no write in the paced loop), ``--spin`` the pacer's spin window,
``--cpu`` the core the process is pinned to, ``--fifo`` SCHED_FIFO, ``--gc-off`` no garbage
collection, ``--write-now`` each block written when flushed (the old paced path).
"""
from __future__ import annotations

import argparse
import dataclasses
import gc
import json
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

import cosim
import cosim.engine.loop as loop
import cosim.engine.run as engine_run
import cosim.engine.steppers as steppers
import cosim.engine.realtime as realtime
from cosim.engine.options import RunOptions
from cosim.outputs.results import Recorder
from cosim.engine.realtime import RealTimeSettings

ROOT = Path(__file__).resolve().parents[1]
_NS = time.perf_counter_ns
_EXTRA = ("overruns_knock_on", "late_wakeups", "late_idle", "involuntary_switches", "involuntary_switches_late",
          "scheduler")
_PHASES = ("step", "events", "sample", "flush", "slack_write", "sleep_asked", "sleep_got")


class _Probe:
    """Per interval ``j`` (from release ``j-1`` to release ``j``): phase times (ns) and
    the thread's resource counters; filled by the patched classes below."""

    def __init__(self):
        self.pending = dict.fromkeys(_PHASES, 0)
        self.comps = {}
        self.rows = []  # one dict per release
        self.out = None  # when the last release returned (ns)
        self.usage = resource.getrusage(resource.RUSAGE_THREAD)

    def add(self, phase, ns):
        self.pending[phase] += ns

    def released(self, t_in, t_out, usage_in, error, overran):
        """Close the interval that ended at release entry ``t_in`` (``error``: the release's, s)."""
        u0, self.usage = self.usage, resource.getrusage(resource.RUSAGE_THREAD)
        row = dict(self.pending, work=0 if self.out is None else t_in - self.out, wait=t_out - t_in,
                   error=error * 1e9, overran=overran,
                   vcs=usage_in.ru_nvcsw - u0.ru_nvcsw, ivcs=usage_in.ru_nivcsw - u0.ru_nivcsw,
                   ivcs_wait=self.usage.ru_nivcsw - usage_in.ru_nivcsw,
                   minflt=usage_in.ru_minflt - u0.ru_minflt, majflt=usage_in.ru_majflt - u0.ru_majflt,
                   comps=dict(self.comps))
        self.rows.append(row)
        self.pending = dict.fromkeys(_PHASES, 0)
        self.comps.clear()
        self.out = t_out


class _WriteNow:
    """``--write-now``: the paced run's writer writes a flushed block at once, in the step
    loop, as before :class:`cosim.engine.realtime.SlackWriter` (no idle work)."""

    def __init__(self, writer):
        self.write, self.close = writer.write, writer.close

    def write_some(self):
        return False


def _timed(probe, phase, fn):
    def timed(*args):
        t = _NS()
        try:
            return fn(*args)
        finally:
            probe.add(phase, _NS() - t)
    return timed


def _instrument(probe):
    """Patch the master's paced path, recorder, event queue and pacer to report into ``probe``;
    returns a function that undoes the patches."""
    saved = {(engine_run, "Paced"): engine_run.Paced, (engine_run, "WallClockPacer"): engine_run.WallClockPacer,
             (Recorder, "sample"): Recorder.sample, (Recorder, "flush"): Recorder.flush,
             (loop.EventQueue, "apply"): loop.EventQueue.apply, (steppers, "python_plan"): steppers.python_plan,
             (realtime.SlackWriter, "write_some"): realtime.SlackWriter.write_some}
    sample, flush, apply_ = Recorder.sample, Recorder.flush, loop.EventQueue.apply

    def timed_sample(self, j, t):  # the flush inside is counted as flush, not sample
        t0, f0 = _NS(), probe.pending["flush"]
        sample(self, j, t)
        probe.add("sample", _NS() - t0 - (probe.pending["flush"] - f0))

    class TimedPaced(saved[(engine_run, "Paced")]):
        def __init__(self, stepper, pacer, recorder):
            super().__init__(stepper, pacer, recorder)
            release, self._step = self._release, _timed(probe, "step", self._step)

            def timed_release(t, idle=None):
                t_in, usage, n = _NS(), resource.getrusage(resource.RUSAGE_THREAD), pacer._overruns
                try:
                    release(t, idle)
                finally:
                    probe.released(t_in, _NS(), usage, pacer._errors[-1], pacer._overruns > n)
            self._release = timed_release

    def timed_sleep(s):
        probe.add("sleep_asked", round(s * 1e9))
        _timed(probe, "sleep_got", time.sleep)(s)

    def timed_plan(instances):  # per-component step times (only with --python-stepper)
        def do_step(name, fn):
            def timed(*args):
                t = _NS()
                st = fn(*args)
                probe.comps[name] = probe.comps.get(name, 0) + _NS() - t
                return st
            return timed
        return [e._replace(do_step=do_step(e.inst.name, e.do_step)) for e in saved[(steppers, "python_plan")](instances)]

    engine_run.Paced = TimedPaced
    engine_run.WallClockPacer = lambda settings, t0: realtime.WallClockPacer(settings, t0, sleep=timed_sleep)
    Recorder.sample, Recorder.flush = timed_sample, _timed(probe, "flush", flush)
    loop.EventQueue.apply = _timed(probe, "events", apply_)
    realtime.SlackWriter.write_some = _timed(probe, "slack_write", saved[(realtime.SlackWriter, "write_some")])
    steppers.python_plan = timed_plan

    def undo():
        for (owner, name), value in saved.items():
            setattr(owner, name, value)
    return undo


def _report_phases(probe):
    """Each overrun's interval and, over all intervals, the phases' p50/p99/max (us)."""
    rows = probe.rows[1:]  # release 0 starts the clock
    print("  overruns: j, lateness, e_{j-1}, work (step, events, sample, flush, other) us; ivcs work/wait, "
          "minflt, majflt; per component step us")
    for j, r in enumerate(rows, start=1):
        if r["overran"]:
            late_prev = probe.rows[j - 1]["error"]
            other = r["work"] - r["step"] - r["events"] - r["sample"] - r["flush"]
            comps = " ".join(f"{k} {v / 1e3:.0f}" for k, v in r["comps"].items())
            print(f"    j {j}: late {r['error'] / 1e3:.0f}, e_prev {late_prev / 1e3:.0f}, work {r['work'] / 1e3:.0f} "
                  f"({r['step'] / 1e3:.0f}, {r['events'] / 1e3:.0f}, {r['sample'] / 1e3:.0f}, {r['flush'] / 1e3:.0f}, "
                  f"{other / 1e3:.0f}); ivcs {r['ivcs']}/{r['ivcs_wait']}, minflt {r['minflt']}, majflt {r['majflt']}"
                  f"{'; ' + comps if comps else ''}")
    overshoot = np.array([r["sleep_got"] - r["sleep_asked"] for r in rows if r["sleep_asked"]]) / 1e3
    for name, values in [("work", [r["work"] for r in rows]), ("step", [r["step"] for r in rows]),
                         ("sample", [r["sample"] for r in rows]), ("flush (when any)", [r["flush"] for r in rows if r["flush"]]),
                         ("slack write per interval (when any)", [r["slack_write"] for r in rows if r["slack_write"]])]:
        v = np.array(values or [0]) / 1e3
        print(f"  {name}: p50 {np.percentile(v, 50):.0f}, p99 {np.percentile(v, 99):.0f}, max {v.max():.0f} us (n {len(values)})")
    if len(overshoot):
        print(f"  sleep overshoot: p50 {np.percentile(overshoot, 50):.0f}, p99 {np.percentile(overshoot, 99):.0f}, "
              f"max {overshoot.max():.0f} us; > spin window {realtime.SPIN_S * 1e6:.0f} us: "
              f"{int((overshoot > realtime.SPIN_S * 1e6).sum())}")
    print(f"  involuntary context switches: in work {sum(r['ivcs'] for r in rows)}, in waits "
          f"{sum(r['ivcs_wait'] for r in rows)}; page faults minor {sum(r['minflt'] for r in rows)}, "
          f"major {sum(r['majflt'] for r in rows)}; overruns {sum(r['overran'] for r in rows)}")


def _one_run(scn, a):
    probe = _Probe() if a.phases else None
    undo = _instrument(probe) if probe else (lambda: None)
    spin = realtime.SPIN_S
    options = RunOptions(native=not a.python_stepper, block_rows=a.block or RunOptions().block_rows)
    if a.spin is not None:
        realtime.SPIN_S = a.spin
    if a.gc_off:
        gc.disable()
    load0 = os.getloadavg()[0]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            res = cosim.run(scn, out_dir=Path(tmp) / "rt", figures=False, real_time=RealTimeSettings(speed=a.speed),
                            options=options)
            rt = json.loads((Path(tmp) / "rt" / "run.json").read_text())["real_time"]
    finally:
        undo()
        realtime.SPIN_S = spin
        gc.enable()
    print(f"AUV hover, {a.stop:g} s at speed {a.speed:g}: {res.steps_done} steps, wall {res.wall_time:.2f} s, "
          f"load average {load0:.2f} before, {os.getloadavg()[0]:.2f} after")
    print(f"  jitter p50 {rt['jitter_p50_s'] * 1e6:.1f} us, p99 {rt['jitter_p99_s'] * 1e6:.1f} us, "
          f"max {rt['jitter_max_s'] * 1e6:.1f} us; overruns {rt['overruns']} of {rt['steps']}; "
          f"worst lateness {rt['worst_lateness_s'] * 1e6:.1f} us"
          + "".join(f"; {k} {rt[k]}" for k in _EXTRA if k in rt))
    if probe:
        _report_phases(probe)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=60.0)
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--repeat", type=int, default=1, help="runs one after the other")
    ap.add_argument("--phases", action="store_true", help="time each interval's phases (see above)")
    ap.add_argument("--block", type=int, default=0, help="rows per flush of signals.csv (default: the master's)")
    ap.add_argument("--spin", type=float, default=None, help="the pacer's spin window (s)")
    ap.add_argument("--cpu", type=int, default=None, help="pin the process to this core")
    ap.add_argument("--gc-off", action="store_true")
    ap.add_argument("--fifo", action="store_true", help="run under SCHED_FIFO priority 1 (if permitted)")
    ap.add_argument("--write-now", action="store_true",
                    help="write each recorder block to signals.csv when it is flushed (as before the slack writer)")
    ap.add_argument("--python-stepper", action="store_true", help="step in Python (per-component times)")
    a = ap.parse_args()
    if a.cpu is not None:
        os.sched_setaffinity(0, {a.cpu})
    if a.fifo:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
    if a.write_now:
        steppers.SlackWriter = _WriteNow
    scn = cosim.load_scenario(ROOT / "scenarios" / "auv" / "hover.toml")
    n = round((a.stop - scn.start) / scn.base_step)
    scn = dataclasses.replace(scn, stop=scn.start + n * scn.base_step, n_steps=n)
    for _ in range(a.repeat):
        _one_run(scn, a)


if __name__ == "__main__":
    main()
