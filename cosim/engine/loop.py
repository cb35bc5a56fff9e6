"""The base steps of a run: the clock, the events and the step loop.

The base step is ``T`` and base step ``j`` starts at ``t_j = t0 + j*T`` (a product, never
an accumulated sum). At each ``t_j`` the loop, in this order, applies the events due at
``j``, publishes the pending outputs of the slow components whose step has ended
(Jacobi), records one row (every ``decimation``-th step, the last step, and the step at
which an interrupted run stops), holds the slow components' outputs at their communication
points (Gauss-Seidel) and steps the due components (:mod:`cosim.engine.steppers`).
"""
from __future__ import annotations

import ctypes

from .faults import guard


class Clock:
    """The base steps of a run: ``t_j = t0 + j*T`` (a product, never a sum), the
    ``ctypes`` time the FMU calls take, and ``j``, where the run is (set when the step loop
    ends, however it ends)."""

    def __init__(self, scenario):
        self.t0, self.base, self.n_steps = scenario.start, scenario.base_step, scenario.n_steps
        self.decimation = scenario.decimation
        self.t_arg = ctypes.c_double(self.t0)
        self.j = 0

    def time(self, j):
        """:math:`t_j = t_0 + j T`."""
        return self.t0 + j * self.base


class EventQueue:
    """The scenario's events (sorted by base step) and the next one due."""

    def __init__(self, events, instances, logger):
        self.events = events
        self.by_name = {i.name: i for i in instances}
        self.logger = logger
        self.i = 0
        self.next = events[0].step if events else -1

    def apply(self, j, t):
        """Set every event due at base step ``j``; the next event's step (-1: none)."""
        events = self.events
        while 0 <= self.next <= j:
            ev = events[self.i]
            inst = self.by_name[ev.component]
            guard(inst, f"event set {ev.variable}",
                  lambda: inst.set_value(inst.comp.variables[ev.variable], ev.value), t, self.logger,
                  variable=ev.variable, step=j)
            self.i += 1
            self.next = events[self.i].step if self.i < len(events) else -1
        return self.next


def step_loop(clock, events, multirate, recorder, stepper, bar, stop_requests):
    """The base steps ``j = 0..n`` (see the module docstring); ``stop_requests``: the
    process's pending stop requests (:attr:`cosim.engine.stop.StopControl.requests`),
    checked once per base step."""
    t0, base, dec, n_steps, t_arg = clock.t0, clock.base, clock.decimation, clock.n_steps, clock.t_arg
    publishers, holders = multirate
    next_ev = events.next
    sample, step = recorder.sample, stepper.step
    show = bar.enabled
    stop = stop_requests
    j = 0
    try:
        for j in range(n_steps + 1):
            t = t0 + j * base
            t_arg.value = t
            if next_ev == j:
                next_ev = events.apply(j, t)
            if publishers:
                for ratio, publish in publishers:
                    if j % ratio == 0:
                        publish()
            if j % dec == 0 or j == n_steps or stop:
                sample(j, t)
            if j == n_steps:
                break
            if stop:  # after recording t_j: an interrupted run's last row is where it stopped
                raise KeyboardInterrupt
            if holders:
                for ratio, hold, *_ in holders:
                    if j % ratio == 0:
                        hold()
            step(j, t)
            if show:
                bar.update(j)
    finally:
        bar.close()
        clock.j = j
