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
  :math:`e_j > 0` with no wait); the worst lateness is the largest such :math:`e_j`.

With ``strict`` an overrun stops the run at once (:class:`RealTimeOverrun`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .errors import CosimError, OptionError

#: the last part of a wait that is spun, not slept (s): longer than the scheduler's usual
#: sleep overshoot on Linux (~0.1 ms), short enough not to burn a core
SPIN_S = 0.0005


class RealTimeOverrun(CosimError):
    """A strict real-time run fell behind its deadline."""


@dataclass(frozen=True)
class RealTimeSettings:
    """How a run is paced.

    Attributes
    ----------
    speed : float
        Simulated seconds per wall second (> 0; 1 is real time).
    strict : bool
        Stop at the first overrun instead of reporting overruns at the end.
    """

    speed: float = 1.0
    strict: bool = False

    def __post_init__(self):
        if isinstance(self.speed, bool) or not isinstance(self.speed, (int, float)) or not self.speed > 0 \
                or self.speed == float("inf"):
            raise OptionError(f"--speed: expected a positive finite number, got {self.speed!r}")


class WallClockPacer:
    """Waits for each base step's deadline and records how well it was kept (module docstring).

    Parameters
    ----------
    settings : RealTimeSettings
    t0 : float
        Simulated start time (s).
    clock, sleep : callable, optional
        The wall clock (``time.perf_counter``) and the sleep (``time.sleep``), replaceable
        for tests.
    """

    def __init__(self, settings, t0, *, clock=time.perf_counter, sleep=time.sleep):
        self.settings = settings
        self._t0 = float(t0)
        self._clock, self._sleep = clock, sleep
        self._w0 = None
        self._errors = []
        self._overruns = 0
        self._worst = 0.0

    def release(self, t):
        """Wait until the deadline of the step that starts at simulated time ``t``.

        Raises
        ------
        RealTimeOverrun
            With ``strict``, when the deadline had already passed.
        """
        now = self._clock()
        if self._w0 is None:
            self._w0 = now
            self._errors.append(0.0)
            return
        deadline = self._w0 + (t - self._t0) / self.settings.speed
        if now > deadline:
            late = now - deadline
            self._overruns += 1
            self._worst = max(self._worst, late)
            self._errors.append(late)
            if self.settings.strict:
                raise RealTimeOverrun(f"real time lost at t = {t:.6g} s: {late * 1e3:.3f} ms behind "
                                      f"the wall clock (--strict)")
            return
        if deadline - now > SPIN_S:
            self._sleep(deadline - now - SPIN_S)
        while (now := self._clock()) < deadline:
            pass
        self._errors.append(now - deadline)

    def summary(self):
        """``run.json``'s ``real_time`` record: speed, jitter p50/p99/max (s), overruns, worst lateness (s)."""
        jitter = np.abs(np.array(self._errors)) if self._errors else np.zeros(1)
        return {"speed": self.settings.speed, "strict": self.settings.strict, "steps": len(self._errors),
                "jitter_p50_s": float(np.percentile(jitter, 50)), "jitter_p99_s": float(np.percentile(jitter, 99)),
                "jitter_max_s": float(jitter.max()), "overruns": self._overruns, "worst_lateness_s": self._worst,
                "kept_up": self._overruns == 0}
