"""Real-time runs: paced to the wall clock without changing a single value; strict stops at once;
signals.csv is written in the slack before a deadline, never as a block between two steps."""
from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.engine.options import RunOptions
from cosim.errors import RunFault
from cosim.engine.realtime import IDLE_S, SLACK_ROWS, RealTimeSettings, WallClockPacer
from cosim.outputs.results import SignalWriter

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "blocks" / "dc_motor_speed.toml"


def test_a_paced_run_equals_the_unpaced_one_and_is_never_early(fmu_dir, tmp_path):
    scn = cosim.load_scenario(SCENARIO, fmu_dir=fmu_dir)
    free = cosim.run(scn)
    w0 = time.perf_counter()
    paced = cosim.run(scn, out_dir=tmp_path / "rt", real_time=RealTimeSettings(speed=20.0))
    wall = time.perf_counter() - w0
    for name in free.signals.dtype.names:
        assert np.array_equal(free.signals[name], paced.signals[name]), name
    # the last step is released at (t_n-1 - t0)/speed after the first: never before
    assert wall >= (scn.stop - scn.base_step - scn.start) / 20.0
    rt = json.loads((tmp_path / "rt" / "run.json").read_text())["real_time"]
    assert rt["steps"] == scn.n_steps and rt["speed"] == 20.0
    assert set(rt) >= {"jitter_p50_s", "jitter_p99_s", "jitter_max_s", "overruns", "worst_lateness_s", "kept_up"}
    assert 0.0 <= rt["jitter_p50_s"] <= rt["jitter_p99_s"] <= rt["jitter_max_s"]


def test_strict_stops_at_the_first_overrun_and_keeps_what_was_computed(fmu_dir, tmp_path):
    scn = cosim.load_scenario(SCENARIO, fmu_dir=fmu_dir)
    with pytest.raises(RunFault, match="real time") as info:  # 1e6 x real time cannot be kept
        cosim.run(scn, out_dir=tmp_path / "rt", real_time=RealTimeSettings(speed=1e6, strict=True))
    result = info.value.result
    assert not result.completed and 0 < result.steps_done < scn.n_steps
    run = json.loads((tmp_path / "rt" / "run.json").read_text())
    assert run["completed"] is False and "--strict" in run["error"] and run["real_time"]["overruns"] == 1
    # every row computed before the stop is on disk (the rows queued for the slack too)
    csv_rows = (tmp_path / "rt" / "signals.csv").read_text().splitlines()[1:]
    assert len(csv_rows) == len(result.signals) == result.steps_done + 1


def test_a_run_that_falls_behind_says_so_at_the_end(fmu_dir, tmp_path):
    out = tmp_path / "rt"
    r = subprocess.run([sys.executable, "-m", "cosim", "run", str(SCENARIO), "--out", str(out), "--fmu-dir",
                        str(fmu_dir), "--real-time", "--speed", "1e6", "--no-figures"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "FELL BEHIND" in r.stdout and "worst lateness" in r.stdout


@pytest.mark.parametrize("args, message", [(["--speed", "2"], "--speed, --strict and --priority need --real-time"),
                                           (["--priority", "10"], "--speed, --strict and --priority need --real-time"),
                                           (["--real-time", "--speed", "0"], "--speed: expected a positive"),
                                           (["--real-time", "--speed", "inf"], "--speed: expected a positive"),
                                           (["--real-time", "--priority", "0"], "--priority: expected an integer"),
                                           (["--real-time", "--priority", "100"], "--priority: expected an integer"),
                                           (["--real-time", "--priority", "high"], "--priority")])
def test_bad_real_time_options_are_one_line_with_exit_2(fmu_dir, tmp_path, args, message):
    r = subprocess.run([sys.executable, "-m", "cosim", "run", str(SCENARIO), "--out", str(tmp_path / "o"),
                        "--fmu-dir", str(fmu_dir), *args], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def _fifo_permitted():
    """Whether a child process of this one may switch itself to SCHED_FIFO (root, CAP_SYS_NICE)."""
    probe = "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"
    return subprocess.run([sys.executable, "-c", probe], capture_output=True, timeout=60).returncode == 0


def test_priority_runs_under_sched_fifo_or_says_in_one_line_that_it_may_not(fmu_dir, tmp_path):
    """``--priority``: where the OS allows it the run's run.json names SCHED_FIFO; where it does
    not, the CLI stops before the run with one line and exit 2, and writes nothing."""
    out = tmp_path / "rt"
    r = subprocess.run([sys.executable, "-m", "cosim", "run", str(SCENARIO), "--out", str(out), "--fmu-dir",
                        str(fmu_dir), "--real-time", "--speed", "1e6", "--priority", "1", "--no-figures"],
                       capture_output=True, text=True, timeout=120)
    if _fifo_permitted():
        assert r.returncode == 0, r.stderr
        assert json.loads((out / "run.json").read_text())["real_time"]["scheduler"] == "SCHED_FIFO"
    else:
        assert r.returncode == 2 and "not permitted to use SCHED_FIFO" in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and not out.exists()


def _short(scn, steps):
    return dataclasses.replace(scn, stop=scn.start + steps * scn.base_step, n_steps=steps)


def test_signals_csv_is_written_in_the_slack_a_few_rows_at_a_time_and_equals_the_unpaced_file(fmu_dir, tmp_path,
                                                                                             monkeypatch):
    """200 steps of 1 ms at speed 0.25 (4 ms each, 2 more than IDLE_S); blocks of 50 rows.
    Before the fix each block of 50 rows was written between two steps, in one call."""
    scn = _short(cosim.load_scenario(SCENARIO, fmu_dir=fmu_dir), 200)
    blocks = RunOptions(block_rows=50)
    cosim.run(scn, out_dir=tmp_path / "free", figures=False, options=blocks)
    writes, write = [], SignalWriter.write
    monkeypatch.setattr(SignalWriter, "write", lambda self, rows: (writes.append(len(rows)), write(self, rows)))
    closes, close = [], SignalWriter.close
    monkeypatch.setattr(SignalWriter, "close", lambda self: (closes.append(sum(writes)), close(self)))
    cosim.run(scn, out_dir=tmp_path / "rt", figures=False, real_time=RealTimeSettings(speed=0.25), options=blocks)
    assert max(writes) <= SLACK_ROWS and sum(writes) == scn.n_steps + 1
    assert closes[0] >= 150  # the first three blocks were written while the run was paced
    assert (tmp_path / "rt" / "signals.csv").read_bytes() == (tmp_path / "free" / "signals.csv").read_bytes()
    rt = json.loads((tmp_path / "rt" / "run.json").read_text())["real_time"]
    assert 0 <= rt["involuntary_switches_late"] <= rt["involuntary_switches"]
    assert rt["late_wakeups"] >= 0 and rt["late_idle"] >= 0
    assert rt["scheduler"] is None or rt["scheduler"].startswith("SCHED_")


class _Wall:
    """A wall clock that moves 1 us per read and by what is slept or done (a step, idle work)."""

    def __init__(self):
        self.now, self.switches = 50.0, 0

    def clock(self):
        self.now += 1e-6
        return self.now

    def sleep(self, s):
        self.now += s


def _idle_work(wall, piece_s, pieces, started):
    """Idle work of ``pieces`` pieces of ``piece_s`` each; ``started`` gets the wall time of each start."""
    left = [pieces]

    def idle():
        if not left[0]:
            return False
        started.append(wall.now)
        wall.now += piece_s
        left[0] -= 1
        return left[0] > 0
    return idle, left


@pytest.mark.parametrize("piece_s", [1.5e-4, 4e-4, 1.9e-3])
@pytest.mark.parametrize("pieces", [3, 100000])
def test_idle_work_runs_only_while_more_than_idle_s_remain_and_the_step_is_still_released_on_time(piece_s, pieces):
    wall, started, releases = _Wall(), [], []
    pacer = WallClockPacer(RealTimeSettings(), 0.0, clock=wall.clock, sleep=wall.sleep)
    idle, left = _idle_work(wall, piece_s, pieces, started)
    pacer.release(0.0, idle)  # the first release starts the clock: no idle work
    w0, n_steps = wall.now, 20
    for j in range(1, n_steps):
        wall.now += 0.001  # the step computes for 1 ms of its 10 ms
        pacer.release(j * 0.01, idle)
        releases.append(wall.now - (w0 + j * 0.01))
    deadlines = [w0 + j * 0.01 for j in range(1, n_steps)]
    assert all(min(d - s for d in deadlines if d > s) > IDLE_S for s in started)
    assert all(0.0 <= e < 1e-5 for e in releases)
    s = pacer.summary()
    assert s["overruns"] == 0 and s["late_idle"] == 0 and s["late_wakeups"] == 0
    per_step = int(0.007 / piece_s * (1 - 1e-6))  # pieces that surely fit in 9 ms - IDLE_S
    assert pieces - left[0] >= min(pieces, (n_steps - 1) * per_step)


def test_an_idle_piece_longer_than_the_slack_delays_the_release_and_is_counted_as_late_idle():
    wall, started = _Wall(), []
    pacer = WallClockPacer(RealTimeSettings(), 0.0, clock=wall.clock, sleep=wall.sleep)
    idle, _ = _idle_work(wall, 0.006, 2, started)
    pacer.release(0.0)
    w0 = wall.now
    wall.now += 0.001
    pacer.release(0.01, idle)  # 9 ms left: a 6 ms piece, 3 ms left (> IDLE_S): another, 3 ms late
    assert len(started) == 2 and wall.now - (w0 + 0.01) == pytest.approx(0.003, abs=1e-5)
    s = pacer.summary()
    assert s["late_idle"] == 1 and s["overruns"] == 0 and s["jitter_max_s"] == pytest.approx(0.003, abs=1e-5)


def test_a_late_step_gets_no_idle_work_and_its_context_switches_are_counted():
    wall = _Wall()
    pacer = WallClockPacer(RealTimeSettings(), 0.0, clock=wall.clock, sleep=wall.sleep,
                           switches=lambda: wall.switches)
    calls = []
    pacer.release(0.0, lambda: calls.append(1))
    wall.now, wall.switches = wall.now + 0.013, 3  # another process had the core: 13 ms for a 10 ms step
    pacer.release(0.01, lambda: calls.append(1))
    wall.switches = 5  # two more during a step that kept up
    wall.now += 0.001
    pacer.release(0.02)
    s = pacer.summary()
    assert not calls and s["overruns"] == 1 and s["involuntary_switches_late"] == 3
    assert s["involuntary_switches"] == 5


def test_an_overrun_after_a_late_wake_up_is_a_knock_on_and_a_slow_step_is_not():
    wall = _Wall()
    pacer = WallClockPacer(RealTimeSettings(), 0.0, clock=wall.clock, sleep=wall.sleep)
    pacer.release(0.0)
    sleep = wall.sleep
    wall.sleep = lambda s: sleep(s + 0.015)  # the scheduler wakes the run 15 ms late, once
    pacer._sleep = wall.sleep
    wall.now += 0.001
    pacer.release(0.01)  # released 14.5 ms late: a late wake-up, not an overrun
    pacer._sleep = sleep
    wall.now += 0.001
    pacer.release(0.02)  # 1 ms of work, yet behind: a knock-on overrun
    wall.now += 0.001
    pacer.release(0.03)  # back on time
    wall.now += 0.012
    pacer.release(0.04)  # a step of 12 ms: an overrun of its own
    s = pacer.summary()
    assert s["late_wakeups"] == 1 and s["overruns"] == 2 and s["overruns_knock_on"] == 1


@pytest.mark.parametrize("counts, says, not_says", [
    ({"overruns": 3, "overruns_knock_on": 2, "late_wakeups": 1}, ["FELL BEHIND at 3 of", "2 only because the step "
                                                                  "before was released late", "woken late by the OS 1"],
     []),
    ({"overruns": 1, "overruns_knock_on": 0, "late_wakeups": 0}, ["FELL BEHIND at 1 of"], ["only because", "woken"]),
    ({"overruns": 0, "overruns_knock_on": 0, "late_wakeups": 4}, ["kept up", "woken late by the OS 4"], ["BEHIND"])])
def test_the_end_of_run_line_says_which_overruns_and_wake_ups_were_not_the_runs(tmp_path, counts, says, not_says):
    from cosim.cli import _real_time_line

    rt = {"speed": 1.0, "steps": 100, "jitter_p50_s": 0.0, "jitter_p99_s": 1e-4, "jitter_max_s": 0.02,
          "worst_lateness_s": 0.02, "kept_up": counts["overruns"] == 0, **counts}
    (tmp_path / "run.json").write_text(json.dumps({"real_time": rt}))
    line = _real_time_line(tmp_path)
    assert all(s in line for s in says) and not any(s in line for s in not_says), line


def test_disk_full_during_a_slack_write_stops_the_paced_run_naming_signals_csv(fmu_dir, tmp_path, monkeypatch):
    import errno

    from cosim.outputs.outdir import OutputError

    calls, write = [], SignalWriter.write

    def full_after_one(self, rows):
        calls.append(len(rows))
        if len(calls) > 1:
            raise OSError(errno.ENOSPC, "No space left on device", str(self.path))
        return write(self, rows)

    monkeypatch.setattr(SignalWriter, "write", full_after_one)
    scn = _short(cosim.load_scenario(SCENARIO, fmu_dir=fmu_dir), 200)
    with pytest.raises(OutputError, match="signals.csv.*No space left"):
        cosim.run(scn, out_dir=tmp_path / "rt", figures=False, real_time=RealTimeSettings(speed=0.25),
                  options=RunOptions(block_rows=16))
    run = json.loads((tmp_path / "rt" / "run.json").read_text())
    assert run["completed"] is False and "No space left on device" in run["error"]
    assert 0 < run["steps_done"] < scn.n_steps  # stopped in the run, at the slack write, not at close
    assert len((tmp_path / "rt" / "signals.csv").read_text().splitlines()) == 1 + 16
