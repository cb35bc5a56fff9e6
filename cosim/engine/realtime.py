"""Pacing a run to the wall clock, for hardware-in-the-loop.

A real-time run releases base step :math:`j` (the step from :math:`t_j` to
:math:`t_{j+1}`) at its deadline on the wall clock,

.. math:: d_j = w_0 + \\frac{t_j - t_0}{s},

with :math:`w_0` the wall time of the first step and :math:`s` the speed (1: real time, 2:
twice as fast). Before step :math:`j` the pacer waits until :math:`d_j`: it sleeps until
shortly before (:data:`SPIN_S`) and spins for the rest, so it never sleeps past a deadline
because of the scheduler's sleep granularity. What it records, per step:

* the release error :math:`e_j = w_j - d_j` (:math:`w_j`: when the step was released), whose
  absolute value is the jitter (p50, p99, max);
* an overrun when step :math:`j-1` finished after :math:`d_j` (the computation fell behind:
  :math:`e_j > 0` with no wait); the worst lateness is the largest such :math:`e_j`. An
  overrun whose step took less than its period, :math:`w_j^{in} - w_{j-1} < d_j - d_{j-1}`,
  is a knock-on: late only because step :math:`j-1` was released late;
* a late wake-up when the sleep ended after :math:`d_j` (the scheduler woke the process
  more than :data:`SPIN_S` late), and a late idle when the idle work (below) did;
* the process's involuntary context switches (the scheduler gave its core to another
  process), over the run and in the intervals that ended in an overrun: where the OS, not
  the run, took the time.

With ``strict`` an overrun stops the run at once (:class:`RealTimeOverrun`).

Work that is not the step's, such as writing recorded rows to ``signals.csv``
(:class:`SlackWriter`), is done in the slack before a deadline: ``release(t, idle)`` calls
``idle()`` (one short piece of work; True while more is left) as long as more than
:data:`IDLE_S` remain, then waits as above. Writing a block of 2048 rows at once took
20-29 ms on the AUV hover (base step 10 ms): two or three overruns per block.
"""
from __future__ import annotations

import collections
import os
import time
from dataclasses import dataclass

import numpy as np

from ..errors import OptionError, RealTimeOverrun

try:
    import resource

    _WHO = getattr(resource, "RUSAGE_THREAD", resource.RUSAGE_SELF)

    def _involuntary_switches():
        return resource.getrusage(_WHO).ru_nivcsw
except ImportError:  # Windows: not counted
    def _involuntary_switches():
        return 0


def _scheduler():
    """The process's scheduling policy (``"SCHED_OTHER"``, ``"SCHED_FIFO"``...; None where unknown):
    with the default one, other processes' load delays the wake-ups."""
    try:
        policy = os.sched_getscheduler(0)
    except (AttributeError, OSError):
        return None
    return next((n for n in ("SCHED_OTHER", "SCHED_FIFO", "SCHED_RR", "SCHED_BATCH", "SCHED_IDLE")
                 if getattr(os, n, None) == policy), str(policy))

#: the last part of a wait that is spun, not slept (s): longer than the scheduler's usual
#: sleep overshoot on Linux (~0.1 ms), short enough not to burn a core
SPIN_S = 0.0005

#: idle work starts only while more than this remains before the deadline (s): several times
#: one piece of it (:data:`SLACK_ROWS` rows of ``signals.csv``, ~0.3 ms) plus :data:`SPIN_S`
IDLE_S = 0.002
#: the longest single sleep (s): a wait for a far deadline (a low ``speed``) is cut into
#: sleeps this long, so a requested stop (Ctrl-C, SIGTERM) is seen within it
SLEEP_SLICE_S = 0.05

#: rows of ``signals.csv`` one piece of idle work writes (:class:`SlackWriter`)
SLACK_ROWS = 32


@dataclass(frozen=True)
class RealTimeSettings:
    """How a run is paced.

    Attributes
    ----------
    speed : float
        Simulated seconds per wall second (> 0; 1 is real time).
    strict : bool
        Stop at the first overrun instead of reporting overruns at the end.
    priority : int or None
        Run under SCHED_FIFO at this priority (:func:`use_fifo`); None keeps the policy.
    """

    speed: float = 1.0
    strict: bool = False
    priority: int | None = None

    def __post_init__(self):
        if isinstance(self.speed, bool) or not isinstance(self.speed, (int, float)) or not self.speed > 0 \
                or self.speed == float("inf"):
            raise OptionError(f"--speed: expected a positive finite number, got {self.speed!r}")
        if self.priority is not None:
            low, high = _fifo_range()
            if isinstance(self.priority, bool) or not isinstance(self.priority, int) \
                    or not low <= self.priority <= high:
                raise OptionError(f"--priority: expected an integer from {low} to {high} (SCHED_FIFO), "
                                  f"got {self.priority!r}")


def _fifo_range():
    """The SCHED_FIFO priorities this system offers, ``(1, 99)`` on Linux."""
    try:
        return os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
    except (AttributeError, OSError):
        return 1, 99


def use_fifo(priority):
    """Put this process under the real-time policy SCHED_FIFO at ``priority`` (``--priority``).

    Under SCHED_FIFO no ordinary process can take the run's core while it computes or spins,
    so the OS's late wake-ups go away (measured: a 60 s AUV hover at load 2.8 had 0 overruns
    and 6.9 ms worst jitter under it, against 4-7 overruns without). It needs the right to
    (root, CAP_SYS_NICE or an ``rtprio`` limit); without it this raises :class:`OptionError`
    with one line, before anything is run. A run that falls behind under SCHED_FIFO keeps
    one core busy until it ends.
    """
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except AttributeError:
        raise OptionError("--priority: this system has no SCHED_FIFO (Linux only)") from None
    except PermissionError:
        raise OptionError(f"--priority {priority}: not permitted to use SCHED_FIFO (needs root, "
                          f"CAP_SYS_NICE or an rtprio limit; see 'ulimit -r')") from None


class WallClockPacer:
    """Waits for each base step's deadline and records how well it was kept (module docstring).

    Parameters
    ----------
    settings : RealTimeSettings
    t0 : float
        Simulated start time (s).
    clock, sleep, switches : callable, optional
        The wall clock (``time.perf_counter``), the sleep (``time.sleep``) and the count of
        involuntary context switches (``getrusage``), replaceable for tests.
    stop_requested : callable, optional
        True when the run was asked to stop: a wait then ends early (within
        :data:`SLEEP_SLICE_S`), and the master stops before the next step.
    """

    def __init__(self, settings, t0, *, clock=time.perf_counter, sleep=time.sleep, switches=_involuntary_switches,
                 stop_requested=None):
        self.settings = settings
        self._stop_requested = stop_requested or (lambda: False)
        self._t0 = float(t0)
        self._clock, self._sleep, self._switches = clock, sleep, switches
        self._w0 = None
        self._errors = []
        self._overruns = self._late_wakeups = self._late_idle = 0
        self._worst = 0.0
        self._n0 = self._n = self._n_late = 0
        self._knock_on = 0
        self._prev = None  # (deadline, release wall time) of the last step

    def release(self, t, idle=None):
        """Wait until the deadline of the step that starts at simulated time ``t``, calling
        ``idle()`` first while it returns True and more than :data:`IDLE_S` remain.

        Raises
        ------
        RealTimeOverrun
            With ``strict``, when the deadline had already passed.
        """
        now = self._clock()
        n, self._n = self._n, self._switches()
        if self._w0 is None:
            self._w0, self._n0 = now, self._n
            self._errors.append(0.0)
            self._prev = (now, now)
            return
        deadline = self._w0 + (t - self._t0) / self.settings.speed
        (d_prev, w_prev), self._prev = self._prev, (deadline, now)
        if now > deadline:
            self._overrun(t, now - deadline, now - w_prev < deadline - d_prev, self._n - n)
            return
        now = self._wait(deadline, now, idle)
        if now < deadline:  # the wait ended early for a requested stop: not a paced step
            return
        self._prev = (deadline, now)
        self._errors.append(now - deadline)

    def _overrun(self, t, late, knock_on, switches):
        """Count an overrun ``late`` seconds behind (a knock-on if the step fit its period;
        ``switches``: involuntary context switches since the last release)."""
        self._overruns += 1
        self._knock_on += knock_on
        self._n_late += switches
        self._worst = max(self._worst, late)
        self._errors.append(late)
        if self.settings.strict:
            raise RealTimeOverrun(f"real time lost at t = {t:.6g} s: {late * 1e3:.3f} ms behind "
                                  f"the wall clock (--strict)")

    def _wait(self, deadline, now, idle):
        """Idle work while more than :data:`IDLE_S` remain, sleep until :data:`SPIN_S` before
        ``deadline``, spin to it; the wall time of the release."""
        if idle is not None:
            while deadline - now > IDLE_S and idle():
                now = self._clock()
            now = self._clock()
            self._late_idle += now > deadline
        if deadline - now > SPIN_S:
            while deadline - now > SPIN_S + SLEEP_SLICE_S:
                self._sleep(SLEEP_SLICE_S)
                now = self._clock()
                if self._stop_requested():
                    return now
            self._sleep(max(0.0, deadline - now - SPIN_S))
            now = self._clock()
            self._late_wakeups += now > deadline
        while now < deadline:
            now = self._clock()
        return now

    def summary(self):
        """``run.json``'s ``real_time`` record: speed, jitter p50/p99/max (s), overruns (and the
        knock-on ones), worst lateness (s), late wake-ups and idles, involuntary context
        switches (all; in the intervals that ended in an overrun), the scheduling policy."""
        jitter = np.abs(np.array(self._errors)) if self._errors else np.zeros(1)
        return {"speed": self.settings.speed, "strict": self.settings.strict, "steps": len(self._errors),
                "jitter_p50_s": float(np.percentile(jitter, 50)), "jitter_p99_s": float(np.percentile(jitter, 99)),
                "jitter_max_s": float(jitter.max()), "overruns": self._overruns, "worst_lateness_s": self._worst,
                "kept_up": self._overruns == 0, "overruns_knock_on": self._knock_on, "late_wakeups": self._late_wakeups,
                "late_idle": self._late_idle,
                "involuntary_switches": self._n - self._n0, "involuntary_switches_late": self._n_late,
                "scheduler": _scheduler()}


class SlackWriter:
    """A ``signals.csv`` writer for a paced run: the blocks given to :meth:`write` are
    queued and written :data:`SLACK_ROWS` rows at a time by :meth:`write_some`, the pacer's
    idle work; :meth:`close` writes what is left, then closes ``writer``.

    Parameters
    ----------
    writer : SignalWriter
        What writes the rows (``write(rows)``, ``close()``).
    """

    def __init__(self, writer):
        self._writer = writer
        self._queue = collections.deque()  # row blocks (2-D arrays) not yet written

    def write(self, rows):
        """Queue ``rows`` (an array the caller does not reuse)."""
        if len(rows):
            self._queue.append(rows)

    def write_some(self):
        """Write the next :data:`SLACK_ROWS` queued rows; True while rows are left."""
        if not self._queue:
            return False
        rows = self._queue[0]
        self._writer.write(rows[:SLACK_ROWS])
        if len(rows) > SLACK_ROWS:
            self._queue[0] = rows[SLACK_ROWS:]
        else:
            self._queue.popleft()
        return bool(self._queue)

    def close(self):
        """Write every queued row, then close the writer (also when a write failed)."""
        try:
            while self.write_some():
                pass
        finally:
            self._writer.close()
