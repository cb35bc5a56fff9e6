"""Stopping a run from outside, between two steps (SIGINT, and SIGTERM from the CLI).

A ``KeyboardInterrupt`` raised by Python's default SIGINT handler could land inside an
FMU's Python code and from there reach pythonfmu's C++ layer, which must never see an
exception; so while a run is stepping, a signal only records a request in the process's
:class:`StopControl` and the master stops between two steps, keeping the results so far.
Signals are the process's, so there is one :class:`StopControl` per process
(:func:`stop_control`).
"""
from __future__ import annotations

import os
import time


class StopControl:
    """Stop requests of a process and whether a run is stepping.

    Attributes
    ----------
    requests : list
        ``(signal number, monotonic time)`` of the pending requests; non-empty: stop. The
        step loop checks it once per base step.
    force_on_second_signal : bool
        A second signal more than :attr:`force_after` seconds after the first, while the
        stop is still pending, ends the process at once (the CLI turns it on: a component
        stuck in one step cannot be stopped between steps); repeated signals within that
        time count once.
    force_after : float
        See :attr:`force_on_second_signal` (seconds).
    """

    def __init__(self, *, force_on_second_signal=False, force_after=1.0):
        self.requests = []
        self.force_on_second_signal = force_on_second_signal
        self.force_after = force_after
        self._stepping = []

    def stepping(self):
        """True while a run is stepping (signals then only request a stop)."""
        return bool(self._stepping)

    def request_stop(self, signum=None, frame=None):
        """Ask the running master to stop after the current step (a signal handler)."""
        now = time.monotonic()
        if self.requests and self.force_on_second_signal and now - self.requests[0][1] > self.force_after:
            os.write(2, b"cosim: stopped at once (a second interrupt while a component was stepping); "
                        b"the rows flushed so far are in the output folder's .cosim-staging-* folder\n")
            os._exit(130)
        self.requests.append((signum, now))

    def during_run(self):
        """A context manager routing SIGINT to :meth:`request_stop` for a run's duration."""
        return _StopOnSignal(self)


class _StopOnSignal:
    """Route SIGINT to :meth:`StopControl.request_stop` for the duration of a run (main
    thread only); the pending requests are cleared when the run ends."""

    def __init__(self, control):
        self.control = control

    def __enter__(self):
        import signal
        import threading

        self.control._stepping.append(True)
        self.old = None
        if threading.current_thread() is threading.main_thread():
            self.old = signal.getsignal(signal.SIGINT)
            if self.old is signal.default_int_handler:
                signal.signal(signal.SIGINT, self.control.request_stop)
            else:
                self.old = None
        return self

    def __exit__(self, *exc):
        import signal

        self.control._stepping.clear()
        self.control.requests.clear()  # asked for after the last step: the results are whole
        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)
        return False


_CONTROL = StopControl()


def stop_control():
    """The process's :class:`StopControl`."""
    return _CONTROL


def request_stop(signum=None, frame=None):
    """:meth:`StopControl.request_stop` of the process's control (a signal handler)."""
    _CONTROL.request_stop(signum, frame)


def stepping():
    """:meth:`StopControl.stepping` of the process's control."""
    return _CONTROL.stepping()
