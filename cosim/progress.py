"""Progress bars of a run, a reproduction and a sweep: :mod:`tqdm`, in a terminal and in a
notebook (:mod:`tqdm.auto`: a widget under Jupyter, text elsewhere).

A bar is shown only where someone watches: standard error is a terminal, or the process
is a Jupyter kernel. Elsewhere (a pipe, a file, a CI log) and with ``enabled=False`` (the
CLI's ``--quiet``) it is silent and costs one attribute test per update.

Two shapes::

    auv_hover:  42%|████▏     | elapsed 00:03, ETA 00:04            (a run: percent_bar)
    reproduce: 7/12 runs |█████▊    | elapsed 01:10, ETA 00:50      (a count: count_bar)
"""
from __future__ import annotations

import os
import sys

#: the bar of a run: percent of the base steps, elapsed time and ETA
PERCENT_FORMAT = "{desc}: {percentage:3.0f}%|{bar:20}| elapsed {elapsed}, ETA {remaining}"
#: the bar of a count of runs: done out of all, elapsed time and ETA
COUNT_FORMAT = "{desc}: {n}/{total} {unit} |{bar:20}| elapsed {elapsed}, ETA {remaining}"


def in_notebook():
    """True in a Jupyter kernel (an IPython shell that is not a terminal's)."""
    ipython = sys.modules.get("IPython")
    if ipython is None:
        return False
    try:
        shell = ipython.get_ipython()
    except Exception:  # an IPython too old or too new to ask: no notebook assumed
        return False
    return shell is not None and type(shell).__name__ == "ZMQInteractiveShell"


def interactive(stream=None):
    """Whether a progress bar would be watched: ``stream`` (default standard error) is a
    terminal, or this is a notebook."""
    if in_notebook():
        return True
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):  # closed or replaced stream
        return False


def _tqdm(**kwargs):
    """A tqdm bar: the notebook widget under Jupyter when ipywidgets is there, else text on
    standard error. No monitor thread (a reproduction forks its workers while a bar is up)."""
    import tqdm as _module

    _module.tqdm.monitor_interval = 0
    if in_notebook():
        try:
            from tqdm.auto import tqdm

            return tqdm(**kwargs)
        except ImportError:  # no ipywidgets: tqdm's text bar, which Jupyter shows too
            pass
    from tqdm import tqdm

    return tqdm(file=sys.stderr, **kwargs)


def _terminal_size():
    """``(columns, lines)`` of the terminal on standard error, ``(0, 0)`` when it reports
    none: a pseudo-terminal of ``script`` or a CI runner says 0 by 0, and tqdm then prints
    nothing (no line to draw on), so the bar assumes 80 by 24 there."""
    try:
        size = os.get_terminal_size(sys.stderr.fileno())
    except (OSError, ValueError, AttributeError):  # no descriptor: a notebook's stream
        return 0, 0
    return (size.columns, size.lines) if size.columns > 0 and size.lines > 0 else (0, 0)


class Bar:
    """A progress bar updated with absolute counts (``update(done)``).

    Parameters
    ----------
    total : int
        What 100 % is (base steps, runs).
    desc : str
        The text before the bar (a scenario's name, ``reproduce``).
    shape : {"percent", "count"}
        :data:`PERCENT_FORMAT` or :data:`COUNT_FORMAT`.
    unit : str
        What is counted (``runs``), shown by a count bar.
    enabled : bool
        False keeps it silent; it is silent anyway when not :func:`interactive`.
    initial : int
        Done before the bar starts (runs reused): counted, but not in the rate behind the ETA.
    """

    def __init__(self, total, *, desc, shape="percent", unit="steps", enabled=True, initial=0):
        self.total = max(int(total), 1)
        self.enabled = bool(enabled) and interactive()
        self.every = max(1, self.total // 200) if shape == "percent" else 1
        self.next = 0
        self._bar = None
        if self.enabled:
            fmt = PERCENT_FORMAT if shape == "percent" else COUNT_FORMAT
            columns, lines = _terminal_size()
            self._bar = _tqdm(total=self.total, desc=desc, unit=unit, initial=initial, bar_format=fmt,
                              leave=shape != "percent", ncols=columns or 80, nrows=lines or 24,
                              dynamic_ncols=bool(columns), mininterval=0.2)

    def update(self, done):
        """Show ``done`` out of ``total`` (a run's updates are thinned to every 0.5 %)."""
        if self._bar is not None and (done >= self.next or done >= self.total):
            self.next = done + self.every
            self._bar.update(done - self._bar.n)

    def describe(self, text):
        """Replace the text before the bar (a sweep's counts of reused, failed and lost work)."""
        if self._bar is not None:
            self._bar.set_description_str(text, refresh=False)

    def close(self):
        """Remove a run's bar (the run's summary line follows); a count bar stays, at its end."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def percent_bar(total, desc, *, enabled=True):
    """The bar of a run of ``total`` base steps: percent, elapsed time and ETA."""
    return Bar(total, desc=desc, shape="percent", enabled=enabled)


def count_bar(total, desc, *, unit="runs", enabled=True, initial=0):
    """The bar of ``total`` runs: done out of all, elapsed time and ETA; ``initial`` of
    them done already (reused)."""
    return Bar(total, desc=desc, shape="count", unit=unit, enabled=enabled, initial=initial)
