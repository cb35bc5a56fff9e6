"""Error classes of the orchestrator.

Every error a user can cause by input is a :class:`CosimError`; the CLI prints its
one-line message and exits with :attr:`CosimError.exit_code`, never a traceback.
"""
from __future__ import annotations


def _rebuilt(cls, args, state):
    """An error of class ``cls`` with ``args`` and attributes ``state``, without its
    ``__init__`` (:meth:`CosimError.__reduce__`)."""
    exc = cls.__new__(cls)
    exc.args = args
    exc.__dict__.update(state)
    return exc


class CosimError(Exception):
    """Base class of every error the orchestrator reports to a user.

    Every subclass pickles (for process pools) as its class, ``args`` and attributes: an
    exception's own pickling calls ``__init__(*args)``, which fails for a class such as
    :class:`RunFault` whose ``__init__`` takes other arguments than its message.
    """

    exit_code = 1

    def __reduce__(self):
        return _rebuilt, (type(self), self.args, dict(vars(self)))


class ScenarioError(CosimError, ValueError):
    """A scenario (or other input) file is malformed or inconsistent.

    The message names the file, the key and what was expected, on one line.
    """

    exit_code = 2

    def __init__(self, file, key, expected):
        self.file = str(file)
        self.key = key
        self.expected = expected
        where = f"{self.file}: {key}" if key else self.file
        super().__init__(f"{where}: {expected}")


class OptionError(CosimError, ValueError):
    """A command-line option or API argument with a bad value (the message names it)."""

    exit_code = 2


class BuildError(CosimError, RuntimeError):
    """Building or validating an FMU failed."""

    exit_code = 2


class RunFault(CosimError, RuntimeError):
    """A fault during a run: an FMU status worse than warning, or a non-finite signal.

    Parameters
    ----------
    component, variable : str
        Where the fault was seen (``variable`` may be ``None`` for a failed call).
    time : float
        Simulation time of the communication point at which it was seen.
    step : int
        Index of the base step.
    detail : str
        What happened.
    """

    exit_code = 1

    def __init__(self, component, variable, time, step, detail):
        self.component = component
        self.variable = variable
        self.time = time
        self.step = step
        self.detail = detail
        where = component if variable is None else f"{component}.{variable}"
        super().__init__(f"run stopped at t = {time:.6g} s (step {step}): {where}: {detail}")


class UnitError(CosimError, ValueError):
    """A unit string that cannot be read (:mod:`cosim.units`); the message names it."""

    exit_code = 2
